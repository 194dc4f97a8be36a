"""Example 3.4 in SUMO: the unprotected left turn at the all-way stop of ``four_way``.

The system under test comes from the south (``south_in``), stops at the stop line and turns left
into ``west_out``. Two testers: an oncoming car from the north going straight (``north_in`` →
``south_out``, through the system's turn) and a pedestrian on the crossing of the system's exit
arm (``:c_c3``, first over ``west_out``'s lane, then over ``west_in``'s).
:class:`LeftTurnGrounding` runs it on the engine (:mod:`avtest.sim.engine`); :class:`LeftTurnCells`
is its geometry, read from the network by :func:`cells_of`.

Grounding (one discrete step = DT seconds = DT / SIM_STEP SUMO steps):

* the system's state is read from SUMO every step: ``approach`` on ``south_in``, ``wait`` once it
  has stood still (below 0.1 m/s) within WAIT_ZONE metres of the stop line, ``turn`` once it
  moves off it again (or is past the line), ``done`` once the whole car is on ``west_out`` past
  the crossing (the order is monotone: the state never goes back);
* the testers' states are the strategy's: the Monte Carlo strategy of Sec. 3.6 (Algorithm 3.1)
  restricted to the exact winning set of the auxiliary game graph ``left_turn_game`` (Fig. 3.5,
  the two progress propositions of Prop. 3.3's refinement: wait for the car alone, wait for the
  pedestrian alone), as ``avtest strategy left_turn`` builds and plays it
  (:func:`avtest.scenarios.left_turn.tester_strategy`). One game round is
  ROUND_STEPS discrete steps: at its first step the strategy answers the system's state of that
  step (the system moves, then the testers, Def. 3.14) and the testers are put on their new cells
  before the system acts; within the round they hold (a tester needs the round to move: a
  pedestrian in the system's path cannot leave it at the instant the system starts to turn). The
  system model of the game makes a full stop at the line before it turns (``wait`` then ``turn``,
  one round each at least); ``component-av`` stands at the line for MIN_STOP = one round, so the
  testers always answer its arrival before it may go;
* each tester state (and its round counter k) is a fixed cell: the car ``far`` on ``north_in``,
  ``conflict`` k on the junction's internal lane with its body across the system's path (a bit
  further on each round), ``gone`` on ``south_out``; the
  pedestrian ``away`` on the sidewalk of ``west_out`` next to the crossing, ``crossing`` k at
  k/(K+1) across ``west_out``'s lane on the crossing, ``gone`` over ``west_in``'s lane. avtest puts
  the testers there with ``moveTo`` every step (speed mode 0, speed 0), so neither SUMO's junction
  logic (the all-way stop, right of way) nor its walking model moves them; the log has the
  commanded cells and the positions read back from SUMO at the step, and after every step the
  grounding checks that SUMO has left them there (SimulationError otherwise).

The system sees a :class:`~avtest.sim.views.ConflictView`: the stop line (as its stop position
and its ``stop_line``) and the two testers as obstacles (the distance along its path to where it
would enter the tester's path, the straight-line distance, whether the tester is in its path).

The all-way stop: the testers ignore it (avtest places them); ``component-av`` keeps its own
stop (the stop-line planner of :mod:`avtest.sim.left_turn_planner`, driving in speed mode 0);
``sumo-default`` is SUMO's driver: it stops at the line for a moment only (the grounding counts a
stop at any SUMO step since the last discrete step: the step message's ``sut.slowest``) and then
follows SUMO's junction model, which does not yield to the tester car avtest has put in the
junction (it has no approach registered there).

If the system makes a move the game graph does not have (a faulty one turns while a tester is in
its path), the strategy has no move in the winning set; the testers then clear out
(:func:`avtest.scenarios.left_turn.clear_out`: a tester in the path leaves, one not yet in the
path waits until the system is done, then passes), so the assumptions of the system still hold
and the verdict is the system's.

Options: ``rollouts`` (Monte Carlo rollouts per tester decision) and ``conflict_rounds`` (rounds
a tester may stay in the system's path), the case's parameters.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from avtest.errors import AvtestError, SimulationError
from avtest.scenarios import left_turn as lt
from avtest.sim.engine import Step
from avtest.sim.groundings import register
from avtest.sim.left_turn_planner import STOPPED_SPEED
from avtest.sim.sumo.common import (
    DETERMINISTIC_PEDESTRIANS,
    DT,
    PEDESTRIAN_TYPE,
    SIM_STEP,
    SumoGrounding,
    drive,
    load_meta,
    net_file,
    sut_vehicle_type,
)
from avtest.sim.sumo.session import SumoSession
from avtest.sim.sut import Command, Observation
from avtest.sim.views import ConflictView, Obstacle

__all__ = [
    "LeftTurnGrounding",
    "LeftTurnCells",
    "Cell",
    "cells_of",
    "DT",
    "ROUND_STEPS",
    "CONFLICT_ROUNDS",
]

ROUND_STEPS = 4  # discrete steps per game round (1 s) while the system's state stays the same
CONFLICT_ROUNDS = lt.CONFLICT_ROUNDS  # rounds a tester may stay in the system's path
SUT_APPROACH = "south"  # the arm the system comes from
SUT_EXIT = "west"  # its left turn's exit arm
CAR_FROM, CAR_TO = "north", "south"  # the oncoming tester car goes straight
SUT_TOP_SPEED = 10.0  # m/s, the system's vehicle type's top speed
SUT_HALF = 0.9  # half the width of SUMO's default car
WAIT_ZONE = 3.0  # metres before the stop line where standing still is waiting at it
CAR_FAR = 22.8  # metres before its stop line where the oncoming car waits while far
CAR_GONE = 10.0  # metres into south_out where it is once gone
PED_AWAY = 0.5  # metres into the exit arm's sidewalk (next to the crossing) while away
PED_MARGIN = 0.8  # metres of crossing either side of the exit lane that count as in the path
PED_GONE = 2.4  # metres past the exit lane on the crossing once gone
CAR_LENGTH = 5.0  # SUMO's default passenger car
TESTER_CAR_TYPE = "tester_car"
_SAMPLES = 20  # samples per metre where the geometry searches along a lane's shape


@dataclass(frozen=True)
class Cell:
    """Where a tester is put for one of its discrete states: a lane and a position on it."""

    state: str
    k: int
    lane: str
    pos: float

    def to_json(self) -> dict:
        return {"state": self.state, "k": self.k, "lane": self.lane, "pos": self.pos}


@dataclass(frozen=True)
class LeftTurnCells:
    """Discrete states ↔ lanes and positions on ``four_way`` (see the module docstring)."""

    sut_route: tuple[str, str]
    sut_via: str  # the internal lane of the left turn
    stop_line: float  # metres along the system's route (the end of its approach lane)
    exit_lane: str
    car_route: tuple[str, str]
    car_lanes: tuple[str, str, str]  # far, conflict (internal), gone
    car_via_length: float
    car_cross: float  # position on the car's internal lane where the system's path crosses it
    car_stop_line: float
    crossing_lane: str
    ped_sidewalk: str
    ped_walk: tuple[str, str]  # the pedestrian's walk (it never walks: avtest places it)
    ped_zone: tuple[float, float]  # positions on the crossing that are the system's exit lane
    car_entry: float  # metres along the system's route where it enters the car's path
    ped_entry: float  # … and the pedestrian's
    conflict_rounds: int = CONFLICT_ROUNDS

    def car_cell(self, state: str, k: int) -> Cell:
        """The tester car's cell in state ``state`` at round ``k`` of it."""
        far, conflict, gone = self.car_lanes
        if state == "far":
            return Cell(state, k, far, round(self.car_stop_line - CAR_FAR, 3))
        if state == "conflict":  # its body across the system's path, a bit further each round
            span = CAR_LENGTH - 2.0
            pos = self.car_cross + 1.0 + span * (k - 1) / max(self.conflict_rounds - 1, 1)
            return Cell(state, k, conflict, round(min(pos, self.car_via_length), 3))
        return Cell(state, k, gone, CAR_GONE)

    def ped_cell(self, state: str, k: int) -> Cell:
        """The tester pedestrian's cell in state ``state`` at round ``k`` of it."""
        lo, hi = self.ped_zone
        if state == "away":
            return Cell(state, k, self.ped_sidewalk, PED_AWAY)
        if state == "crossing":
            pos = lo + (hi - lo) * k / (self.conflict_rounds + 1)
            return Cell(state, k, self.crossing_lane, round(pos, 3))
        return Cell(state, k, self.crossing_lane, round(hi + PED_GONE, 3))

    def car_state(self, lane: str) -> str:
        """The car's discrete state read back from its lane."""
        return dict(zip(self.car_lanes, ("far", "conflict", "gone"))).get(lane, "unknown")

    def ped_state(self, lane: str, pos: float) -> str:
        """The pedestrian's discrete state read back from its lane and position."""
        if lane == self.ped_sidewalk:
            return "away"
        if lane != self.crossing_lane:
            return "unknown"
        lo, hi = self.ped_zone
        if lo - PED_MARGIN <= pos <= hi + PED_MARGIN:
            return "crossing"
        return "gone" if pos > hi + PED_MARGIN else "unknown"

    def sut_state(
        self, lane: str, lane_pos: float, position: float, speed: float, last: str
    ) -> str:
        """The system's discrete state (monotone: never before ``last``)."""
        if lane == self.exit_lane and lane_pos >= CAR_LENGTH:
            now = "done"
        elif position > self.stop_line + 1e-6 or lane.startswith(":"):
            now = "turn"
        elif speed < STOPPED_SPEED and self.stop_line - position <= WAIT_ZONE:
            now = "wait"
        else:
            now = "approach"
        order = lt.SYSTEM_STATES
        return max(now, last, key=order.index)

    def to_json(self) -> dict:
        """The geometry and every tester cell, for the meta message."""
        rounds = self.conflict_rounds
        return {
            "sut_route": list(self.sut_route),
            "sut_via": self.sut_via,
            "stop_line": self.stop_line,
            "car_route": list(self.car_route),
            "car_lanes": list(self.car_lanes),
            "crossing_lane": self.crossing_lane,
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
        }


