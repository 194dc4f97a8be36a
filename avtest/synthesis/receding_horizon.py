"""Receding-horizon test policy filter (Section 3.6, Eqs. 3.13–3.15).

The states of the game graph are layered by their distance to the goal set I_g (the partial
orders of Sec. 3.6; :mod:`avtest.synthesis.layers`): V_0 = I_g, V_k the states k rounds from the
nearest goal. For j = 1 … j_max a *short-horizon* GR(1) game is solved (Eq. 3.13):

    ψ_j = (v ∈ V_j ∪ V_{j+1} ∧ Φ_j ∧ □φ_sys^safe ∧ □◇φ_sys^prog)
              → (◇(v ∈ T_j) ∧ □φ_test^safe ∧ □Φ_j),

the system's moves are its safety assumption, its progress the justice assumption, the testers
must never enter an ``avoid`` state (test safety), and the goal T_j is made a sink, so □◇T_j is
◇T_j. W_j is the set of states of V_j ∪ V_{j+1} from which ψ_j is realizable, and the filter is
their union with the goal states, W = I_g ∪ ⋃_j W_j (Eq. 3.15). Using the distance to the *set*
I_g (the union of the per-goal partial orders) realizes the disjunction of Eq. 3.14 over the goals
with one GR(1) game per j instead of one per goal.

Soundness and the invariant Φ. Taken literally, Eq. (3.13) asks to reach V_{j-1}; a state of
V_{j-1} may still be losing (nearness on the graph says nothing about forcing), so the union of
such W_j could admit moves from which the testers cannot force the objective. Here the target is
T_j = I_g ∪ W_1 ∪ … ∪ W_{j-1}, the states already shown winning (they lie in V_{j-1} or closer, or
in V_j), and the invariant is Φ_j = V_j ∪ V_{j+1} ∪ T_j: a tester move that leaves the horizon,
or enters a nearer state not shown winning, is not allowed. By induction on j every state of W_j
is winning in the full game: the short-horizon strategy reaches T_j (or the system stops making
progress, which the testers win), and from there the strategy of an earlier layer takes over;
the layer index decreases at every hand-over, so there are finitely many. Hence W ⊆ W_exact,
and every successor a short-horizon strategy picks is again in W, so a search that keeps to W
always has a move. The price is completeness: a winning state that needs to go more than
``horizon`` layers away from the goal before coming back is not admitted.

Each short-horizon game is built on its own states only (V_j ∪ V_{j+1} and the targets they can
reach in a round), which is what makes the receding horizon scale.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field

import numpy as np

from avtest.errors import Infeasible
from avtest.synthesis.game import State, TurnGame
from avtest.synthesis.gr1 import GR1Game, solve_gr1
from avtest.synthesis.layers import UNREACHABLE, distances

__all__ = [
    "RecedingHorizonFilter",
    "receding_horizon_filter",
    "exact_winning_region",
    "both_filters",
]


class _LocalGame(GR1Game):
    """A GR(1) game given directly by its half-state arrays (one short-horizon problem)."""

    def __init__(
        self,
        half_start: np.ndarray,
        succ_start: np.ndarray,
        succ: np.ndarray,
        env_justice: list[np.ndarray],
        sys_justice: list[np.ndarray],
    ):
        n = len(half_start) - 1
        self.env_vars, self.sys_vars = {}, {"v": range(n)}
        self.xs, self.ys = [{}], [{"v": i} for i in range(n)]
        self.n_states = n
        self.half_start, self.succ_start, self.succ = half_start, succ_start, succ
        self.half_x = np.zeros(len(succ_start) - 1, dtype=np.int64)
        self.env_init = np.ones(1, dtype=bool)
        self.sys_init = np.ones(n, dtype=bool)
        self.env_justice, self.sys_justice = env_justice, sys_justice


def _short_horizon_game(
    g: GR1Game, region: np.ndarray, target: np.ndarray
) -> tuple[_LocalGame, np.ndarray]:
    """ψ_j on its own states: ``region`` keeps its moves (restricted to Φ = region ∪ target),
    the targets it can reach become sinks. Returns the game and its states' global indices."""
    half_owner = np.repeat(np.arange(g.n_states), np.diff(g.half_start))
    succ_half = np.repeat(np.arange(len(g.half_x)), np.diff(g.succ_start))
    inside = region | target
    keep_succ = region[half_owner[succ_half]] & inside[g.succ]
    reached = np.zeros(g.n_states, dtype=bool)
    reached[g.succ[keep_succ]] = True
    sinks = reached & target
    region_ids, sink_ids = np.flatnonzero(region), np.flatnonzero(sinks)
    local_ids = np.concatenate((region_ids, sink_ids))
    remap = np.full(g.n_states, -1, dtype=np.int64)
    remap[local_ids] = np.arange(len(local_ids))
    # half-states: the region's own (in state order), then one self-loop per sink
    halves_per_state = np.diff(g.half_start)[region_ids]
    region_halves = np.flatnonzero(region[half_owner])
    succ_per_half = np.bincount(succ_half[keep_succ], minlength=len(g.half_x))[region_halves]
    half_counts = np.concatenate((halves_per_state, np.ones(len(sink_ids), dtype=np.int64)))
    succ_counts = np.concatenate((succ_per_half, np.ones(len(sink_ids), dtype=np.int64)))
    half_start = np.concatenate(([0], np.cumsum(half_counts)))
    succ_start = np.concatenate(([0], np.cumsum(succ_counts)))
    succ = np.concatenate((remap[g.succ[keep_succ]], remap[sink_ids]))
    env_justice = [j[local_ids] for j in g.env_justice]
    return _LocalGame(half_start, succ_start, succ, env_justice, [target[local_ids]]), local_ids


