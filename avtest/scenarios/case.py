"""The ``Case`` interface and the one registry of library cases.

A case is a test scenario of the thesis: its arena (Def. 3.1's variables and definitions), its
unit tests (test structures, Def. 3.3), the tester strategies it offers and the parameters a run
may tune. Every case module builds one :class:`Case` and hands it to :func:`register`; nothing
outside a case module knows a case by its name. Where a case meets a simulator is a grounding
(:mod:`avtest.sim.engine`); ``simulators`` names the simulators that ground it, and the
groundings' registry (:mod:`avtest.sim.groundings`) must agree with it (a test checks).

Adding a case: write ``avtest/scenarios/<name>.py`` with its arena, unit tests and a
``register(Case(...))`` at the end, add the module to :data:`LIBRARY`, then one grounding module
per simulator (``docs/architecture.md``).
"""

from __future__ import annotations

import random
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from importlib import import_module
from typing import Any

from avtest.contracts.arena import Arena
from avtest.contracts.structure import TestStructure
from avtest.errors import SpecError
from avtest.logic.ltl import And, Finally, Formula, conj, is_propositional, parse

__all__ = [
    "Case",
    "Parameter",
    "GameSearch",
    "register",
    "case",
    "case_names",
    "eventual_goals",
    "objective_goals",
    "ObjectiveGoals",
    "run_objective",
    "state_prop",
    "LIBRARY",
]

# the case modules of the library, in the order ``avtest`` lists them
LIBRARY = ("pedestrian", "aircraft", "lane_change", "left_turn", "alice", "route", "stop_sign")


@dataclass(frozen=True)
class Parameter:
    """A tunable parameter of a case: its default and the values it may take.

    A ``sampled`` parameter is part of the scenario: each seed of a run draws it uniformly from
    [low, high] (or from ``choices``) unless the campaign fixes it or narrows its range.
    """

    name: str
    default: Any
    low: float | None = None
    high: float | None = None
    choices: tuple = ()
    doc: str = ""
    sampled: bool = False

    def check(self, value: Any, where: str = "") -> Any:
        """The value if it is admissible, else SpecError naming the range (``where``: the
        option or key that gave it)."""
        label = where or self.name
        if self.choices:
            if value not in self.choices:
                allowed = ", ".join(map(str, self.choices))
                raise SpecError(f"{label} must be one of {allowed}, not {value!r}")
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SpecError(f"{label} must be a number, not {value!r}")
        if isinstance(self.default, int) and not isinstance(value, int):
            raise SpecError(f"{label} must be a whole number, not {value!r}")
        if (self.low is not None and value < self.low) or (
            self.high is not None and value > self.high
        ):
            raise SpecError(f"{label} must be between {self.low} and {self.high}, not {value}")
        return value

    def draw(self, rng: random.Random, given: Any = None) -> Any:
        """This parameter's value for one run: ``given`` fixed (a value) or a narrower range
        (``[low, high]``, or a list of choices), else drawn from its own range; numbers are
        rounded to the millimetre. One draw is taken from ``rng`` whatever is given, so fixing
        one parameter does not change the others' values."""
        u = rng.random()
        label = f"scenario {self.name}"
        if isinstance(given, list):
            if self.choices:
                for v in given:
                    self.check(v, label)
                return given[min(int(u * len(given)), len(given) - 1)]
            if len(given) != 2:
                raise SpecError(f"{label}: a range is [low, high], not {given!r}")
            lo, hi = (self.check(v, label) for v in given)
            if lo > hi:
                raise SpecError(f"{label}: the range [{lo}, {hi}] is empty")
            return round(lo + (hi - lo) * u, 3)
        if given is not None:
            return self.check(given, label)
        if self.choices:
            return self.choices[min(int(u * len(self.choices)), len(self.choices) - 1)]
        return round(self.low + (self.high - self.low) * u, 3)


