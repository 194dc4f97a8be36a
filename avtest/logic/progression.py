"""Formula progression (the "after" function) over formulas in disjunctive normal form.

A *residual* is what remains to be satisfied after a prefix of a word has been read:
``after(φ, σ_0 … σ_k)``. Residuals are positive Boolean combinations of *atoms* — literals and
temporal subformulas of the original formula in negation normal form — kept in a canonical
disjunctive normal form (a set of clauses, each a set of atoms) with absorption and
complementary-literal removal. This canonical form makes the set of residuals of a formula finite,
so progression yields a finite deterministic automaton (used by :mod:`avtest.logic.automata`).

A propositional formula waiting for the next letter (from ``X (a | b)``) is kept as one atom.

Progression rules (NNF, σ the letter just read)::

    after(ℓ, σ)      = true iff σ ⊨ ℓ            after(X a, σ)   = a
    after(F a, σ)    = after(a, σ) | F a          after(G a, σ)   = after(a, σ) & G a
    after(a U b, σ)  = after(b, σ) | (after(a, σ) & a U b)
    after(a W b, σ)  = after(b, σ) | (after(a, σ) & a W b)
    after(a R b, σ)  = after(b, σ) & (after(a, σ) | a R b)
    after(a M b, σ)  = after(b, σ) & (after(a, σ) | a M b)
"""

from __future__ import annotations

from collections.abc import Callable

from avtest.logic.ltl import (
    FALSE,
    And,
    Compare,
    Const,
    Finally,
    Formula,
    Globally,
    Next,
    Not,
    Or,
    Prop,
    Release,
    StrongRelease,
    Until,
    WeakUntil,
    conj,
    disj,
    is_propositional,
)

__all__ = ["Clause", "DNF", "DNF_TRUE", "DNF_FALSE", "Progression", "dnf_formula"]

Clause = frozenset  # frozenset[Formula]: a conjunction of atoms
DNF = frozenset  # frozenset[Clause]: a disjunction of clauses

DNF_TRUE: DNF = frozenset({frozenset()})
DNF_FALSE: DNF = frozenset()


def _consistent(clause: Clause) -> bool:
    for a in clause:
        if isinstance(a, Not) and a.arg in clause:
            return False
    return True


def _normalize(clauses: set[Clause] | frozenset[Clause]) -> DNF:
    """Drop contradictory clauses and clauses that contain another clause (absorption)."""
    live = [c for c in clauses if _consistent(c)]
    if any(not c for c in live):
        return DNF_TRUE
    live.sort(key=len)
    kept: list[Clause] = []
    for c in live:
        if not any(k <= c for k in kept):
            kept.append(c)
    return frozenset(kept)


def dnf_or(a: DNF, b: DNF) -> DNF:
    """Disjunction of two residuals."""
    if a == DNF_TRUE or b == DNF_TRUE:
        return DNF_TRUE
    if not a:
        return b
    if not b:
        return a
    return _normalize(a | b)


def dnf_and(a: DNF, b: DNF) -> DNF:
    """Conjunction of two residuals."""
    if not a or not b:
        return DNF_FALSE
    if a == DNF_TRUE:
        return b
    if b == DNF_TRUE:
        return a
    if len(a) == 1 and len(b) == 1:  # the common case: two conjunctions
        (x,), (y,) = a, b
        c = x | y
        return frozenset({c}) if _consistent(c) else DNF_FALSE
    return _normalize({x | y for x in a for y in b})


_DNF_OF: dict[Formula, DNF] = {}


def dnf_of(f: Formula) -> DNF:
    """A formula in NNF as a residual, without reading any letter."""
    out = _DNF_OF.get(f)
    if out is None:
        out = _dnf_of(f)
        if len(_DNF_OF) > 200_000:
            _DNF_OF.clear()
        _DNF_OF[f] = out
    return out


def _dnf_of(f: Formula) -> DNF:
    if isinstance(f, Const):
        return DNF_TRUE if f.value else DNF_FALSE
    if isinstance(f, (And, Or)) and is_propositional(f):
        # a pending check on the next letter stays one atom: keeps residuals single clauses
        return frozenset({frozenset({f})})
    if isinstance(f, And):
        out = DNF_TRUE
        for g in f.args:
            out = dnf_and(out, dnf_of(g))
        return out
    if isinstance(f, Or):
        out = DNF_FALSE
        for g in f.args:
            out = dnf_or(out, dnf_of(g))
        return out
    return frozenset({frozenset({f})})


def dnf_formula(d: DNF) -> Formula:
    """A residual as a formula, clauses and atoms in a canonical (printed) order."""
    clauses = [conj(*sorted(c, key=str)) for c in d]
    clauses.sort(key=str)
    return disj(*clauses) if clauses else FALSE


