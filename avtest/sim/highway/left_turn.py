"""Example 3.4 in highway-env: the ego turns left across the path of an oncoming tester car and
a tester pedestrian, placed by the same strategy as in SUMO (the steps and the testers:
:mod:`avtest.sim.highway.env`).

Grounding: ``intersection`` without its random traffic or its right-of-way regulation. The ego
comes from the south and turns left (west, destination ``o1``); the tester car comes from the
north and goes straight through the ego's turn; the tester pedestrian (a PED_SIZE m object)
crosses the ego's exit lane CROSS_AT metres after the junction. Each tester state of the
auxiliary game ``left_turn_game`` (car far / conflict k / gone, pedestrian away / crossing k /
gone) is a fixed pose (the testers stand between steps); the ego's state is read back:
``approach`` on its access lane, ``wait`` once it has stood still within WAIT_ZONE metres of the
stop line, ``turn`` once it moves off (or passes the line), ``done`` once it is DONE_AFTER metres
past the crossing on its exit lane (monotone). The strategy is
:func:`avtest.scenarios.left_turn.tester_strategy` (as in SUMO and ``avtest strategy
left_turn``); a system move the game does not have leaves the testers to clear out as in SUMO
(:func:`avtest.scenarios.left_turn.clear_out`). The run ends at a collision, or SETTLE steps
after the turn is done with both testers gone.

Each step message has the ego's and the testers' poses read back from highway-env, the
commanded states and poses, the game state and the decision's source, and the labels.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from avtest.scenarios import left_turn as lt
from avtest.sim.engine import Step
from avtest.sim.groundings import register
from avtest.sim.highway.env import (
    DT,
    SIM_FREQUENCY,
    HighwayGrounding,
    config,
    kinematics_view,
    place,
    pose,
    tester,
)
from avtest.sim.highway.policy import LeftTurnRule
from avtest.sim.sut import Observation

__all__ = ["LeftTurnGrounding", "STOP_Y", "STOPPED", "CROSS_X", "SPEEDS"]

# highway-env's intersection: lane width 4, left-turn radius 13, junction at ±11
STOP_Y = 11.0  # the ego's stop line (end of its access lane o0 -> ir0, heading -y)
SPEEDS = [0.0, 5.0]  # the ego's target speeds
WAIT_ZONE = 8.0  # metres before the stop line where standing still is waiting at it
STOPPED = 0.5  # m/s
CAR_X = -2.0  # the tester car's lane (heading +y, straight through the junction)
CAR_Y = {"far": -25.0, "gone": 20.0}
CAR_CONFLICT_Y = (-1.0, 1.5, 4.0)  # conflict k = 1, 2, 3: across the ego's turn (y ≈ 1.6)
CROSS_AT = 4.0  # metres along the ego's exit lane (x = -11 → -111, y = -2) of the crossing
CROSS_X = -11.0 - CROSS_AT
PED_Y = {"away": -6.0, "gone": 1.5}
PED_CROSSING_Y = (-3.0, -2.0, -1.0)  # crossing k = 1, 2, 3: on the ego's exit lane (y in -4…0)
PED_SIZE = 0.8
DONE_AFTER = 5.0  # metres past the crossing (ego centre) where the turn is done
LAST_STEP = 60
SETTLE = 2  # steps with the turn done and both testers gone before the run ends


@register
class LeftTurnGrounding(HighwayGrounding):
    """The intersection: the ego from the south, the car from the north, the pedestrian on the
    ego's exit lane."""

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
        self.game, self.mcts = self.library_case.strategy(self.strategy_name)(seed, rollouts)
        self.synthesis_seconds = time.perf_counter() - t0
        env.reset(seed=seed)
        self.ego, self.car, self.ped = env.unwrapped.road.vehicles[:3]
        self.s, self.t = self.game.initial
        self.history = [(self.s, self.t)]
        self.sys = "approach"
        self.travelled, self.last_xy = 0.0, np.array(self.ego.position, dtype=float)
        self.settled = 0
        return {
            "grounding": {
                "stop_y": STOP_Y,
                "sut_start": self.scenario["sut_start"],
                "wait_zone": WAIT_ZONE,
                "car_x": CAR_X,
                "car_y": CAR_Y,
                "car_conflict_y": list(CAR_CONFLICT_Y),
                "cross_x": CROSS_X,
                "ped_y": PED_Y,
                "ped_crossing_y": list(PED_CROSSING_Y),
                "simulation_frequency": SIM_FREQUENCY,
                "target_speeds": SPEEDS,
            },
            "strategy": lt.strategy_summary(self.game, self.mcts, seed),
        }

    def read(self, env: Any, k: int) -> Step:
        source, options = ("initial", None) if k == 0 else self._round()
        t = self.t
        commanded = {"car": _car_pose(t[0], t[1]), "ped": _ped_pose(t[2], t[3])}
        place(self.car, *commanded["car"], 0.0)
        place(self.ped, *commanded["ped"], 0.0)
        obs = env.unwrapped.observation_type.observe()
        labels = {
            "sys": self.sys,
            "car": _car_state(float(self.car.position[1])),
            "ped": _ped_state(float(self.ped.position[1])),
        }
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
                name: {
                    **pose(v),
                    "state": labels[name],
                    "commanded": {"state": state, "k": n, "x": xy[0], "y": xy[1]},
                }
                for name, v, state, n, xy in (
                    ("car", self.car, t[0], t[1], commanded["car"]),
                    ("ped", self.ped, t[2], t[3], commanded["ped"]),
                )
            },
            "game": {
                "decision": source,
                "system": list(self.s),
                "testers": list(t),
                "options": options,
            },
        }
        return Step(labels, observation, record, k * DT, {"k": k, "crashed": crashed})

    def _round(self) -> tuple[str, list]:
        """The ego's state read back and the testers' answer: the decision's source and the
        testers' options in the game."""
        ego, s, t = self.ego, self.s, self.t
        self.travelled += float(np.linalg.norm(ego.position - self.last_xy))
        self.last_xy = np.array(ego.position, dtype=float)
        self.sys = _sut_state(ego, self.sys)
        s2 = (self.sys, s[1] | lt.progress_mask(s[0], t))
        try:
            options = [list(o) for o in self.game.tester_options(s2, t)]
        except (KeyError, IndexError, ValueError):
            options = []
        if options:
            t2, source = self.mcts.decide(s2, t, self.history), "mcts"
        else:
            t2, source = lt.clear_out(t, self.sys), "off-game"
        self.s, self.t = s2, t2
        self.history.append((s2, t2))
        return source, options

    def finished(self, step: Step) -> bool:
        """A collision, the last step, or SETTLE steps with the turn done and both testers
        gone."""
        done = self.sys == "done" and self.t[0] == self.t[2] == "gone"
        self.settled = self.settled + 1 if done else 0
        k = step.state["k"]
        return step.state["crashed"] or k + 1 >= self.max_steps or self.settled > SETTLE


