"""The report's run figures as SVG: round ticks, and charts and maps that say what the log says."""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from avtest.campaign.figures import nice_ticks, speed_chart_svg, track_map_svg
from avtest.campaign.figures import tester_changes as changes_of
from avtest.campaign.report import run_figures_html
from avtest.logs.mcap_log import RunLog, RunLogWriter
from tests.campaign.conftest import pedestrian_run_log

SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def pedestrian_log(tmp_path_factory) -> RunLog:
    return pedestrian_run_log(tmp_path_factory.mktemp("figures") / "run.mcap", 3)


@settings(max_examples=300, deadline=None)
@given(
    st.floats(-1e6, 1e6, allow_nan=False),
    st.floats(1e-3, 1e6, allow_nan=False),
    st.integers(2, 8),
)
def test_ticks_are_round_evenly_spaced_and_cover_the_range(low, span, count):
    high = low + span
    ticks = nice_ticks(low, high, count)
    assert ticks and all(low - 1e-6 * span <= t <= high + 1e-6 * span for t in ticks)
    if len(ticks) >= 2:
        steps = {round(b - a, 9) for a, b in zip(ticks, ticks[1:])}
        step = ticks[1] - ticks[0]
        assert max(steps) - min(steps) <= 1e-3 * step
        mantissa = step / 10 ** math.floor(math.log10(step))
        assert min(abs(mantissa - m) for m in (1, 2, 5, 10)) < 1e-3
        # at most one step short of the range at either end, about count ticks
        assert ticks[0] - low < step * (1 + 1e-9) and high - ticks[-1] < step * (1 + 1e-9)
        assert len(ticks) <= 2 * count + 1


def _numbers(points: str) -> list[tuple[float, float]]:
    return [tuple(map(float, p.split(","))) for p in points.split()]


def test_the_chart_draws_every_step_and_marks_each_tester_action(pedestrian_log):
    svg = speed_chart_svg(pedestrian_log)
    root = ET.fromstring(svg)  # well-formed SVG
    lines = root.findall(f"{SVG}polyline")
    assert len(lines) == 2  # position and speed
    steps = pedestrian_log.steps
    for line in lines:
        points = _numbers(line.get("points"))
        assert len(points) == len(steps)
        xs = [x for x, _ in points]
        assert xs == sorted(xs)
    # the speed line goes down where the speed goes down (SVG's y grows downwards)
    speed = [s["sut"]["speed"] for s in steps]
    ys = [y for _, y in _numbers(lines[1].get("points"))]
    for (v0, v1), (y0, y1) in zip(zip(speed, speed[1:]), zip(ys, ys[1:])):
        if v1 > v0 + 1e-6:
            assert y1 < y0
        if v1 < v0 - 1e-6:
            assert y1 > y0
    changes = changes_of(steps)
    states = [tuple(sorted((n, t["state"]) for n, t in s["testers"].items())) for s in steps]
    assert changes == [
        s["time"] for s, a, b in zip(steps[1:], states, states[1:]) if a != b
    ]  # the same steps, found directly
    dashed = [e for e in root.iter(f"{SVG}line") if e.get("stroke-dasharray")]
    assert len(dashed) == 2 * len(changes) and changes  # in both panels; the tester acted
    assert "crossing" in svg and "tester acts" in svg


def test_the_map_has_the_road_and_every_actors_positions(pedestrian_log):
    svg = track_map_svg(pedestrian_log)
    root = ET.fromstring(svg)
    circles = root.findall(f"{SVG}circle")
    steps = pedestrian_log.steps
    with_ped = sum("x" in s["testers"]["ped"] for s in steps)
    assert len(circles) == len(steps) + with_ped
    # a dot where the log says the car was (SVG's y is the map's -y)
    for c, s in zip(circles, steps):
        assert float(c.get("cx")) == pytest.approx(s["sut"]["x"], abs=0.01)
        assert float(c.get("cy")) == pytest.approx(-s["sut"]["y"], abs=0.01)
    # early dots dark, late ones light (viridis)
    first, last = circles[0].get("fill"), circles[len(steps) - 1].get("fill")
    assert first == "#440154" and last == "#fde725"
    road = [p for p in root.findall(f"{SVG}polyline") if float(p.get("stroke-width")) >= 1.0]
    assert road  # lanes and sidewalks from the scene
    # the junction areas, filled, as the scene's triangle lists give them
    scene_triangles = sum(
        len(t["points"]) // 3
        for m in pedestrian_log.messages("/avtest/scene")
        for e in m["entities"]
        if e["id"] == "road"
        for t in e["triangles"]
    )
    assert 0 < len(root.findall(f"{SVG}polygon")) <= scene_triangles
    assert {t.text for t in root.iter(f"{SVG}text")} >= {"SUT", "ped"}


def test_a_log_without_steps_or_scene_has_no_svg_figure(tmp_path):
    path = tmp_path / "empty.mcap"
    writer = RunLogWriter(path)
    writer.meta({"campaign": "c", "test": "t", "seed": 1})
    writer.verdict({"verdict": "error"})
    writer.close()
    log = RunLog.open(path)
    assert speed_chart_svg(log) is None and track_map_svg(log) is None
    assert run_figures_html(log) == ""


def test_the_report_figures_are_inline_svg(pedestrian_log):
    page = run_figures_html(pedestrian_log)
    assert page.count("<svg") == 2 and "data:image/png" not in page
    assert not re.search(r"nan|inf", page.replace("infinity", ""))
