"""Alice's two intersections (Section 5.4) in SUMO: the all-way stop and the left turn.

:class:`FourWayGrounding` (case ``alice_four_way`` on ``four_way``, Case 1): the system under
test comes from the south and goes straight on (south_in → north_out). Tester cars ``a`` (from
the west, going east) and ``b`` (from the east, going west) stand at their stop lines from the
start: they arrived before it. :class:`TJunctionGrounding` (case ``alice_t_junction`` on
``t_junction``, Case 2): the system turns left from the side road (south_in → west_out) across
the through road's eastbound lane; tester cars ``t0`` and ``t1`` stand on west_in (T_HOLDS: 15 m and 80 m
before the junction) until the strategy releases them; a concrete barrier lines the far side of
the through road, straight ahead of the side road. Both share :class:`AliceGrounding`.

Grounding (the arenas of :mod:`avtest.scenarios.alice`), one discrete step = DT seconds =
DT / SIM_STEP SUMO steps, every label read back from SUMO:

* the system's phase from its front's route position: ``approach``; ``near`` (T junction: within
  NEAR metres of the stop line); ``line`` (within LINE_ZONE metres); ``stopped`` (four-way: it has
  stood there: speed < V_STAND at a step, or SUMO counted halting time in between);
  ``inside`` (until its rear has left the junction, i.e. its front is CAR_LENGTH into the exit
  edge); ``done``; ``v`` = 0 below V_STAND (or when SUMO counted halting time since the last
  step). Entering is geometry, not the stop line: past the line the system is still
  ``stopped`` (four-way) or at the ``line`` (T junction) until its front bumper reaches a
  tester's path (four-way: the path of a tester that has not gone, or every path; T junction:
  the through lane's, ``path_entry``), so it may creep as SUMO's driver does;
* a tester: ``wait`` while it has not moved (SUMO's odometer is 0), ``cross`` (four-way) until
  its rear has cleared the system's path (``clear_at``, on its odometer), then ``gone``; T
  junction: a released car is ``coming`` before the junction and ``conflict`` in it until its
  rear has left it; ``traffic`` is the most critical of them.

The testers are commanded by avtest and moved by SUMO's dynamics: a waiting tester is held (at
the all-way stop by SUMO's own driver, its full stop lasting longer than the run, so that it
keeps the right of way it has by arriving first and SUMO's drivers see it about to go; at the T
junction at speed 0), a released one is given its cruising speed (setSpeed) and SUMO accelerates it there
within the tester type's limits (TESTER_ACCEL, TESTER_DECEL; speed mode TESTER_SPEED_MODE keeps
the safe distance to a leader and the limits, and skips SUMO's junction checks: the testers
have the right of way in both cases). Its odometer is the strategy's kinematic plan,
``planned_distance`` in the log (the acceleration ramp, then the cruising speed). The barrier is a static obstacle (a SUMO
polygon, which no SUMO model sees): the simulator reports its distance along the system's
planned path and straight along its heading (the :class:`~avtest.sim.views.IntersectionView`'s
``path_clear`` and ``ahead_clear``), and component-av's emergency stop uses one of them
(:mod:`avtest.sim.intersection_planner`).

Besides the engine's keys, a step message has the system as read from SUMO with ``to_line`` and
``phase`` (``sut``), the testers with their commands and planned odometers (``testers``), the
case's memory (``history``), where the testers' decision came from (``strategy``), the barrier's
distances (``sensing``, T junction) and SUMO's collisions.
"""

from __future__ import annotations

import functools
import math
from abc import abstractmethod
from pathlib import Path
from typing import Any

from avtest.errors import SimulationError
from avtest.scenarios.case import run_objective
from avtest.sim.engine import RunSetup, Step
from avtest.sim.groundings import register
from avtest.sim.intersection_planner import D_EMERGENCY, LINE_ZONE
from avtest.sim.sumo.common import (
    CAR_LENGTH,
    DT,
    SIM_STEP,
    V_STAND,
    Standing,
    SumoGrounding,
    all_way_stop_tester_types,
    drive,
    front_near,
    lane_table,
    line_hold_type,
    line_phase,
    release_from_line,
    sut_vehicle_type,
)
from avtest.sim.sumo.places import Place, RoadNetwork, start_range
from avtest.sim.sumo.session import SumoSession
from avtest.sim.sut import Command, Observation
from avtest.sim.views import Car, IntersectionView

__all__ = [
    "AliceGrounding",
    "FourWayGrounding",
    "TJunctionGrounding",
    "path_clearance",
    "ahead_clearance",
    "all_way_places",
    "t_junction_places",
]

