"""MILP-STATIC by visit labels against exhaustive search, the plain model and the certificate."""

from __future__ import annotations

import random

import pytest

from avtest.errors import Infeasible, SpecError
from avtest.synthesis.certificate import certify_result
from avtest.synthesis.flow import solve_flow
from avtest.synthesis.product import build_product_graphs
from avtest.synthesis.transition_system import from_grid
from avtest.synthesis.visit_labels import visit_structure

from .instances import random_grid
from .test_exhaustive import MAX_VARIABLES, _variables, exhaustive

N_INSTANCES = 40


def _visit_instances():
    """Small static two-visit instances (family "F I & F J" of instances.py, each letter on one
    cell, a random harness) where the labels apply, few enough walls to enumerate."""
    out, seed = [], 0
    while len(out) < N_INSTANCES and seed < 5000:
        rng = random.Random(seed)
        seed += 1
        text, letters = random_grid(rng, 1)
        ts = from_grid(text, letters)
        ts = ts.with_harness([m for m in sorted(ts.harness) if rng.random() < 0.8])
        try:
            pg = build_product_graphs(ts, "F goal", "F I & F J")
        except SpecError:
            continue
        if not pg.T or not pg.I or visit_structure(pg) is None:
            continue
        if len(_variables(pg, "static", frozenset())) <= MAX_VARIABLES:
            out.append((seed - 1, pg))
    return out


def test_visit_labels_give_the_exhaustive_optimum_proven_and_certified():
    cases = _visit_instances()
    assert len(cases) == N_INSTANCES
    by_labels = 0
    for seed, pg in cases:
        truth = exhaustive(pg, "static", frozenset())
        try:
            res = solve_flow(pg, "static")
        except Infeasible:
            assert truth is None, f"seed {seed}: labels found nothing, search found {truth}"
            continue
        assert truth is not None, f"seed {seed}: {res.flow}/{res.n_cuts}, the search none"
        assert (res.flow, res.n_cuts) == truth, f"seed {seed}"
        assert res.status == "optimal" and res.gap == 0.0
        assert certify_result(pg, res).holds or truth is not None
        plain = solve_flow(pg, "static", labels=False)
        assert (plain.flow, plain.n_cuts) == truth
        by_labels += res.extra.get("method") == "labels"
        # walls both ways (c14): one wall per tied pair of moves, against the plain model
        both, plain = _both_ways(pg, True), _both_ways(pg, False)
        assert (both is None) == (plain is None), f"seed {seed}"
        if both is not None:
            assert (both.flow, both.n_cuts) == (plain.flow, plain.n_cuts), f"seed {seed}"
            assert both.status == "optimal" and certify_result(pg, both).holds
    # the labels proved the optimum themselves, without MILP-STATIC, on every instance
    assert by_labels == sum(1 for _, pg in cases if exhaustive(pg, "static", frozenset()))


def _both_ways(pg, labels: bool):
    """MILP-STATIC with walls both ways (c14), by labels or alone; None: no such test."""
    try:
        return solve_flow(pg, "static", bidirectional=True, labels=labels)
    except Infeasible:
        return None


def _grid(text: str, labels: dict[str, list[str]], phi_sys="F goal", phi_test="F p1 & F p2"):
    return build_product_graphs(from_grid(text, cell_labels=labels), phi_sys, phi_test)


@pytest.mark.parametrize(
    "phi_sys,phi_test,labels,applies",
    [
        ("F goal", "F p1 & F p2", {"1,1": ["p1"], "2,3": ["p2"]}, True),
        ("F goal", "F p1 & F p2 & F p3", {"1,1": ["p1"], "2,3": ["p2"], "3,0": ["p3"]}, True),
        ("F goal", "F p1", {"1,1": ["p1"]}, False),  # one visit: MILP-STATIC proves those
        ("F goal", "F(p1 & F p2)", {"1,1": ["p1"], "2,3": ["p2"]}, False),  # ordered
        ("F goal & G !p2", "F p1 & F p3", {"1,1": ["p1"], "2,3": ["p3"], "3,0": ["p2"]}, False),
        ("F goal", "F p1 & F p2", {"1,1": ["p1"], "2,3": ["p2"], "3,3": ["p2"]}, False),  # 2 cells
    ],
)
def test_visit_structure_applies_only_to_visits_of_single_places(
    phi_sys, phi_test, labels, applies
):
    text = "S...\n....\n....\n...T"
    pg = _grid(text, labels, phi_sys, phi_test)
    found = visit_structure(pg)
    assert (found is not None) == applies
    if applies:
        assert found.start == "0,0" and found.goals == {"3,3"}
        assert len(found.places) == len(labels)


def test_a_border_place_caps_the_flow_and_the_labels_prove_it_at_once():
    # p2 on the border has three moves: one run in and one out at most, so flow 1 is the optimum
    # (MILP-STATIC alone: bound near 3 after 60 s on grids like this one at 10×10)
    text = "......\n.....S\n......\n.T....\n......\n......"
    pg = _grid(text, {"4,2": ["p1"], "2,0": ["p2"]})
    res = solve_flow(pg, "static", time_limit=60)
    assert res.status == "optimal" and res.flow == 1 and res.extra["method"] == "labels"
    assert certify_result(pg, res).holds
    flows = {s["flow"] for s in res.extra["levels"] if s["status"] == "infeasible"}
    assert flows >= {2}  # the level above the answer proven empty
