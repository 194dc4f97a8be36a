"""The systems under test a campaign can name: built-in ones, a user's class, a policy.

* ``component-av`` — :class:`avtest.sim.component_av.ComponentAV`, faults by name (:data:`FAULTS`);
* ``sumo-default`` — :class:`SumoDefault`: SUMO's own driver model, a black box;
* ``package.module:Class`` or ``path/to/file.py:Class`` — a user's own system, built with
  ``(params: dict, faults: list[str])``, implementing :class:`~avtest.sim.sut.SystemUnderTest`.

Faults of ``component-av`` (each accepted only in the cases where it acts:
:data:`avtest.sim.component_av.FAULTS_BY_CASE`):

* ``perception_dropout``: detections are lost while the car decelerates (Alice's four-way);
* ``sensor_straight_ahead``: the obstacle sensor measures along the heading, not along the
  planned path (Alice's T-junction);
* ``planner_ignores_pedestrians``: the planner does not react to pedestrians;
* ``tracker_overshoot``: the tracker drives faster than commanded;
* ``merge_lift_off``: merging slowly in front of a close follower, the tracker lifts off and
  the car cuts in (the lane change; a fault only a corner of its scenarios shows).
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from avtest.errors import SimulationError, SpecError
from avtest.sim.component_av import ComponentAV
from avtest.sim.sut import Command, Observation, SystemUnderTest

__all__ = ["FAULTS", "SumoDefault", "make_sut", "check_sut_spec", "is_own_driver"]

FAULTS = (
    "perception_dropout",
    "sensor_straight_ahead",
    "planner_ignores_pedestrians",
    "tracker_overshoot",
    "merge_lift_off",
)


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


def is_own_driver(sut: SystemUnderTest) -> bool:
    """True when the simulator's own driver model is the system (its speed limit and lane
    changes are then configured by the grounding instead of commanded each step)."""
    return isinstance(sut, SumoDefault)


def check_sut_spec(
    kind: str, faults: list[str], base: Path | None = None, case: str | None = None
) -> None:
    """Raise SpecError for an unknown SUT kind, import path, or fault name (``base``: the
    folder a relative ``file.py:Class`` is in, e.g. the campaign file's), and with ``case`` for
    a fault the system does not support in that case (a system that declares
    ``supported_faults(case)``; a user's system that does not is trusted)."""
    if kind == "sumo-default":
        if faults:
            raise SpecError("sumo-default is a black box: faults cannot be injected into it")
        return
    cls = ComponentAV if kind == "component-av" else _import(kind, base)
    if cls is ComponentAV:
        for f in faults:
            if f not in FAULTS:
                raise SpecError(f"unknown fault {f!r}: use {', '.join(FAULTS)}")
    supported = getattr(cls, "supported_faults", None)
    if case is not None and callable(supported):
        acting = tuple(supported(case))
        for f in faults:
            if f not in acting:
                raise SpecError(
                    f"fault {f!r} does not act in case {case} for {kind} "
                    f"(faults that do: {', '.join(acting) or 'none'})"
                )


def _import(path: str, base: Path | None = None) -> type:
    if ":" not in path:
        raise SpecError(
            f"unknown system under test {path!r}: use component-av, sumo-default, "
            "package.module:Class or path/to/file.py:Class"
        )
    module_name, _, attr = path.rpartition(":")
    try:
        if module_name.endswith(".py"):
            file = Path(module_name)
            if base is not None and not file.is_absolute() and (base / file).is_file():
                file = base / file
            module = _load_file(file)
        else:
            module = _import_module(module_name, base)
    except SpecError:
        raise
    except Exception as e:
        raise SpecError(
            f"cannot import {module_name} for the system under test {path}: {e}"
        ) from None
    cls = getattr(module, attr, None)
    if cls is None:
        raise SpecError(f"{module_name} has no {attr} (system under test {path})")
    return cls


def _import_module(name: str, base: Path | None) -> Any:
    """``package.module`` from the path, or else from ``base`` (the campaign file's folder),
    where a user keeps a system under test next to the campaign."""
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as e:
        top = name.split(".")[0]
        if base is None or e.name != top:
            raise
        if not ((base / f"{top}.py").is_file() or (base / top / "__init__.py").is_file()):
            raise
    sys.path.insert(0, str(base.resolve()))
    return importlib.import_module(name)


def _load_file(file: Path) -> Any:
    """A user's module from its file (once per process: a class keeps its identity)."""
    file = file.resolve()
    if not file.is_file():
        raise SpecError(f"system under test: no file {file}")
    name = f"avtest_user_{abs(hash(str(file)))}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, file)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def make_sut(
    kind: str, params: dict[str, Any], faults: list[str], base: Path | None = None
) -> SystemUnderTest:
    """Build the system under test named in a campaign's [sut] (``base``: see
    :func:`check_sut_spec`)."""
    check_sut_spec(kind, faults, base)
    if kind == "component-av":
        return ComponentAV(dict(params), list(faults))
    if kind == "sumo-default":
        return SumoDefault(dict(params), [])
    sut = _import(kind, base)(dict(params), list(faults))
    if not isinstance(sut, SystemUnderTest):
        raise SimulationError(f"{kind} does not implement act(obs) and components()")
    return sut
