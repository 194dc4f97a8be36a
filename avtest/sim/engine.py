"""The run engine: one loop for every (case, simulator), and the ``Grounding`` interface.

A *grounding* is where a library case (:mod:`avtest.scenarios`) meets a simulator: it places
the actors on the road from its geometry, reads the discrete state and the propositions from the
continuous state every step, lets the tester strategy decide, applies the tester's and the
system's commands through the simulator's own dynamics, and says when the run is done. The
engine does the rest, the same way for every case (DESIGN.md, "The case seam")::

    open the simulator → start (actors, strategy; the meta message)
    every discrete step k:
        observe (state, labels, the tester's decision, the SUT's observation)
        → the SUT acts → log the step and the SUT's components
        → finished? → apply (tester and SUT commands) and advance the simulator

and the verdict is judged on the labels of that trace with the case's arena
(:meth:`avtest.scenarios.case.Case.trace_arena`). A grounding subclasses :class:`Grounding`
(or a simulator's base, :class:`avtest.sim.sumo.common.SumoGrounding`) and overrides
``session``, ``start``, ``observe`` and ``apply``; :mod:`avtest.sim.groundings` registers it.
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from avtest.contracts.arena import Arena
from avtest.scenarios import Case, case
from avtest.sim.sut import Command, Observation, SystemUnderTest

__all__ = ["Grounding", "RunSetup", "Step", "RunResult", "run_grounding"]


@dataclass
class RunSetup:
    """What one run is: the system under test, the seed, the tester strategy's name, the
    weather, the network (SUMO: a ``.net.xml`` or a network folder), the grounding's own options (its keyword arguments:
    e.g. ``rollouts``, ``max_steps``, ``render``), the scenario parameters the campaign fixes
    or narrows (the rest each seed samples: :meth:`avtest.scenarios.case.Case.sample`), the
    run's test structure (``avtest.contracts.structure.TestStructure``) and the place on the
    network (:mod:`avtest.sim.sumo.places`)."""

    sut: SystemUnderTest
    seed: int
    strategy: str | None = None
    visibility: str = "high"
    network: Path | None = None
    options: dict[str, Any] = field(default_factory=dict)
    scenario: dict[str, Any] = field(default_factory=dict)
    structure: Any = None  # the run's test structure (a tester synthesized from it reads it)
    place: Any = None  # the place on the network: a Place, its id, or None (its first usable)


@dataclass
class Step:
    """One observed discrete step: the labels the monitors judge, the SUT's observation (None:
    the SUT does not act at this step), the step message's other fields, the simulation time,
    and whatever the grounding keeps for ``finished`` and ``apply``."""

    labels: dict[str, Any]
    observation: Observation | None
    record: dict[str, Any]
    time: float
    state: dict[str, Any] = field(default_factory=dict)


@dataclass
class RunResult:
    """A run's discrete trace, the arena that judges it, what the simulator reported (events
    such as collisions, rendered frames), the seconds spent synthesizing the strategy and the
    scenario it ran (the sampled parameters)."""

    trace: list[dict]
    arena: Arena
    events: list[str] = field(default_factory=list)
    frames: list[Any] = field(default_factory=list)
    synthesis_seconds: float = 0.0
    scenario: dict[str, Any] = field(default_factory=dict)


class Grounding(ABC):
    """One case on one simulator. Subclasses set ``case`` and ``simulator`` and override
    :meth:`session`, :meth:`start`, :meth:`observe` and :meth:`apply` (and :meth:`finished`,
    :meth:`model` where they need to)."""

    case: str = ""  # the library case it grounds
    simulator: str = ""  # "sumo" | "highway-env"
    network: str | None = None  # the shipped network it runs on (SUMO)
    max_steps: int = 200
    dt: float = 0.25  # seconds per discrete step

    def __init__(self, setup: RunSetup):
        self.setup = setup
        self.sut = setup.sut
        self.options = dict(setup.options)
        self.max_steps = int(self.options.pop("max_steps", self.max_steps))
        self.strategy_name = setup.strategy or self.library_case.default_strategy()
        self.library_case.strategy(self.strategy_name)  # SpecError for an unknown one
        # the scenario of this run: the case's sampled parameters for this seed
        self.scenario = self.library_case.sample(setup.seed, self.scenario_given())
        self.events: list[str] = []
        self.frames: list[Any] = []
        self.synthesis_seconds = 0.0

    def scenario_given(self) -> dict[str, Any]:
        """The scenario parameters fixed or narrowed for this run (default: the campaign's;
        a grounding on a place narrows them to what fits there)."""
        return self.setup.scenario

    @property
    def library_case(self) -> Case:
        """The scenario this grounds (:func:`avtest.scenarios.case`)."""
        return case(self.case)

    @abstractmethod
    def session(self) -> AbstractContextManager:
        """The simulator, opened for this run (a context manager that always closes it)."""

    @abstractmethod
    def start(self, sim: Any) -> dict:
        """Place the actors and build the tester strategy; the meta message's case keys
        (``grounding``, ``strategy``, …)."""

    @abstractmethod
    def observe(self, sim: Any, k: int) -> Step | None:
        """Read step k from the simulator and let the tester decide; None: the run is over."""

    @abstractmethod
    def apply(self, sim: Any, step: Step, command: Command | None) -> None:
        """Apply the tester's decision and the SUT's command, and advance one discrete step."""

    def finished(self, step: Step) -> bool:
        """True when the run ends after this logged step (default: never before max_steps)."""
        return False

    def annotate(self, sim: Any, step: Step) -> Step:
        """What the simulator itself reports about the step, added to every case's labels and
        record (default: nothing; SUMO: its collision reports)."""
        return step

    def meta(self, sim: Any) -> dict:
        """Meta keys of the simulator (network, backend, versions)."""
        return {}

    def model(self) -> Any:
        """The discretization the case's trace arena needs (default: none)."""
        return None

    def road(self) -> tuple[list, list] | None:
        """The road of the run's scene (:func:`avtest.logs.foxglove.road_update`: lanes as
        (shape, width, kind), junction areas as polygons); None: the simulator draws none."""
        return None

    def actors(self, step: Step) -> list:
        """The actors of a step for the run's scene (:class:`avtest.logs.foxglove.Actor`), the
        system first: every ``x``/``y`` of the record's ``sut`` and ``testers`` (a record with an
        ``edge`` and no ``lane`` is a pedestrian), heading from its ``angle`` (SUMO's degrees
        clockwise from north) or from its motion since the last step."""
        from avtest.logs.foxglove import Actor

        found = []
        record = step.record
        last = self.__dict__.setdefault("_last_poses", {})
        testers = record.get("testers") or {}
        for name, state in (("sut", record.get("sut")), *testers.items()):
            if not isinstance(state, dict) or "x" not in state:
                continue
            x, y = state["x"], state["y"]
            if name == "sut" and state is record.get("sut"):
                kind = "sut"
            else:
                kind = "pedestrian" if "edge" in state and "lane" not in state else "car"
            angle = state.get("angle")
            if angle is not None:
                heading = math.radians(90.0 - angle)
            else:
                px, py, heading = last.get(name, (x, y, 0.0))
                if abs(x - px) + abs(y - py) > 0.01:
                    heading = math.atan2(y - py, x - px)
                last[name] = (x, y, heading)
            found.append(Actor(name, kind, x, y, heading))
        return found

    @classmethod
    def robustness(cls, meta: dict, steps: list[dict]) -> dict | None:
        """How close a run came to violating a guarantee of the system, from its logged
        geometry (``meta``: the log's meta message, ``steps``: its step messages): ``value``
        (metres; negative: violated), the ``guarantee`` it measures, ``step`` where the
        minimum is; None when the case has no such measure or the run never tested it."""
        return None

    @classmethod
    def difficulty(cls, meta: dict, steps: list[dict]) -> float | None:
        """The case's difficulty metric (Def. 3.18) of the logged run's discrete execution
        (higher: harder); None when the case has none."""
        return None


