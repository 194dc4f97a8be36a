"""Example 3.3 in SUMO: the system under test merges from the left of two lanes between
two tester cars driven by the winning-set + Monte Carlo strategy of Sec. 3.6
(:func:`avtest.scenarios.lane_change.tester_strategy`).

The strategy plays on cells (:class:`LaneCells`: the cells of
:func:`avtest.scenarios.lane_change.lane_change_game`, track TRACK unless the ``track`` option
says otherwise):

* places (:func:`stretch_places`): two neighbouring car lanes of one edge of any network
  (shipped: ``two_lane``, place ``road:0-1``);
* lanes: the game's top lane (y = 1, where the system starts) is the place's left lane
  (``road_1``), the target lane (y = 2) its right lane (``road_0``), where the testers drive;
* cells: cell c covers [ORIGIN + c·cell, ORIGIN + (c+1)·cell) of the road (front bumpers); the
  system starts in cell -1, the testers in cells 0 and 1, the merge zone ends with cell TRACK;
* time: one discrete step = ROUND seconds = ROUND / SIM_STEP SUMO steps; one cell per step is
  the merge zone's speed ``cruise`` (a cell is ``cruise``·ROUND metres).

The verdict does not read the cells: the labels are the cars' geometry each step
(docs/propositions.md, :func:`avtest.scenarios.lane_change.geometric_arena`): the tester
directly behind and ahead of the system on its lane from the bumpers, collisions from
overlapping footprints and SUMO's own collision report, a merge that leaves less than MIN_GAP,
the system's speed against the zone's, the testers' speed and acceleration against their
declared limits (logged every step).

The scenario (sampled per seed, :meth:`avtest.scenarios.case.Case.sample`): ``cruise``, the
system's offset into its start cell ``sut_offset``, and where the testers cruise in their cells:
tester 1 ``t1_lag`` behind the system's offset (alongside it, just behind: it closes the gap
behind itself while it blocks the merge), tester 2 ``t2_lead`` ahead of it. A tester that moves
forward cruises at ``cruise`` (one cell a step, its front at its offset in each cell); one that
stays brakes linearly to a stop over the step (``cruise`` metres) and starts again by
accelerating linearly back to ``cruise``: every speed change is cruise / ROUND at most, within
the testers' declared limits (TESTER_ACCEL, TESTER_DECEL).

Turns (Def. 3.15, the system first): at discrete step k the strategy observes the system's cell
and lane in SUMO (s_k: the system has moved) and commands the testers' cells t_k for step k + 1
(``MCTSStrategy.decide(s_k, t_{k-1})``); the system then decides its move knowing t_k (its
prediction of the testers, exact here: the :class:`~avtest.sim.views.MergeView`), and both move
during the step. So the testers are at t_{k-1} at step k (their commanded cells of the step
before), and the game's round k is (s_k, t_k). The testers' speeds are set by avtest (speed
mode 0, no lane changes). A planner's lane change happens at the end of the step it merges in;
SUMO's own driver (``sumo-default``) is asked to merge once its front is in the merge zone
(cell 0 on: before it, a solid line) and merges by its own gap rules, sideways. After the
objective the testers stop in their cells and the run ends HOLD steps later.

When the system leaves the game's moves, the strategy cannot answer from its winning set; the
testers then fall back to keeping pace without entering the system's cell, and the verdict
judges what the system did.

Options: ``track`` (the merge zone's last cell, TRACK) and ``rollouts`` (the strategy's rollouts
per decision, ROLLOUTS). :meth:`LaneChangeGrounding.model` is the track, as a
:class:`~avtest.scenarios.lane_change.GeometricTrack`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from avtest.errors import AvtestError, SimulationError
from avtest.scenarios.case import run_objective
from avtest.scenarios.lane_change import (
    GeometricTrack,
    merge_cell,
    objective_game,
    strategy_summary,
)
from avtest.sim.engine import RunSetup, Step
from avtest.sim.groundings import register
from avtest.sim.sumo.common import SIM_STEP, SumoGrounding
from avtest.sim.sumo.places import Place, RoadNetwork
from avtest.sim.sumo.session import SumoSession
from avtest.sim.sut import Command, Observation
from avtest.sim.views import MergeView
from avtest.synthesis.game import TurnGame

__all__ = [
    "LaneChangeGrounding",
    "LaneCells",
    "MergeGeometry",
    "Neighbours",
    "neighbours",
    "ROUND",
    "SIM_STEP",
    "TRACK",
]

TRACK = 10  # the merge zone's last cell (the default of ``avtest strategy lane_change``)
ROUND = 2.0  # seconds per discrete step
ORIGIN = 30.0  # metres along the road where cell 0 (the merge zone) begins
CAR_LENGTH = 5.0
MIN_GAP = 0.5  # SUMO's minGap of every car: a merge that leaves less cuts in
TESTER_ACCEL = 4.0  # m/s², the testers' declared limits (their speed: the zone's cruise)
TESTER_DECEL = 4.5
SUT_ACCEL, SUT_DECEL = 3.5, 4.5  # the system's car
TOLERANCE = 0.05  # m/s and m/s²: SUMO's rounding of a commanded speed
ROLLOUTS = 200  # the strategy's rollouts per decision (as ``avtest strategy``)
HOLD = 2  # steps run after the objective is observed
MAX_STEPS = 40
TOP, TARGET = 1, 2  # the game's lanes
TESTERS = ("t1", "t2")
SUMO_LANE_CHANGES = 1621  # SUMO's default lane-change mode: safe changes, speed adapted
# no collision at a gap below minGap; lane changes take no time (the diagonal move)
EXTRA = ("--collision.mingap-factor", "0", "--lanechange.duration", "0")

Cell = tuple[int, int]  # the system's (x, lane) or the testers' (x_t1, x_t2)


@dataclass(frozen=True)
class MergeGeometry:
    """A run's scenario in metres: the zone's speed, where the system starts in its cell and
    where each tester's front is in its cell while it cruises (``run_at``)."""

    cruise: float
    sut_at: float
    run_at: dict[str, float]

    @classmethod
    def from_scenario(cls, scenario: dict) -> MergeGeometry:
        """From the case's sampled parameters (``cruise``, ``sut_offset``, ``t1_lag``,
        ``t2_lead``)."""
        at = scenario["sut_offset"]
        run_at = {"t1": at - scenario["t1_lag"], "t2": at + scenario["t2_lead"]}
        return cls(float(scenario["cruise"]), float(at), run_at)

    @property
    def cell(self) -> float:
        """Metres per cell: one step at the zone's speed."""
        return self.cruise * ROUND

    def stop_at(self, tester: str) -> float:
        """Where in its cell a tester that stays has stopped (braking linearly over a step)."""
        return self.run_at[tester] + self.cruise * ROUND / 2


