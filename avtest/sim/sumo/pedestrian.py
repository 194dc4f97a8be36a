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

Options: ``setup(sim)`` adds actors after the car and the pedestrian, before the first step
(the background traffic of ``avtest bench sim``); the run neither observes nor logs them.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from avtest.errors import SimulationError
from avtest.scenarios.pedestrian import V_MAX, Geometry
from avtest.sim.engine import Step
from avtest.sim.groundings import register
from avtest.sim.sumo.common import (
    DETERMINISTIC_PEDESTRIANS,
    DT,
    PEDESTRIAN_TYPE,
    SIM_STEP,
    SumoGrounding,
    drive,
    lane_table,
    load_meta,
    sut_vehicle_type,
)
from avtest.sim.sumo.session import SumoSession
from avtest.sim.sut import Command, Observation
from avtest.sim.views import ConflictView, Obstacle

__all__ = ["PedestrianGrounding", "CrosswalkCells", "CELL", "SPEED_UNIT"]

CELL = 2.5  # metres per cell
SPEED_UNIT = 2.5  # m/s per speed level: level 4 = 10 m/s
STANDING = 0.1  # m/s: slower than this the car stands (speed level 0)
CAR_START = 5.0  # front bumper's start, metres along the route (the car is 5 m long)
HOLD_AT = 2.45  # metres into the kerb's walking area where the pedestrian waits (see WALK_SPEED)
WALK_SPEED = 1.5  # m/s: one discrete step from HOLD_AT reaches the crossing (~2.63 m in)
_ARRIVED = 1e-6  # metres: a pedestrian this close to its target has arrived
STAND_AT = 4.8  # position on the crossing lane (from its north end) in the middle of the car's lane


