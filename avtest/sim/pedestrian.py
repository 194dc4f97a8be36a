"""Example 3.1 in SUMO: the system under test drives towards the crossing of ``crosswalk``; the
pedestrian tester follows the case's discrete strategy.

Grounding: cells of CELL metres along the car's route counted from its start, speed levels of
SPEED_UNIT m/s, one discrete step = DT seconds = DT / SIM_STEP simulation steps. The pedestrian
walks to the kerb and waits there (speed 0) until the strategy sends it onto the crossing;
``ped = cw`` holds while it is on the crossing edge.

The tester must be on the crossing at exactly the discrete step after the strategy commands it
(the test depends on it stepping on when the car is at full speed and the braking distance
away), so its motion is made deterministic: a pedestrian type without speed deviation (SUMO's
default pedestrian draws a random speed factor) and the striping model without dawdling (random
slow-downs every simulation step). It then walks exactly WALK_SPEED, slows down to arrive
exactly at HOLD_AT on the kerb's walking area at a discrete step, and one discrete step at
WALK_SPEED from there takes it onto the crossing, whatever the seed.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from avtest.errors import SimulationError
from avtest.scenarios.pedestrian import V_MAX, Geometry, GR1StepOnStrategy, StepOnStrategy
from avtest.sim.sumo import SumoSession
from avtest.sim.sut import Command, Observation, Obstacle, SystemUnderTest

__all__ = ["PedestrianGrounding", "run_pedestrian", "CELL", "SPEED_UNIT", "DT", "SIM_STEP"]

# the tester's strategy: the rule of Section 3.4, or the GR(1)-synthesized one (they agree)
STRATEGIES = {"rule": StepOnStrategy, "agent": GR1StepOnStrategy}
CELL = 2.5  # metres per cell
SPEED_UNIT = 2.5  # m/s per speed level: level 4 = 10 m/s
DT = 0.25  # seconds per discrete step
SIM_STEP = 0.05  # seconds per SUMO step
CAR_START = 5.0  # front bumper's start, metres along the route (the car is 5 m long)
HOLD_AT = 2.45  # metres into the kerb's walking area where the pedestrian waits (see WALK_SPEED)
WALK_SPEED = 1.5  # m/s: one discrete step from HOLD_AT reaches the crossing (~2.63 m in)
PEDESTRIAN_TYPE = "tester_ped"
# the striping pedestrian model without random slow-downs (its default dawdling is 0.2)
DETERMINISTIC_PEDESTRIANS = (
    "--pedestrian.model",
    "striping",
    "--pedestrian.striping.dawdling",
    "0",
)
_ARRIVED = 1e-6  # metres: a pedestrian this close to its target has arrived
ACCEL = 2.5  # m/s², the car's strongest acceleration: one speed level per discrete step
EMERGENCY_DECEL = 9.0  # m/s², its strongest braking
STAND_AT = 4.8  # position on the crossing lane (from its north end) in the middle of the car's lane


@dataclass(frozen=True)
class PedestrianGrounding:
    """Discrete cells and speed levels ↔ positions and speeds on the crosswalk network."""

    crossing_start: float  # metres along the car's route where the crossing begins
    road_length: float
    cell: float = CELL
    speed_unit: float = SPEED_UNIT
    start: float = CAR_START

    @functools.cached_property
    def geometry(self) -> Geometry:
        return Geometry(
            road_end=int((self.road_length - self.start) // self.cell) - 1,
            crosswalk=int((self.crossing_start - self.start) // self.cell),
        )

    def cell_of(self, position: float) -> int:
        road_end = self.geometry.road_end
        return min(max(int(math.floor((position - self.start) / self.cell)), 0), road_end)

    def level_of(self, speed: float) -> int:
        return min(max(int(round(speed / self.speed_unit)), 0), V_MAX + 1)


def sut_vehicle_type(sim: SumoSession, max_speed: float) -> None:
    """The vehicle type ``sut`` of every case: the grounding's acceleration and braking limits,
    no driver imperfection (sigma 0) and no random speed factor."""
    sim.vehicle_type(
        "sut",
        accel=ACCEL,
        decel=5.0,
        emergency_decel=EMERGENCY_DECEL,
        max_speed=max_speed,
        sigma=0.0,
        speed_factor=1.0,
        speed_deviation=0.0,
    )


def load_meta(net_dir: Path) -> dict:
    """The ids a simulator needs (networks/<name>/meta.json)."""
    try:
        return json.loads((net_dir / "meta.json").read_text())
    except FileNotFoundError:
        raise SimulationError(f"network {net_dir.name} has no meta.json") from None


def run_pedestrian(
    net_dir: Path,
    sut: SystemUnderTest,
    seed: int,
    writer: Any,
    visibility: str = "high",
    max_steps: int = 160,
    setup: Callable[[SumoSession], None] | None = None,
    strategy: str = "agent",
) -> tuple[list[dict], Geometry]:
    """One run: the discrete trace (the labels logged at every step) and the cells it was on.

    ``setup`` may add actors after the car and the pedestrian, before the first step (the
    background traffic of ``avtest bench sim``); the run neither observes nor logs them.
    """
    meta = load_meta(net_dir)
    net_file = net_dir / f"{net_dir.name}.net.xml"
    crossing = meta["crossing"]
    cross_start, cross_end = crossing["route_pos"]
    cross_edge, kerb = crossing["edge"], meta["walkingareas"]["south"]
    walk_line = (cross_start + cross_end) / 2  # the pedestrian's line across the car's lane
    grounding = PedestrianGrounding(cross_start, _route_length(net_file, meta))
    g = grounding.geometry
    if strategy not in STRATEGIES:
        raise SimulationError(
            f"unknown pedestrian strategy {strategy!r}: use {', '.join(STRATEGIES)}"
        )
    strategy = STRATEGIES[strategy](g)
    report_time = getattr(writer, "timing", None)  # wall times stay out of the log (determinism)
    if report_time is not None:
        report_time("synthesis", getattr(strategy, "seconds", 0.0))
    substeps = int(round(DT / SIM_STEP))
    trace: list[dict] = []
    session = SumoSession(net_file, SIM_STEP, seed, extra=DETERMINISTIC_PEDESTRIANS)
    with session as sim:
        # SUMO's own driver (sumo-default) is configured for the test's speed limit
        top = V_MAX * SPEED_UNIT if sut.name == "sumo-default" else 12.5
        sut_vehicle_type(sim, top)
        sim.add_vehicle("ego", meta["car"]["route"], "sut", depart_pos=CAR_START, depart_speed=0.0)
        # the tester: SUMO's pedestrian without the random speed factor, walking WALK_SPEED
        sim.vehicle_type(
            PEDESTRIAN_TYPE, base="DEFAULT_PEDTYPE", speed_factor=1.0, speed_deviation=0.0
        )
        ped = meta["pedestrian"]
        sim.add_person(
            "ped", ped["start_edge"], ped["start_pos"], ped["walk"], 5.0, ptype=PEDESTRIAN_TYPE
        )
        sim.set_person_speed("ped", WALK_SPEED)
        if setup is not None:
            setup(sim)
        sim.step()
        phase = "approach"  # → "waiting" at the kerb → "crossing" → "standing" in the car's lane
        stopped_for = 0
        writer.meta(
            {
                "case": "pedestrian",
                "network": net_dir.name,
                "seed": seed,
                "sut": sut.name,
                "grounding": {
                    "cell": grounding.cell,
                    "speed_unit": grounding.speed_unit,
                    "dt": DT,
                    "sim_step": SIM_STEP,
                    "road_end": g.road_end,
                    "crosswalk": g.crosswalk,
                },
                "strategy": strategy.summary(),
                "crossing_position": cross_start,
                "backend": sim.backend,
            }
        )
        for k in range(max_steps):
            if "ego" not in sim.vehicles():
                break
            car = sim.vehicle_state("ego")
            position = CAR_START + car["distance"]
            person = sim.person_state("ped") if "ped" in sim.persons() else None
            now = sim.time
            stamp = round(now, 6)  # the logged time
            on_crossing = person is not None and person["edge"] == cross_edge
            if phase == "approach" and person is not None and person["edge"] == kerb:
                if _walk_towards(sim, HOLD_AT - person["lane_pos"]):
                    phase = "waiting"  # at the kerb
            elif phase == "crossing" and on_crossing:  # it walks towards the crossing's start
                if _walk_towards(sim, person["lane_pos"] - STAND_AT):
                    phase = "standing"  # on the crossing, in the car's lane
            labels = {
                "x_car": grounding.cell_of(position),
                "v": grounding.level_of(car["speed"]),
                "ped": "cw" if on_crossing else "off",
                "vis": visibility,
            }
            command = strategy.decide(labels)
            if trace and trace[-1]["commanded"] == "cw" and not on_crossing:
                raise SimulationError(
                    f"step {k}: the pedestrian tester was commanded onto the crossing but is on "
                    f"{person['edge'] if person else 'no edge (it left the simulation)'}"
                )
            obstacles = ()
            if person is not None:  # distance to the pedestrian's walking line
                d = walk_line - position
                obstacles = (Obstacle("ped", "pedestrian", d, d, on_crossing),)
            obs = Observation(
                k, now, car["speed"], position, cross_start, obstacles, visibility, DT
            )
            act = sut.act(obs)
            writer.step(
                {
                    "k": k,
                    "time": stamp,
                    "sut": {
                        **car,
                        "position": position,
                        "cell": labels["x_car"],
                        "level": labels["v"],
                    },
                    "testers": {
                        "ped": {
                            "state": labels["ped"],
                            "commanded": command["ped"],
                            **({} if person is None else person),
                        }
                    },
                    "labels": labels,
                    "history": {"stepped": command["ped"] == "cw"},
                    "obstacles": [],
                    "command": {"speed": act.speed, "emergency": act.emergency},
                }
            )
            for name, io in sut.components().items():
                writer.component(name, {"k": k, "time": stamp, **io})
            trace.append({**labels, "commanded": command["ped"]})
            # the end: stopped before the crossing for a while, or past it
            if labels["v"] == 0 and labels["ped"] == "cw":
                stopped_for += 1
            if stopped_for >= 8 or labels["x_car"] > g.crosswalk + 2:
                break
            _apply(sim, act, car["speed"])
            if command["ped"] == "cw" and phase in ("approach", "waiting"):
                sim.set_person_speed("ped", WALK_SPEED)
                phase = "crossing"
            sim.step(substeps)
    return [{k: v for k, v in t.items() if k != "commanded"} for t in trace], g


def _walk_towards(sim: SumoSession, gap: float) -> bool:
    """Stop the tester if it is ``gap`` metres from its target, slow it down to arrive there at
    the next discrete step if it is closer than one step's walk; True once it has arrived."""
    if gap <= _ARRIVED:
        sim.set_person_speed("ped", 0.0)
        return True
    if gap < WALK_SPEED * DT:
        sim.set_person_speed("ped", gap / DT)
    return False


def _apply(sim: SumoSession, act: Command, speed: float) -> None:
    """Drive the commanded speed within the car's physics (ACCEL up, EMERGENCY_DECEL down)."""
    if act.speed is None:
        return
    reachable = min(max(act.speed, speed - EMERGENCY_DECEL * DT), speed + ACCEL * DT)
    sim.command_speed("ego", max(reachable, 0.0), DT)


@functools.lru_cache(maxsize=8)
def _edge_lengths(net_file: Path) -> dict[str, float]:
    import sumolib

    net = sumolib.net.readNet(str(net_file), withInternal=True)
    return {e.getID(): e.getLength() for e in net.getEdges(withInternal=True)}


def _route_length(net_file: Path, meta: dict) -> float:
    lengths = _edge_lengths(net_file)
    through_crossing = meta["crossing"]["route_pos"][1] - meta["crossing"]["route_pos"][0]
    return sum(lengths[e] for e in meta["car"]["route"]) + through_crossing
