"""The fewest runs that cover a campaign's unit tests (the campaign planner of Section 6.4).

Given the unit tests of a campaign (library units and inline contracts), which of them can be
run together, and which runs cover them all at least cost?

1. **Refinement** (Def. 3.7): a unit u that refines a unit v (u ≤ v) is the more stringent
   test; a pass of u establishes v (Def. 3.8: a campaign may be replaced by a more refined
   one), so v needs no run of its own, and a combination never holds both.
2. **Combinations** (Def. 3.9, Proposition 3.1): every subset of the units over one arena is
   composed, refined by Proposition 3.3's temporal constraint where its reachability goals hold
   on the same executions (so that each unit's objective is observed on its own), and checked
   for validity (Section 3.4: a satisfiable objective, system guarantees that meet it, a
   satisfiable tester contract). Each check conjoins the members' formulas, so a subset that
   holds an invalid subset is invalid too: it is not checked again, its reason names the part.
3. **Cover**: an exact weighted set cover over the valid combinations, a small MILP
   (min Σ cost_c x_c subject to Σ_{c covers u} x_c ≥ 1 for every unit u, x binary), solved
   with the synthesis layer's solver (HiGHS through PuLP). A run's cost is its case's cost
   (``[plan] cost``, per case, default 1) plus the cost of each unit it runs
   (``[plan] unit_cost``, default 0) plus ``[plan] merge_cost`` for each unit beyond the first
   (default 0: merging is never dearer than running apart); among covers of equal cost the one
   with fewer runs is taken, and no unit is run twice where once covers it.

A combination covers its members and every unit a member refines; units over different arenas
never compose (they describe different systems and roads).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from avtest.campaign.files import CampaignFile, LoadedTest
from avtest.contracts.structure import TestStructure, temporal_constraint_refinement
from avtest.errors import CampaignError

__all__ = [
    "Combination",
    "CoverPlan",
    "PairNote",
    "UNIT_SOURCES",
    "MAX_UNITS_PER_ARENA",
    "unit_tests",
    "subset_count",
    "unit_refinements",
    "combinations",
    "cheapest_cover",
    "plan_cover",
    "units_of_test",
    "units_of_run",
    "campaign_coverage",
]

UNIT_SOURCES = ("case", "inline")  # a campaign's unit tests; compose and split are derived
MAX_UNITS_PER_ARENA = 12  # 4095 subsets: every one is a validity check
TIE_BREAK = 1e-3  # added per run, and a hundredth of it per unit in a run: of equal covers the
# one with fewer runs, then without a unit run twice (far below any cost a user gives)


@dataclass(frozen=True)
class Combination:
    """A subset of the units over one arena, composed (Def. 3.9) and checked (Section 3.4)."""

    units: tuple[str, ...]
    arena: str
    valid: bool
    reason: str | None = None  # why it is not a valid test
    notes: tuple[str, ...] = ()  # Proposition 3.3 refinements applied
    covers: frozenset[str] = frozenset()  # the units a pass establishes
    structure: TestStructure | None = field(default=None, compare=False, repr=False)

    @property
    def name(self) -> str:
        """``t2 ‖ t3``, or the unit's id for one unit."""
        return " ‖ ".join(self.units)


@dataclass(frozen=True)
class PairNote:
    """What became of two units over one arena: ``merged``, ``refines``, ``invalid`` (with
    the reason) or ``apart`` (a valid pair the cheapest cover runs in different runs)."""

    first: str
    second: str
    status: str
    reason: str


@dataclass
class CoverPlan:
    """The cover: the chosen runs, every combination checked, and why pairs were not merged."""

    units: dict[str, str]  # unit id -> arena
    refines: dict[str, list[str]]  # unit id -> the units it refines (Def. 3.7)
    combinations: list[Combination]
    chosen: list[Combination]
    costs: dict[tuple[str, ...], float]
    uncovered: dict[str, str]  # unit id -> why no valid combination covers it
    pairs: list[PairNote]
    solver: str = ""

    @property
    def total_cost(self) -> float:
        """Σ cost of the chosen runs (per seed)."""
        return sum(self.costs[c.units] for c in self.chosen)

    def coverage(self) -> dict[str, list[int]]:
        """Unit id -> the indices (0-based) of the chosen runs whose pass establishes it."""
        return {u: [i for i, c in enumerate(self.chosen) if u in c.covers] for u in self.units}


def unit_tests(cf: CampaignFile) -> dict[str, LoadedTest]:
    """The campaign's unit tests: library units and inline contracts, in file order (its
    compositions and splits are derived from them, and its ``[[run]]`` entries are ignored)."""
    return {tid: t for tid, t in cf.tests.items() if t.source in UNIT_SOURCES}


