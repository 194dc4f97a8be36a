"""Example 3.4 in SUMO (issue #8): the left turn at the all-way stop of four_way, checked from the
MCAP logs alone: the testers are driven by SUMO's physics within their declared limits (no jump
between steps) and read back in the cells the strategy commanded, the system's positions are
SUMO's, and the two waits of Prop. 3.3's refinement are seen on their own."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from avtest.campaign.files import load_campaign
from avtest.campaign.plan import plan_campaign
from avtest.campaign.runner import run_campaign
from avtest.campaign.verdict import judge
from avtest.logic.monitor import positions
from avtest.logs.mcap_log import RunLog, RunLogWriter
from avtest.scenarios import left_turn as lt
from avtest.sim import networks
from avtest.sim.groundings import run_case
from avtest.sim.left_turn_planner import MIN_STOP
from avtest.sim.sumo.left_turn import (
    CAR_MAX_ACCEL,
    CAR_MAX_DECEL,
    CAR_MAX_SPEED,
    DT,
    PED_MAX_SPEED,
    ROUND_STEPS,
    cells_of,
    left_turn_places,
)
from avtest.sim.sumo.places import RoadNetwork
from avtest.sim.systems import make_sut

from .writers import Recorder, campaign_log, round_starts

REPO = Path(__file__).resolve().parents[2]

ROOT = Path(__file__).resolve().parents[2]
CAMPAIGN = ROOT / "campaigns" / "left_turn.toml"
NET_DIR = networks.network_path("four_way").parent


@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> dict:
    """The campaign with seed 5 (the pedestrian crosses first): fault-free component-av, the
    faulty planner, sumo-default."""
    return run_campaign(CAMPAIGN, out=tmp_path_factory.mktemp("left_turn") / "out", seed=5)


def _cell_table(meta: dict) -> dict[str, dict[tuple[str, int], dict]]:
    return {
        name: {(c["state"], c["k"]): c for c in cells}
        for name, cells in meta["grounding"]["cells"].items()
    }


def test_fault_free_passes_and_waits_for_each_tester_on_its_own(campaign):
    run = campaign["runs"][0]
    assert (run["sut"], run["faults"], run["strategy"]) == ("component-av", [], "mcts")
    assert run["verdict"] == "pass", run["reason"]
    # the run used the refined composition (Prop. 3.3), not the parallel one
    assert "wait_car & !wait_ped" in str(run["objective"])
    log = RunLog.open(run["log"])
    trace = [s["labels"] for s in log.steps]
    arena = lt.arena()
    car = positions(arena.expand(lt.WAIT_CAR_ONLY), trace)
    ped = positions(arena.expand(lt.WAIT_PED_ONLY), trace)
    car_steps = [k for k, ok in enumerate(car) if ok]
    ped_steps = [k for k, ok in enumerate(ped) if ok]
    assert car_steps and ped_steps and not set(car_steps) & set(ped_steps)
    assert all(s["labels"]["sys"] == "wait" for s in log.steps if s["k"] in car_steps + ped_steps)
    assert positions(arena.expand(lt.OBJECTIVE), trace)[0]


def test_the_faulty_planner_drives_off_while_the_pedestrian_crosses(campaign):
    run = campaign["runs"][1]
    assert run["faults"] == ["planner_ignores_pedestrians"]
    assert run["verdict"] == "fail"
    assert "G yield at step" in run["reason"]
    step = next(m["step"] for m in run["monitors"] if m["formula"] == "G yield")
    log = RunLog.open(run["log"])
    s = log.steps[step]
    assert s["labels"]["sys"] == "turn" and s["labels"]["ped"] == "crossing"
    # on geometry: blind to the pedestrian, it drives off and its front bumper reaches the path
    # of the tester car, which still stands at its line (the safety layer stops it short of
    # the crossing later)
    assert (
        s["sut"]["position"] >= log.meta["grounding"]["car_entry"] and s["labels"]["car"] == "far"
    )
    assert 0.0 <= s["testers"]["ped"]["along"] < log.meta["grounding"]["cells"]["ped"][-1]["lo"]


def test_sumo_default_yields_to_the_car_that_reached_the_stop_first(campaign):
    """Seed 5: the pedestrian crosses first while the tester car, at the all-way stop before
    the system, stands at its line. SUMO's driver holds it there (it keeps its right of way),
    so SUMO's own driver waits for it too and passes (a car held by a speed command was
    invisible to it: it drove through the car's path)."""
    run = campaign["runs"][2]
    assert run["sut"] == "sumo-default" and run["verdict"] == "pass", run["reason"]
    log = RunLog.open(run["log"])
    assert all(s["command"]["speed"] is None for s in log.steps)  # SUMO's driver drives the ego
    geometry = log.meta["grounding"]
    held = [
        s
        for s in log.steps
        if s["labels"]["sys"] == "wait" and s["testers"]["car"]["commanded"]["state"] == "far"
    ]
    assert any(s["labels"]["ped"] == "crossing" for s in held)  # the pedestrian alone first
    for s in held:  # the car stands at its line, the system short of its path
        car = s["testers"]["car"]
        assert car["speed"] == 0.0 and car["lane"] == geometry["car_lanes"][0]
        assert s["sut"]["position"] < geometry["car_entry"]
    assert not any(s["sumo_collisions"] for s in log.steps)


