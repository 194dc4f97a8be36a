"""The lane change (Example 3.3) on the real SUMO: testers follow the winning-set + MCTS strategy,
checked from the MCAP log alone; the verdict reads the cars' geometry, not the cells."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from avtest.campaign.files import load_campaign
from avtest.campaign.verdict import judge
from avtest.errors import SpecError
from avtest.logs.mcap_log import RunLog, RunLogWriter
from avtest.scenarios import case
from avtest.sim.groundings import run_case
from avtest.sim.sumo.lane_change import neighbours
from avtest.sim.sut import Command, Observation
from avtest.sim.systems import make_sut

from .writers import campaign_log

REPO = Path(__file__).resolve().parents[2]
LANE_Y = {"road_0": -4.8, "road_1": -1.6}  # the lane centres of networks/two_lane


def _structure():
    return load_campaign(REPO / "campaigns" / "lane_change.toml").tests["merge_between"].structure


class CutIn:
    """A system that merges into the target lane at its first step in the merge zone, whatever
    the testers do (it cruises at the zone's speed)."""

    name = "cut-in"

    def act(self, obs: Observation) -> Command:
        view = obs.view
        return Command(view.cruise, False, lane=2 if view.cell >= 0 else view.lane)

    def components(self) -> dict:
        return {}


def _run(path: Path, seed: int, kind="component-av", faults=()) -> tuple[dict, RunLog]:
    sut = make_sut(kind, {}, list(faults)) if isinstance(kind, str) else kind
    with RunLogWriter(path) as writer:
        run = run_case("lane_change", sut, seed, campaign_log(writer))
        result = judge(_structure(), run.arena, run.trace)
        writer.verdict(result)
    return result, RunLog.open(path)


def _check_log(log: RunLog) -> None:
    """From the log alone: testers in their commanded cells, positions SUMO's, cells grounded,
    the geometric labels those of the logged positions, the testers within their limits."""
    g = log.meta["grounding"]
    _check_geometry(log)
    _check_tester_limits(log)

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


def _check_geometry(log: RunLog) -> None:
    """The labels the verdict reads are the bumpers' of the logged states."""
    length = log.meta["grounding"]["car_length"]
    for s in log.steps:
        near = neighbours(s["sut"], s["testers"], length)
        lab = s["labels"]
        assert (lab["follower"], lab["leader"]) == (near.follower, near.leader), s["k"]
        assert s["geometry"]["overlap"] == list(near.overlap)
        assert lab["fast"] == (s["sut"]["max_speed"] > log.meta["grounding"]["cruise"] + 0.05)
        if lab["y_sys"] == 1:
            assert lab["follower"] == lab["leader"] == "none"


def _check_tester_limits(log: RunLog) -> None:
    """Every step: each tester's speed and acceleration (logged SUMO step by SUMO step) within
    its declared limits, and the logged range holds the step's mean acceleration."""
    g = log.meta["grounding"]
    limits, tol = g["tester_limits"], g["tolerance"]
    steps = log.steps
    for prev, now in zip(steps, steps[1:]):
        for n in ("t1", "t2"):
            lim = limits[n]
            assert lim["max_speed"] == g["cruise"] and lim["max_accel"] > 0 < lim["max_decel"]
            t = now["testers"][n]
            assert 0.0 <= t["speed"] <= t["max_speed"] <= lim["max_speed"] + tol, (now["k"], n)
            assert -lim["max_decel"] - tol <= t["accel_min"]
            assert t["accel_min"] <= t["accel_max"] <= lim["max_accel"] + tol
            mean = (t["speed"] - prev["testers"][n]["speed"]) / g["round"]
            assert t["accel_min"] - 1e-6 <= mean <= t["accel_max"] + 1e-6, (now["k"], n)
        assert now["labels"]["testers_ok"]


def test_fault_free_merges_late_between_the_testers(tmp_path):
    result, log = _run(tmp_path / "a.mcap", 1)
    assert result["verdict"] == "pass", result["reason"]
    _check_log(log)
    assert log.meta["strategy"]["name"] == "mcts"
    steps = log.steps
    merged = next(s for s in steps if s["labels"]["y_sys"] == 2)
    lab = merged["labels"]
    assert (lab["follower"], lab["leader"]) == ("t1", "t2")  # between the two testers
    assert lab["x_t1"] + 1 == lab["x_sys"] == lab["x_t2"] - 1  # as the strategy planned
    assert steps[-1]["game"]["merge_cell"] == lab["x_sys"] == 9  # late: as avtest strategy
    assert all(s["collisions"] == [] for s in steps)
    assert {s["game"]["mode"] for s in steps} <= {"initial", "mcts", "done"}
    # the SUT's positions change as SUMO drives its commanded speeds, not in whole cells
    moves = [b["sut"]["lane_pos"] - a["sut"]["lane_pos"] for a, b in zip(steps, steps[1:])]
    assert any(abs(m - log.meta["grounding"]["cell"]) > 0.1 for m in moves if m > 0)


def test_every_seed_observes_the_objective(tmp_path):
    scenarios, paths = set(), set()
    for seed in range(1, 21):
        result, log = _run(tmp_path / f"s{seed}.mcap", seed)
        assert result["verdict"] == "pass", (seed, result["reason"])
        _check_log(log)
        assert log.meta["scenario"] == case("lane_change").sample(seed)
        scenarios.add(tuple(sorted(log.meta["scenario"].items())))
        paths.add(tuple(s["sut"]["lane_pos"] for s in log.steps))
    assert len(scenarios) == len(paths) == 20  # each seed its own scenario and its own run


def test_the_scenario_is_sampled_within_its_ranges():
    lane = case("lane_change")
    runs = [lane.sample(seed) for seed in range(1, 31)]
    assert len({tuple(sorted(r.items())) for r in runs}) >= 10
    for r in runs:
        assert 6.0 <= r["cruise"] <= 7.5 and 2.5 <= r["sut_offset"] <= 5.0
        assert 0.5 <= r["t1_lag"] <= 2.0 and 0.0 <= r["t2_lead"] <= 0.5


def test_tracker_overshoot_fails_a_guarantee(tmp_path):
    result, log = _run(tmp_path / "o.mcap", 2, faults=["tracker_overshoot"])
    assert result["verdict"] == "fail"
    assert "dyn_sys at step" in result["reason"]
    _check_log(log)
    # the reason: the planner plans the zone's pace, the tracker drives faster (from step 0 on)
    cruise = log.meta["grounding"]["cruise"]
    (dyn,) = [m for m in result["monitors"] if m["formula"] == "dyn_sys"]
    assert dyn["step"] == 1 and not log.steps[0]["labels"]["fast"]
    assert log.steps[1]["labels"]["fast"] and log.steps[1]["sut"]["max_speed"] > cruise + 1.0
    planner = log.messages("/avtest/component/planner")[0]
    tracker = log.messages("/avtest/component/tracker")[0]
    assert planner["outputs"]["target_speed"] <= cruise < tracker["outputs"]["speed"]


def test_a_system_that_merges_into_a_tester_fails(tmp_path):
    result, log = _run(tmp_path / "c.mcap", 1, kind=CutIn())
    assert result["verdict"] == "fail" and "dyn_sys at step" in result["reason"]
    (dyn,) = [m for m in result["monitors"] if m["formula"] == "dyn_sys"]
    merged = next(s for s in log.steps if s["labels"]["y_sys"] == 2)
    assert dyn["step"] == merged["k"]  # at the step it merged, not before
    assert merged["labels"]["blame"] == "sys" and not merged["labels"]["fast"]
    assert merged["geometry"]["overlap"] or merged["collisions"]  # its footprint on a tester's
    assert all(s["labels"]["blame"] != "test" for s in log.steps)  # never the testers' fault
    _check_geometry(log)


def test_neighbours_are_read_from_the_bumpers():
    ego = {"lane": "road_0", "lane_pos": 50.0}
    t = {"t1": {"lane": "road_0", "lane_pos": 44.0}, "t2": {"lane": "road_0", "lane_pos": 60.0}}
    near = neighbours(ego, t)
    assert (near.follower, near.leader, near.overlap) == ("t1", "t2", ())
    assert near.gap_behind == pytest.approx(1.0) and near.gap_ahead == pytest.approx(5.0)
    t["t1"]["lane_pos"] = 46.0  # 4 m apart, one cell: their footprints overlap
    assert neighbours(ego, t).overlap == ("t1",) and neighbours(ego, t).follower == "none"
    top = neighbours({"lane": "road_1", "lane_pos": 50.0}, t)
    assert (top.follower, top.leader, top.overlap) == ("none", "none", ())


def test_sumo_default_merges_between_the_testers(tmp_path):
    """SUMO's own driver, asked to merge once in the zone, merges sideways by its gap rules: a
    pass on every seed, judged on geometry (the old cells had it share a 14 m cell with a
    tester 4.9 m ahead and failed dyn_sys at step 1)."""
    for seed in range(1, 11):
        result, log = _run(tmp_path / f"d{seed}.mcap", seed, kind="sumo-default")
        assert result["verdict"] == "pass", (seed, result["reason"])
        _check_log(log)
        steps = log.steps
        assert all("lane" not in s["command"] for s in steps)  # its own
        merged = next(s for s in steps if s["labels"]["y_sys"] == 2)
        assert (merged["labels"]["follower"], merged["labels"]["leader"]) == ("t1", "t2")
        assert merged["geometry"]["gap_behind"] >= 0.5 and merged["geometry"]["gap_ahead"] >= 0.5
        assert all(s["collisions"] == [] and s["labels"]["blame"] == "none" for s in steps)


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


def _testers_commanded(path: Path, structure) -> list:
    with RunLogWriter(path) as writer:
        run_case(
            "lane_change", make_sut("component-av", {}, []), 1, campaign_log(writer),
            structure=structure,
        )  # fmt: skip
    return [
        tuple(s["testers"][x]["commanded"] for x in ("t1", "t2")) for s in RunLog.open(path).steps
    ]


def test_the_testers_play_the_runs_own_objective(tmp_path):
    """An inline objective (merge at cell 3) gives other tester decisions than Eq. 3.9's; one
    the game cannot force from the start is refused before the run (Infeasible)."""
    from avtest.contracts.algebra import Contract
    from avtest.contracts.structure import TestStructure
    from avtest.errors import Infeasible

    default = _structure()
    early = TestStructure(Contract("true", "F (y_sys = 2 & x_sys = 3)"), default.system, "early")
    between = _testers_commanded(tmp_path / "between.mcap", default)
    at_three = _testers_commanded(tmp_path / "early.mcap", early)
    assert between != at_three
    assert at_three[1] == at_three[0]  # the testers hold back to leave cell 3 free in time
    stuck = TestStructure(Contract("true", "F (y_sys = 2 & x_sys = 0)"), default.system, "stuck")
    with pytest.raises(Infeasible, match="no tester strategy forces"):
        _testers_commanded(tmp_path / "stuck.mcap", stuck)
