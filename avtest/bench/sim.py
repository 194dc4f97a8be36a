"""``avtest bench sim``: discrete steps per second of a pedestrian run, against bare libsumo.

Both are measured in this process, one after the other, on the same network with the same
vehicle and pedestrian and the same number of SUMO steps, from starting SUMO to closing it: the
avtest run (tester strategy, component-av, grounding, MCAP logging) and bare ``simulationStep``
calls with no queries.

Two scenes: the pedestrian run alone (two actors: SUMO does almost nothing per step, so the
ratio mostly shows avtest's fixed cost per step), and the same run on a busy street, with cars
and pedestrians on both sidewalks added to both the avtest and the bare run (avtest neither
observes nor logs them; SUMO simulates them).
"""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from avtest.bench.table import format_table, progress_bar
from avtest.errors import SimulationError
from avtest.logs.mcap_log import RunLogWriter, TaggedWriter
from avtest.sim.groundings import run_case
from avtest.sim.networks import networks_dir
from avtest.sim.sumo import SumoSession
from avtest.sim.sumo.common import (
    DETERMINISTIC_PEDESTRIANS,
    DT,
    PEDESTRIAN_TYPE,
    SIM_STEP,
    find_place,
)
from avtest.sim.sumo.pedestrian import PedestrianGrounding, pedestrian_start
from avtest.sim.sumo.places import Place
from avtest.sim.systems import make_sut

TARGET_OVERHEAD = 0.25
# where an avtest run's time goes (avtest.sim.engine.run_grounding's clock, and the rest)
PARTS = ("simulator", "observe", "sut", "log", "other")
CAR_EVERY = 1.5  # seconds between the busy street's cars (2400 cars/h, a full lane)
WALKERS = 20  # pedestrians walking along each sidewalk of the busy street

Setup = Callable[[SumoSession], None]


def busy_street(ids: dict, horizon: float = 40.0) -> Setup:
    """Background actors at the crossing (``ids``: the pedestrian place's), all on the crossing's
    side the car comes from and moving away from it: a car every CAR_EVERY seconds up to
    *horizon* leaving the crossing on the oncoming lane, and WALKERS pedestrians walking along
    each sidewalk. None of them meets the car under test or the tester (cars approaching the
    crossing would make the tester wait at the kerb)."""

    near, far = ids["walk"]  # the sidewalks' edges: the approach's and the oncoming exit's

    def setup(sim: SumoSession) -> None:
        for i in range(int(horizon / CAR_EVERY)):
            sim.add_vehicle(f"bg_car{i}", [far], depart=i * CAR_EVERY)
        for i in range(WALKERS):  # both sidewalks before the crossing, walking away from it
            sim.add_person(f"bg_s{i}", near, 1.5 + 3.5 * i, [near], 0.5, 0.0)
            sim.add_person(f"bg_n{i}", far, 1.0 + 3.5 * i, [far], 77.0, 0.0)

    return setup


def _avtest_run(
    net_dir: Path, seed: int, folder: Path, setup: Setup | None = None
) -> tuple[float, int, dict[str, float]]:
    """One avtest run, timed from making the system under test to the log's rename into
    ``folder`` (the bench's folder is made once; the log is deleted after the timing, as a
    campaign keeps its logs), and where its time went (seconds per part, ``other``: making the
    system, the grounding and its scenario)."""
    path = folder / f"bench-{seed}.mcap"
    clock: dict[str, float] = {}
    t0 = time.perf_counter()
    writer = RunLogWriter(path)
    sut = make_sut("component-av", {}, [])
    log = TaggedWriter(writer, campaign="bench", test="t2 ‖ t3")
    t1 = time.perf_counter()
    trace = run_case("pedestrian", sut, seed, log, network=net_dir, setup=setup, clock=clock).trace
    t2 = time.perf_counter()
    writer.verdict({"verdict": "pass"})
    writer.close()
    seconds = time.perf_counter() - t0
    clock["log"] = clock.get("log", 0.0) + (t1 - t0) + (time.perf_counter() - t2)
    clock["other"] = max(0.0, seconds - sum(v for k, v in clock.items() if k != "other"))
    path.unlink()
    return seconds, len(trace), clock


def _bare_run(net_dir: Path, seed: int, steps: int, setup: Setup | None = None) -> float:
    ids = crossing_place(net_dir).ids
    substeps = int(round(DT / SIM_STEP))
    t0 = time.perf_counter()
    net_file = net_dir / f"{net_dir.name}.net.xml"
    with SumoSession(net_file, SIM_STEP, seed, extra=DETERMINISTIC_PEDESTRIANS) as sim:
        sim.vehicle_type("sut", accel=2.5, decel=5.0, max_speed=10.0, sigma=0.0)
        sim.add_vehicle(
            "ego", ids["route"], "sut", depart_pos=5.0, depart_lane=str(ids["lane_index"])
        )
        sim.vehicle_type(
            PEDESTRIAN_TYPE, base="DEFAULT_PEDTYPE", speed_factor=1.0, speed_deviation=0.0
        )
        edge, pos = pedestrian_start(ids, 2.0)
        sim.add_person("ped", edge, pos, ids["walk"], ids["arrival"], ptype=PEDESTRIAN_TYPE)
        if setup is not None:
            setup(sim)
        step = sim.ts.simulationStep
        for _ in range(1 + steps * substeps):
            step()
    return time.perf_counter() - t0