def test_sumo_default_yields_inside_the_junction_and_passes(tmp_path):
    """Seed 1: the car crosses first. SUMO's driver creeps past its stop line while the car
    crosses and waits for the pedestrian inside the junction, short of both paths: that is
    waiting (geometry, not the stop line), and the run passes."""
    campaign = tmp_path / "sumo_default.toml"
    campaign.write_text(
        '[campaign]\nname = "lt"\nnetwork = "four_way"\nseeds = [1]\n'
        '[sut]\nkind = "sumo-default"\n'
        '[tests]\nc = { case = "left_turn", unit = "wait_car" }\n'
        'p = { case = "left_turn", unit = "wait_ped" }\n'
        '[[run]]\ncompose = ["c", "p"]\n'
    )
    summary = run_campaign(campaign, out=tmp_path / "out")
    (run,) = summary["runs"]
    assert run["verdict"] == "pass", run["reason"]
    log = RunLog.open(run["log"])
    geometry = log.meta["grounding"]
    creeping = [
        s
        for s in log.steps
        if s["labels"]["sys"] == "wait" and s["sut"]["position"] > geometry["stop_line"] + 1.0
    ]
    assert creeping and all(s["sut"]["position"] < geometry["ped_entry"] for s in creeping)
    assert any(s["labels"]["car"] == "conflict" for s in creeping)
    assert any(s["labels"]["ped"] == "crossing" for s in creeping)


