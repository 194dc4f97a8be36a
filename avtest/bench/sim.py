"""``avtest bench sim``: discrete steps per second of a pedestrian run, against bare libsumo.

Both are measured in this process, one after the other, on the same network with the same
vehicle and pedestrian and the same number of SUMO steps, from starting SUMO to closing it: the
avtest run (tester strategy, component-av, grounding, MCAP logging) and bare ``simulationStep``
calls with no queries.
"""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from pathlib import Path

from avtest.bench.table import format_table, progress_bar
from avtest.errors import SimulationError
from avtest.logs.mcap_log import RunLogWriter
from avtest.sim.networks import networks_dir
from avtest.sim.pedestrian import DT, SIM_STEP, load_meta, run_pedestrian
from avtest.sim.sumo import SumoSession
from avtest.sim.sut import make_sut

TARGET_OVERHEAD = 0.25


class _Writer:
    """Feeds a real RunLogWriter, adding the meta keys a campaign would add."""

    def __init__(self, w: RunLogWriter):
        self.w = w

    def meta(self, data: dict) -> None:
        self.w.meta({"campaign": "bench", "test": "t2 ‖ t3", **data})

    def step(self, data: dict) -> None:
        self.w.step(data)

    def component(self, name: str, data: dict) -> None:
        self.w.component(name, data)


def _avtest_run(net_dir: Path, seed: int) -> tuple[float, int]:
    with tempfile.TemporaryDirectory() as tmp:
        writer = RunLogWriter(Path(tmp) / "bench.mcap")
        t0 = time.perf_counter()
        trace, _ = run_pedestrian(net_dir, make_sut("component-av", {}, []), seed, _Writer(writer))
        writer.verdict({"verdict": "pass"})
        writer.close()
        return time.perf_counter() - t0, len(trace)


def _bare_run(net_dir: Path, seed: int, steps: int) -> float:
    meta = load_meta(net_dir)
    substeps = int(round(DT / SIM_STEP))
    t0 = time.perf_counter()
    with SumoSession(net_dir / f"{net_dir.name}.net.xml", step_length=SIM_STEP, seed=seed) as sim:
        sim.vehicle_type("sut", accel=2.5, decel=5.0, max_speed=10.0, sigma=0.0)
        sim.add_vehicle("ego", meta["car"]["route"], "sut", depart_pos=5.0)
        ped = meta["pedestrian"]
        sim.add_person("ped", ped["start_edge"], ped["start_pos"], ped["walk"], 5.0)
        step = sim.ts.simulationStep
        for _ in range(1 + steps * substeps):
            step()
    return time.perf_counter() - t0


def run_sim_bench(repeats: int = 5, as_json: bool = False) -> int:
    """Print the table; the exit code is 0 (the ratio is reported, not enforced)."""
    net_dir = networks_dir() / "crosswalk"
    if not net_dir.is_dir():
        raise SimulationError(f"network crosswalk not found in {net_dir.parent}")
    avtest_times, bare_times, steps = [], [], 0
    with progress_bar("bench sim", 2 * repeats) as advance:
        for r in range(repeats):
            seconds, steps = _avtest_run(net_dir, 1 + r)
            avtest_times.append(seconds)
            advance()
            bare_times.append(_bare_run(net_dir, 1 + r, steps))
            advance()
    a, b = statistics.median(avtest_times), statistics.median(bare_times)
    rows = [
        {
            "what": "avtest pedestrian run (tester, component-av, logging)",
            "seconds": a,
            "steps_per_s": steps / a,
        },
        {
            "what": "bare libsumo stepping, same network and actors",
            "seconds": b,
            "steps_per_s": steps / b,
        },
    ]
    overhead = a / b - 1
    if as_json:
        print(
            json.dumps(
                {
                    "rows": rows,
                    "discrete_steps": steps,
                    "sumo_steps_per_discrete": int(round(DT / SIM_STEP)),
                    "overhead": overhead,
                    "repeats": repeats,
                },
                indent=2,
            )
        )
        return 0
    print(
        f"pedestrian run on crosswalk: {steps} discrete steps of {DT} s ({int(round(DT / SIM_STEP))} SUMO steps each), median of {repeats}"
    )
    print(
        format_table(
            ["what", "seconds", "discrete steps/s"],
            [[r["what"], r["seconds"], r["steps_per_s"]] for r in rows],
        )
    )
    verdict = "within" if overhead <= TARGET_OVERHEAD else "above"
    print(
        f"\navtest / bare = {a / b:.2f} (overhead {100 * overhead:.0f} %, {verdict} the {100 * TARGET_OVERHEAD:.0f} % goal)"
    )
    return 0