class LaneCells:
    """Discrete cells and lanes ↔ positions and lanes on the place's edge."""

    def __init__(self, lanes: dict[int, str], track: int = TRACK, cell: float = 14.0):
        self.lanes = lanes  # game lane → SUMO lane id
        self.track = track
        self.cell = cell

    def cell_of(self, position: float) -> int:
        """The cell of a front bumper (clamped to the arena's -1 … track + 1)."""
        return min(max(math.floor((position - ORIGIN) / self.cell), -1), self.track + 1)

    def lane_of(self, lane_id: str) -> int:
        """The game's lane of a SUMO lane (SimulationError for any other lane)."""
        for y, name in self.lanes.items():
            if name == lane_id:
                return y
        raise SimulationError(f"a car left the lanes of the lane change: it is on {lane_id}")

    def position(self, cell: int, offset: float) -> float:
        """Metres along the road ``offset`` into a cell."""
        return ORIGIN + cell * self.cell + offset


@dataclass(frozen=True)
class Neighbours:
    """The testers around the system on its own lane, from the bumpers: the one directly behind
    (``follower``) and ahead (``leader``), the bumper gaps to them, those whose footprint
    overlaps the system's."""

    follower: str
    leader: str
    gap_behind: float | None
    gap_ahead: float | None
    overlap: tuple[str, ...]


def neighbours(ego: dict, testers: dict[str, dict], length: float = CAR_LENGTH) -> Neighbours:
    """Who is directly behind and ahead of the system on its lane (``lane``, ``lane_pos``: the
    front bumper of SUMO's state; every car ``length`` metres)."""
    front, rear = ego["lane_pos"], ego["lane_pos"] - length
    behind, ahead, overlap = {}, {}, []
    for name, t in testers.items():
        if t["lane"] != ego["lane"]:
            continue
        t_front, t_rear = t["lane_pos"], t["lane_pos"] - length
        if t_front <= rear:
            behind[name] = rear - t_front
        elif t_rear >= front:
            ahead[name] = t_rear - front
        else:
            overlap.append(name)
    follower = min(behind, key=behind.get) if behind else "none"
    leader = min(ahead, key=ahead.get) if ahead else "none"
    return Neighbours(
        follower,
        leader,
        behind.get(follower),
        ahead.get(leader),
        tuple(overlap),
    )


