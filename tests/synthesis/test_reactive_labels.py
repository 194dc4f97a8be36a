"""MILP-REACTIVE by labels (reactive_labels.py) against exhaustive search, the plain model and
the certificate, on every family of instances.py (one visit, two visits in any order or in
order, a reaction, a safety term)."""

from __future__ import annotations

from avtest.errors import Infeasible
from avtest.synthesis.certificate import certify_result
from avtest.synthesis.flow import solve_flow

from .instances import FAMILIES
from .test_exhaustive import exhaustive, small_reactive_instance

PER_FAMILY = 8


def _instances():
    """PER_FAMILY small reactive instances of each family (small_reactive_instance)."""
    out, seed = [], 0
    counts = [0] * len(FAMILIES)
    while min(counts) < PER_FAMILY and seed < 20000:
        seed += 1
        family = seed % len(FAMILIES)
        if counts[family] >= PER_FAMILY:
            continue
        pg = small_reactive_instance(seed - 1, family)
        if pg is not None:
            out.append((seed - 1, family, pg))
            counts[family] += 1
    return out


def test_reactive_labels_give_the_exhaustive_optimum_proven_and_certified():
    cases = _instances()
    assert len(cases) == PER_FAMILY * len(FAMILIES)
    answers = by_labels = 0
    families = set()
    for seed, family, pg in cases:
        truth = exhaustive(pg, "reactive", frozenset())
        try:
            res = solve_flow(pg, "reactive")
        except Infeasible:
            assert truth is None, f"seed {seed}: labels found nothing, search found {truth}"
            continue
        assert truth is not None, f"seed {seed}: {res.flow}/{res.n_cuts}, the search none"
        assert (res.flow, res.n_cuts) == truth, f"seed {seed} (family {family})"
        assert res.status == "optimal" and res.gap == 0.0
        assert certify_result(pg, res).holds, f"seed {seed}"
        plain = solve_flow(pg, "reactive", labels=False)
        assert (plain.flow, plain.n_cuts) == truth, f"seed {seed}"
        answers += 1
        families.add(family)
        by_labels += res.extra.get("method") == "labels"
    # most instances have a test, in every family, and the labels proved every optimum
    assert answers >= len(cases) // 2 and len(families) == len(FAMILIES)
    assert by_labels == answers
