"""The greedy MILP-STATIC answer (greedy.py): certified, never better than the optimum, every
wall needed; the solver's warm start and its fallback under a time limit."""

from __future__ import annotations

import random

import pytest

from avtest.bench.flow import random_layout
from avtest.errors import Inconsistent, Infeasible, SpecError
from avtest.synthesis.certificate import certify_result
from avtest.synthesis.flow import bypass_region, cut_groups, solve_flow
from avtest.synthesis.greedy import greedy_static_cuts
from avtest.synthesis.problem import load_problem
from avtest.synthesis.product import build_product_graphs, max_flow
from avtest.synthesis.transition_system import from_grid

from .test_problem import PROBLEMS

SPECS = [
    ("F goal", "F p1", ["p1"]),
    ("F goal", "F p1 & F p2", ["p1", "p2"]),
    ("F goal", "F p1 & F p2 & F p3", ["p1", "p2", "p3"]),
    ("F goal", "F(p1 & F(p2 & F p3))", ["p1", "p2", "p3"]),
    ("F goal & G !p2", "F p1", ["p1", "p2"]),
]


def _has_bypass(pg, cut_edges: set[int]) -> bool:
    """Independent check: a path S → T in G minus I avoiding the cut edges (plain DFS)."""
    G = pg.G
    seen, stack = {pg.source}, [pg.source]
    while stack:
        x = stack.pop()
        for k in G.out[x]:
            u, y = G.edges[k]
            if k in cut_edges or k in pg.no_flow or y in pg.I or y in seen:
                continue
            if y in pg.T:
                return True
            seen.add(y)
            stack.append(y)
    return False


def _instance(seed: int):
    rng = random.Random(seed)
    phi_sys, phi_test, props = SPECS[seed % len(SPECS)]
    text, labels = random_layout(4, props, rng)
    bidirectional = rng.random() < 0.5
    return from_grid(text, cell_labels=labels), phi_sys, phi_test, bidirectional


@pytest.mark.parametrize("seed", range(30))
def test_greedy_answer_is_certified_minimal_and_no_better_than_the_optimum(seed):
    ts, phi_sys, phi_test, bidirectional = _instance(seed)
    try:
        pg = build_product_graphs(ts, phi_sys, phi_test)
    except (Inconsistent, SpecError):
        pytest.skip("inconsistent layout")
    groups = cut_groups(pg, "static", frozenset(), bidirectional)
    chosen = greedy_static_cuts(pg, groups, bypass_region(pg))
    try:
        best = solve_flow(pg, "static", bidirectional=bidirectional)
    except (Infeasible, Inconsistent):
        assert chosen is None  # no answer exists, so the greedy cannot have one
        return
    if chosen is None:
        return  # the heuristic may fail; it must not claim what is not there
    cut_edges = {k for gi in chosen for k in groups[gi]}
    G = pg.G
    flow = max_flow(
        len(G.nodes), G.edges, {pg.source}, set(pg.T), set(range(len(G.edges))) - cut_edges
    )
    assert flow >= 1 and not _has_bypass(pg, cut_edges)
    for gi in chosen:  # every wall is needed: taking it down opens a bypass
        assert _has_bypass(pg, cut_edges - set(groups[gi])), gi
    # never better than the optimum (flow first, then fewest cuts)
    assert (flow, -len(cut_edges)) <= (best.flow, -best.n_cuts)
    fixed = solve_flow(
        pg, "static", bidirectional=bidirectional, fix_cuts=sorted(cut_edges), strengthen=False
    )
    assert certify_result(pg, fixed).holds


@pytest.mark.parametrize("stem", ["exp-4-1-sequencing", "exp-4-4-multiple-visits"])
def test_thesis_problems_the_milp_cannot_finish_get_a_greedy_answer(stem):
    """Exp. 4.1 (six ordered visits, 10×10) and 4.4 (three visits, 7×5): no corridor of the
    shortest walks passes each place once, so the greedy searches for one that does."""
    problem = load_problem(PROBLEMS / f"{stem}.toml")
    pg = build_product_graphs(problem.ts, problem.phi_sys, problem.phi_test)
    groups = cut_groups(pg, "static", frozenset(), problem.bidirectional)
    chosen = greedy_static_cuts(pg, groups, bypass_region(pg))
    assert chosen is not None
    cut_edges = {k for gi in chosen for k in groups[gi]}
    assert not _has_bypass(pg, cut_edges)
    fixed = solve_flow(
        pg, "static", bidirectional=True, fix_cuts=sorted(cut_edges), strengthen=False
    )
    assert fixed.flow >= 1 and certify_result(pg, fixed).holds


def test_a_time_limit_too_short_for_the_solver_returns_the_greedy_answer():
    ts = from_grid("a...b\n.....\nT.S.c", {"a": ["I1"], "b": ["I2"], "c": ["I3"]})
    pg = build_product_graphs(ts, "F goal", "F I1 & F I2 & F I3")
    res = solve_flow(pg, "static", time_limit=0.01)
    assert res.status == "feasible" and res.flow >= 1 and res.gap is not None and res.gap >= 0
    assert res.bound is not None and res.bound >= res.objective
    assert certify_result(pg, res).holds
