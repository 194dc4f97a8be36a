"""Example 3.3 in SUMO: the system under test merges from the left lane of ``two_lane`` between
two tester cars driven by the winning-set + Monte Carlo strategy of Sec. 3.6
(:func:`avtest.scenarios.lane_change.tester_strategy`).

Grounding (:class:`LaneCells`: the cells of :func:`avtest.scenarios.lane_change.lane_change_game`,
track TRACK unless the ``track`` option says otherwise):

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
prediction of the testers, exact here: the :class:`~avtest.sim.views.MergeView`), and both move
during the step. So the testers are at t_{k-1} at step k (their commanded cells of the step
before), and the game's round k is (s_k, t_k). The testers' speeds are set by avtest (speed
mode 0, no lane changes); the system changes lanes at the end of the step it merges in. After the
objective (the system between the testers) the testers stop in their cells and the run ends HOLD
steps later.

When the system leaves the game's moves (a fault), the strategy cannot answer from its winning
set; the testers then fall back to keeping pace without entering the system's cell, and the
verdict judges what the system did.

Options: ``track`` (the merge zone's last cell, TRACK) and ``rollouts`` (the strategy's rollouts
per decision, ROLLOUTS). :meth:`LaneChangeGrounding.model` is the track, which the case's
``trace_arena`` judges the trace with.
"""

from __future__ import annotations

import functools
import math

from avtest.errors import AvtestError, SimulationError
from avtest.scenarios.lane_change import lane_change_game, merge_cell, strategy_summary
from avtest.sim.engine import RunSetup, Step
from avtest.sim.groundings import register
from avtest.sim.sumo.common import SIM_STEP, SumoGrounding, load_meta
from avtest.sim.sumo.session import SumoSession
from avtest.sim.sut import Command, Observation
from avtest.sim.views import MergeView
from avtest.synthesis.game import TurnGame

__all__ = ["LaneChangeGrounding", "LaneCells", "CELL", "ROUND", "SIM_STEP", "TRACK"]

TRACK = 10  # the merge zone's last cell (the default of ``avtest strategy lane_change``)
CELL = 14.0  # metres per cell
ROUND = 2.0  # seconds per discrete step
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
LANE_INDEX = {TOP: 1, TARGET: 0}  # the game's lane → SUMO's lane index on ``two_lane``
TESTERS = ("t1", "t2")
# no collision at a gap below minGap; lane changes take no time (the diagonal move)
EXTRA = ("--collision.mingap-factor", "0", "--lanechange.duration", "0")

Cell = tuple[int, int]  # the system's (x, lane) or the testers' (x_t1, x_t2)


@functools.lru_cache(maxsize=4)
def _game(track: int) -> TurnGame:
    game = lane_change_game(track)
    game.solve()
    return game


class LaneCells:
    """Discrete cells and lanes ↔ positions and lanes on ``two_lane``."""

    def __init__(self, lanes: dict[int, str], track: int = TRACK):
        self.lanes = lanes  # game lane → SUMO lane id
        self.track = track

    def cell_of(self, position: float) -> int:
        """The cell of a front bumper (clamped to the arena's -1 … track + 1)."""
        return min(max(math.floor((position - ORIGIN) / CELL), -1), self.track + 1)

    def lane_of(self, lane_id: str) -> int:
        """The game's lane of a SUMO lane (SimulationError for any other lane)."""
        for y, name in self.lanes.items():
            if name == lane_id:
                return y
        raise SimulationError(f"a car left the lanes of the lane change: it is on {lane_id}")

    @staticmethod
    def position(cell: int, offset: float) -> float:
        """Metres along the road ``offset`` into a cell."""
        return ORIGIN + cell * CELL + offset


