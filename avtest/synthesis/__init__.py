"""Transition systems, product graphs, flow MILPs, GR(1), test agents, MCTS (Chapter 4, Sec. 3.6)."""