NEAR = 25.0  # metres before the stop line (T junction)
TESTER_HOLD = 1.0  # four-way: the testers' fronts, metres before their stop lines
# metres a held tester may creep and still wait: at an all-way stop without a crossing SUMO's
# driver rolls it up to the line (TESTER_HOLD) before its full stop; it has not entered
HELD_CREEP = TESTER_HOLD + 0.05
V_CROSS = 5.0  # m/s: a four-way tester crossing
V_THROUGH = 8.0  # m/s: a T-junction tester on the through road
# T junction: metres before the junction where the testers stand. Released (from standing,
# TESTER_ACCEL up to V_THROUGH) t0 reaches the junction within 3.4 s, a gap no driver turns
# through: a correct system waits for it (from 40 m it took 6.6 s, and SUMO's driver turned
# before it came, so the test's wait was never observed)
T_HOLDS = {
    "t0": 15.0,
    "t1": 80.0,
}
SENSOR_RANGE = 50.0  # metres: the distance sensor's range (and "clear")
HALF_WIDTH = 1.0  # metres: the car's half width, for the barrier on its path
TESTER_MARGIN = 0.5  # metres beside a tester's body that count as in its path
BARRIER_HALF = 12.0  # metres: the concrete barrier beyond the through road, either side
BARRIER_GAP = 0.8  # … this far beyond the junction's far edge, straight ahead of the side road
BARRIER_DEPTH = 0.6  # … and this thick
TESTER_TYPE = "tester_car"
TESTER_ACCEL = 2.6  # m/s²: the testers' declared acceleration limit (SUMO's default car)
TESTER_DECEL = 4.5  # m/s²: … and braking limit
# SUMO speed mode of a tester: safe speed to its leader, the type's acceleration and braking
# limits; no junction checks: the testers have the right of way here (at the all-way stop they
# arrived first, at the T junction they are on the through road)
TESTER_SPEED_MODE = 0b00110
THROUGH_STEPS = 4  # the run ends after this many steps through the intersection
STRANDED_STEPS = 12  # T junction: ... or once the system has stood this long inside it


class _Tester:
    """A tester car held until released, then driven towards a constant speed by SUMO's own
    dynamics: it accelerates at the tester type's TESTER_ACCEL at most (speed mode
    TESTER_SPEED_MODE), so its odometer after release is the kinematic plan :meth:`planned`.
    Held ``at_line`` (at an all-way stop it reached first), SUMO's driver holds it and it keeps
    its right of way (:func:`~avtest.sim.sumo.common.all_way_stop_tester_types`); elsewhere
    avtest holds it at speed 0."""

    def __init__(
        self, name: str, route: list[str], speed: float, depart: float, at_line: bool = False
    ):
        self.name, self.route, self.speed, self.depart = name, route, speed, depart
        self.at_line = at_line
        self.clear_at: float | None = None  # odometer where its rear has cleared the system's path
        self.released_at: int | None = None  # the step whose command released it
        self.moded = False  # its speed mode is set

    @property
    def creep(self) -> float:
        """How far it may have rolled and still wait: up to its line while SUMO's driver holds
        it at an all-way stop (HELD_CREEP), not at all once it is released or held by avtest."""
        return HELD_CREEP if self.at_line and self.released_at is None else 1e-9

    @property
    def start_type(self) -> str:
        """Its vehicle type at the start."""
        return line_hold_type(TESTER_TYPE) if self.at_line else TESTER_TYPE

    def planned(self, k: int) -> float:
        """Its odometer at step k as the strategy's commands make it: from standing, SUMO's
        speed rises by TESTER_ACCEL · SIM_STEP per SUMO step up to ``speed`` (Euler update:
        each SUMO step moves it by its new speed · SIM_STEP)."""
        if self.released_at is None or k <= self.released_at:
            return 0.0
        n = round((k - self.released_at) * DT / SIM_STEP)
        dv = TESTER_ACCEL * SIM_STEP
        ramp = min(n, math.ceil(self.speed / dv - 1e-9))  # SUMO steps still accelerating
        rising = sum(min(self.speed, dv * i) for i in range(1, ramp + 1))
        return (rising + self.speed * (n - ramp)) * SIM_STEP

    def read(self, sim: SumoSession) -> dict | None:
        return sim.vehicle_state(self.name) if sim.has_vehicle(self.name) else None

    def command(self, sim: SumoSession, k: int, go: bool) -> None:
        if not sim.has_vehicle(self.name):
            return
        if go and self.released_at is None:
            self.released_at = k
        if self.at_line:
            if self.released_at is not None:  # SUMO's driver holds it until then
                release_from_line(sim, self.name, TESTER_TYPE, TESTER_SPEED_MODE)
                sim.ts.vehicle.setSpeed(self.name, self.speed)
            return
        target = self.speed if self.released_at is not None else 0.0
        if not self.moded:  # set once: it keeps the mode
            sim.ts.vehicle.setSpeedMode(self.name, TESTER_SPEED_MODE)
            self.moded = True
        sim.ts.vehicle.setSpeed(self.name, target)