def _modes(idle: str, busy: str, rounds: int) -> list[tuple[str, int]]:
    return [(idle, 0)] + [(busy, k) for k in range(1, rounds + 1)] + [("gone", 0)]


@functools.lru_cache(maxsize=4)
def cells_of(net_dir: Path) -> LeftTurnCells:
    """The cells on a four-way network (ids from meta.json, geometry from the .net.xml)."""
    import sumolib

    meta = load_meta(net_dir)
    try:
        arms = meta["approaches"]
        sut_in, sut_out = arms[SUT_APPROACH], arms[SUT_EXIT]
        car_in, car_out = arms[CAR_FROM], arms[CAR_TO]
    except KeyError as e:
        raise SimulationError(f"network {net_dir.name}: meta.json has no approach {e}") from None
    net = sumolib.net.readNet(str(net_file(net_dir)), withInternal=True)
    sut_via, car_via = _via(net, sut_in, sut_out, net_dir), _via(net, car_in, car_out, net_dir)
    stop_line = net.getLane(sut_in["in_lane"]).getLength()
    crossing = net.getLane(sut_out["crossing"] + "_0")
    turn, car_lane = net.getLane(sut_via), net.getLane(car_via)

    def entry(shape: Any, clearance: float) -> float:
        return round(stop_line + _entry(turn, shape, clearance, net_dir), 3)

    return LeftTurnCells(
        sut_route=(sut_in["in"], sut_out["out"]),
        sut_via=sut_via,
        stop_line=stop_line,
        exit_lane=sut_out["out_lane"],
        car_route=(car_in["in"], car_out["out"]),
        car_lanes=(car_in["in_lane"], car_via, car_out["out_lane"]),
        car_via_length=car_lane.getLength(),
        car_cross=_nearest(car_lane, turn.getShape()),
        car_stop_line=net.getLane(car_in["in_lane"]).getLength(),
        crossing_lane=crossing.getID(),
        ped_sidewalk=f"{sut_out['out']}_{meta.get('sidewalk_lane_index', 0)}",
        ped_walk=(sut_out["out"], sut_out["in"]),
        ped_zone=_ped_zone(crossing, net.getLane(sut_out["out_lane"])),
        car_entry=entry(car_lane.getShape(), 0.9 + SUT_HALF + 0.5),
        ped_entry=entry(crossing.getShape(), crossing.getWidth() / 2 + SUT_HALF),
    )