@dataclass(frozen=True)
class CrosswalkCells:
    """Discrete cells and speed levels ↔ positions and speeds on the crosswalk network.

    The cells are anchored at the crossing: the crosswalk's cell begins exactly where the
    crossing begins, so "stopped before the crosswalk" (``stop_cw``) means the car's front is
    before the crossing, wherever the car started. The car's start (``start``, up to one cell
    behind the first boundary) is cell 0.
    """

    crossing_start: float  # metres along the car's route where the crossing begins
    road_length: float
    cell: float = CELL
    speed_unit: float = SPEED_UNIT
    start: float = CAR_START  # where the car's front starts, metres along its route

    @functools.cached_property
    def crosswalk(self) -> int:
        """The crosswalk's cell: the whole cells between the car's start and the crossing."""
        return int((self.crossing_start - self.start) // self.cell)

    @functools.cached_property
    def origin(self) -> float:
        """Where cell 0 begins (metres along the route): whole cells before the crossing."""
        return self.crossing_start - self.crosswalk * self.cell

    @functools.cached_property
    def geometry(self) -> Geometry:
        return Geometry(
            road_end=int((self.road_length - self.origin) // self.cell) - 1,
            crosswalk=self.crosswalk,
        )

    def cell_of(self, position: float) -> int:
        road_end = self.geometry.road_end
        return min(max(int(math.floor((position - self.origin) / self.cell)), 0), road_end)

    def level_of(self, speed: float) -> int:
        """The speed level: 0 only while the car stands (below STANDING m/s), else the speed
        in SPEED_UNITs rounded, at least 1 (a car rolling at 1 m/s has not stopped)."""
        if speed < STANDING:
            return 0
        return min(max(int(round(speed / self.speed_unit)), 1), V_MAX + 1)


@register
class PedestrianGrounding(SumoGrounding):
    """The crosswalk: the SUT's car on its route, the tester pedestrian at the kerb."""

    case = "pedestrian"
    network = "crosswalk"
    max_steps = 160
    extra = DETERMINISTIC_PEDESTRIANS

    def start(self, sim: SumoSession) -> dict:
        meta = load_meta(self.setup.network)
        self.route = meta["car"]["route"]
        cross_start, cross_end = meta["crossing"]["route_pos"]
        self.cross_start = cross_start
        self.cross_edge, self.kerb = meta["crossing"]["edge"], meta["walkingareas"]["south"]
        self.walk_line = (cross_start + cross_end) / 2  # the pedestrian's line across the lane
        self.car_start = self.scenario["car_start"]
        self.cells = CrosswalkCells(
            cross_start, _route_length(self.net_file, meta), start=self.car_start
        )
        g = self.cells.geometry
        structure = self.setup.structure
        objective = None if structure is None else str(structure.objective.guarantee)
        make = self.library_case.strategy(self.strategy_name)
        self.strategy = make(g, objective, self.setup.visibility)
        self.visibility = self.strategy.visibility  # the weather the test asks for
        self.synthesis_seconds = getattr(self.strategy, "seconds", 0.0)
        # SUMO's own driver (sumo-default) is configured for the test's speed limit
        sut_vehicle_type(sim, V_MAX * SPEED_UNIT if self.own_driver else 12.5)
        sim.add_vehicle("ego", self.route, "sut", depart_pos=self.car_start, depart_speed=0.0)
        # the tester: SUMO's pedestrian without the random speed factor, walking WALK_SPEED
        sim.vehicle_type(
            PEDESTRIAN_TYPE, base="DEFAULT_PEDTYPE", speed_factor=1.0, speed_deviation=0.0
        )
        ped = meta["pedestrian"]
        ped_start = self.scenario["ped_start"]
        sim.add_person("ped", ped["start_edge"], ped_start, ped["walk"], 5.0, ptype=PEDESTRIAN_TYPE)
        sim.set_person_speed("ped", WALK_SPEED)
        if self.options.get("setup") is not None:
            self.options["setup"](sim)
        sim.step()
        self.phase = "approach"  # → "waiting" at the kerb → "crossing" → "standing" in the lane
        self.stopped_for = 0
        self.last_commanded = "off"
        return {
            "grounding": {
                "cell": self.cells.cell,
                "speed_unit": self.cells.speed_unit,
                # SUMO's pedestrians change speed at once (no acceleration model)
                "tester_limits": {"ped": {"max_speed": WALK_SPEED}},
                "dt": DT,
                "sim_step": SIM_STEP,
                "road_end": g.road_end,
                "crosswalk": g.crosswalk,
                "origin": round(self.cells.origin, 6),
            },
            "strategy": self.strategy.summary(),
            "visibility": self.visibility,
            "crossing_position": cross_start,
        }

    def model(self) -> Geometry:
        return self.cells.geometry

    def observe(self, sim: SumoSession, k: int) -> Step | None:
        if "ego" not in sim.vehicles():
            return None
        car = sim.vehicle_state("ego")
        position = self.car_start + car["distance"]
        person = sim.person_state("ped") if "ped" in sim.persons() else None
        on_crossing = person is not None and person["edge"] == self.cross_edge
        if self.phase == "approach" and person is not None and person["edge"] == self.kerb:
            if _walk_towards(sim, HOLD_AT - person["lane_pos"]):
                self.phase = "waiting"  # at the kerb
        elif self.phase == "crossing" and on_crossing:  # it walks towards the crossing's start
            if _walk_towards(sim, person["lane_pos"] - STAND_AT):
                self.phase = "standing"  # on the crossing, in the car's lane
        labels = {
            "x_car": self.cells.cell_of(position),
            "v": self.cells.level_of(car["speed"]),
            "ped": "cw" if on_crossing else "off",
            "vis": self.visibility,
        }
        if self.last_commanded == "cw" and not on_crossing:
            raise SimulationError(
                f"step {k}: the pedestrian tester was commanded onto the crossing but is on "
                f"{person['edge'] if person else 'no edge (it left the simulation)'}"
            )
        commanded = self.strategy.decide(labels)["ped"]
        self.last_commanded = commanded
        obstacles = ()
        if person is not None:  # distance to the pedestrian's walking line
            d = self.walk_line - position
            obstacles = (Obstacle("ped", "pedestrian", d, d, on_crossing),)
        view = ConflictView(self.cross_start, obstacles)
        obs = Observation(k, sim.time, car["speed"], position, DT, self.visibility, view)
        tester = {"state": labels["ped"], "commanded": commanded, **(person or {})}
        record = {
            "sut": {**car, "position": position, "cell": labels["x_car"], "level": labels["v"]},
            "testers": {"ped": tester},
            "history": {"stepped": commanded == "cw"},
            "obstacles": [],
        }
        return Step(labels, obs, record, sim.time, {"speed": car["speed"], "ped": commanded})

    @classmethod
    def robustness(cls, meta: dict, steps: list[dict]) -> dict | None:
        """The metres the car's front stays before the crossing while the pedestrian is on it
        (the least over those steps): how close the car came to violating G(ped_cw -> F
        stop_cw) with the pedestrian in its way; None if the pedestrian never stepped on."""
        crossing = meta.get("crossing_position")
        on = [s for s in steps if s["testers"]["ped"]["state"] == "cw"]
        if crossing is None or not on:
            return None
        closest = min(on, key=lambda s: crossing - s["sut"]["position"])
        return {
            "value": round(crossing - closest["sut"]["position"], 6),
            "guarantee": "the car's front stays before the crossing while the pedestrian is on it",
            "step": closest["k"],
        }

    def finished(self, step: Step) -> bool:
        """Stopped before the crossing for a while, or past it."""
        labels = step.labels
        if labels["v"] == 0 and labels["ped"] == "cw":
            self.stopped_for += 1
        return self.stopped_for >= 8 or labels["x_car"] > self.cells.geometry.crosswalk + 2

    def apply(self, sim: SumoSession, step: Step, command: Command | None) -> None:
        drive(sim, command, step.state["speed"])
        if step.state["ped"] == "cw" and self.phase in ("approach", "waiting"):
            sim.set_person_speed("ped", WALK_SPEED)
            self.phase = "crossing"
        sim.step(self.substeps)


def _walk_towards(sim: SumoSession, gap: float) -> bool:
    """Stop the tester if it is ``gap`` metres from its target, slow it down to arrive there at
    the next discrete step if it is closer than one step's walk; True once it has arrived."""
    if gap <= _ARRIVED:
        sim.set_person_speed("ped", 0.0)
        return True
    if gap < WALK_SPEED * DT:
        sim.set_person_speed("ped", gap / DT)
    return False


def _route_length(net_file: Path, meta: dict[str, Any]) -> float:
    lanes = lane_table(net_file)  # an edge is as long as its lanes
    through_crossing = meta["crossing"]["route_pos"][1] - meta["crossing"]["route_pos"][0]
    return sum(lanes[f"{e}_0"][0] for e in meta["car"]["route"]) + through_crossing
