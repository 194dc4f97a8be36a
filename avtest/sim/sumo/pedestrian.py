"""Example 3.1 in SUMO: the system under test drives towards a crossing; the pedestrian tester
follows the case's discrete strategy.

Places (:func:`crossing_places`): every crossing of a network that a car drives straight over,
from each approach, found from the network's geometry (shipped: ``crosswalk``, whose first place
is ``cw_c0@east_1``; any ``.net.xml`` with crossings and sidewalks works the same way).

Grounding: cells of CELL metres along the car's route counted from its start, speed levels of
SPEED_UNIT m/s, one discrete step = DT seconds = DT / SIM_STEP simulation steps. The pedestrian
walks to the kerb and waits there (speed 0) until the strategy sends it onto the crossing;
``ped = cw`` holds while it is on the crossing edge.

The tester must be on the crossing at exactly the discrete step after the strategy commands it
(the test depends on it stepping on when the car is at full speed and the braking distance
away), so its motion is made deterministic: a pedestrian type without speed deviation (SUMO's
default pedestrian draws a random speed factor) and the striping model without dawdling (random
slow-downs every simulation step). It then walks exactly WALK_SPEED, slows down to arrive
exactly at the place's ``hold_at`` on the kerb's walking area at a discrete step (half a step's
walk before the crossing, on the path SUMO walks across the area), and one discrete step at
WALK_SPEED from there takes it onto the crossing, whatever the seed. On the crossing it walks to
``stand_at``, the middle of the car's lane.

Options: ``setup(sim)`` adds actors after the car and the pedestrian, before the first step
(the background traffic of ``avtest bench sim``); the run neither observes nor logs them.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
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
    sut_vehicle_type,
)
from avtest.sim.sumo.places import (
    Place,
    RoadNetwork,
    distance_to_polygon,
    shape_length,
    side_of,
    strip_span,
    unit,
    walking_path_length,
)
from avtest.sim.sumo.session import SumoSession
from avtest.sim.sut import Command, Observation
from avtest.sim.views import ConflictView, Obstacle

__all__ = [
    "PedestrianGrounding",
    "CrosswalkCells",
    "CELL",
    "SPEED_UNIT",
    "crossing_places",
    "pedestrian_start",
]

CELL = 2.5  # metres per cell
SPEED_UNIT = 2.5  # m/s per speed level: level 4 = 10 m/s
STANDING = 0.1  # m/s: slower than this the car stands (speed level 0)
CAR_START = 5.0  # front bumper's start, metres along the route (the car is 5 m long)
WALK_SPEED = 1.5  # m/s: one discrete step from the place's hold_at reaches the crossing
_ARRIVED = 1e-6  # metres: a pedestrian this close to its target has arrived


@dataclass(frozen=True)
class CrosswalkCells:
    """Discrete cells and speed levels ↔ positions and speeds along the car's route.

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
    home_place = "cw_c0@east_1"
    looks_for = "a crossing a car drives straight over"
    max_steps = 160
    extra = DETERMINISTIC_PEDESTRIANS

    @classmethod
    def places(cls, network: RoadNetwork) -> list[Place]:
        """Every crossing a car drives straight over, from each approach (:func:`crossing_places`)."""
        return crossing_places(network)

    def start(self, sim: SumoSession) -> dict:
        ids = self.place.ids
        self.route = ids["route"]
        cross_start, _ = ids["crossing_span"]
        self.cross_start = cross_start
        self.cross_edge, self.kerb = ids["crossing"], ids["kerb"]
        self.hold_at, self.stand_at = ids["hold_at"], ids["stand_at"]
        # +1: the pedestrian walks the crossing lane forward (its position grows), -1: backward
        self.walk_sign = 1 if ids["crossing_forward"] else -1
        self.kerb_sign = 1 if ids["sidewalk_forward"] else -1  # the same on the walking area
        self.walk_line = ids["walk_line"]  # the pedestrian's line across the lane
        # the car starts car_start metres into its run-up: at most RUN_UP before the crossing
        # (a long approach is not driven in full), and the road is modelled up to ROAD_PAST
        # beyond it, so every place has cells like the shipped crosswalk's
        self.car_start = ids.get("run_up_from", 0.0) + self.scenario["car_start"]
        road = min(ids["route_length"], ids["crossing_span"][1] + ROAD_PAST)
        self.cells = CrosswalkCells(cross_start, road, start=self.car_start)
        g = self.cells.geometry
        structure = self.setup.structure
        objective = None if structure is None else str(structure.objective.guarantee)
        make = self.library_case.strategy(self.strategy_name)
        self.strategy = make(g, objective, self.setup.visibility)
        self.visibility = self.strategy.visibility  # the weather the test asks for
        self.synthesis_seconds = getattr(self.strategy, "seconds", 0.0)
        # SUMO's own driver (sumo-default) is configured for the test's speed limit
        sut_vehicle_type(sim, V_MAX * SPEED_UNIT if self.own_driver else 12.5)
        sim.add_vehicle(
            "ego",
            self.route,
            "sut",
            depart_pos=self.car_start,
            depart_speed=0.0,
            depart_lane=str(ids["lane_index"]),
        )
        # the tester: SUMO's pedestrian without the random speed factor, walking WALK_SPEED
        sim.vehicle_type(
            PEDESTRIAN_TYPE, base="DEFAULT_PEDTYPE", speed_factor=1.0, speed_deviation=0.0
        )
        start_edge, start_pos = pedestrian_start(ids, self.scenario["ped_gap"])
        sim.add_person(
            "ped", start_edge, start_pos, ids["walk"], ids["arrival"], ptype=PEDESTRIAN_TYPE
        )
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
        if not sim.has_vehicle("ego"):
            return None
        car = sim.vehicle_state("ego")
        position = self.car_start + car["distance"]
        person = sim.person_state_if_present("ped")
        on_crossing = person is not None and person["edge"] == self.cross_edge
        if self.phase == "approach" and person is not None and person["edge"] == self.kerb:
            if _walk_towards(sim, self.kerb_sign * (self.hold_at - person["lane_pos"])):
                self.phase = "waiting"  # at the kerb
        elif self.phase == "crossing" and on_crossing:  # it walks towards the crossing's start
            if _walk_towards(sim, self.walk_sign * (self.stand_at - person["lane_pos"])):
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