def _via(net: Any, a: dict, b: dict, net_dir: Path) -> str:
    """The internal lane from arm ``a``'s approach lane into arm ``b``'s exit."""
    for c in net.getEdge(a["in"]).getOutgoing().get(net.getEdge(b["out"]), []):
        if c.getFromLane().getID() == a["in_lane"]:
            return c.getViaLaneID()
    raise SimulationError(f"network {net_dir.name}: no lane from {a['in']} to {b['out']}")


def _nearest(lane: Any, path: Any) -> float:
    """The offset on ``lane`` (the car's internal lane) nearest to ``path`` (the system's)."""
    from sumolib.geomhelper import distancePointToPolygon, positionAtShapeOffset

    shape = lane.getShape()
    n = int(lane.getLength() * _SAMPLES)
    best = min(
        range(n + 1),
        key=lambda i: distancePointToPolygon(positionAtShapeOffset(shape, i / _SAMPLES), path),
    )
    return round(best / _SAMPLES, 3)


def _entry(turn: Any, shape: Any, clearance: float, net_dir: Path) -> float:
    """The first offset on the ``turn`` lane within ``clearance`` metres of ``shape``."""
    from sumolib.geomhelper import distancePointToPolygon, positionAtShapeOffset

    path = turn.getShape()
    for i in range(int(turn.getLength() * _SAMPLES) + 1):
        d = i / _SAMPLES
        if distancePointToPolygon(positionAtShapeOffset(path, d), shape) <= clearance:
            return d
    raise SimulationError(f"network {net_dir.name}: the left turn crosses no tester path")


