"""MILP-STATIC by labels of states (single_entry.py) against exhaustive search, the plain model
and the certificate; its reactive counterpart (reactive_labels.py) on the same instances."""

from __future__ import annotations

import random

import pytest

from avtest.errors import Infeasible, SpecError
from avtest.synthesis.certificate import certify_result
from avtest.synthesis.flow import solve_flow
from avtest.synthesis.product import build_product_graphs
from avtest.synthesis.single_entry import single_entry_structure
from avtest.synthesis.transition_system import from_grid

from .instances import random_grid
from .test_exhaustive import (
    MAX_VARIABLES,
    _blocks_bypass,
    _system_feasible,
    _variables,
    exhaustive,
)

N_INSTANCES = 30
# (family of instances.random_grid, φ_sys, φ_test): one visit, with a reaction, with a safety term
FAMILIES = [
    (0, "F goal", "F I"),
    (3, "F goal & G(p -> F q)", "F p"),
    (4, "F goal & G !u", "F I"),
]


def _instances(mode: str):
    """Small instances of each family where the labels apply, a random harness, few enough cut
    variables to enumerate."""
    out, seed = [], 0
    while len(out) < N_INSTANCES and seed < 20000:
        rng = random.Random(seed)
        seed += 1
        family, phi_sys, phi_test = FAMILIES[seed % len(FAMILIES)]
        text, letters = random_grid(rng, family)
        ts = from_grid(text, letters)
        share = 0.8 if mode == "static" else 0.6
        ts = ts.with_harness([m for m in sorted(ts.harness) if rng.random() < share])
        try:
            pg = build_product_graphs(ts, phi_sys, phi_test)
        except SpecError:
            continue
        if not pg.T or not pg.I or single_entry_structure(pg) is None:
            continue
        if len(_variables(pg, mode, frozenset())) <= MAX_VARIABLES:
            out.append((seed - 1, pg))
    return out


@pytest.mark.parametrize("mode", ["static", "reactive"])
def test_labels_give_the_exhaustive_optimum_proven_and_certified(mode):
    # reactive: reactive_labels.py on the instances where single_entry.py's structure holds
    cases = _instances(mode)
    assert len(cases) == N_INSTANCES
    answers = by_labels = 0
    for seed, pg in cases:
        truth = exhaustive(pg, mode, frozenset())
        try:
            res = solve_flow(pg, mode)
        except Infeasible:
            assert truth is None, f"seed {seed}: labels found nothing, search found {truth}"
            continue
        assert truth is not None, f"seed {seed}: {res.flow}/{res.n_cuts}, the search none"
        assert (res.flow, res.n_cuts) == truth, f"seed {seed}"
        assert res.status == "optimal" and res.gap == 0.0
        assert certify_result(pg, res).holds, f"seed {seed}"
        plain = solve_flow(pg, mode, labels=False)
        assert (plain.flow, plain.n_cuts) == truth, f"seed {seed}"
        answers += 1
        by_labels += res.extra.get("method") == "labels"
        if mode == "static":
            # walls both ways (c14): one wall per tied pair of moves, against the plain model
            both, alone = _both_ways(pg, True), _both_ways(pg, False)
            assert (both is None) == (alone is None), f"seed {seed}"
            if both is not None:
                assert (both.flow, both.n_cuts) == (alone.flow, alone.n_cuts), f"seed {seed}"
                assert both.status == "optimal" and certify_result(pg, both).holds
    # most instances have a test, and the labels proved every optimum themselves
    assert answers >= N_INSTANCES // 2
    assert by_labels == answers


def _both_ways(pg, labels: bool):
    try:
        return solve_flow(pg, "static", bidirectional=True, labels=labels)
    except Infeasible:
        return None


GRID = "S....\n.....\n.....\n....T"


@pytest.mark.parametrize(
    "phi_sys,phi_test,labels,applies",
    [
        ("F goal", "F p", {"1,2": ["p"]}, True),
        ("F goal & G !a", "F p", {"1,2": ["p"], "2,2": ["a"]}, True),
        ("F goal & G(p -> F q)", "F p", {"1,2": ["p"], "2,1": ["q"]}, True),
        ("F goal", "F p", {"1,2": ["p"], "2,3": ["p"]}, False),  # p on two cells
        ("F goal", "F p1 & F p2", {"1,2": ["p1"], "2,3": ["p2"]}, False),  # two visits
        ("F goal", "F(p1 & F p2)", {"1,2": ["p1"], "2,3": ["p2"]}, False),
    ],
)
def test_single_entry_structure(phi_sys, phi_test, labels, applies):
    pg = build_product_graphs(from_grid(GRID, cell_labels=labels), phi_sys, phi_test)
    structure = single_entry_structure(pg)
    assert (structure is not None) == applies
    if applies:
        G = pg.G
        assert G.nodes[structure.entry][0] == "1,2"
        assert structure.entry in pg.I and pg.source in structure.before
        assert all(u not in pg.I for u in structure.before)
        assert structure.after <= pg.I | pg.T


def test_reactive_labels_keep_the_system_a_way_to_its_goal():
    # walling the two moves into the corner goal blocks every bypass with the fewest cuts, but
    # then the system could not reach its goal before seeing p (c6)–(c8): the cuts must leave
    # a way through p
    grid = ".....\n.....\n..S..\n.....\n....T"
    pg = build_product_graphs(from_grid(grid, cell_labels={"0,0": ["p"]}), "F goal", "F p")
    G, before = pg.G, pg.history(pg.source)
    cage = {k for k, (u, v) in enumerate(G.edges) if v in pg.T and pg.history(u) == before}
    assert len(cage) == 2 and _blocks_bypass(pg, cage) and not _system_feasible(pg, cage, set())
    res = solve_flow(pg, "reactive")
    assert res.extra.get("method") == "labels" and res.status == "optimal"
    assert certify_result(pg, res).holds
    plain = solve_flow(pg, "reactive", labels=False)
    assert (res.flow, res.n_cuts) == (plain.flow, plain.n_cuts)
    assert res.n_cuts > 2