class StepMotion:
    """What happened during one discrete step, SUMO step by SUMO step: every car's highest
    speed and its acceleration range, and SUMO's collisions of the system's car."""

    def __init__(self, sim: SumoSession, names: tuple[str, ...]):
        self.names = names
        self.last = {n: float(sim.ts.vehicle.getSpeed(n)) for n in names}
        self.max_speed = dict(self.last)
        self.accel = {n: (0.0, 0.0) for n in names}
        self.collisions: list[tuple[str, str]] = []

    def sample(self, sim: SumoSession) -> None:
        """Read the SUMO step just simulated (a car that left the road is not read)."""
        present = set(sim.vehicles())
        for n in self.names:
            if n not in present:
                continue
            v = float(sim.ts.vehicle.getSpeed(n))
            a = (v - self.last[n]) / SIM_STEP
            lo, hi = self.accel[n]
            self.accel[n] = (min(lo, a), max(hi, a))
            self.max_speed[n] = max(self.max_speed[n], v)
            self.last[n] = v
        for pair in sim.collisions():
            if pair not in self.collisions and set(pair) & set(self.names):
                self.collisions.append(pair)


@register
class LaneChangeGrounding(SumoGrounding):
    """The two-lane merge: the SUT's car in the top lane, two tester cars in the target lane."""

    case = "lane_change"
    network = "two_lane"
    home_place = "road:0-1"
    looks_for = "an edge with two car lanes"
    dt = ROUND
    max_steps = MAX_STEPS
    extra = EXTRA
    collision_label = False  # blame (SUMO's reports, footprints, who caused it) judges collisions

    def __init__(self, setup: RunSetup):
        super().__init__(setup)
        # checked against the case's parameters (SpecError naming the range)
        self.track = self.library_case.parameter("track", self.options.get("track", TRACK))
        rollouts = self.options.get("rollouts", ROLLOUTS)
        self.rollouts = self.library_case.parameter("rollouts", rollouts)
        self.geo = MergeGeometry.from_scenario(self.scenario)

    @classmethod
    def places(cls, network: RoadNetwork) -> list[Place]:
        """Every pair of neighbouring car lanes of an edge (:func:`stretch_places`)."""
        return stretch_places(network)

    def start(self, sim: SumoSession) -> dict:
        ids = self.place.ids
        right, left = ids["lanes"]  # the target lane, the system's
        needed = ORIGIN + (self.track + 1) * self.geo.cell
        if needed > ids["length"] + 1e-9:
            raise SimulationError(
                f"lane change at place {self.place.id}: a merge zone of track {self.track} at "
                f"{self.geo.cruise} m/s needs {round(needed, 1)} m of road, the edge has "
                f"{ids['length']} m"
            )
        self.lane_index = {TOP: ids["lane_indexes"][1], TARGET: ids["lane_indexes"][0]}
        self.cells = LaneCells({TOP: left, TARGET: right}, self.track, self.geo.cell)
        structure = self.setup.structure
        self.game = objective_game(self.track, run_objective(structure))
        factory = self.library_case.strategy(self.strategy_name)
        self.strategy = factory(self.game, self.setup.seed, self.rollouts)
        self._place_cars(sim, ids["route"])
        self.motion = StepMotion(sim, ("ego", *TESTERS))
        self.commanded = self.game.initial[1]  # the testers' cells at the next step
        self.execution: list[tuple[Cell, Cell]] = []  # the game's rounds (s_k, t_k)
        self.done_at: int | None = None  # the step the objective was observed
        self.previous_lane = TOP  # the system's lane at the step before
        self.blame = "none"
        self.stuck, self.previous_stuck = 0, None
        summary = strategy_summary(self.game, self.rollouts, self.setup.seed, self.track)
        return {"grounding": self._grounding_meta(left, right), "strategy": summary}

    def _grounding_meta(self, left: str, right: str) -> dict:
        g = self.geo
        return {
            "cell": g.cell,
            "round": ROUND,
            "dt": ROUND,
            "sim_step": SIM_STEP,
            "cruise": g.cruise,
            "origin": ORIGIN,
            "sut_at": g.sut_at,
            "run_at": dict(g.run_at),
            "stop_at": {n: g.stop_at(n) for n in TESTERS},
            "track": self.track,
            "lanes": {"top": left, "target": right},
            "car_length": CAR_LENGTH,
            "min_gap": MIN_GAP,
            "tolerance": TOLERANCE,
            "tester_limits": {
                name: {"max_speed": g.cruise, "max_accel": TESTER_ACCEL, "max_decel": TESTER_DECEL}
                for name in ("t1", "t2")
            },
        }

    def _place_cars(self, sim: SumoSession, route: list[str]) -> None:
        """The SUT's car cruising in cell -1 of the top lane, the testers standing in cells 0
        and 1 of the target lane; lane changes off (SUMO's own driver: until the merge zone)."""
        exact = {
            "length": CAR_LENGTH,
            "min_gap": MIN_GAP,
            "sigma": 0.0,
            "speed_factor": 1.0,
            "speed_deviation": 0.0,
            "emergency_decel": 9.0,
        }
        g = self.geo
        # sumo-default: SUMO's driver, at the merge zone's speed (one cell per step)
        top_speed = g.cruise if self.own_driver else 13.89
        sim.vehicle_type("sut", max_speed=top_speed, accel=SUT_ACCEL, decel=SUT_DECEL, **exact)
        sim.vehicle_type(
            "tester", max_speed=g.cruise, accel=TESTER_ACCEL, decel=TESTER_DECEL, **exact
        )
        start = self.cells.position(-1, g.sut_at)
        sim.add_vehicle("ego", route, "sut", start, g.cruise, depart_lane=str(self.lane_index[TOP]))
        for i, name in enumerate(TESTERS):
            at = self.cells.position(i, g.stop_at(name))
            sim.add_vehicle(
                name, route, "tester", at, 0.0, depart_lane=str(self.lane_index[TARGET])
            )
        sim.step()
        for vid in ("ego", *TESTERS):
            if not sim.has_vehicle(vid):
                raise SimulationError(f"SUMO did not insert {vid}")
        for name in TESTERS:  # driven by avtest: no lane changes, no speed checks
            sim.ts.vehicle.setLaneChangeMode(name, 0)
            sim.command_speed(name, 0.0)
        sim.ts.vehicle.setLaneChangeMode("ego", 0)  # the planner decides; SUMO: the solid line
        self.asked_to_merge = not self.own_driver

    def model(self) -> GeometricTrack:
        return GeometricTrack(self.track)

    def observe(self, sim: SumoSession, k: int) -> Step | None:
        if not all(sim.has_vehicle(v) for v in ("ego", *TESTERS)):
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
        near = neighbours(ego, states)
        labels = {"x_sys": s[0], "y_sys": s[1], "x_t1": t[0], "x_t2": t[1]}
        labels.update(self._geometric_labels(s, ego, near, states))
        obs = self._observation(sim, k, ego, s, states, t, nxt)
        record = {
            "sut": self._sut_record(ego, s),
            "testers": {
                n: self._tester_record(n, states[n], t[i], nxt[i]) for i, n in enumerate(TESTERS)
            },
            "geometry": {
                "follower": near.follower,
                "leader": near.leader,
                "gap_behind": _round(near.gap_behind),
                "gap_ahead": _round(near.gap_ahead),
                "overlap": list(near.overlap),
            },
            "game": {
                "system": list(s),
                "testers": list(nxt),
                "mode": mode,
                "goal": goal,
                "merge_cell": merge_cell(self.execution),
            },
            "obstacles": [],
            "collisions": [list(c) for c in self.motion.collisions],
        }
        state = {"k": k, "s": s, "t": t, "next": nxt, "speed": ego["speed"]}
        return Step(labels, obs, record, sim.time, state)

    @classmethod
    def difficulty(cls, meta: dict, steps: list[dict]) -> float | None:
        """The cell where the system merged (Def. 3.18, :func:`merge_cell`: later is harder)."""
        cell = steps[-1]["game"]["merge_cell"] if steps else None
        return None if cell is None else float(cell)

    @classmethod
    def robustness(cls, meta: dict, steps: list[dict]) -> dict | None:
        """How far the system stayed from cutting in or hitting a tester once on the target
        lane (dyn_sys's ``!(blame = sys)`` and safe_sys, on geometry): the least of the bumper
        gap its merge leaves minus MIN_GAP, and of every later bumper gap to a tester on its
        lane (negative: overlapping); None if it never merged."""
        values: list[tuple[float, int]] = []
        merged = False
        for s in steps:
            if s["sut"]["lane_y"] != TARGET:
                continue
            gap = _bumper_gap(s["sut"], s["testers"].values())
            if gap is not None:
                values.append((gap - (0.0 if merged else MIN_GAP), s["k"]))
            merged = True
        if not values:
            return None
        value, k = min(values)
        return {
            "value": round(value, 6),
            "guarantee": (
                f"the merge leaves at least {MIN_GAP} m to the testers and no tester is hit"
            ),
            "step": k,
        }

    def _observation(
        self, sim: SumoSession, k: int, ego: dict, s: Cell, states: dict, t: Cell, nxt: Cell
    ) -> Observation:
        """The system's turn, knowing the testers' next cells and front bumpers."""
        next_pos = tuple(
            _next_position(states[n]["lane_pos"], states[n]["speed"], c2 > c, self.geo.cruise)
            for n, c, c2 in zip(TESTERS, t, nxt)
        )
        g = self.geo
        view = MergeView(s[0], s[1], self.track, g.cell, g.cruise, CAR_LENGTH, tuple(nxt), next_pos)
        v = self.setup.visibility
        return Observation(k, sim.time, ego["speed"], ego["lane_pos"], ROUND, v, view)

    def _sut_record(self, ego: dict, s: Cell) -> dict:
        return {
            **ego,
            "position": ego["lane_pos"],
            "rear": ego["lane_pos"] - CAR_LENGTH,
            "cell": s[0],
            "lane_y": s[1],
            "max_speed": self.motion.max_speed["ego"],
        }

    def _tester_record(self, name: str, state: dict, cell: int, commanded: int) -> dict:
        """A tester's state, cells and its motion over the step (speed and acceleration)."""
        lo, hi = self.motion.accel[name]
        return {
            **state,
            "rear": state["lane_pos"] - CAR_LENGTH,
            "cell": cell,
            "commanded": commanded,
            "max_speed": self.motion.max_speed[name],
            "accel_min": round(lo, 6),
            "accel_max": round(hi, 6),
        }

    def _geometric_labels(
        self, s: Cell, ego: dict, near: Neighbours, states: dict[str, dict]
    ) -> dict:
        """The labels the verdict reads (docs/propositions.md): follower, leader, blame, fast,
        testers_ok."""
        merged_now = s[1] == TARGET and self.previous_lane == TOP
        self.previous_lane = s[1]
        return {
            "follower": near.follower,
            "leader": near.leader,
            "blame": self._blame(ego, near, merged_now, states),
            "fast": self.motion.max_speed["ego"] > self.geo.cruise + TOLERANCE,
            "testers_ok": self._testers_ok(states),
        }

    def _blame(self, ego: dict, near: Neighbours, merged_now: bool, states: dict[str, dict]) -> str:
        """Who caused a collision with a tester: overlapping footprints, SUMO's collision report
        of the step, or a merge that leaves less than MIN_GAP to the tester behind or ahead.
        The system when it merged into the tester (this step) or ran into it from behind (the
        tester is ahead), or was to blame the step before and still touches it; else a tester."""
        hit = set(near.overlap) | {n for c in self.motion.collisions for n in c if n != "ego"}
        if merged_now:
            for name, gap in ((near.follower, near.gap_behind), (near.leader, near.gap_ahead)):
                if gap is not None and gap < MIN_GAP:
                    hit.add(name)
        if not hit:
            self.blame = "none"
            return self.blame
        ahead = any(states[n]["lane_pos"] > ego["lane_pos"] for n in hit if n in states)
        self.blame = "sys" if merged_now or ahead or self.blame == "sys" else "test"
        return self.blame

    def _testers_ok(self, states: dict[str, dict]) -> bool:
        """Both testers on the target lane, tester 1 behind tester 2, each within its declared
        speed and acceleration limits over the step."""
        g, m = self.geo, self.motion
        ordered = states["t1"]["lane_pos"] <= states["t2"]["lane_pos"] - CAR_LENGTH
        target = all(self.cells.lane_of(states[n]["lane"]) == TARGET for n in TESTERS)
        within = all(
            m.max_speed[n] <= g.cruise + TOLERANCE
            and m.accel[n][1] <= TESTER_ACCEL + TOLERANCE
            and m.accel[n][0] >= -TESTER_DECEL - TOLERANCE
            for n in TESTERS
        )
        return bool(ordered and target and within)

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
        """The testers' speeds for their commanded cells, the planner's speed and lane change
        (at the end of the step), then the step SUMO step by SUMO step (its motion recorded)."""
        st = step.state
        for i, n in enumerate(TESTERS):
            moves = st["next"][i] > st["t"][i]
            sim.command_speed(n, self.geo.cruise if moves else 0.0, ROUND)
        if command is not None and command.speed is not None:
            sim.command_speed("ego", max(command.speed, 0.0), ROUND)
        lane = None if command is None else command.lane
        merge = lane is not None and lane != st["s"][1]
        self.motion = StepMotion(sim, ("ego", *TESTERS))
        for j in range(self.substeps):
            if merge and j == self.substeps - 1:  # the diagonal move: at the end of the step
                sim.ts.vehicle.changeLane("ego", self.lane_index[lane], ROUND)
            sim.step()
            self.motion.sample(sim)
            self._ask_to_merge(sim)

    def _ask_to_merge(self, sim: SumoSession) -> None:
        """SUMO's own driver: once its front is in the merge zone, its lane changes are SUMO's
        again and it is asked to be on the target lane (it merges when its gap rules allow)."""
        if self.asked_to_merge or not sim.has_vehicle("ego"):
            return
        if float(sim.ts.vehicle.getLanePosition("ego")) >= ORIGIN:
            sim.ts.vehicle.setLaneChangeMode("ego", SUMO_LANE_CHANGES)
            sim.ts.vehicle.changeLane("ego", self.lane_index[TARGET], 3600.0)
            self.asked_to_merge = True


