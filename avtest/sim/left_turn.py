"""Example 3.4 in SUMO: the unprotected left turn at the all-way stop of ``four_way``.

The system under test comes from the south (``south_in``), stops at the stop line and turns left
into ``west_out``. Two testers: an oncoming car from the north going straight (``north_in`` →
``south_out``, through the system's turn) and a pedestrian on the crossing of the system's exit
arm (``:c_c3``, first over ``west_out``'s lane, then over ``west_in``'s).

Grounding (one discrete step = DT seconds = DT / SIM_STEP SUMO steps):

* the system's state is read from SUMO every step: ``approach`` on ``south_in``, ``wait`` once it
  has stood still (below 0.1 m/s) within WAIT_ZONE metres of the stop line, ``turn`` once it
  moves off it again (or is past the line), ``done`` once the whole car is on ``west_out`` past
  the crossing (the order is monotone: the state never goes back);
* the testers' states are the strategy's: the Monte Carlo strategy of Sec. 3.6 (Algorithm 3.1)
  restricted to the exact winning set of the auxiliary game graph ``left_turn_game`` (Fig. 3.5,
  the two progress propositions of Prop. 3.3's refinement: wait for the car alone, wait for the
  pedestrian alone), as ``avtest strategy left_turn`` builds and plays it. One game round is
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
  commanded cells and the positions read back from SUMO at the step and after it.

The all-way stop: the testers ignore it (avtest places them); ``component-av`` keeps its own
stop (the stop-line planner of :mod:`avtest.sim.left_turn_planner`, driving in speed mode 0);
``sumo-default`` is SUMO's driver: it stops at the line for a moment only (the grounding counts a
stop at any SUMO step of a discrete step) and then follows SUMO's junction model, which does not
yield to the tester car avtest has put in the junction (it has no approach registered there).

If the system makes a move the game graph does not have (a faulty one turns while a tester is in
its path), the strategy has no move in the winning set; the testers then clear out (a tester in
the path leaves, one not yet in the path waits until the system is done, then passes), so the
assumptions of the system still hold and the verdict is the system's.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from avtest.errors import AvtestError, SimulationError
from avtest.scenarios import left_turn as lt
from avtest.sim.left_turn_planner import STOPPED_SPEED
from avtest.sim.pedestrian import (
    ACCEL,
    DETERMINISTIC_PEDESTRIANS,
    DT,
    EMERGENCY_DECEL,
    SIM_STEP,
    load_meta,
    sut_vehicle_type,
)
from avtest.sim.sumo import SumoSession
from avtest.sim.sut import Command, Observation, Obstacle, SystemUnderTest
from avtest.synthesis.mcts import MCTSStrategy

__all__ = ["run_left_turn", "LeftTurnGrounding", "ROUND_STEPS", "CONFLICT_ROUNDS"]

ROUND_STEPS = 4  # discrete steps per game round (1 s) while the system's state stays the same
CONFLICT_ROUNDS = 3  # rounds a tester may stay in the system's path
ROLLOUTS = 200  # Monte Carlo rollouts per tester decision (the CLI's default)
SUT_APPROACH = "south"  # the arm the system comes from
SUT_EXIT = "west"  # its left turn's exit arm
CAR_FROM, CAR_TO = "north", "south"  # the oncoming tester car goes straight
SUT_START = 30.0  # metres before the stop line where the system's front starts
WAIT_ZONE = 3.0  # metres before the stop line where standing still is waiting at it
CAR_FAR = 22.8  # metres before its stop line where the oncoming car waits while far
CAR_GONE = 10.0  # metres into south_out where it is once gone
PED_AWAY = 0.5  # metres into the exit arm's sidewalk (next to the crossing) while away
PED_MARGIN = 0.8  # metres of crossing either side of the exit lane that count as in the path
PED_GONE = 2.4  # metres past the exit lane on the crossing once gone
CAR_LENGTH = 5.0  # SUMO's default passenger car
TESTER_CAR_TYPE = "tester_car"
PEDESTRIAN_TYPE = "tester_ped"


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
class LeftTurnGrounding:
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
        far, conflict, gone = self.car_lanes
        if state == "far":
            return Cell(state, k, far, round(self.car_stop_line - CAR_FAR, 3))
        if state == "conflict":  # its body across the system's path, a bit further each round
            span = CAR_LENGTH - 2.0
            pos = self.car_cross + 1.0 + span * (k - 1) / max(self.conflict_rounds - 1, 1)
            return Cell(state, k, conflict, round(min(pos, self.car_via_length), 3))
        return Cell(state, k, gone, CAR_GONE)

    def ped_cell(self, state: str, k: int) -> Cell:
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
            "conflict_rounds": self.conflict_rounds,
            "cells": {
                "car": [self.car_cell(s, k).to_json() for s, k in _modes("far", "conflict")],
                "ped": [self.ped_cell(s, k).to_json() for s, k in _modes("away", "crossing")],
            },
        }


def _modes(idle: str, busy: str, rounds: int = CONFLICT_ROUNDS) -> list[tuple[str, int]]:
    return [(idle, 0)] + [(busy, k) for k in range(1, rounds + 1)] + [("gone", 0)]


@functools.lru_cache(maxsize=4)
def grounding_of(net_dir: Path) -> LeftTurnGrounding:
    """The grounding on a four-way network (ids from meta.json, geometry from the .net.xml)."""
    import sumolib
    from sumolib.geomhelper import distancePointToPolygon, positionAtShapeOffset

    meta = load_meta(net_dir)
    try:
        arms = meta["approaches"]
        sut_in, sut_out = arms[SUT_APPROACH], arms[SUT_EXIT]
        car_in, car_out = arms[CAR_FROM], arms[CAR_TO]
    except KeyError as e:
        raise SimulationError(f"network {net_dir.name}: meta.json has no approach {e}") from None
    net = sumolib.net.readNet(str(net_dir / f"{net_dir.name}.net.xml"), withInternal=True)

    def via(a: dict, b: dict) -> str:
        for c in net.getEdge(a["in"]).getOutgoing().get(net.getEdge(b["out"]), []):
            if c.getFromLane().getID() == a["in_lane"]:
                return c.getViaLaneID()
        raise SimulationError(f"network {net_dir.name}: no lane from {a['in']} to {b['out']}")

    sut_via, car_via = via(sut_in, sut_out), via(car_in, car_out)
    stop_line = net.getLane(sut_in["in_lane"]).getLength()
    crossing = net.getLane(sut_out["crossing"] + "_0")
    (cx0, cy0), (cx1, cy1) = crossing.getShape()[0], crossing.getShape()[-1]
    length = math.hypot(cx1 - cx0, cy1 - cy0)
    exit_lane = net.getLane(sut_out["out_lane"])
    qx, qy = exit_lane.getShape()[0]
    middle = ((qx - cx0) * (cx1 - cx0) + (qy - cy0) * (cy1 - cy0)) / length
    half = exit_lane.getWidth() / 2
    turn = net.getLane(sut_via).getShape()
    car_shape = net.getLane(car_via).getShape()
    sut_half = 0.9  # half the width of SUMO's default car

    def crossing_point(shape) -> float:
        """Where on ``shape`` (the car's internal lane) the system's path comes nearest."""
        n = int(net.getLane(car_via).getLength() * 20)
        best = min(
            range(n + 1),
            key=lambda i: distancePointToPolygon(positionAtShapeOffset(shape, i / 20), turn),
        )
        return round(best / 20, 3)

    def entry(shape, clearance: float) -> float:
        n = int(net.getLane(sut_via).getLength() * 20)
        for i in range(n + 1):
            d = i / 20
            if distancePointToPolygon(positionAtShapeOffset(turn, d), shape) <= clearance:
                return round(stop_line + d, 3)
        raise SimulationError(f"network {net_dir.name}: the left turn crosses no tester path")

    return LeftTurnGrounding(
        sut_route=(sut_in["in"], sut_out["out"]),
        sut_via=sut_via,
        stop_line=stop_line,
        exit_lane=sut_out["out_lane"],
        car_route=(car_in["in"], car_out["out"]),
        car_lanes=(car_in["in_lane"], car_via, car_out["out_lane"]),
        car_via_length=net.getLane(car_via).getLength(),
        car_cross=crossing_point(car_shape),
        car_stop_line=net.getLane(car_in["in_lane"]).getLength(),
        crossing_lane=crossing.getID(),
        ped_sidewalk=f"{sut_out['out']}_{meta.get('sidewalk_lane_index', 0)}",
        ped_walk=(sut_out["out"], sut_out["in"]),
        ped_zone=(round(middle - half, 3), round(middle + half, 3)),
        car_entry=entry(car_shape, 0.9 + sut_half + 0.5),
        ped_entry=entry(crossing.getShape(), crossing.getWidth() / 2 + sut_half),
    )


def strategy_for(seed: int, rollouts: int = ROLLOUTS) -> tuple[Any, MCTSStrategy]:
    """The game and the testers' strategy, built as ``avtest strategy left_turn`` does."""
    game = lt.left_turn_game(conflict_rounds=CONFLICT_ROUNDS)
    game.solve()
    strategy = MCTSStrategy(
        game,
        lt.random_system,
        lt.waiting_rounds,
        rollouts=rollouts,
        seed=seed,
        winning_filter=game,
    )
    return game, strategy


def strategy_summary(game: Any, mcts: MCTSStrategy, seed: int) -> dict:
    """What /avtest/meta records about the testers' strategy (SUMO and highway-env alike)."""
    return {
        "name": "mcts",
        "summary": "Monte Carlo search (Algorithm 3.1) over the exact winning set of the "
        "auxiliary game graph left_turn_game (Fig. 3.5; Prop. 3.3's two progress propositions), "
        "system model random_system, difficulty waiting_rounds (Def. 3.18)",
        "game": "left_turn_game",
        "filter": "exact",
        "conflict_rounds": CONFLICT_ROUNDS,
        "rollouts": mcts.rollouts,
        "seed": seed,
        "states": int(game.graph().n_states),
        "winning_states": int(game.winning_region().sum()),
        "objective": lt.OBJECTIVE,
    }


def _clear_out(t: tuple, sys: str) -> tuple:
    """Off the game graph: a tester in the path leaves; one not yet in it waits while the
    system is not done, then passes (so both are eventually gone, as A_sys assumes)."""
    car, kc, ped, kp, r = t
    if car == "conflict":
        car, kc = "gone", 0
    elif car == "far" and sys == "done" and ped != "crossing":
        car, kc = "conflict", 1
    if ped == "crossing":
        ped, kp = "gone", 0
    elif ped == "away" and sys == "done" and car != "conflict":
        ped, kp = "crossing", 1
    return (car, kc, ped, kp, r)


def run_left_turn(
    net_dir: Path,
    sut: SystemUnderTest,
    seed: int,
    writer: Any,
    visibility: str = "high",
    max_steps: int = 400,
    strategy: str = "mcts",
) -> tuple[list[dict], LeftTurnGrounding]:
    """One run: the discrete trace (sys, car, ped at every step) and the grounding."""
    if strategy != "mcts":
        raise SimulationError(f"the left turn has no tester strategy {strategy!r} (use mcts)")
    g = grounding_of(Path(net_dir))
    game, mcts = strategy_for(seed)
    substeps = int(round(DT / SIM_STEP))
    trace: list[dict] = []
    net_file = Path(net_dir) / f"{Path(net_dir).name}.net.xml"
    with SumoSession(net_file, SIM_STEP, seed, extra=DETERMINISTIC_PEDESTRIANS) as sim:
        top = 10.0
        sut_vehicle_type(sim, top)
        start = g.stop_line - SUT_START
        sim.add_vehicle("ego", g.sut_route, "sut", depart_pos=start, depart_speed=0.0)
        sim.vehicle_type(TESTER_CAR_TYPE, sigma=0.0, speed_factor=1.0, speed_deviation=0.0)
        far = g.car_cell("far", 0)
        sim.add_vehicle("car", g.car_route, TESTER_CAR_TYPE, depart_pos=far.pos)
        sim.vehicle_type(
            PEDESTRIAN_TYPE, base="DEFAULT_PEDTYPE", speed_factor=1.0, speed_deviation=0.0
        )
        sim.add_person("ped", g.ped_walk[0], PED_AWAY, list(g.ped_walk), 1.0, ptype=PEDESTRIAN_TYPE)
        sim.step()
        sim.command_speed("car", 0.0)  # speed mode 0: SUMO never moves it
        sim.set_person_speed("ped", 0.0)
        writer.meta(
            {
                "case": "left_turn",
                "network": Path(net_dir).name,
                "seed": seed,
                "sut": sut.name,
                "grounding": {
                    **g.to_json(),
                    "dt": DT,
                    "sim_step": SIM_STEP,
                    "round_steps": ROUND_STEPS,
                    "sut_start": start,
                },
                "strategy": strategy_summary(game, mcts, seed),
                "backend": sim.backend,
            }
        )
        s_game, t = game.initial
        history = [(s_game, t)]
        sys_last = "approach"
        settled, slowest = 0, math.inf
        for k in range(max_steps):
            if "ego" not in sim.vehicles():
                break
            ego = sim.vehicle_state("ego")
            position = start + ego["distance"]
            # standing still at some SUMO step since the last discrete step counts (SUMO's own
            # driver stops at the all-way stop for a moment only)
            slowest = min(ego["speed"], slowest)
            sys = g.sut_state(ego["lane"], ego["lane_pos"], position, slowest, sys_last)
            if sys == "wait" and sys_last == "wait" and ego["speed"] >= STOPPED_SPEED:
                sys = "turn"  # it moves off the stop line: the turn has begun
            source = "initial" if k == 0 else "held"
            options = None
            if k > 0 and k % ROUND_STEPS == 0:  # a round of the game: the testers move
                s2 = (sys, s_game[1] | lt.progress_mask(s_game[0], t))
                options = [list(o) for o in _options(game, s2, t)]
                if options:
                    t2, source = mcts.decide(s2, t, history), "mcts"
                else:
                    t2, source = _clear_out(t, sys), "off-game"
                s_game, t = s2, t2
                history.append((s_game, t))
            cells = {"car": g.car_cell(t[0], t[1]), "ped": g.ped_cell(t[2], t[3])}
            _place(sim, cells)
            placed = _testers(sim)
            car_state = g.car_state(placed["car"]["lane"])
            ped_state = g.ped_state(placed["ped"]["lane"], placed["ped"]["lane_pos"])
            for name, state in (("car", car_state), ("ped", ped_state)):
                if state != cells[name].state or not _at(placed[name], cells[name]):
                    raise SimulationError(
                        f"step {k}: the {name} tester was commanded to {cells[name].to_json()} "
                        f"but SUMO has it on {placed[name]['lane']} at "
                        f"{placed[name]['lane_pos']:.2f} m"
                    )
            labels = {"sys": sys, "car": car_state, "ped": ped_state}
            obstacles = _obstacles(g, ego, position, placed, labels)
            now = sim.time
            stamp = round(now, 6)
            obs = Observation(
                k,
                now,
                ego["speed"],
                position,
                g.stop_line,
                obstacles,
                visibility,
                DT,
                stop_line=g.stop_line,
            )
            act = sut.act(obs)
            _apply(sim, act, ego["speed"])
            slowest = math.inf
            for _ in range(substeps):
                sim.step()
                if "ego" in sim.vehicles():
                    slowest = min(slowest, sim.ts.vehicle.getSpeed("ego"))
            after = _testers(sim)
            for name in ("car", "ped"):
                if not _at(after[name], cells[name]):
                    raise SimulationError(f"step {k}: SUMO moved the {name} tester")
            writer.step(
                {
                    "k": k,
                    "time": stamp,
                    "sut": {**ego, "position": position, "state": sys, "slowest": slowest},
                    "testers": {
                        name: {
                            "state": labels[name],
                            "commanded": cells[name].to_json(),
                            **placed[name],
                            "after": after[name],
                        }
                        for name in ("car", "ped")
                    },
                    "labels": labels,
                    "game": {
                        "decision": source,
                        "system": list(s_game),
                        "testers": list(t),
                        "options": options,
                    },
                    "obstacles": [o.__dict__ for o in obstacles],
                    "command": {"speed": act.speed, "emergency": act.emergency},
                    "collisions": [list(c) for c in sim.collisions()],
                }
            )
            for name, io in sut.components().items():
                writer.component(name, {"k": k, "time": stamp, **io})
            trace.append(labels)
            sys_last = sys
            settled = settled + 1 if sys == "done" and t[0] == t[2] == "gone" else 0
            if settled >= ROUND_STEPS:
                break
    return trace, g


def _options(game: Any, s2: tuple, t: tuple) -> list[tuple]:
    try:
        return game.tester_options(s2, t)
    except (AvtestError, KeyError, IndexError, ValueError):
        return []


def _place(sim: SumoSession, cells: dict[str, Cell]) -> None:
    """Put the testers on their cells (moveTo: immediate, outside SUMO's models)."""
    car, ped = cells["car"], cells["ped"]
    try:
        sim.ts.vehicle.moveTo("car", car.lane, car.pos)
        sim.command_speed("car", 0.0)
        sim.ts.person.moveTo("ped", ped.lane, ped.pos)
        sim.set_person_speed("ped", 0.0)
    except Exception as e:
        raise SimulationError(f"cannot place the testers at {sim.time:.2f} s: {e}") from None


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
    g: LeftTurnGrounding, ego: dict, position: float, testers: dict, labels: dict
) -> tuple[Obstacle, ...]:
    """The testers as the system sees them: distance along its path to where it would enter the
    tester's path, straight-line distance, and whether the tester is in its path now."""
    out = []
    for name, kind, entry, busy in (
        ("car", "vehicle", g.car_entry, "conflict"),
        ("ped", "pedestrian", g.ped_entry, "crossing"),
    ):
        read = testers[name]
        straight = math.hypot(read["x"] - ego["x"], read["y"] - ego["y"])
        out.append(
            Obstacle(
                name, kind, round(entry - position, 4), round(straight, 4), labels[name] == busy
            )
        )
    return tuple(out)


def _apply(sim: SumoSession, act: Command, speed: float) -> None:
    """Drive the commanded speed within the car's physics (ACCEL up, EMERGENCY_DECEL down)."""
    if act.speed is None:
        return
    reachable = min(max(act.speed, speed - EMERGENCY_DECEL * DT), speed + ACCEL * DT)
    sim.command_speed("ego", max(reachable, 0.0), DT)
