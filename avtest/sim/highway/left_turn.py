"""Example 3.4 in highway-env: the ego turns left across the path of an oncoming tester car and
a tester pedestrian, both moved by highway-env's dynamics to the cells the same strategy as in
SUMO chooses (the environment and the testers: :mod:`avtest.sim.highway.env`).

Grounding: ``intersection`` without its random traffic or its right-of-way regulation (the
junction is the box ``|x|, |y| <= JUNCTION``). The ego comes from the south (``o0``, heading -y)
and turns left (west, destination ``o1``); the tester car comes from the north (x = CAR_X,
heading +y) and goes straight through the ego's turn (it crosses the turn's arc at y =
CAR_CROSS_Y); the tester pedestrian (a PED_SIZE m object, heading +y) crosses the ego's exit
lane (y in EXIT_LANE) CROSS_AT metres after the junction. One discrete step is one ``env.step``
(DT seconds, the ego's policy acts once per step).

* The ego's state is read back every step: ``approach`` on its access lane, ``wait`` once it
  has stood still within WAIT_ZONE metres of the stop line, ``turn`` once it moves off (or
  passes the line), ``done`` once it is DONE_AFTER metres past the crossing on its exit lane
  (monotone).
* The testers' moves are the strategy's: :func:`avtest.scenarios.left_turn.tester_strategy`
  (Monte Carlo search over the exact winning set of ``left_turn_game``, as in SUMO and ``avtest
  strategy left_turn``). A game round starts at step 0, at every step where the ego's state
  changes (Def. 3.14: the system moves, the testers answer at once) and ROUND_STEPS steps after
  the last round started; the strategy answers the ego's state from the testers' states *read
  back* at that step.
* The testers move by highway-env's own ``step()`` (kinematic vehicles,
  :func:`avtest.sim.highway.env.tester_vehicle`'s class): every simulation step a speed
  profile (:func:`stop_accel`, the fastest within the declared limits that stops on the target)
  gives the acceleration towards the commanded cell's target; they are created on their start
  cells at reset and never placed after. The car: CAR_MAX_SPEED, CAR_MAX_ACCEL, CAR_MAX_DECEL;
  the pedestrian: PED_MAX_SPEED, PED_MAX_ACCEL, PED_MAX_DECEL.
* Each discrete state of a tester is a *cell* (:class:`Cell`): a range of its coordinate along
  its path (the car: its front's y; the pedestrian: its centre's y) where it is read back in
  that state, and a target in it where it stands. The car: ``far`` before its stop line
  (front y < -JUNCTION), standing CAR_LINE_GAP before it; ``conflict`` in the junction, standing
  with its body across the ego's turn (centre CAR_HOLD_PAST past the crossing point); ``gone``
  with its front out of the junction, standing CAR_GONE past it. The pedestrian: ``away``
  before the exit lane (centre y < EXIT_LANE[0]), standing PED_KERB before it; ``crossing`` on
  the lane, standing in its middle; ``gone`` past it, standing at PED_GONE. The round is longer
  than the slowest move needs with the declared limits (:func:`move_seconds`, in the meta
  message), so every move is realized by the next round; a move that is not (a new round
  started early, the ego's state changed) is logged in the step's ``game.unrealized`` and as a
  run event, and the strategy continues from the states read back.
* A system move the game does not have leaves the testers to clear out as in SUMO
  (:func:`avtest.scenarios.left_turn.clear_out`).

The labels are the cells the testers are read back in. The run ends at a collision, or SETTLE
steps after the turn is done with both testers gone (read back and commanded). Each step message
has the ego's and the testers' poses, speeds and accelerations read back from highway-env (with
each tester's acceleration range and top speed over the step), the commanded cells, the game
state, the decision's source and the moves not realized.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from avtest.errors import AvtestError
from avtest.scenarios import left_turn as lt
from avtest.scenarios.case import run_objective
from avtest.scenarios.left_turn import Cell
from avtest.sim.engine import Step
from avtest.sim.groundings import register
from avtest.sim.highway.env import (
    DT,
    SIM_FREQUENCY,
    HighwayGrounding,
    TesterLimits,
    config,
    kinematics_view,
    pose,
    tester_class,
)
from avtest.sim.highway.policy import LeftTurnRule
from avtest.sim.sut import Observation

__all__ = [
    "LeftTurnGrounding",
    "Cell",
    "stop_accel",
    "move_seconds",
    "car_cell",
    "ped_cell",
    "STOP_Y",
    "STOPPED",
    "CROSS_X",
    "SPEEDS",
    "ROUND_STEPS",
    "CAR_LIMITS",
    "PED_LIMITS",
]

# highway-env's intersection: lane width 4, left-turn radius 13, junction at ±11
JUNCTION = 11.0  # half the side of the junction box
STOP_Y = JUNCTION  # the ego's stop line (end of its access lane o0 -> ir0, heading -y)
SPEEDS = [0.0, 5.0]  # the ego's target speeds
WAIT_ZONE = 8.0  # metres before the stop line where standing still is waiting at it
STOPPED = 0.5  # m/s
ROUND_STEPS = 3  # discrete steps per game round (3 s): the slowest move fits (move_seconds)
CAR_X = -2.0  # the tester car's lane (heading +y, straight through the junction)
CAR_LENGTH = 5.0  # highway-env's vehicle
CAR_CROSS_Y = round(JUNCTION - math.sqrt(13.0**2 - (JUNCTION + CAR_X) ** 2), 3)  # the turn's arc
CAR_LINE_GAP = 0.3  # metres before its stop line where the car's front stands while far
CAR_HOLD_PAST = 0.5  # metres past "centred on the ego's path" where it stands in conflict
CAR_GONE = 10.0  # metres past the junction where its front stands once gone
CAR_MAX_SPEED, CAR_MAX_ACCEL, CAR_MAX_DECEL = 10.0, 3.0, 4.5  # m/s, m/s², m/s²
CROSS_AT = 4.0  # metres along the ego's exit lane (x = -11 → -111, y = -2) of the crossing
CROSS_X = -JUNCTION - CROSS_AT
EXIT_LANE = (-4.0, 0.0)  # the exit lane's span in y, where the pedestrian is crossing
PED_SIZE = 0.8
PED_START = -6.0  # where the pedestrian's centre starts (it walks to the kerb)
PED_KERB = 0.3  # metres before the exit lane where its centre stands while away
PED_GONE = 1.5  # y where its centre stands once gone
PED_MAX_SPEED, PED_MAX_ACCEL, PED_MAX_DECEL = 1.5, 1.5, 1.5  # m/s, m/s², m/s²
CAR_LIMITS = TesterLimits(CAR_MAX_SPEED, CAR_MAX_ACCEL, CAR_MAX_DECEL, CAR_MAX_ACCEL)
PED_LIMITS = TesterLimits(PED_MAX_SPEED, PED_MAX_ACCEL, PED_MAX_DECEL, PED_MAX_ACCEL)
DONE_AFTER = 5.0  # metres past the crossing (ego centre) where the turn is done
LAST_STEP = 60
SETTLE = 2  # steps with the turn done and both testers gone before the run ends
TESTERS = ("car", "ped")


def car_cell(state: str, k: int = 0) -> Cell:
    """The tester car's cell (its front's y) in state ``state``, at round ``k`` of it."""
    if state == "far":
        return Cell(state, k, None, -JUNCTION, -JUNCTION - CAR_LINE_GAP)
    if state == "conflict":
        hold = round(CAR_CROSS_Y + CAR_LENGTH / 2 + CAR_HOLD_PAST, 3)
        return Cell(state, k, -JUNCTION, JUNCTION, hold)
    return Cell(state, k, JUNCTION, None, JUNCTION + CAR_GONE)


def ped_cell(state: str, k: int = 0) -> Cell:
    """The tester pedestrian's cell (its centre's y) in state ``state``, at round ``k`` of it."""
    lo, hi = EXIT_LANE
    if state == "away":
        return Cell(state, k, None, lo, lo - PED_KERB)
    if state == "crossing":
        return Cell(state, k, lo, hi, (lo + hi) / 2)
    return Cell(state, k, hi, None, PED_GONE)


class _Kind(NamedTuple):
    """A tester's cells, its coordinate's offset from its centre's y, its limits, its states
    in their order along its path."""

    cell: Callable[..., Cell]
    offset: float
    limits: TesterLimits
    states: tuple[str, str, str]


_TESTER = {
    "car": _Kind(car_cell, CAR_LENGTH / 2, CAR_LIMITS, ("far", "conflict", "gone")),
    "ped": _Kind(ped_cell, 0.0, PED_LIMITS, ("away", "crossing", "gone")),
}


def stop_accel(speed: float, gap: float, limits: TesterLimits, h: float) -> float:
    """The acceleration for the next simulation step of ``h`` seconds: the speed after it as
    high as the limits allow while the tester can still stop within ``gap`` metres (highway-env
    moves it ``speed · h`` first, then by the new speed and ``limits.decel`` of braking), never
    braking harder than ``limits.decel``, never backwards."""
    b = limits.decel
    room = max(gap - speed * h, 0.0)
    stop = -b * h + math.sqrt((b * h) ** 2 + 2 * b * room)
    want = max(0.0, speed - b * h, min(limits.max_speed, speed + limits.accel * h, stop))
    return (want - speed) / h


def move_seconds() -> dict[str, float]:
    """The slowest realization of each kind of tester move with the declared limits and
    :func:`stop_accel` (Euler steps as highway-env's): from standing on one cell's target until
    read back in the next cell."""
    out = {}
    for name, kind in _TESTER.items():
        for a, b in zip(kind.states, kind.states[1:]):
            out[f"{name} {a}->{b}"] = _seconds_to(kind.cell(a).target, kind.cell(b), kind.limits)
    return out


def _seconds_to(x: float, goal: Cell, limits: TesterLimits) -> float:
    h, v, t = 1.0 / SIM_FREQUENCY, 0.0, 0.0
    while not goal.holds(x) and t < 60.0:
        a = stop_accel(v, goal.target - x, limits, h)
        x, v, t = x + v * h, v + a * h, t + h
    return round(t, 3)


@functools.cache
def _target_class() -> type:
    class TargetTester(tester_class()):
        """A tester stepped by highway-env that drives to ``goal_y`` (its centre's y, heading
        +y) with :func:`stop_accel` every simulation step."""

        goal_y: float

        def act(self, action: dict | str | None = None) -> None:
            h = 1.0 / SIM_FREQUENCY
            gap = self.goal_y - float(self.position[1])
            a = stop_accel(float(self.speed), gap, self.limits, h)
            self.action = {"steering": 0.0, "acceleration": a}

    return TargetTester


def _target_tester(road: Any, name: str, x: float, y: float, size: float | None) -> Any:
    """Tester ``name`` at rest at (x, y) heading +y, standing there until it gets a goal."""
    v = _target_class()(road, np.array([x, y], dtype=float), np.pi / 2, 0.0)
    v.route = []  # not a leaving vehicle for highway-env's clean-up
    v.limits, v.target_speed, v.goal_y = _TESTER[name].limits, 0.0, y
    v.accel_range, v.top_speed = (0.0, 0.0), 0.0
    if size is not None:
        v.LENGTH = v.WIDTH = size
    return v


@register
class LeftTurnGrounding(HighwayGrounding):
    """The intersection: the ego from the south, the car from the north, the pedestrian on the
    ego's exit lane, both testers moved by highway-env to their commanded cells."""

    case = "left_turn"
    env_name = "intersection"
    max_steps = LAST_STEP + 1
    rule = LeftTurnRule(STOP_Y, CAR_X, CROSS_X, 2 * SPEEDS[1] * DT)

    def make_env(self, render: bool) -> Any:
        return _left_turn_env(render, self.scenario["sut_start"])

    def start(self, env: Any) -> dict:
        seed = self.setup.seed
        rollouts = self.library_case.parameter("rollouts", self.options.get("rollouts"))
        t0 = time.perf_counter()
        self.objective = run_objective(self.setup.structure)
        self.game, self.mcts = lt.forcing_strategy(
            self.library_case.strategy(self.strategy_name), seed, rollouts, None, self.objective
        )
        self.synthesis_seconds = time.perf_counter() - t0
        env.reset(seed=seed)
        self.ego, car, ped = env.unwrapped.road.vehicles[:3]
        self.testers = {"car": car, "ped": ped}
        self.s, self.t = self.game.initial
        self.history = [(self.s, self.t)]
        self._command(self.t)
        self.sys = self.sys_last = "approach"
        self.round_start = 0
        self.travelled, self.last_xy = 0.0, np.array(self.ego.position, dtype=float)
        self.settled = 0
        strategy = lt.strategy_summary(self.game, self.mcts, seed)
        return {"grounding": self._grounding_meta(), "strategy": strategy}

    def _grounding_meta(self) -> dict:
        cells = {
            name: [kind.cell(s, k).to_json() for s, k in _modes(kind.states, lt.CONFLICT_ROUNDS)]
            for name, kind in _TESTER.items()
        }
        return {
            "stop_y": STOP_Y,
            "junction": JUNCTION,
            "sut_start": self.scenario["sut_start"],
            "wait_zone": WAIT_ZONE,
            "car_x": CAR_X,
            "car_cross_y": CAR_CROSS_Y,
            "cross_x": CROSS_X,
            "exit_lane": list(EXIT_LANE),
            "coordinates": {"car": "front y", "ped": "centre y"},
            "cells": cells,
            "dt": DT,
            "round_steps": ROUND_STEPS,
            "move_seconds": move_seconds(),
            "simulation_frequency": SIM_FREQUENCY,
            "target_speeds": SPEEDS,
            "tester_limits": {name: _limits_json(kind.limits) for name, kind in _TESTER.items()},
        }

    def read(self, env: Any, k: int) -> Step:
        if k > 0:
            self._advance()
        read = {name: self._read_tester(name) for name in TESTERS}
        labels = {"sys": self.sys, "car": read["car"]["state"], "ped": read["ped"]["state"]}
        game = self._decide(k, labels)
        self.sys_last = self.sys
        obs = env.unwrapped.observation_type.observe()
        ego, crashed = self.ego, bool(self.ego.crashed)
        if crashed:
            self.events.append(f"highway-env: the ego collided at step {k} (in state {self.sys})")
        view = kinematics_view(env, obs)
        observation = Observation(
            k, k * DT, float(ego.speed), self.travelled, DT, self.setup.visibility, view
        )
        record = {
            "sut": {
                **pose(ego),
                "position": round(self.travelled, 4),
                "lane": list(map(str, ego.lane_index)),
                "state": self.sys,
                "crashed": crashed,
            },
            "testers": {
                name: {**read[name], "commanded": self.commanded[name].to_json()}
                for name in TESTERS
            },
            "game": game,
        }
        return Step(labels, observation, record, k * DT, {"k": k, "crashed": crashed})

    def _advance(self) -> None:
        """The ego's odometer and state after a step."""
        ego = self.ego
        self.travelled += float(np.linalg.norm(ego.position - self.last_xy))
        self.last_xy = np.array(ego.position, dtype=float)
        self.sys = _sut_state(ego, self.sys)

    def _read_tester(self, name: str) -> dict:
        """A tester as highway-env has it: pose, speed, acceleration, its motion over the last
        step, its coordinate along its path and the cell that is in."""
        v, kind = self.testers[name], _TESTER[name]
        along = round(float(v.position[1]) + kind.offset, 4)
        state = next(s for s in kind.states if kind.cell(s).holds(along))
        return {**pose(v), **v.motion(), "along": along, "state": state}

    def _round_starts(self, k: int) -> bool:
        return k == 0 or self.sys != self.sys_last or k - self.round_start >= ROUND_STEPS

    def _decide(self, k: int, labels: dict) -> dict:
        """At a round of the game the testers answer (the strategy, or off the game graph: they
        clear out) from the states read back; the decision's source, the game state, the
        testers' options (None between rounds) and the moves not realized."""
        if k == 0 or not self._round_starts(k):
            return self._game_record("initial" if k == 0 else "held", None, [])
        self.round_start = k
        t, unrealized, events = lt.read_back(self.t, self.commanded, labels, k)
        self.events.extend(events)
        s2 = (self.sys, self.s[1] | lt.progress_mask(self.s[0], t, self.objective))
        options = _options(self.game, s2, t)
        if options:
            t2, source = self.mcts.decide(s2, t, self.history), "mcts"
        else:
            t2, source = lt.clear_out(t, self.sys), "off-game"
        self.s, self.t = s2, t2
        self.history.append((s2, t2))
        self._command(t2)
        return self._game_record(source, options, unrealized)

    def _command(self, t: tuple) -> None:
        """The testers' cells for the game's tester state ``t``, their targets their goals."""
        self.commanded = {"car": car_cell(t[0], t[1]), "ped": ped_cell(t[2], t[3])}
        for name, cell in self.commanded.items():
            self.testers[name].goal_y = cell.target - _TESTER[name].offset

    def _game_record(self, source: str, options: list | None, unrealized: list) -> dict:
        return lt.game_record(source, self.s, self.t, options, unrealized)

    def finished(self, step: Step) -> bool:
        """A collision, the last step, or SETTLE steps with the turn done and both testers
        gone (read back and commanded)."""
        labels = step.labels
        commanded = self.t[0] == self.t[2] == "gone"
        done = labels["sys"] == "done" and labels["car"] == labels["ped"] == "gone" and commanded
        self.settled = self.settled + 1 if done else 0
        k = step.state["k"]
        return step.state["crashed"] or k + 1 >= self.max_steps or self.settled > SETTLE


def _limits_json(limits: TesterLimits) -> dict:
    return {
        "max_speed": limits.max_speed,
        "max_accel": limits.accel,
        "max_decel": limits.decel,
    }


def _modes(states: tuple[str, str, str], rounds: int) -> list[tuple[str, int]]:
    """Every (state, round) of a tester: its idle state, each round in the path, gone."""
    idle, busy, gone = states
    return [(idle, 0)] + [(busy, k) for k in range(1, rounds + 1)] + [(gone, 0)]


def _options(game: Any, s2: tuple, t: tuple) -> list[list]:
    """The testers' options in the game at (s2, t); none off the game graph."""
    try:
        return [list(o) for o in game.tester_options(s2, t)]
    except (AvtestError, KeyError, IndexError, ValueError):
        return []


def _sut_state(ego: Any, last: str) -> str:
    """approach / wait / turn / done from the ego's lane and pose (monotone)."""
    road, lane_id = ego.lane_index[:2]
    speed = float(ego.speed)
    if (road, lane_id) == ("o0", "ir0"):
        to_line = float(ego.position[1]) - STOP_Y
        if last == "approach":
            return "wait" if to_line <= WAIT_ZONE and speed < STOPPED else "approach"
        return "turn" if speed >= STOPPED else last
    if (road, lane_id) == ("il1", "o1"):
        along = -JUNCTION - float(ego.position[0])
        if along >= CROSS_AT + DONE_AFTER:
            return "done"
    return "done" if last == "done" else "turn"


def _left_turn_env(render: bool, sut_start: float) -> Any:
    from highway_env.envs.intersection_env import IntersectionEnv
    from highway_env.road.road import Road

    class LeftTurnEnv(IntersectionEnv):
        """The intersection, no random traffic, no regulation: the ego and the two testers
        (the car standing at its stop line, the pedestrian before the exit lane)."""

        def _reset(self) -> None:
            self._make_road()
            self.road = Road(network=self.road.network, np_random=self.np_random)
            lane = self.road.network.get_lane(("o0", "ir0", 0))
            s = lane.length - sut_start
            ego = self.action_type.vehicle_class(
                self.road, lane.position(s, 0.0), lane.heading_at(s), SPEEDS[1]
            )
            ego.plan_route_to("o1")
            self.controlled_vehicles = [ego]
            self.road.vehicles.append(ego)
            car_y = car_cell("far").target - CAR_LENGTH / 2
            self.road.vehicles.append(_target_tester(self.road, "car", CAR_X, car_y, None))
            ped = _target_tester(self.road, "ped", CROSS_X, PED_START, PED_SIZE)
            self.road.vehicles.append(ped)

        def step(self, action: int):  # no spawning, no clean-up of the testers
            return super(IntersectionEnv, self).step(action)

    extra = {
        "action": {"longitudinal": True, "lateral": False},
        "destination": "o1",
        "screen_width": 600,
        "screen_height": 600,
        "centering_position": [0.5, 0.6],
        "scaling": 7.15,
    }
    return LeftTurnEnv(config=config(SPEEDS, extra), render_mode="rgb_array" if render else None)
