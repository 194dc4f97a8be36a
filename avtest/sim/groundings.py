"""The groundings' registry: which (case, simulator) pairs can run, and the class of each.

Each grounding module defines one :class:`~avtest.sim.engine.Grounding` subclass per case it
grounds and registers it with :func:`register`; :data:`MODULES` lists the grounding modules of
each simulator (imported on first use, so a SUMO campaign never loads highway-env). Adding a
grounding: write the module, add it to :data:`MODULES` (``docs/architecture.md``).
"""

from __future__ import annotations

from importlib import import_module
from pathlib import Path
from typing import Any

from avtest.errors import SpecError
from avtest.sim.engine import Grounding, RunResult, RunSetup, run_grounding
from avtest.sim.sut import SystemUnderTest

__all__ = ["MODULES", "SIMULATORS", "register", "grounding_class", "grounded_cases", "run_case"]

# simulator -> its grounding modules
MODULES: dict[str, tuple[str, ...]] = {
    "sumo": (
        "avtest.sim.sumo.pedestrian",
        "avtest.sim.sumo.lane_change",
        "avtest.sim.sumo.left_turn",
        "avtest.sim.sumo.alice",
        "avtest.sim.sumo.route",
        "avtest.sim.sumo.stop_sign",
    ),
    "highway-env": (
        "avtest.sim.highway.lane_change",
        "avtest.sim.highway.left_turn",
    ),
}
SIMULATORS = tuple(MODULES)

_REGISTRY: dict[tuple[str, str], type[Grounding]] = {}
_LOADED: set[str] = set()


def register(cls: type[Grounding]) -> type[Grounding]:
    """Class decorator: the grounding of ``cls.case`` on ``cls.simulator``."""
    key = (cls.case, cls.simulator)
    if key in _REGISTRY and _REGISTRY[key] is not cls:
        raise ValueError(f"two groundings of {cls.case} on {cls.simulator}")
    _REGISTRY[key] = cls
    return cls


def _load(simulator: str) -> None:
    if simulator not in MODULES:
        raise SpecError(f"unknown simulator {simulator!r}: use {', '.join(SIMULATORS)}")
    if simulator not in _LOADED:
        for module in MODULES[simulator]:
            import_module(module)
        _LOADED.add(simulator)


def grounded_cases(simulator: str) -> tuple[str, ...]:
    """The cases that can run on a simulator."""
    _load(simulator)
    return tuple(c for c, s in _REGISTRY if s == simulator)


def grounding_class(case: str, simulator: str) -> type[Grounding]:
    """The grounding of a case on a simulator (SpecError naming the cases it has otherwise)."""
    _load(simulator)
    cls = _REGISTRY.get((case, simulator))
    if cls is None:
        raise SpecError(
            f"case {case} cannot run in {simulator} "
            f"(available: {', '.join(grounded_cases(simulator))})"
        )
    return cls


def run_case(
    case: str,
    sut: SystemUnderTest,
    seed: int,
    writer: Any,
    simulator: str = "sumo",
    strategy: str | None = None,
    visibility: str = "high",
    network: Path | None = None,
    structure: Any = None,
    scenario: dict[str, Any] | None = None,
    place: str | None = None,
    clock: dict[str, float] | None = None,
    **options: Any,
) -> RunResult:
    """One run of a case on a simulator (its shipped network unless ``network`` names a
    folder; ``structure``: the run's test structure, for testers synthesized from it;
    ``scenario``: parameters fixed or narrowed, the rest drawn for the seed; ``place``: where on
    the network, by its id, else its first usable place; ``clock``: where the run's time goes,
    see :func:`~avtest.sim.engine.run_grounding`); ``options`` are the grounding's own (e.g.
    ``max_steps``, ``rollouts``)."""
    cls = grounding_class(case, simulator)
    if network is None and cls.network is not None:
        from avtest.sim.networks import network_path

        network = network_path(cls.network).parent
    setup = RunSetup(
        sut, seed, strategy, visibility, network, options, dict(scenario or {}), structure, place
    )
    return run_grounding(cls(setup), writer, clock)
