"""Test structures (Def. 3.3), their composition, splitting and order, and test campaigns.

A test structure t = (C_obj, C_sys) pairs the test objective (True, G_obj) (Def. 3.1) with the
system specification (A_sys, G_sys) (Def. 3.2). From it follow the tester contract
C_tester = C_obj / C_sys (Def. 3.5, Eq. 3.1) and the specification a test environment must
satisfy, G_sys -> A_sys & G_obj (Eq. 3.2). Tests compose (Def. 3.9, Proposition 3.1), split by
quotients (Proposition 3.2, Section 3.5), and are ordered element-wise (Def. 3.7); a campaign is
ordered by the structure it generates, τ(TC) = t1 ‖ … ‖ tn (Defs. 3.6, 3.8).

Whether a structure is a valid test is decided over an arena (Section 3.4): the objective must be
satisfiable, the system guarantees must meet the objective, and the tester contract must be
satisfiable. Each failed check comes with a sentence and an unsatisfiable core (a minimal set of
conjuncts, each named by where it comes from).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from avtest.contracts.algebra import Contract
from avtest.contracts.arena import Arena, Lasso, Verdict
from avtest.errors import SpecError
from avtest.logic.boolean import simplify, sum_of_products
from avtest.logic.ltl import (
    TRUE,
    And,
    Finally,
    Formula,
    Not,
    Or,
    conj,
    disj,
    is_propositional,
    neg,
)

__all__ = ["TestStructure", "Validity", "Campaign", "unsat_core", "KINDS"]

KINDS = ("both", "objective", "system")


@dataclass(frozen=True)
class TestStructure:
    """t = (C_obj, C_sys), Def. 3.3."""

    objective: Contract
    system: Contract
    name: str = field(default="", compare=False)

    __test__ = False  # not a pytest test class

    # --- derived contracts ---------------------------------------------------------------------

    def tester(self) -> Contract:
        """C_tester = C_obj / C_sys = (G_sys, (G_obj ∩ A_sys) ∪ ¬G_sys) (Def. 3.5, Eq. 3.1)."""
        return self.objective.quotient(self.system)

    def environment_spec(self) -> Formula:
        """What a test environment must satisfy: G_sys -> A_sys & G_obj (Eq. 3.2)."""
        return simplify(
            disj(neg(self.system.guarantee), conj(self.system.assume, self.objective.guarantee))
        )

    # --- algebra ---------------------------------------------------------------------------------

    def compose(self, other: TestStructure) -> TestStructure:
        """t1 ‖ t2 = (C1_obj ‖ C2_obj, C1_sys ‖ C2_sys) (Def. 3.9)."""
        return TestStructure(
            self.objective.compose(other.objective),
            self.system.compose(other.system),
            _join_names("‖", self, other),
        )

    def split(self, unit: TestStructure, kind: str = "both") -> TestStructure:
        """The quotient t / t1 (Proposition 3.2), or Section 3.5's objective-only/system-only ones.

        ``both``: (C_obj / C1_obj, C_sys / C1_sys); ``objective``: (C_obj / C1_obj, C_sys);
        ``system``: (C_obj, C_sys / C1_sys).
        """
        if kind not in KINDS:
            raise SpecError(f"unknown split kind {kind!r}: use one of {', '.join(KINDS)}")
        obj = self.objective.quotient(unit.objective) if kind != "system" else self.objective
        sys = self.system.quotient(unit.system) if kind != "objective" else self.system
        return TestStructure(obj, sys, _join_names("/", self, unit))

    def refined_split(self, unit: TestStructure, kind: str = "both") -> TestStructure:
        """The split, with its objective refined as in Example 3.2 (Case I).

        The objective quotient (G1, G ∪ ¬G1) is refined to (True, G ∪ ¬G1), its guarantee
        simplified, and the disjuncts that only excuse the split-off objective (negations of
        its blocks) dropped: shrinking guarantees and growing assumptions are refinements.
        """
        q = self.split(unit, kind)
        if kind == "system":
            return q
        guarantee = simplify(q.objective.saturated_guarantee)
        excuses = {neg(b) for b in _conjuncts(unit.objective.guarantee)}
        products = sum_of_products(guarantee)
        if isinstance(products, Or):
            kept = [d for d in products.args if d not in excuses]
            if len(kept) < len(products.args) and kept:
                guarantee = disj(*kept)
        return TestStructure(Contract(TRUE, guarantee), q.system, q.name)

    def refines(self, other: TestStructure, arena: Arena) -> Verdict:
        """(C1_obj, C1_sys) ≤ (C2_obj, C2_sys) iff both refine element-wise (Def. 3.7)."""
        v = self.system.refines(other.system, arena)
        return v if not v else self.objective.refines(other.objective, arena)

    # --- validity (Section 3.4) --------------------------------------------------------------------

    def check(self, arena: Arena) -> Validity:
        """Whether the structure is a valid test over the arena, with reasons and cores."""
        reasons: list[str] = []
        cores: list[list[tuple[str, str]]] = []
        obj = [("objective", f) for f in _conjuncts(self.objective.guarantee)]
        sys_g = [("system guarantee", f) for f in _conjuncts(self.system.guarantee)]
        sys_a = [("system assumption", f) for f in _conjuncts(self.system.assume)]
        witness = None

        v = arena.satisfiable(self.objective.guarantee)
        if not v:
            core = unsat_core(obj, arena)
            reasons.append(
                "the test objective is unsatisfiable: "
                + _core_sentence(core, "cannot hold together")
            )
            cores.append(core)
        else:
            v2 = arena.satisfiable(conj(self.system.guarantee, self.objective.guarantee))
            if not v2:
                core = unsat_core(sys_g + obj, arena)
                reasons.append(
                    "the system guarantees and the test objective are disjoint (G_sys ∩ G_obj = ∅): "
                    + _core_sentence(core, "exclude each other")
                )
                cores.append(core)
            else:
                t = self.tester()
                v3 = arena.satisfiable(conj(t.assume, t.guarantee))
                if not v3:
                    core = unsat_core(sys_a + sys_g + obj, arena)
                    reasons.append(
                        "the tester contract is unsatisfiable: no test environment keeps the "
                        "system's assumptions while the objective is met: "
                        + _core_sentence(core, "exclude each other")
                    )
                    cores.append(core)
                else:
                    witness = v3.lasso
        return Validity(not reasons, reasons, cores, witness)


def _join_names(op: str, a: TestStructure, b: TestStructure) -> str:
    if a.name and b.name:
        return f"{a.name} {op} {b.name}"
    return a.name or b.name


def _conjuncts(f: Formula) -> list[Formula]:
    return list(f.args) if isinstance(f, And) else ([] if f == TRUE else [f])


def _core_sentence(core: list[tuple[str, str]], verb: str) -> str:
    parts = [f"{formula} ({origin})" for origin, formula in core]
    if len(parts) == 1:
        return f"{parts[0]} is unsatisfiable on its own"
    return ", ".join(parts[:-1]) + f" and {parts[-1]} {verb}"


def unsat_core(parts: Sequence[tuple[str, Formula]], arena: Arena) -> list[tuple[str, str]]:
    """A minimal unsatisfiable subset of labeled conjuncts (deletion-based), as (label, text)."""
    core = list(parts)
    i = 0
    while i < len(core):
        trial = core[:i] + core[i + 1 :]
        if trial and not arena.satisfiable(conj(*(f for _, f in trial))):
            core = trial
        else:
            i += 1
    return [(label, str(f)) for label, f in core]


@dataclass(frozen=True)
class Validity:
    """Result of TestStructure.check: valid, one sentence per failed check, cores, a witness."""

    valid: bool
    reasons: list[str]
    cores: list[list[tuple[str, str]]]
    witness: Lasso | None = None


# --- Proposition 3.3 -----------------------------------------------------------------------------


def temporal_constraint_refinement(
    composed: TestStructure, units: Sequence[TestStructure], arena: Arena
) -> tuple[TestStructure, list[str]]:
    """Refine ◇p1 ∧ ◇p2 to ◇(p1 ∧ ¬p2) ∧ ◇(¬p1 ∧ p2) where the arena shows ◇p1 ⟺ ◇p2 (Prop. 3.3).

    p1 and p2 are propositional reachability goals of different unit objectives; the equivalence
    is checked on the executions where the system's assumptions and guarantees hold. Returns the
    refined structure and one note per refinement applied.
    """
    goals: list[tuple[int, Formula]] = []
    for i, u in enumerate(units):
        for c in _conjuncts(u.objective.guarantee):
            if isinstance(c, Finally) and is_propositional(arena.expand(c.arg)):
                goals.append((i, c))
    context = conj(composed.system.assume, composed.system.guarantee)
    guarantee = composed.objective.guarantee
    notes: list[str] = []
    used: set[Formula] = set()
    for a in range(len(goals)):
        for b in range(a + 1, len(goals)):
            (i, f1), (j, f2) = goals[a], goals[b]
            if i == j or f1 in used or f2 in used or f1 == f2:
                continue
            same = arena.valid(disj(neg(context), And((Or((neg(f1), f2)), Or((neg(f2), f1))))))
            if not same:
                continue
            p1, p2 = f1.arg, f2.arg
            refined = conj(Finally(conj(p1, Not(p2))), Finally(conj(Not(p1), p2)))
            parts = [c for c in _conjuncts(guarantee) if c not in (f1, f2)]
            guarantee = conj(*parts, refined)
            used.update((f1, f2))
            notes.append(
                f"{f1} and {f2} hold on the same executions, so they are required separately "
                f"(Proposition 3.3): {refined}"
            )
    if not notes:
        return composed, []
    return TestStructure(Contract(TRUE, guarantee), composed.system, composed.name), notes


# --- campaigns (Defs. 3.6, 3.8) ------------------------------------------------------------------


@dataclass(frozen=True)
class Campaign:
    """A test campaign TC = {t_i}: a finite list of test structures."""

    tests: tuple[TestStructure, ...]

    def structure(self) -> TestStructure:
        """τ(TC) = t1 ‖ … ‖ tn (Def. 3.6)."""
        if not self.tests:
            raise SpecError("a campaign needs at least one test structure")
        out = self.tests[0]
        for t in self.tests[1:]:
            out = out.compose(t)
        return out

    def refines(self, other: Campaign, arena: Arena) -> Verdict:
        """TC ≤ TC' iff τ(TC) ≤ τ(TC') (Def. 3.8)."""
        return self.structure().refines(other.structure(), arena)