def _ticker(clock: dict[str, float] | None) -> Callable[[str], None]:
    """``tick(part)``: add the seconds since the last tick to ``clock[part]`` (nothing without
    a clock)."""
    if clock is None:
        return lambda part: None
    last = [time.perf_counter()]

    def tick(part: str) -> None:
        now = time.perf_counter()
        clock[part] = clock.get(part, 0.0) + now - last[0]
        last[0] = now

    return tick


def run_grounding(
    grounding: Grounding, writer: Any, clock: dict[str, float] | None = None
) -> RunResult:
    """One run (the loop of the module docstring): every step logged to ``writer`` (``meta``,
    ``step``, ``component``), the discrete trace and the arena that judges it returned.
    ``clock``: where the run's time goes, in seconds per part (``simulator``: starting,
    stepping and closing the simulation with the testers' and system's commands; ``observe``;
    ``sut``: the system under test deciding; ``log``: every message of the run, and the arena
    that will judge it), for benches."""
    sut = grounding.sut
    trace: list[dict] = []
    tick = _ticker(clock)
    with grounding.session() as sim:
        meta = grounding.start(sim)
        tick("simulator")
        arena, scene, domains = _begin_log(grounding, writer, sim, meta)
        tick("log")
        for k in range(grounding.max_steps):
            step = grounding.observe(sim, k)
            if step is None:
                break
            step = grounding.annotate(sim, step)
            tick("observe")
            command = sut.act(step.observation) if step.observation is not None else None
            tick("sut")
            stamp = round(step.time, 6)
            writer.step(
                {
                    "k": k,
                    "time": stamp,
                    **step.record,
                    "labels": step.labels,
                    "command": None if command is None else command.to_json(),
                }
            )
            if command is not None:
                writer.components(k, stamp, sut.components())
            if scene is not None:
                scene(k, stamp, grounding.actors(step), step.labels, domains)
            trace.append(step.labels)
            tick("log")
            if grounding.finished(step):
                break
            grounding.apply(sim, step, command)
            tick("simulator")
        tick("observe")
    tick("simulator")
    return RunResult(
        trace,
        arena,
        grounding.events,
        grounding.frames,
        grounding.synthesis_seconds,
        grounding.scenario,
    )


def _begin_log(grounding: Grounding, writer: Any, sim: Any, meta: dict) -> tuple:
    """The run log's meta message and, for a writer of a watchable log (Foxglove), the road;
    the arena that judges the trace, the writer's ``scene`` (None: it draws none) and the
    named values of the arena's variables."""
    writer.meta(
        {
            "case": grounding.case,
            "simulator": grounding.simulator,
            "seed": grounding.setup.seed,
            "sut": grounding.sut.name,
            "scenario": grounding.scenario,
            **grounding.meta(sim),
            **meta,
        }
    )
    arena = grounding.library_case.trace_arena(grounding.model())
    scene = getattr(writer, "scene", None)
    domains: dict[str, tuple] = {}
    if scene is not None:
        road = grounding.road()
        if road is not None:
            writer.road(*road)
        domains = _named_values(arena)
    return arena, scene, domains


def _named_values(arena: Arena) -> dict[str, tuple]:
    """Each variable of the arena with named values (an enumeration): its values."""
    from avtest.contracts.arena import Enum

    return {name: d.values() for name, d in arena.variables.items() if isinstance(d, Enum)}