def crossing_place(net_dir: Path) -> Place:
    """The pedestrian case's first place on the network (the one its runs take)."""
    return find_place(PedestrianGrounding, net_dir, None)


def _scene(net_dir: Path, name: str, setup: Setup | None, repeats: int, advance) -> dict:
    """Medians of the avtest and the bare run of one scene and of their ratio per seed,
    interleaved over seeds 1, 2, …,
    each avtest run after an untimed one of the same seed: the tester strategy's synthesis for
    the seed's scenario and the first imports are one-off costs (cached), not stepping costs
    (measured: 650 and 240 ms for the first two runs, 19 ms after)."""
    avtest_times, bare_times, ratios, steps = [], [], [], 0
    clocks: list[dict[str, float]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(1, repeats + 1):
            _avtest_run(net_dir, seed, Path(tmp), setup)  # warm-up
            seconds, steps, clock = _avtest_run(net_dir, seed, Path(tmp), setup)
            avtest_times.append(seconds)
            clocks.append(clock)
            advance()
            bare_times.append(_bare_run(net_dir, seed, steps, setup))
            ratios.append(seconds / bare_times[-1])
            advance()
    a, b = statistics.median(avtest_times), statistics.median(bare_times)
    # the ratio of each avtest run to the bare run right after it, the median over the seeds:
    # the machine's speed drifts between runs (bare runs of one scene measured 850–1600 µs per
    # step in one session), a pair sees the same speed
    ratio = statistics.median(ratios)
    return {
        "scene": name,
        "discrete_steps": steps,
        "rows": [
            {
                "what": "avtest pedestrian run (tester, component-av, logging)",
                "seconds": a,
                "steps_per_s": steps / a,
                "us_per_step": 1e6 * a / steps,
            },
            {
                "what": "bare libsumo stepping, same network and actors",
                "seconds": b,
                "steps_per_s": steps / b,
                "us_per_step": 1e6 * b / steps,
            },
        ],
        "ratio": ratio,
        "ratio_range": [min(ratios), max(ratios)],
        "overhead": ratio - 1,
        "overhead_us_per_step": 1e6 * (a - b) / steps,
        # where an avtest run's time goes (medians over the runs), beside the bare run's
        "parts_us_per_step": {
            part: 1e6 * statistics.median(c.get(part, 0.0) for c in clocks) / steps
            for part in PARTS
        },
        "bare_us_per_step": 1e6 * b / steps,
    }


def run_sim_bench(repeats: int = 5, as_json: bool = False) -> int:
    """Print the table; the exit code is 0 (the ratio is reported, not enforced)."""
    net_dir = networks_dir() / "crosswalk"
    if not net_dir.is_dir():
        raise SimulationError(f"network crosswalk not found in {net_dir.parent}")
    busy = busy_street(crossing_place(net_dir).ids)
    with progress_bar("bench sim", 4 * repeats, lines=True) as advance:
        scenes = [
            _scene(net_dir, "pedestrian", None, repeats, advance),
            _scene(net_dir, "busy street", busy, repeats, advance),
        ]
    substeps = int(round(DT / SIM_STEP))
    if as_json:
        first = scenes[0]
        print(
            json.dumps(
                {
                    "rows": first["rows"],
                    "discrete_steps": first["discrete_steps"],
                    "sumo_steps_per_discrete": substeps,
                    "overhead": first["overhead"],
                    "repeats": repeats,
                    "scenes": scenes,
                    "busy_street": {"car_every_s": CAR_EVERY, "walkers_per_sidewalk": WALKERS},
                },
                indent=2,
            )
        )
        return 0
    print(
        f"pedestrian run on crosswalk: {scenes[0]['discrete_steps']} discrete steps of {DT} s "
        f"({substeps} SUMO steps each), median of {repeats}, each avtest run after an untimed "
        "warm-up of its seed (strategy synthesis, imports); busy street: the same run with a "
        f"car leaving the crossing every {CAR_EVERY:g} s and {WALKERS} pedestrians on each sidewalk"
    )
    print(
        format_table(
            ["scene", "what", "ms", "discrete steps/s", "µs/step"],
            [
                [s["scene"], r["what"], 1e3 * r["seconds"], r["steps_per_s"], r["us_per_step"]]
                for s in scenes
                for r in s["rows"]
            ],
        )
    )
    print()
    names = {
        "simulator": "SUMO with the commands",
        "observe": "observing",
        "sut": "component-av",
        "log": "logging",
        "other": "the rest",
    }
    for s in scenes:
        parts = ", ".join(f"{names[p]} {s['parts_us_per_step'][p]:.0f}" for p in PARTS)
        print(
            f"{s['scene']}, avtest's µs per discrete step: {parts} "
            f"(bare libsumo: {s['bare_us_per_step']:.0f})"
        )
    print()
    for s in scenes:
        verdict = "within" if s["overhead"] <= TARGET_OVERHEAD else "above"
        low, high = s["ratio_range"]
        print(
            f"{s['scene']}: avtest / bare = {s['ratio']:.2f}, the median of each run's ratio to "
            f"the bare run after it ({low:.2f}–{high:.2f}; overhead {100 * s['overhead']:.0f} %, "
            f"{s['overhead_us_per_step']:.0f} µs per discrete step of the median runs; "
            f"{verdict} the {100 * TARGET_OVERHEAD:.0f} % goal)"
        )
    return 0
