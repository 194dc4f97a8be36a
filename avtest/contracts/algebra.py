"""Assume-guarantee contracts over LTL and their algebra (Def. 2.1, Section 2.1).

A contract C = (A, G) is read in saturated form: its implementations are the behaviours of
``A -> G``. Operations follow Section 2.1 on saturated contracts:

* meet          C1 ∧ C2 = (A1 ∪ A2, G1 ∩ G2)
* composition   C1 ‖ C2 = ((A1 ∩ A2) ∪ ¬(G1 ∩ G2), G1 ∩ G2)
* quotient      C / C1  = (A ∩ G1, (G ∩ A1) ∪ ¬(A ∩ G1))   (the largest C2 with C1 ‖ C2 ≤ C)
* strong merge  C1 • C2 = (A1 ∩ A2, (G1 ∩ G2) ∪ ¬(A1 ∩ A2))
* reciprocal    C⁻¹     = (G, A)

(Section 2.1 prints the quotient's assumption as A ∪ G1; Example 3.2 and Eq. 3.7 use A ∩ G1,
which is the one with the defining property, checked in the tests.)

Results are simplified to stay readable: the assumption by two-level minimization over its
temporal blocks, the guarantee modulo the assumption (``A & G'`` ≡ ``A & G``), which leaves the
saturated meaning unchanged. Refinement, consistency and compatibility are decided semantically
over an :class:`~avtest.contracts.arena.Arena`.
"""

from __future__ import annotations

from dataclasses import dataclass

from avtest.contracts.arena import Arena, Verdict
from avtest.logic.boolean import simplify
from avtest.logic.ltl import TRUE, Formula, Implies, conj, disj, neg, parse

__all__ = ["Contract"]


@dataclass(frozen=True)
class Contract:
    """An assume-guarantee contract (A, G) over LTL formulas (Def. 2.1), read saturated."""

    assume: Formula
    guarantee: Formula

    def __init__(self, assume: Formula | str = TRUE, guarantee: Formula | str = TRUE):
        object.__setattr__(self, "assume", parse(assume))
        object.__setattr__(self, "guarantee", parse(guarantee))

    @classmethod
    def simplified(cls, assume: Formula, guarantee: Formula) -> Contract:
        """(A, G) with A minimized and G minimized modulo A (same saturated meaning)."""
        a = simplify(assume)
        return cls(a, simplify(guarantee, care=a))

    # --- forms ---------------------------------------------------------------------------------

    @property
    def saturated_guarantee(self) -> Formula:
        """G ∪ ¬A: the behaviours of the contract's implementations."""
        if self.assume == TRUE:
            return self.guarantee
        return Implies(self.assume, self.guarantee)

    def saturate(self) -> Contract:
        """The saturated (canonical) form (A, G ∪ ¬A)."""
        return Contract(self.assume, simplify(self.saturated_guarantee))

    # --- operations (Section 2.1) --------------------------------------------------------------

    def meet(self, other: Contract) -> Contract:
        """Conjunction C1 ∧ C2 = (A1 ∪ A2, G1 ∩ G2)."""
        return Contract.simplified(
            disj(self.assume, other.assume),
            conj(self.saturated_guarantee, other.saturated_guarantee),
        )

    def compose(self, other: Contract) -> Contract:
        """Composition C1 ‖ C2 = ((A1 ∩ A2) ∪ ¬(G1 ∩ G2), G1 ∩ G2)."""
        g = conj(self.saturated_guarantee, other.saturated_guarantee)
        return Contract.simplified(disj(conj(self.assume, other.assume), neg(g)), g)

    def quotient(self, other: Contract) -> Contract:
        """Quotient C / C1 = (A ∩ G1, (G ∩ A1) ∪ ¬(A ∩ G1)): the largest C2 with C1 ‖ C2 ≤ C."""
        a = conj(self.assume, other.saturated_guarantee)
        g = conj(self.saturated_guarantee, other.assume)
        return Contract.simplified(a, disj(g, neg(a)))

    def merge(self, other: Contract) -> Contract:
        """Strong merge C1 • C2 = (A1 ∩ A2, (G1 ∩ G2) ∪ ¬(A1 ∩ A2))."""
        a = conj(self.assume, other.assume)
        g = conj(self.saturated_guarantee, other.saturated_guarantee)
        return Contract.simplified(a, disj(g, neg(a)))

    def reciprocal(self) -> Contract:
        """Reciprocal (mirror) C⁻¹ = (G, A) of the saturated contract."""
        return Contract.simplified(self.saturated_guarantee, self.assume)

    __and__ = meet
    __or__ = compose
    __truediv__ = quotient

    # --- semantic checks -----------------------------------------------------------------------

    def refines(self, other: Contract, arena: Arena) -> Verdict:
        """C1 ≤ C2 iff A2 ⊆ A1 and G1 ∪ ¬A1 ⊆ G2 ∪ ¬A2 (counterexample lasso if not)."""
        v = arena.implies(other.assume, self.assume)
        if not v:
            return v
        return arena.implies(self.saturated_guarantee, other.saturated_guarantee)

    def equivalent(self, other: Contract, arena: Arena) -> Verdict:
        """Mutual refinement."""
        v = self.refines(other, arena)
        return v if not v else other.refines(self, arena)

    def consistent(self, arena: Arena) -> Verdict:
        """Consistency: the (saturated) guarantees are satisfiable, G ∪ ¬A ≠ ∅."""
        return arena.satisfiable(self.saturated_guarantee)

    def compatible(self, arena: Arena) -> Verdict:
        """Some environment satisfies the assumptions (A ≠ ∅)."""
        return arena.satisfiable(self.assume)

    # --- printing ------------------------------------------------------------------------------

    def __str__(self) -> str:
        return f"({self.assume}, {self.guarantee})"

    def to_json(self) -> dict:
        return {"assume": str(self.assume), "guarantee": str(self.guarantee)}
