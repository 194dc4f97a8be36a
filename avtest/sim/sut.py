"""Systems under test: the protocol, SUMO's own driver, and a component stack with faults.

Each discrete step the runner hands the system an :class:`Observation` (ground truth of the
simulator: the ego car, the obstacles along its path, the visibility) and applies the returned
:class:`Command`. ``component-av`` is a small perception → planner → tracker stack with a safety
layer; every component's inputs and outputs of the step are reported for the log (and for the
diagnostics of Chapter 5). Faults are injected by name:

* ``perception_dropout``: detections are lost while the car decelerates (Alice's four-way);
* ``sensor_straight_ahead``: the obstacle sensor measures along the heading, not along the
  planned path (Alice's T-junction);
* ``planner_ignores_pedestrians``: the planner does not react to pedestrians;
* ``tracker_overshoot``: the tracker drives faster than commanded.

A user's own system is given by import path, ``package.module:Class``; the class is built with
``(params: dict, faults: list[str])`` and implements :class:`SystemUnderTest`.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from avtest.errors import SimulationError, SpecError

__all__ = [
    "Obstacle",
    "Observation",
    "Command",
    "SystemUnderTest",
    "ComponentAV",
    "SumoDefault",
    "FAULTS",
    "make_sut",
    "check_sut_spec",
]

FAULTS = (
    "perception_dropout",
    "sensor_straight_ahead",
    "planner_ignores_pedestrians",
    "tracker_overshoot",
)


@dataclass(frozen=True)
class Obstacle:
    """Something on or near the ego's path: distance ahead along the path (m) and along heading."""

    id: str
    kind: str  # "pedestrian" | "vehicle" | "barrier"
    path_distance: float  # metres along the planned path to the conflict point
    heading_distance: float  # metres straight ahead along the current heading
    on_path: bool  # in the conflict zone now


@dataclass(frozen=True)
class Observation:
    """What the simulator reports to the system at one discrete step."""

    k: int
    time: float
    speed: float  # m/s
    position: float  # metres along the ego's route
    stop_position: float  # where the ego must stop for a conflict (metres along the route)
    obstacles: tuple[Obstacle, ...]
    visibility: str
    dt: float  # seconds per discrete step
    merge: Any = None  # the lane-change case: a merge_planner.MergeView (None elsewhere)
    # an all-way stop on the route (metres): stop there before going on (the left turn,
    # planned by avtest/sim/left_turn_planner.py); None: no stop line
    stop_line: float | None = None
    # Alice's intersections (Section 5.4): an intersection_planner.IntersectionView (None
    # elsewhere); the all-way stop and the left turn at the T junction
    intersection: Any = None
    # the route tests (Chapter 4 on roads): a route_planner.RouteView (None elsewhere)
    route: Any = None


@dataclass(frozen=True)
class Command:
    """Speed the ego should have at the end of the step (m/s), or None to let SUMO drive."""

    speed: float | None
    emergency: bool = False
    lane: int | None = None  # the lane-change case: 1 top lane, 2 target lane (None: keep)
    route: tuple[str, ...] | None = None  # the route tests: the edges to drive (None: keep)


@runtime_checkable
class SystemUnderTest(Protocol):
    """The car being tested."""

    name: str

    def act(self, obs: Observation) -> Command: ...

    def components(self) -> dict[str, dict[str, Any]]: ...


