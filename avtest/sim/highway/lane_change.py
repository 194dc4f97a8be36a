"""Example 3.3 in highway-env: the ego merges from the top lane between two tester cars driven by
the winning-set + Monte Carlo strategy of Sec. 3.6 (the environment and the testers:
:mod:`avtest.sim.highway.env`).

Grounding: ``highway`` with two lanes (lane 0 at y = 0 is the top lane y_sys = 1, lane 1 at
y = 4 the bottom lane y_sys = 2). The scenario is the case's sampled one (``self.scenario``):
``cruise`` is the merge zone's speed, one cell per round, so a cell is ``cruise`` · ROUND metres;
cell c covers [X0 + c · cell, X0 + (c + 1) · cell) of a car's centre (clamped to -1 … TRACK + 1),
its lane the closest lane. Cells are those of ``lane_change_game(TRACK)`` (the ego from -1, the
testers from 0 and 1), judged with :func:`avtest.scenarios.lane_change.trace_arena`.

A round (one discrete step, ROUND seconds, SUBSTEPS ``env.step`` calls) follows the game's turns
(Def. 3.15): the ego acts at the step's start on what it sees (the testers' cells realized); the
ego's move is realized after DECIDE_AT seconds (it crosses into its next cell at
``ego_lead`` / cruise seconds, a merge is nearer the bottom lane by then); the strategy answers
that cell there (Monte Carlo search, Algorithm 3.1, over the exact winning set, as ``avtest
strategy lane_change``); the testers realize their answer by the round's end. The testers are
highway-env vehicles moved by their own dynamics (:func:`avtest.sim.highway.env.tester_vehicle`):
one that moves on cruises (or ramps up to ``cruise``), one that stays brakes to a stop in its
cell, both at TESTER_RATE m/s², within TESTER_ACCEL / TESTER_DECEL and ``cruise``. Cruising
testers cross into their next cell late in the round (``t1_offset``, ``t2_offset`` metres before
the round's end, from ``t1_lag`` and ``t2_lead``); a stop and a restart at the same rate keep a
tester on that phase, so every move is realized by the next decision. A move that is not (the
cells read back differ) is logged in the step's ``game.unrealized`` and as a run event.

A collision (highway-env's) ends the run; once the test is over (the objective, the merge, or the
end of the merge zone) the testers move on each round and the run ends POST steps later. A system
move off the game graph leaves the testers to keep their pace.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from avtest.errors import Infeasible
from avtest.scenarios import lane_change as lc
from avtest.scenarios.case import run_objective
from avtest.sim.engine import RunSetup, Step
from avtest.sim.groundings import register
from avtest.sim.highway.env import (
    SIM_FREQUENCY,
    HighwayGrounding,
    TesterLimits,
    config,
    kinematics_view,
    pose,
    tester_vehicle,
)
from avtest.sim.sut import Command, Observation
from avtest.synthesis.game import TurnGame

__all__ = ["LaneChangeGrounding", "GridMergeRule", "X0", "TRACK", "LANE_Y", "ROUND"]

X0 = 60.0  # x where cell 0 begins
TRACK = 10  # the game's last cell (lane_change_game's default, as `avtest strategy`)
LANE_Y = {1: 0.0, 2: 4.0}  # y_sys -> lateral position (highway-env lane 0 / lane 1)
ROUND = 5.0  # seconds per discrete step (one game round): a stand leaves the merge room
SUBSTEP = 0.2  # seconds per env.step (policy frequency 5 Hz; the ego acts at the first)
SUBSTEPS = int(round(ROUND / SUBSTEP))
DECIDE_AT = 4  # env.steps into the round where the testers answer the ego's move (0.8 s)
TESTER_ACCEL = 4.0  # m/s², the testers' declared limits (their top speed: the zone's cruise)
TESTER_DECEL = 4.5
TESTER_RATE = 3.6  # m/s², how fast they ramp between a stand and cruise
POST = 1  # steps after the test is over (the testers keep their pace, the ego settles)
LAST_STEP = 40
TESTERS = ("t1", "t2")


@dataclass(frozen=True)
class MergeScenario:
    """A run's sampled scenario in highway-env metres: the zone's speed, the ego's lead before
    its next cell at a round's start and the testers' offsets into their cells then."""

    cruise: float
    ego_lead: float
    offsets: tuple[float, float]

    @classmethod
    def from_scenario(cls, scenario: dict) -> MergeScenario:
        """From ``cruise``, ``sut_offset``, ``t1_lag`` and ``t2_lead``."""
        lead = 0.5 + float(scenario["sut_offset"]) / 2
        return cls(
            float(scenario["cruise"]),
            lead,
            (5.5 + float(scenario["t1_lag"]), 5.5 + float(scenario["t2_lead"])),
        )

    @property
    def cell(self) -> float:
        """Metres per cell: one round at the zone's speed."""
        return self.cruise * ROUND

    def stand(self, i: int) -> float:
        """Where in its cell tester i stands: a stop decided at DECIDE_AT from cruise."""
        c = self.cruise
        return self.offsets[i] + c * DECIDE_AT * SUBSTEP + c * c / (2 * TESTER_RATE)

    def cell_of(self, x: float) -> int:
        return int(np.clip(math.floor((x - X0) / self.cell), -1, TRACK + 1))