def _zone(
    state: dict | None,
    in_edge: str,
    out_edge: str,
    clear_at: float | None = None,
    creep: float = 1e-9,
) -> str:
    """wait (moved at most ``creep``: a tester held at an all-way stop's line may roll up to it,
    HELD_CREEP), before (on its approach),
    inside (the junction), gone (rear out of
    the junction, or with ``clear_at``: its odometer has passed it, its rear has cleared the
    system's path)."""
    if state is None:
        return "gone"  # it has driven off the network
    if state["distance"] <= creep:
        return "wait"
    if clear_at is not None and state["distance"] >= clear_at:
        return "gone"
    if state["lane"].startswith(in_edge + "_"):
        return "before"
    if state["lane"].startswith(out_edge + "_") and state["lane_pos"] >= CAR_LENGTH:
        return "gone"
    return "inside"


def _to_junction(state: dict | None, in_edge: str, lanes: dict) -> float:
    if state is None or not state["lane"].startswith(in_edge + "_"):
        return -1.0
    return lanes[state["lane"]][0] - state["lane_pos"]


def _tester_log(t: _Tester, state: dict | None, label: str, commanded: str, k: int) -> dict:
    return {
        "state": label,
        "commanded": commanded,
        "planned_distance": round(t.planned(k), 6),
        **({} if state is None else state),
    }


class AliceGrounding(SumoGrounding):
    """What both of Alice's intersections share: the system from the south (the scenario's
    ``sut_start`` metres into south_in) to the ``exit_arm``, tester cars held by avtest until released, the system's
    phase and standing from SUMO, the testers' zones, the IntersectionView. A case sets the
    class attributes and overrides the ``_`` hooks (testers, labels, decision, view, record)."""

    max_steps = 240
    rule = ""  # IntersectionView.rule
    held = ""  # the tester command that holds a tester
    tester_speed = 0.0  # m/s
    zone_labels: dict[str, str] = {}  # a tester's zone -> its label (default: the zone)

    def start(self, sim: SumoSession) -> dict:
        self.lanes = lane_table(self.net_file)
        self.ids = ids = self.place.ids
        self.sut_route = [ids["sut"]["in"], ids["sut"]["out"]]
        self.line = self.lanes[ids["sut"]["in_lane"]][0]
        self.testers = self._testers()
        geometry = self._geometry()
        objective = run_objective(self.setup.structure)  # the testers play the run's test
        self.strategy = self.library_case.strategy(self.strategy_name)(objective=objective)
        self.synthesis_seconds = getattr(self.strategy, "seconds", 0.0)
        sut_vehicle_type(sim, 10.0 if self.own_driver else 12.5)
        self._tester_types(sim)
        self.sut_start = self.scenario["sut_start"]
        sim.add_vehicle("ego", self.sut_route, "sut", depart_pos=self.sut_start, depart_speed=0.0)
        for x, t in self.testers.items():
            sim.add_vehicle(x, t.route, t.start_type, depart_pos=t.depart, depart_speed=0.0)
        sim.step()
        for t in self.testers.values():
            t.command(sim, 0, False)
        self._scene(sim)
        self.standing = Standing(sim)
        self.last_commands: dict[str, str] = {}
        self.through_for = 0
        grounding = {
            "dt": DT,
            "sim_step": SIM_STEP,
            "line_zone": LINE_ZONE,
            "v_stand": V_STAND,
            "car_length": CAR_LENGTH,
            "sut_route": self.sut_route,
            "stop_line": self.line,
            "sut_start": self.sut_start,
            "tester_speed": self.tester_speed,
            "tester_accel": TESTER_ACCEL,
            "tester_decel": TESTER_DECEL,
            "tester_limits": {
                x: {"max_speed": t.speed, "max_accel": TESTER_ACCEL, "max_decel": TESTER_DECEL}
                for x, t in self.testers.items()
            },
            **geometry,
        }
        return {"grounding": grounding, "strategy": self.strategy.summary()}

    def observe(self, sim: SumoSession, k: int) -> Step | None:
        if not sim.has_vehicle("ego"):
            return None
        car = sim.vehicle_state("ego")
        car["angle"] = float(sim.ts.vehicle.getAngle("ego"))
        car["position"] = self.sut_start + car["distance"]
        to_line = self.line - car["position"]
        standing = self.standing.update(sim, car["speed"])  # at this sample or in between
        states = {x: t.read(sim) for x, t in self.testers.items()}
        zones = {
            x: _zone(states[x], t.route[0], t.route[1], t.clear_at, t.creep)
            for x, t in self.testers.items()
        }
        self._check_held(k, zones)
        labels = self._labels(self._phase(car, to_line), standing, zones, sim.time)
        commands = self._decide(labels)
        self.last_commands = commands
        cars = tuple(self._car(x, states[x], zones[x]) for x in self.testers)
        view = self._view(car, round(to_line, 4), labels, cars)
        obs = Observation(
            k, sim.time, car["speed"], car["position"], DT, self.setup.visibility, view
        )
        testers = {
            x: _tester_log(t, states[x], self._label(zones[x]), commands[x], k)
            for x, t in self.testers.items()
        }
        record = {
            "sut": {**car, "to_line": round(to_line, 6), "phase": labels["sys"]},
            "testers": testers,
            **self._record(view),
            "collisions": [list(c) for c in sim.collisions()],
        }
        return Step(
            labels,
            obs,
            record,
            sim.time,
            {"k": k, "speed": car["speed"], "go": commands},
        )

    def finished(self, step: Step) -> bool:
        """Through the intersection (:meth:`_through`) for more than THROUGH_STEPS steps."""
        if self._through(step.labels):
            self.through_for += 1
        return self.through_for > THROUGH_STEPS

    def apply(self, sim: SumoSession, step: Step, command: Command | None) -> None:
        drive(sim, command, step.state["speed"])
        for x, t in self.testers.items():
            t.command(sim, step.state["k"], step.state["go"][x] == "go")
        sim.step(self.substeps)

    def _tester_types(self, sim: SumoSession) -> None:
        """The testers' vehicle type(s) (default: TESTER_TYPE, held by avtest's speed 0)."""
        sim.vehicle_type(
            TESTER_TYPE,
            sigma=0.0,
            speed_factor=1.0,
            speed_deviation=0.0,
            accel=TESTER_ACCEL,
            decel=TESTER_DECEL,
        )

    def _phase(self, car: dict, to_line: float) -> str:
        """approach, line, inside (front past the line), done (rear out of the junction)."""
        return line_phase(car, to_line, self.sut_route[1], LINE_ZONE)

    def _label(self, zone: str) -> str:
        return self.zone_labels.get(zone, zone)

    def _check_held(self, k: int, zones: dict[str, str]) -> None:
        """A tester held at the last step has not moved."""
        for x, zone in zones.items():
            if self.last_commands.get(x) == self.held and zone != "wait":
                raise SimulationError(f"step {k}: tester {x} was held but it moved ({zone})")

    def _car(self, x: str, state: dict | None, zone: str) -> Car:
        label = self._label(zone)
        return Car(
            x,
            round(_to_junction(state, self.testers[x].route[0], self.lanes), 4),
            0.0 if state is None else state["speed"],
            label == "wait",
            label == self._label("inside"),
            label == "gone",
        )

    def _through(self, labels: dict) -> bool:
        """The system is through (default: its phase is done)."""
        return labels["sys"] == "done"

    def _scene(self, sim: SumoSession) -> None:
        """Static objects of the case's scene, after the first step (default: none)."""

    @abstractmethod
    def _testers(self) -> dict[str, _Tester]:
        """The tester cars, by name."""

    @abstractmethod
    def _geometry(self) -> dict:
        """Read the case's own geometry from the network (kept for the run); its keys of the
        meta message's ``grounding``."""

    @abstractmethod
    def _labels(self, phase: str, standing: bool, zones: dict[str, str], now: float) -> dict:
        """The step's labels from the system's phase (approach, line, inside, done), whether it
        stands, and the testers' zones."""

    def _decide(self, labels: dict) -> dict[str, str]:
        """The tester strategy's commands for the coming step, by tester ("go" or held)."""
        return self.strategy.decide(labels)

    @abstractmethod
    def _view(
        self, car: dict, to_line: float, labels: dict, cars: tuple[Car, ...]
    ) -> IntersectionView:
        """The system's IntersectionView."""

    @abstractmethod
    def _record(self, view: IntersectionView) -> dict:
        """The case's keys of the step message (``history``, ``strategy``, …)."""