@dataclass
class ComponentAV:
    """Perception → planner → tracker with a safety layer (emergency stop)."""

    params: dict[str, Any] = field(default_factory=dict)
    faults: list[str] = field(default_factory=list)
    name: str = "component-av"

    def __post_init__(self) -> None:
        p = self.params
        self.cell = float(p.get("cell_length", 2.5))
        self.speed_unit = float(p.get("speed_unit", 2.5))  # m/s per speed level
        self.accel = float(p.get("accel", 2.5))
        self.decel = float(p.get("decel", 5.0))
        self.emergency_decel = float(p.get("emergency_decel", 9.0))
        self.margin = float(p.get("stop_margin", 1.0))  # metres before the stop position
        self.min_gap = float(p.get("min_gap", 1.0))  # the safety layer's distance to obstacles
        self.limits = {"low": int(p.get("v_low", 2)), "high": int(p.get("v_high", 4))}
        self.ranges = {"low": int(p.get("detect_low", 2)), "high": int(p.get("detect_high", 5))}
        self._last: dict[str, dict[str, Any]] = {}
        self._previous_speed: float | None = None

    def components(self) -> dict[str, dict[str, Any]]:
        return self._last

    def _act_intersection(self, obs: Observation) -> Command:
        """Section 5.4's stack at an intersection (avtest/sim/intersection_planner.py)."""
        from avtest.sim.intersection_planner import IntersectionPlanner

        planner = self.__dict__.get("_intersection")
        if planner is None:
            planner = self.__dict__["_intersection"] = IntersectionPlanner(self)
        command, self._last = planner.act(obs)
        return command

    def act(self, obs: Observation) -> Command:
        if obs.merge is not None:  # the lane-change case: the merge planner (merge_planner.py)
            return self._act_merge(obs)
        if obs.intersection is not None:  # Alice's intersections (intersection_planner.py)
            return self._act_intersection(obs)
        if obs.route is not None:  # the route tests: choose and re-plan a route (route_planner.py)
            return self._act_route(obs)
        faults = self.faults
        straight_ahead = "sensor_straight_ahead" in faults
        decelerating = self._previous_speed is not None and obs.speed < self._previous_speed - 1e-6
        self._previous_speed = obs.speed
        # perception: obstacles within the visibility's detection range (cells ahead)
        reach = self.ranges.get(obs.visibility, self.ranges["high"]) * self.cell
        detections = []
        present = 0  # n_T: a pedestrian in the conflict zone within reach (ground truth)
        for o in obs.obstacles:
            if not o.on_path:
                continue
            d = o.heading_distance if straight_ahead else o.path_distance
            if 0 <= d <= reach:
                detections.append({"id": o.id, "kind": o.kind, "distance": round(d, 3)})
            if o.kind == "pedestrian" and 0 <= o.path_distance <= reach:
                present = 1
        if decelerating and "perception_dropout" in faults:
            detections = []
        # n_P: a pedestrian perceived
        perceived = int(any(d["kind"] == "pedestrian" for d in detections))
        perception = {
            "inputs": {
                "obstacles": [o.__dict__ for o in obs.obstacles],
                "visibility": obs.visibility,
                "n_T": present,
            },
            "outputs": {"detections": detections, "n_P": perceived},
        }
        # planner: cruise at the visibility's limit, or stop before the conflict
        limit = self.limits.get(obs.visibility, self.limits["high"]) * self.speed_unit
        if "planner_ignores_pedestrians" in faults:
            relevant = [d for d in detections if d["kind"] != "pedestrian"]
        else:
            relevant = detections
        mode = "cruise"
        target = min(limit, obs.speed + self.accel * obs.dt)
        if relevant:
            gap = obs.stop_position - self.margin - obs.position
            mode = "stop"
            if gap <= 0.05 or obs.speed < 0.1 and gap < self.cell:
                target = 0.0
            else:
                needed = obs.speed**2 / (2 * gap)
                target = max(0.0, obs.speed - min(max(needed, 0.0), self.emergency_decel) * obs.dt)
        if obs.stop_line is not None:  # the left turn's all-way stop (Example 3.4)
            cruise = min(limit, obs.speed + self.accel * obs.dt)
            mode, target = self._stop_line_plan(obs, relevant, cruise)
        stop = int(mode == "stop")
        target_r = round(target, 4)
        planner = {
            "inputs": {
                "detections": detections,
                "speed": obs.speed,
                "position": obs.position,
                "n_P": perceived,
            },
            "outputs": {"mode": mode, "target_speed": target_r, "limit": limit, "stop": stop},
        }
        # safety layer: emergency stop when the next conflict cannot be cleared otherwise
        emergency = False
        reach_speed = target + self.accel * obs.dt  # the fastest the car can be next step
        stopping = reach_speed**2 / (2 * self.emergency_decel) + reach_speed * obs.dt
        for o in obs.obstacles:
            d = o.heading_distance if straight_ahead else o.path_distance
            if o.on_path and -self.min_gap <= d <= stopping + self.min_gap:
                emergency = True
        command = 0.0 if emergency else target
        safety = {"inputs": {"target_speed": target_r}, "outputs": {"emergency": emergency}}
        # tracker: follow the commanded speed (or overshoot it)
        sent = command * 1.25 + 1.0 if command > 0 and "tracker_overshoot" in faults else command
        # brake: the tracker keeps to the commanded speed when the planner asks for a stop
        brake = int(stop == 1 and sent <= command + 1e-9)
        tracker = {
            "inputs": {"command": round(command, 4), "stop": stop},
            "outputs": {"speed": round(sent, 4), "brake": brake},
        }
        # the reaction to a pedestrian in range, as the system-level measure of Chapter 5
        reaction = {
            "inputs": {"n_T": present, "brake": brake},
            "outputs": {"ok": 1 - present + brake},
        }
        self._last = {
            "perception": perception,
            "planner": planner,
            "safety": safety,
            "tracker": tracker,
            "reaction": reaction,
        }
        return Command(sent, emergency)

    def _stop_line_plan(self, obs: Observation, relevant: list, cruise: float) -> tuple:
        """Hook: stop at the line, yield to relevant detections, go (left_turn_planner)."""
        from avtest.sim.left_turn_planner import StopLinePlanner

        planner = getattr(self, "_stop_line", None)
        if planner is None:  # made on first use: the other cases never have one
            planner = self._stop_line = StopLinePlanner(self.decel, self.margin)
        mode, target, _ = planner.plan(obs, relevant, cruise)
        return mode, target

    def _act_route(self, obs: Observation) -> Command:
        """Perception (closures, blocked edges ahead) → route planner; SUMO keeps the speed."""
        from avtest.sim.route_planner import RoutePlanner

        planner = self.__dict__.get("_route")
        if planner is None:
            planner = self.__dict__["_route"] = RoutePlanner()
        route, self._last = planner.plan(obs.route)
        return Command(None, False, route=route)

    def _act_merge(self, obs: Observation) -> Command:
        """Perception (the testers' predicted cells) → merge planner → tracker (Example 3.3)."""
        from avtest.sim.merge_planner import plan_merge

        view = obs.merge
        plan = plan_merge(view, obs.position, obs.speed, obs.dt, self.min_gap)
        command = plan["target_speed"]
        sent = (
            command * 1.25 + 1.0 if command > 0 and "tracker_overshoot" in self.faults else command
        )
        self._last = {
            "perception": {
                "inputs": {"cell": view.cell, "lane": view.lane},
                "outputs": {
                    "testers_next": list(view.testers_next),
                    "testers_next_position": [round(p, 3) for p in view.testers_next_position],
                },
            },
            "planner": {
                "inputs": {"speed": obs.speed, "position": obs.position},
                "outputs": plan,
            },
            "tracker": {
                "inputs": {"command": round(command, 4)},
                "outputs": {"speed": round(sent, 4), "lane": plan["lane"]},
            },
        }
        return Command(sent, False, lane=plan["lane"])


