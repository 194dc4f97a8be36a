"""The flow after I never needs to come back into R behind static walls (static_region.py).

Checked from the definitions, with networkx max flows: for random wall sets that block every
bypass, R is what S reaches in G minus I under the walls; removing every edge (k, z) the module
names with z in R leaves the max flow of G under the walls unchanged. So the rows f_k ≤ 1 − μ_z
lose no flow value for any feasible wall set, not only on the MILP's answers.
"""

from __future__ import annotations

import random

import networkx as nx
import pytest

from avtest.errors import Inconsistent, SpecError
from avtest.synthesis.flow import bypass_region
from avtest.synthesis.product import build_product_graphs
from avtest.synthesis.static_region import flow_after_i_outside_region
from avtest.synthesis.transition_system import from_grid

from .instances import random_grid

SINGLE_VISITS = [("F goal", "F I"), ("F goal & G(p -> F q)", "F p"), ("F goal & G !u", "F I")]


def _max_flow(pg, removed: set[int]) -> int:
    g = nx.DiGraph()
    g.add_nodes_from(["S*", "T*"])
    for k, (u, v) in enumerate(pg.G.edges):
        if k not in removed and k not in pg.no_flow:
            g.add_edge(u, v, capacity=1)
    g.add_edge("S*", pg.source, capacity=10**6)
    for t in pg.T:
        g.add_edge(t, "T*", capacity=10**6)
    return int(nx.maximum_flow_value(g, "S*", "T*"))


def _walled(pg, walls: set[tuple[str, str]]) -> set[int]:
    return {k for k in range(len(pg.G.edges)) if pg.G.transition(k) in walls}


def _reach_without_i(pg, cut: set[int]) -> set[int]:
    seen, stack = {pg.source}, [pg.source]
    while stack:
        x = stack.pop()
        for k in pg.G.out[x]:
            y = pg.G.edges[k][1]
            if k not in cut and y not in pg.I and y not in seen:
                seen.add(y)
                stack.append(y)
    return seen


def _bypass_free_walls(pg, rng: random.Random) -> set[tuple[str, str]]:
    """Random walls (harness moves), then, while a bypass is left, the moves of a min cut of
    G minus I between S and T added: a wall set with no path S → T avoiding I."""
    moves = sorted(pg.ts.harness)
    walls = {m for m in moves if rng.random() < 0.15}
    for _ in range(20):
        cut = _walled(pg, walls)
        reach = _reach_without_i(pg, cut)
        if not reach & pg.T:
            return walls
        g = nx.DiGraph()
        for k, (u, v) in enumerate(pg.G.edges):
            if u in pg.I or v in pg.I or k in cut:
                continue
            free = pg.G.transition(k) not in pg.ts.harness
            g.add_edge(u, v, capacity=10**6 if free else 1)
        for t in pg.T:
            if t in g:
                g.add_edge(t, "T*", capacity=10**6)
        _, (side, _) = nx.minimum_cut(g, pg.source, "T*")
        new = {
            pg.G.transition(k)
            for k, (u, v) in enumerate(pg.G.edges)
            if u in side and v not in side and v in g and pg.G.transition(k) in pg.ts.harness
        }
        if not new:
            return set()  # the harness cannot block the bypass
        walls |= new
    return set()


def _instances(n: int):
    rng = random.Random(7)
    made = 0
    while made < n:
        phi_sys, phi_test = rng.choice(SINGLE_VISITS)
        family = {"F I": 0, "F p": 3}.get(phi_test, 0) if "!u" not in phi_sys else 4
        text, letters = random_grid(rng, family)
        try:
            pg = build_product_graphs(from_grid(text, letters), phi_sys, phi_test)
        except (Inconsistent, SpecError):
            continue
        if not pg.T or not pg.I or pg.source in pg.I:
            continue
        made += 1
        yield pg, rng


def test_removing_the_named_edges_behind_r_keeps_every_max_flow():
    checked = with_rows = 0
    for pg, rng in _instances(120):
        region = bypass_region(pg)
        nodes = {pg.source} | {v for k in region for v in pg.G.edges[k]}
        pairs = flow_after_i_outside_region(pg, region, nodes)
        with_rows += bool(pairs)
        for _ in range(6):
            walls = _bypass_free_walls(pg, rng)
            if not walls:
                continue
            cut = _walled(pg, walls)
            reach = _reach_without_i(pg, cut)
            dropped = {k for k, z in pairs if z in reach}
            assert _max_flow(pg, cut | dropped) == _max_flow(pg, cut), (pg.ts, walls)
            checked += 1
    assert checked >= 300 and with_rows >= 40  # the check is not vacuous


def test_bench_grid_has_rows_and_two_entries_have_none():
    """On an open 10×10 grid with one visit the rows exist (the bench's case); with the
    objective's letter on two cells I is entered at two nodes and the argument gives none."""
    grid = "\n".join(["S........."] + [".........."] * 8 + [".........T"])
    one = build_product_graphs(from_grid(grid, cell_labels={"3,4": ["p"]}), "F goal", "F p")
    region = bypass_region(one)
    nodes = {one.source} | {v for k in region for v in one.G.edges[k]}
    pairs = flow_after_i_outside_region(one, region, nodes)
    assert len(pairs) > 100
    assert all(k not in one.no_flow and set(one.G.edges[k]) <= one.I for k, _ in pairs)
    two = build_product_graphs(
        from_grid(grid, cell_labels={"3,4": ["p"], "6,2": ["p"]}), "F goal", "F p"
    )
    region = bypass_region(two)
    nodes = {two.source} | {v for k in region for v in two.G.edges[k]}
    assert flow_after_i_outside_region(two, region, nodes) == []


@pytest.mark.parametrize("phi_test", ["F p & F r", "F(p & F r)"])
def test_more_than_one_visit_gets_no_rows(phi_test):
    """Two visits: the flow after I starts where an earlier history's R may be (two entries
    into I, or an entry place inside R), so no rows."""
    grid = "\n".join(["S....."] + ["......"] * 4 + [".....T"])
    pg = build_product_graphs(
        from_grid(grid, cell_labels={"2,1": ["p"], "3,4": ["r"]}), "F goal", phi_test
    )
    region = bypass_region(pg)
    nodes = {pg.source} | {v for k in region for v in pg.G.edges[k]}
    assert flow_after_i_outside_region(pg, region, nodes) == []