def _bumper_gap(sut: dict, testers: Iterable[dict]) -> float | None:
    """The least bumper gap (m) between the system and a tester on its lane, negative by the
    overlap when their footprints overlap; None with no tester on its lane."""
    front, rear = sut["lane_pos"], sut["lane_pos"] - CAR_LENGTH
    gaps = []
    for t in testers:
        if t["lane"] != sut["lane"]:
            continue
        t_front, t_rear = t["lane_pos"], t["lane_pos"] - CAR_LENGTH
        if t_front <= rear:
            gaps.append(rear - t_front)
        elif t_rear >= front:
            gaps.append(t_rear - front)
        else:
            gaps.append(-min(front - t_rear, t_front - rear))
    return min(gaps) if gaps else None


def _round(x: float | None) -> float | None:
    return None if x is None else round(x, 3)


def _next_position(position: float, speed: float, moves: bool, cruise: float) -> float:
    """A car's front bumper at the next step when it moves on (ramp to cruise) or stays."""
    return position + ((speed + cruise) / 2 if moves else speed / 2) * ROUND


def _keep_pace(game: TurnGame, s: Cell, t: Cell) -> Cell:
    """The testers' move once the system left the game: both forward if they can, never into
    the system's cell, else stay."""
    options = list(game.tester_moves(s, t))
    return options[-1] if options else t


