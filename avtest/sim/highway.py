"""Quick checks in highway-env: the lane change (Example 3.3) and the left turn (Example 3.4)
with the same test structures and synthesized tester strategies as in SUMO (Section 3.6).

highway-env (gymnasium API, headless) simulates the system under test, the *ego*: a policy
``obs -> action`` (the built-in rule-based one, or a user's ``package.module:callable``, e.g. a
stable-baselines3 agent's ``predict``) gets highway-env's Kinematics observation (absolute
``presence, x, y, vx, vy`` rows, the ego first, unnormalized) and returns an action of the
environment's action space (DiscreteMetaAction). The testers are plain kinematic
:class:`~highway_env.vehicle.kinematics.Vehicle` objects, never highway-env's IDM: avtest sets
their position (and speed) at every discrete step from the strategy.

One discrete step = one round of the game (Def. 3.14) = one ``env.step`` = DT seconds
(policy frequency 1 Hz, SIM_FREQUENCY simulation steps). The round is grounded as: the ego acts
for DT; its state is read back and abstracted; the strategy answers that state (the system
moved, then the testers, Def. 3.15) and avtest puts each tester exactly on its commanded cell.

* Lane change: ``highway`` with two lanes (lane 0 at y = 0 is the top lane y_sys = 1, lane 1 at
  y = 4 the bottom lane y_sys = 2). Game cell c is CELL metres long, centred at
  X0 + c * CELL; the ego's cell is its rounded x, its lane the closest lane (it counts as merged
  once it is nearer the bottom lane). Cells are those of ``lane_change_game(TRACK)`` (the ego
  from -1, the testers from 0 and 1), judged with :func:`avtest.scenarios.lane_change.trace_arena`.
  Between two steps a tester keeps the speed of its last commanded move (one cell per step is
  CELL / DT m/s), so a tester that keeps its pace is never displaced; a change of pace moves it
  by one cell at the step. The strategy: Monte Carlo search (Algorithm 3.1) over the exact
  winning set of the game, as ``avtest strategy lane_change`` builds it.
* Left turn: ``intersection`` without its random traffic or its right-of-way regulation. The ego
  comes from the south and turns left (west, destination ``o1``); the tester car comes from the
  north and goes straight through the ego's turn; the tester pedestrian (a 0.8 m object) crosses
  the ego's exit lane CROSS_AT metres after the junction. Each tester state of the auxiliary
  game ``left_turn_game`` (car far / conflict k / gone, pedestrian away / crossing k / gone) is a
  fixed pose (the testers stand between steps); the ego's state is read back: ``approach`` on its
  access lane, ``wait`` once it has stood still within WAIT_ZONE metres of the stop line,
  ``turn`` once it moves off (or passes the line), ``done`` once it is DONE_AFTER metres past the
  crossing on its exit lane (monotone). The strategy is :func:`avtest.sim.left_turn.strategy_for`
  (as in SUMO and ``avtest strategy left_turn``); a system move the game does not have leaves the
  testers to clear out as in SUMO.

Each run logs the meta message, one ``/avtest/step`` per discrete step (the ego's and testers'
poses read back from highway-env, the commanded cells/poses, the game state and the decision's
source, the labels) and the policy as component ``policy`` (its observation and action).
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # headless pygame (rendering to arrays)
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # no banner on stdout

import numpy as np  # noqa: E402

from avtest.errors import Infeasible, SpecError  # noqa: E402
from avtest.scenarios import lane_change as lc  # noqa: E402
from avtest.scenarios import left_turn as lt  # noqa: E402
from avtest.synthesis.mcts import MCTSStrategy  # noqa: E402

__all__ = [
    "HIGHWAY_CASES",
    "PolicyError",
    "load_policy",
    "run_highway",
    "write_gif",
    "DT",
    "CELL",
    "X0",
]

DT = 1.0  # seconds per discrete step (one env.step, policy frequency 1 Hz)
SIM_FREQUENCY = 10  # highway-env simulation steps per second
ROLLOUTS = 200  # Monte Carlo rollouts per tester decision (the CLI's default)
OBSERVED = 5  # rows of the Kinematics observation (the ego first)
FEATURES = ["presence", "x", "y", "vx", "vy"]

# lane change
CELL = 10.0  # metres per cell (a car is 5 m long)
X0 = 60.0  # x of the centre of cell 0
TRACK = 10  # the game's last cell (lane_change_game's default, as `avtest strategy`)
LANE_Y = {1: 0.0, 2: 4.0}  # y_sys -> lateral position (highway-env lane 0 / lane 1)
LC_SPEEDS = [0.0, CELL / DT / 2, CELL / DT]  # the ego's target speeds: one cell per step at most
LC_POST = 1  # steps after the merge (the testers keep their pace, the ego settles in its lane)
LC_MAX_STEPS = 40

# left turn (highway-env's intersection: lane width 4, left-turn radius 13, junction at ±11)
STOP_Y = 11.0  # the ego's stop line (end of its access lane o0 -> ir0, heading -y)
SUT_START = 30.0  # metres before the stop line where the ego starts
LT_SPEEDS = [0.0, 5.0]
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
LT_MAX_STEPS = 60
LT_SETTLE = 2  # steps with the turn done and both testers gone before the run ends


class PolicyError(SpecError):
    """A user policy does not import, or returned an action outside the action space."""


Policy = Callable[[np.ndarray], Any]


@dataclass(frozen=True)
class HighwayCase:
    """A case's highway-env grounding: the function that runs it and the arena judging it."""

    name: str
    env: str
    strategies: tuple[str, ...]
    arena: Callable[[], Any]