def pedestrian_start(ids: dict[str, Any], gap: float) -> tuple[str, float]:
    """The pedestrian's start: its sidewalk's edge and the position ``gap`` metres before the
    kerb's walking area (the sidewalk is walked towards the crossing's junction)."""
    edge, length, forward = ids["walk"][0], ids["sidewalk_length"], ids["sidewalk_forward"]
    return edge, round(length - gap if forward else gap, 3)


def crossing_places(network: RoadNetwork) -> list[Place]:
    """The pedestrian case's places: a crossing and the approach a car drives straight over it
    from, in its rightmost lane. From the geometry: where the car's path runs through the
    crossing (``crossing_span``, metres along its route), the crossing's end on the car's right
    (the kerb the tester waits at, its walking area ``kerb``, and the sidewalks it walks from
    and to), where the pedestrian waits on the walking area (``hold_at``, half a step's walk
    before the crossing: :func:`~avtest.sim.sumo.places.walking_path_length`) and where it
    stands in the car's lane (``stand_at``). A place needs sidewalks on both sides, a run-up of
    MIN_RUN_UP metres after the car's earliest start and ROAD_AFTER metres past the crossing."""
    found = []
    for crossing in network.crossings():
        lane = crossing.getLanes()[0]
        shape = [tuple(p) for p in lane.getShape()]
        a, b = shape[0], shape[-1]
        node = crossing.getFromNode()
        crossed = {e.getID(): e for e in crossing.getCrossingEdges()}
        for approach in sorted(node.getIncoming(), key=lambda e: e.getID()):
            if approach.getFunction() or not network.vehicle_lanes(approach):
                continue
            right_lane = network.vehicle_lanes(approach)[0]
            for from_lane, via, exit_edge in network.straight_connections(approach):
                if from_lane is not right_lane:
                    continue
                place = _crossing_place(
                    network, crossing, lane, a, b, crossed, from_lane, via, exit_edge
                )
                if place is not None:
                    found.append(place)
    return found


