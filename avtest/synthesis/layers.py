"""Distance layers towards a goal set on an explicit game graph (the partial orders of Sec. 3.6).

For goal states I, the backward reachable set of I splits into layers V_0, V_1, …, V_m where V_k
holds the states whose shortest path to I has k rounds (V_0 = I); the partial order P of
Section 3.6 orders them V_k ≤ V_{k-1}. Paths are existential: both players cooperate, so a state
outside every layer can never reach I, whatever anyone does (Lemma 3.4).
"""

from __future__ import annotations

import numpy as np

from avtest.synthesis.gr1 import GR1Game

__all__ = ["UNREACHABLE", "round_edges", "distances"]

UNREACHABLE = -1


def round_edges(game: GR1Game) -> tuple[np.ndarray, np.ndarray]:
    """All edges (u, v) of the game's rounds: the environment moves, then the system (Def. 3.15)."""
    halves_per_state = np.diff(game.half_start)
    half_owner = np.repeat(np.arange(game.n_states), halves_per_state)
    succ_half = np.repeat(np.arange(len(game.half_x)), np.diff(game.succ_start))
    return half_owner[succ_half], game.succ


def distances(game: GR1Game, goal: np.ndarray) -> np.ndarray:
    """Shortest number of rounds from every state to ``goal`` (UNREACHABLE outside the layers)."""
    src, dst = round_edges(game)
    dist = np.full(game.n_states, UNREACHABLE, dtype=np.int64)
    frontier = goal.astype(bool).copy()
    dist[frontier] = 0
    k = 0
    while frontier.any():
        k += 1
        reach = np.zeros(game.n_states, dtype=bool)
        reach[src[frontier[dst]]] = True
        frontier = reach & (dist == UNREACHABLE)
        dist[frontier] = k
    return dist
