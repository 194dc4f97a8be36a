"""component-av at Alice's intersections (Section 5.4): all-way-stop arrival order, gap
acceptance for a left turn, and the emergency stop.

:class:`~avtest.sim.component_av.ComponentAV` hands an observation whose view is an
:class:`~avtest.sim.views.IntersectionView` to :class:`IntersectionPlanner`. The stack
is the one of Figs. 5.11b and 5.14, and each step it reports the inputs and outputs of its
components with the variables of the system files ``campaigns/systems/alice_four_way.toml`` and
``alice_t_junction.toml``, so that ``avtest diagnose`` (Algorithms 5.1, 5.2) can trace a
failure to a component:

* all-way stop (Case 1): ``perception`` (n_T → n_P: a car with priority perceived), ``planner``
  (n_P → turn: its turn to go), ``tracker`` (turn → v: driving into the intersection) and the
  system-level measure ``safety`` (n_T, v → safe = 1 − n_T − v);
* T junction (Case 2): ``planner`` (v_max), ``emergency`` (dist → v_safe), ``tracker``
  (v_safe, v_max → v), ``engine`` (t = 3v), ``tires`` (ω = 2t), ``lights`` (dark → lights)
  and ``safety`` (safe_v, safe_lights, safe_ω). The section's abstraction describes the
  execution of the turn, so these are reported from the step the planner commits to the turn.

Faults (the runner's ``faults``): ``perception_dropout`` loses every detection while the car
decelerates (Alice's LADARs tilted towards the ground); a car detected again is a new track
whose arrival is the time it is seen again. ``sensor_straight_ahead`` makes the emergency
stop's distance sensor measure along the heading instead of along the planned path.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from avtest.sim.sut import Command
from avtest.sim.views import IntersectionView

__all__ = ["IntersectionPlanner", "D_EMERGENCY", "STOP_TIME"]

STOP_TIME = 1.0  # seconds the car stands at its stop line before it may go
LINE_ZONE = 4.0  # metres before the stop line where the car has arrived
CRUISE = 10.0  # m/s on the approach
TURN_SPEED = 6.0  # m/s through the intersection
COMFORT_DECEL = 3.0  # m/s², braking towards the stop line
GAP_TIME = 6.0  # seconds: a car this close to the junction (in time) closes the gap
# a moving car on the through road is predicted to accelerate at up to this towards the road's
# speed limit (its arrival time is the earliest it could reach the junction)
TRAFFIC_ACCEL = 3.0  # m/s²
ROAD_SPEED = 13.9  # m/s (50 km/h)
D_EMERGENCY = 8.0  # metres the emergency stop keeps free ahead (6 m/s: 2 m braking + margin)


def earliest_arrival(distance: float, speed: float) -> float:
    """Seconds until a car ``distance`` metres before the junction at ``speed`` could reach it,
    accelerating at TRAFFIC_ACCEL up to ROAD_SPEED (never slower than it is)."""
    if distance <= 0:
        return 0.0
    v = max(speed, 0.0)
    top = max(ROAD_SPEED, v)
    t_top = (top - v) / TRAFFIC_ACCEL
    d_top = v * t_top + TRAFFIC_ACCEL * t_top**2 / 2
    if distance <= d_top:
        return (-v + (v * v + 2 * TRAFFIC_ACCEL * distance) ** 0.5) / TRAFFIC_ACCEL
    return t_top + (distance - d_top) / top


@dataclass
class IntersectionPlanner:
    """The intersection logic of one :class:`ComponentAV` (its faults and parameters)."""

    sut: Any  # the ComponentAV (faults, accel, decel, emergency_decel, stop margin)
    tracks: dict[str, dict] = field(default_factory=dict)
    arrival: float | None = None  # when the ego reached its stop line
    stood_since: float | None = None
    committed: bool = False
    previous_speed: float | None = None

    def act(self, obs) -> tuple[Any, dict[str, dict]]:
        """The command of this step and the components' inputs and outputs."""
        view: IntersectionView = obs.view
        decelerating = self.previous_speed is not None and obs.speed < self.previous_speed - 1e-6
        self.previous_speed = obs.speed
        if self.arrival is None and view.to_line <= LINE_ZONE:
            self.arrival = obs.time
        standing = obs.speed < 0.05 and 0 <= view.to_line <= LINE_ZONE
        if standing and self.stood_since is None:
            self.stood_since = obs.time
        stood = self.stood_since is not None and obs.time - self.stood_since >= STOP_TIME - 1e-9
        if view.rule == "all_way_stop":
            return self._all_way_stop(obs, view, decelerating, stood)
        return self._left_turn(obs, view, stood)

    # --- speed control -------------------------------------------------------------------------

    def _towards_line(self, obs, view: IntersectionView) -> float:
        """Cruise, braking to stand ``stop_margin`` before the stop line."""
        sut = self.sut
        gap = view.to_line - sut.margin
        reach = obs.speed + sut.accel * obs.dt
        if gap <= 0.3:
            return 0.0
        envelope = (2 * COMFORT_DECEL * gap) ** 0.5
        return max(0.0, min(CRUISE, reach, envelope))

    def _go(self, obs) -> float:
        return min(TURN_SPEED, obs.speed + self.sut.accel * obs.dt)

    # --- Case 1: the all-way stop --------------------------------------------------------------

    def _all_way_stop(self, obs, view, decelerating: bool, stood: bool):
        dropout = decelerating and "perception_dropout" in self.sut.faults
        detections = [] if dropout else [c for c in view.cars if not c.cleared]
        seen = {c.id for c in detections}
        for lost in [i for i in self.tracks if i not in seen]:
            del self.tracks[lost]  # a track not confirmed this step is lost
        for c in detections:
            t = self.tracks.setdefault(c.id, {"arrival": obs.time})
            t["inside"] = c.inside

        def has_priority(t: dict) -> bool:
            return t["inside"] or self.arrival is None or t["arrival"] < self.arrival - 1e-9

        priority = sorted(i for i, t in self.tracks.items() if has_priority(t))
        n_p = int(bool(priority))
        # planner: its turn once it has stood at the line and no car with priority is left;
        # the decision to go is final (the car commits to crossing)
        if not self.committed and stood and n_p == 0:
            self.committed = True
        turn = int(self.committed)
        speed = self._go(obs) if turn else self._towards_line(obs, view)
        v = turn  # the tracker drives into the intersection exactly when it is its turn
        n_t = int(view.truth["n_T"])
        components = {
            "perception": {
                "inputs": {"n_T": n_t, "cars": [c.__dict__ for c in view.cars]},
                "outputs": {
                    "n_P": n_p,
                    "dropout": dropout,
                    "tracks": {i: dict(t) for i, t in sorted(self.tracks.items())},
                },
            },
            "planner": {
                "inputs": {"n_P": n_p, "stood": stood, "arrival": self.arrival},
                "outputs": {"turn": turn, "priority": priority},
            },
            "tracker": {
                "inputs": {"turn": turn},
                "outputs": {"v": v, "speed": round(speed, 4)},
            },
            "safety": {"inputs": {"n_T": n_t, "v": v}, "outputs": {"safe": 1 - n_t - v}},
        }
        return Command(speed, False), components

    # --- Case 2: the left turn at the T junction -----------------------------------------------

    def _left_turn(self, obs, view, stood: bool):
        sut = self.sut
        # gap acceptance: a car in the junction, or one that reaches it within GAP_TIME
        closing = [
            c.id
            for c in view.cars
            if not c.cleared
            and (
                c.inside or (not c.waiting and earliest_arrival(c.to_junction, c.speed) < GAP_TIME)
            )
        ]
        if not self.committed and stood and not closing:
            self.committed = True
        v_max = int(self.committed)  # the planner lets the car drive the turn
        # the emergency stop: the distance sensor along the planned path, or straight ahead
        straight = "sensor_straight_ahead" in sut.faults
        measured = view.ahead_clear if straight else view.path_clear
        v_safe = int(measured > D_EMERGENCY)
        if self.committed:
            emergency = not v_safe
            speed = 0.0 if emergency else self._go(obs)
        else:
            emergency = False
            speed = self._towards_line(obs, view)
        v = int(speed > 0.0) if self.committed else 0
        if not self.committed:
            return Command(speed, False), {
                "planner": {
                    "inputs": {"closing": closing, "stood": stood},
                    "outputs": {"mode": "approach", "speed": round(speed, 4)},
                }
            }
        dist, dark = int(view.truth["dist"]), int(view.truth["dark"])
        lights = dark  # the lights controller: on when dark
        t = 3 * v  # engine torque, proportional to the commanded speed
        omega = 2 * t  # tire revolutions
        components = {
            "planner": {
                "inputs": {"closing": closing, "stood": stood},
                "outputs": {"v_max": v_max, "mode": "turn", "speed": round(speed, 4)},
            },
            "emergency": {
                "inputs": {"dist": dist, "measured": round(measured, 3), "straight": straight},
                "outputs": {"v_safe": v_safe, "emergency": emergency},
            },
            "tracker": {
                "inputs": {"v_safe": v_safe, "v_max": v_max},
                "outputs": {"v": v, "speed": round(speed, 4)},
            },
            "engine": {"inputs": {"v": v}, "outputs": {"t": t}},
            "tires": {"inputs": {"t": t}, "outputs": {"omega": omega}},
            "lights": {"inputs": {"dark": dark}, "outputs": {"lights": lights}},
            "safety": {
                "inputs": {"dark": dark, "dist": dist, "lights": lights, "v": v, "omega": omega},
                "outputs": {
                    "safe_v": v - dist + 1,
                    "safe_lights": dark - lights + 1,
                    "safe_omega": 100 - omega + 1,
                },
            },
        }
        return Command(speed, emergency), components
