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
        assert all(r["us_per_step"] > 0 for r in scene["rows"])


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
