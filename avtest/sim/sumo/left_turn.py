"""Example 3.4 in SUMO: the unprotected left turn at the all-way stop of ``four_way``.

The system under test comes from the south (``south_in``), stops at the stop line and turns left
into ``west_out``. Two testers: an oncoming car from the north going straight (``north_in`` →
``south_out``, through the system's turn) and a pedestrian on the crossing of the system's exit
arm (``:c_c3``, first over ``west_out``'s lane, then over ``west_in``'s).
:class:`LeftTurnGrounding` runs it on the engine (:mod:`avtest.sim.engine`); :class:`LeftTurnCells`
is its geometry, read from the network by :func:`cells_of`.

Grounding (one discrete step = DT seconds = DT / SIM_STEP SUMO steps):

* the system's state is read from SUMO every step, from its geometry
  (:meth:`LeftTurnCells.sut_state`): ``approach`` on ``south_in``, ``wait`` once it has stood
  still (below 0.1 m/s) within WAIT_ZONE metres of the stop line and for as long as it yields
  (it may creep, as SUMO's driver does, but its front bumper reaches neither the crossing,
  ``ped_entry``, nor the tester car's path, ``car_entry``, while the car has not gone),
  ``turn`` once it has reached one of them, ``done`` once the whole car is on ``west_out``
  past the crossing (the order is monotone: the state never goes back);
* the testers' moves are the strategy's: the Monte Carlo strategy of Sec. 3.6 (Algorithm 3.1)
  restricted to the exact winning set of the auxiliary game graph ``left_turn_game`` (Fig. 3.5,
  the two progress propositions of Prop. 3.3's refinement: wait for the car alone, wait for the
  pedestrian alone), as ``avtest strategy left_turn`` builds and plays it
  (:func:`avtest.scenarios.left_turn.tester_strategy`). A game round starts at step 0, at every
  step where the system's state changes (Def. 3.14: the system moves, then the testers answer —
  so they answer its arrival at the stop line at once, within its full stop) and ROUND_STEPS
  steps after the last round started. At a round's first step the strategy answers the system's
  state of that step, from the testers' states *read back from SUMO* at that step;
* the testers move by SUMO's physics, within declared limits: the car by a speed command every
  SUMO step (``vehicle.setSpeed`` in speed mode SPEED_MODE: SUMO keeps its acceleration and
  deceleration limits, CAR_MAX_ACCEL / CAR_MAX_DECEL, and its top speed CAR_MAX_SPEED), the
  pedestrian by its walking stage over the crossing and ``person.setSpeed`` (at most
  PED_MAX_SPEED). ``moveTo`` is never called: both are inserted at their start. While the car
  is commanded ``far`` it stands where it is inserted, at its stop line: SUMO's own driver
  holds it there, its full stop at the all-way stop lasting longer than the run
  (:func:`~avtest.sim.sumo.common.all_way_stop_tester_types`), so it keeps the right of way
  it has by arriving first and SUMO's drivers wait for it; once sent on it is steered by speed
  commands. Each discrete
  state is a *cell*: a range of the tester's coordinate along its path (the car: metres along
  its route from the start of ``north_in``; the pedestrian: metres along the crossing, negative
  before it, past its length after it) where it is read back in that state, and a *target*
  point in it where the tester's speed profile (the fastest within its limits that stops there)
  takes it and where it stands. The car: ``far`` anywhere on ``north_in``, standing CAR_LINE_GAP
  before its stop line (it has made the all-way stop's full stop there); ``conflict`` on the
  junction's internal lane across the turn, standing with its body across the system's path
  (CAR_HOLD_PAST beyond centred on it); ``gone`` on ``south_out``, standing CAR_GONE into it. The
  pedestrian: ``away`` before the crossing (it walks from the sidewalk of ``west_out`` to
  PED_KERB before the crossing during the system's approach and stands there); ``crossing`` on
  the crossing within the exit lane's span ± PED_MARGIN, standing in the middle of the lane;
  ``gone`` past that, standing PED_GONE past the lane. The round is as long as the slowest move
  needs with the declared limits (:meth:`LeftTurnCells.move_seconds`, in the meta message: the
  car from its conflict stand to ``south_out``, the pedestrian from the middle of the lane past
  its margin), so every move of the game is realized by the next decision; and the moves into
  the system's path take less than its full stop (MIN_STOP). The round counter k of a state
  (``conflict k``, ``crossing k``) counts rounds, it is no place of its own;
* a move not realized at the next decision (the tester is read back in another state, e.g. the
  system moved one step after the decision and started a new round) is logged in the step's
  ``game.unrealized`` and as a run event; the strategy then continues from the state read back;
* the car ignores the all-way stop only when it is sent into the system's path (speed mode
  SPEED_MODE regards no right of way); while far it stands at its own stop line, held by
  SUMO's driver.

The labels are read from SUMO at every step (the cell a tester is read back in), the commanded
cells are in the step message next to the positions, speeds and accelerations read back.

The system sees a :class:`~avtest.sim.views.ConflictView`: the stop line (as its stop position
and its ``stop_line``) and the two testers as obstacles (the distance along its path to where it
would enter the tester's path, the straight-line distance, whether the tester is in its path).

``component-av`` keeps the all-way stop (the stop-line planner of
:mod:`avtest.sim.left_turn_planner`, driving in speed mode 0); ``sumo-default`` is SUMO's
driver: it stops at the line for a moment only (the grounding counts a stop at any SUMO step
since the last discrete step: the step message's ``sut.slowest``) and then follows SUMO's
junction model, which sees the tester car as an ordinary vehicle that arrived first at the
all-way stop, waiting at its line and then crossing the junction.

If the system makes a move the game graph does not have (a faulty one turns while a tester is in
its path), the strategy has no move in the winning set; the testers then clear out
(:func:`avtest.scenarios.left_turn.clear_out`: a tester in the path leaves, one not yet in the
path waits until the system is done, then passes), so the assumptions of the system still hold
and the verdict is the system's. One exception (:func:`_clear_out`): SUMO's drivers yield to a
pedestrian waiting on the walking area before a crossing, so a pedestrian at the kerb crosses
once a turning system has stood still for a whole round (else neither would ever move).

Options: ``rollouts`` (Monte Carlo rollouts per tester decision) and ``conflict_rounds`` (rounds
a tester may stay in the system's path), the case's parameters.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from dataclasses import dataclass
from typing import Any

from avtest.errors import AvtestError, SimulationError
from avtest.scenarios import left_turn as lt
from avtest.scenarios.case import run_objective
from avtest.scenarios.left_turn import Cell
from avtest.sim.engine import Step
from avtest.sim.groundings import register
from avtest.sim.left_turn_planner import STOPPED_SPEED
from avtest.sim.sumo.common import (
    DETERMINISTIC_PEDESTRIANS,
    DT,
    GEOMETRY_SAMPLES,
    PEDESTRIAN_TYPE,
    SIM_STEP,
    SumoGrounding,
    all_way_stop_tester_types,
    drive,
    front_near,
    line_hold_type,
    release_from_line,
    sut_vehicle_type,
    tester_vehicle_type,
)
from avtest.sim.sumo.places import Place, RoadNetwork, distance_to_polygon, start_range
from avtest.sim.sumo.session import SumoSession
from avtest.sim.sut import Command, Observation
from avtest.sim.views import ConflictView, Obstacle

__all__ = [
    "LeftTurnGrounding",
    "LeftTurnCells",
    "Cell",
    "cells_of",
    "car_speed",
    "ped_speed",
    "DT",
    "ROUND_STEPS",
    "CONFLICT_ROUNDS",
    "CAR_MAX_SPEED",
    "CAR_MAX_ACCEL",
    "CAR_MAX_DECEL",
    "PED_MAX_SPEED",
]

ROUND_STEPS = 8  # discrete steps per game round (2 s): the slowest move fits (move_seconds)
SETTLE_STEPS = 4  # steps with the turn done and both testers gone before the run ends
CONFLICT_ROUNDS = lt.CONFLICT_ROUNDS  # rounds a tester may stay in the system's path
SUT_TOP_SPEED = 10.0  # m/s, the system's vehicle type's top speed
SUT_HALF = 0.9  # half the width of SUMO's default car
CAR_HALF = 0.9  # … and of the tester car
CAR_MARGIN = 0.5  # metres beside the tester car's body that count as in its path
WAIT_ZONE = 3.0  # metres before the stop line where standing still is waiting at it
CAR_MAX_SPEED = 10.0  # m/s, the tester car's top speed
CAR_MAX_ACCEL = 3.0  # m/s², its strongest acceleration
CAR_MAX_DECEL = 4.5  # m/s², its strongest braking
PED_MAX_SPEED = 1.5  # m/s, the tester pedestrian's fastest walk
SPEED_MODE = 6  # SUMO speed mode of the tester car: max accel and decel regarded, nothing else
CAR_LINE_GAP = 0.3  # metres before its stop line where the car stands while far
CAR_HOLD_PAST = 0.5  # metres past "centred on the system's path" where it stands in conflict
CAR_GONE = 10.0  # metres past its conflict cell where it stands once gone
HOLD_ROOM = 1.0  # metres of the junction at least ahead of its front where it stands in it
PED_START = 0.0  # where it starts on the exit arm's sidewalk: at the junction
PED_KERB = 0.3  # metres before the crossing where it stands while away
PED_MARGIN = 0.8  # metres of crossing either side of the exit lane that count as in the path
PED_GONE = 2.4  # metres past the exit lane on the crossing where it stands once gone
CAR_LENGTH = 5.0  # SUMO's default passenger car
TESTER_CAR_TYPE = "tester_car"


@dataclass(frozen=True)
class LeftTurnCells:
    """Discrete states ↔ ranges of positions on ``four_way`` (see the module docstring)."""

    sut_route: tuple[str, str]
    sut_via: tuple[str, ...]  # the internal lanes of the left turn
    stop_line: float  # metres along the system's route (the end of its approach lane)
    exit_lane: str
    car_route: tuple[str, str]
    car_lanes: tuple[str, ...]  # far, conflict (the internal lanes, in order), gone
    car_via_length: float
    car_via_lengths: tuple[float, ...]  # of each internal lane
    car_cross: float  # position along the car's internal lanes where the system's path crosses
    car_stop_line: float  # metres along the car's route (the end of north_in)
    crossing_lane: str
    crossing_length: float
    ped_corner: str  # the walking area between the exit arm's sidewalk and the crossing
    ped_corner_length: float
    ped_sidewalk: str
    ped_walk: tuple[str, str]  # the pedestrian's walk: over the crossing of the exit arm
    ped_arrival: float  # where its walk ends on the second edge (near the junction)
    ped_zone: tuple[float, float]  # positions on the crossing that are the system's exit lane
    car_entry: float  # metres along the system's route where it enters the car's path
    ped_entry: float  # … and the pedestrian's
    conflict_rounds: int = CONFLICT_ROUNDS
    ped_forward: bool = True  # the pedestrian walks the crossing's lane forward
    all_way_stop: bool = True  # the junction is an all-way stop (else the car has priority)

    @property
    def car_hold(self) -> float:
        """Where the car's front stands in conflict (along its route): its body across the
        system's path."""
        return round(self.car_stop_line + self.car_cross + CAR_LENGTH / 2 + CAR_HOLD_PAST, 3)

    @property
    def conflict_end(self) -> float:
        """Where the car's conflict cell ends along its route: the end of its path through the
        junction."""
        return round(self.car_stop_line + self.car_via_length, 3)

    def car_cell(self, state: str, k: int) -> Cell:
        """The tester car's cell in state ``state`` (at round ``k`` of it)."""
        line, via_end = self.car_stop_line, self.conflict_end
        if state == "far":
            return Cell(state, k, None, line, round(line - CAR_LINE_GAP, 3))
        if state == "conflict":
            return Cell(state, k, line, via_end, self.car_hold)
        return Cell(state, k, via_end, None, round(via_end + CAR_GONE, 3))

    def ped_cell(self, state: str, k: int) -> Cell:
        """The tester pedestrian's cell in state ``state`` (at round ``k`` of it)."""
        lo, hi = self.ped_zone
        edge = round(hi + PED_MARGIN, 3)
        if state == "away":
            return Cell(state, k, None, 0.0, -PED_KERB)
        if state == "crossing":
            return Cell(state, k, 0.0, edge, round((lo + hi) / 2, 3))
        return Cell(state, k, edge, None, round(hi + PED_GONE, 3))

    def car_position(self, lane: str, lane_pos: float) -> float | None:
        """The car's front along its route (None: not on its route's lanes)."""
        offset = self.car_offsets.get(lane)
        return None if offset is None else offset + lane_pos

    @functools.cached_property
    def car_offsets(self) -> dict[str, float]:
        """Where each lane of the car's route begins, metres along the route."""
        offsets, at = {self.car_lanes[0]: 0.0}, self.car_stop_line
        for lane, length in zip(self.car_lanes[1:-1], self.car_via_lengths):
            offsets[lane] = at
            at += length
        offsets[self.car_lanes[-1]] = self.car_stop_line + self.car_via_length
        return offsets

    def ped_position(self, lane: str, lane_pos: float) -> float:
        """The pedestrian along its walk (metres, 0 where the crossing begins): its position on
        the crossing; on the walking area before it, minus the distance left on its path there
        (SUMO's striping model counts it down to the crossing); on the sidewalk before it (its
        start), minus that plus the walking area's nominal length; after it, past the crossing's
        length."""
        if lane == self.crossing_lane:
            return lane_pos if self.ped_forward else self.crossing_length - lane_pos
        if lane == self.ped_corner:
            return -lane_pos
        if lane == self.ped_sidewalk:
            return -(lane_pos + self.ped_corner_length)
        return self.crossing_length + lane_pos

    def car_state(self, x: float | None) -> str:
        """The car's discrete state read back from its position along its route."""
        return _state_of(x, [self.car_cell(s, 0) for s in ("far", "conflict", "gone")])

    def ped_state(self, x: float) -> str:
        """The pedestrian's discrete state read back from its position along its walk."""
        return _state_of(x, [self.ped_cell(s, 0) for s in ("away", "crossing", "gone")])

    def sut_state(
        self, lane: str, lane_pos: float, position: float, speed: float, last: str, car: str
    ) -> str:
        """The system's discrete state from its geometry (monotone: never before ``last``).

        ``wait`` once it has stood still within WAIT_ZONE of the stop line, and for as long as
        it then yields: its front has neither reached the crossing's path (``ped_entry``) nor
        the tester car's path (``car_entry``) while the car (``car``, read back) has not gone.
        ``turn`` once it has (or it passed the line without having stopped); ``done`` once
        the whole car is on the exit lane."""
        entered = position >= self.ped_entry or (position >= self.car_entry and car != "gone")
        if lane == self.exit_lane and lane_pos >= CAR_LENGTH:
            now = "done"
        elif entered:
            now = "turn"
        elif last == "wait" or (speed < STOPPED_SPEED and self.stop_line - position <= WAIT_ZONE):
            now = "wait"
        elif position > self.stop_line + 1e-6 or lane.startswith(":"):
            now = "turn"
        else:
            now = "approach"
        order = lt.SYSTEM_STATES
        return max(now, last, key=order.index)

    def move_seconds(self) -> dict[str, float]:
        """The slowest realization of each kind of tester move with the declared limits (from
        standing on its target): into the system's path and out of it."""
        car_out = self.conflict_end - self.car_hold
        ped_out = self.ped_cell("crossing", 1).hi - self.ped_cell("crossing", 1).target
        return {
            "car far->conflict": round(math.sqrt(2 * CAR_LINE_GAP / CAR_MAX_ACCEL), 3),
            "car conflict->gone": round(math.sqrt(2 * car_out / CAR_MAX_ACCEL), 3),
            "ped away->crossing": round(PED_KERB / PED_MAX_SPEED, 3),
            "ped crossing->gone": round(ped_out / PED_MAX_SPEED, 3),
        }

    def to_json(self) -> dict:
        """The geometry and every tester cell, for the meta message."""
        rounds = self.conflict_rounds
        return {
            "sut_route": list(self.sut_route),
            "sut_via": list(self.sut_via),
            "stop_line": self.stop_line,
            "car_route": list(self.car_route),
            "car_lanes": list(self.car_lanes),
            "crossing_lane": self.crossing_lane,
            "crossing_length": self.crossing_length,
            "ped_corner": self.ped_corner,
            "ped_sidewalk": self.ped_sidewalk,
            "ped_zone": list(self.ped_zone),
            "car_entry": self.car_entry,
            "ped_entry": self.ped_entry,
            "conflict_rounds": rounds,
            "cells": {
                "car": [
                    self.car_cell(s, k).to_json() for s, k in _modes("far", "conflict", rounds)
                ],
                "ped": [
                    self.ped_cell(s, k).to_json() for s, k in _modes("away", "crossing", rounds)
                ],
            },
            "move_seconds": self.move_seconds(),
        }


