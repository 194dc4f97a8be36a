"""The system-under-test interface: what a car being tested sees and what it answers.

Every discrete step of a run, the engine (:mod:`avtest.sim.engine`) hands the system an
:class:`Observation` — the ego's own state, common to every case and simulator, plus one typed
*view* defined by the case's grounding (:mod:`avtest.sim.views`) — and applies the
:class:`Command` it returns through the simulator's physics. A system implements two methods:

* ``act(observation) -> Command``;
* ``components() -> {name: {"inputs": {...}, "outputs": {...}}}``: what each of its components
  read and wrote at the last step, logged as ``/avtest/component/<name>`` for the diagnostics
  of Chapter 5 (an empty dict for a black box).

A system reads the views it supports and may ignore the others (``isinstance(obs.view,
ConflictView)``); a view it does not know is not an error until it has to act on it.
``examples/cautious_driver.py`` is a complete one, run by the tests; the README section "Your own
system under test" says how a campaign names it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

__all__ = ["Observation", "Command", "SystemUnderTest"]


@dataclass(frozen=True)
class Observation:
    """What the simulator reports to the system at one discrete step: the ego's own state and
    the case's view (ground truth of the simulator; the system's perception may lose it)."""

    k: int  # the discrete step
    time: float  # simulation seconds
    speed: float  # m/s
    position: float  # metres along the ego's route
    dt: float  # seconds per discrete step
    visibility: str  # the run's weather: "low" or "high"
    view: Any = None  # the case's view (avtest.sim.views), None when it has none


@dataclass(frozen=True)
class Command:
    """What the system asks for this step; a field left None is left to the simulator.

    ``speed``: the speed at the end of the step (m/s; None: the simulator's own driver keeps
    control); ``emergency``: the safety layer's emergency stop; ``lane``: the lane to drive in
    (the lane change: 1 top lane, 2 target lane); ``route``: the edges to drive (the route
    tests); ``action``: a discrete action of a highway-env policy.
    """

    speed: float | None
    emergency: bool = False
    lane: int | None = None
    route: tuple[str, ...] | None = None
    action: int | None = None

    def to_json(self) -> dict:
        """The fields that are set, for the step message (``speed`` and ``emergency`` always)."""
        out: dict[str, Any] = {"speed": self.speed, "emergency": self.emergency}
        for key in ("lane", "route", "action"):
            value = getattr(self, key)
            if value is not None:
                out[key] = list(value) if key == "route" else value
        return out


@runtime_checkable
class SystemUnderTest(Protocol):
    """The car being tested."""

    name: str

    def act(self, obs: Observation) -> Command: ...

    def components(self) -> dict[str, dict[str, Any]]: ...