def unit_refinements(units: Mapping[str, LoadedTest]) -> dict[str, list[str]]:
    """For each unit, the other units over its arena that it refines (u ≤ v, Def. 3.7); of two
    equivalent units (each refines the other) only the first in file order counts as refining,
    so that one of them is kept."""
    ids = list(units)
    out: dict[str, list[str]] = {u: [] for u in ids}
    for a, b in itertools.permutations(ids, 2):
        ta, tb = units[a], units[b]
        if ta.arena is not tb.arena:
            continue
        if ta.structure.refines(tb.structure, ta.arena):
            equivalent = bool(tb.structure.refines(ta.structure, ta.arena))
            if not equivalent or ids.index(a) < ids.index(b):
                out[a].append(b)
    return out


def _compose(parts: Sequence[LoadedTest]) -> tuple[TestStructure, list[str]]:
    """t1 ‖ … ‖ tn (Def. 3.9), with Proposition 3.3's refinement where it applies."""
    composed = parts[0].structure
    for p in parts[1:]:
        composed = composed.compose(p.structure)
    if len(parts) == 1:
        return composed, []
    return temporal_constraint_refinement(composed, [p.structure for p in parts], parts[0].arena)


def combinations(
    units: Mapping[str, LoadedTest],
    refines: Mapping[str, Sequence[str]],
    advance: Callable[[int], None] | None = None,
    path: Path | None = None,
) -> list[Combination]:
    """Every subset of the units over one arena, smallest first, checked: a subset holding a
    unit and one it refines is skipped (the refining unit alone covers both), a subset holding
    an invalid subset is invalid without a check (its reason names that subset), the rest are
    composed and checked. ``advance(n)`` is told of each subset done; ``path``: the campaign
    file, for errors."""
    by_arena: dict[str, list[str]] = {}
    for tid, t in units.items():
        by_arena.setdefault(t.arena.name, []).append(tid)
    out: list[Combination] = []
    for arena_name, ids in by_arena.items():
        if len(ids) > MAX_UNITS_PER_ARENA:
            first = units[ids[0]]
            raise CampaignError(
                f"{len(ids)} unit tests over arena {arena_name}: planning checks every "
                f"combination, at most {MAX_UNITS_PER_ARENA} per arena",
                path,
                first.line,
            )
        invalid: dict[frozenset[str], str] = {}
        for size in range(1, len(ids) + 1):
            for subset in itertools.combinations(ids, size):
                if advance is not None:
                    advance(1)
                members = set(subset)
                if any(v in members for u in subset for v in refines.get(u, ())):
                    continue
                part = next(
                    (
                        sub
                        for sub in itertools.combinations(subset, size - 1)
                        if frozenset(sub) in invalid
                    ),
                    None,
                )
                if part is not None:
                    reason = f"it holds {' ‖ '.join(part)}, which is invalid"
                    invalid[frozenset(subset)] = reason
                    out.append(Combination(subset, arena_name, False, reason))
                    continue
                structure, notes = _compose([units[u] for u in subset])
                validity = structure.check(units[subset[0]].arena)
                if not validity.valid:
                    reason = "; ".join(validity.reasons)
                    invalid[frozenset(subset)] = reason
                    out.append(Combination(subset, arena_name, False, reason, tuple(notes)))
                    continue
                covers = frozenset(subset) | {v for u in subset for v in refines.get(u, ())}
                out.append(
                    Combination(subset, arena_name, True, None, tuple(notes), covers, structure)
                )
    return out


def subset_count(units: Mapping[str, LoadedTest]) -> int:
    """How many subsets :func:`combinations` goes through (2^n − 1 per arena of n units)."""
    sizes: dict[str, int] = {}
    for t in units.values():
        sizes[t.arena.name] = sizes.get(t.arena.name, 0) + 1
    return sum(2**n - 1 for n in sizes.values())