def _state_of(x: float | None, cells: list[Cell]) -> str:
    if x is None:
        return "unknown"
    return next((c.state for c in cells if c.holds(x)), "unknown")


def _modes(idle: str, busy: str, rounds: int) -> list[tuple[str, int]]:
    return [(idle, 0)] + [(busy, k) for k in range(1, rounds + 1)] + [("gone", 0)]


_CELLS: dict[tuple, LeftTurnCells] = {}


def cells_of(network: RoadNetwork, ids: dict[str, Any]) -> LeftTurnCells:
    """The cells of a left-turn place (``ids`` from :func:`left_turn_places`), geometry from the
    network; worked out once per network and place in a process (the finder's check and every
    run at the place ask)."""
    key = (*network.key, ids["id"])
    cells = _CELLS.get(key)
    if cells is None:
        cells = _CELLS[key] = _cells_of(network, ids)
    return cells


def _cells_of(network: RoadNetwork, ids: dict[str, Any]) -> LeftTurnCells:
    net = network.net
    sut_in, sut_out, car = ids["sut_in"], ids["sut_out"], ids["car"]
    where = f"network {network.name}, place {ids['id']}"
    turn = [net.getLane(lane) for lane in ids["sut_via"]]
    car_via = [net.getLane(lane) for lane in ids["car_via"]]
    stop_line = net.getLane(sut_in["in_lane"]).getLength()
    crossing = net.getLane(ids["crossing"] + "_0")
    corner = ids["corner"]
    turn_shape = [p for lane in turn for p in lane.getShape()]
    car_shape = [p for lane in car_via for p in lane.getShape()]

    def entry(shape: Any, clearance: float) -> float:
        before = stop_line
        for lane in turn:  # the first offset along the turn's lanes where it enters the path
            near = front_near(lane, shape, clearance, SUT_HALF)
            if near:
                return round(before + near[0], 3)
            before += lane.getLength()
        raise SimulationError(f"{where}: the left turn crosses no tester path")

    return LeftTurnCells(
        sut_route=(sut_in["in"], sut_out["out"]),
        sut_via=tuple(ids["sut_via"]),
        stop_line=stop_line,
        exit_lane=sut_out["out_lane"],
        car_route=(car["in"], car["out"]),
        car_lanes=(car["in_lane"], *ids["car_via"], car["out_lane"]),
        car_via_length=sum(lane.getLength() for lane in car_via),
        car_via_lengths=tuple(lane.getLength() for lane in car_via),
        car_cross=_nearest(car_via, turn_shape),
        car_stop_line=net.getLane(car["in_lane"]).getLength(),
        crossing_lane=crossing.getID(),
        crossing_length=crossing.getLength(),
        ped_corner=corner,
        ped_corner_length=net.getLane(corner).getLength(),
        ped_sidewalk=ids["sidewalk"],
        ped_walk=(sut_out["out"], sut_out["in"]),
        ped_arrival=round(net.getEdge(sut_out["in"]).getLength() - 1.0, 3),
        ped_zone=_ped_zone(crossing, net.getLane(sut_out["out_lane"]), ids["ped_forward"]),
        ped_forward=ids["ped_forward"],
        all_way_stop=ids["all_way_stop"],
        car_entry=entry(car_shape, CAR_HALF + CAR_MARGIN),
        ped_entry=entry(crossing.getShape(), crossing.getWidth() / 2),
    )


