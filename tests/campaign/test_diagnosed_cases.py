"""The lane change and the left turn have system files: every fail of component-av in their
campaigns names the component to blame (Chapter 5), with the monitor's failing step kept."""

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
        assert d["monitor_step"] is not None and d["step"] <= d["monitor_step"]
        assert (tmp_path / "out" / d["report"]).is_file()