def cheapest_cover(
    candidates: Sequence[Combination],
    unit_ids: Sequence[str],
    cost: Callable[[Combination], float],
    solver: str = "auto",
) -> tuple[list[Combination], str]:
    """The valid combinations of least total cost that cover every unit in ``unit_ids``: the
    exact set-cover MILP of the module docstring; the chosen combinations (in candidate order)
    and the solver's name. Each unit must be covered by some candidate."""
    import pulp

    from avtest.synthesis.milp import make_solver

    model = pulp.LpProblem("campaign_cover", pulp.LpMinimize)
    x = [pulp.LpVariable(f"x{i}", cat="Binary") for i in range(len(candidates))]
    model += pulp.lpSum(
        (cost(c) + TIE_BREAK + TIE_BREAK / 100 * len(c.units)) * xi
        for c, xi in zip(candidates, x, strict=True)
    )
    for u in unit_ids:
        model += pulp.lpSum(xi for c, xi in zip(candidates, x, strict=True) if u in c.covers) >= 1
    # threads: HiGHS's own (it refuses another thread count once a process has solved a model)
    name, solver_obj = make_solver(solver, None, 0.0, None)
    model.solve(solver_obj)
    if pulp.LpStatus[model.status] != "Optimal":  # pragma: no cover - every unit has a cover
        raise CampaignError(f"the cover MILP ended {pulp.LpStatus[model.status]}")
    chosen = [c for c, xi in zip(candidates, x, strict=True) if (xi.value() or 0) > 0.5]
    return chosen, name


def plan_cover(
    cf: CampaignFile,
    case_cost: Mapping[str, float] | None = None,
    unit_cost: Mapping[str, float] | None = None,
    merge_cost: float = 0.0,
    advance: Callable[[int], None] | None = None,
    solver: str = "auto",
) -> CoverPlan:
    """The cheapest runs covering the campaign's unit tests (module docstring), with every
    combination checked and a note for each pair of units over one arena. ``advance(n)`` is
    told of the subsets done (:func:`subset_count` in all)."""
    units = unit_tests(cf)
    if not units:
        raise CampaignError(
            "the campaign has no unit tests to plan: [tests] needs library units "
            '({ case = "pedestrian", unit = "t1" }) or inline contracts',
            cf.path,
            cf.line("tests"),
        )
    case_cost = dict(case_cost or {})
    unit_cost = dict(unit_cost or {})
    refines = unit_refinements(units)
    combos = combinations(units, refines, advance, cf.path)

    def cost(c: Combination) -> float:
        units_cost = sum(float(unit_cost.get(u, 0.0)) for u in c.units)
        return float(case_cost.get(c.arena, 1.0)) + units_cost + merge_cost * (len(c.units) - 1)

    valid = [c for c in combos if c.valid]
    coverable = set().union(*(c.covers for c in valid)) if valid else set()
    uncovered = {u: _why_uncovered(u, combos) for u in units if u not in coverable}
    chosen, solver_name = (
        cheapest_cover(valid, [u for u in units if u in coverable], cost, solver)
        if coverable
        else ([], "")
    )
    return CoverPlan(
        {u: t.arena.name for u, t in units.items()},
        refines,
        combos,
        chosen,
        {c.units: cost(c) for c in combos if c.valid},
        uncovered,
        _pair_notes(units, refines, combos, chosen),
        solver_name,
    )


def _why_uncovered(unit: str, combos: Sequence[Combination]) -> str:
    alone = next((c for c in combos if c.units == (unit,)), None)
    if alone is not None and alone.reason:
        return f"it is not a valid test on its own: {alone.reason}"
    return "no valid combination holds it"


def _pair_notes(
    units: Mapping[str, LoadedTest],
    refines: Mapping[str, Sequence[str]],
    combos: Sequence[Combination],
    chosen: Sequence[Combination],
) -> list[PairNote]:
    by_units = {frozenset(c.units): c for c in combos}
    notes: list[PairNote] = []
    for a, b in itertools.combinations(list(units), 2):
        if units[a].arena is not units[b].arena:
            continue
        together = [i for i, c in enumerate(chosen) if a in c.units and b in c.units]
        if together:
            run = together[0] + 1
            notes.append(PairNote(a, b, "merged", f"composed in run {run}"))
            continue
        if b in refines.get(a, ()) or a in refines.get(b, ()):
            finer, coarser = (a, b) if b in refines.get(a, ()) else (b, a)
            notes.append(
                PairNote(
                    a,
                    b,
                    "refines",
                    f"{finer} refines {coarser} (Def. 3.7): a pass of {finer} establishes "
                    f"{coarser}, which needs no run of its own",
                )
            )
            continue
        pair = by_units.get(frozenset((a, b)))
        if pair is not None and not pair.valid:
            notes.append(PairNote(a, b, "invalid", _pair_reason(pair.reason or "")))
            continue
        runs = [str(i + 1) for i, c in enumerate(chosen) if a in c.units or b in c.units]
        if not runs:  # both covered through units that refine them
            by = [str(i + 1) for i, c in enumerate(chosen) if a in c.covers or b in c.covers]
            notes.append(
                PairNote(
                    a,
                    b,
                    "apart",
                    "a valid pair, not run: both are covered by refining units in runs "
                    + (", ".join(by) or "none"),
                )
            )
            continue
        notes.append(
            PairNote(
                a,
                b,
                "apart",
                "a valid pair, run apart: the cheapest cover has them in runs " + ", ".join(runs),
            )
        )
    return notes


