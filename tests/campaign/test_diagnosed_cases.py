"""The lane change and the left turn have system files: every fail of component-av in their
campaigns names the component to blame (Chapter 5), for the failure the monitor reported: at its
step, at the onset of the violation that step belongs to, or where that failure rests on (before
it for a state formula, after it for an obligation), and the summary says which and how far."""

from __future__ import annotations

from pathlib import Path

import pytest

from avtest.campaign.runner import run_campaign

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize(
    "campaign, seed, fault, blamed",
    [
        ("lane_change", 1, "tracker_overshoot", ["tracker"]),
        ("left_turn", 5, "planner_ignores_pedestrians", ["planner"]),  # the pedestrian first
    ],
)
def test_every_component_av_fail_is_diagnosed(tmp_path, campaign, seed, fault, blamed):
    summary = run_campaign(REPO / "campaigns" / f"{campaign}.toml", tmp_path / "out", seed=seed)
    fails = [r for r in summary["runs"] if r["verdict"] == "fail" and r["sut"] == "component-av"]
    assert [r["faults"] for r in fails] == [[fault]]
    for r in fails:
        d = r["diagnosis"]
        assert d["blamed"] == blamed, d
        _examined_at_the_monitors_step(r)
        assert (tmp_path / "out" / d["report"]).is_file()


def _examined_at_the_monitors_step(r: dict) -> None:
    d = r["diagnosis"]
    failed = [m for m in r["monitors"] if m["role"] == "guarantee" and not m["holds"]]
    assert d["monitor_step"] == failed[0]["step"] is not None
    if d["step"] == d["monitor_step"]:
        assert d["examined"] == "the monitor's step"
        return
    # the components show it some steps apart, on the side the failure rests on, and the
    # summary says how many
    gap = d["step"] - d["monitor_step"]
    side = "after" if gap > 0 else "before"
    unit = "steps" if abs(gap) > 1 else "step"
    assert d["examined"].startswith(f"{abs(gap)} {unit} {side} the monitor's"), d
    if "onset" in d["examined"]:  # violated at the monitor's step, and since this step
        assert side == "before"
    else:
        expected = "after" if failed[0]["rests_on"] == "suffix" else "before"
        assert side == expected or "nearest" in d["examined"], (failed[0], d)


FAULTS = """
[campaign]
name = "faults"
seeds = [2, 5]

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
        _examined_at_the_monitors_step(r)
    assert failed == set(EXPECTED)  # every fault failed on some seed
