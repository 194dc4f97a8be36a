"""MILP-REACTIVE by labels (reactive_labels.py) against exhaustive search, the plain model and
the certificate, on every family of instances.py (one visit, two visits in any order or in
order, a reaction, a safety term)."""

from __future__ import annotations

import itertools

from avtest.errors import Infeasible
from avtest.synthesis.certificate import certify_result
from avtest.synthesis.flow import solve_flow
from avtest.synthesis.product import build_product_graphs
from avtest.synthesis.reactive_labels import _leaving_moves, nodes_before_i
from avtest.synthesis.transition_system import from_grid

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


# two reactions and both places to visit: the system's pending layers are histories before I
TWO_REACTIONS = ("F goal & G(p -> F q) & G(r -> F s)", "F p & F r")
TWO_REACTION_GRIDS = [
    ("...\n..T\n..S", {"2,1": ["p"], "1,0": ["q"], "0,0": ["r"], "0,2": ["s"]}),
    ("...\n.S.\n.T.", {"0,2": ["p"], "2,2": ["q"], "1,0": ["r"], "0,0": ["s"]}),
    # (its blocks' planar cycles once had a root no arc leaves: an empty path passed for one)
    ("...\nT..\n..S", {"0,1": ["p"], "1,2": ["q"], "1,1": ["r"], "2,1": ["s"]}),
]


def _fewer_cuts_keep(pg, flow: int, most: int) -> bool:
    """Whether some valid reactive cut set of at most ``most`` cut edges keeps ``flow`` (the
    search of test_exhaustive, by size)."""
    from .test_exhaustive import _blocks_bypass, _flow, _system_feasible, _variables

    groups = _variables(pg, "reactive", frozenset())
    for size in range(most + 1):
        for combo in itertools.combinations(range(len(groups)), size):
            cut = {k for i in combo for k in groups[i]}
            if len(cut) > most or not _blocks_bypass(pg, cut):
                continue
            if _system_feasible(pg, cut, set()) and _flow(pg, cut) >= flow:
                return True
    return False


def test_two_reactions_labels_agree_with_the_plain_model_and_the_search():
    """The system's way to its goal may take a move G has no edge for in a pending history
    (into the goal, once the obligation is met): such a move leaves the history's labels too.
    Counted only over G's edges, the labels proved 1/3 on the first grid, where 1/2 holds."""
    for text, letters in TWO_REACTION_GRIDS:
        pg = build_product_graphs(from_grid(text, cell_labels=letters), *TWO_REACTIONS)
        res = solve_flow(pg, "reactive")
        plain = solve_flow(pg, "reactive", labels=False)
        assert res.extra.get("method") == "labels" and res.status == "optimal", text
        assert (res.flow, res.n_cuts) == (plain.flow, plain.n_cuts), text
        assert certify_result(pg, res).holds, text
        if res.n_cuts <= 3:
            assert not _fewer_cuts_keep(pg, res.flow, res.n_cuts - 1), text


def test_a_pending_history_leaves_its_labels_into_the_goal():
    text, letters = TWO_REACTION_GRIDS[0]
    pg = build_product_graphs(from_grid(text, cell_labels=letters), *TWO_REACTIONS)
    before, _ = nodes_before_i(pg)
    goal = next(pg.G.nodes[u][0] for u in pg.T)
    for q in {pg.history(u) for u in before}:
        inside = {u for u in before if pg.history(u) == q}
        steps = {pg.G.nodes[pg.G.edges[k][1]][0] for u in inside - pg.T for k in pg.G.out[u]}
        beside = any(goal in pg.ts.successors(pg.G.nodes[u][0]) for u in inside - pg.T)
        if beside and goal not in steps:  # a pending history: G has no move into the goal
            assert goal in _leaving_moves(pg, inside)
            break
    else:
        raise AssertionError("no pending history beside the goal")
