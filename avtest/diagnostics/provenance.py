"""Term provenance from Farkas certificates (the edges of Def. 5.3, without Pacti internals).

A term ``c·x <= d`` is implied by a (feasible) set of terms ``a_j·x <= b_j`` exactly when there
are multipliers ``λ_j >= 0`` with ``Σ λ_j a_j = c`` and ``Σ λ_j b_j <= d`` (Farkas' lemma). The
terms with ``λ_j > 0`` are the ones *used* to produce the term. We look for a certificate of
minimal support (a small MILP solved with HiGHS through PuLP: a binary per candidate term,
minimising the weighted number of terms used), then recompute the multipliers on that support
exactly in rational arithmetic and check the certificate before it is recorded.

A minimal-support certificate has linearly independent columns ``a_j`` (otherwise a null-space
direction would let one multiplier reach zero), so its multipliers are the unique solution of
``A_S λ = c``: that is how the exact multipliers are obtained.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from itertools import combinations

from avtest.diagnostics.terms import Term

#: Bound on a multiplier in the support MILP (λ_j <= BIG_M z_j); certificates are exact anyway.
BIG_M = 1e4
_banner_silenced = False


@dataclass(frozen=True)
class Certificate:
    """Exact Farkas certificate: ``Σ λ_j t_j`` yields the target term (λ_j > 0)."""

    support: tuple[tuple[str, Fraction], ...]  # (candidate id, multiplier)

    @property
    def ids(self) -> list[str]:
        """The ids of the terms used."""
        return [i for i, _ in self.support]


def check_certificate(target: Term, used: Sequence[tuple[Term, Fraction]]) -> bool:
    """Exact check: every λ > 0, ``Σ λ a = c`` and ``Σ λ b <= d``."""
    if any(lam <= 0 for _, lam in used):
        return False
    total: dict[str, Fraction] = {}
    const = Fraction(0)
    for term, lam in used:
        for v, c in term.coeffs:
            total[v] = total.get(v, Fraction(0)) + lam * c
        const += lam * term.const
    want = dict(target.coeffs)
    for v in set(total) | set(want):
        if total.get(v, Fraction(0)) != want.get(v, Fraction(0)):
            return False
    return const <= target.const


def _solve_exact(target: Term, terms: Sequence[Term]) -> list[Fraction] | None:
    """The unique solution λ of ``Σ λ_j a_j = c`` (Gaussian elimination), or None."""
    variables = sorted(target.vars.union(*(t.vars for t in terms)))
    n = len(terms)
    rows = [[t.coeff(v) for t in terms] + [target.coeff(v)] for v in variables]
    pivots: list[int] = []
    r = 0
    for col in range(n):
        p = next((i for i in range(r, len(rows)) if rows[i][col] != 0), None)
        if p is None:
            return None  # dependent columns: not a minimal support
        rows[r], rows[p] = rows[p], rows[r]
        piv = rows[r][col]
        rows[r] = [x / piv for x in rows[r]]
        for i in range(len(rows)):
            if i != r and rows[i][col] != 0:
                f = rows[i][col]
                rows[i] = [a - f * b for a, b in zip(rows[i], rows[r], strict=True)]
        pivots.append(col)
        r += 1
    if any(row[n] != 0 for row in rows[r:]):
        return None  # inconsistent
    return [rows[i][n] for i in range(n)]


def _exact_on(
    target: Term, cands: Sequence[tuple[str, Term]], idx: Sequence[int]
) -> Certificate | None:
    lams = _solve_exact(target, [cands[i][1] for i in idx])
    if lams is None:
        return None
    used = [(cands[i][1], lam) for i, lam in zip(idx, lams, strict=True)]
    if not check_certificate(target, used):
        return None
    return Certificate(tuple((cands[i][0], lam) for i, lam in zip(idx, lams, strict=True)))


def _silence_highs_banner() -> None:
    """highspy prints a banner on stdout when its first solver is made; keep --json clean."""
    global _banner_silenced
    if _banner_silenced:
        return
    _banner_silenced = True
    try:
        import highspy
    except ImportError:  # pragma: no cover - highspy is a dependency
        return
    import sys

    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def _support_milp(
    target: Term, cands: Sequence[tuple[str, Term]], weights: Sequence[float]
) -> list[int] | None:
    """Indices of a minimum-weight support (HiGHS MILP), or None if the target is not implied."""
    import pulp

    _silence_highs_banner()
    prob = pulp.LpProblem("farkas_support", pulp.LpMinimize)
    add = getattr(prob, "add_variable", None)  # PuLP >= 3.3; LpVariable(...) before
    make = add if add is not None else pulp.LpVariable
    lam = [make(f"lam_{j}", lowBound=0) for j in range(len(cands))]
    use = [make(f"use_{j}", cat="Binary") for j in range(len(cands))]
    prob += pulp.lpSum(w * z for w, z in zip(weights, use, strict=True))
    for x, z in zip(lam, use, strict=True):
        prob += x <= BIG_M * z
    variables = sorted(target.vars.union(*(t.vars for _, t in cands)))
    for v in variables:
        prob += (
            pulp.lpSum(
                float(t.coeff(v)) * x for (_, t), x in zip(cands, lam, strict=True) if t.coeff(v)
            )
            == float(target.coeff(v)),
            f"var_{v}",
        )
    prob += pulp.lpSum(float(t.const) * x for (_, t), x in zip(cands, lam, strict=True)) <= float(
        target.const
    )
    prob.solve(pulp.HiGHS(msg=False, mip_feasibility_tolerance=1e-9, random_seed=0))
    if pulp.LpStatus[prob.status] != "Optimal":
        return None
    return [j for j, x in enumerate(lam) if (x.value() or 0.0) > 1e-7]


def implication_certificate(
    target: Term, candidates: Sequence[tuple[str, Term]], weights: Sequence[float] | None = None
) -> Certificate | None:
    """A checked Farkas certificate of minimal support that *candidates* imply *target*.

    *weights* (default 1 each) break ties between supports of the same size: the MILP minimises
    ``Σ w_j`` over the terms used, so callers give weights in ``[1, 1 + 1/n)`` to keep the
    support minimal and prefer some terms. None when the candidates do not imply the target.
    """
    if not candidates:
        return None
    w = list(weights) if weights is not None else [1.0] * len(candidates)
    # Support 1 (a term passed through, or a stronger copy) is checked exactly without a solver.
    singles = []
    key = target.key()
    for j, (_, t) in enumerate(candidates):
        cert = _exact_on(target, candidates, [j])
        if cert is not None:
            singles.append((t.key() != key, w[j], j, cert))
    if singles:  # an identical copy first, then the lightest
        return min(singles, key=lambda s: s[:3])[3]
    support = _support_milp(target, candidates, w)
    if support is None:
        return None
    cert = _exact_on(target, candidates, support)
    if cert is not None:
        return cert
    # The solver's support was not exact (tolerances): search its subsets exactly, smallest first.
    for size in range(1, len(support) + 1):
        for idx in combinations(support, size):
            cert = _exact_on(target, candidates, idx)
            if cert is not None:
                return cert
    return None


def brute_force_min_support(target: Term, candidates: Sequence[tuple[str, Term]]) -> int | None:
    """The size of a smallest exact certificate, by enumerating subsets (tests, small inputs)."""
    for size in range(1, len(candidates) + 1):
        for idx in combinations(range(len(candidates)), size):
            if _exact_on(target, candidates, idx) is not None:
                return size
    return None