MIN_RUN_UP = 30.0  # metres from the car's latest start to the crossing: speed up, then brake
RUN_UP = 78.0  # metres of approach a run uses at most (the shipped crosswalk's)
ROAD_PAST = 38.0  # metres of road past the crossing the cells model at most (the crosswalk's)
ROAD_AFTER = 10.0  # metres of road the car needs past the crossing (the run ends there)
CAR_START_RANGE = (5.0, 30.0)
PED_GAP_RANGE = (1.0, 5.0)


def _crossing_place(
    network: RoadNetwork,
    crossing: Any,
    lane: Any,
    a: Any,
    b: Any,
    crossed: dict,
    from_lane: Any,
    via: Any,
    exit_edge: Any,
) -> Place | None:
    """The place of one crossing and one straight connection over it (None: the car's path
    misses the crossing)."""
    pieces = [from_lane, *network.internal_chain(via), network.vehicle_lanes(exit_edge)[0]]
    through = _through_crossing(pieces, a, b, lane.getWidth() / 2)
    if through is None:
        return None
    span, stand_at, at, route_length = through
    kerb_is_a = _kerb_is_start(at, a, b)
    approach, node = from_lane.getEdge(), crossing.getFromNode()
    why = (
        f"crossing {crossing.getID()} at junction {node.getID()}, {round(lane.getWidth(), 2)} m "
        f"wide; a car on {approach.getID()} → {exit_edge.getID()} drives over it "
        f"{round(span[0], 1)}–{round(span[1], 1)} m along its route"
    )
    ids: dict[str, Any] = {
        "crossing": crossing.getID(),
        "crossing_lane": lane.getID(),
        "junction": node.getID(),
        "route": [approach.getID(), exit_edge.getID()],
        "lane_index": from_lane.getIndex(),
        "crossing_span": span,
        "route_length": route_length,
        "stand_at": stand_at,
        "crossing_forward": kerb_is_a,
        "walk_line": round((span[0] + span[1]) / 2, 3),
        "run_up_from": round(max(0.0, span[0] - RUN_UP), 3),
    }
    problems, ranges = _road_problems(span, route_length)
    if not network.pedestrians_first(crossing):
        problems.append(
            "pedestrians give way to cars on this crossing (not a zebra): the tester could not "
            "step out in front of the car"
        )
    walk = _pedestrian_walk(network, crossed, node, lane, kerb_is_a)
    if isinstance(walk, str):
        problems.append(walk)
    else:
        ids.update(walk)
        gap_high = min(PED_GAP_RANGE[1], walk["sidewalk_length"] - 0.5)
        if gap_high < PED_GAP_RANGE[0]:
            problems.append(f"the sidewalk to the kerb is {walk['sidewalk_length']} m")
        else:
            ranges["ped_gap"] = (PED_GAP_RANGE[0], round(gap_high, 3))
    ident = f"{crossing.getID().lstrip(':')}@{approach.getID()}"
    return Place("pedestrian", ident, why, ids, ranges, tuple(problems))


def _through_crossing(
    pieces: list[Any], a: Any, b: Any, half_width: float
) -> tuple[list[float], float, Any, float] | None:
    """Where a route's lanes (``pieces``) run through the crossing a→b (``half_width`` to each
    side of its centre line): the span in metres along the route, the position on the crossing
    lane in the middle of the car's lane, the lane it happens on, and the route's length."""
    offset, span, along, at = 0.0, None, None, None
    for piece in pieces:
        hit = strip_span(piece, a, b, half_width)
        if hit is not None:
            first, last, middle = hit
            if span is None:
                span, along, at = [offset + first, offset + last], middle, piece
            else:
                span[1] = offset + last
        offset += piece.getLength()
    if span is None:
        return None
    return [round(span[0], 3), round(span[1], 3)], along, at, round(offset, 3)


def _kerb_is_start(lane: Any, a: Any, b: Any) -> bool:
    """Whether the crossing's start ``a`` (rather than its end ``b``) is on the right of the car
    driving ``lane`` where it meets the crossing's centre: the kerb the tester steps off."""
    from sumolib.geomhelper import polygonOffsetWithMinimumDistanceToPoint, positionAtShapeOffset

    centre = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
    shape = lane.getShape()
    near = polygonOffsetWithMinimumDistanceToPoint(centre, shape)
    p0 = positionAtShapeOffset(shape, max(near - 0.5, 0.0))
    p1 = positionAtShapeOffset(shape, min(near + 0.5, shape_length(shape)))
    return side_of(p0, unit(p0, p1), a) < 0


