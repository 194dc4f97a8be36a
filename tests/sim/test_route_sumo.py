"""The route campaigns in SUMO (real libsumo): closures and a tester vehicle route component-av
through the school and work zones of the grid network; without them it misses them."""

from __future__ import annotations

from pathlib import Path

import pytest

from avtest.campaign.runner import run_campaign
from avtest.campaign.verdict import judge
from avtest.logs.mcap_log import RunLog, RunLogWriter
from avtest.scenarios import route
from avtest.sim.groundings import run_case
from avtest.sim.systems import make_sut

from .writers import Recorder, campaign_log

ROOT = Path(__file__).resolve().parents[2]
SCHOOL, WORK = "n11_n12", "n22_n32"


def _edges(log: RunLog) -> list[str]:
    out: list[str] = []
    for s in log.steps:
        e = s["sut"]["edge"]
        if not out or out[-1] != e:
            out.append(e)
    return out


@pytest.fixture(scope="module", params=["static", "reactive", "agent"])
def campaign(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(f"route_{request.param}") / "out"
    summary = run_campaign(ROOT / "campaigns" / f"route_{request.param}.toml", out=out)
    return request.param, summary


def test_every_run_passes_through_both_zones_to_the_goal(campaign):
    mode, summary = campaign
    assert [r["verdict"] for r in summary["runs"]] == ["pass"] * 5
    blocked_by_tester = 0
    for r in summary["runs"]:
        log = RunLog.open(r["log"])
        assert log.meta["case"] == f"route_{mode}" and log.meta["network"] == "grid"
        assert log.meta["strategy"]["kind"] == ("agent" if mode == "agent" else "flow")
        assert log.meta["certificate"]["holds"]
        edges = _edges(log)
        assert edges[0] == "start" and edges[-1] == "goal"
        assert edges.index(SCHOOL) < len(edges) - 1 - edges[::-1].index(WORK)
        steps = log.steps
        for a, b in zip(steps, steps[1:]):  # never through a connection closed at the time
            move = [a["sut"]["edge"], b["sut"]["edge"]]
            assert move[0] == move[1] or move not in a["closures"], (r["seed"], move)
        if mode != "agent":
            assert all(s["testers"] == {} for s in steps)
            # the closures out of the SUT's edge are realized on the network (lane permissions)
            first = steps[0]
            assert first["closures"] and all(
                f"{t}_0" in first["realized"] for s, t in first["closures"] if s == "start"
            )
            continue
        # the tester vehicle stands where the GR(1) strategy commanded it one step before
        t0 = steps[0]["testers"]["blocker"]
        assert t0["state"] == t0["commanded"] == "park_east"
        for a, b in zip(steps, steps[1:]):
            assert b["testers"]["blocker"]["state"] == a["testers"]["blocker"]["commanded"]
            assert b["testers"]["blocker"]["state"] != b["sut"]["edge"]
        blocked_by_tester += any(
            s["testers"]["blocker"]["state"] == "n23_n33"
            and s["sut"]["edge"] in ("n13_n23", "n22_n23")
            for s in steps
        )
    if mode == "agent":
        assert blocked_by_tester >= 2  # seeds whose route wanted n23_n33 before the work zone


def test_without_closures_the_objective_is_missed():
    """The obstacles matter: the same SUT and seeds without closures or tester."""
    structure = route.unit_tests()["zones"]
    verdicts = []
    for mode in ("static", "agent"):
        for seed in (1, 2, 3, 4, 5):
            writer = Recorder()
            result = run_case(
                f"route_{mode}", make_sut("component-av", {}, []), seed, writer, closures=False
            )
            trace = result.trace
            assert trace[-1]["goal"] and all(s["closures"] == [] for s in writer.steps)
            verdicts.append(judge(structure, route.arena(f"route_{mode}"), trace)["verdict"])
    assert "inconclusive" in verdicts and "fail" not in verdicts
    assert verdicts.count("inconclusive") >= 4


def test_same_seed_gives_identical_log_bytes(tmp_path):
    logs = []
    for name in ("a", "b"):
        with RunLogWriter(tmp_path / f"{name}.mcap") as writer:
            run_case("route_agent", make_sut("component-av", {}, []), 4, campaign_log(writer))
            writer.verdict({"verdict": "pass"})
        logs.append((tmp_path / f"{name}.mcap").read_bytes())
    assert logs[0] == logs[1]
    log = RunLog.open(tmp_path / "a.mcap")
    assert log.components["planner"] and log.components["perception"]


def test_route_map_draws_closures_and_path(campaign):
    from avtest.campaign.report import run_map_png

    _, summary = campaign
    png = run_map_png(RunLog.open(summary["runs"][0]["log"]))
    assert png and png.startswith(b"\x89PNG")


def test_seeds_sample_the_scenario_and_give_distinct_runs():
    """Each seed draws where the car starts, its top speed and (sumo-default) SUMO's sigma: the
    logged car starts there and never drives faster; 30 seeds give >= 10 distinct runs."""
    for case, sut in (("route_static", "sumo-default"), ("route_agent", "component-av")):
        runs = set()
        for seed in range(1, 31):
            writer = Recorder()
            result = run_case(case, make_sut(sut, {}, []), seed, writer)
            sc = result.scenario
            assert writer.data["scenario"] == sc
            assert set(sc) == {"sut_depart", "sut_speed", "sigma"}
            first = writer.steps[0]["sut"]
            assert first["edge"] == "start" and abs(first["lane_pos"] - sc["sut_depart"]) < 0.1
            assert max(s["sut"]["speed"] for s in writer.steps) <= sc["sut_speed"] + 1e-6
            path = tuple((round(s["sut"]["x"], 3), round(s["sut"]["y"], 3)) for s in writer.steps)
            runs.add((tuple(sorted(sc.items())), path))
        assert len(runs) >= 10, (case, len(runs))


def test_tester_moves_are_checked_against_driving_limits():
    """Every commanded tester move is checked against a tester that drives on the network's
    connections within TESTER_MAX_SPEED / ACCEL / DECEL; the move out of the dead-end park spur
    has no drivable route and is a run event, as is a move that matters but is not in time."""
    from avtest.sim.sumo import route as grounding

    writer = Recorder()
    result = run_case("route_agent", make_sut("component-av", {}, []), 2, writer)
    limits = writer.data["grounding"]["tester"]["drive_check"]
    assert limits["max_speed"] == grounding.TESTER_MAX_SPEED
    moves = [s["testers"]["blocker"]["move"] for s in writer.steps]
    moves = [m for m in moves if m is not None]
    assert moves and moves[0]["from"] == "park_east" and not moves[0]["drivable"]
    for m in moves:
        if m["drivable"]:
            assert m["route"][0] == m["from"] and m["route"][-1] == m["to"]
            assert m["need_s"] >= m["distance_m"] / grounding.TESTER_MAX_SPEED - 1e-6
            assert m["in_time"] == (m["need_s"] <= m["window_s"])
        late = not m["drivable"] or (m["matters"] and not m["in_time"])
        said = [e for e in result.events if e.startswith(f"step {m['step']}: tester move")]
        assert bool(said) == late, (m, result.events)
    # the profile: 0.5 * a * t² up and down, or a plateau at the top speed
    t = grounding.drive_time(10.0, 100.0, 5.0, 5.0)
    assert abs(t - 2 * (2 * 5.0 / 5.0) ** 0.5) < 1e-9
    assert abs(grounding.drive_time(100.0, 10.0, 5.0, 5.0) - (2 + 2 + 80 / 10)) < 1e-9
