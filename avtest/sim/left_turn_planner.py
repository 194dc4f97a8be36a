"""The component stack's planner at a stop line (the left turn of Example 3.4 in SUMO).

Called from :class:`avtest.sim.component_av.ConflictPlanner` when the observation's view has a
``stop_line`` (an all-way stop or a stop sign on the ego's route); every other case plans as before. The planner approaches
the line on a braking curve, comes to a full stop there (the all-way stop: it stands at least
MIN_STOP seconds), then yields while a
relevant detection (a tester in its conflict zone: the oncoming car in the junction, a pedestrian
on the crossing of its exit arm) is on its path, and turns once the path is clear (the system of
Example 3.4: wait while blocked, then turn; its guarantee ``G yield``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

__all__ = ["StopLinePlanner", "STOPPED_SPEED", "STOPPED_GAP"]

STOPPED_SPEED = 0.1  # m/s: slower than this is standing still
STOPPED_GAP = 0.5  # metres: this close to its stop point (line minus margin) it is at the line
TURN_SPEED = 5.0  # m/s: the speed limit through the junction
MIN_STOP = 1.0  # seconds: a full stop at the line lasts at least this long


@dataclass
class StopLinePlanner:
    """Approach, stop at the line, yield to detections on the path, go (mode, target speed)."""

    decel: float
    margin: float
    stopped: bool = False  # has come to a full stop at the line
    standing: float = 0.0  # seconds it has stood at the line since it stopped

    def plan(self, obs: Any, relevant: list[dict], cruise: float) -> tuple[str, float, str]:
        """(mode, target speed, reason) for this step; ``cruise``: the unconstrained target."""
        gap = obs.view.stop_line - self.margin - obs.position
        if self.stopped:
            self.standing += obs.dt
        elif obs.speed < STOPPED_SPEED and gap <= STOPPED_GAP:
            self.stopped = True
        if not self.stopped:
            if gap <= 0.0:
                return "stop", 0.0, "stop line"
            # the fastest speed v1 at the end of the step from which `decel` still stops in the
            # gap left after the step (the speed changes linearly within it):
            # v1² = 2·decel·(gap − (v0 + v1)·dt/2)
            d, dt, v0 = self.decel, obs.dt, obs.speed
            disc = (d * dt) ** 2 + 4 * (2 * d * gap - d * dt * v0)
            reach = (-d * dt + math.sqrt(disc)) / 2 if disc > 0 else 0.0
            within = 2 * gap / dt - v0  # and no further than the gap within the step
            target = max(0.0, min(cruise, reach, within))
            return ("stop" if target < cruise else "cruise"), target, "stop line"
        if relevant:
            return "stop", 0.0, "yield"
        if self.standing < MIN_STOP - 1e-9:
            return "stop", 0.0, "full stop"
        return "cruise", min(cruise, TURN_SPEED), "clear"