# --- Case 1: the all-way stop ------------------------------------------------------------------


@register
class FourWayGrounding(AliceGrounding):
    """The all-way stop: a and b wait at their stop lines and cross in arrival order."""

    case = "alice_four_way"
    network = "four_way"
    home_place = "c:south_in->north_out"
    looks_for = "an approach going straight on across traffic from both sides"
    rule = "all_way_stop"
    held = "wait"
    tester_speed = V_CROSS
    zone_labels = {"before": "cross", "inside": "cross"}

    def __init__(self, setup: RunSetup):
        super().__init__(setup)
        self.stood = False  # it has stood at the line
        self.entered = False  # past the line, it has reached a tester's path (inside)
        self.past_line = 0.0  # metres its front is past the stop line (negative before it)
        self.arrival: float | None = None  # when it reached the line

    @classmethod
    def places(cls, network: RoadNetwork) -> list[Place]:
        """Every approach of an all-way stop with cross traffic from both sides
        (:func:`all_way_places`)."""
        return all_way_places(network)

    def _testers(self) -> dict[str, _Tester]:
        arms = self.ids["testers"]
        return {
            x: _Tester(
                x,
                [arms[x]["in"], arms[x]["out"]],
                self.tester_speed,
                self.lanes[arms[x]["in_lane"]][0] - TESTER_HOLD,
                at_line=True,
            )
            for x in ("a", "b")
        }

    def _tester_types(self, sim: SumoSession) -> None:
        """Held at their lines by SUMO's driver: they keep the right of way they have by
        arriving first (:func:`~avtest.sim.sumo.common.all_way_stop_tester_types`)."""
        all_way_stop_tester_types(sim, TESTER_TYPE, self.tester_speed, TESTER_ACCEL, TESTER_DECEL)

    def _geometry(self) -> dict:
        """Where the system's front enters each tester's path (``entry``, metres past its
        line) and where the tester's rear has cleared the system's path (``clear_at``, its
        odometer: TESTER_HOLD to its line, then along the junction)."""
        ids, arms = self.ids, self.ids["testers"]
        sut = _path_lanes(self.net_file, ids["sut"]["in_lane"], ids["sut"]["out_lane"])
        self.entries = {}
        for x in self.testers:
            own = _path_lanes(self.net_file, arms[x]["in_lane"], arms[x]["out_lane"])[1:-1]
            self.entries[x] = _path_entry(self.net_file, sut[1:-1], own)
            exit_ = _path_exit(self.net_file, own, sut[1:-1])
            self.testers[x].clear_at = round(TESTER_HOLD + exit_ + CAR_LENGTH, 3)
        return {
            "testers": {
                x: {
                    "route": t.route,
                    "arrival": 0.0,
                    "entry": self.entries[x],
                    "clear_at": t.clear_at,
                }
                for x, t in self.testers.items()
            }
        }

    def _phase(self, car: dict, to_line: float) -> str:
        self.past_line = -to_line
        return super()._phase(car, to_line)

    def _labels(self, phase: str, standing: bool, zones: dict[str, str], now: float) -> dict:
        """The tester labels of their zones; the system ``stopped`` once it has stood at the
        line and for as long as it then yields: past the line its front reaches no path of a
        tester that has not gone (it may creep, as SUMO's driver does); ``inside`` once it
        has (or it is past every path; or it passed the line without having stopped)."""
        testers = {x: self._label(z) for x, z in zones.items()}
        if phase == "line" and standing:
            self.stood = True
        if phase == "line" and self.stood:
            phase = "stopped"
        if phase == "inside" and self.stood and not self.entered:
            reached = [x for x in self.testers if self.past_line >= self.entries[x]]
            blocked = any(testers[x] != "gone" for x in reached)
            self.entered = blocked or len(reached) == len(self.testers)
            phase = "inside" if self.entered else "stopped"
        if self.arrival is None and phase != "approach":
            self.arrival = now
        return {"sys": phase, **testers}

    def _view(
        self, car: dict, to_line: float, labels: dict, cars: tuple[Car, ...]
    ) -> IntersectionView:
        # ground truth: every tester arrived (at time 0) before the system
        n_t = int(any(labels[x] != "gone" for x in self.testers))
        return IntersectionView(self.rule, to_line, labels["sys"] == "inside", cars, {"n_T": n_t})

    def _record(self, view: IntersectionView) -> dict:
        return {
            "history": {
                "stood": self.stood,
                "arrival": self.arrival,
                "n_T": view.truth["n_T"],
            },
            "strategy": {"source": self.strategy.source},
        }

    def _through(self, labels: dict) -> bool:
        """Through, and every tester gone."""
        return labels["sys"] == "done" and all(labels[x] == "gone" for x in self.testers)


