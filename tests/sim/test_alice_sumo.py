"""Alice's intersections (Section 5.4) in SUMO: verdicts, diagnoses, and the logs alone.

Every check of the testers and the system is made from the MCAP run log only: the testers'
SUMO positions against the strategy's logged commands, the system's positions against SUMO's
lane geometry.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from avtest.campaign.runner import run_campaign
from avtest.campaign.verdict import judge
from avtest.diagnostics.log_diagnosis import diagnose_file
from avtest.logs.mcap_log import RunLog, RunLogWriter
from avtest.scenarios import case
from avtest.sim import networks
from avtest.sim.groundings import run_case
from avtest.sim.systems import make_sut

from .writers import campaign_log

REPO = Path(__file__).resolve().parents[2]
SYSTEMS = REPO / "campaigns" / "systems"
UNITS = {"alice_four_way": "give_way", "alice_t_junction": "turn_through_gap"}
FAULT = {"alice_four_way": "perception_dropout", "alice_t_junction": "sensor_straight_ahead"}
GUARANTEE = {"alice_four_way": "G give_way", "alice_t_junction": "G no_stop_inside"}
BLAMED = {"alice_four_way": ["perception"], "alice_t_junction": ["emergency"]}
HELD = {"alice_four_way": "wait", "alice_t_junction": "hold"}


def _run(path: Path, name: str, seed: int, sut: str = "component-av", faults=()) -> dict:
    structure = case(name).units[UNITS[name]]
    with RunLogWriter(path) as writer:
        run = run_case(name, make_sut(sut, {}, list(faults)), seed, campaign_log(writer))
        result = judge(structure, run.arena, run.trace)
        writer.verdict(result)
    return result


@pytest.fixture(scope="module")
def lanes():
    import sumolib

    shapes = {}
    for name in ("four_way", "t_junction"):
        net = sumolib.net.readNet(str(networks.network_path(name)), withInternal=True)
        for edge in net.getEdges(withInternal=True):
            for lane in edge.getLanes():
                shapes[(name, lane.getID())] = lane.getShape()
    return shapes


def _on_sumo_lane(lanes, network: str, state: dict) -> bool:
    """The logged x, y is the point of SUMO's lane shape at the logged lane position."""
    from sumolib.geomhelper import positionAtShapeOffset

    x, y = positionAtShapeOffset(lanes[(network, state["lane"])], state["lane_pos"])
    return abs(x - state["x"]) < 0.05 and abs(y - state["y"]) < 0.05


def _kinematic_plan(speed: float, accel: float, h: float, sumo_steps: int) -> float:
    """The odometer of a car that starts from standing and accelerates at ``accel`` up to
    ``speed``, SUMO step by SUMO step (h seconds each, Euler: it moves by its new speed)."""
    v = x = 0.0
    for _ in range(sumo_steps):
        v = min(speed, v + accel * h)
        x += v * h
    return x


def check_log(path: Path, lanes) -> RunLog:
    """From the log alone: tester positions are the strategy's commands realized by SUMO's
    dynamics within the testers' limits, SUT positions SUMO's."""
    log = RunLog.open(path)
    meta, steps = log.meta, log.steps
    name, network = meta["case"], meta["network"]
    assert meta["strategy"]["provenance"] == "agent" and meta["strategy"]["initial_winning"]
    g = meta["grounding"]
    speed = g["tester_speed"]
    held = HELD[name]
    released: dict[str, int] = {}
    for k, step in enumerate(steps):
        assert step["k"] == k
        for x, t in step["testers"].items():
            # the strategy's plan, rebuilt from the commands logged so far
            n = 0 if x not in released else round((k - released[x]) * g["dt"] / g["sim_step"])
            plan = _kinematic_plan(speed, g["tester_accel"], g["sim_step"], n)
            assert t["planned_distance"] == pytest.approx(plan, abs=1e-6)
            if "speed" in t:  # within the declared limits
                assert t["speed"] <= speed + 1e-9
                if k and "speed" in steps[k - 1]["testers"][x]:
                    dv = t["speed"] - steps[k - 1]["testers"][x]["speed"]
                    assert -g["tester_decel"] * g["dt"] - 1e-9 <= dv
                    assert dv <= g["tester_accel"] * g["dt"] + 1e-9
            if "distance" in t:  # SUMO's odometer equals the plan (it is still on the network)
                assert t["distance"] == pytest.approx(plan, abs=1e-6), (name, k, x)
                assert _on_sumo_lane(lanes, network, t), (name, k, x)
            if k and steps[k - 1]["testers"][x]["commanded"] == held:
                assert t["state"] == "wait" and t["speed"] == 0.0, (name, k, x)
            if t["commanded"] == "go":
                released.setdefault(x, k)
            else:
                assert x not in released  # a released tester is never held again
        sut = step["sut"]
        assert _on_sumo_lane(lanes, network, sut), (name, k)
        start = meta["scenario"]["sut_start"]
        assert sut["position"] == pytest.approx(start + sut["distance"], abs=1e-9)
        assert sut["to_line"] == pytest.approx(g["stop_line"] - sut["position"], abs=1e-5)
        if k:  # SUMO moved it forward, never faster than its speeds allow
            before = steps[k - 1]["sut"]
            moved = sut["distance"] - before["distance"]
            assert -1e-9 <= moved <= max(before["speed"], sut["speed"]) * g["dt"] + 1e-6
    return log