def test_testers_are_read_back_in_their_cells_and_the_sut_is_sumos(campaign):
    import sumolib
    from sumolib.geomhelper import positionAtShapeOffset

    net = sumolib.net.readNet(str(NET_DIR / "four_way.net.xml"), withInternal=True)
    for run in campaign["runs"]:
        log = RunLog.open(run["log"])
        meta, steps = log.meta, log.steps
        assert meta["strategy"]["name"] == "mcts" and meta["network"] == "four_way"
        cells = _cell_table(meta)
        round_steps = meta["grounding"]["round_steps"]
        start, dt = meta["grounding"]["sut_start"], meta["grounding"]["dt"]
        for s in steps:
            car_state, kc, ped_state, kp, _ = s["game"]["testers"]
            commanded = {"car": cells["car"][car_state, kc], "ped": cells["ped"][ped_state, kp]}
            for name in ("car", "ped"):
                tester = s["testers"][name]
                assert tester["commanded"] == commanded[name], (run["run"], s["k"], name)
                # the label is the cell the tester's position is in (a range, not a point)
                inside = [
                    c["state"]
                    for c in cells[name].values()
                    if (c["lo"] is None or tester["along"] >= c["lo"])
                    and (c["hi"] is None or tester["along"] < c["hi"])
                ]
                assert set(inside) == {tester["state"]} and s["labels"][name] == tester["state"]
            car = s["testers"]["car"]
            x, y = positionAtShapeOffset(net.getLane(car["lane"]).getShape(), car["lane_pos"])
            assert math.hypot(x - car["x"], y - car["y"]) < 0.05, (run["run"], s["k"])
        # the testers move only at the rounds of the game: its start, a change of the
        # system's state, ROUND_STEPS after the last round
        starts = round_starts(steps, round_steps)
        for s in steps:
            decision = s["game"]["decision"]
            assert (decision != "held") == (s["k"] in starts), (run["run"], s["k"])
        # every move of the fault-free system's run is realized by the next decision
        if run["verdict"] == "pass":
            assert all(not s["game"]["unrealized"] for s in steps)
        # the system's positions are SUMO's: on its lanes' shapes, and driven at its speeds
        for s in steps:
            sut = s["sut"]
            lane = net.getLane(sut["lane"])
            x, y = positionAtShapeOffset(lane.getShape(), sut["lane_pos"])
            assert math.hypot(x - sut["x"], y - sut["y"]) < 0.05, (run["run"], s["k"])
            assert sut["position"] == pytest.approx(start + sut["distance"], abs=1e-6)
            # the slowest speed since the last discrete step (SUMO's own driver's short stop)
            assert 0.0 <= sut["slowest"] <= sut["speed"] + 1e-9
        for a, b in zip(steps, steps[1:]):
            driven = b["sut"]["distance"] - a["sut"]["distance"]
            va, vb = a["sut"]["speed"], b["sut"]["speed"]
            assert -1e-9 <= driven <= 10.0 * dt + 1e-6, (run["run"], a["k"])  # its top speed
            if run["sut"] == "component-av":  # linear speed changes (slowDown) within the step
                assert driven == pytest.approx(
                    (va + vb) / 2 * dt, abs=0.1 * abs(vb - va) * dt + 1e-6
                )
            assert b["time"] == pytest.approx(a["time"] + dt)


def test_testers_keep_their_declared_limits_and_never_jump(campaign):
    for run in campaign["runs"]:
        log = RunLog.open(run["log"])
        g, steps = log.meta["grounding"], log.steps
        car_limits, ped_limits = g["tester_limits"]["car"], g["tester_limits"]["ped"]
        dt, tol = g["dt"], 1e-6
        assert car_limits == {
            "max_speed": CAR_MAX_SPEED,
            "max_accel": CAR_MAX_ACCEL,
            "max_decel": CAR_MAX_DECEL,
            "speed_mode": car_limits["speed_mode"],
        }
        assert ped_limits == {"max_speed": PED_MAX_SPEED}
        moved = {"car": 0.0, "ped": 0.0}
        for s in steps:
            car, ped = s["testers"]["car"], s["testers"]["ped"]
            assert 0.0 <= car["speed"] <= car_limits["max_speed"] + tol, (run["run"], s["k"])
            assert 0.0 <= ped["speed"] <= ped_limits["max_speed"] + tol, (run["run"], s["k"])
            low, high = car["accel_range"] if s["k"] else (0.0, 0.0)
            for accel in (car["accel"], low, high):
                assert -car_limits["max_decel"] - tol <= accel <= car_limits["max_accel"] + tol
        for a, b in zip(steps[1:], steps[2:]):  # after step 0 (the placement)
            for name, limits in (("car", car_limits), ("ped", ped_limits)):
                ta, tb = a["testers"][name], b["testers"][name]
                step_length = tb["along"] - ta["along"]
                moved[name] += step_length
                assert -tol <= step_length <= limits["max_speed"] * dt + 0.01, (
                    run["run"],
                    a["k"],
                    name,
                )
                if name == "car" or ta["lane"] == tb["lane"] == g["crossing_lane"]:
                    jump = math.hypot(tb["x"] - ta["x"], tb["y"] - ta["y"])
                    assert jump <= limits["max_speed"] * dt + 0.01, (run["run"], a["k"], name)
            dv = b["testers"]["car"]["speed"] - a["testers"]["car"]["speed"]
            assert -car_limits["max_decel"] * dt - tol <= dv <= car_limits["max_accel"] * dt + tol
        # both testers really crossed the system's path (the checks above are not vacuous)
        assert moved["car"] > 20.0 and moved["ped"] > 5.0, (run["run"], moved)