class Progression:
    """Progression of residuals over letters given as bit masks.

    ``bit_of(atom)`` maps an atomic proposition or comparison to its bit in a letter mask.
    Results are memoized on the part of the letter that matters (the residual's *care* bits).
    """

    def __init__(self, bit_of: Callable[[Formula], int]):
        self._bit_of = bit_of
        self._care: dict[Formula, int] = {}
        self._dnf_care: dict[DNF, int] = {}
        self._memo: dict[tuple[DNF, int], DNF] = {}
        # per atom: its care bits and its progressions by the letter's bits it cares about
        self._atom_memo: dict[Formula, tuple[int, dict[int, DNF]]] = {}

    def care(self, f: Formula) -> int:
        """Bits of the current letter that after(f, ·) depends on."""
        c = self._care.get(f)
        if c is not None:
            return c
        if isinstance(f, (Prop, Compare)):
            c = 1 << self._bit_of(f)
        elif isinstance(f, Not):
            c = self.care(f.arg)
        elif isinstance(f, (Const, Next)):
            c = 0
        else:
            c = 0
            for g in f.children:
                c |= self.care(g)
        self._care[f] = c
        return c

    def dnf_care(self, d: DNF) -> int:
        """Bits of the current letter that the progression of residual d depends on."""
        c = self._dnf_care.get(d)
        if c is None:
            c = 0
            for clause in d:
                for a in clause:
                    c |= self.care(a)
            self._dnf_care[d] = c
        return c

    def after(self, d: DNF, letter: int) -> DNF:
        """after(d, letter): the residual once the letter (a bit mask) has been read."""
        key = (d, letter & self.dnf_care(d))
        out = self._memo.get(key)
        if out is None:
            out = DNF_FALSE
            for clause in d:
                part = self._after_clause(clause, letter)
                if part:
                    out = dnf_or(out, part)
                    if out == DNF_TRUE:
                        break
            self._memo[key] = out
        return out

    def _after_clause(self, clause: Clause, letter: int) -> DNF:
        """The conjunction of the clause's atoms' progressions: the atoms that progress to one
        clause are joined at once (one consistency check), the others conjoined after (the
        same residual as conjoining them one by one: the normal form does not depend on the
        order)."""
        single: list[Clause] = []
        several: list[DNF] = []
        for a in clause:
            r = self._after_atom(a, letter)
            if not r:
                return DNF_FALSE
            if len(r) == 1:
                if r != DNF_TRUE:
                    single.extend(r)
            else:
                several.append(r)
        joined = frozenset().union(*single) if single else frozenset()
        if not _consistent(joined):
            return DNF_FALSE
        part = frozenset({joined})
        for r in several:
            part = dnf_and(part, r)
            if not part:
                break
        return part

    def _after_atom(self, a: Formula, letter: int) -> DNF:
        entry = self._atom_memo.get(a)
        if entry is None:
            entry = self._atom_memo[a] = (self.care(a), {})
        care, known = entry
        out = known.get(letter & care)
        if out is None:
            out = known[letter & care] = self._after_formula(a, letter)
        return out

    def _after_formula(self, f: Formula, letter: int) -> DNF:
        if isinstance(f, Const):
            return DNF_TRUE if f.value else DNF_FALSE
        if isinstance(f, (Prop, Compare)):
            return DNF_TRUE if letter >> self._bit_of(f) & 1 else DNF_FALSE
        if isinstance(f, Not):
            return DNF_FALSE if letter >> self._bit_of(f.arg) & 1 else DNF_TRUE
        if isinstance(f, And):
            out = DNF_TRUE
            for g in f.args:
                out = dnf_and(out, self._after_formula(g, letter))
            return out
        if isinstance(f, Or):
            out = DNF_FALSE
            for g in f.args:
                out = dnf_or(out, self._after_formula(g, letter))
            return out
        if isinstance(f, Next):
            return dnf_of(f.arg)
        keep = frozenset({frozenset({f})})
        if isinstance(f, Finally):
            return dnf_or(self._after_formula(f.arg, letter), keep)
        if isinstance(f, Globally):
            return dnf_and(self._after_formula(f.arg, letter), keep)
        if isinstance(f, (Until, WeakUntil)):
            now = self._after_formula(f.right, letter)
            return dnf_or(now, dnf_and(self._after_formula(f.left, letter), keep))
        if isinstance(f, (Release, StrongRelease)):
            now = self._after_formula(f.right, letter)
            return dnf_and(now, dnf_or(self._after_formula(f.left, letter), keep))
        raise TypeError(f"not in negation normal form: {f}")


def residual_true(d: DNF) -> bool:
    """The residual is ``true``: every continuation satisfies it."""
    return d == DNF_TRUE


def residual_false(d: DNF) -> bool:
    """The residual is ``false``: no continuation satisfies it."""
    return not d
