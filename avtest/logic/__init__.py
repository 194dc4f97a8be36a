"""LTL syntax, deterministic automata, and monitors over finite traces (imports only errors)."""

from avtest.logic.automata import Automaton, product, translate
from avtest.logic.ltl import Formula, parse
from avtest.logic.monitor import evaluate, evaluate_lasso

__all__ = ["Automaton", "Formula", "evaluate", "evaluate_lasso", "parse", "product", "translate"]
