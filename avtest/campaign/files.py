"""Campaign files: loading and validating every key before anything runs.

A campaign file (TOML, DESIGN.md) names its tests in ``[tests]``: a library case's unit
(``{ case = "pedestrian", unit = "t1" }``), inline contracts over a case's arena
(``{ arena = "pedestrian", objective = {…}, system = {…} }``), or a structure derived from other
tests (``{ compose = ["t2", "t3"] }``, ``{ split = ["t", "t1"], kind = "both" }``). Every error
names the file and line: ``error: campaigns/x.toml:12: …``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from avtest.campaign.samplers import SAMPLERS
from avtest.contracts.algebra import Contract
from avtest.contracts.arena import Arena
from avtest.contracts.structure import KINDS, TestStructure, temporal_constraint_refinement
from avtest.errors import AvtestError, CampaignError, SpecError
from avtest.scenarios import case, case_names
from avtest.tomlfile import read_toml

__all__ = ["CampaignFile", "LoadedTest", "RunSpec", "load_campaign", "STRATEGIES"]

STRATEGIES = ("rule", "flow", "agent", "mcts")
_TOP_KEYS = {"campaign", "sut", "tests", "run", "scenario", "plan", "search"}
_SEARCH_KEYS = {"method", "budget", "batch", "seed", "objective", "parameters"}
SEARCH_METHODS = tuple(SAMPLERS)  # random, cross-entropy, bayes
MAX_BUDGET = 10_000
_PLAN_KEYS = {"cost", "unit_cost", "merge_cost"}  # what `avtest plan` reads (costs of a run)
_CAMPAIGN_KEYS = {"name", "network", "place", "seeds", "description", "quick"}
_SUT_KEYS = {"kind", "faults", "params", "system"}
_RUN_KEYS = {
    "compose",
    "test",
    "split",
    "kind",
    "strategy",
    "faults",
    "seeds",
    "name",
    "sut",
    "scenario",
    "network",
    "place",
}


@dataclass
class LoadedTest:
    """A test of the campaign: its structure, the arena it is read over, how it was made."""

    id: str
    structure: TestStructure
    arena: Arena
    source: str  # "case", "inline", "compose", "split"
    notes: list[str] = field(default_factory=list)
    unrefined: TestStructure | None = None  # before Proposition 3.3, for compose
    line: int | None = None
    parts: tuple[str, ...] = ()  # the tests it is made of (compose, split)
    temporal_constraints: bool = True  # compose: Proposition 3.3 applied where it must be


@dataclass
class RunSpec:
    """One ``[[run]]`` entry (executed by the runner; checked here)."""

    index: int
    line: int | None
    spec: dict[str, Any]


@dataclass
class CampaignFile:
    """A loaded, validated campaign file."""

    path: Path
    name: str
    tests: dict[str, LoadedTest]
    runs: list[RunSpec]
    settings: dict[str, Any]
    sut: dict[str, Any]
    lines: Any = None

    def line(self, *path: Any) -> int | None:
        """The line of a key (table, key, …) in the file, if it is there."""
        return None if self.lines is None else self.lines.of(*path)

    def test(self, test_id: str) -> LoadedTest:
        """The test with that id (CampaignError naming the known ids otherwise)."""
        if test_id not in self.tests:
            known = ", ".join(self.tests) or "none"
            raise CampaignError(f"no test {test_id!r} in this campaign (tests: {known})", self.path)
        return self.tests[test_id]


def load_campaign(path: str | Path) -> CampaignFile:
    """Load and validate a campaign file; every error is a CampaignError with file and line."""
    p = Path(path)
    data, _, lines = read_toml(p, "campaign file")

    def fail(message: str, *where) -> CampaignError:
        return CampaignError(message, p, lines.of(*where))

    for key in data:
        if key not in _TOP_KEYS:
            raise fail(f"unknown table [{key}]: a campaign has {', '.join(sorted(_TOP_KEYS))}", key)
    settings = _table(data.get("campaign", {}), "campaign", _CAMPAIGN_KEYS, fail)
    name = settings.get("name", p.stem)
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise fail(
            f"[campaign] name {name!r} must be a folder name: letters, digits, '_', '-', '.' "
            "(the results go to results/<name>/)",
            "campaign",
            "name",
        )
    problem = _seeds_problem(settings.get("seeds", [1]))
    if problem:
        raise fail(f"[campaign] seeds {problem}", "campaign", "seeds")
    if "network" in settings and not (isinstance(settings["network"], str) and settings["network"]):
        raise fail(
            "[campaign] network must be a shipped network's name or a .net.xml path",
            "campaign",
            "network",
        )
    if "place" in settings and place_problem(settings["place"]):
        raise fail(f"[campaign] place {place_problem(settings['place'])}", "campaign", "place")
    if not isinstance(settings.get("quick", False), bool):
        raise fail("[campaign] quick must be true or false", "campaign", "quick")
    sut = _table(data.get("sut", {}), "sut", _SUT_KEYS, fail)
    if "faults" in sut and not (
        isinstance(sut["faults"], list) and all(isinstance(f, str) for f in sut["faults"])
    ):
        raise fail("[sut] faults must be a list of fault names", "sut", "faults")
    for key in ("kind", "system"):
        if key in sut and not (isinstance(sut[key], str) and sut[key]):
            raise fail(f"[sut] {key} must be a string", "sut", key)
    if "params" in sut and not isinstance(sut["params"], dict):
        raise fail('[sut] params must be a table such as { visibility = "high" }', "sut", "params")

    scenario = data.get("scenario", {})
    if not isinstance(scenario, dict):
        raise fail("[scenario] must be a table of parameter = value or [low, high]", "scenario")
    settings = {**settings, "scenario": scenario}

    raw_tests = data.get("tests", {})
    if not isinstance(raw_tests, dict):
        raise fail("[tests] must be a table of tests", "tests")
    tests: dict[str, LoadedTest] = {}
    pending = dict(raw_tests)
    # derived tests may refer to tests defined later: resolve in dependency order
    progress = True
    while pending and progress:
        progress = False
        for tid in list(pending):
            spec = pending[tid]
            line = lines.of("tests", tid)
            if not isinstance(spec, dict):
                raise fail(
                    f'test {tid!r} must be an inline table such as {{ case = "pedestrian", unit = "t1" }}',
                    "tests",
                    tid,
                )
            deps = _dependencies(spec)
            missing = [d for d in deps if d not in tests and d not in pending]
            if missing:
                raise fail(f"test {tid!r} refers to unknown test {missing[0]!r}", "tests", tid)
            if any(d in pending for d in deps):
                continue
            try:
                tests[tid] = _load_test(tid, spec, tests, line)
            except CampaignError:
                raise
            except AvtestError as e:
                raise CampaignError(f"test {tid!r}: {e.one_line()}", p, line) from None
            del pending[tid]
            progress = True
    if pending:
        tid = sorted(pending)[0]
        raise fail(f"test {tid!r} is part of a cycle of derived tests", "tests", tid)

    settings["plan"] = _plan_costs(data.get("plan", {}), tests, fail)
    if "search" in data:
        settings["search"] = _search(data["search"], fail)

    runs_raw = data.get("run", [])
    if not isinstance(runs_raw, list):
        raise fail("[[run]] entries must be an array of tables", "run")
    runs: list[RunSpec] = []
    for i, spec in enumerate(runs_raw):
        line = lines.of("run", i)
        _check_run(
            spec,
            tests,
            lambda msg, key=None, i=i: CampaignError(
                msg, p, lines.of("run", i, key) if key else lines.of("run", i)
            ),
        )
        runs.append(RunSpec(i, line, spec))
    return CampaignFile(p, name, tests, runs, settings, sut, lines)


_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
MAX_SEED = 2**31 - 1  # SUMO's seeds are 32-bit signed integers
SEED_STRIDE = 1000  # run i of a [search] with seed s has SUMO seed SEED_STRIDE * s + i


def _seeds_problem(seeds: Any) -> str | None:
    """Why a seeds value is not a non-empty list of integers 0 … 2^31 - 1 (None: it is)."""
    if not isinstance(seeds, list) or not seeds:
        return "must be a non-empty list of integers, e.g. [1, 2, 3]"
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int):
            return f"must be integers, not {s!r}"
        if not 0 <= s <= MAX_SEED:
            return f"must be between 0 and {MAX_SEED}, not {s}"
    return None


def _table(table: Any, name: str, keys: set[str], fail) -> dict[str, Any]:
    """A top-level table of the file, checked: a table, and only the keys it has."""
    if not isinstance(table, dict):
        raise fail(f"[{name}] must be a table", name)
    for key in table:
        if key not in keys:
            raise fail(f"unknown key {key!r} in [{name}]: use {', '.join(sorted(keys))}", name, key)
    return table


def _plan_costs(plan: Any, tests: dict[str, LoadedTest], fail) -> dict[str, Any]:
    """``[plan]``: ``cost`` (a run's cost per case, default 1), ``unit_cost`` (what each unit
    test adds to the run it is in, default 0), numbers ≥ 0 keyed by case names and test ids, and
    ``merge_cost`` (a number ≥ 0, default 0: what each unit beyond the first adds to a run, the
    price of a harder composed test)."""
    _table(plan, "plan", _PLAN_KEYS, fail)
    out: dict[str, Any] = {}
    merge = plan.get("merge_cost", 0.0)
    if (
        isinstance(merge, bool)
        or not isinstance(merge, (int, float))
        or not 0 <= merge < float("inf")
    ):
        raise fail(
            f"[plan] merge_cost must be a finite number >= 0, not {merge!r}", "plan", "merge_cost"
        )
    out["merge_cost"] = float(merge)
    for key, known, what in (
        ("cost", set(case_names()), "case"),
        ("unit_cost", set(tests), "test"),
    ):
        table = plan.get(key, {})
        if not isinstance(table, dict):
            raise fail(f"[plan] {key} must be a table of {what} = number", "plan", key)
        for name, value in table.items():
            if name not in known:
                raise fail(
                    f"[plan] {key}: unknown {what} {name!r} ({what}s: {', '.join(sorted(known))})",
                    "plan",
                    key,
                )
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not 0 <= value < float("inf")
            ):
                raise fail(
                    f"[plan] {key} {name} must be a finite number >= 0, not {value!r}", "plan", key
                )
        out[key] = {name: float(v) for name, v in table.items()}
    return out


def _search(search: Any, fail) -> dict[str, Any]:
    """``[search]`` (avtest.campaign.search): its keys, types and ranges; the case-dependent
    checks (parameter names, their ranges, the objective) come when the run is planned."""
    _table(search, "search", _SEARCH_KEYS, fail)
    method = search.get("method", "cross-entropy")
    if method not in SEARCH_METHODS:
        raise fail(
            f"[search] method {method!r}: use {', '.join(SEARCH_METHODS)}", "search", "method"
        )

    def whole(key: str, default: int, low: int, high: int) -> int:
        v = search.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or not low <= v <= high:
            raise fail(
                f"[search] {key} must be a whole number from {low} to {high}, not {v!r}",
                "search",
                key,
            )
        return v

    budget = whole("budget", 20, 1, MAX_BUDGET)
    batch = whole("batch", 4, 1, budget)
    seed = whole("seed", 1, 0, (MAX_SEED - budget) // SEED_STRIDE)
    objective = search.get("objective", "robustness")
    if objective not in ("robustness", "difficulty"):
        raise fail(
            f"[search] objective {objective!r}: use robustness or difficulty",
            "search",
            "objective",
        )
    parameters = search.get("parameters")
    if not isinstance(parameters, dict) or not parameters:
        raise fail(
            "[search] parameters must be a table of name = [low, high], e.g. "
            "{ cruise = [6.0, 7.5] }",
            *(("search", "parameters") if "parameters" in search else ("search",)),
        )
    ranges: dict[str, tuple[float, float]] = {}
    for name, r in parameters.items():
        ok = (
            isinstance(r, list)
            and len(r) == 2
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in r)
            and all(float("-inf") < x < float("inf") for x in r)
        )
        if not ok or not r[0] < r[1]:
            raise fail(
                f"[search] parameters {name}: a range [low, high] of numbers with low < high, "
                f"not {r!r}",
                "search",
                "parameters",
            )
        ranges[name] = (float(r[0]), float(r[1]))
    return {
        "method": method,
        "budget": budget,
        "batch": batch,
        "seed": seed,
        "objective": objective,
        "parameters": ranges,
    }


def _dependencies(spec: dict) -> list[str]:
    deps: list[str] = []
    for key in ("compose", "split"):
        v = spec.get(key)
        if isinstance(v, list):
            deps.extend(x for x in v if isinstance(x, str))
    return deps


def _contract(spec: Any, what: str) -> Contract:
    if not isinstance(spec, dict):
        raise SpecError(f'{what} must be a table {{ assume = "…", guarantee = "…" }}')
    extra = set(spec) - {"assume", "guarantee"}
    if extra:
        raise SpecError(f"unknown key {sorted(extra)[0]!r} in {what}: use assume and guarantee")
    for k in ("assume", "guarantee"):
        if k in spec and not isinstance(spec[k], str):
            raise SpecError(f"{what}.{k} must be a formula in quotes")
    return Contract(spec.get("assume", "true"), spec.get("guarantee", "true"))


def _load_test(tid: str, spec: dict, done: dict[str, LoadedTest], line: int | None) -> LoadedTest:
    kinds = [k for k in ("case", "arena", "compose", "split") if k in spec]
    if len(kinds) != 1:
        raise SpecError(
            "a test is one of { case, unit }, { arena, objective, system }, { compose = [...] } "
            "or { split = [t, t1], kind }"
        )
    kind = kinds[0]
    if kind == "case":
        _only(spec, {"case", "unit"})
        c = case(_text(spec, "case"))
        unit = _text(spec, "unit")
        if unit not in c.units:
            raise SpecError(f"case {c.name} has no unit {unit!r} (units: {', '.join(c.units)})")
        s = c.units[unit]
        return LoadedTest(
            tid, TestStructure(s.objective, s.system, tid), c.arena, "case", line=line
        )
    if kind == "arena":
        _only(spec, {"arena", "objective", "system"})
        name = _text(spec, "arena")
        if name not in case_names():
            raise SpecError(
                f"unknown arena {name!r}: use the arena of a case ({', '.join(case_names())})"
            )
        arena = case(name).arena
        obj = _contract(spec.get("objective", {}), "objective")
        sys_ = _contract(spec.get("system", {}), "system")
        for f in (obj.assume, obj.guarantee, sys_.assume, sys_.guarantee):
            arena.expand(f)  # every name must be in the arena
        return LoadedTest(tid, TestStructure(obj, sys_, tid), arena, "inline", line=line)
    if kind == "compose":
        _only(spec, {"compose", "temporal_constraints"})
        _flag(spec, "temporal_constraints")
        ids = spec["compose"]
        if not isinstance(ids, list) or len(ids) < 2 or not all(isinstance(x, str) for x in ids):
            raise SpecError("compose needs a list of at least two test ids")
        parts = [done[x] for x in ids]
        arena = _same_arena(parts)
        composed = parts[0].structure
        for t in parts[1:]:
            composed = composed.compose(t.structure)
        composed = TestStructure(composed.objective, composed.system, tid)
        notes: list[str] = []
        unrefined = None
        if spec.get("temporal_constraints", True):
            refined, notes = temporal_constraint_refinement(
                composed, [t.structure for t in parts], arena
            )
            if notes:
                unrefined, composed = (
                    composed,
                    TestStructure(refined.objective, refined.system, tid),
                )
        return LoadedTest(
            tid,
            composed,
            arena,
            "compose",
            notes,
            unrefined,
            line,
            tuple(ids),
            bool(spec.get("temporal_constraints", True)),
        )
    _only(spec, {"split", "kind", "refine"})
    _flag(spec, "refine")
    ids = spec["split"]
    if not isinstance(ids, list) or len(ids) != 2 or not all(isinstance(x, str) for x in ids):
        raise SpecError("split needs two test ids: [test, unit]")
    k = spec.get("kind", "both")
    if k not in KINDS:
        raise SpecError(f"unknown split kind {k!r}: use one of {', '.join(KINDS)}")
    whole, unit = done[ids[0]], done[ids[1]]
    arena = _same_arena([whole, unit])
    if spec.get("refine", True):
        q = whole.structure.refined_split(unit.structure, k)
    else:
        q = whole.structure.split(unit.structure, k)
    return LoadedTest(
        tid, TestStructure(q.objective, q.system, tid), arena, "split", line=line, parts=tuple(ids)
    )


def _same_arena(parts: list[LoadedTest]) -> Arena:
    arena = parts[0].arena
    for t in parts[1:]:
        if t.arena is not arena:
            raise SpecError(
                f"tests {parts[0].id} and {t.id} are over different arenas "
                f"({arena.name}, {t.arena.name}) and cannot be combined"
            )
    return arena


def _flag(spec: dict, key: str) -> None:
    if key in spec and not isinstance(spec[key], bool):
        raise SpecError(f"{key} must be true or false, not {spec[key]!r}")


def _only(spec: dict, allowed: set[str]) -> None:
    extra = sorted(set(spec) - allowed)
    if extra:
        raise SpecError(
            f"unknown key {extra[0]!r}: this kind of test takes {', '.join(sorted(allowed))}"
        )


def _text(spec: dict, key: str) -> str:
    v = spec.get(key)
    if not isinstance(v, str) or not v:
        raise SpecError(f"{key} must be a non-empty string")
    return v


def place_problem(value: Any) -> str | None:
    """What is wrong with a ``place`` value (None: nothing): a place id, "all", or a list of
    ids."""
    if isinstance(value, str) and value:
        return None
    if isinstance(value, list) and value and all(isinstance(v, str) and v for v in value):
        if len(set(value)) == len(value):
            return None
        return "lists a place twice"
    return 'must be a place id, "all" or a list of place ids (see avtest networks find)'


def _check_run(spec: Any, tests: dict[str, LoadedTest], fail) -> None:
    if not isinstance(spec, dict):
        raise fail("a [[run]] entry must be a table")
    for key in spec:
        if key not in _RUN_KEYS:
            raise fail(f"unknown key {key!r} in [[run]]: use {', '.join(sorted(_RUN_KEYS))}", key)
    what = [k for k in ("compose", "test", "split") if k in spec]
    if len(what) != 1:
        raise fail("a [[run]] names exactly one of test = ID, compose = [IDs] or split = [ID, ID]")
    ids = spec[what[0]]
    ids = [ids] if what[0] == "test" else ids
    if not isinstance(ids, list) or not all(isinstance(x, str) for x in ids):
        raise fail(f"{what[0]} must name tests by id", what[0])
    if what[0] == "compose" and len(ids) < 2:
        raise fail("compose needs a list of at least two test ids", "compose")
    if what[0] == "split" and len(ids) != 2:
        raise fail("split needs two test ids: [test, unit]", "split")
    for x in ids:
        if x not in tests:
            raise fail(f"unknown test {x!r} (tests: {', '.join(tests) or 'none'})", what[0])
    if "strategy" in spec and spec["strategy"] not in STRATEGIES:
        raise fail(
            f"unknown strategy {spec['strategy']!r}: use {', '.join(STRATEGIES)}", "strategy"
        )
    if "seeds" in spec:
        problem = _seeds_problem(spec["seeds"])
        if problem:
            raise fail(f"seeds {problem}", "seeds")
    if "faults" in spec and not (
        isinstance(spec["faults"], list) and all(isinstance(f, str) for f in spec["faults"])
    ):
        raise fail('faults must be a list of fault names, e.g. ["tracker_overshoot"]', "faults")
    if "sut" in spec and not (isinstance(spec["sut"], str) and spec["sut"]):
        raise fail("sut must be a string", "sut")
    if "scenario" in spec and not isinstance(spec["scenario"], dict):
        raise fail("scenario must be a table of parameter = value or [low, high]", "scenario")
    if "network" in spec and not (isinstance(spec["network"], str) and spec["network"]):
        raise fail("network must be a shipped network's name or a .net.xml path", "network")
    if "place" in spec and place_problem(spec["place"]):
        raise fail(f"place {place_problem(spec['place'])}", "place")
    if "kind" in spec and spec["kind"] not in KINDS:
        raise fail(f"unknown split kind {spec['kind']!r}: use {', '.join(KINDS)}", "kind")