@pytest.mark.parametrize("name", list(UNITS))
def test_fault_free_passes_and_the_fault_fails_diagnosed(tmp_path, lanes, name):
    ok = _run(tmp_path / "ok.mcap", name, 1)
    assert ok["verdict"] == "pass", ok["reason"]
    check_log(tmp_path / "ok.mcap", lanes)
    bad = _run(tmp_path / "bad.mcap", name, 1, faults=[FAULT[name]])
    assert bad["verdict"] == "fail"
    failed = [m for m in bad["monitors"] if m["role"] == "guarantee" and not m["holds"]]
    assert failed[0]["formula"] == GUARANTEE[name] and failed[0]["step"] is not None
    assert f"{GUARANTEE[name]} at step {failed[0]['step']}" in bad["reason"]
    check_log(tmp_path / "bad.mcap", lanes)
    d = diagnose_file(SYSTEMS / f"{name}.toml", run=tmp_path / "bad.mcap")
    assert d["status"] == "diagnosed" and d["blamed"] == BLAMED[name]
    assert d["step"] <= failed[0]["step"]


def test_the_thesis_values_at_the_diagnosed_step(tmp_path):
    """The failing assignments are Section 5.4's: n_T = 1, n_P = 0, turn = v = 1, safe = -1;
    dist = 1, v_safe = 0, v = 0, safe_v = 0 (daytime, lights off)."""
    _run(tmp_path / "four.mcap", "alice_four_way", 2, faults=["perception_dropout"])
    d = diagnose_file(SYSTEMS / "alice_four_way.toml", run=tmp_path / "four.mcap")
    values = {k: v for c in d["checks"] for k, v in c["values"].items()}
    assert d["violated"] == ["safe >= 0"]
    assert {k: values[k] for k in ("n_T", "n_P", "v", "safe")} == {
        "n_T": 1,
        "n_P": 0,
        "v": 1,
        "safe": -1,
    }
    _run(tmp_path / "t.mcap", "alice_t_junction", 2, faults=["sensor_straight_ahead"])
    d = diagnose_file(SYSTEMS / "alice_t_junction.toml", run=tmp_path / "t.mcap")
    values = {k: v for c in d["checks"] for k, v in c["values"].items()}
    assert d["violated"] == ["safe_v >= 1"]
    assert {k: values[k] for k in ("dist", "v_safe", "v", "safe_v")} == {
        "dist": 1,
        "v_safe": 0,
        "v": 0,
        "safe_v": 0,
    }


def test_twenty_seeds_fault_free_always_observe_the_objective(tmp_path, lanes):
    for name in UNITS:
        for seed in range(1, 21):
            path = tmp_path / f"{name}_{seed}.mcap"
            result = _run(path, name, seed)
            assert result["verdict"] == "pass", (name, seed, result["reason"])
            check_log(path, lanes)


def test_same_seed_same_log_bytes(tmp_path):
    for name in UNITS:
        for label in ("a", "b"):
            _run(tmp_path / f"{name}_{label}.mcap", name, 7, faults=[FAULT[name]])
        a = (tmp_path / f"{name}_a.mcap").read_bytes()
        assert a == (tmp_path / f"{name}_b.mcap").read_bytes()


def test_the_four_way_testers_cross_in_arrival_order(tmp_path):
    _run(tmp_path / "ok.mcap", "alice_four_way", 3)
    steps = RunLog.open(tmp_path / "ok.mcap").steps
    first = {x: next(k for k, s in enumerate(steps) if s["labels"][x] != "wait") for x in "ab"}
    gone_a = next(k for k, s in enumerate(steps) if s["labels"]["a"] == "gone")
    stopped = next(k for k, s in enumerate(steps) if s["labels"]["sys"] == "stopped")
    entered = next(k for k, s in enumerate(steps) if s["labels"]["sys"] == "inside")
    gone_b = next(k for k, s in enumerate(steps) if s["labels"]["b"] == "gone")
    assert stopped < first["a"] <= gone_a < first["b"] <= gone_b <= entered


