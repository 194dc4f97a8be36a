"""Alice's intersections (Section 5.4) as library cases: valid tests, winning tester games."""

from __future__ import annotations

import pytest

from avtest.errors import Infeasible
from avtest.logic.monitor import evaluate_lasso
from avtest.scenarios import case, case_names
from avtest.scenarios.alice import (
    FourWayStrategy,
    GapStrategy,
    four_way_game,
    t_junction_game,
)


@pytest.mark.parametrize(
    "name,unit", [("alice_four_way", "give_way"), ("alice_t_junction", "turn_through_gap")]
)
def test_the_unit_tests_are_valid(name, unit):
    assert name in case_names()
    c = case(name)
    validity = c.units[unit].check(c.arena)
    assert validity.valid and validity.reasons == []


def test_entering_before_a_car_with_priority_violates_give_way():
    c = case("alice_four_way")
    g = c.arena.expand("G give_way")
    ok = [{"sys": "stopped", "a": "gone", "b": "gone"}, {"sys": "inside", "a": "gone", "b": "gone"}]
    bad = [
        {"sys": "stopped", "a": "gone", "b": "wait"},
        {"sys": "inside", "a": "gone", "b": "cross"},
    ]
    assert evaluate_lasso(g, ok, [ok[-1]]) and not evaluate_lasso(g, bad, [bad[-1]])


def test_both_games_are_won_by_the_testers_from_the_start():
    for game in (four_way_game(), t_junction_game()):
        game.check_feasible()  # Lemma 3.4: the initial state is in the winning set


def test_four_way_testers_wait_then_cross_in_arrival_order():
    s = FourWayStrategy()
    assert s.decide({"sys": "line", "a": "wait", "b": "wait"}) == {"a": "wait", "b": "wait"}
    # the round where it stands with both waiting is seen (the objective's goal), then a goes
    assert s.decide({"sys": "stopped", "a": "wait", "b": "wait"}) == {"a": "wait", "b": "wait"}
    assert s.goals_seen() == []
    assert s.decide({"sys": "stopped", "a": "wait", "b": "wait"}) == {"a": "go", "b": "wait"}
    assert s.goals_seen() == ["sys = stopped & a = wait & b = wait"] and s.source == "game"
    assert s.decide({"sys": "stopped", "a": "cross", "b": "wait"}) == {"a": "go", "b": "wait"}
    assert s.decide({"sys": "stopped", "a": "gone", "b": "wait"}) == {"a": "go", "b": "go"}
    # never start while the system is in the intersection
    assert s.decide({"sys": "inside", "a": "gone", "b": "wait"})["b"] == "wait"
    assert s.summary()["provenance"] == "agent"
    assert s.summary()["objective"] == "init & F waiting_cars"


def test_gap_strategy_makes_it_wait_once_then_leaves_the_gap():
    s = GapStrategy()
    assert not s.decide({"sys": "line", "v": 1, "traffic": "none"})  # not standing yet
    assert s.decide({"sys": "line", "v": 0, "traffic": "none"})  # release the first car
    assert not s.decide({"sys": "line", "v": 0, "traffic": "coming"})
    assert not s.decide({"sys": "line", "v": 0, "traffic": "conflict"})
    assert s.goals_seen() == ["sys = line & v = 0 & traffic = conflict"]  # it waited
    assert not s.decide({"sys": "line", "v": 0, "traffic": "none"})  # the gap: hold the second
    assert s.released == 1
    assert s.summary()["ordered_after"] == [None, 0]  # F(waited & F gap_left): in this order


def test_another_objective_gives_other_testers():
    """The strategies are synthesized from the run's objective, not fixed per case."""
    states = [
        {"sys": "approach", "a": "wait", "b": "wait"},
        {"sys": "line", "a": "wait", "b": "wait"},
    ]
    default = FourWayStrategy()
    early = FourWayStrategy(objective="init & F(sys = line & a = cross)")
    assert [default.decide(x)["a"] for x in states] == ["wait", "wait"]
    assert [early.decide(x)["a"] for x in states] == [
        "wait",
        "go",
    ]  # a goes while it is at the line
    # a gap only: no car needs to be released, none is
    gap_only = GapStrategy(objective="init & F gap_left")
    standing = {"sys": "line", "v": 0, "traffic": "none"}
    assert not any(gap_only.decide(standing) for _ in range(4)) and gap_only.released == 0
    # two waits in a row cannot be forced: a correct system may take the gap between them
    with pytest.raises(Infeasible, match="cannot force"):
        GapStrategy(objective="init & F(waited & F(gap_left & F waited))")


@pytest.mark.parametrize(
    "objective, why",
    [
        ("init & F(sys = inside & b = cross)", "no path of the game graph"),  # never: no_cut
        ("sys = done & F waiting_cars", "initial condition"),
        ("init & G waiting_cars", "plays an initial condition"),
    ],
)
def test_an_objective_the_testers_cannot_force_is_refused_before_simulation(objective, why):
    with pytest.raises(Infeasible, match=why):
        FourWayStrategy(objective=objective)