def left_turn_places(network: RoadNetwork) -> list[Place]:
    """The left turn's places: at a junction without signals, an approach whose car lane turns
    left, unprotected (its link yields: UNPROTECTED), into an exit arm with a pedestrian
    crossing, facing an approach whose car lane goes straight across the turn (the oncoming
    tester car). At an all-way stop the tester car waits at its line by SUMO's all-way-stop
    rule; elsewhere it has the right of way and stands by speed commands. Listed with why not
    where a part is missing, a signal protects the turn or the turn has the right of way."""
    found = []
    for node in sorted(network.net.getNodes(), key=lambda n: n.getID()):
        for approach in sorted(node.getIncoming(), key=lambda e: e.getID()):
            if approach.getFunction() or not network.vehicle_lanes(approach):
                continue
            for from_lane, via, exit_edge in network.turns(approach, "l"):
                found.append(_left_turn_place(network, node, from_lane, via, exit_edge))
    return found


def _left_turn_place(
    network: RoadNetwork, node: Any, from_lane: Any, via: Any, exit_edge: Any
) -> Place:
    approach = from_lane.getEdge()
    ident = f"{node.getID()}:{approach.getID()}->{exit_edge.getID()}"
    kind = node.getType()
    why = (
        f"junction {node.getID()} ({kind}): a car on {approach.getID()} turns left into "
        f"{exit_edge.getID()}"
    )
    problems = []
    state = RoadNetwork.link_state(from_lane, via)
    if kind.startswith("traffic_light") or kind == "rail_signal":
        problems.append(f"the junction is {kind}: a signal protects the turn")
    elif state not in UNPROTECTED:
        problems.append(
            f"the turn has the right of way (SUMO link state {state}): it yields to none"
        )
    approach_back, exit_back = RoadNetwork.reverse(approach), RoadNetwork.reverse(exit_edge)
    oncoming = _oncoming(network, node, approach, approach_back)
    if oncoming is None:
        problems.append("no oncoming car lane goes straight across the turn")
    crossing = next(
        (
            c
            for c in network.crossings()
            if c.getFromNode() is node and exit_edge in c.getCrossingEdges()
        ),
        None,
    )
    if crossing is None:
        problems.append(f"no crossing over the exit {exit_edge.getID()}")
    sidewalk = network.sidewalk(exit_edge)
    corner = None if crossing is None else _corner(network, node, sidewalk)
    if exit_back is None or corner is None:
        problems.append(f"no sidewalk on {exit_edge.getID()} leads to its crossing")
    ids: dict[str, Any] = {"id": ident, "junction": node.getID()}
    ranges: dict[str, tuple[float, float]] = {}
    if not problems:
        car_lane, car_via, car_out = oncoming
        crossing_lane = crossing.getLanes()[0]
        corner_shape = network.net.getLane(corner).getShape()
        start, end = crossing_lane.getShape()[0], crossing_lane.getShape()[-1]
        ids.update(
            all_way_stop=kind == "allway_stop",
            sut_in=network.arm(approach, from_lane, approach_back),
            sut_out=network.arm(exit_back, network.vehicle_lanes(exit_back)[0], exit_edge, via),
            car=network.arm(car_lane.getEdge(), car_lane, car_out, car_via),
            sut_via=[lane.getID() for lane in network.internal_chain(via)],
            car_via=[lane.getID() for lane in network.internal_chain(car_via)],
            crossing=crossing.getID(),
            corner=corner,
            sidewalk=sidewalk.getID(),
            ped_forward=distance_to_polygon(tuple(start), corner_shape)
            <= distance_to_polygon(tuple(end), corner_shape),
        )
        problems += _approach_problems(from_lane, car_lane, ranges)
        if not problems:
            problems += _cell_problems(network, ids)
    return Place("left_turn", ident, why, ids, ranges, tuple(problems))


