"""`avtest bench sim` runs both scenes on the real SUMO and reports per-step times (not judged)."""

from __future__ import annotations

import json

from avtest.bench.sim import busy_street, crossing_place, run_sim_bench
from avtest.sim import networks
from avtest.sim.sumo import SumoSession
from avtest.sim.sumo.common import SIM_STEP


def test_json_has_both_scenes(capsys):
    assert run_sim_bench(repeats=1, as_json=True) == 0
    out = json.loads(capsys.readouterr().out)
    assert [s["scene"] for s in out["scenes"]] == ["pedestrian", "busy street"]
    assert out["rows"] == out["scenes"][0]["rows"] and out["discrete_steps"] > 0
    for scene in out["scenes"]:
        assert scene["ratio"] > 0 and "overhead_us_per_step" in scene
        low, high = scene["ratio_range"]  # one repeat: the one pair's ratio
        assert low == high == scene["ratio"]
        first = scene["rows"]
        assert abs(scene["ratio"] - first[0]["seconds"] / first[1]["seconds"]) < 1e-9
        assert all(r["us_per_step"] > 0 for r in scene["rows"])
        parts = scene["parts_us_per_step"]
        assert set(parts) == {"simulator", "observe", "sut", "log", "other"}
        assert all(v >= 0 for v in parts.values()) and parts["simulator"] > 0
        assert parts["log"] > 0 and parts["observe"] > 0 and parts["sut"] > 0
        # one run's parts add up to that run: with one repeat, the median run is the run
        avtest = scene["rows"][0]["us_per_step"]
        assert abs(sum(parts.values()) - avtest) <= 1e-6 * avtest + 1e-9


def test_text_output(capsys):
    assert run_sim_bench(repeats=1) == 0
    out = capsys.readouterr().out
    assert "µs/step" in out and "pedestrian: avtest / bare" in out and "busy street:" in out


def test_busy_street_adds_cars_and_walkers():
    net_dir = networks.network_path("crosswalk").parent
    with SumoSession(net_dir / "crosswalk.net.xml", step_length=SIM_STEP) as sim:
        busy_street(crossing_place(net_dir).ids)(sim)
        sim.step(20)  # one second
        assert len(sim.vehicles()) >= 1 and len(sim.persons()) >= 35  # the nearest walk off


def test_the_run_loops_clock_accounts_for_the_whole_run(tmp_path):
    """run_grounding's clock: every part of a run is counted once, so the parts add up to the
    run's time between the session's start and its close."""
    import time

    from avtest.logs.mcap_log import RunLogWriter, TaggedWriter
    from avtest.sim.groundings import run_case
    from avtest.sim.systems import make_sut

    writer = RunLogWriter(tmp_path / "run.mcap")
    clock: dict[str, float] = {}
    sut = make_sut("component-av", {}, [])
    t0 = time.perf_counter()
    run_case("pedestrian", sut, 1, TaggedWriter(writer, campaign="c", test="t"), clock=clock)
    total = time.perf_counter() - t0
    assert set(clock) == {"simulator", "observe", "sut", "log"}
    assert 0.25 * total < sum(clock.values()) <= total
