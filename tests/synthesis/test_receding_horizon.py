"""The receding-horizon filter (Eqs. 3.13–3.15) is sound: it admits only exactly winning states."""

from __future__ import annotations

import numpy as np
import pytest

from avtest.errors import Infeasible
from avtest.scenarios.lane_change import lane_change_game
from avtest.scenarios.left_turn import left_turn_game
from avtest.synthesis.gr1 import solve_gr1
from avtest.synthesis.layers import UNREACHABLE
from avtest.synthesis.receding_horizon import (
    _short_horizon_game,
    exact_winning_region,
    receding_horizon_filter,
)
from tests.synthesis.games import attractor, random_game


def _states(game):
    return [(s, t) for s in game.system_states for t in game.tester_states]


def _check_sound(game, rh) -> None:
    exact = exact_winning_region(game)
    assert not (rh.winning & ~exact).any()
    for s, t in _states(game):
        if game.goal(s, t):
            continue
        for s2 in game.system_moves(s, t):
            admitted = rh.tester_options(s2, t)
            assert set(admitted) <= set(game.tester_options(s2, t))
            # W is closed: from an admitted state every system move has an admitted answer
            if rh.admits((s, t)):
                assert admitted, (s, t, s2)


@pytest.mark.parametrize("track", [5, 10, 13])
def test_lane_change_sound_and_non_trivial(track):
    game = lane_change_game(track)
    rh = receding_horizon_filter(game)
    _check_sound(game, rh)
    assert rh.admits(game.initial)
    rh.check_feasible()
    # here the short horizons lose nothing: W equals the exact winning set
    assert np.array_equal(rh.winning, exact_winning_region(game))


def test_lane_change_level_start_rejected():
    game = lane_change_game(10, system_start=0)
    rh = receding_horizon_filter(game)
    _check_sound(game, rh)
    with pytest.raises(Infeasible):
        rh.check_feasible()


def test_left_turn_sound_and_non_trivial():
    game = left_turn_game()
    rh = receding_horizon_filter(game)
    _check_sound(game, rh)
    assert rh.admits(game.initial)
    assert rh.winning.sum() > rh.game.graph().sys_justice[0].sum()  # more than the goal states


def test_layers_are_shortest_distances():
    game = lane_change_game(6)
    rh = receding_horizon_filter(game)
    g = game.graph()
    goal = g.sys_justice[0]
    assert ((rh.layers == 0) == goal).all()
    src = np.repeat(np.arange(g.n_states), np.diff(g.half_start))
    for u in range(g.n_states):  # one round decreases the distance by at most one
        halves = np.flatnonzero(src == u)
        succ = [int(v) for h in halves for v in g.succ[g.succ_start[h] : g.succ_start[h + 1]]]
        d = [int(rh.layers[v]) for v in succ if rh.layers[v] != UNREACHABLE]
        if rh.layers[u] > 0:
            assert min(d) == rh.layers[u] - 1
        elif rh.layers[u] == UNREACHABLE:
            assert not d


def _naive_filter(game) -> np.ndarray:
    """Eq. (3.13) literally: from V_j ∪ V_{j+1} force V_{j-1} (any state), no invariant."""
    g = game.graph()
    rh = receding_horizon_filter(game)
    dist = rh.layers
    out = g.sys_justice[0].copy()
    for j in range(1, int(dist.max()) + 1):
        region = (dist >= j) & (dist <= j + 1)
        target = (dist >= 0) & (dist <= j - 1)
        local, ids = _short_horizon_game(g, region & ~target, target)
        won = np.zeros(g.n_states, dtype=bool)
        won[ids[solve_gr1(local).winning]] = True
        out |= won & region
    return out


def test_random_games_sound():
    admitted = exact_total = naive_unsound = 0
    for seed in range(150):
        game = random_game(seed, progress=seed % 3 != 0)
        rh = receding_horizon_filter(game)
        _check_sound(game, rh)
        exact = exact_winning_region(game)
        if game.progress is None:  # independent truth: the brute-force attractor
            want = attractor(game)
            got = {game.state_of(int(i)) for i in np.flatnonzero(exact)}
            assert got == want, seed
        goal = game.graph().sys_justice[0]
        admitted += int((rh.winning & ~goal).sum())
        exact_total += int((exact & ~goal).sum())
        naive_unsound += int((_naive_filter(game) & ~exact).any())
    assert admitted > 0.8 * exact_total  # non-trivial: most winning states are admitted
    # taken literally (no invariant, any nearer state as target) the union would be unsound
    assert naive_unsound > 0


def test_deterministic():
    a = receding_horizon_filter(lane_change_game(8))
    b = receding_horizon_filter(lane_change_game(8))
    assert np.array_equal(a.winning, b.winning)
    assert a.short_horizon.keys() == b.short_horizon.keys()