def test_every_move_fits_in_a_round_and_the_testers_answer_the_stop_in_time(campaign):
    network = RoadNetwork.open(NET_DIR)
    places = left_turn_places(network)
    assert len(places) == 4  # one left turn from each arm of the all-way stop
    for place in places:
        seconds = cells_of(network, place.ids).move_seconds()
        assert max(seconds.values()) <= ROUND_STEPS * DT, place.id
        # into the system's path within its full stop (a step to spare): it cannot go before
        assert seconds["car far->conflict"] + DT <= MIN_STOP, place.id
        assert seconds["ped away->crossing"] + DT <= MIN_STOP, place.id
    for run in campaign["runs"]:
        steps = RunLog.open(run["log"]).steps
        arrival = next(s for s in steps if s["labels"]["sys"] == "wait")
        assert arrival["game"]["decision"] in ("mcts", "off-game")


def test_every_seed_observes_the_test_objective():
    cf = load_campaign(CAMPAIGN)
    run = plan_campaign(cf)[0]
    for seed in range(1, 21):
        sut = make_sut(run.sut, run.params, run.faults)
        result = run_case("left_turn", sut, seed, Recorder())
        verdict = judge(run.structure, result.arena, result.trace)
        assert verdict["verdict"] == "pass", (seed, verdict["reason"])


def test_same_seed_gives_identical_log_bytes(tmp_path):
    logs = []
    for name in ("a", "b"):
        path = tmp_path / f"{name}.mcap"
        with RunLogWriter(path) as writer:
            sut = make_sut("component-av", {}, [])
            run_case("left_turn", sut, 4, campaign_log(writer), strategy="mcts")
            writer.verdict({"verdict": "pass"})
        logs.append(path.read_bytes())
    assert logs[0] == logs[1]


def _tester_states(path: Path, structure) -> tuple[str, list]:
    with RunLogWriter(path) as writer:
        sut = make_sut("component-av", {"visibility": "high"}, [])
        run = run_case("left_turn", sut, 1, campaign_log(writer), structure=structure)
        verdict = judge(structure, run.arena, run.trace)["verdict"]
    seq: list = []
    for s in RunLog.open(path).steps:
        now = (s["testers"]["car"]["state"], s["testers"]["ped"]["state"])
        if not seq or seq[-1] != now:
            seq.append(now)
    return verdict, seq


def test_the_testers_play_the_runs_own_objective(tmp_path):
    """The unit test wait_car alone gives other tester decisions than the refined composition
    (whose game is the library's), both pass; objectives the game cannot force are refused
    before the run."""
    from avtest.contracts.algebra import Contract
    from avtest.contracts.structure import TestStructure
    from avtest.errors import Infeasible

    cf = load_campaign(REPO / "campaigns" / "left_turn.toml")
    both, car = cf.tests["both"].structure, cf.tests["wait_car"].structure
    v_both, seq_both = _tester_states(tmp_path / "both.mcap", both)
    v_car, seq_car = _tester_states(tmp_path / "car.mcap", car)
    assert v_both == v_car == "pass" and seq_both != seq_car
    assert ("conflict", "away") in seq_both and ("gone", "crossing") in seq_both  # alone, each
    for objective in ("F (sys = turn & car = conflict)", "G car = far"):
        bad = TestStructure(Contract("true", objective), both.system, "bad")
        with pytest.raises(Infeasible):
            _tester_states(tmp_path / "bad.mcap", bad)