# --- Case 2: the left turn at the T junction ----------------------------------------------------


@register
class TJunctionGrounding(AliceGrounding):
    """The left turn: the testers release t0 (then t1) on the through road, past a barrier."""

    case = "alice_t_junction"
    network = "t_junction"
    home_place = "c:south_in->west_out"
    looks_for = "a left turn out of a three-arm junction"
    rule = "left_turn"
    held = "hold"
    tester_speed = V_THROUGH

    def __init__(self, setup: RunSetup):
        super().__init__(setup)
        self.stranded = 0  # steps it has stood inside the junction
        self.released_now: str | None = None  # the tester released at this step
        self.entered = False  # its front has reached the through lane's path

    @classmethod
    def places(cls, network: RoadNetwork) -> list[Place]:
        """Every left turn out of a T junction's side road that yields to the through road
        (:func:`t_junction_places`)."""
        return t_junction_places(network)

    def _testers(self) -> dict[str, _Tester]:
        arm = self.ids["through"]
        through = [arm["in"], arm["out"]]
        length = self.lanes[arm["in_lane"]][0]
        return {
            x: _Tester(x, through, self.tester_speed, length - hold) for x, hold in T_HOLDS.items()
        }

    def _scene(self, sim: SumoSession) -> None:
        try:  # the barrier in SUMO's scene (a polygon: no SUMO model drives around it)
            (x1, y1), (x2, y2) = self.barrier
            # BARRIER_DEPTH deep, away from the through road
            (ux, uy) = self.ids["barrier_away"]
            dx, dy = ux * BARRIER_DEPTH, uy * BARRIER_DEPTH
            shape = [(x1, y1), (x2, y2), (x2 + dx, y2 + dy), (x1 + dx, y1 + dy)]
            sim.ts.polygon.add("barrier", shape, (128, 128, 128, 255), True, "barrier", 1)
        except Exception:  # pragma: no cover - an older SUMO without polygons over libsumo
            pass

    def _geometry(self) -> dict:
        ids = self.ids
        self.barrier = tuple(tuple(p) for p in ids["barrier"])
        path_lanes = _path_lanes(self.net_file, ids["sut"]["in_lane"], ids["sut"]["out_lane"])
        self.path = _polyline(self.net_file, path_lanes)  # the planned path, for the barrier
        arm = ids["through"]
        through = _path_lanes(self.net_file, arm["in_lane"], arm["out_lane"])
        self.path_entry = _path_entry(self.net_file, path_lanes[1:-1], through[1:-1])
        return {
            "near": NEAR,
            "sut_path_lanes": path_lanes,
            "path_entry": self.path_entry,
            "tester_route": self.testers["t0"].route,
            "tester_holds": T_HOLDS,
            "barrier": [list(p) for p in self.barrier],
            "sensor_range": SENSOR_RANGE,
            "dark": 0,
        }

    def _phase(self, car: dict, to_line: float) -> str:
        """And near: within NEAR metres of the line; past the line it is still at the line
        until its front bumper reaches the testers' path (``path_entry`` metres past it: the
        through lane's centre line within a car's half width + TESTER_MARGIN), and inside from
        then on."""
        phase = super()._phase(car, to_line)
        if phase == "approach" and to_line <= NEAR:
            return "near"
        if phase == "inside" and not self.entered:
            self.entered = -to_line >= self.path_entry
            return phase if self.entered else "line"
        return phase

    def _labels(self, phase: str, standing: bool, zones: dict[str, str], now: float) -> dict:
        traffic = "none"
        if any(z == "inside" for z in zones.values()):
            traffic = "conflict"
        elif any(z == "before" for z in zones.values()):
            traffic = "coming"
        return {"sys": phase, "v": int(not standing), "traffic": traffic}

    def _decide(self, labels: dict) -> dict[str, str]:
        """Release the next held tester (in T_HOLDS' order) when the strategy says so."""
        release = self.strategy.decide(labels)
        held = [x for x, t in self.testers.items() if t.released_at is None]
        self.released_now = held[0] if release and held else None
        return {
            x: "go" if (t.released_at is not None or x == self.released_now) else self.held
            for x, t in self.testers.items()
        }

    def _view(
        self, car: dict, to_line: float, labels: dict, cars: tuple[Car, ...]
    ) -> IntersectionView:
        path_clear = path_clearance(self.path, car["position"], SENSOR_RANGE, self.barrier)
        ahead = ahead_clearance(car["x"], car["y"], car["angle"], SENSOR_RANGE, self.barrier)
        truth = {"dist": int(path_clear > D_EMERGENCY), "dark": 0}
        inside = labels["sys"] == "inside"
        return IntersectionView(
            self.rule,
            to_line,
            inside,
            cars,
            truth,
            round(path_clear, 4),
            round(ahead, 4),
        )

    def _record(self, view: IntersectionView) -> dict:
        return {
            "history": {
                "released": self.strategy.released,
                "seen": self.strategy.goals_seen(),
            },
            "strategy": {"source": self.strategy.source, "release": self.released_now},
            "sensing": {"path_clear": view.path_clear, "ahead_clear": view.ahead_clear},
        }

    def _through(self, labels: dict) -> bool:
        """Through, and no tester coming or in the junction (a released car that is still
        accelerating has left the through road)."""
        return labels["sys"] == "done" and labels["traffic"] == "none"

    def finished(self, step: Step) -> bool:
        """Through for more than THROUGH_STEPS steps, or stranded (standing) in the junction."""
        labels = step.labels
        through = super().finished(step)
        self.stranded = self.stranded + 1 if labels["sys"] == "inside" and labels["v"] == 0 else 0
        return through or self.stranded >= STRANDED_STEPS