CRUISE_RANGE = (6.0, 7.5)  # the case's range of the merge zone's speed (m/s)


def stretch_places(network: RoadNetwork) -> list[Place]:
    """The lane change's places: two neighbouring lanes for cars on one edge (the system starts
    in the left one, the testers drive in the right one), as long as a merge zone of the
    default track TRACK at the zone's speed needs (ORIGIN + (TRACK + 1) cells of 2 s of it); a
    shorter edge narrows the speeds, or is listed with why it is too short."""
    found = []
    for edge in network.edges():
        lanes = network.vehicle_lanes(edge)
        length = round(edge.getLength(), 3)
        for right, left in zip(lanes, lanes[1:]):
            ident = f"{edge.getID()}:{right.getIndex()}-{left.getIndex()}"
            why = (
                f"edge {edge.getID()}, {length} m: the system merges from lane {left.getID()} "
                f"into {right.getID()}"
            )
            fastest = (length - ORIGIN) / ((TRACK + 1) * ROUND)
            problems, ranges = [], {}
            if fastest < CRUISE_RANGE[0]:
                needed = ORIGIN + (TRACK + 1) * ROUND * CRUISE_RANGE[0]
                problems.append(f"{length} m long; a merge zone needs {round(needed, 1)} m")
            else:
                ranges["cruise"] = (CRUISE_RANGE[0], round(min(CRUISE_RANGE[1], fastest), 3))
            ids = {
                "route": [edge.getID()],
                "lanes": [right.getID(), left.getID()],
                "lane_indexes": [right.getIndex(), left.getIndex()],
                "length": length,
            }
            found.append(Place("lane_change", ident, why, ids, ranges, tuple(problems)))
    return found