HIGHWAY_CASES = {
    "lane_change": HighwayCase(
        "lane_change", "highway (2 lanes)", ("mcts",), lambda: lc.trace_arena(TRACK)
    ),
    "left_turn": HighwayCase("left_turn", "intersection", ("mcts",), lt.arena),
}


# --- systems under test -------------------------------------------------------------------------


def load_policy(spec: str | None) -> tuple[str, Policy | None]:
    """``None``/``"rule"``: the built-in rule-based policy (returned as None); otherwise
    ``package.module:callable`` imported (PolicyError on any failure). Returns (name, policy)."""
    if spec is None or spec == "rule":
        return "rule", None
    module, sep, attr = spec.partition(":")
    if not sep or not module or not attr:
        raise PolicyError(f"policy {spec!r} is not of the form package.module:callable")
    try:
        mod = importlib.import_module(module)
    except Exception as e:  # noqa: BLE001 - any import failure is the user's
        raise PolicyError(
            f"policy {spec!r}: cannot import {module!r} ({type(e).__name__}: {e})"
        ) from None
    obj: Any = mod
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise PolicyError(f"policy {spec!r}: {module!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    if not callable(obj):
        raise PolicyError(f"policy {spec!r}: {attr!r} is not callable")
    return spec, obj


def _checked_action(name: str, action: Any, space: Any, k: int) -> int:
    """The policy's action as an int of the Discrete space, or PolicyError."""
    if isinstance(action, np.ndarray) and action.size == 1:
        action = action.reshape(()).item()
    if isinstance(action, np.integer):
        action = int(action)
    if isinstance(action, bool) or not isinstance(action, int) or not space.contains(action):
        raise PolicyError(
            f"policy {name!r} returned {action!r} at step {k}, outside the action space "
            f"{space} (an int 0…{space.n - 1})"
        )
    return action


def _others(obs: np.ndarray) -> list[tuple[float, float]]:
    return [(float(r[1]), float(r[2])) for r in obs[1:] if r[0] > 0.5]


def lane_change_rule(obs: np.ndarray) -> int:
    """The built-in lane-change policy, the system of Example 3.3: in the top lane, merge
    (LANE_RIGHT) as soon as the bottom-lane cell diagonally ahead is free, otherwise keep one
    cell per step (IDLE); once in the bottom lane, keep the pace."""
    x, y = float(obs[0][1]), float(obs[0][2])
    if y > (LANE_Y[1] + LANE_Y[2]) / 2:
        return 1  # IDLE
    target = x + CELL
    free = all(abs(ox - target) >= CELL / 2 or oy < 2.0 for ox, oy in _others(obs))
    return 2 if free else 1  # LANE_RIGHT or IDLE


def left_turn_rule(obs: np.ndarray) -> int:
    """The built-in left-turn policy, a correct system of Example 3.4: stop at the line while
    the oncoming car has not passed the junction or the pedestrian has not crossed the exit
    lane (SLOWER), otherwise go (FASTER). Actions: 0 SLOWER, 1 IDLE, 2 FASTER."""
    y = float(obs[0][2])
    others = _others(obs)
    car = any(-4.0 < ox < 0.0 and oy < STOP_Y for ox, oy in others)
    ped = any(abs(ox - CROSS_X) < 2.0 and oy < 0.5 for ox, oy in others)
    before_line = y > STOP_Y
    if before_line and (car or ped) and y - STOP_Y < 2 * LT_SPEEDS[1] * DT:
        return 0
    return 2


RULES: dict[str, Policy] = {"lane_change": lane_change_rule, "left_turn": left_turn_rule}


# --- environments -------------------------------------------------------------------------------


def _tester(road: Any, x: float, y: float, heading: float, size: float | None = None) -> Any:
    from highway_env.vehicle.kinematics import Vehicle

    v = Vehicle(road, np.array([x, y], dtype=float), heading, 0.0)
    v.route = []  # not a leaving vehicle for highway-env's clean-up
    if size is not None:
        v.LENGTH = v.WIDTH = size
    return v


def _config(speeds: list[float], extra: dict) -> dict:
    return {
        "observation": {
            "type": "Kinematics",
            "features": FEATURES,
            "vehicles_count": OBSERVED,
            "absolute": True,
            "normalize": False,
            "clip": False,
            "see_behind": True,
            "order": "sorted",
        },
        "policy_frequency": int(round(1 / DT)),
        "simulation_frequency": SIM_FREQUENCY,
        "duration": 1000,
        "offscreen_rendering": True,
        **extra,
        "action": {
            "type": "DiscreteMetaAction",
            "target_speeds": speeds,
            **extra.get("action", {}),
        },
    }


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
                road.vehicles.append(_tester(road, X0 + c * CELL, LANE_Y[2], 0.0))

    config = _config(
        LC_SPEEDS,
        {
            "lanes_count": 2,
            "vehicles_count": 0,
            "screen_width": 900,
            "screen_height": 150,
            "scaling": 5.0,
            "centering_position": [0.3, 0.5],
        },
    )
    return LaneChangeEnv(config=config, render_mode="rgb_array" if render else None)


def _left_turn_env(render: bool) -> Any:
    from highway_env.envs.intersection_env import IntersectionEnv
    from highway_env.road.road import Road

    class LeftTurnEnv(IntersectionEnv):
        """The intersection, no random traffic, no regulation: the ego and the two testers."""

        def _reset(self) -> None:
            self._make_road()
            self.road = Road(network=self.road.network, np_random=self.np_random)
            lane = self.road.network.get_lane(("o0", "ir0", 0))
            s = lane.length - SUT_START
            ego = self.action_type.vehicle_class(
                self.road, lane.position(s, 0.0), lane.heading_at(s), LT_SPEEDS[1]
            )
            ego.plan_route_to("o1")
            self.controlled_vehicles = [ego]
            self.road.vehicles.append(ego)
            self.road.vehicles.append(_tester(self.road, CAR_X, CAR_Y["far"], np.pi / 2))
            ped = _tester(self.road, CROSS_X, PED_Y["away"], np.pi / 2, PED_SIZE)
            self.road.vehicles.append(ped)

        def step(self, action: int):  # no spawning, no clean-up of the testers
            return super(IntersectionEnv, self).step(action)

    config = _config(
        LT_SPEEDS,
        {
            "action": {"longitudinal": True, "lateral": False},
            "destination": "o1",
            "screen_width": 600,
            "screen_height": 600,
            "centering_position": [0.5, 0.6],
            "scaling": 7.15,
        },
    )
    return LeftTurnEnv(config=config, render_mode="rgb_array" if render else None)


# --- runs ---------------------------------------------------------------------------------------


def _pose(v: Any) -> dict:
    return {
        "x": round(float(v.position[0]), 4),
        "y": round(float(v.position[1]), 4),
        "speed": round(float(v.speed), 4),
        "heading": round(float(v.heading), 4),
    }


def _place(v: Any, x: float, y: float, speed: float) -> None:
    v.position = np.array([x, y], dtype=float)
    v.speed = float(speed)
    v.crashed = False
    v.on_state_update()


def _frame(env: Any) -> np.ndarray:
    """The scene as an RGB array (highway-env's viewer draws nothing under SDL's dummy video
    driver unless told to: it is drawn offscreen here)."""
    base = env.unwrapped
    if base.viewer is None:
        env.render()
        base.viewer.enabled = True
    return env.render()


def _versions() -> dict[str, str]:
    from importlib.metadata import version

    from avtest import __version__

    return {
        "avtest": __version__,
        "highway-env": version("highway-env"),
        "gymnasium": version("gymnasium"),
    }


def run_highway(
    case: str,
    policy: str | None,
    seed: int,
    writer: Any,
    render: bool = False,
    rollouts: int = ROLLOUTS,
) -> tuple[list[dict], list[np.ndarray], list[str]]:
    """One quick run of a case: the discrete trace (arena valuations), the rendered frames
    (empty unless ``render``) and what highway-env reported (collisions). PolicyError when the
    user policy misbehaves."""
    name, fn = load_policy(policy)
    run = _run_lane_change if case == "lane_change" else _run_left_turn
    if case not in HIGHWAY_CASES:
        raise SpecError(
            f"case {case!r} cannot run in highway-env (available: lane_change, left_turn)"
        )
    return run(name, fn or RULES[case], seed, writer, render, rollouts)


def _act(name: str, fn: Policy, obs: np.ndarray, env: Any, k: int) -> int:
    action = fn(np.array(obs, copy=True))
    return _checked_action(name, action, env.action_space, k)


def _policy_component(writer: Any, k: int, stamp: float, obs: np.ndarray, action: int, env: Any):
    labels = env.unwrapped.action_type.actions
    writer.component(
        "policy",
        {
            "k": k,
            "time": stamp,
            "inputs": {"observation": np.round(obs, 4).tolist()},
            "outputs": {"action": action, "meaning": labels.get(action, str(action))},
        },
    )


def _lane_cell(x: float) -> int:
    return int(np.clip(round((x - X0) / CELL), -1, TRACK + 1))


def _blame(prev: dict, cur: dict) -> str:
    """Who entered the other's cell when the ego shares a bottom-lane cell with a tester."""
    for t in ("x_t1", "x_t2"):
        if cur["y_sys"] == 2 and cur["x_sys"] == cur[t]:
            moved = (prev["x_sys"], prev["y_sys"]) != (cur["x_sys"], cur["y_sys"])
            return "sys" if moved and prev[t] == cur[t] else "test"
    return "none"


def _run_lane_change(name, fn, seed, writer, render, rollouts):
    game = lc.lane_change_game(TRACK)
    game.solve()
    mcts = MCTSStrategy(
        game, lc.random_system, lc.merge_cell, rollouts=rollouts, seed=seed, winning_filter=game
    )
    env = _lane_change_env(render)
    obs, _ = env.reset(seed=seed)
    base = env.unwrapped
    ego, testers = base.vehicle, base.road.vehicles[1:3]
    writer.meta(
        {
            "case": "lane_change",
            "simulator": "highway-env",
            "env": "highway, 2 lanes",
            "network": None,
            "versions": _versions(),
            "policy": name,
            "step_length": DT,
            "grounding": {
                "cell": CELL,
                "x0": X0,
                "track": TRACK,
                "lane_y": {"1": LANE_Y[1], "2": LANE_Y[2]},
                "simulation_frequency": SIM_FREQUENCY,
                "target_speeds": LC_SPEEDS,
            },
            "strategy": {
                "name": "mcts",
                "summary": "Monte Carlo search (Algorithm 3.1) over the exact winning set of "
                "lane_change_game, system model random_system, difficulty merge_cell (Def. 3.18)",
                "game": f"lane_change_game({TRACK})",
                "filter": "exact",
                "rollouts": rollouts,
                "seed": seed,
                "states": int(game.graph().n_states),
                "winning_states": int(game.winning_region().sum()),
            },
        }
    )
    s, t = game.initial
    history = [(s, t)]
    trace: list[dict] = []
    frames: list[np.ndarray] = []
    events: list[str] = []
    collided = "none"
    prev = None
    over_at = None
    for k in range(LC_MAX_STEPS + 1):
        stamp = round(k * DT, 6)
        if k > 0:
            x_m, lane = float(ego.position[0]), int(ego.lane_index[2])
            s2 = (_lane_cell(x_m), 2 if lane == 1 else 1)
            options = None
            hit = [i for i, v in enumerate(testers) if v.crashed]
            if ego.crashed and hit:  # a collision is a shared cell (the run ends here)
                t2 = tuple(
                    s2[0] if i in hit else _lane_cell(float(v.position[0]))
                    for i, v in enumerate(testers)
                )
                source = "collision"
                ahead = any(float(testers[i].position[0]) > x_m for i in hit)
                collided = "sys" if ahead or s2[1] != s[1] else "test"
                events.append(
                    f"highway-env: the ego collided with "
                    f"{' and '.join(f't{i + 1}' for i in hit)} at step {k}"
                )
            elif over_at is not None:
                t2, source = (min(t[0] + 1, TRACK + 1), min(t[1] + 1, TRACK + 1)), "after-test"
            else:
                try:
                    options = [list(o) for o in game.tester_options(s2, t)]
                except (KeyError, IndexError, ValueError):
                    options = []
                try:
                    t2, source = mcts.decide(s2, t, history), "mcts"
                except (Infeasible, KeyError, IndexError, ValueError):
                    t2, source = _lane_fallback(game, s2, t), "off-game"
            for v, c_old, c_new in zip(testers, t, t2):
                if source != "collision":
                    _place(v, X0 + c_new * CELL, LANE_Y[2], (c_new - c_old) * CELL / DT)
            s, t = s2, t2
            history.append((s, t))
            obs = base.observation_type.observe()
        else:
            options, source = None, "initial"
        labels = {"x_sys": s[0], "y_sys": s[1], "x_t1": t[0], "x_t2": t[1]}
        labels["blame"] = "none" if prev is None else _blame(prev, labels)
        if source == "collision":
            labels["blame"] = collided
        crashed = bool(ego.crashed)
        writer.step(
            {
                "k": k,
                "time": stamp,
                "sut": {
                    **_pose(ego),
                    "position": round(float(ego.position[0]) - (X0 - CELL), 4),
                    "lane": int(ego.lane_index[2]),
                    "cell": s[0],
                    "crashed": crashed,
                },
                "testers": {
                    f"t{i + 1}": {
                        **_pose(v),
                        "cell": t[i],
                        "commanded": {"cell": t[i], "x": X0 + t[i] * CELL, "y": LANE_Y[2]},
                    }
                    for i, v in enumerate(testers)
                },
                "labels": labels,
                "game": {
                    "decision": source,
                    "system": list(s),
                    "testers": list(t),
                    "options": options,
                },
            }
        )
        trace.append(labels)
        prev = labels
        if render:
            frames.append(_frame(env))
        if over_at is None and (game.goal(s, t) or s[1] == 2 or (s[1] == 1 and s[0] >= TRACK)):
            over_at = k  # the test is over: the testers keep one cell per step from now on
            for v, c in zip(testers, t):
                v.speed = CELL / DT if c < TRACK + 1 else 0.0
        if crashed or k == LC_MAX_STEPS or (over_at is not None and k >= over_at + LC_POST):
            break
        action = _act(name, fn, obs, env, k)
        _policy_component(writer, k, stamp, obs, action, env)
        obs, *_ = env.step(action)
    env.close()
    return trace, frames, events


def _lane_fallback(game: Any, s2: tuple, t: tuple) -> tuple:
    """Off the game graph: keep the pace if that is a legal tester move, else the first one."""
    moves = list(game.tester_moves(s2, t)) if s2 in set(game.system_states) else []
    keep = (min(t[0] + 1, TRACK), min(t[1] + 1, TRACK))
    if keep in moves or not moves:
        return keep if keep[0] < keep[1] else t
    return moves[0]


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


def _run_left_turn(name, fn, seed, writer, render, rollouts):
    from avtest.sim.left_turn import _clear_out, strategy_for
    from avtest.sim.left_turn import strategy_summary as left_turn_strategy_summary

    game, mcts = strategy_for(seed, rollouts)
    env = _left_turn_env(render)
    obs, _ = env.reset(seed=seed)
    base = env.unwrapped
    ego, car, ped = base.road.vehicles[:3]
    writer.meta(
        {
            "case": "left_turn",
            "simulator": "highway-env",
            "env": "intersection",
            "network": None,
            "versions": _versions(),
            "policy": name,
            "step_length": DT,
            "grounding": {
                "stop_y": STOP_Y,
                "sut_start": SUT_START,
                "wait_zone": WAIT_ZONE,
                "car_x": CAR_X,
                "car_y": CAR_Y,
                "car_conflict_y": list(CAR_CONFLICT_Y),
                "cross_x": CROSS_X,
                "ped_y": PED_Y,
                "ped_crossing_y": list(PED_CROSSING_Y),
                "simulation_frequency": SIM_FREQUENCY,
                "target_speeds": LT_SPEEDS,
            },
            "strategy": left_turn_strategy_summary(game, mcts, seed),
        }
    )
    s_game, t = game.initial
    history = [(s_game, t)]
    sys = "approach"
    events: list[str] = []
    travelled, last_xy = 0.0, np.array(ego.position, dtype=float)
    trace: list[dict] = []
    frames: list[np.ndarray] = []
    settled = 0
    for k in range(LT_MAX_STEPS + 1):
        stamp = round(k * DT, 6)
        options = None
        source = "initial"
        if k > 0:
            travelled += float(np.linalg.norm(ego.position - last_xy))
            last_xy = np.array(ego.position, dtype=float)
            sys = _sut_state(ego, sys)
            s2 = (sys, s_game[1] | lt.progress_mask(s_game[0], t))
            try:
                options = [list(o) for o in game.tester_options(s2, t)]
            except (KeyError, IndexError, ValueError):
                options = []
            if options:
                t2, source = mcts.decide(s2, t, history), "mcts"
            else:
                t2, source = _clear_out(t, sys), "off-game"
            s_game, t = s2, t2
            history.append((s_game, t))
        commanded = {"car": _car_pose(t[0], t[1]), "ped": _ped_pose(t[2], t[3])}
        _place(car, *commanded["car"], 0.0)
        _place(ped, *commanded["ped"], 0.0)
        obs = base.observation_type.observe()
        labels = {
            "sys": sys,
            "car": _car_state(float(car.position[1])),
            "ped": _ped_state(float(ped.position[1])),
        }
        crashed = bool(ego.crashed)
        if crashed:
            events.append(f"highway-env: the ego collided at step {k} (in state {sys})")
        writer.step(
            {
                "k": k,
                "time": stamp,
                "sut": {
                    **_pose(ego),
                    "position": round(travelled, 4),
                    "lane": list(map(str, ego.lane_index)),
                    "state": sys,
                    "crashed": crashed,
                },
                "testers": {
                    "car": {
                        **_pose(car),
                        "state": labels["car"],
                        "commanded": {
                            "state": t[0],
                            "k": t[1],
                            "x": commanded["car"][0],
                            "y": commanded["car"][1],
                        },
                    },
                    "ped": {
                        **_pose(ped),
                        "state": labels["ped"],
                        "commanded": {
                            "state": t[2],
                            "k": t[3],
                            "x": commanded["ped"][0],
                            "y": commanded["ped"][1],
                        },
                    },
                },
                "labels": labels,
                "game": {
                    "decision": source,
                    "system": list(s_game),
                    "testers": list(t),
                    "options": options,
                },
            }
        )
        trace.append(labels)
        if render:
            frames.append(_frame(env))
        settled = settled + 1 if sys == "done" and t[0] == t[2] == "gone" else 0
        if crashed or k == LT_MAX_STEPS or settled > LT_SETTLE:
            break
        action = _act(name, fn, obs, env, k)
        _policy_component(writer, k, stamp, obs, action, env)
        obs, *_ = env.step(action)
    env.close()
    return trace, frames, events


def write_gif(
    frames: list[np.ndarray], path: str | Path, seconds_per_frame: float = DT / 2
) -> Path:
    """The frames as an animated GIF (Pillow), twice real time by default."""
    from PIL import Image

    if not frames:
        raise SpecError("nothing to render: the run produced no frames")
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    images[0].save(
        p, save_all=True, append_images=images[1:], duration=int(seconds_per_frame * 1000), loop=0
    )
    return p