@dataclass(frozen=True)
class GameSearch:
    """What ``avtest strategy CASE`` plays (Section 3.6): the case's game graph, the system
    model of its rollouts, its difficulty metric (Def. 3.18), and how an execution is reported.

    ``make_game(**params)`` builds the game from the case parameters named in ``parameters``;
    ``describe(game, execution, params)`` gives the execution's JSON keys; ``render(d)`` its
    text lines; ``plot(ax, d)`` draws it on a matplotlib axis.
    """

    make_game: Callable[..., Any]
    system_model: Callable
    difficulty: Callable
    describe: Callable[[Any, list, dict], dict]
    render: Callable[[dict], list[str]]
    plot: Callable[[Any, dict], None]
    parameters: tuple[str, ...] = ()


@dataclass(frozen=True)
class Case:
    """One library case: name, arena, unit tests, strategies, parameters, simulators.

    ``strategies`` maps a strategy name to the factory that builds the tester strategy; the
    factory's arguments are the case's discrete model as a grounding supplies it (its geometry,
    its game, its road network), documented by the case. The first strategy is the default.
    ``trace_arena(model)`` is the arena that judges a simulated trace (by default the case's
    arena); ``model`` is what the grounding reports of its discretization.
    """

    name: str
    title: str
    make_arena: Callable[[], Arena]
    make_units: Callable[[], dict[str, TestStructure]]
    strategies: Mapping[str, Callable[..., Any]] = field(default_factory=dict)
    parameters: Mapping[str, Parameter] = field(default_factory=dict)
    simulators: tuple[str, ...] = ()
    search: GameSearch | None = None
    judging_arena: Callable[[Any], Arena] | None = None

    @cached_property
    def arena(self) -> Arena:
        """The case's arena (Def. 3.1), built once."""
        return self.make_arena()

    @cached_property
    def units(self) -> dict[str, TestStructure]:
        """Its unit tests by name (Def. 3.3), built once."""
        return self.make_units()

    def trace_arena(self, model: Any = None) -> Arena:
        """The arena that judges a simulated trace of this case (``model``: the grounding's
        discretization, e.g. the pedestrian's cells or the lane change's track)."""
        return self.arena if self.judging_arena is None else self.judging_arena(model)

    def default_strategy(self) -> str:
        """The strategy a run uses when it names none."""
        if not self.strategies:
            raise SpecError(f"case {self.name} has no tester strategy")
        return next(iter(self.strategies))

    def strategy(self, name: str) -> Callable[..., Any]:
        """The factory of a tester strategy (SpecError naming the case's strategies)."""
        try:
            return self.strategies[name]
        except KeyError:
            have = ", ".join(self.strategies) or "none"
            raise SpecError(
                f"case {self.name} has no tester strategy {name!r} (available: {have})"
            ) from None

    def sample(self, seed: int, given: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """The scenario of one run: every sampled parameter drawn for this seed (the same seed
        gives the same values), fixed or narrowed by ``given`` (SpecError for a name the case
        does not sample, or a value out of its range)."""
        given = dict(given or {})
        sampled = {n: p for n, p in self.parameters.items() if p.sampled}
        unknown = sorted(set(given) - set(sampled))
        if unknown:
            have = ", ".join(sampled) or "none"
            raise SpecError(
                f"case {self.name} has no scenario parameter {unknown[0]!r} (it samples: {have})"
            )
        rng = random.Random(f"{self.name}/{seed}")
        return {n: p.draw(rng, given.get(n)) for n, p in sampled.items()}

    def parameter(self, name: str, value: Any = None) -> Any:
        """A parameter's value checked against its range (its default when ``value`` is None)."""
        p = self.parameters[name]
        return p.default if value is None else p.check(value)


_REGISTRY: dict[str, Case] = {}


def register(c: Case) -> Case:
    """Add a case to the library (each case module calls this once for each case it defines)."""
    if c.name in _REGISTRY and _REGISTRY[c.name] is not c:
        raise ValueError(f"two cases are named {c.name!r}")
    _REGISTRY[c.name] = c
    return c


_library_loaded = False


def _load_library() -> dict[str, Case]:
    global _library_loaded
    if not _library_loaded:  # once: a case is looked up at every run's start and end
        for module in LIBRARY:
            import_module(f"avtest.scenarios.{module}")
        _library_loaded = True
    return _REGISTRY


def case_names() -> tuple[str, ...]:
    """The names of every library case, in registration order."""
    return tuple(_load_library())


def case(name: str) -> Case:
    """The library case of that name (SpecError naming the known ones otherwise)."""
    cases = _load_library()
    if not isinstance(name, str) or name not in cases:
        raise SpecError(f"unknown case {name!r}: the library has {', '.join(cases)}")
    return cases[name]


def eventual_goals(objective: Formula | str, arena: Arena, game: str) -> list[Formula]:
    """The state formulas φ of a test objective that is a conjunction of ``F φ`` (Sec. 3.6: the
    goals a testers' game can play), expanded over the case's arena; a SpecError naming the
    ``game`` for any other objective."""
    f = parse(str(objective))
    goals = []
    for c in list(f.args) if isinstance(f, And) else [f]:
        inner = arena.expand(c.arg) if isinstance(c, Finally) else None
        if inner is None or not is_propositional(inner):
            raise SpecError(f"the {game} testers' game plays goals F φ over its states, not {c}")
        goals.append(inner)
    return goals


@dataclass(frozen=True)
class ObjectiveGoals:
    """A test objective as a testers' game plays it (Sec. 3.6): ``initial`` state formulas that
    must hold at the start, and progress propositions ``goals`` to visit, where ``after[k]``
    names the goal that must be seen before goal k counts (a chain F(φ_1 & F(φ_2 & …)); None:
    any order)."""

    initial: tuple[Formula, ...]
    goals: tuple[Formula, ...]
    after: tuple[int | None, ...]

    @property
    def ordered(self) -> bool:
        """Whether some goal waits for another (a chain)."""
        return any(a is not None for a in self.after)


def objective_goals(objective: Formula | str, arena: Arena, game: str) -> ObjectiveGoals:
    """Split a test objective, expanded over the case's arena, into what a testers' game can
    play: a conjunction of state formulas (the initial condition), ``F φ`` and chains
    ``F(φ_1 & F(φ_2 & … F φ_n))`` with every φ a state formula; a SpecError naming the
    ``game`` for any other conjunct."""
    f = parse(str(objective))
    initial: list[Formula] = []
    goals: list[Formula] = []
    after: list[int | None] = []
    for c in list(f.args) if isinstance(f, And) else [f]:
        e = arena.expand(c)
        if is_propositional(e):
            initial.append(e)
            continue
        chain = _chain(e)
        if chain is None:
            raise SpecError(
                f"the {game} testers' game plays an initial condition, goals F φ and chains "
                f"F(φ & F ψ) over its states, not {c}"
            )
        for i, phi in enumerate(chain):
            after.append(None if i == 0 else len(goals) - 1)
            goals.append(phi)
    return ObjectiveGoals(tuple(initial), tuple(goals), tuple(after))


def _chain(f: Formula) -> list[Formula] | None:
    """[φ_1, …, φ_n] of F(φ_1 & F(φ_2 & … F φ_n)) (each φ a state formula), else None."""
    if not isinstance(f, Finally):
        return None
    body = f.arg
    if is_propositional(body):
        return [body]
    parts = list(body.args) if isinstance(body, And) else [body]
    later = [x for x in parts if not is_propositional(x)]
    now = [x for x in parts if is_propositional(x)]
    if len(later) != 1 or not now:
        return None
    rest = _chain(later[0])
    if rest is None:
        return None
    return [conj(*now), *rest]


def state_prop(
    formula: Formula, labels_of: Callable[[Any, Any], dict]
) -> Callable[[Any, Any], bool]:
    """A state formula as a proposition over game states (s, t) (Sec. 3.6's progress
    propositions), through the arena valuation ``labels_of(s, t)``; memoized per valuation."""
    from avtest.logic.monitor import evaluate

    memo: dict[tuple, bool] = {}

    def prop(s: Any, t: Any) -> bool:
        valuation = labels_of(s, t)
        key = tuple(sorted(valuation.items()))
        if key not in memo:
            memo[key] = evaluate(formula, [valuation])
        return memo[key]

    return prop


def run_objective(structure: TestStructure | None) -> str | None:
    """The objective a run's testers play: its test structure's (None: the case's default
    game, e.g. the library's composition)."""
    return None if structure is None else str(structure.objective.guarantee)
