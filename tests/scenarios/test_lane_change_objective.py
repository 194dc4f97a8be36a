"""The lane-change testers' game from the run's own test objective (issue #16, Sec. 3.6): its
goal is the objective's, checked state by state against the arena's own definitions."""

from __future__ import annotations

import itertools

import pytest

from avtest.errors import SpecError
from avtest.logic.monitor import evaluate
from avtest.scenarios.lane_change import lane_change_game, objective_goal, trace_arena

TRACK = 6


@pytest.mark.parametrize(
    "objective", ["F in_front_of_t1", "F behind_t2", "F in_front_of_t1 & F behind_t2"]
)
def test_the_goal_is_the_objectives_merge_states(objective):
    """Brute force over every merged game state: the goal holds exactly where every F φ of the
    objective holds on the arena (evaluated independently of objective_goal)."""
    arena = trace_arena(TRACK)
    goal = objective_goal(objective, TRACK)
    parts = [p.strip()[2:] for p in objective.split("&")]
    cells = range(-1, TRACK + 2)
    for x, a, b in itertools.product(cells, cells, cells):
        state = {"x_sys": x, "y_sys": 2, "x_t1": a, "x_t2": b, "blame": "none"}
        expected = all(evaluate(arena.expand(p), [state]) for p in parts)
        assert goal((x, 2), (a, b)) == expected, (x, a, b)
        assert not goal((x, 1), (a, b))  # a goal is a merge


def test_the_composed_objective_is_eq_3_9s_between():
    default, composed = (
        lane_change_game(TRACK),
        lane_change_game(TRACK, goal=objective_goal("F in_front_of_t1 & F behind_t2", TRACK)),
    )
    for s in default.system_states:
        for t in default.tester_states:
            assert default.goal(s, t) == composed.goal(s, t)


def test_a_wider_objective_wins_from_more_states():
    front = lane_change_game(TRACK, goal=objective_goal("F in_front_of_t1", TRACK))
    both = lane_change_game(TRACK)
    front.solve(), both.solve()
    assert front.winning(front.initial) and both.winning(both.initial)
    wins = {
        name: {(s, t) for s in g.system_states for t in g.tester_states if g.winning((s, t))}
        for name, g in (("front", front), ("both", both))
    }
    assert wins["both"] < wins["front"]


@pytest.mark.parametrize("objective", ["G merged", "F (merged U behind_t2)", "in_front_of_t1"])
def test_objectives_the_game_cannot_play_are_refused(objective):
    with pytest.raises(SpecError, match="plays goals F φ over its states"):
        objective_goal(objective, TRACK)
