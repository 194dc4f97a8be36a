"""The pedestrian run on the real SUMO (libsumo): deterministic logs, batched steps, speed mode."""

from __future__ import annotations

from pathlib import Path

from avtest.campaign.files import load_campaign
from avtest.campaign.runner import plan_campaign
from avtest.campaign.verdict import judge
from avtest.logs.mcap_log import RunLog, RunLogWriter
from avtest.sim import networks
from avtest.sim.groundings import run_case
from avtest.sim.sumo import SumoSession
from avtest.sim.sumo.common import DT, SIM_STEP, load_meta
from avtest.sim.systems import make_sut

from .writers import Recorder, campaign_log

NET_DIR = networks.network_path("crosswalk").parent


def _log(path, seed: int, faults: list[str]) -> tuple[list[dict], bytes]:
    with RunLogWriter(path) as writer:
        trace = run_case(
            "pedestrian", make_sut("component-av", {}, faults), seed, campaign_log(writer)
        ).trace
        writer.verdict({"verdict": "pass"})
    return trace, path.read_bytes()


def test_same_seed_gives_identical_log_bytes(tmp_path):
    for faults in ([], ["planner_ignores_pedestrians"]):
        first_trace, first = _log(tmp_path / "a.mcap", 3, faults)
        second_trace, second = _log(tmp_path / "b.mcap", 3, faults)
        assert first == second and first_trace == second_trace
        log = RunLog.open(tmp_path / "a.mcap")
        assert [s["labels"] for s in log.steps] == first_trace
        assert [s["k"] for s in log.components["planner"]] == list(range(len(first_trace)))


def _session(seed: int) -> SumoSession:
    return SumoSession(NET_DIR / "crosswalk.net.xml", step_length=SIM_STEP, seed=seed)


def _states(batched: bool) -> list[tuple]:
    """Time, car and pedestrian state after each discrete step, stepping in one call or singly."""
    meta = load_meta(NET_DIR)
    substeps = int(round(DT / SIM_STEP))
    states = []
    with _session(5) as sim:
        sim.add_vehicle("ego", meta["car"]["route"], depart_pos=5.0)
        ped = meta["pedestrian"]
        sim.add_person("ped", ped["start_edge"], ped["start_pos"], ped["walk"], 5.0)
        sim.step()
        for k in range(40):
            if k == 10:
                sim.command_speed("ego", 3.0, DT)
            if k == 20:
                sim.release_speed("ego")
            if batched:
                sim.step(substeps)
            else:
                for _ in range(substeps):
                    sim.step()
            car = sim.vehicle_state("ego") if "ego" in sim.vehicles() else None
            person = sim.person_state("ped") if "ped" in sim.persons() else None
            states.append((sim.time, car, person))
    return states


def test_steps_in_one_call_are_the_single_steps():
    batched, single = _states(True), _states(False)
    assert batched == single
    assert [round(t, 6) for t, _, _ in batched[:3]] == [0.3, 0.55, 0.8]


def test_a_person_state_if_present_is_its_state_or_none_once_it_has_left():
    meta = load_meta(NET_DIR)
    ped = meta["pedestrian"]
    with _session(1) as sim:
        sim.add_person("ped", ped["start_edge"], ped["start_pos"], ped["walk"], 5.0)
        sim.step()
        assert sim.person_state_if_present("nobody") is None
        seen = []
        for _ in range(400):
            state = sim.person_state_if_present("ped")
            present = "ped" in sim.persons()
            assert (state is not None) == present
            if present:
                assert state == sim.person_state("ped")
            seen.append(present)
            sim.step(5)
        assert seen[0] and not seen[-1]  # it walked to its arrival and left


def test_the_speed_mode_is_set_once_and_again_after_release():
    meta = load_meta(NET_DIR)
    with _session(1) as sim:
        sim.add_vehicle("ego", meta["car"]["route"], depart_pos=5.0)
        sim.step()
        vehicle = sim.ts.vehicle
        assert vehicle.getSpeedMode("ego") == 31
        sim.command_speed("ego", 4.0, DT)
        sim.command_speed("ego", 5.0, DT)
        assert vehicle.getSpeedMode("ego") == 0
        sim.release_speed("ego")
        assert vehicle.getSpeedMode("ego") == 31
        sim.command_speed("ego", 4.0)
        assert vehicle.getSpeedMode("ego") == 0


def test_the_tester_steps_on_when_commanded_for_every_seed():
    """Regression: with SUMO's random pedestrian speeds and dawdling, some seeds (11, 13, 15, …)
    left the tester on the kerb's walking area one step after it was commanded onto the
    crossing, and the run ended in an error."""
    cf = load_campaign(Path(__file__).resolve().parents[2] / "campaigns" / "pedestrian.toml")
    run = plan_campaign(cf)[0]  # t2 ‖ t3 with the correct component-av
    assert (run.sut, run.faults) == ("component-av", [])
    for seed in range(1, 41):
        writer = Recorder()
        sut = make_sut("component-av", run.params, [])
        result = run_case("pedestrian", sut, seed, writer)
        steps = writer.steps
        for prev, now in zip(steps, steps[1:]):  # where the strategy commanded it, every step
            assert now["testers"]["ped"]["state"] == prev["testers"]["ped"]["commanded"], seed
        first_on = next(s for s in steps if s["labels"]["ped"] == "cw")
        assert first_on["labels"]["v"] == 4, seed
        assert judge(run.structure, result.arena, result.trace)["verdict"] == "pass", seed