def _cell_problems(network: RoadNetwork, ids: dict[str, Any]) -> list[str]:
    """Whether the testers' cells fit the junction: the turn meets both testers' paths, and the
    tester car stands across the turn inside the junction (HOLD_ROOM to spare ahead of it)."""
    try:
        cells = cells_of(network, ids)
    except SimulationError as e:
        return [str(e).split(": ", 2)[-1]]
    if cells.car_hold + HOLD_ROOM > cells.conflict_end:
        return [
            f"the oncoming car's path through the junction is {round(cells.car_via_length, 1)} m: "
            f"too short for it to stand across the turn inside it "
            f"({round(cells.car_hold - cells.car_stop_line + HOLD_ROOM, 1)} m needed)"
        ]
    return []


def _oncoming(network: RoadNetwork, node: Any, approach: Any, back: Any) -> tuple | None:
    """The oncoming tester car's (lane, internal lane, exit): straight on into ``back``, the
    edge back along the system's approach."""
    if back is None:
        return None
    for edge in sorted(node.getIncoming(), key=lambda e: e.getID()):
        if edge is approach or edge.getFunction():
            continue
        for lane, car_via, to_edge in network.connections(edge, "s"):
            if to_edge is back:
                return lane, car_via, to_edge
    return None


def _corner(network: RoadNetwork, node: Any, sidewalk: Any) -> str | None:
    """The walking area where the exit's sidewalk ``sidewalk`` meets the junction."""
    if sidewalk is None:
        return None
    start = tuple(sidewalk.getShape()[0])
    areas = network.walking_areas(node)
    area = min(areas, key=lambda w: distance_to_polygon(start, w.getShape()), default=None)
    return None if area is None else area.getID()