def _polyline(net_file: Path, lane_ids: list[str]) -> list[tuple[float, float]]:
    lanes = lane_table(net_file)
    points: list[tuple[float, float]] = []
    for lane in lane_ids:
        for p in lanes[lane][1]:
            if not points or math.dist(points[-1], p) > 1e-9:
                points.append((float(p[0]), float(p[1])))
    return points


def _segment_distance(p: tuple[float, float], a: tuple, b: tuple) -> float:
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    s = max(0.0, min(1.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / (dx * dx + dy * dy)))
    return math.dist(p, (ax + s * dx, ay + s * dy))


def path_clearance(
    path: list[tuple[float, float]], position: float, reach: float, barrier: tuple
) -> float:
    """Metres along the planned path (from route position ``position``) to the first point where
    the car would touch the barrier (a segment); ``reach`` if none within reach. Sampled every
    0.25 m."""
    s, travelled = 0.0, 0.0
    for a, b in zip(path, path[1:]):
        length = math.dist(a, b)
        while s <= travelled + length:
            if s >= position:
                if s - position > reach:
                    return reach
                f = (s - travelled) / length if length else 0.0
                p = (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]))
                if _segment_distance(p, *barrier) <= HALF_WIDTH:
                    return s - position
            s += 0.25
        travelled += length
    return reach


