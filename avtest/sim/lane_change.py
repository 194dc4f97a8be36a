"""Example 3.3 in SUMO: the system under test merges from the left lane of ``two_lane`` between
two tester cars driven by the winning-set + Monte Carlo strategy of Sec. 3.6.

Grounding (the cells of :func:`avtest.scenarios.lane_change.lane_change_game`, track TRACK):

* lanes: the game's top lane (y = 1, where the system starts) is ``road_1`` (left), the target
  lane (y = 2) is ``road_0`` (right), where the testers drive;
* cells: cell c covers [ORIGIN + c·CELL, ORIGIN + (c+1)·CELL) of the road (front bumpers); the
  system starts in cell -1, the testers in cells 0 and 1, the merge zone ends with cell TRACK;
* time: one discrete step = ROUND seconds = ROUND / SIM_STEP SUMO steps.

One cell per step is drivable: CELL = 14 m in ROUND = 2 s is CRUISE = 7 m/s (25 km/h, a late
merge in slow, dense traffic). A car that moves forward cruises at CRUISE (14 m a step); one that
stays brakes linearly to a stop over the step (7 m: from RUN_AT = 3.5 m into its cell to
STOP_AT = 10.5 m) and starts again by accelerating linearly back to CRUISE (7 m: from STOP_AT to
the next cell's RUN_AT); every speed change is 3.5 m/s² at most. Two cars in neighbouring cells
are at least 2 m apart (5 m cars): CELL - length - (STOP_AT - RUN_AT).

Turns (Def. 3.15, the system first): at discrete step k the strategy observes the system's cell
and lane in SUMO (s_k: the system has moved) and commands the testers' cells t_k for step k + 1
(``MCTSStrategy.decide(s_k, t_{k-1})``); the system then decides its move knowing t_k (its
prediction of the testers, exact here), and both move during the step. So the testers are at
t_{k-1} at step k (their commanded cells of the step before), and the game's round k is
(s_k, t_k). The testers' speeds are set by avtest (speed mode 0, no lane changes); the system
changes lanes at the end of the step it merges in. After the objective (the system between the
testers) the testers stop in their cells and the run ends HOLD steps later.

When the system leaves the game's moves (a fault), the strategy cannot answer from its winning
set; the testers then fall back to keeping pace without entering the system's cell, and the
verdict judges what the system did.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Any

from avtest.errors import AvtestError, SimulationError
from avtest.scenarios.lane_change import lane_change_game, merge_cell, random_system
from avtest.sim.merge_planner import MergeView
from avtest.sim.pedestrian import load_meta
from avtest.sim.sumo import SumoSession
from avtest.sim.sut import Observation, SystemUnderTest
from avtest.synthesis.game import TurnGame
from avtest.synthesis.mcts import MCTSStrategy

__all__ = ["run_lane_change", "LaneChangeGrounding", "CELL", "ROUND", "SIM_STEP", "TRACK"]

TRACK = 10  # the merge zone's last cell (the default of ``avtest strategy lane_change``)
CELL = 14.0  # metres per cell
ROUND = 2.0  # seconds per discrete step
SIM_STEP = 0.05  # seconds per SUMO step
CRUISE = CELL / ROUND  # m/s: one cell per step
RUN_AT = 3.5  # metres into its cell where a cruising car is at each step
STOP_AT = RUN_AT + CRUISE * ROUND / 2  # where a car that stays has stopped (10.5 m)
ORIGIN = 30.0  # metres along the road where cell 0 begins
CAR_LENGTH = 5.0
MIN_GAP = 0.5  # SUMO's minGap of every car; the planner's safe gap
ROLLOUTS = 200  # the strategy's rollouts per decision (as ``avtest strategy``)
HOLD = 2  # steps run after the objective is observed
MAX_STEPS = 40
TOP, TARGET = 1, 2  # the game's lanes
TESTERS = ("t1", "t2")


@functools.lru_cache(maxsize=4)
def _game(track: int) -> TurnGame:
    game = lane_change_game(track)
    game.solve()
    return game


class LaneChangeGrounding:
    """Discrete cells and lanes ↔ positions and lanes on ``two_lane``."""

    def __init__(self, lanes: dict[int, str], track: int = TRACK):
        self.lanes = lanes  # game lane → SUMO lane id
        self.track = track

    def cell_of(self, position: float) -> int:
        """The cell of a front bumper (clamped to the arena's -1 … track + 1)."""
        return min(max(math.floor((position - ORIGIN) / CELL), -1), self.track + 1)

    def lane_of(self, lane_id: str) -> int:
        for y, name in self.lanes.items():
            if name == lane_id:
                return y
        raise SimulationError(f"a car left the lanes of the lane change: it is on {lane_id}")

    @staticmethod
    def position(cell: int, offset: float) -> float:
        return ORIGIN + cell * CELL + offset


def _next_position(position: float, speed: float, moves: bool) -> float:
    """A car's front bumper at the next step when it moves on (ramp to CRUISE) or stays."""
    return position + ((speed + CRUISE) / 2 if moves else speed / 2) * ROUND


def run_lane_change(
    net_dir: Path,
    sut: SystemUnderTest,
    seed: int,
    writer: Any,
    visibility: str = "high",
    strategy: str = "mcts",
    track: int = TRACK,
    rollouts: int = ROLLOUTS,
) -> tuple[list[dict], int]:
    """One run: the discrete trace (the labels logged at every step) and the track it ran on."""
    if strategy != "mcts":
        raise SimulationError(f"the lane change has no {strategy!r} strategy in SUMO (use mcts)")
    meta = load_meta(net_dir)
    net_file = net_dir / f"{net_dir.name}.net.xml"
    car = meta["car"]
    right, left = car["lanes"]  # road_0, road_1
    grounding = LaneChangeGrounding({TOP: left, TARGET: right}, track)
    lane_index = {TOP: 1, TARGET: 0}
    game = _game(track)
    mcts = MCTSStrategy(
        game, random_system, merge_cell, rollouts=rollouts, seed=seed, winning_filter=game
    )
    default = sut.name == "sumo-default"
    substeps = int(round(ROUND / SIM_STEP))
    trace: list[dict] = []
    execution: list[tuple] = []  # the game's rounds (s_k, t_k)
    extra = ("--collision.mingap-factor", "0", "--lanechange.duration", "0")
    with SumoSession(net_file, SIM_STEP, seed, extra=extra) as sim:
        ts = sim.ts
        common = dict(decel=4.5, emergency_decel=9.0, length=CAR_LENGTH, min_gap=MIN_GAP, sigma=0.0)
        # sumo-default: SUMO's driver, at the merge zone's speed (one cell per step)
        sim.vehicle_type(
            "sut",
            accel=3.5,
            max_speed=CRUISE if default else 13.89,
            speed_factor=1.0,
            speed_deviation=0.0,
            **common,
        )
        sim.vehicle_type(
            "tester",
            accel=3.5,
            max_speed=CRUISE,
            speed_factor=1.0,
            speed_deviation=0.0,
            **common,
        )
        start = grounding.position(-1, RUN_AT)
        sim.add_vehicle("ego", car["route"], "sut", start, CRUISE, depart_lane=str(lane_index[TOP]))
        for i, name in enumerate(TESTERS):
            sim.add_vehicle(
                name,
                car["route"],
                "tester",
                grounding.position(i, STOP_AT),
                0.0,
                depart_lane=str(lane_index[TARGET]),
            )
        sim.step()
        for vid in ("ego", *TESTERS):
            if vid not in sim.vehicles():
                raise SimulationError(f"SUMO did not insert {vid}")
        for name in TESTERS:  # driven by avtest: no lane changes, no speed checks
            ts.vehicle.setLaneChangeMode(name, 0)
            sim.command_speed(name, 0.0)
        if default:
            ts.vehicle.changeLane("ego", lane_index[TARGET], 3600.0)  # SUMO merges when it can
        else:
            ts.vehicle.setLaneChangeMode("ego", 0)  # the planner decides; no SUMO lane changes
        writer.meta(
            {
                "case": "lane_change",
                "network": net_dir.name,
                "seed": seed,
                "sut": sut.name,
                "grounding": {
                    "cell": CELL,
                    "round": ROUND,
                    "dt": ROUND,
                    "sim_step": SIM_STEP,
                    "cruise": CRUISE,
                    "origin": ORIGIN,
                    "run_at": RUN_AT,
                    "stop_at": STOP_AT,
                    "track": track,
                    "lanes": {"top": left, "target": right},
                    "car_length": CAR_LENGTH,
                },
                "strategy": {
                    "name": "mcts",
                    "summary": (
                        "winning-set + Monte Carlo tester strategy of Sec. 3.6 "
                        "(avtest strategy lane_change): UCB1 over the moves that keep the "
                        "lane-change game in the testers' exact winning set, rollouts against "
                        "the random system model, difficulty = merge cell (Def. 3.18)"
                    ),
                    "provenance": "avtest.scenarios.lane_change.lane_change_game + "
                    "avtest.synthesis.mcts.MCTSStrategy",
                    "rollouts": rollouts,
                    "seed": seed,
                    "filter": "exact",
                    "states": int(game.graph().n_states),
                    "winning_states": int(game.winning_region().sum()),
                },
                "backend": sim.backend,
            }
        )
        commanded = game.initial[1]  # the testers' cells at the next step
        done_at: int | None = None
        previous: tuple[int, int] | None = None
        blame = "none"
        stuck, previous_stuck = 0, None
        for k in range(MAX_STEPS):
            if not all(v in sim.vehicles() for v in ("ego", *TESTERS)):
                break
            ego = sim.vehicle_state("ego")
            states = {n: sim.vehicle_state(n) for n in TESTERS}
            s = (grounding.cell_of(ego["lane_pos"]), grounding.lane_of(ego["lane"]))
            t = tuple(grounding.cell_of(states[n]["lane_pos"]) for n in TESTERS)
            if any(grounding.lane_of(states[n]["lane"]) != TARGET for n in TESTERS):
                raise SimulationError(f"step {k}: a tester left the target lane")
            if k > 0 and t != commanded:
                raise SimulationError(
                    f"step {k}: the testers are in cells {t}, the strategy commanded {commanded}"
                )
            # the strategy's turn: the system has moved to s
            mode = "mcts"
            if k == 0:
                if (s, t) != game.initial:
                    raise SimulationError(f"the run starts in {(s, t)}, not in {game.initial}")
                mode, nxt = "initial", game.initial[1]
            elif done_at is not None:
                mode, nxt = "done", t
            else:
                nxt = None
                s_prev, t_prev = execution[-1]
                if s in game.system_moves(s_prev, t_prev):
                    try:
                        nxt = mcts.decide(s, t, execution)
                    except (AvtestError, KeyError):
                        nxt = None
                if nxt is None:
                    mode, nxt = "fallback", _keep_pace(game, s, t)
            execution.append((s, nxt))
            goal = bool(game.goal(s, nxt))
            if goal and done_at is None:
                done_at = k
            commanded = nxt
            collision = s[1] == TARGET and s[0] in t
            moved = previous is not None and s != previous
            blame = "none" if not collision else "sys" if moved or blame == "sys" else "test"
            previous = s
            labels = {"x_sys": s[0], "y_sys": s[1], "x_t1": t[0], "x_t2": t[1], "blame": blame}
            # the system's turn, knowing the testers' next cells
            next_pos = tuple(
                _next_position(states[n]["lane_pos"], states[n]["speed"], c2 > c)
                for n, c, c2 in zip(TESTERS, t, nxt)
            )
            view = MergeView(s[0], s[1], track, CELL, CRUISE, CAR_LENGTH, tuple(nxt), next_pos)
            now = sim.time
            obs = Observation(
                k, now, ego["speed"], ego["lane_pos"], ego["lane_pos"], (), visibility, ROUND, view
            )
            act = sut.act(obs)
            stamp = round(now, 6)
            writer.step(
                {
                    "k": k,
                    "time": stamp,
                    "sut": {**ego, "position": ego["lane_pos"], "cell": s[0], "lane_y": s[1]},
                    "testers": {
                        n: {**states[n], "cell": t[i], "commanded": nxt[i]}
                        for i, n in enumerate(TESTERS)
                    },
                    "labels": labels,
                    "game": {
                        "system": list(s),
                        "testers": list(nxt),
                        "mode": mode,
                        "goal": goal,
                        "merge_cell": merge_cell(execution),
                    },
                    "obstacles": [],
                    "collisions": [list(c) for c in sim.collisions()],
                    "command": {"speed": act.speed, "emergency": act.emergency, "lane": act.lane},
                }
            )
            for name, io in sut.components().items():
                writer.component(name, {"k": k, "time": stamp, **io})
            trace.append(labels)
            if done_at is not None and k >= done_at + HOLD:
                break
            still = (s, t) == previous_stuck and ego["speed"] < 0.1
            stuck = stuck + 1 if still else 0
            previous_stuck = (s, t)
            if s[0] > track or stuck >= HOLD:
                break  # past the merge zone, or nothing moves any more
            for i, n in enumerate(TESTERS):
                sim.command_speed(n, CRUISE if nxt[i] > t[i] else 0.0, ROUND)
            if act.speed is not None:
                sim.command_speed("ego", max(act.speed, 0.0), ROUND)
            merge = act.lane is not None and act.lane != s[1]
            sim.step(substeps - 1 if merge else substeps)
            if merge:  # the diagonal move: change lanes at the end of the step
                ts.vehicle.changeLane("ego", lane_index[act.lane], ROUND)
                sim.step()
    return trace, track


def _keep_pace(game: TurnGame, s: tuple[int, int], t: tuple[int, int]) -> tuple[int, int]:
    """The testers' move once the system left the game: both forward if they can, never into
    the system's cell, else stay."""
    options = list(game.tester_moves(s, t))
    return options[-1] if options else t
