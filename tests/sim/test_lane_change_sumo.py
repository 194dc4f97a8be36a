"""The lane change (Example 3.3) on the real SUMO: testers follow the winning-set + MCTS strategy,
checked from the MCAP log alone."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from avtest.campaign.files import load_campaign
from avtest.campaign.verdict import judge
from avtest.logs.mcap_log import RunLog, RunLogWriter
from avtest.sim import networks
from avtest.sim.cases import SUMO_CASES
from avtest.sim.lane_change import run_lane_change
from avtest.sim.sut import make_sut

from .writers import campaign_log

NET_DIR = networks.network_path("two_lane").parent
REPO = Path(__file__).resolve().parents[2]
LANE_Y = {"road_0": -4.8, "road_1": -1.6}  # the lane centres of networks/two_lane


def _structure():
    return load_campaign(REPO / "campaigns" / "lane_change.toml").tests["merge_between"].structure


def _run(path: Path, seed: int, kind: str = "component-av", faults=()) -> tuple[dict, RunLog]:
    with RunLogWriter(path) as writer:
        trace, track = run_lane_change(
            NET_DIR, make_sut(kind, {}, list(faults)), seed, campaign_log(writer)
        )
        result = judge(_structure(), SUMO_CASES["lane_change"].arena(track), trace)
        writer.verdict(result)
    return result, RunLog.open(path)


def _check_log(log: RunLog) -> None:
    """From the log alone: testers in their commanded cells, positions SUMO's, cells grounded."""
    g = log.meta["grounding"]

    def cell(pos: float) -> int:
        return min(max(math.floor((pos - g["origin"]) / g["cell"]), -1), g["track"] + 1)

    steps = log.steps
    assert [s["k"] for s in steps] == list(range(len(steps)))
    for prev, now in zip(steps, steps[1:]):
        for n in ("t1", "t2"):
            assert now["testers"][n]["cell"] == prev["testers"][n]["commanded"], now["k"]
        assert now["time"] == pytest.approx(prev["time"] + g["round"])
    for s in steps:
        sut = s["sut"]
        assert cell(sut["lane_pos"]) == sut["cell"] == s["labels"]["x_sys"]
        # SUMO's own coordinates: a straight road from x = 0, on its lane's centre line
        assert sut["x"] == pytest.approx(sut["lane_pos"], abs=1e-6)
        assert sut["y"] == pytest.approx(LANE_Y[sut["lane"]], abs=1e-6)
        assert s["labels"]["y_sys"] == (1 if sut["lane"] == g["lanes"]["top"] else 2)
        for n in ("t1", "t2"):
            t = s["testers"][n]
            assert t["lane"] == g["lanes"]["target"]
            assert cell(t["lane_pos"]) == t["cell"] == s["labels"][f"x_{n}"]
            assert t["y"] == pytest.approx(LANE_Y[t["lane"]], abs=1e-6)


def test_fault_free_merges_late_between_the_testers(tmp_path):
    result, log = _run(tmp_path / "a.mcap", 1)
    assert result["verdict"] == "pass", result["reason"]
    _check_log(log)
    assert log.meta["strategy"]["name"] == "mcts"
    steps = log.steps
    merged = next(s for s in steps if s["labels"]["y_sys"] == 2)
    lab = merged["labels"]
    assert lab["x_t1"] + 1 == lab["x_sys"] == lab["x_t2"] - 1  # between the two testers
    assert steps[-1]["game"]["merge_cell"] == lab["x_sys"] == 9  # late: as avtest strategy
    assert all(s["collisions"] == [] for s in steps)
    assert {s["game"]["mode"] for s in steps} <= {"initial", "mcts", "done"}
    # the SUT's positions change as SUMO drives its commanded speeds, not in whole cells
    moves = [b["sut"]["lane_pos"] - a["sut"]["lane_pos"] for a, b in zip(steps, steps[1:])]
    assert any(abs(m - log.meta["grounding"]["cell"]) > 0.1 for m in moves if m > 0)


def test_every_seed_observes_the_objective(tmp_path):
    for seed in range(1, 21):
        result, log = _run(tmp_path / f"s{seed}.mcap", seed)
        assert result["verdict"] == "pass", (seed, result["reason"])
        _check_log(log)


def test_tracker_overshoot_fails_a_guarantee(tmp_path):
    result, log = _run(tmp_path / "o.mcap", 2, faults=["tracker_overshoot"])
    assert result["verdict"] == "fail"
    assert "dyn_sys at step" in result["reason"]
    _check_log(log)


def test_sumo_default_is_judged(tmp_path):
    result, log = _run(tmp_path / "d.mcap", 1, kind="sumo-default")
    assert result["verdict"] in ("pass", "fail", "inconclusive")
    _check_log(log)


def test_same_seed_same_log_bytes(tmp_path):
    _run(tmp_path / "a.mcap", 4)
    _run(tmp_path / "b.mcap", 4)
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()