@dataclass(frozen=True)
class GridMergeRule:
    """The built-in lane-change policy on the grounding's cells (Example 3.3's system): in the
    top lane, merge (LANE_RIGHT) as soon as no bottom-lane car is in the cell diagonally ahead,
    else keep the zone's pace (IDLE); in the bottom lane keep the pace."""

    x0: float
    cell: float
    top_y: float
    bottom_y: float

    def __call__(self, obs: np.ndarray) -> int:
        middle = (self.top_y + self.bottom_y) / 2
        x, y = float(obs[0][1]), float(obs[0][2])
        if y > middle:
            return 1  # IDLE
        ahead = math.floor((x - self.x0) / self.cell) + 1
        rows = [r for r in obs[1:] if r[0] > 0.5 and r[2] > middle]
        taken = any(math.floor((float(r[1]) - self.x0) / self.cell) == ahead for r in rows)
        return 1 if taken else 2


@register
class LaneChangeGrounding(HighwayGrounding):
    """Two lanes: the ego in cell -1 of the top lane, the testers standing in cells 0 and 1."""

    case = "lane_change"
    env_name = "highway, 2 lanes"
    max_steps = LAST_STEP + 1
    dt = ROUND

    def __init__(self, setup: RunSetup):
        self.geo: MergeScenario | None = None
        super().__init__(setup)

    @property
    def rule(self) -> GridMergeRule:  # type: ignore[override]
        geo = self._geometry()
        return GridMergeRule(X0, geo.cell, LANE_Y[1], LANE_Y[2])

    def _geometry(self) -> MergeScenario:
        if self.geo is None:
            self.geo = MergeScenario.from_scenario(self.scenario)
        return self.geo

    @property
    def limits(self) -> TesterLimits:
        return TesterLimits(self._geometry().cruise, TESTER_ACCEL, TESTER_DECEL, TESTER_RATE)

    def make_env(self, render: bool) -> Any:
        return _lane_change_env(render, self._geometry(), self.limits)

    def model(self) -> int:
        return TRACK

    def start(self, env: Any) -> dict:
        seed = self.setup.seed
        rollouts = self.library_case.parameter("rollouts", self.options.get("rollouts"))
        t0 = time.perf_counter()
        self.game = lc.objective_game(TRACK, run_objective(self.setup.structure))
        self.mcts = self.library_case.strategy(self.strategy_name)(self.game, seed, rollouts)
        self.synthesis_seconds = time.perf_counter() - t0
        self.obs, _ = env.reset(seed=seed)
        base = env.unwrapped
        self.ego, self.testers = base.vehicle, base.road.vehicles[1:3]
        self.idle = base.action_type.actions_indexes["IDLE"]
        self.s, self.t = self.game.initial
        self.history = [(self.s, self.t)]
        self.decision: dict = {"decision": "initial", "system": list(self.s), "options": None}
        self.prev: dict | None = None  # the labels of the step before
        self.collided = "none"
        self.over_at: int | None = None  # the step the test was over at
        return {"grounding": self._grounding_meta(), "strategy": self._strategy_meta(rollouts)}

    def _grounding_meta(self) -> dict:
        g = self._geometry()
        return {
            "cell": g.cell,
            "x0": X0,
            "track": TRACK,
            "round": ROUND,
            "substep": SUBSTEP,
            "decide_at": DECIDE_AT * SUBSTEP,
            "cruise": g.cruise,
            "ego_lead": g.ego_lead,
            "tester_offsets": dict(zip(TESTERS, g.offsets)),
            "tester_stands": {n: g.stand(i) for i, n in enumerate(TESTERS)},
            "lane_y": {"1": LANE_Y[1], "2": LANE_Y[2]},
            "simulation_frequency": SIM_FREQUENCY,
            "target_speeds": _speeds(g.cruise),
            "tester_limits": self.limits.to_json(),
        }

    def _strategy_meta(self, rollouts: int | None) -> dict:
        return lc.strategy_summary(self.game, rollouts, self.setup.seed, TRACK)

    def read(self, env: Any, k: int) -> Step:
        geo, ego = self._geometry(), self.ego
        s = (geo.cell_of(float(ego.position[0])), _lane(ego))
        t = tuple(geo.cell_of(float(v.position[0])) for v in self.testers)
        unrealized = self._unrealized(k, s, t)
        hit = [i for i, v in enumerate(self.testers) if v.crashed]
        if k > 0 and ego.crashed and hit:  # a collision is a shared cell (the run ends here)
            t = self._collision(s, hit, k)
            self.decision = {**self.decision, "decision": "collision"}
        self.s, self.t = s, t
        labels = {"x_sys": s[0], "y_sys": s[1], "x_t1": t[0], "x_t2": t[1]}
        labels["blame"] = "none" if self.prev is None else _blame(self.prev, labels)
        if self.decision["decision"] == "collision":
            labels["blame"] = self.collided
        self.prev = labels
        obs = self.obs if k == 0 else env.unwrapped.observation_type.observe()
        crashed = bool(ego.crashed)
        position = float(ego.position[0]) - (X0 - geo.cell)
        view = kinematics_view(env, obs)
        observation = Observation(
            k, k * ROUND, float(ego.speed), position, ROUND, self.setup.visibility, view
        )
        record = {
            "sut": {
                **pose(ego),
                "position": round(position, 4),
                "lane": int(ego.lane_index[2]),
                "cell": s[0],
                "crashed": crashed,
            },  # fmt: skip
            "testers": {
                n: {**pose(v), **v.motion(), "cell": t[i], "commanded": self.commanded(i)}
                for i, (n, v) in enumerate(zip(TESTERS, self.testers))
            },
            "game": {**self.decision, "testers": list(t), "unrealized": unrealized},
        }
        return Step(labels, observation, record, k * ROUND, {"k": k, "crashed": crashed})

    def commanded(self, i: int) -> int:
        """Tester i's cell as the strategy last commanded it."""
        return int(self.history[-1][1][i])

    def _unrealized(self, k: int, s: tuple, t: tuple) -> list[str]:
        """The testers' commanded cells (and the ego's cell the strategy answered) that the
        positions read back do not show; each also a run event."""
        if k == 0:
            return []
        out = []
        s_mid, t_cmd = self.history[-1]
        for i, n in enumerate(TESTERS):
            if t[i] != t_cmd[i]:
                out.append(f"{n} commanded to cell {t_cmd[i]}, read back in {t[i]}")
        if tuple(s) != tuple(s_mid):
            out.append(f"the ego answered in {list(s_mid)}, read back in {list(s)}")
        for m in out:
            self.events.append(f"step {k}: {m}")
        return out

    def _decide(self, k: int) -> None:
        """The testers' answer to the ego's move (read back DECIDE_AT into the round): their
        commanded cells and target speeds (cruise: move on, 0: stay)."""
        geo, ego, t = self._geometry(), self.ego, self.t
        s2 = (geo.cell_of(float(ego.position[0])), _lane(ego))
        options = None
        if self.over_at is not None:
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
        for v, c_old, c_new in zip(self.testers, t, t2):
            v.target_speed = geo.cruise if c_new > c_old else 0.0
        self.history.append((s2, tuple(t2)))
        self.decision = {"decision": source, "system": list(s2), "options": options,
                         "decided_at": round(k * ROUND + DECIDE_AT * SUBSTEP, 6)}  # fmt: skip

    def _collision(self, s2: tuple, hit: list[int], k: int) -> tuple:
        """The testers' cells at a collision (a tester hit shares the ego's cell), who caused it
        (``collided``: the ego, when it hit a tester ahead or changed lanes) and the event."""
        geo, x = self._geometry(), float(self.ego.position[0])
        t2 = tuple(
            s2[0] if i in hit else geo.cell_of(float(v.position[0]))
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
        """One round: the ego's action at its first env.step, the testers' answer DECIDE_AT
        env.steps in, the rest of the round (stopped early by a collision)."""
        super().apply(env, step, command)  # checks the action, the first env.step
        for j in range(1, SUBSTEPS):
            if self.ego.crashed:
                break
            if j == DECIDE_AT:
                self._decide(step.state["k"])
            env.step(self.idle)
        if len(self.history) == step.state["k"] + 1:  # a collision before the answer
            self.history.append((self.s, self.t))


def _speeds(cruise: float) -> list[float]:
    """The ego's target speeds: one cell per round at most."""
    return [0.0, round(cruise / 2, 6), round(cruise, 6)]


def _lane(v: Any) -> int:
    return 2 if int(v.lane_index[2]) == 1 else 1


def _blame(prev: dict, cur: dict) -> str:
    """Who entered the other's cell when the ego shares a bottom-lane cell with a tester."""
    for t in ("x_t1", "x_t2"):
        if cur["y_sys"] == 2 and cur["x_sys"] == cur[t]:
            moved = (prev["x_sys"], prev["y_sys"]) != (cur["x_sys"], cur["y_sys"])
            return "sys" if moved and prev[t] == cur[t] else "test"
    return "none"


def _lane_fallback(game: TurnGame, s2: tuple, t: tuple) -> tuple:
    """Off the game graph: a system that merged into a tester's cell finds the testers staying
    (they do not clear the cell it had no right to); else keep the pace if that is a legal
    tester move, else the first one."""
    if s2[1] == 2 and s2[0] in t:
        return t
    moves = list(game.tester_moves(s2, t)) if s2 in set(game.system_states) else []
    keep = (min(t[0] + 1, TRACK), min(t[1] + 1, TRACK))
    if keep in moves or not moves:
        return keep if keep[0] < keep[1] else t
    return moves[0]


def _lane_change_env(render: bool, geo: MergeScenario, limits: TesterLimits) -> Any:
    from highway_env.envs.highway_env import HighwayEnv

    class LaneChangeEnv(HighwayEnv):
        """Two lanes, the ego at cell -1 of the top lane, the testers standing in cells 0, 1."""

        def _create_vehicles(self) -> None:
            road = self.road
            x = X0 - geo.ego_lead
            ego = self.action_type.vehicle_class(road, np.array([x, LANE_Y[1]]), 0.0, geo.cruise)
            self.controlled_vehicles = [ego]
            road.vehicles.append(ego)
            for c in (0, 1):
                x = X0 + c * geo.cell + geo.stand(c)
                road.vehicles.append(tester_vehicle(road, x, LANE_Y[2], 0.0, limits))

    extra = {
        "lanes_count": 2,
        "vehicles_count": 0,
        "policy_frequency": int(round(1 / SUBSTEP)),
        "screen_width": 900,
        "screen_height": 150,
        "scaling": 4.0,
        "centering_position": [0.3, 0.5],
    }
    speeds = _speeds(geo.cruise)
    return LaneChangeEnv(config=config(speeds, extra), render_mode="rgb_array" if render else None)