def test_gr1_tester_triggers_at_the_same_discrete_state_as_the_rule(tmp_path):
    """Issue #8: the pedestrian tester synthesized with the GR(1) solver replaces the rule."""
    triggers = {}
    for strategy in ("rule", "agent"):
        path = tmp_path / f"{strategy}.mcap"
        with RunLogWriter(path) as writer:
            run_case(
                "pedestrian",
                make_sut("component-av", {}, []),
                3,
                campaign_log(writer),
                strategy=strategy,
            )
            writer.verdict({"verdict": "pass"})
        log = RunLog.open(path)
        assert log.meta["strategy"]["name"].startswith(strategy)
        steps = log.steps
        k = next(i for i, s in enumerate(steps) if s["testers"]["ped"]["commanded"] == "cw")
        triggers[strategy] = (k, steps[k]["labels"]["x_car"], steps[k]["labels"]["v"])
    assert triggers["rule"] == triggers["agent"]
    assert triggers["agent"][2] == 4


def test_seeds_sample_distinct_scenarios_that_a_correct_car_passes():
    """Each seed samples where the car and the pedestrian start (meta records it); the cells
    are anchored at the crossing, so a correct car passes wherever it starts."""
    cf = load_campaign(Path(__file__).resolve().parents[2] / "campaigns" / "pedestrian.toml")
    run = plan_campaign(cf)[0]
    seen = set()
    for seed in range(1, 11):
        writer = Recorder()
        result = run_case("pedestrian", make_sut("component-av", {}, []), seed, writer)
        assert writer.data["scenario"] == result.scenario
        seen.add((tuple(result.trace[0].items()), len(result.trace), result.scenario["car_start"]))
        assert judge(run.structure, result.arena, result.trace)["verdict"] == "pass", seed
        g = writer.data["grounding"]
        crossing = writer.data["crossing_position"]
        assert abs(g["origin"] + g["crosswalk"] * g["cell"] - crossing) < 1e-9
    assert len(seen) == 10


def _units():
    from avtest.scenarios import case

    return case("pedestrian").units


def test_t1_at_low_visibility_is_observed_and_a_correct_car_passes():
    """t1 could not be observed before (the tester waited for full speed): its tester comes
    from its own objective, which asks for low visibility."""
    t1 = _units()["t1"]
    for seed in (1, 2, 3):
        writer = Recorder()
        sut = make_sut("component-av", {}, [])
        result = run_case("pedestrian", sut, seed, writer, structure=t1)
        assert writer.data["visibility"] == "low" and writer.data["strategy"]["visibility"] == "low"
        assert any(s["labels"]["ped"] == "cw" for s in writer.steps)
        assert max(s["labels"]["v"] for s in writer.steps) <= 2  # the low-visibility limit
        assert judge(t1, result.arena, result.trace)["verdict"] == "pass", seed


def test_t1_catches_the_planner_that_ignores_pedestrians(tmp_path):
    from avtest.diagnostics.log_diagnosis import diagnose_file

    t1 = _units()["t1"]
    path = tmp_path / "t1.mcap"
    with RunLogWriter(path) as writer:
        sut = make_sut("component-av", {}, ["planner_ignores_pedestrians"])
        result = run_case("pedestrian", sut, 2, campaign_log(writer), structure=t1)
        verdict = judge(t1, result.arena, result.trace)
        writer.verdict(verdict)
    assert verdict["verdict"] == "fail" and "detectable_low" in verdict["reason"]
    system = Path(__file__).resolve().parents[2] / "campaigns/systems/component_av_pedestrian.toml"
    assert diagnose_file(system, run=path)["blamed"] == ["planner"]


def test_an_objective_that_forbids_stepping_on_keeps_the_pedestrian_off():
    from avtest.contracts.algebra import Contract
    from avtest.contracts.structure import TestStructure

    t2 = _units()["t2"]
    never = TestStructure(Contract("true", "init_car & G vis = high & G !ped_cw"), t2.system)
    logs = {}
    for name, structure in (("never", never), ("t2", t2)):
        writer = Recorder()
        result = run_case(
            "pedestrian", make_sut("component-av", {}, []), 1, writer, structure=structure
        )
        logs[name] = [s["testers"]["ped"]["commanded"] for s in writer.steps]
        assert judge(structure, result.arena, result.trace)["verdict"] == "pass", name
    assert set(logs["never"]) == {"off"} and "cw" in logs["t2"]