def _approach_problems(from_lane: Any, car_lane: Any, ranges: dict) -> list[str]:
    """Whether the system's and the tester car's approaches are long enough; the system's start
    range (into ``ranges``)."""
    problems: list[str] = []
    ranges.update(start_range(from_lane, SUT_START_RANGE, CAR_LENGTH, problems))
    if car_lane.getLength() < CAR_LENGTH + CAR_LINE_GAP:
        problems.append(f"the oncoming approach is {round(car_lane.getLength(), 1)} m")
    return problems


SUT_START_RANGE = (20.0, 45.0)  # the case's range of the system's start before its stop line
# SUMO link states of a turn that yields: minor, stop, all-way stop, equal (right before left)
UNPROTECTED = ("m", "s", "w", "=")


def _nearest(lanes: list[Any], path: Any) -> float:
    """The offset along ``lanes`` (the car's internal lanes, in order) nearest to ``path`` (the
    system's)."""
    from sumolib.geomhelper import distancePointToPolygon, positionAtShapeOffset

    best, best_distance, before = 0.0, math.inf, 0.0
    for lane in lanes:
        shape = lane.getShape()
        for i in range(int(lane.getLength() * GEOMETRY_SAMPLES) + 1):
            d = distancePointToPolygon(positionAtShapeOffset(shape, i / GEOMETRY_SAMPLES), path)
            if d < best_distance:
                best, best_distance = before + i / GEOMETRY_SAMPLES, d
        before += lane.getLength()
    return round(best, 3)


