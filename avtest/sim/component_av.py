"""``component-av``: a small perception → planner → tracker stack with a safety layer.

It picks its planner by the type of the observation's view (:mod:`avtest.sim.views`):

* :class:`~avtest.sim.views.ConflictView` — :class:`ConflictPlanner` (below): stop before an
  obstacle on the path (the pedestrian at the crosswalk), and with a stop line the stop-line
  planner of :mod:`avtest.sim.left_turn_planner` (the left turn's all-way stop, the stop sign);
* :class:`~avtest.sim.views.MergeView` — :mod:`avtest.sim.merge_planner` (the lane change);
* :class:`~avtest.sim.views.IntersectionView` — :mod:`avtest.sim.intersection_planner` (Alice);
* :class:`~avtest.sim.views.RouteView` — :mod:`avtest.sim.route_planner` (the route tests).

Every component's inputs and outputs of the step are reported for the log and for the
diagnostics of Chapter 5. Faults are injected by name (:data:`avtest.sim.systems.FAULTS`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from avtest.errors import SimulationError, SpecError
from avtest.sim.sut import Command, Observation
from avtest.sim.views import ConflictView, IntersectionView, MergeView, RouteView

__all__ = ["ComponentAV", "ConflictPlanner", "overshoot", "FAULTS_BY_CASE"]

# The faults that act in each case: a fault that cannot change a case's run (its component is
# not on that case's path: no pedestrian at an all-way stop, no heading/path difference on a
# straight road, no speed commands in the route tests) is refused there before anything runs.
# tests/sim/test_faults.py checks that each listed fault changes the run.
FAULTS_BY_CASE: dict[str, tuple[str, ...]] = {
    "pedestrian": ("perception_dropout", "planner_ignores_pedestrians", "tracker_overshoot"),
    "lane_change": ("tracker_overshoot", "merge_lift_off"),
    "left_turn": ("sensor_straight_ahead", "planner_ignores_pedestrians", "tracker_overshoot"),
    "alice_four_way": ("perception_dropout",),
    "alice_t_junction": ("sensor_straight_ahead",),
    "stop_sign": ("tracker_overshoot",),
}


# merge_lift_off: merging in front of a follower predicted closer than LIFT_OFF_GAP behind, below
# LIFT_OFF_SPEED, the tracker lifts off (LIFT_OFF_FACTOR of the commanded speed over the merge
# step): a timid lane change in front of a close car, which then cuts in. It shows only in a
# corner of the lane change's scenarios (slow merge zones, tester 1 close behind).
LIFT_OFF_GAP, LIFT_OFF_SPEED, LIFT_OFF_FACTOR = 1.6, 6.3, 0.5


def lift_off(command: float, plan: dict, speed: float, faults: list[str]) -> float:
    """The tracker's speed for a merge (``merge_lift_off``: see LIFT_OFF_GAP)."""
    if "merge_lift_off" not in faults or plan["move"] != "merge":
        return command
    gap = plan["gap_behind"]
    if gap is not None and gap < LIFT_OFF_GAP and speed < LIFT_OFF_SPEED:
        return command * LIFT_OFF_FACTOR
    return command


def overshoot(command: float, faults: list[str]) -> float:
    """The tracker's speed for a commanded one: exact, or too fast with ``tracker_overshoot``."""
    return command * 1.25 + 1.0 if command > 0 and "tracker_overshoot" in faults else command