def _road_problems(
    span: list[float], route_length: float
) -> tuple[list[str], dict[str, tuple[float, float]]]:
    """What the road before and after the crossing allows: problems, and the car's start range."""
    problems, ranges = [], {}
    run_up = span[0] - MIN_RUN_UP
    if run_up < CAR_START_RANGE[0]:
        problems.append(
            f"the approach is {round(span[0], 1)} m; the case needs "
            f"{CAR_START_RANGE[0] + MIN_RUN_UP} m (a start {CAR_START_RANGE[0]} m in and "
            f"{MIN_RUN_UP} m to speed up and brake)"
        )
    else:
        ranges["car_start"] = (CAR_START_RANGE[0], round(min(CAR_START_RANGE[1], run_up), 3))
    if route_length - span[1] < ROAD_AFTER:
        problems.append(
            f"{round(route_length - span[1], 1)} m of road past the crossing; the case needs "
            f"{ROAD_AFTER} m"
        )
    return problems, ranges


def _pedestrian_walk(
    network: RoadNetwork, crossed: dict, node: Any, lane: Any, kerb_is_a: bool
) -> dict[str, Any] | str:
    """The tester's walk over the crossing lane ``lane`` from the kerb on the car's right: the
    walking areas at both ends, the sidewalks it walks from and to (of the crossed edges), where
    it waits (``hold_at``, half a step's walk before the crossing on the path SUMO walks across
    the kerb's area) and where its walk ends; a string: why there is none."""
    shape = lane.getShape()
    kerb_end, far_end = (shape[0], shape[-1]) if kerb_is_a else (shape[-1], shape[0])
    areas = network.walking_areas(node)
    kerb = min(areas, key=lambda w: distance_to_polygon(kerb_end, w.getShape()), default=None)
    far = min(areas, key=lambda w: distance_to_polygon(far_end, w.getShape()), default=None)
    start = _sidewalk_at(network, crossed, node, kerb)
    end = _sidewalk_at(network, crossed, node, far)
    if kerb is None or start is None:
        return "no sidewalk leads to the crossing on the car's right"
    if far is None or end is None:
        return "no sidewalk leaves the crossing on the car's left"
    (sidewalk, forward), (far_sidewalk, far_forward) = start, end
    path = walking_path_length(sidewalk.getShape(), forward, shape, kerb_is_a, kerb.getWidth())
    if path <= WALK_SPEED * DT:
        return (
            f"the path across the kerb's walking area is {round(path, 2)} m: too short to wait on"
        )
    # SUMO counts a walking area's positions the way its sidewalk is walked: forward from 0 up
    # to the path's length, backward down from it to 0
    half_step = WALK_SPEED * DT / 2
    far_length = far_sidewalk.getLength()
    into = min(ARRIVAL, far_length)  # the walk ends there, away from the junction
    return {
        "kerb": kerb.getEdge().getID(),
        "hold_at": round(path - half_step if forward else half_step, 3),
        "walk": [sidewalk.getEdge().getID(), far_sidewalk.getEdge().getID()],
        "sidewalk_length": round(sidewalk.getLength(), 3),
        "sidewalk_forward": forward,
        "arrival": round(far_length - into if far_forward else into, 3),
    }


ARRIVAL = 5.0  # metres into the far sidewalk where the pedestrian's walk ends


def _sidewalk_at(
    network: RoadNetwork, crossed: dict, node: Any, area: Any
) -> tuple[Any, bool] | None:
    """A sidewalk of the crossed edges whose end at the junction touches the walking area
    ``area``, and whether it is walked forward (towards its end) to get there."""
    if area is None:
        return None
    for edge_id in sorted(crossed):
        edge = crossed[edge_id]
        sidewalk = network.sidewalk(edge)
        if sidewalk is None:
            continue
        forward = edge.getToNode() is node
        shape = sidewalk.getShape()
        end = tuple(shape[-1] if forward else shape[0])
        if distance_to_polygon(end, area.getShape()) <= SIDEWALK_TOUCH:
            return sidewalk, forward
    return None


SIDEWALK_TOUCH = 1.0  # metres: a sidewalk's end this close to a walking area leads onto it