def _ped_zone(crossing: Any, exit_lane: Any, forward: bool = True) -> tuple[float, float]:
    """The positions along the pedestrian's walk on the crossing (from the kerb it starts at:
    the crossing's start when it walks it ``forward``, else its end) that are over the exit
    lane."""
    (cx0, cy0), (cx1, cy1) = crossing.getShape()[0], crossing.getShape()[-1]
    if not forward:
        (cx0, cy0), (cx1, cy1) = (cx1, cy1), (cx0, cy0)
    length = math.hypot(cx1 - cx0, cy1 - cy0)
    qx, qy = exit_lane.getShape()[0]
    middle = ((qx - cx0) * (cx1 - cx0) + (qy - cy0) * (cy1 - cy0)) / length
    half = exit_lane.getWidth() / 2
    return (round(middle - half, 3), round(middle + half, 3))


def car_speed(speed: float, gap: float, h: float = SIM_STEP) -> float:
    """The tester car's speed for the next SUMO step of ``h`` seconds: as fast as its limits
    allow while it can still stop within ``gap`` metres (its target ahead; Euler steps: v·h
    this step, then v²/(2·CAR_MAX_DECEL) of braking), never braking harder than CAR_MAX_DECEL."""
    b = CAR_MAX_DECEL
    stop = -b * h + math.sqrt((b * h) ** 2 + 2 * b * max(gap, 0.0))
    return max(0.0, speed - b * h, min(CAR_MAX_SPEED, speed + CAR_MAX_ACCEL * h, stop))


def ped_speed(gap: float, h: float = SIM_STEP) -> float:
    """The pedestrian's walking speed for the next SUMO step: PED_MAX_SPEED, slower to stop on
    its target ``gap`` metres ahead, 0 once there (it never walks back)."""
    return min(PED_MAX_SPEED, max(gap, 0.0) / h)


