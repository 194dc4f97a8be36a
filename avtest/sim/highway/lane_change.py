"""Example 3.3 in highway-env: the ego merges from the top lane between two tester cars driven by
the winning-set + Monte Carlo strategy of Sec. 3.6 (the steps and the testers:
:mod:`avtest.sim.highway.env`).

Grounding: ``highway`` with two lanes (lane 0 at y = 0 is the top lane y_sys = 1, lane 1 at
y = 4 the bottom lane y_sys = 2). Game cell c is CELL metres long, centred at X0 + c * CELL; the
ego's cell is its rounded x, its lane the closest lane (it counts as merged once it is nearer
the bottom lane). Cells are those of ``lane_change_game(TRACK)`` (the ego from -1, the testers
from 0 and 1), judged with :func:`avtest.scenarios.lane_change.trace_arena`. Between two steps
a tester keeps the speed of its last commanded move (one cell per step is CELL / DT m/s), so a
tester that keeps its pace is never displaced; a change of pace moves it by one cell at the
step. The strategy: :func:`avtest.scenarios.lane_change.tester_strategy`, Monte Carlo search
(Algorithm 3.1) over the exact winning set of the game, as ``avtest strategy lane_change``
builds it. A collision is a shared cell and ends the run; once the test is over (the objective,
the merge, or the end of the merge zone) the testers keep one cell per step and the run ends
POST steps later. A system move off the game graph leaves the testers to keep their pace.

Each step message has the ego's and the testers' poses read back from highway-env, the
commanded cells, the game state and the decision's source, and the labels.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from avtest.errors import Infeasible
from avtest.scenarios import lane_change as lc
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
from avtest.sim.highway.policy import LaneChangeRule
from avtest.sim.sut import Command, Observation
from avtest.synthesis.game import TurnGame

__all__ = ["LaneChangeGrounding", "CELL", "X0", "TRACK", "LANE_Y", "SPEEDS"]

CELL = 10.0  # metres per cell (a car is 5 m long)
X0 = 60.0  # x of the centre of cell 0
TRACK = 10  # the game's last cell (lane_change_game's default, as `avtest strategy`)
LANE_Y = {1: 0.0, 2: 4.0}  # y_sys -> lateral position (highway-env lane 0 / lane 1)
SPEEDS = [0.0, CELL / DT / 2, CELL / DT]  # the ego's target speeds: one cell per step at most
POST = 1  # steps after the test is over (the testers keep their pace, the ego settles)
LAST_STEP = 40


@register
class LaneChangeGrounding(HighwayGrounding):
    """Two lanes: the ego at cell -1 of the top lane, the testers at cells 0 and 1 below."""

    case = "lane_change"
    env_name = "highway, 2 lanes"
    max_steps = LAST_STEP + 1
    rule = LaneChangeRule(CELL, LANE_Y[1], LANE_Y[2])

    def make_env(self, render: bool) -> Any:
        return _lane_change_env(render)

    def model(self) -> int:
        return TRACK

    def start(self, env: Any) -> dict:
        seed = self.setup.seed
        rollouts = self.library_case.parameter("rollouts", self.options.get("rollouts"))
        t0 = time.perf_counter()
        self.game = lc.lane_change_game(TRACK)
        self.game.solve()
        self.mcts = self.library_case.strategy(self.strategy_name)(self.game, seed, rollouts)
        self.synthesis_seconds = time.perf_counter() - t0
        self.obs, _ = env.reset(seed=seed)
        base = env.unwrapped
        self.ego, self.testers = base.vehicle, base.road.vehicles[1:3]
        self.s, self.t = self.game.initial
        self.history = [(self.s, self.t)]
        self.prev: dict | None = None  # the labels of the step before
        self.collided = "none"
        self.over_at: int | None = None  # the step the test was over at
        return {
            "grounding": {
                "cell": CELL,
                "x0": X0,
                "track": TRACK,
                "lane_y": {"1": LANE_Y[1], "2": LANE_Y[2]},
                "simulation_frequency": SIM_FREQUENCY,
                "target_speeds": SPEEDS,
            },
            "strategy": lc.strategy_summary(self.game, rollouts, seed, TRACK),
        }

    def read(self, env: Any, k: int) -> Step:
        if k == 0:
            source, options, obs = "initial", None, self.obs
        else:
            source, options = self._round(k)
            obs = env.unwrapped.observation_type.observe()
        s, t = self.s, self.t
        labels = {"x_sys": s[0], "y_sys": s[1], "x_t1": t[0], "x_t2": t[1]}
        labels["blame"] = "none" if self.prev is None else _blame(self.prev, labels)
        if source == "collision":
            labels["blame"] = self.collided
        self.prev = labels
        ego, crashed = self.ego, bool(self.ego.crashed)
        position = float(ego.position[0]) - (X0 - CELL)
        view = kinematics_view(env, obs)
        observation = Observation(
            k, k * DT, float(ego.speed), position, DT, self.setup.visibility, view
        )
        record = {
            "sut": {
                **pose(ego),
                "position": round(position, 4),
                "lane": int(ego.lane_index[2]),
                "cell": s[0],
                "crashed": crashed,
            },
            "testers": {
                f"t{i + 1}": {
                    **pose(v),
                    "cell": t[i],
                    "commanded": {"cell": t[i], "x": X0 + t[i] * CELL, "y": LANE_Y[2]},
                }
                for i, v in enumerate(self.testers)
            },
            "game": {"decision": source, "system": list(s), "testers": list(t), "options": options},
        }
        return Step(labels, observation, record, k * DT, {"k": k, "crashed": crashed})

    def _round(self, k: int) -> tuple[str, list | None]:
        """The ego's cell read back, the testers' answer placed: the decision's source and the
        testers' options in the game."""
        ego, testers, t = self.ego, self.testers, self.t
        s2 = (_lane_cell(float(ego.position[0])), 2 if int(ego.lane_index[2]) == 1 else 1)
        options = None
        hit = [i for i, v in enumerate(testers) if v.crashed]
        if ego.crashed and hit:  # a collision is a shared cell (the run ends here)
            t2, source = self._collision(s2, hit, k), "collision"
        elif self.over_at is not None:
            t2, source = (min(t[0] + 1, TRACK + 1), min(t[1] + 1, TRACK + 1)), "after-test"
        else:
            try:
                options = [list(o) for o in self.game.tester_options(s2, t)]
            except (KeyError, IndexError, ValueError):
                options = []
            try:
                t2, source = self.mcts.decide(s2, t, self.history), "mcts"
            except (Infeasible, KeyError, IndexError, ValueError):
                t2, source = _lane_fallback(self.game, s2, t), "off-game"
        if source != "collision":
            for v, c_old, c_new in zip(testers, t, t2):
                place(v, X0 + c_new * CELL, LANE_Y[2], (c_new - c_old) * CELL / DT)
        self.s, self.t = s2, t2
        self.history.append((s2, t2))
        return source, options

    def _collision(self, s2: tuple, hit: list[int], k: int) -> tuple:
        """The testers' cells at a collision (a tester hit shares the ego's cell), who caused it
        (``collided``: the ego, when it hit a tester ahead or changed lanes) and the event."""
        x = float(self.ego.position[0])
        t2 = tuple(
            s2[0] if i in hit else _lane_cell(float(v.position[0]))
            for i, v in enumerate(self.testers)
        )
        ahead = any(float(self.testers[i].position[0]) > x for i in hit)
        self.collided = "sys" if ahead or s2[1] != self.s[1] else "test"
        self.events.append(
            f"highway-env: the ego collided with "
            f"{' and '.join(f't{i + 1}' for i in hit)} at step {k}"
        )
        return t2

    def finished(self, step: Step) -> bool:
        """A collision, the last step, or POST steps after the test is over."""
        k, (s, t) = step.state["k"], (self.s, self.t)
        if self.over_at is None and (
            self.game.goal(s, t) or s[1] == 2 or (s[1] == 1 and s[0] >= TRACK)
        ):
            self.over_at = k
        over = self.over_at is not None and k >= self.over_at + POST
        return step.state["crashed"] or k + 1 >= self.max_steps or over

    def apply(self, env: Any, step: Step, command: Command | None) -> None:
        if self.over_at == step.state["k"]:  # the test is over: the testers keep one cell a step
            for v, c in zip(self.testers, self.t):
                v.speed = CELL / DT if c < TRACK + 1 else 0.0
        super().apply(env, step, command)