def test_the_t_junction_gap(tmp_path):
    """One car makes the system wait; the second is held back: the gap it turns through."""
    _run(tmp_path / "ok.mcap", "alice_t_junction", 3)
    steps = RunLog.open(tmp_path / "ok.mcap").steps
    assert {s["testers"]["t1"]["commanded"] for s in steps} == {"hold"}
    waited = [k for k, s in enumerate(steps) if s["labels"]["traffic"] == "conflict"]
    entered = next(k for k, s in enumerate(steps) if s["labels"]["sys"] == "inside")
    assert waited and all(steps[k]["labels"]["sys"] == "line" for k in waited)
    assert max(waited) < entered
    assert all(s["sensing"]["path_clear"] == 50.0 for s in steps)  # the barrier is off its path


def test_campaigns_diagnose_the_failures(tmp_path):
    for name in UNITS:
        summary = run_campaign(REPO / "campaigns" / f"{name}.toml", tmp_path / name, seed=1)
        runs = {(r["sut"], tuple(r["faults"])): r for r in summary["runs"]}
        assert runs[("component-av", ())]["verdict"] == "pass"
        bad = runs[("component-av", (FAULT[name],))]
        assert bad["verdict"] == "fail" and GUARANTEE[name] in bad["reason"]
        assert bad["diagnosis"]["blamed"] == BLAMED[name]


def test_the_run_objective_decides_when_the_four_way_testers_go():
    """The testers play the run's own objective: give_way's (the system arrives while both
    wait) holds a until the system has stopped; an inline objective that asks for a to cross
    while the system is at its line sends a off before the system stops."""
    from avtest.contracts.algebra import Contract
    from avtest.contracts.structure import TestStructure

    from .writers import Recorder

    give_way = case("alice_four_way").units["give_way"]
    early = TestStructure(Contract("true", "init & F(sys = line & a = cross)"), give_way.system)
    first_go = {}
    for name, structure in (("give_way", give_way), ("early", early)):
        writer = Recorder()
        run = run_case(
            "alice_four_way", make_sut("component-av", {}, []), 1, writer, structure=structure
        )
        assert judge(structure, run.arena, run.trace)["verdict"] == "pass", name
        assert writer.data["strategy"]["objective"] == str(structure.objective.guarantee)
        go = next(s for s in writer.steps if s["testers"]["a"]["commanded"] == "go")
        first_go[name] = go["labels"]["sys"]
    assert first_go == {"give_way": "stopped", "early": "line"}


@pytest.mark.parametrize("seed", [1, 4])
def test_sumo_default_yields_on_geometry_at_both_intersections(tmp_path, seed):
    """SUMO's own driver creeps past its stop line while a tester crosses ahead of it, short of
    the tester's path, and enters that path only once the tester has cleared it: the labels
    are geometry (the system's front bumper against the testers' paths, the testers' rears
    against the system's path), so both runs pass."""
    for name in UNITS:
        result = _run(tmp_path / f"{name}.mcap", name, seed, sut="sumo-default")
        assert result["verdict"] == "pass", (name, result["reason"])
        log = RunLog.open(tmp_path / f"{name}.mcap")
        g, steps = log.meta["grounding"], log.steps
        assert all(s["command"]["speed"] is None for s in steps)  # SUMO drives the ego
        past = [-s["sut"]["to_line"] for s in steps]
        if name == "alice_four_way":
            entry = {x: t["entry"] for x, t in g["testers"].items()}
            clear = {x: t["clear_at"] for x, t in g["testers"].items()}
            for s, p in zip(steps, past):
                for x in entry:
                    t = s["testers"][x]
                    # a tester is gone exactly once its rear has cleared the system's path
                    cleared = "distance" not in t or t["distance"] >= clear[x]
                    assert (s["labels"][x] == "gone") == cleared, (s["k"], x)
                    if s["labels"]["sys"] == "stopped":  # short of every path not cleared
                        assert p < entry[x] or s["labels"][x] == "gone", (s["k"], x)
            creeping = [p for s, p in zip(steps, past) if s["labels"]["sys"] == "stopped"]
            assert max(creeping) > 0.5  # it crept past the line while a tester had priority
            first_inside = next(k for k, s in enumerate(steps) if s["labels"]["sys"] == "inside")
            assert all(steps[first_inside]["labels"][x] == "gone" for x in entry)
        else:
            at_line = [p for s, p in zip(steps, past) if s["labels"]["sys"] == "line"]
            assert max(at_line) > 0.5 and max(at_line) < g["path_entry"]  # crept, short of it
            first_inside = next(k for k, s in enumerate(steps) if s["labels"]["sys"] == "inside")
            assert past[first_inside] >= g["path_entry"]
            assert steps[first_inside - 1]["labels"]["traffic"] == "none"
        assert not any(s["collisions"] for s in steps)