def _pair_reason(reason: str) -> str:
    """The validity check's sentence, with the short name of the kind of conflict first."""
    short = {
        "the test objective is unsatisfiable": "disjoint objectives",
        "the system guarantees and the test objective are disjoint": (
            "the system guarantees exclude the objective"
        ),
        "the tester contract is unsatisfiable": "no tester can meet both",
        "it holds": "holds an invalid part",
    }
    for start, name in short.items():
        if reason.startswith(start):
            return f"{name}: {reason}"
    return reason


# --- what a campaign's runs establish (coverage in the summary and the report) --------------


def units_of_test(cf: CampaignFile, test_id: str) -> tuple[list[str], list[str]]:
    """The unit tests a pass of test ``test_id`` establishes, and why it establishes fewer than
    it is made of: a unit establishes itself; a composition its parts' units, but only with
    Proposition 3.3's temporal constraint where its goals hold on the same executions (without
    it the pass cannot tell which unit's objective was observed); a split (Prop. 3.2) is a new
    test, the quotient, and establishes no unit."""
    t = cf.test(test_id)
    if t.source in UNIT_SOURCES:
        return [test_id], []
    if t.source == "split":
        return [], [f"{test_id} is a split (Proposition 3.2): its pass establishes no unit test"]
    units: list[str] = []
    why: list[str] = []
    parts = [cf.test(p) for p in t.parts]
    if not t.temporal_constraints:
        _, needed = _compose(parts)  # the refinements Proposition 3.3 would have applied
        if needed:
            return [], [
                f"{test_id} is composed without Proposition 3.3's temporal constraint, which "
                f"its goals need: its pass does not show each unit on its own"
            ]
    for p in t.parts:
        got, because = units_of_test(cf, p)
        units += [u for u in got if u not in units]
        why += because
    return units, why


def units_of_run(cf: CampaignFile, spec: Mapping[str, object]) -> tuple[list[str], list[str]]:
    """What a pass of a ``[[run]]`` establishes (:func:`units_of_test`; a run's ``compose`` always
    applies Proposition 3.3), before refinement."""
    if "test" in spec:
        return units_of_test(cf, str(spec["test"]))
    if "split" in spec:
        whole, unit = spec["split"]  # type: ignore[misc]
        return [], [f"{whole} / {unit} is a split (Proposition 3.2): it establishes no unit test"]
    units: list[str] = []
    why: list[str] = []
    for tid in spec["compose"]:  # type: ignore[union-attr]
        got, because = units_of_test(cf, tid)
        units += [u for u in got if u not in units]
        why += because
    return units, why


def campaign_coverage(cf: CampaignFile, runs: Sequence[dict]) -> dict:
    """Which unit tests the campaign's passing runs established (each run's ``establishes``:
    :func:`units_of_run`, closed under refinement, Def. 3.7) and which remain unobserved; ``runs``
    are summary entries (``run``: the ``[[run]]`` index, ``verdict``, ``test``, ``seed``,
    ``sut``, ``faults``), to which ``establishes`` is added. A unit is established for the
    system under test of that run: ``established_by`` names it."""
    units = unit_tests(cf)
    refines = unit_refinements(units)
    established: dict[str, list[dict]] = {u: [] for u in units}
    held: dict[str, list[dict]] = {u: [] for u in units}
    notes: list[str] = []
    per_spec: dict[int, tuple[list[str], list[str]]] = {}
    for r in runs:
        index = r.get("run")
        if not isinstance(index, int) or not 0 <= index < len(cf.runs):
            r["establishes"] = []
            continue
        if index not in per_spec:
            per_spec[index] = units_of_run(cf, cf.runs[index].spec)
            notes += [n for n in per_spec[index][1] if n not in notes]
        got, _ = per_spec[index]
        closed = list(got) + [v for u in got for v in refines.get(u, ()) if v not in got]
        ref = {
            "test": r.get("test"),
            "seed": r.get("seed"),
            "sut": r.get("sut"),
            "faults": list(r.get("faults") or []),
        }
        for u in closed:
            held[u].append({**ref, "verdict": r.get("verdict")})
        r["establishes"] = closed if r.get("verdict") == "pass" else []
        for u in r["establishes"]:
            established[u].append(ref)
    return {
        "units": [
            {
                "id": u,
                "arena": units[u].arena.name,
                "established_by": established[u],
                "runs": held[u],
            }
            for u in units
        ],
        "unobserved": [u for u in units if not established[u]],
        "notes": notes,
    }
