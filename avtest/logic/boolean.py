"""Formulas as Boolean functions of their temporal blocks, and two-level simplification.

A *block* is a maximal subformula that is not a Boolean connective: an atom, or a formula whose
top operator is temporal (``G(p -> F q)``, ``F goal``). Every formula is a Boolean function of
its blocks. Treating blocks as independent variables is sound (equal Boolean functions give
equivalent formulas), which makes two things cheap and exact:

* :func:`boolean_clauses`: the formula as a disjunction of clauses (positive and negative blocks);
  the decision procedures of :mod:`avtest.contracts.arena` check each clause with automata;
* :func:`simplify`: a short equivalent formula (a prime-implicant cover of the truth table, in
  disjunctive or conjunctive form, whichever prints shorter), optionally modulo a care formula:
  ``simplify(g, care=a)`` returns g' with ``a & g'`` equivalent to ``a & g``. The contract algebra
  uses it to keep results readable (Section 2.1's saturated forms).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from avtest.logic.ltl import (
    FALSE,
    TRUE,
    And,
    Const,
    Equiv,
    Formula,
    Implies,
    Not,
    Or,
    Xor,
    conj,
    disj,
    neg,
)

__all__ = [
    "blocks",
    "boolean_clauses",
    "simplify",
    "sum_of_products",
    "truth_table",
    "cover",
    "MAX_BLOCKS",
]

MAX_BLOCKS = 16
_BOOLEAN = (Not, And, Or, Implies, Equiv, Xor, Const)


def blocks(*formulas: Formula) -> tuple[Formula, ...]:
    """The blocks of the formulas, in printed order."""
    found: set[Formula] = set()

    def walk(f: Formula) -> None:
        if isinstance(f, Const):
            return
        if isinstance(f, _BOOLEAN):
            for c in f.children:
                walk(c)
        else:
            found.add(f)

    for f in formulas:
        walk(f)
    return tuple(sorted(found, key=str))


def truth_table(f: Formula, block_list: Sequence[Formula]) -> np.ndarray:
    """f's value for every assignment to the blocks (bit i of the row index ↔ block i)."""
    n = len(block_list)
    rows = np.arange(1 << n, dtype=np.int64)
    index = {b: i for i, b in enumerate(block_list)}

    def ev(g: Formula) -> np.ndarray:
        if isinstance(g, Const):
            return np.full(1 << n, g.value, dtype=bool)
        if isinstance(g, Not):
            return ~ev(g.arg)
        if isinstance(g, And):
            out = np.ones(1 << n, dtype=bool)
            for a in g.args:
                out &= ev(a)
            return out
        if isinstance(g, Or):
            out = np.zeros(1 << n, dtype=bool)
            for a in g.args:
                out |= ev(a)
            return out
        if isinstance(g, Implies):
            return ~ev(g.left) | ev(g.right)
        if isinstance(g, Equiv):
            return ev(g.left) == ev(g.right)
        if isinstance(g, Xor):
            return ev(g.left) != ev(g.right)
        return (rows >> index[g] & 1).astype(bool)

    return ev(f)


def cover(minterms: set[int], dont_care: set[int], n: int) -> list[tuple[int, int]]:
    """Cubes (care mask, value) covering the minterms, each expanded greedily into the allowed set.

    Every cube lies inside minterms ∪ dont_care and every minterm is in some cube. The cubes
    are grown from the smallest uncovered minterm, one variable at a time in index order, and
    a cube whose minterms the others cover is dropped (in order); the sets are boolean arrays
    over all 2^n minterms, a cube's members those m with m & care = value.
    """
    size = 1 << n
    index = np.arange(size, dtype=np.int64)
    full = size - 1

    def members(care: int, value: int) -> np.ndarray:
        return (index & care) == value

    def of(ms: set[int]) -> np.ndarray:
        out = np.zeros(size, dtype=bool)
        out[list(ms)] = True
        return out

    on = of(minterms)
    allowed = on | of(dont_care)
    remaining = on.copy()
    cubes: list[tuple[int, int]] = []
    while remaining.any():
        m = int(np.argmax(remaining))  # the smallest uncovered minterm
        care, value = full, m
        for i in range(n):
            trial_care = care & ~(1 << i)
            trial_value = value & trial_care
            if allowed[members(trial_care, trial_value)].all():
                care, value = trial_care, trial_value
        cubes.append((care, value))
        remaining &= ~members(care, value)
    # drop cubes made redundant by later, larger ones
    masks = [members(*cube) for cube in cubes]
    kept: list[int] = []
    for i in range(len(cubes)):
        covered = np.zeros(size, dtype=bool)
        for o in kept + list(range(i + 1, len(cubes))):
            covered |= masks[o]
        if (masks[i] & on & ~covered).any():
            kept.append(i)
    return [cubes[i] for i in kept]


