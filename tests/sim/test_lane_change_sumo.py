"""The lane change (Example 3.3) on the real SUMO: testers follow the winning-set + MCTS strategy,
checked from the MCAP log alone."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from avtest.campaign.files import load_campaign
from avtest.campaign.verdict import judge
from avtest.errors import SpecError
from avtest.logs.mcap_log import RunLog, RunLogWriter
from avtest.sim.groundings import run_case
from avtest.sim.systems import make_sut

from .writers import campaign_log

REPO = Path(__file__).resolve().parents[2]
LANE_Y = {"road_0": -4.8, "road_1": -1.6}  # the lane centres of networks/two_lane


def _structure():
    return load_campaign(REPO / "campaigns" / "lane_change.toml").tests["merge_between"].structure


def _run(path: Path, seed: int, kind: str = "component-av", faults=()) -> tuple[dict, RunLog]:
    with RunLogWriter(path) as writer:
        run = run_case("lane_change", make_sut(kind, {}, list(faults)), seed, campaign_log(writer))
        result = judge(_structure(), run.arena, run.trace)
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


def test_track_and_rollouts_are_options(tmp_path):
    sut = make_sut("component-av", {}, [])
    with RunLogWriter(tmp_path / "t.mcap") as writer:
        run = run_case("lane_change", sut, 3, campaign_log(writer), track=8, rollouts=50)
    log = RunLog.open(tmp_path / "t.mcap")
    assert log.meta["grounding"]["track"] == 8 and log.meta["strategy"]["rollouts"] == 50
    assert log.meta["strategy"]["game"] == "lane_change_game(8)"
    assert max(s["x_sys"] for s in run.trace) <= 9  # the arena's cells end at track + 1
    assert run.arena.variables["x_sys"].hi == 9
    _check_log(log)


def test_an_unknown_strategy_or_track_is_refused():
    with pytest.raises(SpecError, match="no tester strategy 'random'"):
        run_case("lane_change", make_sut("component-av", {}, []), 1, None, strategy="random")
    with pytest.raises(SpecError, match="track must be between"):
        run_case("lane_change", make_sut("component-av", {}, []), 1, None, track=2)
