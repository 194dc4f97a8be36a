"""The case library reproduces Chapter 3's conclusions (Examples 3.1–3.4)."""

from __future__ import annotations

import pytest

from avtest.contracts.structure import temporal_constraint_refinement
from avtest.errors import SpecError
from avtest.logic.ltl import parse
from avtest.logic.monitor import evaluate_lasso
from avtest.scenarios import case, case_names


@pytest.fixture(scope="module")
def pedestrian():
    return case("pedestrian")


def test_pedestrian_t2_t3_is_a_valid_test(pedestrian):
    t = pedestrian.units
    composed = t["t2"].compose(t["t3"])
    validity = composed.check(pedestrian.arena)
    assert validity.valid and validity.reasons == []
    tester = composed.tester()
    assert pedestrian.arena.satisfiable(tester.saturated_guarantee)
    assert pedestrian.arena.satisfiable(tester.assume)
    # the example execution reaches speed 4 and stops before the crosswalk in high visibility
    w = validity.witness
    for f in (composed.objective.guarantee, composed.system.guarantee, composed.system.assume):
        assert evaluate_lasso(pedestrian.arena.expand(f), w.prefix, w.loop)
    assert any(s["v"] == 4 for s in w.prefix + w.loop)


def test_pedestrian_t1_t2_objective_unsatisfiable(pedestrian):
    t = pedestrian.units
    validity = t["t1"].compose(t["t2"]).check(pedestrian.arena)
    assert not validity.valid
    (reason,) = validity.reasons
    assert reason.startswith("the test objective is unsatisfiable")
    assert {f for _, f in validity.cores[0]} == {"G(vis = low)", "G(vis = high)"}


def test_pedestrian_t1_t3_guarantees_disjoint_from_objective(pedestrian):
    t = pedestrian.units
    validity = t["t1"].compose(t["t3"]).check(pedestrian.arena)
    assert not validity.valid
    (reason,) = validity.reasons
    assert "system guarantees and the test objective are disjoint" in reason
    core = dict((f, origin) for origin, f in validity.cores[0])
    assert core["G(vis = low -> v <= 2)"] == "system guarantee"
    assert core["F(v = 4 & brake_within)"] == "objective"


def test_pedestrian_units_are_valid_alone(pedestrian):
    for name in ("t1", "t2", "t3"):
        assert pedestrian.units[name].check(pedestrian.arena).valid, name


def test_aircraft_case_1():
    c = case("aircraft")
    t = c.units
    raw = t["swap_cw"].split(t["a1_cw"])
    assert str(raw.objective.assume) == "F cw_a1"
    refined = t["swap_cw"].refined_split(t["a1_cw"])
    assert str(refined.objective.guarantee) == "F cw_a2" and refined.objective.assume == parse(
        "true"
    )
    assert refined.refines(raw, c.arena)
    # Eq. (3.7): a1's guarantees move into the assumptions; a2's stay guaranteed
    assume = set(str(refined.system.assume).split(" & "))
    assert {"swap_a1", "dyn_a1", "dir_limit", "dir_safe"} <= assume
    assert set(str(refined.system.guarantee).split(" & ")) == {"safe", "swap_a2", "dyn_a2"}


def test_aircraft_cases_2_and_3():
    c = case("aircraft")
    t = c.units
    two = t["swap_both"].refined_split(t["cw_done"], "objective")
    assert str(two.objective.guarantee) == "F ccw_a1 & F ccw_a2"
    assert two.system == t["swap_both"].system
    three = t["swap_cw"].split(t["a1"], "system")
    assert three.objective == t["swap_cw"].objective
    assert "swap_a1" in str(three.system.assume)


