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
        # the tester vehicle drives: it starts at its park place and gets onto every commanded
        # place before the car's next system move begins, never onto the car's edge
        t0 = steps[0]["testers"]["blocker"]
        assert t0["state"] == t0["commanded"] == "park_east"
        moves = [s["testers"]["blocker"]["move"] for s in steps]
        arrivals = [s["testers"]["blocker"]["arrival"] for s in steps]
        moves, arrivals = [m for m in moves if m], [a for a in arrivals if a]
        assert moves and all(m["drivable"] and m["in_time"] for m in moves), moves
        assert len(arrivals) >= len(moves) - 1
        assert all(a["arrived_s"] is not None for a in arrivals), arrivals
        for b in steps:
            assert b["testers"]["blocker"]["state"] != b["sut"]["edge"]
        assert "tester move" not in r["reason"], r["reason"]  # no run event of the tester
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


def test_tester_drives_its_moves_in_time():
    """The tester is driven by SUMO: every commanded move is checked against its limits from
    where it is (TESTER_MAX_SPEED, TESTER_ACCEL) and against the car's time along its edge, and
    at the car's next commit it is on the commanded edge, never sooner than physics allows."""
    from avtest.sim.sumo import route as grounding

    for seed in (2, 3):  # seeds whose car wants n23_n33 after the school zone
        writer = Recorder()
        result = run_case("route_agent", make_sut("component-av", {}, []), seed, writer)
        limits = writer.data["grounding"]["tester_limits"]["blocker"]
        assert limits["max_speed"] == grounding.TESTER_MAX_SPEED
        assert limits["max_accel"] == grounding.TESTER_ACCEL
        testers = [s["testers"]["blocker"] for s in writer.steps]
        moves = [t["move"] for t in testers if t["move"]]
        arrivals = {a["step"]: a for a in (t["arrival"] for t in testers) if a}
        assert moves and moves[0]["from"] == "park_east" and moves[0]["to"] == "n23_n33"
        for m in moves:
            assert m["drivable"] and m["in_time"], m
            assert m["route"][-1] == m["to"]
            assert m["need_s"] >= m["distance_m"] / grounding.TESTER_MAX_SPEED - 1e-6
            assert m["in_time"] == (m["need_s"] <= m["window_s"])
            arrived = arrivals[m["step"]]["arrived_s"]
            assert arrived is not None and arrived >= m["need_s"] - grounding.DT, (m, arrived)
        assert not [e for e in result.events if "tester" in e], result.events
        # the car met the tester on n23_n33 at the junction and went another way
        edges = [s["sut"]["edge"] for s in writer.steps]
        assert "n13_n23" in edges and "n23_n33" not in edges
    # the profile: 0.5 * a * t² from a stand, or a ramp to the top speed and a plateau
    assert abs(grounding.reach_time(10.0, 0.0, 100.0, 5.0) - 2.0) < 1e-9
    assert abs(grounding.reach_time(100.0, 0.0, 10.0, 5.0) - (2 + 90 / 10)) < 1e-9
    assert abs(grounding.reach_time(30.0, 10.0, 10.0, 5.0) - 3.0) < 1e-9


def test_every_move_of_the_tester_is_drivable_within_one_system_move():
    """The agent's transition system is realizable: commanded around its whole loop twice, one
    move per shortest system move (the car at the streets' top speed along a grid edge; two on
    a place of LONG_EDGE or more, which the strategy never leaves sooner), the tester driven
    by SUMO is on every commanded edge before the next command comes."""
    from avtest.sim import networks
    from avtest.sim.sumo import route as grounding
    from avtest.sim.sumo.common import SIM_STEP
    from avtest.sim.sumo.session import SumoSession
    from avtest.synthesis.road_network import LONG_EDGE, read_route_network, synthesize

    net_file = networks.network_path("grid").resolve()
    g = grounding.RouteAgentGrounding.__new__(grounding.RouteAgentGrounding)
    g.rs = synthesize(net_file, "start", "goal", "agent")
    g.net, g.ts, g.events, g.pending = read_route_network(net_file), g.rs.ts, [], None
    g.edge, g.sut_speed = "n13_n23", 13.89  # the window of a 65.6 m grid edge: ~4.7 s
    agent = g.rs.agent.game.agent
    loop = ["park_east"]
    while len(loop) < 2 * len(agent.places) + 1:
        loop.append(next(b for a, b in sorted(agent.moves) if a == loop[-1]))
    window = g.net.lengths[g.edge] / g.sut_speed
    arrivals = []
    with SumoSession(net_file, step_length=SIM_STEP) as sim:
        g._insert_tester(sim)
        sim.step(int(2.0 / SIM_STEP))
        for k, (old, new) in enumerate(zip(loop, loop[1:])):
            check = g._command_tester(sim.ts, old, new, k)
            assert check["drivable"] and check["in_time"], check
            turns = 2 if g.net.lengths[new] >= LONG_EDGE else 1
            t0, arrived = sim.time, None
            while sim.time - t0 < turns * window - 1e-9:
                sim.step()
                if arrived is None and sim.ts.vehicle.getRoadID("blocker") == new:
                    arrived = sim.time - t0
            assert arrived is not None and arrived >= check["need_s"] - SIM_STEP, (new, check)
            arrivals.append(arrived)
    assert not g.events and len(arrivals) == len(loop) - 1 and max(arrivals) < window