def _lane_cell(x: float) -> int:
    return int(np.clip(round((x - X0) / CELL), -1, TRACK + 1))


def _blame(prev: dict, cur: dict) -> str:
    """Who entered the other's cell when the ego shares a bottom-lane cell with a tester."""
    for t in ("x_t1", "x_t2"):
        if cur["y_sys"] == 2 and cur["x_sys"] == cur[t]:
            moved = (prev["x_sys"], prev["y_sys"]) != (cur["x_sys"], cur["y_sys"])
            return "sys" if moved and prev[t] == cur[t] else "test"
    return "none"


def _lane_fallback(game: TurnGame, s2: tuple, t: tuple) -> tuple:
    """Off the game graph: keep the pace if that is a legal tester move, else the first one."""
    moves = list(game.tester_moves(s2, t)) if s2 in set(game.system_states) else []
    keep = (min(t[0] + 1, TRACK), min(t[1] + 1, TRACK))
    if keep in moves or not moves:
        return keep if keep[0] < keep[1] else t
    return moves[0]


def _lane_change_env(render: bool) -> Any:
    from highway_env.envs.highway_env import HighwayEnv

    class LaneChangeEnv(HighwayEnv):
        """Two lanes, the ego at cell -1 of the top lane, the testers at cells 0 and 1."""

        def _create_vehicles(self) -> None:
            road = self.road
            ego = self.action_type.vehicle_class(
                road, np.array([X0 - CELL, LANE_Y[1]]), 0.0, CELL / DT
            )
            self.controlled_vehicles = [ego]
            road.vehicles.append(ego)
            for c in (0, 1):
                road.vehicles.append(tester(road, X0 + c * CELL, LANE_Y[2], 0.0))

    extra = {
        "lanes_count": 2,
        "vehicles_count": 0,
        "screen_width": 900,
        "screen_height": 150,
        "scaling": 5.0,
        "centering_position": [0.3, 0.5],
    }
    return LaneChangeEnv(config=config(SPEEDS, extra), render_mode="rgb_array" if render else None)
