"""Example 3.4 in SUMO (issue #8): the left turn at the all-way stop of four_way, checked from the
MCAP logs alone: the testers stand on the cells the strategy commanded, the system's positions
are SUMO's, and the two waits of Prop. 3.3's refinement are seen on their own."""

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
from avtest.sim.sumo.left_turn import DT, ROUND_STEPS
from avtest.sim.systems import make_sut

from .writers import Recorder, campaign_log

ROOT = Path(__file__).resolve().parents[2]
CAMPAIGN = ROOT / "campaigns" / "left_turn.toml"
NET_DIR = networks.network_path("four_way").parent


@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> dict:
    """The campaign with seed 1: fault-free component-av, the faulty planner, sumo-default."""
    return run_campaign(CAMPAIGN, out=tmp_path_factory.mktemp("left_turn") / "out", seed=1)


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


def test_the_faulty_planner_turns_into_the_pedestrian(campaign):
    run = campaign["runs"][1]
    assert run["faults"] == ["planner_ignores_pedestrians"]
    assert run["verdict"] == "fail"
    assert "G yield at step" in run["reason"]
    step = next(m["step"] for m in run["monitors"] if m["formula"] == "G yield")
    labels = RunLog.open(run["log"]).steps[step]["labels"]
    assert labels["sys"] == "turn" and labels["ped"] == "crossing"


def test_sumo_default_runs(campaign):
    run = campaign["runs"][2]
    assert run["sut"] == "sumo-default" and run["verdict"] in ("pass", "fail")


def test_testers_stand_on_the_commanded_cells_and_the_sut_is_sumos(campaign):
    import sumolib
    from sumolib.geomhelper import positionAtShapeOffset

    for run in campaign["runs"]:
        log = RunLog.open(run["log"])
        meta, steps = log.meta, log.steps
        assert meta["strategy"]["name"] == "mcts" and meta["network"] == "four_way"
        cells = _cell_table(meta)
        round_steps = meta["grounding"]["round_steps"]
        net = sumolib.net.readNet(str(NET_DIR / "four_way.net.xml"), withInternal=True)
        start, dt = meta["grounding"]["sut_start"], meta["grounding"]["dt"]
        before: dict[str, dict] = {}  # each tester at the step before
        for s in steps:
            car_state, kc, ped_state, kp, _ = s["game"]["testers"]
            commanded = {"car": cells["car"][car_state, kc], "ped": cells["ped"][ped_state, kp]}
            for name in ("car", "ped"):
                tester = s["testers"][name]
                assert tester["commanded"] == commanded[name], (run["run"], s["k"], name)
                # SUMO has it on the commanded cell at the step (that SUMO has not moved it
                # after the step, the grounding checks: a SimulationError otherwise)
                assert tester["lane"] == commanded[name]["lane"]
                assert tester["lane_pos"] == pytest.approx(commanded[name]["pos"], abs=1e-6)
                assert tester["state"] == s["labels"][name] == commanded[name]["state"]
                x, y = positionAtShapeOffset(
                    net.getLane(tester["lane"]).getShape(), tester["lane_pos"]
                )
                if math.hypot(x - tester["x"], y - tester["y"]) >= 0.05:
                    # a car moved along the lane it is on: SUMO reports the coordinates where
                    # it was until its next simulation step
                    last = before[name]
                    assert name == "car" and last["lane"] == tester["lane"], (run["run"], s["k"])
                    x, y = positionAtShapeOffset(
                        net.getLane(last["lane"]).getShape(), last["lane_pos"]
                    )
                    assert math.hypot(x - tester["x"], y - tester["y"]) < 0.05
                before[name] = tester
            # the testers move only at the rounds of the game
            if s["k"] % round_steps:
                assert s["game"]["decision"] == "held"
            elif s["k"]:
                assert s["game"]["decision"] in ("mcts", "off-game")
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


def test_the_testers_always_answer_the_stop_before_the_system_may_go():
    # a round is no longer than the full stop, so a round starts while the system stands there
    assert ROUND_STEPS * DT <= MIN_STOP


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
