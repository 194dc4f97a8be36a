"""A system under test of your own: a cautious driver for the cases with a conflict ahead.

avtest hands it an ``Observation`` every discrete step (the ego's speed and position, the step
length, the weather, and the case's view) and applies the ``Command`` it returns through SUMO's
physics. This driver supports one view, ``ConflictView`` (the pedestrian at the crosswalk, the
stop sign, the left turn's all-way stop): it cruises, brakes on a comfortable curve to stand
``margin`` metres before a conflict with an obstacle on its path, and stands at a stop line for
``stop_time`` seconds before it goes on. It reports one component, its planner, for the log.

Name it in a campaign as ``kind = "cautious_driver.py:CautiousDriver"`` (a path relative to the
campaign file, or ``package.module:CautiousDriver`` when it is importable); ``[sut] params`` are
handed to the constructor. ``examples/cautious_driver.toml`` runs it.
"""

from __future__ import annotations

import math
from typing import Any

from avtest.sim.sut import Command, Observation
from avtest.sim.views import ConflictView


class CautiousDriver:
    """Cruise, stop before conflicts, stop at stop lines."""

    name = "cautious-driver"

    def __init__(self, params: dict[str, Any], faults: list[str]):
        if faults:
            raise ValueError(f"{self.name} has no faults to inject ({', '.join(faults)})")
        self.cruise = float(params.get("cruise", 10.0))  # m/s
        self.accel = float(params.get("accel", 2.5))  # m/s²
        self.decel = float(params.get("decel", 6.0))  # m/s², the braking curve
        self.margin = float(params.get("margin", 1.0))  # metres before the stop point
        self.stop_time = float(params.get("stop_time", 1.0))  # seconds at a stop line
        self.stood = 0.0  # seconds stood at the stop line so far
        self._last: dict[str, dict] = {}

    def act(self, obs: Observation) -> Command:
        view = obs.view
        if not isinstance(view, ConflictView):
            raise TypeError(f"{self.name} drives only where there is a ConflictView")
        target = min(self.cruise, obs.speed + self.accel * obs.dt)
        reason = "cruise"
        blocked = [o for o in view.obstacles if o.on_path and o.path_distance > -1.0]
        if blocked:
            target, reason = min(target, self._towards(view.stop_position, obs)), "obstacle"
        if view.stop_line is not None and self.stood < self.stop_time:
            gap = view.stop_line - self.margin - obs.position
            if obs.speed < 0.1 and gap < 1.0:
                self.stood += obs.dt  # standing at the line
            target, reason = min(target, self._towards(view.stop_line, obs)), "stop line"
        self._last = {
            "planner": {
                "inputs": {"speed": obs.speed, "position": obs.position, "obstacles": len(blocked)},
                "outputs": {"target_speed": round(target, 4), "reason": reason},
            }
        }
        return Command(target)

    def _towards(self, point: float, obs: Observation) -> float:
        """The fastest speed from which the braking curve still stops ``margin`` before point."""
        gap = point - self.margin - obs.position - obs.speed * obs.dt / 2
        return math.sqrt(2 * self.decel * gap) if gap > 0.05 else 0.0

    def components(self) -> dict[str, dict]:
        return self._last