def _cube_formula(cube: tuple[int, int], literals: Sequence[Formula]) -> Formula:
    care, value = cube
    return conj(
        *(lit if value >> i & 1 else neg(lit) for i, lit in enumerate(literals) if care >> i & 1)
    )


def _sum_of_products(on: set[int], dc: set[int], lits: Sequence[Formula]) -> Formula:
    if not on:
        return FALSE
    if len(on | dc) == 1 << len(lits):
        return TRUE
    return disj(*(_cube_formula(c, lits) for c in cover(on, dc, len(lits))))


def _product_of_sums(on: set[int], dc: set[int], lits: Sequence[Formula]) -> Formula:
    everything = set(range(1 << len(lits)))
    off = everything - on - dc
    return neg_nnf(_sum_of_products(off, dc, lits))


def neg_nnf(f: Formula) -> Formula:
    """Negation pushed through & and | down to the blocks (blocks keep a plain !)."""
    if isinstance(f, Const):
        return Const(not f.value)
    if isinstance(f, And):
        return disj(*(neg_nnf(a) for a in f.args))
    if isinstance(f, Or):
        return conj(*(neg_nnf(a) for a in f.args))
    return neg(f)


def boolean_clauses(f: Formula) -> list[tuple[frozenset[Formula], frozenset[Formula]]]:
    """f as a disjunction of clauses (positive blocks, negative blocks); [] when f is false."""
    block_list = blocks(f)
    if len(block_list) > MAX_BLOCKS:
        return _clauses_by_expansion(f)
    table = truth_table(f, block_list)
    on = {int(i) for i in np.flatnonzero(table)}
    out = []
    for care, value in cover(on, set(), len(block_list)):
        pos = frozenset(b for i, b in enumerate(block_list) if care >> i & 1 and value >> i & 1)
        negs = frozenset(
            b for i, b in enumerate(block_list) if care >> i & 1 and not value >> i & 1
        )
        out.append((pos, negs))
    return out


def _clauses_by_expansion(f: Formula) -> list[tuple[frozenset[Formula], frozenset[Formula]]]:
    """DNF by distribution (for formulas with too many blocks for a truth table)."""

    def dnf(g: Formula, positive: bool) -> list[tuple[frozenset, frozenset]]:
        if isinstance(g, Const):
            return [(frozenset(), frozenset())] if g.value == positive else []
        if isinstance(g, Not):
            return dnf(g.arg, not positive)
        if isinstance(g, Implies):
            return dnf(Or((Not(g.left), g.right)), positive)
        if isinstance(g, Equiv):
            a, b = g.left, g.right
            return dnf(Or((And((a, b)), And((Not(a), Not(b))))), positive)
        if isinstance(g, Xor):
            return dnf(Not(Equiv(g.left, g.right)), positive)
        if isinstance(g, (And, Or)):
            is_and = isinstance(g, And) == positive
            parts = [dnf(a, positive) for a in g.args]
            if not is_and:
                return [c for p in parts for c in p]
            out = [(frozenset(), frozenset())]
            for p in parts:
                out = [
                    (a[0] | b[0], a[1] | b[1])
                    for a in out
                    for b in p
                    if not ((a[0] | b[0]) & (a[1] | b[1]))
                ]
            return out
        return [(frozenset({g}), frozenset())] if positive else [(frozenset(), frozenset({g}))]

    return dnf(f, True)


def simplify(f: Formula, care: Formula | None = None) -> Formula:
    """A short formula g with g ≡ f (or ``care & g ≡ care & f``), by two-level minimization.

    Returns whichever of f, its minimal sum of products and its minimal product of sums prints
    shortest (f on ties); f is returned as is when it has more than MAX_BLOCKS blocks.
    """
    block_list = blocks(f) if care is None else blocks(f, care)
    if len(block_list) > MAX_BLOCKS:
        return f
    table = truth_table(f, block_list)
    care_table = np.ones_like(table) if care is None else truth_table(care, block_list)
    on = {int(i) for i in np.flatnonzero(table & care_table)}
    dc = {int(i) for i in np.flatnonzero(~care_table)}
    candidates = [f, _sum_of_products(on, dc, block_list), _product_of_sums(on, dc, block_list)]
    return min(candidates, key=lambda g: len(str(g)))  # the first (f itself) wins ties


def sum_of_products(f: Formula) -> Formula:
    """f as a minimal disjunction of conjunctions of (negated) blocks, f if too many blocks."""
    block_list = blocks(f)
    if len(block_list) > MAX_BLOCKS:
        return f
    on = {int(i) for i in np.flatnonzero(truth_table(f, block_list))}
    return _sum_of_products(on, set(), block_list)