@dataclass
class ComponentAV:
    """Perception → planner → tracker with a safety layer (emergency stop)."""

    params: dict[str, Any] = field(default_factory=dict)
    faults: list[str] = field(default_factory=list)
    name: str = "component-av"

    # its parameters ([sut] params) and their defaults
    PARAMS = {
        "cell_length": 2.5,
        "speed_unit": 2.5,
        "accel": 2.5,
        "decel": 5.0,
        "emergency_decel": 9.0,
        "stop_margin": 1.0,
        "min_gap": 1.0,
        "v_low": 2,
        "v_high": 4,
        "detect_low": 2,
        "detect_high": 5,
    }

    @classmethod
    def check_params(cls, params: dict[str, Any], case_parameters: tuple[str, ...] = ()) -> None:
        """SpecError for a parameter it does not have or a value that is not a number (the
        case's own parameters, such as ``visibility``, are the case's to check)."""
        for key, value in params.items():
            if key in case_parameters or key == "visibility":  # the run's weather: the plan's
                continue
            if key not in cls.PARAMS:
                have = ", ".join([*case_parameters, *cls.PARAMS])
                raise SpecError(f"component-av has no parameter {key!r} (parameters: {have})")
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise SpecError(f"component-av parameter {key} must be a number, not {value!r}")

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
        self._planners: dict[type, Any] = {}

    def components(self) -> dict[str, dict[str, Any]]:
        return self._last

    @staticmethod
    def supported_faults(case: str) -> tuple[str, ...]:
        """The faults that act in a case (:data:`FAULTS_BY_CASE`; none elsewhere)."""
        return FAULTS_BY_CASE.get(case, ())

    def act(self, obs: Observation) -> Command:
        """The planner of the view's type decides; its components' I/O become the step's."""
        kind = type(obs.view)
        planner = self._planners.get(kind)
        if planner is None:
            make = _PLANNERS.get(kind)
            if make is None:
                raise SimulationError(
                    f"component-av has no planner for a {kind.__name__} observation "
                    f"(it plans for {', '.join(t.__name__ for t in _PLANNERS)})"
                )
            planner = self._planners[kind] = make(self)
        command, self._last = planner.act(obs)
        return command


@dataclass
class ConflictPlanner:
    """Stop before obstacles on the path (Example 3.1), or at a stop line (Example 3.4)."""

    av: ComponentAV
    previous_speed: float | None = None
    stop_line: Any = None  # the stop-line planner, made on first use

    def act(self, obs: Observation) -> tuple[Command, dict[str, dict]]:
        av = self.av
        perception, detections, present = self._perceive(obs)
        perceived = perception["outputs"]["n_P"]
        # planner: cruise at the visibility's limit, or stop before the conflict
        limit = av.limits.get(obs.visibility, av.limits["high"]) * av.speed_unit
        ignores = "planner_ignores_pedestrians" in av.faults
        relevant = [d for d in detections if d["kind"] != "pedestrian"] if ignores else detections
        cruise = min(limit, obs.speed + av.accel * obs.dt)
        if obs.view.stop_line is not None:  # an all-way stop or a stop sign on the route
            mode, target = self._stop_line_plan(obs, relevant, cruise)
        else:
            mode, target = self._conflict_plan(obs, relevant, cruise)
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
        emergency = self._emergency(obs, target)
        command = 0.0 if emergency else target
        safety = {
            "inputs": {"target_speed": target_r},
            "outputs": {"emergency": emergency, "command": round(command, 4)},
        }
        sent = overshoot(command, av.faults)  # tracker: follow the commanded speed
        # brake: the tracker keeps to the commanded speed when the planner asks for a stop
        brake = int(stop == 1 and sent <= command + 1e-9)
        tracker = {
            "inputs": {"command": round(command, 4), "stop": stop},
            "outputs": {"speed": round(sent, 4), "brake": brake},
        }
        # the reaction to an obstacle in range, as the system-level measure of Chapter 5
        reaction = {
            "inputs": {"n_T": present, "brake": brake},
            "outputs": {"ok": 1 - present + brake},
        }
        # the pace: the weather's limit minus the speed sent, the system-level measure of speed
        pace = {
            "inputs": {"limit": limit, "speed": round(sent, 4)},
            "outputs": {"slack": round(limit - sent, 4)},
        }
        components = {
            "perception": perception,
            "planner": planner,
            "safety": safety,
            "tracker": tracker,
            "reaction": reaction,
            "pace": pace,
        }
        return Command(sent, emergency), components

    def _perceive(self, obs: Observation) -> tuple[dict, list[dict], int]:
        """Detections of obstacles on the path within the visibility's range (cells ahead);
        n_T (an obstacle, pedestrian or vehicle, on the path in range: ground truth) and n_P
        (one perceived)."""
        av, view, faults = self.av, obs.view, self.av.faults
        straight_ahead = "sensor_straight_ahead" in faults
        decelerating = self.previous_speed is not None and obs.speed < self.previous_speed - 1e-6
        self.previous_speed = obs.speed
        reach = av.ranges.get(obs.visibility, av.ranges["high"]) * av.cell
        detections = []
        present = 0
        for o in view.obstacles:
            if not o.on_path:
                continue
            d = o.heading_distance if straight_ahead else o.path_distance
            if 0 <= d <= reach:
                detections.append({"id": o.id, "kind": o.kind, "distance": round(d, 3)})
            if 0 <= o.path_distance <= reach:
                present = 1
        if decelerating and "perception_dropout" in faults:
            detections = []
        perceived = int(bool(detections))
        perception = {
            "inputs": {
                "obstacles": [o.__dict__ for o in view.obstacles],
                "visibility": obs.visibility,
                "n_T": present,
            },
            "outputs": {"detections": detections, "n_P": perceived},
        }
        return perception, detections, present

    def _emergency(self, obs: Observation, target: float) -> bool:
        """The safety layer: stop when the next conflict cannot be cleared otherwise."""
        av = self.av
        straight_ahead = "sensor_straight_ahead" in av.faults
        reach_speed = target + av.accel * obs.dt  # the fastest the car can be next step
        stopping = reach_speed**2 / (2 * av.emergency_decel) + reach_speed * obs.dt
        for o in obs.view.obstacles:
            d = o.heading_distance if straight_ahead else o.path_distance
            if o.on_path and -av.min_gap <= d <= stopping + av.min_gap:
                return True
        return False

    def _conflict_plan(self, obs: Observation, relevant: list, cruise: float) -> tuple:
        """Cruise, or brake to stand ``stop_margin`` before the conflict."""
        if not relevant:
            return "cruise", cruise
        av = self.av
        gap = obs.view.stop_position - av.margin - obs.position
        if gap <= 0.05 or obs.speed < 0.1 and gap < av.cell:
            return "stop", 0.0
        needed = obs.speed**2 / (2 * gap)
        return "stop", max(0.0, obs.speed - min(max(needed, 0.0), av.emergency_decel) * obs.dt)

    def _stop_line_plan(self, obs: Observation, relevant: list, cruise: float) -> tuple:
        """Stop at the line, yield to relevant detections, go (left_turn_planner)."""
        from avtest.sim.left_turn_planner import StopLinePlanner

        if self.stop_line is None:
            self.stop_line = StopLinePlanner(self.av.decel, self.av.margin)
        mode, target, _ = self.stop_line.plan(obs, relevant, cruise)
        return mode, target


