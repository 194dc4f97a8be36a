"""Explicit-state GR(1) games (Eq. 2.1) and their solution by the three-nested fixpoint.

A game has environment variables X and system variables Y with finite domains; a state is a
valuation of both. Each step the environment picks its next valuation x' allowed by its
transition relation, then the system picks y' allowed by its own relation (which may read x').
The specification is Eq. (2.1):

    (θ_e ∧ □ρ_e ∧ ⋀_i □◇ J_e^i)  →  (θ_s ∧ □ρ_s ∧ ⋀_j □◇ J_s^j)

solved with the fixpoint of Piterman, Pnueli and Sa'ar,

    W = νZ. ⋀_j μY. ⋁_i νX. (J_s^j ∧ cpre(Z)) ∨ cpre(Y) ∨ (¬J_e^i ∧ cpre(X)),

over state sets as numpy boolean arrays; cpre(Z) is the set of states from which, whatever the
environment does, the system can move into Z (an environment without a move has lost). The
strategy keeps a counter over the system's justice goals (a finite-state machine) and moves down
the ranks of the μY iteration towards the goal it pursues.

Transition relations are given as successor functions or as predicates over valuations.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from avtest.errors import SpecError, SynthesisError

__all__ = [
    "GR1Game",
    "GR1Solution",
    "GR1Strategy",
    "SafetyCounterexample",
    "safety_counterexample",
    "solve_gr1",
]

Valuation = dict[str, object]


def _product(domains: Mapping[str, Sequence]) -> list[dict]:
    names = list(domains)
    return [dict(zip(names, combo)) for combo in itertools.product(*(domains[n] for n in names))]


class GR1Game:
    """An explicit GR(1) game over finite-domain environment and system variables (Eq. 2.1).

    ``env_next(state)`` yields the environment's allowed next valuations x' (dicts over X) and
    ``sys_next(state, x')`` the system's allowed y' (dicts over Y); ``env_trans(state, x')`` and
    ``sys_trans(state, x', y')`` are predicate alternatives. ``env_init(x)`` and
    ``sys_init(x, y)`` are the initial conditions; justice goals are predicates over states.
    """

    def __init__(
        self,
        env_vars: Mapping[str, Sequence],
        sys_vars: Mapping[str, Sequence],
        *,
        env_init: Callable[[Valuation], bool] | None = None,
        sys_init: Callable[[Valuation, Valuation], bool] | None = None,
        env_next: Callable[[Valuation], Iterable[Valuation]] | None = None,
        sys_next: Callable[[Valuation, Valuation], Iterable[Valuation]] | None = None,
        env_trans: Callable[[Valuation, Valuation], bool] | None = None,
        sys_trans: Callable[[Valuation, Valuation, Valuation], bool] | None = None,
        env_justice: Sequence[Callable[[Valuation], bool]] = (),
        sys_justice: Sequence[Callable[[Valuation], bool]] = (),
    ):
        overlap = set(env_vars) & set(sys_vars)
        if overlap:
            raise SpecError(
                f"variables {sorted(overlap)} are both environment and system variables"
            )
        self.env_vars, self.sys_vars = dict(env_vars), dict(sys_vars)
        self.xs = _product(self.env_vars)
        self.ys = _product(self.sys_vars)
        self._x_index = {self._key(x): i for i, x in enumerate(self.xs)}
        self._y_index = {self._key(y): i for i, y in enumerate(self.ys)}
        nx_, ny_ = len(self.xs), len(self.ys)
        self.n_states = nx_ * ny_
        states = [self.state(s) for s in range(self.n_states)]
        # half-states h = (s, x'): CSR over states, then successors of each half-state
        half_start = [0]
        half_x: list[int] = []
        succ_start = [0]
        succ: list[int] = []
        for st in states:
            if env_next is not None:
                options = [self._xi(x) for x in env_next(st)]
            elif env_trans is not None:
                options = [i for i, x in enumerate(self.xs) if env_trans(st, x)]
            else:
                options = list(range(nx_))
            for xi in sorted(set(options)):
                x = self.xs[xi]
                if sys_next is not None:
                    ys = [self._yi(y) for y in sys_next(st, x)]
                elif sys_trans is not None:
                    ys = [j for j, y in enumerate(self.ys) if sys_trans(st, x, y)]
                else:
                    ys = list(range(ny_))
                half_x.append(xi)
                succ.extend(xi * ny_ + yj for yj in sorted(set(ys)))
                succ_start.append(len(succ))
            half_start.append(len(half_x))
        self.half_start = np.array(half_start, dtype=np.int64)
        self.half_x = np.array(half_x, dtype=np.int64)
        self.succ_start = np.array(succ_start, dtype=np.int64)
        self.succ = np.array(succ, dtype=np.int64)
        self.env_init = np.array(
            [env_init is None or bool(env_init(x)) for x in self.xs], dtype=bool
        )
        self.sys_init = np.array(
            [
                sys_init is None or bool(sys_init(self.xs[s // ny_], self.ys[s % ny_]))
                for s in range(self.n_states)
            ],
            dtype=bool,
        )
        self.env_justice = [np.array([bool(j(st)) for st in states]) for j in env_justice]
        self.sys_justice = [np.array([bool(j(st)) for st in states]) for j in sys_justice]

    # --- state indexing ------------------------------------------------------------------------

    @staticmethod
    def _key(v: Mapping) -> tuple:
        return tuple(sorted(v.items()))

    def _xi(self, x: Mapping) -> int:
        try:
            return self._x_index[self._key(x)]
        except KeyError:
            raise SpecError(f"{dict(x)} is not a valuation of the environment variables") from None

    def _yi(self, y: Mapping) -> int:
        try:
            return self._y_index[self._key(y)]
        except KeyError:
            raise SpecError(f"{dict(y)} is not a valuation of the system variables") from None

    def state(self, s: int) -> Valuation:
        """The valuation (over X and Y) of state index s."""
        ny_ = len(self.ys)
        return {**self.xs[s // ny_], **self.ys[s % ny_]}

    def index(self, valuation: Mapping) -> int:
        """The state index of a valuation over X and Y."""
        x = {k: valuation[k] for k in self.env_vars}
        y = {k: valuation[k] for k in self.sys_vars}
        return self._xi(x) * len(self.ys) + self._yi(y)

    # --- predecessors ----------------------------------------------------------------------------

    def cpre(self, z: np.ndarray) -> np.ndarray:
        """States from which, for every environment move, the system can move into z."""
        ok_half = _segment_any(z[self.succ], self.succ_start)
        return _segment_all(ok_half, self.half_start)


def _segment_any(values: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """any() over the segments values[starts[i]:starts[i+1]] (False for an empty segment)."""
    prefix = np.concatenate(([0], np.cumsum(values, dtype=np.int64)))
    return prefix[starts[1:]] - prefix[starts[:-1]] > 0


def _segment_all(values: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """all() over the segments (True for an empty segment: an environment without moves)."""
    return ~_segment_any(~values, starts)


@dataclass
class GR1Solution:
    """Realizability, the winning region W, and the ranks the strategy follows."""

    game: GR1Game
    winning: np.ndarray
    realizable: bool
    # per system goal j: list over ranks r of (Y_r, [X_{r,i} for each env goal i])
    ranks: list[list[tuple[np.ndarray, list[np.ndarray]]]] = field(repr=False)

    def strategy(self) -> GR1Strategy:
        """The memoryful winning strategy (SynthesisError if the game is not realizable)."""
        if not self.realizable:
            raise SynthesisError("the GR(1) specification is unrealizable: no winning strategy")
        return GR1Strategy(self)

    def winning_states(self) -> list[Valuation]:
        return [self.game.state(int(s)) for s in np.flatnonzero(self.winning)]


def solve_gr1(game: GR1Game) -> GR1Solution:
    """Solve the game with the three-nested fixpoint (Piterman–Pnueli–Sa'ar)."""
    n = game.n_states
    sys_goals = game.sys_justice or [np.ones(n, dtype=bool)]
    env_goals = game.env_justice or [np.ones(n, dtype=bool)]
    z = np.ones(n, dtype=bool)
    while True:
        ranks_all = []
        new_z = z.copy()
        cz = game.cpre(z)
        for goal in sys_goals:
            y = np.zeros(n, dtype=bool)
            ranks: list[tuple[np.ndarray, list[np.ndarray]]] = []
            while True:
                start = (goal & cz) | game.cpre(y)
                xs = []
                union = np.zeros(n, dtype=bool)
                for env_goal in env_goals:
                    x = np.ones(n, dtype=bool)
                    while True:
                        nx_ = start | (~env_goal & game.cpre(x))
                        if np.array_equal(nx_, x):
                            break
                        x = nx_
                    xs.append(x)
                    union |= x
                if np.array_equal(union, y):
                    break
                ranks.append((union, xs))
                y = union
            ranks_all.append(ranks)
            new_z &= y
        if np.array_equal(new_z, z):
            break
        z = new_z
    ny_ = len(game.ys)
    realizable = True
    for xi, ok in enumerate(game.env_init):
        if not ok:
            continue
        block = slice(xi * ny_, (xi + 1) * ny_)
        if not np.any(game.sys_init[block] & z[block]):
            realizable = False
            break
    return GR1Solution(game, z, realizable, ranks_all)


class GR1Strategy:
    """A winning strategy as a finite-state machine: memory = the system goal pursued."""

    def __init__(self, solution: GR1Solution):
        self.solution = solution
        self.game = solution.game
        g = self.game
        self.m = max(1, len(g.sys_justice))
        n = g.n_states
        self._sys_goals = g.sys_justice or [np.ones(n, dtype=bool)]
        self._env_goals = g.env_justice or [np.ones(n, dtype=bool)]
        w = solution.winning
        # rank of every state for every goal (first Y_r containing it)
        self._rank = np.full((self.m, n), -1, dtype=np.int64)
        for j, ranks in enumerate(solution.ranks):
            for r in range(len(ranks) - 1, -1, -1):
                self._rank[j, ranks[r][0]] = r
        self._w = w

    def initial(self, env: Mapping) -> tuple[Valuation, int]:
        """The system's initial valuation for an initial environment valuation, and memory 0."""
        g = self.game
        xi = g._xi(env)
        ny_ = len(g.ys)
        for yj in range(ny_):
            s = xi * ny_ + yj
            if g.sys_init[s] and self._w[s]:
                return g.state(s), 0
        raise SynthesisError(f"no winning initial state for the environment's {dict(env)}")

    def _successors(self, s: int, x_index: int) -> np.ndarray:
        g = self.game
        lo, hi = g.half_start[s], g.half_start[s + 1]
        halves = np.arange(lo, hi)
        match = halves[g.half_x[lo:hi] == x_index]
        if len(match) == 0:
            raise SynthesisError("the environment made a move its transition relation forbids")
        h = int(match[0])
        return g.succ[g.succ_start[h] : g.succ_start[h + 1]]

    def move(self, state: Mapping, env_next: Mapping, memory: int) -> tuple[Valuation, int]:
        """The system's next valuation (with the environment's x') and the next memory."""
        g = self.game
        s = g.index(state)
        succ = self._successors(s, g._xi(env_next))
        j = memory
        goal = self._sys_goals[j]
        if goal[s]:  # goal j reached: pursue the next one, staying in W
            j = (j + 1) % self.m
            choice = succ[self._w[succ]]
            if len(choice):
                nxt = int(self._pick_towards(choice, j))
                return g.state(nxt), j
        r = int(self._rank[j, s])
        ranks = self.solution.ranks[j]
        if r < 0:
            raise SynthesisError(f"state {dict(state)} is outside the winning region")
        lower = ranks[r - 1][0] if r > 0 else np.zeros(g.n_states, dtype=bool)
        down = succ[lower[succ]]
        if len(down):
            return g.state(int(self._pick_towards(down, j))), j
        if goal[s]:
            inside = succ[self._w[succ]]
            if len(inside):
                return g.state(int(inside[0])), j
        for i, env_goal in enumerate(self._env_goals):
            xr = ranks[r][1][i]
            if xr[s] and not env_goal[s]:
                stay = succ[xr[succ]]
                if len(stay):
                    return g.state(int(stay[0])), j
        # the goal itself: any winning successor
        inside = succ[self._w[succ]]
        if len(inside):
            return g.state(int(inside[0])), j
        raise SynthesisError(f"no winning move from {dict(state)}")

    def _pick_towards(self, candidates: np.ndarray, j: int) -> int:
        ranks = self._rank[j, candidates]
        ranks = np.where(ranks < 0, np.iinfo(np.int64).max, ranks)
        return int(candidates[int(np.argmin(ranks))])

    def n_memory(self) -> int:
        """Number of memory values of the finite-state machine (the goal counter)."""
        return self.m


@dataclass(frozen=True)
class SafetyCounterexample:
    """The environment's winning strategy in an unrealizable game without system justice.

    ``states``: every state a play can reach from the initial states when the environment plays
    it (whatever the system answers); ``env_moves``: the environment's choice x' (an index into
    ``game.xs``) at each of them. Everything the environment needs to win is there: a game that
    agrees with this one on these states and half-states is unrealizable too.
    """

    states: np.ndarray
    env_moves: np.ndarray


def safety_counterexample(solution: GR1Solution) -> SafetyCounterexample:
    """The environment's attractor strategy to the states where the system has no move.

    For a game whose only system goal is its safety (no system justice), the losing region is
    the environment's attractor: rank 0 are the states with an environment move the system
    cannot answer, rank r + 1 those with a move all of whose answers have rank ≤ r. The strategy
    takes, at each state, the move whose worst answer has the lowest rank; the plays from the
    initial states (each initial environment valuation without a winning system answer) give
    the states of the counterexample."""
    game = solution.game
    if solution.realizable:
        raise SynthesisError("the game is realizable: the environment has no winning strategy")
    if game.sys_justice:
        raise SynthesisError("safety_counterexample needs a game without system justice")
    n = game.n_states
    inf = np.iinfo(np.int64).max
    rank = np.full(n, inf, dtype=np.int64)
    forced = np.zeros(n, dtype=bool)
    r = 0
    while True:
        new = ~game.cpre(~forced) & ~forced
        if not new.any():
            break
        rank[new] = r
        forced |= new
        r += 1
    # per half-state: the highest rank among the system's answers (-1: it has none)
    counts = np.diff(game.succ_start)
    worst = np.full(len(counts), -1, dtype=np.int64)
    has = counts > 0
    if len(game.succ):
        worst[has] = np.maximum.reduceat(rank[game.succ], game.succ_start[:-1][has])
    ny_ = len(game.ys)
    todo = []
    for xi, ok in enumerate(game.env_init):
        if not ok:
            continue
        block = np.arange(xi * ny_, (xi + 1) * ny_)
        starts = block[game.sys_init[block]]
        if starts.size and not np.all(forced[starts]):
            continue  # the system has a winning answer here
        todo.extend(int(s) for s in starts)
    seen = set(todo)
    env_move: dict[int, int] = {}
    while todo:
        s = todo.pop()
        lo, hi = int(game.half_start[s]), int(game.half_start[s + 1])
        h = lo + int(np.argmin(worst[lo:hi]))
        env_move[s] = int(game.half_x[h])
        for t in game.succ[game.succ_start[h] : game.succ_start[h + 1]]:
            t = int(t)
            if t not in seen:
                seen.add(t)
                todo.append(t)
    states = np.array(sorted(seen), dtype=np.int64)
    return SafetyCounterexample(states, np.array([env_move[int(s)] for s in states], np.int64))
