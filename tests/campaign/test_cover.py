"""The campaign planner's logic (avtest.campaign.cover): the exact cover against brute force,
the shipped units' plan re-checked by hand, pruning, refinement and the costs of a run."""

from __future__ import annotations

import itertools
import random
from pathlib import Path

import pytest

from avtest.campaign.cover import (
    Combination,
    cheapest_cover,
    combinations,
    plan_cover,
    unit_refinements,
    unit_tests,
)
from avtest.campaign.files import load_campaign
from avtest.contracts.structure import temporal_constraint_refinement

REPO = Path(__file__).resolve().parents[2]
UNITS = REPO / "campaigns" / "units.toml"


def recheck(cf, units):
    """Compose the units' structures (Def. 3.9), refine (Prop. 3.3), check (Section 3.4)."""
    parts = [cf.tests[u] for u in units]
    composed = parts[0].structure
    for p in parts[1:]:
        composed = composed.compose(p.structure)
    if len(parts) > 1:
        composed, _ = temporal_constraint_refinement(
            composed, [p.structure for p in parts], parts[0].arena
        )
    return composed.check(parts[0].arena)


def write(tmp_path, text, name="c.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return load_campaign(path)


def plan_of(cf):
    costs = cf.settings["plan"]
    return plan_cover(cf, costs.get("cost"), costs.get("unit_cost"), costs.get("merge_cost", 0.0))


# --- the cover MILP against brute force ---------------------------------------------------------


def random_instance(seed):
    rng = random.Random(seed)
    units = [f"u{i}" for i in range(rng.randint(3, 7))]
    candidates = [Combination((u,), "a", True, covers=frozenset({u})) for u in units]
    for _ in range(rng.randint(max(0, 4 - len(units)), 10 - len(units))):
        covers = frozenset(rng.sample(units, rng.randint(1, len(units))))
        members = tuple(sorted(covers))[: rng.randint(1, len(covers))]
        candidates.append(Combination(members, "a", True, covers=covers))
    rng.shuffle(candidates)
    costs = {c: rng.randint(0, 8) / 2 for c in candidates}
    return units, candidates, costs


def brute_force(units, candidates, costs):
    best = float("inf")
    for n in range(1, len(candidates) + 1):
        for chosen in itertools.combinations(candidates, n):
            if set().union(*(c.covers for c in chosen)) >= set(units):
                best = min(best, sum(costs[c] for c in chosen))
    return best


@pytest.mark.parametrize("seed", range(40))
def test_cheapest_cover_is_the_minimum_over_all_covers(seed):
    units, candidates, costs = random_instance(seed)
    assert 4 <= len(candidates) <= 10
    chosen, solver = cheapest_cover(candidates, units, costs.__getitem__)
    assert solver
    assert set().union(*(c.covers for c in chosen)) >= set(units)
    assert all(c in candidates for c in chosen)
    # in candidate order, each at most once
    indices = [candidates.index(c) for c in chosen]
    assert indices == sorted(set(indices))
    assert sum(costs[c] for c in chosen) == pytest.approx(
        brute_force(units, candidates, costs), abs=0.01
    )
    for c in chosen:  # no chosen run can be dropped (each one costs at least the tie-break)
        rest = [d for d in chosen if d is not c]
        assert not set().union(*(d.covers for d in rest)) >= set(units)


def test_cheapest_cover_runs_no_candidate_it_could_drop():
    """The tie-break (a tiny cost per unit in a run) keeps a free candidate out of the cover."""
    a, b = (Combination((u,), "a", True, covers=frozenset({u})) for u in "ab")
    both = Combination(("a", "b"), "a", True, covers=frozenset("ab"))
    costs = {a: 1.0, b: 0.0, both: 1.0}
    chosen, _ = cheapest_cover([both, a, b], ["a", "b"], costs.__getitem__)
    assert chosen in ([both], [a, b])


# --- the shipped units ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def shipped():
    cf = load_campaign(UNITS)
    return cf, plan_cover(cf)


def test_shipped_units_need_fewer_runs_than_units(shipped):
    _, plan = shipped
    assert len(plan.units) == 9
    assert len(plan.chosen) == 6 < len(plan.units)
    assert plan.total_cost == pytest.approx(6)
    assert plan.uncovered == {}
    coverage = plan.coverage()
    assert set(coverage) == set(plan.units)
    assert all(coverage[u] for u in plan.units), coverage


def test_shipped_runs_are_valid_when_checked_again(shipped):
    cf, plan = shipped
    for c in plan.chosen:
        assert c.valid and c.reason is None
        assert {cf.tests[u].arena.name for u in c.units} == {c.arena}
        validity = recheck(cf, c.units)
        assert validity.valid, (c.name, validity.reasons)


def test_shipped_pairs_and_notes(shipped):
    _, plan = shipped
    notes = {(p.first, p.second): p for p in plan.pairs}
    assert notes[("t1", "t2")].status == "invalid"
    assert "disjoint objectives" in notes[("t1", "t2")].reason
    assert notes[("t1", "t3")].status == "invalid"
    assert notes[("t2", "t3")].status == "merged"
    # only pairs over one arena get a note
    assert ("t1", "merge_front") not in notes
    runs = {c.units: c for c in plan.chosen}
    assert ("t2", "t3") in runs
    left = [c for c in plan.chosen if "wait_car" in c.units]
    assert len(left) == 1 and "wait_ped" in left[0].units
    assert any("Proposition 3.3" in n for n in left[0].notes)
    assert [c.name for c in plan.chosen if c.units == ("t2", "t3")] == ["t2 ‖ t3"]


def test_pruned_combinations_are_invalid_when_checked():
    """A subset holding an invalid subset is invalid: every subset `combinations` skipped is
    composed and checked here, and fails."""
    cf = load_campaign(UNITS)
    units = {u: t for u, t in unit_tests(cf).items() if t.arena.name == "pedestrian"}
    assert list(units) == ["t1", "t2", "t3"]
    done = []
    combos = combinations(units, unit_refinements(units), done.append)
    assert sum(done) == 7 and len(combos) == 7
    pruned = [c for c in combos if not c.valid and c.reason.startswith("it holds")]
    assert [c.units for c in pruned] == [("t1", "t2", "t3")]
    for c in pruned:
        part = c.reason.removeprefix("it holds ").removesuffix(", which is invalid")
        assert set(part.split(" ‖ ")) < set(c.units)
        assert not recheck(cf, c.units).valid
    checked = {c.units: c.valid for c in combos if c not in pruned}
    assert checked == {
        ("t1",): True,
        ("t2",): True,
        ("t3",): True,
        ("t1", "t2"): False,
        ("t1", "t3"): False,
        ("t2", "t3"): True,
    }


# --- refinement (Def. 3.7) ------------------------------------------------------------------

ROUTE = """[tests]
zones = { case = "route_static", unit = "zones" }
school = { case = "route_static", unit = "school" }
work = { case = "route_static", unit = "work" }
"""


def test_a_refining_unit_covers_the_units_it_refines(tmp_path):
    cf = write(tmp_path, ROUTE)
    assert unit_refinements(unit_tests(cf)) == {
        "zones": ["school", "work"],
        "school": [],
        "work": [],
    }
    plan = plan_of(cf)
    assert [c.units for c in plan.chosen] == [("zones",)]
    assert plan.chosen[0].covers == {"zones", "school", "work"}
    assert plan.coverage() == {"zones": [0], "school": [0], "work": [0]}
    assert plan.total_cost == pytest.approx(1)
    notes = {(p.first, p.second): p for p in plan.pairs}
    for other in ("school", "work"):
        assert notes[("zones", other)].status == "refines"
        assert "zones refines " + other in notes[("zones", other)].reason
    # a combination never holds a unit and one it refines
    assert not any("zones" in c.units and len(c.units) > 1 for c in plan.combinations)


def test_the_note_of_two_refined_units_names_their_runs(tmp_path):
    plan = plan_of(write(tmp_path, ROUTE))
    note = next(p for p in plan.pairs if (p.first, p.second) == ("school", "work"))
    assert note.reason.endswith("covered by refining units in runs 1"), note.reason


def test_of_two_equivalent_units_the_first_is_run(tmp_path):
    cf = write(
        tmp_path,
        '[tests]\nt2 = { case = "pedestrian", unit = "t2" }\n'
        't2b = { case = "pedestrian", unit = "t2" }\n',
    )
    assert unit_refinements(unit_tests(cf)) == {"t2": ["t2b"], "t2b": []}
    plan = plan_of(cf)
    assert [c.units for c in plan.chosen] == [("t2",)]
    assert plan.coverage() == {"t2": [0], "t2b": [0]}
    assert [(p.first, p.second, p.status) for p in plan.pairs] == [("t2", "t2b", "refines")]


# --- costs ----------------------------------------------------------------------------------

PED = """[tests]
t2 = {{ case = "pedestrian", unit = "t2" }}
t3 = {{ case = "pedestrian", unit = "t3" }}

[plan]
{plan}
"""


@pytest.mark.parametrize(
    "costs,runs,total",
    [
        ("merge_cost = 2.0", [("t2",), ("t3",)], 2.0),
        ("merge_cost = 0.5", [("t2", "t3")], 1.5),
        ("unit_cost = { t3 = 0.5 }", [("t2", "t3")], 1.5),
        ("cost = { pedestrian = 3 }", [("t2", "t3")], 3.0),
    ],
)
def test_costs_of_a_run(tmp_path, costs, runs, total):
    plan = plan_of(write(tmp_path, PED.format(plan=costs)))
    assert [c.units for c in plan.chosen] == runs
    assert plan.total_cost == pytest.approx(total)
    assert plan.uncovered == {}
    status = {(p.first, p.second): p.status for p in plan.pairs}
    assert status == {("t2", "t3"): "merged" if len(runs) == 1 else "apart"}


def test_equal_costs_take_fewer_runs(tmp_path):
    plan = plan_of(write(tmp_path, PED.format(plan="merge_cost = 1.0")))  # 1 + 1 = 1 + 1·1
    assert plan.total_cost == pytest.approx(2.0)
    assert [c.units for c in plan.chosen] == [("t2", "t3")]