@dataclass
class _MergePlanner:
    """Perception (the testers' predicted cells) → merge planner → tracker (Example 3.3)."""

    av: ComponentAV

    def act(self, obs: Observation) -> tuple[Command, dict[str, dict]]:
        from avtest.sim.merge_planner import plan_merge

        view: MergeView = obs.view
        plan = plan_merge(view, obs.position, obs.speed, obs.dt, self.av.min_gap)
        command = plan["target_speed"]
        sent = overshoot(lift_off(command, plan, obs.speed, self.av.faults), self.av.faults)
        components = {
            "perception": {
                "inputs": {"cell": view.cell, "lane": view.lane},
                "outputs": {
                    "testers_next": list(view.testers_next),
                    "testers_next_position": [round(p, 3) for p in view.testers_next_position],
                },
            },
            "planner": {
                "inputs": {"speed": obs.speed, "position": obs.position, "cruise": view.cruise},
                "outputs": plan,
            },
            "tracker": {
                "inputs": {"command": round(command, 4), "target_speed": plan["target_speed"]},
                "outputs": {"speed": round(sent, 4), "lane": plan["lane"]},
            },
        }
        return Command(sent, False, lane=plan["lane"]), components


@dataclass
class _RoutePlanner:
    """Perception (closures, blocked edges ahead) → route planner; SUMO keeps the speed."""

    av: ComponentAV
    planner: Any = None

    def act(self, obs: Observation) -> tuple[Command, dict[str, dict]]:
        from avtest.sim.route_planner import RoutePlanner

        if self.planner is None:
            self.planner = RoutePlanner()
        route, components = self.planner.plan(obs.view)
        return Command(None, False, route=route), components


def _intersection(av: ComponentAV) -> Any:
    from avtest.sim.intersection_planner import IntersectionPlanner

    return IntersectionPlanner(av)


_PLANNERS: dict[type, Callable[[ComponentAV], Any]] = {
    ConflictView: ConflictPlanner,
    MergeView: _MergePlanner,
    IntersectionView: _intersection,
    RouteView: _RoutePlanner,
}
