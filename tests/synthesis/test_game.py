"""Game graphs, the testers' exact winning set, and UCT over it: the lane change of Example 3.3."""

from __future__ import annotations

import random

import pytest

from avtest.errors import Infeasible
from avtest.scenarios.lane_change import lane_change_game, merge_cell, random_system
from avtest.synthesis.mcts import MCTSStrategy, run_execution


@pytest.fixture(scope="module")
def game():
    return lane_change_game(10)


@pytest.fixture(scope="module")
def strategy(game):
    return MCTSStrategy(game, random_system, merge_cell, rollouts=120, seed=1)


def test_winning_set_contains_the_start(game):
    assert game.winning(game.initial)
    # merging anywhere but between the testers, or getting stuck at the end, loses
    assert not game.winning(((3, 2), (0, 1)))
    assert not game.winning(((10, 1), (0, 1)))


def test_system_level_with_tester_1_cannot_be_forced():
    level = lane_change_game(10, system_start=0)
    assert not level.winning(level.initial)
    with pytest.raises(Infeasible, match="Lemma 3.4"):
        MCTSStrategy(level, random_system, merge_cell, rollouts=10)
    # once the system has waited a turn, tester 1 is ahead of it and the test is forced again
    assert level.winning(((0, 1), (1, 2)))


def test_every_execution_merges_between_the_testers(game, strategy):
    cells = []
    for seed in range(200):
        execution = run_execution(game, strategy, random_system, random.Random(seed))
        assert game.goal(*execution[-1]), seed
        for s, t in execution:
            assert game.winning((s, t))  # the filter: never outside the winning set
            assert not (s[1] == 2 and s[0] in t)  # no collision with a tester
        cells.append(merge_cell(execution))
    # the most difficult test (Fig. 3.6): the merge at cell 9, the last one with room for tester 2
    assert max(cells) == 9
    assert sum(c == 9 for c in cells) >= 180


def test_strategy_is_seeded(game):
    a = MCTSStrategy(game, random_system, merge_cell, rollouts=40, seed=7)
    b = MCTSStrategy(game, random_system, merge_cell, rollouts=40, seed=7)
    ea = run_execution(game, a, random_system, random.Random(3))
    eb = run_execution(game, b, random_system, random.Random(3))
    assert ea == eb
