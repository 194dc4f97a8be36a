"""The lane change and the left turn have system files: every fail of component-av in their
campaigns names the component to blame (Chapter 5), at the components' first violation (the
summary says how far that is from the monitor's failing step)."""

from __future__ import annotations

from pathlib import Path

import pytest

from avtest.campaign.runner import run_campaign

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize(
    "campaign, fault, blamed",
    [
        ("lane_change", "tracker_overshoot", ["tracker"]),
        ("left_turn", "planner_ignores_pedestrians", ["planner"]),
    ],
)
def test_every_component_av_fail_is_diagnosed(tmp_path, campaign, fault, blamed):
    summary = run_campaign(REPO / "campaigns" / f"{campaign}.toml", tmp_path / "out", seed=1)
    fails = [r for r in summary["runs"] if r["verdict"] == "fail" and r["sut"] == "component-av"]
    assert [r["faults"] for r in fails] == [[fault]]
    for r in fails:
        d = r["diagnosis"]
        assert d["blamed"] == blamed, d
        _examined_at_the_monitors_step(d)
        assert (tmp_path / "out" / d["report"]).is_file()


def _examined_at_the_monitors_step(d: dict) -> None:
    assert d["monitor_step"] is not None
    if d["examined"] == "monitor step":
        assert d["step"] == d["monitor_step"]
    else:  # the components show it some steps apart, and the summary says how many
        gap = d["step"] - d["monitor_step"]
        side = "after" if gap > 0 else "before"
        unit = "steps" if abs(gap) > 1 else "step"
        assert d["examined"] == (
            f"first violation in the components, {abs(gap)} {unit} {side} the monitor's"
        )


FAULTS = """
[campaign]
name = "faults"
seeds = [1, 2]

[sut]
kind = "component-av"
system = "{system}"
params = {{ visibility = "high" }}

[tests]
t2 = {{ case = "pedestrian", unit = "t2" }}
t3 = {{ case = "pedestrian", unit = "t3" }}
c = {{ case = "left_turn", unit = "wait_car" }}
p = {{ case = "left_turn", unit = "wait_ped" }}
"""

EXPECTED = {  # (test, fault) -> the component to blame
    ("t2 ‖ t3", "tracker_overshoot"): "tracker",  # too fast: the pace guarantee slack >= 0
    ("t2 ‖ t3", "planner_ignores_pedestrians"): "planner",
    ("t2 ‖ t3", "perception_dropout"): "perception",
    ("c ‖ p", "sensor_straight_ahead"): "perception",  # misses the oncoming car in its path
    ("c ‖ p", "planner_ignores_pedestrians"): "planner",
}


def test_every_fault_that_fails_blames_its_component(tmp_path):
    path = tmp_path / "faults.toml"
    runs = "".join(
        f'\n[[run]]\ncompose = {test.split(" ‖ ")!r}\nfaults = ["{fault}"]\n'.replace("'", '"')
        for test, fault in EXPECTED
    )
    system = REPO / "campaigns" / "systems" / "component_av_pedestrian.toml"
    path.write_text(FAULTS.format(system=system) + runs)
    summary = run_campaign(path, tmp_path / "out")
    failed = set()
    for r in summary["runs"]:
        if r["verdict"] != "fail":
            continue
        key = (r["test"], r["faults"][0])
        failed.add(key)
        assert r["diagnosis"]["blamed"] == [EXPECTED[key]], (key, r["diagnosis"])
        _examined_at_the_monitors_step(r["diagnosis"])
    assert failed == set(EXPECTED)  # every fault failed on some seed