def ahead_clearance(x: float, y: float, angle: float, reach: float, barrier: tuple) -> float:
    """Metres straight ahead (SUMO's heading: degrees clockwise from north) to the barrier (a
    segment); ``reach`` if it is not ahead within reach."""
    dx, dy = math.sin(math.radians(angle)), math.cos(math.radians(angle))
    (x1, y1), (x2, y2) = barrier
    ex, ey = x2 - x1, y2 - y1
    denominator = dx * ey - dy * ex
    if abs(denominator) < 1e-12:  # running along it
        return reach
    # solve (x, y) + t·(dx, dy) = (x1, y1) + u·(ex, ey)
    t = ((x1 - x) * ey - (y1 - y) * ex) / denominator
    u = ((x1 - x) * dy - (y1 - y) * dx) / denominator
    if t < 0 or not 0.0 <= u <= 1.0:
        return reach
    return min(t, reach)


def _path_entry(net_file: Path, lanes: list[str], others: list[str]) -> float:
    """Metres along ``lanes`` (a car's internal lanes, from its stop line) where its front
    bumper first comes within a car's half width + TESTER_MARGIN of the path through the
    junction of ``others``: where it enters that path."""
    near = _near_offsets(net_file, tuple(lanes), tuple(others))
    if not near:
        raise SimulationError(f"the path {lanes} crosses no path {others}")
    return near[0]


def _path_exit(net_file: Path, lanes: list[str], others: list[str]) -> float:
    """Metres along ``lanes`` (from the stop line) where the car's front bumper last is in the
    path of ``others``: its rear has cleared that path CAR_LENGTH later."""
    near = _near_offsets(net_file, tuple(lanes), tuple(others))
    if not near:
        raise SimulationError(f"the path {lanes} crosses no path {others}")
    return near[-1]


@functools.lru_cache(maxsize=16)
def _near_offsets(net_file: Path, lanes: tuple[str, ...], others: tuple[str, ...]) -> list[float]:
    import sumolib

    net = sumolib.net.readNet(str(net_file), withInternal=True)
    shape = [p for lane in others for p in net.getLane(lane).getShape()]
    before, near = 0.0, []
    for lane_id in lanes:
        lane = net.getLane(lane_id)
        clearance = HALF_WIDTH + TESTER_MARGIN
        near += [round(before + d, 3) for d in front_near(lane, shape, clearance, HALF_WIDTH)]
        before += lane.getLength()
    return near


@functools.lru_cache(maxsize=8)
def _path_lanes(net_file: Path, src: str, dst: str) -> list[str]:
    """The lanes of the planned path src → (the junction's internal lanes) → dst."""
    import sumolib

    net = sumolib.net.readNet(str(net_file), withInternal=True)
    for c in net.getLane(src).getOutgoing():
        if c.getToLane().getID() == dst:
            lanes, via = [src], c.getViaLaneID()
            while via and via.startswith(":"):
                lanes.append(via)
                nxt = [o.getToLane().getID() for o in net.getLane(via).getOutgoing()]
                via = nxt[0] if nxt else ""
            return lanes + [dst]
    raise SimulationError(f"no connection {src} -> {dst}")


# --- places -------------------------------------------------------------------------------------

SUT_START_RANGE = (25.0, 60.0)  # the case's range: metres into its approach where it starts
LINE_RUN_UP = 30.0  # metres the system needs between its start and its stop line
T_HOLD_ROOM = max(T_HOLDS.values()) + CAR_LENGTH  # the through road's approach the testers need


def all_way_places(network: RoadNetwork) -> list[Place]:
    """Alice's four-way (Case 1): an all-way stop and an approach going straight on, with cross
    traffic from both sides (tester a from the system's left to its right, b the other way,
    each straight on). Other junctions with four arms are listed with why not."""
    found = []
    for node in sorted(network.net.getNodes(), key=lambda n: n.getID()):
        for approach in sorted(node.getIncoming(), key=lambda e: e.getID()):
            straight = network.turn(approach, "s") if not approach.getFunction() else None
            if straight is None:
                continue
            from_lane, straight_via, exit_edge = straight
            ident = f"{node.getID()}:{approach.getID()}->{exit_edge.getID()}"
            why = (
                f"junction {node.getID()} ({node.getType()}): a car on {approach.getID()} goes "
                f"straight on into {exit_edge.getID()} across traffic from both sides"
            )
            problems = []
            if node.getType() != "allway_stop":
                problems.append(f"the junction is {node.getType()}, not an all-way stop")
            testers = _cross_traffic(network, approach)
            if testers is None:
                problems.append("no car lane crosses straight from each side")
            ranges = start_range(from_lane, SUT_START_RANGE, LINE_RUN_UP, problems)
            ids: dict[str, Any] = {
                "junction": node.getID(),
                "sut": network.arm(approach, from_lane, exit_edge, straight_via),
            }
            if testers is not None:
                ids["testers"] = testers
            found.append(Place("alice_four_way", ident, why, ids, ranges, tuple(problems)))
    return found