@register
class LaneChangeGrounding(SumoGrounding):
    """The two-lane merge: the SUT's car in the top lane, two tester cars in the target lane."""

    case = "lane_change"
    network = "two_lane"
    dt = ROUND
    max_steps = MAX_STEPS
    extra = EXTRA

    def __init__(self, setup: RunSetup):
        super().__init__(setup)
        # checked against the case's parameters (SpecError naming the range)
        self.track = self.library_case.parameter("track", self.options.get("track", TRACK))
        rollouts = self.options.get("rollouts", ROLLOUTS)
        self.rollouts = self.library_case.parameter("rollouts", rollouts)

    def start(self, sim: SumoSession) -> dict:
        car = load_meta(self.setup.network)["car"]
        right, left = car["lanes"]  # road_0, road_1
        self.cells = LaneCells({TOP: left, TARGET: right}, self.track)
        self.game = _game(self.track)
        factory = self.library_case.strategy(self.strategy_name)
        self.strategy = factory(self.game, self.setup.seed, self.rollouts)
        self._place_cars(sim, car["route"])
        self.commanded = self.game.initial[1]  # the testers' cells at the next step
        self.execution: list[tuple[Cell, Cell]] = []  # the game's rounds (s_k, t_k)
        self.done_at: int | None = None  # the step the objective was observed
        self.previous: Cell | None = None  # the system's cells at the step before
        self.blame = "none"
        self.stuck, self.previous_stuck = 0, None
        grounding = {
            "cell": CELL,
            "round": ROUND,
            "dt": ROUND,
            "sim_step": SIM_STEP,
            "cruise": CRUISE,
            "origin": ORIGIN,
            "run_at": RUN_AT,
            "stop_at": STOP_AT,
            "track": self.track,
            "lanes": {"top": left, "target": right},
            "car_length": CAR_LENGTH,
        }
        summary = strategy_summary(self.game, self.rollouts, self.setup.seed, self.track)
        return {"grounding": grounding, "strategy": summary}

    def _place_cars(self, sim: SumoSession, route: list[str]) -> None:
        """The SUT's car cruising into cell -1 of the top lane, the testers standing in cells 0
        and 1 of the target lane; SUMO's lane changes off for all but SUMO's own driver."""
        exact = {
            "accel": 3.5,
            "decel": 4.5,
            "emergency_decel": 9.0,
            "length": CAR_LENGTH,
            "min_gap": MIN_GAP,
            "sigma": 0.0,
            "speed_factor": 1.0,
            "speed_deviation": 0.0,
        }
        # sumo-default: SUMO's driver, at the merge zone's speed (one cell per step)
        sim.vehicle_type("sut", max_speed=CRUISE if self.own_driver else 13.89, **exact)
        sim.vehicle_type("tester", max_speed=CRUISE, **exact)
        start = LaneCells.position(-1, RUN_AT)
        sim.add_vehicle("ego", route, "sut", start, CRUISE, depart_lane=str(LANE_INDEX[TOP]))
        for i, name in enumerate(TESTERS):
            at = LaneCells.position(i, STOP_AT)
            sim.add_vehicle(name, route, "tester", at, 0.0, depart_lane=str(LANE_INDEX[TARGET]))
        sim.step()
        for vid in ("ego", *TESTERS):
            if vid not in sim.vehicles():
                raise SimulationError(f"SUMO did not insert {vid}")
        for name in TESTERS:  # driven by avtest: no lane changes, no speed checks
            sim.ts.vehicle.setLaneChangeMode(name, 0)
            sim.command_speed(name, 0.0)
        if self.own_driver:
            sim.ts.vehicle.changeLane("ego", LANE_INDEX[TARGET], 3600.0)  # it merges when it can
        else:
            sim.ts.vehicle.setLaneChangeMode("ego", 0)  # the planner decides; no SUMO changes

    def model(self) -> int:
        return self.track

    def observe(self, sim: SumoSession, k: int) -> Step | None:
        if not all(v in sim.vehicles() for v in ("ego", *TESTERS)):
            return None
        ego = sim.vehicle_state("ego")
        states = {n: sim.vehicle_state(n) for n in TESTERS}
        s, t = self._cells(k, ego, states)
        mode, nxt = self._testers_turn(k, s, t)  # the strategy's turn: the system has moved
        self.execution.append((s, nxt))
        goal = bool(self.game.goal(s, nxt))
        if goal and self.done_at is None:
            self.done_at = k
        self.commanded = nxt
        labels = {
            "x_sys": s[0],
            "y_sys": s[1],
            "x_t1": t[0],
            "x_t2": t[1],
            "blame": self._blame(s, t),
        }
        # the system's turn, knowing the testers' next cells
        next_pos = tuple(
            _next_position(states[n]["lane_pos"], states[n]["speed"], c2 > c)
            for n, c, c2 in zip(TESTERS, t, nxt)
        )
        view = MergeView(s[0], s[1], self.track, CELL, CRUISE, CAR_LENGTH, tuple(nxt), next_pos)
        v = self.setup.visibility
        obs = Observation(k, sim.time, ego["speed"], ego["lane_pos"], ROUND, v, view)
        record = {
            "sut": {**ego, "position": ego["lane_pos"], "cell": s[0], "lane_y": s[1]},
            "testers": {
                n: {**states[n], "cell": t[i], "commanded": nxt[i]} for i, n in enumerate(TESTERS)
            },
            "game": {
                "system": list(s),
                "testers": list(nxt),
                "mode": mode,
                "goal": goal,
                "merge_cell": merge_cell(self.execution),
            },
            "obstacles": [],
            "collisions": [list(c) for c in sim.collisions()],
        }
        state = {"k": k, "s": s, "t": t, "next": nxt, "speed": ego["speed"]}
        return Step(labels, obs, record, sim.time, state)

    def _cells(self, k: int, ego: dict, states: dict[str, dict]) -> tuple[Cell, Cell]:
        """The system's and the testers' cells (SimulationError when a tester is not where the
        strategy commanded it)."""
        s = (self.cells.cell_of(ego["lane_pos"]), self.cells.lane_of(ego["lane"]))
        t = tuple(self.cells.cell_of(states[n]["lane_pos"]) for n in TESTERS)
        if any(self.cells.lane_of(states[n]["lane"]) != TARGET for n in TESTERS):
            raise SimulationError(f"step {k}: a tester left the target lane")
        if k > 0 and t != self.commanded:
            raise SimulationError(
                f"step {k}: the testers are in cells {t}, the strategy commanded {self.commanded}"
            )
        if k == 0 and (s, t) != self.game.initial:
            raise SimulationError(f"the run starts in {(s, t)}, not in {self.game.initial}")
        return s, t

    def _testers_turn(self, k: int, s: Cell, t: Cell) -> tuple[str, Cell]:
        """How the testers decide (``initial``, ``done``, ``mcts`` or ``fallback``) and their
        cells at the next step."""
        if k == 0:
            return "initial", self.game.initial[1]
        if self.done_at is not None:
            return "done", t
        s_prev, t_prev = self.execution[-1]
        if s in self.game.system_moves(s_prev, t_prev):
            try:
                nxt = self.strategy.decide(s, t, self.execution)
            except (AvtestError, KeyError):
                nxt = None
            if nxt is not None:
                return "mcts", nxt
        return "fallback", _keep_pace(self.game, s, t)

    def _blame(self, s: Cell, t: Cell) -> str:
        """Who entered the other's cell when the system shares one with a tester: the system
        (it moved, or it was to blame the step before) or a tester."""
        collision = s[1] == TARGET and s[0] in t
        moved = self.previous is not None and s != self.previous
        self.blame = "none" if not collision else "sys" if moved or self.blame == "sys" else "test"
        self.previous = s
        return self.blame

    def finished(self, step: Step) -> bool:
        """HOLD steps after the objective, past the merge zone, or nothing moves any more."""
        st = step.state
        if self.done_at is not None and st["k"] >= self.done_at + HOLD:
            return True
        still = (st["s"], st["t"]) == self.previous_stuck and st["speed"] < 0.1
        self.stuck = self.stuck + 1 if still else 0
        self.previous_stuck = (st["s"], st["t"])
        return st["s"][0] > self.track or self.stuck >= HOLD

    def apply(self, sim: SumoSession, step: Step, command: Command | None) -> None:
        st = step.state
        for i, n in enumerate(TESTERS):
            sim.command_speed(n, CRUISE if st["next"][i] > st["t"][i] else 0.0, ROUND)
        if command is not None and command.speed is not None:
            sim.command_speed("ego", max(command.speed, 0.0), ROUND)
        lane = None if command is None else command.lane
        merge = lane is not None and lane != st["s"][1]
        sim.step(self.substeps - 1 if merge else self.substeps)
        if merge:  # the diagonal move: change lanes at the end of the step
            sim.ts.vehicle.changeLane("ego", LANE_INDEX[lane], ROUND)
            sim.step()


def _next_position(position: float, speed: float, moves: bool) -> float:
    """A car's front bumper at the next step when it moves on (ramp to CRUISE) or stays."""
    return position + ((speed + CRUISE) / 2 if moves else speed / 2) * ROUND


def _keep_pace(game: TurnGame, s: Cell, t: Cell) -> Cell:
    """The testers' move once the system left the game: both forward if they can, never into
    the system's cell, else stay."""
    options = list(game.tester_moves(s, t))
    return options[-1] if options else t
