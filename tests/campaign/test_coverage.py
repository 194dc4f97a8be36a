"""Coverage: which unit tests a campaign's passing runs establish (#20 item 2), in the summary,
the report and on the terminal."""

from __future__ import annotations

from pathlib import Path

from avtest.campaign.cover import campaign_coverage, units_of_run, units_of_test
from avtest.campaign.files import load_campaign

LEFT_TURN = """[campaign]
name = "c"
seeds = [1, 2]

[tests]
wait_car = { case = "left_turn", unit = "wait_car" }
wait_ped = { case = "left_turn", unit = "wait_ped" }
both = { compose = ["wait_car", "wait_ped"] }
parallel = { compose = ["wait_car", "wait_ped"], temporal_constraints = false }
rest = { split = ["both", "wait_car"] }

[[run]]
test = "both"

[[run]]
test = "parallel"

[[run]]
test = "rest"

[[run]]
compose = ["wait_car", "wait_ped"]
"""


def _file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "c.toml"
    path.write_text(text)
    return path


def test_a_composition_establishes_its_units_only_with_the_temporal_constraint(tmp_path):
    cf = load_campaign(_file(tmp_path, LEFT_TURN))
    assert units_of_test(cf, "both") == (["wait_car", "wait_ped"], [])
    # F wait_car and F wait_ped hold on the same executions of the left turn: without
    # Proposition 3.3's constraint a pass cannot tell which wait it observed
    units, why = units_of_test(cf, "parallel")
    assert units == [] and "Proposition 3.3" in why[0]
    units, why = units_of_test(cf, "rest")
    assert units == [] and "split" in why[0]
    assert units_of_run(cf, cf.runs[3].spec) == (["wait_car", "wait_ped"], [])


def _runs(verdicts: list[tuple[int, str]]) -> list[dict]:
    return [
        {"run": i, "test": f"run{i}", "seed": 1, "sut": "component-av", "faults": [], "verdict": v}
        for i, v in verdicts
    ]


def test_only_passing_runs_establish_and_the_rest_is_unobserved(tmp_path):
    cf = load_campaign(_file(tmp_path, LEFT_TURN))
    runs = _runs([(1, "pass"), (2, "pass"), (0, "fail")])
    coverage = campaign_coverage(cf, runs)
    assert [r["establishes"] for r in runs] == [[], [], []]
    assert coverage["unobserved"] == ["wait_car", "wait_ped"]
    held = {u["id"]: [h["verdict"] for h in u["runs"]] for u in coverage["units"]}
    assert held == {"wait_car": ["fail"], "wait_ped": ["fail"]}
    assert any("Proposition 3.3" in n for n in coverage["notes"])
    runs = _runs([(0, "pass"), (3, "fail")])
    coverage = campaign_coverage(cf, runs)
    assert runs[0]["establishes"] == ["wait_car", "wait_ped"] and runs[1]["establishes"] == []
    assert coverage["unobserved"] == []
    by = coverage["units"][0]["established_by"]
    assert by == [{"test": "run0", "seed": 1, "sut": "component-av", "faults": []}]


ROUTE = """[campaign]
name = "r"

[tests]
zones = { case = "route_static", unit = "zones" }
school = { case = "route_static", unit = "school" }
work = { case = "route_static", unit = "work" }

[[run]]
test = "zones"
"""


def test_a_pass_establishes_the_units_its_units_refine(tmp_path):
    """zones = F school_zone & F work_zone refines school and work (Def. 3.7)."""
    cf = load_campaign(_file(tmp_path, ROUTE))
    runs = _runs([(0, "pass")])
    coverage = campaign_coverage(cf, runs)
    assert runs[0]["establishes"] == ["zones", "school", "work"]
    assert coverage["unobserved"] == []