def test_left_turn_triggers_proposition_3_3():
    c = case("left_turn")
    u = c.units
    composed = u["wait_car"].compose(u["wait_ped"])
    refined, notes = temporal_constraint_refinement(
        composed, [u["wait_car"], u["wait_ped"]], c.arena
    )
    assert len(notes) == 1 and "Proposition 3.3" in notes[0]
    assert str(refined.objective.guarantee) == "F(wait_car & !wait_ped) & F(!wait_car & wait_ped)"
    assert refined.refines(composed, c.arena)
    below = composed.refines(refined, c.arena)
    assert not below
    # the counterexample sees both waits only at the same time
    lasso = below.lasso
    assert evaluate_lasso(c.arena.expand(parse("F(wait_car & wait_ped)")), lasso.prefix, lasso.loop)
    assert refined.check(c.arena).valid


def test_pedestrian_does_not_trigger_proposition_3_3(pedestrian):
    t = pedestrian.units
    composed = t["t2"].compose(t["t3"])
    refined, notes = temporal_constraint_refinement(composed, [t["t2"], t["t3"]], pedestrian.arena)
    assert notes == [] and refined is composed


def test_lane_change_merge_between():
    c = case("lane_change")
    u = c.units
    validity = u["merge_front"].compose(u["merge_behind"]).check(c.arena)
    assert validity.valid
    w = validity.witness
    assert any(
        s["y_sys"] == 2 and s["x_t1"] + 1 == s["x_sys"] == s["x_t2"] - 1 for s in w.prefix + w.loop
    )


def test_every_case_loads():
    for name in case_names():
        c = case(name)
        assert c.units and c.arena.name == name
    with pytest.raises(SpecError, match="unknown case"):
        case("nope")


def test_parameters_check_their_ranges():
    lane = case("lane_change")
    assert lane.parameter("track") == 10 and lane.parameter("track", 6) == 6
    for bad, message in ((0, "between 3 and 40"), (10_000, "between"), (2.5, "whole number")):
        with pytest.raises(SpecError, match=message):
            lane.parameter("track", bad)
    with pytest.raises(SpecError, match="one of low, high"):
        case("pedestrian").parameter("visibility", "purple")


def test_strategies_are_named_factories_with_a_default():
    pedestrian = case("pedestrian")
    assert pedestrian.default_strategy() == "agent"
    assert set(pedestrian.strategies) == {"agent", "rule"}
    with pytest.raises(SpecError, match="no tester strategy 'mcts'.*agent, rule"):
        pedestrian.strategy("mcts")
    with pytest.raises(SpecError, match="has no tester strategy"):
        case("aircraft").default_strategy()


def test_each_seed_samples_the_scenario_and_the_same_seed_the_same():
    pedestrian = case("pedestrian")
    runs = [pedestrian.sample(seed) for seed in range(1, 31)]
    assert runs[0] == pedestrian.sample(1)  # deterministic
    assert len({tuple(sorted(r.items())) for r in runs}) == 30  # distinct seeds, distinct runs
    for r in runs:
        assert 5.0 <= r["car_start"] <= 30.0 and 1.0 <= r["ped_gap"] <= 5.0
    # fixing one parameter leaves the others' draws alone; a range narrows the draw
    fixed = pedestrian.sample(7, {"car_start": 12.0})
    assert fixed == {"car_start": 12.0, "ped_gap": pedestrian.sample(7)["ped_gap"]}
    narrowed = [pedestrian.sample(s, {"car_start": [10.0, 11.0]})["car_start"] for s in (1, 2)]
    assert all(10.0 <= v <= 11.0 for v in narrowed)


def test_scenario_values_are_checked():
    pedestrian = case("pedestrian")
    with pytest.raises(SpecError, match="no scenario parameter 'speed'.*car_start, ped_gap"):
        pedestrian.sample(1, {"speed": 3})
    with pytest.raises(SpecError, match="between 5.0 and 30.0, not 99"):
        pedestrian.sample(1, {"car_start": [10, 99]})
    with pytest.raises(SpecError, match="empty"):
        pedestrian.sample(1, {"car_start": [20, 10]})
    with pytest.raises(SpecError, match="a number"):
        pedestrian.sample(1, {"car_start": "far"})
    assert case("aircraft").sample(1) == {}  # a case without scenario parameters
