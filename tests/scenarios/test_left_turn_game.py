"""The left-turn game (Example 3.4 with the temporal constraint of Prop. 3.3), judged by monitors."""

from __future__ import annotations

import random

import pytest

from avtest.errors import Infeasible
from avtest.logic.ltl import parse
from avtest.logic.monitor import evaluate, positions
from avtest.scenarios.left_turn import (
    A_SYS,
    G_SYS,
    OBJECTIVE,
    WAIT_CAR_ONLY,
    WAIT_PED_ONLY,
    arena,
    left_turn_game,
    random_system,
    trace,
    wait_steps,
    waiting_rounds,
)
from avtest.synthesis.mcts import MCTSStrategy, run_execution
from avtest.synthesis.receding_horizon import receding_horizon_filter


@pytest.fixture(scope="module")
def game():
    return left_turn_game()


@pytest.fixture(scope="module")
def monitors():
    a = arena()
    return {
        "objective": a.expand(OBJECTIVE),
        "car_only": a.expand(WAIT_CAR_ONLY),
        "ped_only": a.expand(WAIT_PED_ONLY),
        "a_sys": a.expand(A_SYS),
        "g_sys": a.expand(G_SYS),
        "never_into_tester": a.expand("G !(sys = turn & (car = conflict | ped = crossing))"),
    }


def test_objective_is_the_proposition_3_3_refinement():
    assert parse(OBJECTIVE) == parse(
        "F(wait_car & !wait_ped) & F(!wait_car & wait_ped) & F(sys = done)"
    )


def test_four_copies_and_a_forced_objective(game):
    assert {s[1] for s in game.system_states} == {0, 1, 2, 3}
    game.check_feasible()
    assert game.winning(game.initial)
    # a system at the stop line with both testers still idle may turn at once: lost
    assert not game.winning((("wait", 0), ("far", 0, "away", 0, 0)))


def test_executions_wait_for_each_alone(game, monitors):
    strategy = MCTSStrategy(game, random_system, waiting_rounds, rollouts=60, seed=0)
    difficulties = []
    for seed in range(200):
        execution = run_execution(game, strategy, random_system, random.Random(seed))
        assert game.goal(*execution[-1]), seed
        assert all(game.winning(v) for v in execution)
        labels = trace(execution)
        for name in ("objective", "a_sys", "g_sys", "never_into_tester"):
            assert evaluate(monitors[name], labels), (seed, name)
        car = [k for k, ok in enumerate(positions(monitors["car_only"], labels)) if ok]
        ped = [k for k, ok in enumerate(positions(monitors["ped_only"], labels)) if ok]
        assert car and ped and not set(car) & set(ped), seed
        assert wait_steps(execution) == {"car_only": car, "ped_only": ped}
        assert labels[-1]["sys"] == "done"  # the system completed its turn
        difficulties.append(waiting_rounds(execution))
    # the most difficult test: the car for 3 rounds, then the pedestrian for 3 (or the reverse)
    assert max(difficulties) == 6
    assert sum(d == 6 for d in difficulties) >= 170


def test_receding_horizon_filter_drives_the_search(game, monitors):
    rh = receding_horizon_filter(game)
    strategy = MCTSStrategy(
        game, random_system, waiting_rounds, rollouts=30, seed=1, winning_filter=rh
    )
    for seed in range(20):
        execution = run_execution(game, strategy, random_system, random.Random(seed))
        assert all(rh.admits(v) for v in execution)
        assert evaluate(monitors["objective"], trace(execution)), seed


def test_seeded(game):
    def once():
        s = MCTSStrategy(game, random_system, waiting_rounds, rollouts=20, seed=4)
        return run_execution(game, s, random_system, random.Random(9))

    assert once() == once()


def test_late_testers_cannot_force_the_objective():
    late = left_turn_game(reaction_delay=1)
    with pytest.raises(Infeasible, match="Lemma 3.4") as e:
        MCTSStrategy(late, random_system, waiting_rounds, rollouts=5)
    assert "\n" not in str(e.value)
    with pytest.raises(Infeasible):
        receding_horizon_filter(late).check_feasible()