def _cross_traffic(network: RoadNetwork, approach: Any) -> dict[str, dict] | None:
    """Tester a from the arm on the approach's left straight to the arm on its right, b the
    other way (the arms found by the approach's own left and right turns)."""
    left, right = network.turn(approach, "l"), network.turn(approach, "r")
    if left is None or right is None:
        return None
    left_in, right_in = RoadNetwork.reverse(left[2]), RoadNetwork.reverse(right[2])
    testers = {}
    for name, edge_in, edge_out in (("a", left_in, right[2]), ("b", right_in, left[2])):
        if edge_in is None:
            return None
        go = next((c for c in network.connections(edge_in, "s") if c[2] is edge_out), None)
        if go is None:
            return None
        testers[name] = network.arm(edge_in, go[0], edge_out, go[1])
    return testers


def t_junction_places(network: RoadNetwork) -> list[Place]:
    """Alice's T junction (Case 2): a junction of three arms where a side road that yields (a
    stop or yield sign: SUMO's link state s or m) turns left across the through road; the
    testers come from the system's left, straight on along the through road, and a barrier
    lines the far side straight ahead of the side road."""
    found = []
    for node in sorted(network.net.getNodes(), key=lambda n: n.getID()):
        arms = {e.getFromNode() for e in node.getIncoming() if not e.getFunction()}
        arms |= {e.getToNode() for e in node.getOutgoing() if not e.getFunction()}
        if len(arms) != 3:
            continue
        for approach in sorted(node.getIncoming(), key=lambda e: e.getID()):
            turn = network.turn(approach, "l") if not approach.getFunction() else None
            if turn is not None:
                found.append(_t_junction_place(network, node, approach, turn))
    return found


def _t_junction_place(network: RoadNetwork, node: Any, approach: Any, turn: tuple) -> Place:
    from_lane, via, exit_edge = turn
    ident = f"{node.getID()}:{approach.getID()}->{exit_edge.getID()}"
    why = (
        f"T junction {node.getID()} ({node.getType()}): a car on {approach.getID()} turns left "
        f"into {exit_edge.getID()} across the through road"
    )
    problems = []
    state = RoadNetwork.link_state(from_lane, via)
    if state not in ("s", "m"):
        problems.append(
            f"the turn has the right of way (SUMO link state {state}), it yields to none"
        )
    right = network.turn(approach, "r")
    through_in = RoadNetwork.reverse(exit_edge)
    through = None
    if right is not None and through_in is not None:
        through = next((c for c in network.connections(through_in, "s") if c[2] is right[2]), None)
    if through is None:
        problems.append("no through lane comes from the left, straight on across the turn")
    elif through[0].getLength() < T_HOLD_ROOM:
        problems.append(
            f"the through road's approach is {round(through[0].getLength(), 1)} m; the testers "
            f"wait up to {max(T_HOLDS.values())} m before the junction"
        )
    ranges = start_range(from_lane, SUT_START_RANGE, LINE_RUN_UP, problems)
    ids: dict[str, Any] = {
        "junction": node.getID(),
        "sut": network.arm(approach, from_lane, exit_edge, via),
    }
    if through is not None:
        ids["through"] = network.arm(through_in, through[0], right[2], through[1])
        ids.update(_barrier(node, from_lane))
    return Place("alice_t_junction", ident, why, ids, ranges, tuple(problems))


def _barrier(node: Any, approach_lane: Any) -> dict[str, Any]:
    """The barrier straight ahead of the side road: perpendicular to its approach's direction,
    BARRIER_GAP beyond where the line from the junction's centre along that direction leaves
    the junction, BARRIER_HALF to either side."""
    (x0, y0), (x1, y1) = approach_lane.getShape()[-2], approach_lane.getShape()[-1]
    length = math.hypot(x1 - x0, y1 - y0)
    ux, uy = (x1 - x0) / length, (y1 - y0) / length
    cx, cy = node.getCoord()[:2]
    shape = node.getShape()
    far = max((px - cx) * ux + (py - cy) * uy for px, py in shape) if shape else 0.0
    mx, my = cx + (far + BARRIER_GAP) * ux, cy + (far + BARRIER_GAP) * uy
    px, py = -uy * BARRIER_HALF, ux * BARRIER_HALF
    ends = sorted([(round(mx - px, 3), round(my - py, 3)), (round(mx + px, 3), round(my + py, 3))])
    return {"barrier": [list(e) for e in ends], "barrier_away": [round(ux, 6), round(uy, 6)]}