@register
class LeftTurnGrounding(SumoGrounding):
    """The all-way stop of ``four_way``: the SUT turning left, the tester car and pedestrian
    driven by SUMO's physics to the cells the Monte Carlo strategy chooses (the arena has no
    geometry: ``model()`` is None)."""

    case = "left_turn"
    network = "four_way"
    max_steps = 400
    home_place = "c:south_in->west_out"
    looks_for = "an unsignalled left turn facing an oncoming lane"
    extra = DETERMINISTIC_PEDESTRIANS

    @classmethod
    def places(cls, network: RoadNetwork) -> list[Place]:
        """Every left turn with an oncoming lane and a crossing on its exit
        (:func:`left_turn_places`)."""
        return left_turn_places(network)

    def start(self, sim: SumoSession) -> dict:
        rounds = self.library_case.parameter("conflict_rounds", self.options.get("conflict_rounds"))
        rollouts = self.library_case.parameter("rollouts", self.options.get("rollouts"))
        cells = cells_of(RoadNetwork.open(self.net_file), self.place.ids)
        self.cells = dataclasses.replace(cells, conflict_rounds=rounds)
        seed = self.setup.seed
        t0 = time.perf_counter()  # solving the game is the strategy's offline synthesis
        self.objective = run_objective(self.setup.structure)
        self.game, self.mcts = lt.forcing_strategy(
            self.library_case.strategy(self.strategy_name), seed, rollouts, rounds, self.objective
        )
        self.synthesis_seconds = time.perf_counter() - t0
        self.sut_start = self.cells.stop_line - self.scenario["sut_start"]
        _add_actors(sim, self.cells, self.sut_start)
        self.s_game, self.t = self.game.initial
        self.history = [(self.s_game, self.t)]
        self.commanded = self._cells_of(self.t)
        self.sys_last = "approach"
        self.round_start = 0
        self.round_fastest = 0.0  # the system's fastest speed since the round started
        self.settled = 0
        self.slowest = math.inf  # the ego's slowest speed since the last discrete step
        self.car_accel = (0.0, 0.0)  # the car's extreme accelerations over the last step
        self.ped_last_speed = 0.0
        return {
            "grounding": {
                **self.cells.to_json(),
                "dt": DT,
                "sim_step": SIM_STEP,
                "round_steps": ROUND_STEPS,
                "sut_start": self.sut_start,
                "tester_limits": {
                    "car": {
                        "max_speed": CAR_MAX_SPEED,
                        "max_accel": CAR_MAX_ACCEL,
                        "max_decel": CAR_MAX_DECEL,
                        "speed_mode": SPEED_MODE,
                    },
                    "ped": {"max_speed": PED_MAX_SPEED},
                },
            },
            "strategy": lt.strategy_summary(self.game, self.mcts, seed, rounds),
        }

    def observe(self, sim: SumoSession, k: int) -> Step | None:
        if not sim.has_vehicle("ego"):
            return None
        ego = sim.vehicle_state("ego")
        position = self.sut_start + ego["distance"]
        # standing still at some SUMO step since the last discrete step counts (SUMO's own
        # driver stops at the all-way stop for a moment only)
        slowest = min(ego["speed"], self.slowest)
        read = self._read_testers(sim)
        sys = self.cells.sut_state(
            ego["lane"], ego["lane_pos"], position, slowest, self.sys_last, read["car"]["state"]
        )
        self.round_fastest = max(self.round_fastest, ego["speed"])
        labels = {"sys": sys, "car": read["car"]["state"], "ped": read["ped"]["state"]}
        game = self._decide(sys, k, labels)
        obstacles = _obstacles(self.cells, ego, position, read, labels)
        stop = self.cells.stop_line
        view = ConflictView(stop_position=stop, obstacles=obstacles, stop_line=stop)
        obs = Observation(k, sim.time, ego["speed"], position, DT, self.setup.visibility, view)
        record = {
            "sut": {**ego, "position": position, "state": sys, "slowest": slowest},
            "testers": {
                name: {**read[name], "commanded": self.commanded[name].to_json()}
                for name in ("car", "ped")
            },
            "game": game,
            "obstacles": [o.__dict__ for o in obstacles],
            "collisions": [list(c) for c in sim.collisions()],
        }
        self.sys_last = sys
        return Step(labels, obs, record, sim.time, {"k": k, "speed": ego["speed"]})

    def finished(self, step: Step) -> bool:
        """The system is done and both testers are gone (read back and commanded), for
        SETTLE_STEPS steps."""
        labels = step.labels
        commanded = self.t[0] == self.t[2] == "gone"
        done = labels["sys"] == "done" and labels["car"] == labels["ped"] == "gone" and commanded
        self.settled = self.settled + 1 if done else 0
        return self.settled >= SETTLE_STEPS

    def apply(self, sim: SumoSession, step: Step, command: Command | None) -> None:
        drive(sim, command, step.state["speed"])
        self.slowest = math.inf
        low, high = math.inf, -math.inf
        for _ in range(self.substeps):
            _steer(sim, self.cells, self.commanded)
            sim.step()
            if sim.has_vehicle("ego"):
                self.slowest = min(self.slowest, sim.ts.vehicle.getSpeed("ego"))
            if sim.has_vehicle("car"):
                accel = float(sim.ts.vehicle.getAcceleration("car"))
                low, high = min(low, accel), max(high, accel)
        self.car_accel = (low, high)

    def _read_testers(self, sim: SumoSession) -> dict[str, dict]:
        """Both testers as SUMO has them: lane, position, coordinate along the path, state (the
        cell they are in), speed and acceleration."""
        read = _testers(sim)
        car, ped = read["car"], read["ped"]
        car["along"] = self.cells.car_position(car["lane"], car["lane_pos"])
        car["state"] = self.cells.car_state(car["along"])
        car["accel_range"] = [round(a, 6) for a in self.car_accel]
        ped["along"] = self.cells.ped_position(ped["lane"], ped["lane_pos"])
        ped["state"] = self.cells.ped_state(ped["along"])
        ped["accel"] = (ped["speed"] - self.ped_last_speed) / DT
        self.ped_last_speed = ped["speed"]
        return read

    def _round_starts(self, sys: str, k: int) -> bool:
        return k == 0 or sys != self.sys_last or k - self.round_start >= ROUND_STEPS

    def _decide(self, sys: str, k: int, labels: dict) -> dict:
        """At a round of the game the testers move (the strategy, or off the game graph: they
        clear out) from the states read back; the decision's source, the game state, the
        testers' options (None between rounds) and the moves not realized."""
        if not self._round_starts(sys, k) or k == 0:
            source = "initial" if k == 0 else "held"
            return self._game_record(source, None, [])
        # the system stood still for the whole last round (SUMO's driver yielding to a tester)
        stood = self.round_fastest < STOPPED_SPEED and k - self.round_start >= ROUND_STEPS
        self.round_start, self.round_fastest = k, 0.0
        t, unrealized, events = lt.read_back(self.t, self.commanded, labels, k)
        self.events.extend(events)
        s2 = (sys, self.s_game[1] | lt.progress_mask(self.s_game[0], t, self.objective))
        options = [list(o) for o in _options(self.game, s2, t)]
        if options:
            t2, source = self.mcts.decide(s2, t, self.history), "mcts"
        else:
            t2, source = _clear_out(t, sys, stood), "off-game"
        self.s_game, self.t = s2, t2
        self.history.append((s2, t2))
        self.commanded = self._cells_of(t2)
        return self._game_record(source, options, unrealized)

    def _cells_of(self, t: tuple) -> dict[str, Cell]:
        return {"car": self.cells.car_cell(t[0], t[1]), "ped": self.cells.ped_cell(t[2], t[3])}

    def _game_record(self, source: str, options: list | None, unrealized: list) -> dict:
        return lt.game_record(source, self.s_game, self.t, options, unrealized)