@dataclass
class SumoDefault:
    """SUMO's own driver model drives the car: a black box (no components to log)."""

    params: dict[str, Any] = field(default_factory=dict)
    faults: list[str] = field(default_factory=list)
    name: str = "sumo-default"

    def act(self, obs: Observation) -> Command:
        return Command(None)

    def components(self) -> dict[str, dict[str, Any]]:
        return {}


def check_sut_spec(kind: str, faults: list[str]) -> None:
    """Raise SpecError for an unknown SUT kind, import path, or fault name."""
    for f in faults:
        if f not in FAULTS:
            raise SpecError(f"unknown fault {f!r}: use {', '.join(FAULTS)}")
    if kind in ("component-av", "sumo-default"):
        if kind == "sumo-default" and faults:
            raise SpecError("sumo-default is a black box: faults cannot be injected into it")
        return
    _import(kind)


def _import(path: str) -> type:
    if ":" not in path:
        raise SpecError(
            f"unknown system under test {path!r}: use component-av, sumo-default or "
            "package.module:Class"
        )
    module_name, _, attr = path.partition(":")
    try:
        module = importlib.import_module(module_name)
    except Exception as e:
        raise SpecError(
            f"cannot import {module_name} for the system under test {path}: {e}"
        ) from None
    cls = getattr(module, attr, None)
    if cls is None:
        raise SpecError(f"{module_name} has no {attr} (system under test {path})")
    return cls


def make_sut(kind: str, params: dict[str, Any], faults: list[str]) -> SystemUnderTest:
    """Build the system under test named in a campaign's [sut]."""
    check_sut_spec(kind, faults)
    if kind == "component-av":
        return ComponentAV(dict(params), list(faults))
    if kind == "sumo-default":
        return SumoDefault(dict(params), [])
    sut = _import(kind)(dict(params), list(faults))
    if not isinstance(sut, SystemUnderTest):
        raise SimulationError(f"{kind} does not implement act(obs) and components()")
    return sut