def _ped_zone(crossing: Any, exit_lane: Any) -> tuple[float, float]:
    """The positions on the crossing that are over the exit lane."""
    (cx0, cy0), (cx1, cy1) = crossing.getShape()[0], crossing.getShape()[-1]
    length = math.hypot(cx1 - cx0, cy1 - cy0)
    qx, qy = exit_lane.getShape()[0]
    middle = ((qx - cx0) * (cx1 - cx0) + (qy - cy0) * (cy1 - cy0)) / length
    half = exit_lane.getWidth() / 2
    return (round(middle - half, 3), round(middle + half, 3))


@register
class LeftTurnGrounding(SumoGrounding):
    """The all-way stop of ``four_way``: the SUT turning left, the tester car and pedestrian
    placed on the cells the Monte Carlo strategy chooses (the arena has no geometry:
    ``model()`` is None)."""

    case = "left_turn"
    network = "four_way"
    max_steps = 400
    extra = DETERMINISTIC_PEDESTRIANS

    def start(self, sim: SumoSession) -> dict:
        rounds = self.library_case.parameter("conflict_rounds", self.options.get("conflict_rounds"))
        rollouts = self.library_case.parameter("rollouts", self.options.get("rollouts"))
        self.cells = dataclasses.replace(cells_of(Path(self.setup.network)), conflict_rounds=rounds)
        seed = self.setup.seed
        t0 = time.perf_counter()  # solving the game is the strategy's offline synthesis
        self.game, self.mcts = self.library_case.strategy(self.strategy_name)(
            seed, rollouts, rounds
        )
        self.synthesis_seconds = time.perf_counter() - t0
        self.sut_start = self.cells.stop_line - self.scenario["sut_start"]
        _add_actors(sim, self.cells, self.sut_start)
        self.s_game, self.t = self.game.initial
        self.history = [(self.s_game, self.t)]
        self.sys_last = "approach"
        self.settled = 0
        self.slowest = math.inf  # the ego's slowest speed since the last discrete step
        return {
            "grounding": {
                **self.cells.to_json(),
                "dt": DT,
                "sim_step": SIM_STEP,
                "round_steps": ROUND_STEPS,
                "sut_start": self.sut_start,
            },
            "strategy": lt.strategy_summary(self.game, self.mcts, seed, rounds),
        }

    def observe(self, sim: SumoSession, k: int) -> Step | None:
        if "ego" not in sim.vehicles():
            return None
        ego = sim.vehicle_state("ego")
        position = self.sut_start + ego["distance"]
        # standing still at some SUMO step since the last discrete step counts (SUMO's own
        # driver stops at the all-way stop for a moment only)
        slowest = min(ego["speed"], self.slowest)
        sys = self._sut_state(ego, position, slowest)
        source, options = self._decide(sys, k)
        cells = {"car": self.cells.car_cell(*self.t[0:2]), "ped": self.cells.ped_cell(*self.t[2:4])}
        placed = _place(sim, cells)
        labels = {"sys": sys, **self._read_back(k, cells, placed)}
        obstacles = _obstacles(self.cells, ego, position, placed, labels)
        stop = self.cells.stop_line
        view = ConflictView(stop_position=stop, obstacles=obstacles, stop_line=stop)
        obs = Observation(k, sim.time, ego["speed"], position, DT, self.setup.visibility, view)
        record = {
            "sut": {**ego, "position": position, "state": sys, "slowest": slowest},
            "testers": {
                name: {"state": labels[name], "commanded": cells[name].to_json(), **placed[name]}
                for name in ("car", "ped")
            },
            "game": {
                "decision": source,
                "system": list(self.s_game),
                "testers": list(self.t),
                "options": options,
            },
            "obstacles": [o.__dict__ for o in obstacles],
            "collisions": [list(c) for c in sim.collisions()],
        }
        self.sys_last = sys
        return Step(labels, obs, record, sim.time, {"k": k, "speed": ego["speed"], "cells": cells})

    def finished(self, step: Step) -> bool:
        """The system is done and both testers are gone, for a whole round."""
        done = step.labels["sys"] == "done" and self.t[0] == self.t[2] == "gone"
        self.settled = self.settled + 1 if done else 0
        return self.settled >= ROUND_STEPS

    def apply(self, sim: SumoSession, step: Step, command: Command | None) -> None:
        drive(sim, command, step.state["speed"])
        self.slowest = math.inf
        for _ in range(self.substeps):
            sim.step()
            if "ego" in sim.vehicles():
                self.slowest = min(self.slowest, sim.ts.vehicle.getSpeed("ego"))
        after = _testers(sim)
        for name, cell in step.state["cells"].items():
            if not _at(after[name], cell):
                raise SimulationError(f"step {step.state['k']}: SUMO moved the {name} tester")

    def _sut_state(self, ego: dict, position: float, slowest: float) -> str:
        """The system's discrete state at this step (``slowest``: since the last step)."""
        last = self.sys_last
        sys = self.cells.sut_state(ego["lane"], ego["lane_pos"], position, slowest, last)
        if sys == "wait" and last == "wait" and ego["speed"] >= STOPPED_SPEED:
            sys = "turn"  # it moves off the stop line: the turn has begun
        return sys

    def _decide(self, sys: str, k: int) -> tuple[str, list | None]:
        """At a round of the game the testers move (the strategy, or off the game graph: they
        clear out); the decision's source and the testers' options (None between rounds)."""
        if k == 0 or k % ROUND_STEPS:
            return ("initial" if k == 0 else "held"), None
        s2 = (sys, self.s_game[1] | lt.progress_mask(self.s_game[0], self.t))
        options = [list(o) for o in _options(self.game, s2, self.t)]
        if options:
            t2, source = self.mcts.decide(s2, self.t, self.history), "mcts"
        else:
            t2, source = lt.clear_out(self.t, sys), "off-game"
        self.s_game, self.t = s2, t2
        self.history.append((s2, t2))
        return source, options

    def _read_back(self, k: int, cells: dict[str, Cell], placed: dict[str, dict]) -> dict:
        """The testers' states read back from SUMO; SimulationError unless on their cells."""
        states = {
            "car": self.cells.car_state(placed["car"]["lane"]),
            "ped": self.cells.ped_state(placed["ped"]["lane"], placed["ped"]["lane_pos"]),
        }
        for name, state in states.items():
            if state != cells[name].state or not _at(placed[name], cells[name]):
                raise SimulationError(
                    f"step {k}: the {name} tester was commanded to {cells[name].to_json()} "
                    f"but SUMO has it on {placed[name]['lane']} at "
                    f"{placed[name]['lane_pos']:.2f} m"
                )
        return states