def _clear_out(t: tuple, sys: str, stood: bool) -> tuple:
    """Off the game graph, :func:`avtest.scenarios.left_turn.clear_out`; but a pedestrian at
    the kerb that a turning system stands still for (SUMO's drivers yield to a pedestrian
    waiting at a crossing) crosses now, or neither would ever move."""
    t2 = lt.clear_out(t, sys)
    if stood and sys == "turn" and t2[2] == "away" and t2[0] != "conflict":
        return (*t2[:2], "crossing", 1, t2[4])
    return t2


def _add_actors(sim: SumoSession, cells: LeftTurnCells, sut_start: float) -> None:
    """The system's car before the stop line, the tester car standing at its stop line (held
    there by SUMO's driver: :func:`~avtest.sim.sumo.common.all_way_stop_tester_types`), the
    pedestrian on the exit arm's sidewalk; one SUMO step."""
    sut_vehicle_type(sim, SUT_TOP_SPEED)
    sim.add_vehicle("ego", cells.sut_route, "sut", depart_pos=sut_start, depart_speed=0.0)
    far = cells.car_cell("far", 0)
    if cells.all_way_stop:
        all_way_stop_tester_types(sim, TESTER_CAR_TYPE, CAR_MAX_SPEED, CAR_MAX_ACCEL, CAR_MAX_DECEL)
        sim.add_vehicle(
            "car", cells.car_route, line_hold_type(TESTER_CAR_TYPE), depart_pos=far.target
        )
    else:  # on a road with the right of way it stands by speed commands (speed mode SPEED_MODE)
        tester_vehicle_type(sim, TESTER_CAR_TYPE, CAR_MAX_SPEED, CAR_MAX_ACCEL, CAR_MAX_DECEL)
        sim.add_vehicle("car", cells.car_route, TESTER_CAR_TYPE, depart_pos=far.target)
    sim.vehicle_type(
        PEDESTRIAN_TYPE,
        base="DEFAULT_PEDTYPE",
        max_speed=PED_MAX_SPEED,
        speed_factor=1.0,
        speed_deviation=0.0,
    )
    walk = cells.ped_walk
    sim.add_person("ped", walk[0], PED_START, list(walk), cells.ped_arrival, ptype=PEDESTRIAN_TYPE)
    sim.step()
    try:
        sim.set_person_speed("ped", 0.0)
        if not cells.all_way_stop:
            sim.ts.vehicle.setSpeedMode("car", SPEED_MODE)
            sim.ts.vehicle.setSpeed("car", 0.0)
    except Exception as e:
        raise SimulationError(f"cannot start the testers: {e}") from None


def _steer(sim: SumoSession, cells: LeftTurnCells, commanded: dict[str, Cell]) -> None:
    """One SUMO step's speed commands: each tester towards its commanded cell's target. While
    the car is commanded far at an all-way stop, SUMO's driver holds it at its line (keeping
    its right of way); once it is sent on, and on a road with the right of way always, it
    drives by speed commands (speed mode SPEED_MODE)."""
    v, p = sim.ts.vehicle, sim.ts.person
    try:
        along = cells.car_position(v.getLaneID("car"), v.getLanePosition("car"))
        if along is None:
            raise SimulationError(f"the tester car left its route at {sim.time:.2f} s")
        if commanded["car"].state != "far" or not cells.all_way_stop:
            release_from_line(sim, "car", TESTER_CAR_TYPE, SPEED_MODE)
            v.setSpeed("car", car_speed(v.getSpeed("car"), commanded["car"].target - along))
        walked = cells.ped_position(p.getLaneID("ped"), p.getLanePosition("ped"))
        p.setSpeed("ped", ped_speed(commanded["ped"].target - walked))
    except SimulationError:
        raise
    except Exception as e:
        raise SimulationError(f"cannot steer the testers at {sim.time:.2f} s: {e}") from None


def _options(game: Any, s2: tuple, t: tuple) -> list[tuple]:
    try:
        return game.tester_options(s2, t)
    except (AvtestError, KeyError, IndexError, ValueError):
        return []


def _testers(sim: SumoSession) -> dict[str, dict]:
    if not sim.has_vehicle("car") or not sim.has_person("ped"):
        raise SimulationError(f"a tester left the simulation at {sim.time:.2f} s")
    car = sim.vehicle_state("car")
    ped = sim.person_state("ped")
    lane = sim.ts.person.getLaneID("ped")
    return {
        "car": {
            "lane": car["lane"],
            "lane_pos": car["lane_pos"],
            "x": car["x"],
            "y": car["y"],
            "speed": car["speed"],
            "accel": float(sim.ts.vehicle.getAcceleration("car")),
        },
        "ped": {
            "lane": lane,
            "lane_pos": ped["lane_pos"],
            "x": ped["x"],
            "y": ped["y"],
            "speed": ped["speed"],
        },
    }


def _obstacles(
    cells: LeftTurnCells, ego: dict, position: float, testers: dict, labels: dict
) -> tuple[Obstacle, ...]:
    """The testers as the system sees them: distance along its path to where it would enter the
    tester's path, straight-line distance, and whether the tester is in its path now."""
    out = []
    for name, kind, entry, busy in (
        ("car", "vehicle", cells.car_entry, "conflict"),
        ("ped", "pedestrian", cells.ped_entry, "crossing"),
    ):
        read = testers[name]
        straight = math.hypot(read["x"] - ego["x"], read["y"] - ego["y"])
        out.append(
            Obstacle(
                name, kind, round(entry - position, 4), round(straight, 4), labels[name] == busy
            )
        )
    return tuple(out)
