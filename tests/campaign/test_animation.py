"""The report's per-run animation: drawn from the log's own scene, playable offline."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from avtest.campaign.animation import animation_html, scene_frames
from avtest.campaign.report import readable
from avtest.campaign.runner import run_campaign
from avtest.logs.mcap_log import RunLog, RunLogWriter
from tests.campaign.conftest import pedestrian_run_log

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def pedestrian_log(tmp_path_factory) -> RunLog:
    return pedestrian_run_log(tmp_path_factory.mktemp("anim") / "run.mcap", 2)


def _data(page: str, ident: str) -> dict:
    match = re.search(rf"window\.avtestAnim\['{ident}'\] = (\{{.*?\}});avtestFrame", page)
    assert match, ident
    return json.loads(match.group(1))


def test_one_frame_per_step_with_the_system_where_its_log_says(pedestrian_log):
    page = animation_html(pedestrian_log, "a1")
    data = _data(page, "a1")
    steps = pedestrian_log.steps
    assert len(data["frames"]) == len(steps) and data["steps"] == [s["k"] for s in steps]
    assert data["times"] == [round(s["time"], 3) for s in steps]
    for frame, step in zip(data["frames"], steps):
        sut = next(b for b in frame if b[2] == 5.0)  # the car's box is 5 m long
        heading = -math.radians(sut[4])  # back from SVG's clockwise degrees, y down
        front = (sut[0] + 2.5 * math.cos(heading), -sut[1] + 2.5 * math.sin(heading))
        assert math.dist(front, (step["sut"]["x"], step["sut"]["y"])) < 0.02
        ped = step["testers"]["ped"]
        assert any(math.dist((b[0], -b[1]), (ped["x"], ped["y"])) < 0.02 for b in frame)


def test_the_page_needs_nothing_from_outside(pedestrian_log):
    page = animation_html(pedestrian_log, "a1")
    assert "http://" not in page and "https://" not in page and " src=" not in page
    assert "<svg" in page and "<polyline" in page  # the road is drawn
    last = len(pedestrian_log.steps) - 1
    assert f"type='range' min='0' max='{last}'" in page


def test_a_log_without_a_scene_has_no_animation(tmp_path):
    path = tmp_path / "bare.mcap"
    with RunLogWriter(path) as w:
        w.meta({"campaign": "c", "test": "t", "seed": 1})
        w.step({"k": 0, "time": 0.0, "labels": {}})
        w.verdict({"verdict": "pass"})
    log = RunLog.open(path)
    assert scene_frames(log) == ([], [], [], []) and animation_html(log, "x") == ""


def test_tester_decisions_read_as_words():
    assert readable({"state": "conflict", "k": 2, "lo": 1.0}) == "conflict (round 2)"
    assert readable({"state": "far", "k": 0}) == "far"
    assert readable({"ped": "cw", "car": "gone"}) == "ped cw, car gone"
    assert readable(["go", "hold"]) == "go, hold"
    assert readable(None) == "–" and readable("cw") == "cw"


def test_the_demo_report_has_one_animation_per_run(tmp_path):
    summary = run_campaign(REPO / "campaigns" / "demo.toml", tmp_path / "out")
    page = (tmp_path / "out" / "report.html").read_text()
    logged = [i for i, r in enumerate(summary["runs"]) if r["log"]]
    assert logged and len(re.findall(r"class='anim'", page)) == len(logged)
    for i in logged:
        steps = RunLog.open(tmp_path / "out" / summary["runs"][i]["log"]).steps
        assert len(_data(page, f"anim{i}")["frames"]) == len(steps)
        assert f"<a href='runs/{Path(summary['runs'][i]['log']).name}'>" in page  # its log