def _add_actors(sim: SumoSession, cells: LeftTurnCells, sut_start: float) -> None:
    """The system's car before the stop line, the tester car far, the pedestrian away; one SUMO
    step, then the testers held (speed mode 0, speed 0: SUMO never moves them)."""
    sut_vehicle_type(sim, SUT_TOP_SPEED)
    sim.add_vehicle("ego", cells.sut_route, "sut", depart_pos=sut_start, depart_speed=0.0)
    sim.vehicle_type(TESTER_CAR_TYPE, sigma=0.0, speed_factor=1.0, speed_deviation=0.0)
    far = cells.car_cell("far", 0)
    sim.add_vehicle("car", cells.car_route, TESTER_CAR_TYPE, depart_pos=far.pos)
    sim.vehicle_type(PEDESTRIAN_TYPE, base="DEFAULT_PEDTYPE", speed_factor=1.0, speed_deviation=0.0)
    walk = cells.ped_walk
    sim.add_person("ped", walk[0], PED_AWAY, list(walk), 1.0, ptype=PEDESTRIAN_TYPE)
    sim.step()
    sim.command_speed("car", 0.0)
    sim.set_person_speed("ped", 0.0)


def _options(game: Any, s2: tuple, t: tuple) -> list[tuple]:
    try:
        return game.tester_options(s2, t)
    except (AvtestError, KeyError, IndexError, ValueError):
        return []


