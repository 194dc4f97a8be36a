"""Monte Carlo search over tester moves restricted to the winning set, with rollouts that
simulate the system model (Section 3.6, Algorithm 3.1).

At each decision (the system has just moved) the testers' options are the moves that keep the
game in the winning set W; UCB1 (the selection rule of UCT, Kocsis–Szepesvári) spreads seeded
random rollouts of the system model and of W-restricted tester moves over the options, and the
option with the most difficult executions on average (Def. 3.18) is taken. This is one level of
UCT, searched again at every decision; a deeper tree is future work. Staying in W keeps the test
objective forced; the search only chooses among such moves.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Protocol

from avtest.errors import Infeasible
from avtest.synthesis.game import Difficulty, Execution, TurnGame

__all__ = ["MCTSStrategy", "WinningFilter", "run_execution"]

SystemPolicy = Callable[[Hashable, Hashable, random.Random], Hashable]


class WinningFilter(Protocol):
    """A test policy filter: the exact winning set (:class:`TurnGame` itself) or the
    receding-horizon one (:class:`~avtest.synthesis.receding_horizon.RecedingHorizonFilter`)."""

    def check_feasible(self) -> None: ...

    def tester_options(self, s2: Hashable, t: Hashable) -> list[Hashable]: ...


@dataclass
class MCTSStrategy:
    """Tester strategy: UCB1 over W-restricted moves at each decision, rollouts with the system
    model, seeded. ``winning_filter`` is W (default: the game's exact winning set)."""

    game: TurnGame
    system_policy: SystemPolicy
    difficulty: Difficulty
    rollouts: int = 200
    horizon: int = 60
    exploration: float = 1.4
    seed: int = 0
    winning_filter: WinningFilter | None = None

    def __post_init__(self) -> None:
        if self.winning_filter is None:
            self.winning_filter = self.game
        self.winning_filter.check_feasible()
        self.rng = random.Random(self.seed)

    def decide(self, s2: Hashable, t: Hashable, history: Execution) -> Hashable:
        """The testers' move once the system has moved to s2 (history: the rounds so far)."""
        options = self.winning_filter.tester_options(s2, t)
        if not options:
            raise Infeasible(f"no tester move keeps the test objective forced at {(s2, t)}")
        if len(options) == 1:
            return options[0]
        stats = {o: [0, 0.0] for o in options}
        for n in range(1, self.rollouts + 1):
            # UCB1 over the options at this decision, random W-restricted play below it
            best = max(options, key=lambda o: (self._ucb(stats[o], n), -options.index(o)))
            reward = self._rollout(s2, best, list(history))
            stats[best][0] += 1
            stats[best][1] += reward
        return max(options, key=lambda o: (stats[o][1] / max(stats[o][0], 1), -options.index(o)))

    def _ucb(self, stat: list, n: int) -> float:
        visits, total = stat
        if visits == 0:
            return math.inf
        return total / visits + self.exploration * math.sqrt(math.log(n) / visits)

    def _rollout(self, s: Hashable, t: Hashable, history: Execution) -> float:
        g = self.game
        execution = history + [(s, t)]
        for _ in range(self.horizon):
            if g.goal(s, t):
                return float(self.difficulty(execution))
            s2 = self.system_policy(s, t, self.rng)
            options = self.winning_filter.tester_options(s2, t)
            if not options:
                return 0.0
            t = self.rng.choice(options)
            s = s2
            execution.append((s, t))
        return float(self.difficulty(execution)) if g.goal(s, t) else 0.0


def run_execution(
    game: TurnGame,
    strategy: MCTSStrategy,
    system_policy: SystemPolicy,
    rng: random.Random,
    max_rounds: int = 100,
) -> Execution:
    """A test execution (Def. 3.17): the system follows its policy, the testers the strategy."""
    s, t = game.initial
    execution: Execution = [(s, t)]
    for _ in range(max_rounds):
        if game.goal(s, t):
            break
        s2 = system_policy(s, t, rng)
        t = strategy.decide(s2, t, execution)
        s = s2
        execution.append((s, t))
    return execution