def _car_pose(state: str, k: int) -> tuple[float, float]:
    y = CAR_CONFLICT_Y[min(k, len(CAR_CONFLICT_Y)) - 1] if state == "conflict" else CAR_Y[state]
    return CAR_X, y


def _ped_pose(state: str, k: int) -> tuple[float, float]:
    y = PED_CROSSING_Y[min(k, len(PED_CROSSING_Y)) - 1] if state == "crossing" else PED_Y[state]
    return CROSS_X, y


def _car_state(y: float) -> str:
    return "far" if y < -11.0 else ("gone" if y > 11.0 else "conflict")


def _ped_state(y: float) -> str:
    return "away" if y < -4.0 else ("gone" if y > 0.0 else "crossing")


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
        along = -11.0 - float(ego.position[0])
        if along >= CROSS_AT + DONE_AFTER:
            return "done"
    return "done" if last == "done" else "turn"


def _left_turn_env(render: bool, sut_start: float) -> Any:
    from highway_env.envs.intersection_env import IntersectionEnv
    from highway_env.road.road import Road

    class LeftTurnEnv(IntersectionEnv):
        """The intersection, no random traffic, no regulation: the ego and the two testers."""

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
            self.road.vehicles.append(tester(self.road, CAR_X, CAR_Y["far"], np.pi / 2))
            ped = tester(self.road, CROSS_X, PED_Y["away"], np.pi / 2, PED_SIZE)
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