def _place(sim: SumoSession, cells: dict[str, Cell]) -> dict[str, dict]:
    """Put the testers on their cells (moveTo: immediate, outside SUMO's models); where SUMO
    has them then."""
    car, ped = cells["car"], cells["ped"]
    try:
        sim.ts.vehicle.moveTo("car", car.lane, car.pos)
        sim.command_speed("car", 0.0)
        sim.ts.person.moveTo("ped", ped.lane, ped.pos)
        sim.set_person_speed("ped", 0.0)
    except Exception as e:
        raise SimulationError(f"cannot place the testers at {sim.time:.2f} s: {e}") from None
    return _testers(sim)


def _testers(sim: SumoSession) -> dict[str, dict]:
    if "car" not in sim.vehicles() or "ped" not in sim.persons():
        raise SimulationError(f"a tester left the simulation at {sim.time:.2f} s")
    car = sim.vehicle_state("car")
    ped = sim.person_state("ped")
    lane = sim.ts.person.getLaneID("ped")
    return {
        "car": {"lane": car["lane"], "lane_pos": car["lane_pos"], "x": car["x"], "y": car["y"]},
        "ped": {"lane": lane, "lane_pos": ped["lane_pos"], "x": ped["x"], "y": ped["y"]},
    }


def _at(read: dict, cell: Cell) -> bool:
    return read["lane"] == cell.lane and abs(read["lane_pos"] - cell.pos) <= 1e-6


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