@dataclass
class RecedingHorizonFilter:
    """The test policy filter W = I_g ∪ ⋃_j W_j of Eq. (3.15), a subset of the exact winning set.

    ``winning`` is a boolean array over the game's GR(1) state indices, ``layers`` the distance
    of each state to I_g (-1: none), ``short_horizon[j]`` the states of W_j.
    """

    game: TurnGame
    winning: np.ndarray
    layers: np.ndarray
    short_horizon: dict[int, np.ndarray] = field(repr=False)

    def admits(self, state: State) -> bool:
        """Whether the filter admits this state (the testers provably win from it)."""
        return bool(self.winning[self.game.index(state)])

    def check_feasible(self) -> None:
        """Lemma 3.4 on the layers, then: Infeasible when the filter rejects the initial state."""
        i = self.game.index(self.game.initial)
        if self.layers[i] == UNREACHABLE:
            raise Infeasible(
                "no path of the game graph reaches the test objective from the initial state "
                "(Lemma 3.4: it is in no partial order towards the goal)"
            )
        if not self.winning[i]:
            raise Infeasible(
                "the receding-horizon filter cannot show that the testers force the test "
                "objective from the initial state (Eqs. 3.13-3.15)"
            )

    def tester_options(self, s2: Hashable, t: Hashable) -> list[Hashable]:
        """Tester moves after the system moved to s2 that the filter admits."""
        g = self.game
        return [t2 for t2 in g.tester_moves(s2, t) if not g.avoid(s2, t2) and self.admits((s2, t2))]


def receding_horizon_filter(game: TurnGame, horizon: int = 1) -> RecedingHorizonFilter:
    """Solve the short-horizon games ψ_j (Eq. 3.13) for j = 1 … j_max and return their union
    (Eqs. 3.14, 3.15). ``horizon``: how many layers beyond V_j a short-horizon game may visit."""
    if horizon < 1:
        raise ValueError("horizon must be at least 1")
    g = game.graph()
    goal = g.sys_justice[0]
    dist = distances(g, goal)
    verified = goal.copy()
    short: dict[int, np.ndarray] = {}
    j_max = int(dist.max()) if dist.max() > 0 else 0
    for j in range(1, j_max + 1):
        region = (dist >= j) & (dist <= j + horizon) & ~verified
        if not region.any():
            continue
        local, ids = _short_horizon_game(g, region, verified)
        won = solve_gr1(local).winning
        w_j = np.zeros(g.n_states, dtype=bool)
        w_j[ids[won]] = True
        w_j &= region
        short[j] = w_j
        verified |= w_j
    return RecedingHorizonFilter(game, verified, dist, short)


def exact_winning_region(game: TurnGame) -> np.ndarray:
    """The exact winning set of the testers (the GR(1) fixpoint on the whole game graph)."""
    return game.winning_region()


def both_filters(make_game: Callable[[], TurnGame]) -> tuple[TurnGame, RecedingHorizonFilter, dict]:
    """The game solved for its exact winning set, its receding-horizon filter (Eqs. 3.13–3.15)
    and the seconds each took (each on a fresh build of the game from ``make_game``)."""
    t0 = time.perf_counter()
    game = make_game()
    game.solve()
    t1 = time.perf_counter()
    rh = receding_horizon_filter(make_game())
    t2 = time.perf_counter()
    return game, rh, {"winning_set": t1 - t0, "receding_horizon": t2 - t1}
