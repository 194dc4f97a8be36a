"""Game graphs of a system and its tester agents (Defs. 3.10–3.18), and the testers' winning set.

A *game graph* (Def. 3.15) alternates system turns and tester turns over the product of the
system's and the testers' transition systems (Def. 3.14): from a state (s, t) the system moves
to (s', t), then the testers move to (s', t'). A *test execution* (Def. 3.17) is a path of it;
a *difficulty metric* (Def. 3.18) is any function of executions.

The testers' winning set is the set of states from which they can force the test objective
(reach a goal state) against every system behaviour its contract allows, assuming only that the
system keeps making progress (a justice assumption), without ever entering a state the test must
avoid (for example forcing the system into a dead end: that would violate its assumptions). It is
computed exactly with the GR(1) solver (:mod:`avtest.synthesis.gr1`): the system plays the
environment, the testers play the system of the game.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field

import numpy as np

from avtest.errors import Infeasible
from avtest.synthesis.gr1 import GR1Game, GR1Solution, solve_gr1
from avtest.synthesis.layers import UNREACHABLE, distances

__all__ = ["TurnGame", "Execution", "Difficulty"]

State = tuple[Hashable, Hashable]  # (system state, tester state)
Execution = list[State]  # the states after each full round (Def. 3.17)
Difficulty = Callable[[Execution], float]  # Def. 3.18


@dataclass
class TurnGame:
    """A turn-based game graph built from move functions (Defs. 3.14, 3.15).

    ``system_moves(s, t)`` lists the system states the system may move to (its contract);
    ``tester_moves(s, t)`` the tester states the testers may move to once the system is at s;
    ``goal(s, t)`` is the test objective (a sink), ``avoid(s, t)`` states the testers must never
    cause, ``progress(s, t)`` the states the system is assumed to visit again and again (its
    justice assumption; its progress guarantee).
    """

    system_states: Sequence[Hashable]
    tester_states: Sequence[Hashable]
    initial: State
    system_moves: Callable[[Hashable, Hashable], Sequence[Hashable]]
    tester_moves: Callable[[Hashable, Hashable], Sequence[Hashable]]
    goal: Callable[[Hashable, Hashable], bool]
    avoid: Callable[[Hashable, Hashable], bool] = lambda s, t: False
    progress: Callable[[Hashable, Hashable], bool] | None = None
    _solution: GR1Solution | None = field(default=None, init=False, repr=False)
    _graph: GR1Game | None = field(default=None, init=False, repr=False)
    # state -> winning: Monte Carlo search asks about the same states thousands of times
    _winning_of: dict = field(default_factory=dict, init=False, repr=False)
    _options_of: dict = field(default_factory=dict, init=False, repr=False)

    def graph(self) -> GR1Game:
        """The game as GR(1) (see :meth:`gr1`), built once and cached."""
        if self._graph is None:
            self._graph = self.gr1()
        return self._graph

    def gr1(self) -> GR1Game:
        """The game as GR(1): the system is the environment, the testers are the system."""
        sys_ids = {s: i for i, s in enumerate(self.system_states)}
        test_ids = {t: i for i, t in enumerate(self.tester_states)}
        ss, ts = list(self.system_states), list(self.tester_states)

        def env_next(st: dict):
            s, t = ss[st["sys"]], ts[st["test"]]
            if self.goal(s, t):
                return [{"sys": st["sys"]}]  # the test is over: a sink
            return [{"sys": sys_ids[s2]} for s2 in self.system_moves(s, t)]

        def sys_next(st: dict, x: dict):
            s, t = ss[st["sys"]], ts[st["test"]]
            if self.goal(s, t):
                return [{"test": st["test"]}]
            s2 = ss[x["sys"]]
            out = []
            for t2 in self.tester_moves(s2, t):
                if not self.avoid(s2, t2):
                    out.append({"test": test_ids[t2]})
            return out

        env_justice = []
        if self.progress is not None:  # the system keeps making progress (justice)
            env_justice = [lambda st: bool(self.progress(ss[st["sys"]], ts[st["test"]]))]
        return GR1Game(
            {"sys": range(len(ss))},
            {"test": range(len(ts))},
            env_next=env_next,
            sys_next=sys_next,
            env_justice=env_justice,
            sys_justice=[lambda st: self.goal(ss[st["sys"]], ts[st["test"]])],
        )

    def solve(self) -> GR1Solution:
        """The exact winning region of the testers (cached)."""
        if self._solution is None:
            self._solution = solve_gr1(self.graph())
        return self._solution

    def winning_region(self) -> np.ndarray:
        """The exact winning set W of the testers as a boolean array over GR(1) state indices."""
        return self.solve().winning

    def index(self, state: State) -> int:
        """The GR(1) state index of a game state (system state, tester state)."""
        g = self.graph()
        if not hasattr(self, "_ids"):
            self._ids = (
                {s: i for i, s in enumerate(self.system_states)},
                {t: i for i, t in enumerate(self.tester_states)},
            )
        s, t = state
        return g.index({"sys": self._ids[0][s], "test": self._ids[1][t]})

    def winning(self, state: State) -> bool:
        """Whether the testers can force the objective from this state."""
        known = self._winning_of.get(state)
        if known is None:
            known = self._winning_of[state] = bool(self.solve().winning[self.index(state)])
        return known

    def state_of(self, index: int) -> State:
        """The game state (system state, tester state) of a GR(1) state index."""
        n_test = len(self.tester_states)
        return (self.system_states[index // n_test], self.tester_states[index % n_test])

    def goal_distances(self) -> np.ndarray:
        """Rounds from each state to the nearest goal state on the game graph (the layers of the
        partial orders P^i of Sec. 3.6; -1 where no path reaches a goal)."""
        g = self.graph()
        return distances(g, g.sys_justice[0])

    def check_feasible(self) -> None:
        """Lemma 3.4: Infeasible when the initial state is in no partial order towards the goal
        (no path reaches it), or when the testers cannot force the goal from it."""
        if self.goal_distances()[self.index(self.initial)] == UNREACHABLE:
            raise Infeasible(
                "no path of the game graph reaches the test objective from the initial state "
                "(Lemma 3.4: it is in no partial order towards the goal)"
            )
        if not self.winning(self.initial):
            raise Infeasible(
                "the testers cannot force the test objective from the initial state "
                "(Lemma 3.4: it is outside their winning set W)"
            )

    def tester_options(self, s2: Hashable, t: Hashable) -> list[Hashable]:
        """Tester moves after the system moved to s2 that stay in the winning set (the filter W)."""
        known = self._options_of.get((s2, t))
        if known is None:
            known = self._options_of[(s2, t)] = tuple(
                t2
                for t2 in self.tester_moves(s2, t)
                if not self.avoid(s2, t2) and self.winning((s2, t2))
            )
        return list(known)
