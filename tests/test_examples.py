"""examples/: a user's own system under test, run through a campaign as the README shows."""

from __future__ import annotations

import json
from pathlib import Path

from avtest.cli import main
from avtest.logs.mcap_log import RunLog

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_the_cautious_driver_passes_its_campaign(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["run", str(EXAMPLES / "cautious_driver.toml"), "--out", str(out), "--seed", "1"])
    summary = json.loads((out / "summary.json").read_text())
    assert code == 0, [r["reason"] for r in summary["runs"]]
    assert [r["verdict"] for r in summary["runs"]] == ["pass", "pass"]
    assert {r["sut"] for r in summary["runs"]} == {"cautious_driver.py:CautiousDriver"}
    reasons = set()
    for r in summary["runs"]:
        log = RunLog.open(out / r["log"])
        reasons |= {c["outputs"]["reason"] for c in log.components["planner"]}
    assert {"obstacle", "stop line", "cruise"} <= reasons  # it reacted to both situations


def test_a_driver_that_stops_on_the_crossing_fails_the_pedestrian_test(tmp_path, capsys):
    campaign = tmp_path / "weak.toml"
    campaign.write_text(
        (EXAMPLES / "cautious_driver.toml")
        .read_text()
        .replace('"cautious_driver.py', f'"{EXAMPLES}/cautious_driver.py')
        .replace("margin = 1.0", "margin = -4.0")  # it stops 4 m past the stop point
    )
    out = tmp_path / "out"
    code = main(["run", str(campaign), "--out", str(out), "--seed", "1"])
    summary = json.loads((out / "summary.json").read_text())
    assert code == 1
    assert summary["runs"][0]["verdict"] == "fail"
    assert "stop_cw" in summary["runs"][0]["reason"]


def test_a_module_next_to_the_campaign_is_found_without_pythonpath(tmp_path, monkeypatch):
    """``sut = "cautious_driver:CautiousDriver"``: the module beside the campaign file is found
    from any folder (no PYTHONPATH), in planning and in the run's own process."""
    folder = tmp_path / "mine"
    folder.mkdir()
    module = "my_cautious_driver"  # a name no other test imports
    (folder / f"{module}.py").write_text((EXAMPLES / "cautious_driver.py").read_text())
    (folder / "c.toml").write_text(
        (EXAMPLES / "cautious_driver.toml")
        .read_text()
        .replace('"cautious_driver.py:CautiousDriver"', f'"{module}:CautiousDriver"')
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    code = main(["run", str(folder / "c.toml"), "--out", "out", "--seed", "1"])
    summary = json.loads((elsewhere / "out" / "summary.json").read_text())
    assert code == 0, [r["reason"] for r in summary["runs"]]
    assert {r["sut"] for r in summary["runs"]} == {f"{module}:CautiousDriver"}
