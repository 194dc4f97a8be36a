"""Product graphs B_π, G, G_sys, S/I/T, S_G, S_Gsys, Gr, Gr_static (Defs. 4.6, 4.12–4.15)."""

from __future__ import annotations

import pytest

from avtest.errors import SpecError
from avtest.synthesis.product import build_product_graphs
from avtest.synthesis.transition_system import from_grid


@pytest.fixture
def example_4_2():
    ts = from_grid("..T\nS..", cell_labels={"0,0": ["I1"], "1,2": ["I2"]})
    return build_product_graphs(ts, "F goal", "F I1 & F I2")


@pytest.fixture
def example_4_1():
    ts = from_grid("T.a.T\n.....\na.S.a", {"a": ["I"]})
    return build_product_graphs(ts, "F goal", "F I")


def test_example_4_2_sizes_match_table_A1(example_4_2):
    sizes = example_4_2.sizes()
    assert sizes["B_pi"] == [8, 27]
    assert sizes["B_sys"] == [2, 3] and sizes["B_test"] == [4, 9]
    assert sizes["T"] == [6, 17]
    assert sizes["G"] == [20, 56]


def test_example_4_1_sizes_match_table_A1(example_4_1):
    sizes = example_4_1.sizes()
    assert sizes["B_pi"] == [4, 9]
    assert sizes["T"] == [15, 53]
    assert sizes["G"] == [27, 96]


def test_node_sets(example_4_2):
    pg = example_4_2
    acc_sys, acc_test = pg.b_sys.accepting, pg.b_test.accepting
    assert pg.G.nodes[pg.source] == ("1,0", pg.history(pg.source))
    for u, (s, q) in enumerate(pg.G.nodes):
        qs, qt = pg.components[q]
        assert (u in pg.T) == (qs in acc_sys)
        assert (u in pg.I) == (qt in acc_test and qs not in acc_sys)
        if u in pg.T:
            assert s == "0,2"
    # I: both I1 and I2 seen, not at the goal; T: at the goal, some with the test objective met
    assert {pg.G.nodes[u][0] for u in pg.I} == {"0,0", "0,1", "1,0", "1,1", "1,2"}
    assert {pg.G.nodes[u][0] for u in pg.T} == {"0,2"}
    assert all(pg.G_sys.nodes[t][0] == "0,2" for t in pg.T_sys)


def test_edges_follow_def_2_6(example_4_2):
    pg = example_4_2
    for k, (u, v) in enumerate(pg.G.edges):
        (s, q), (t, r) = pg.G.nodes[u], pg.G.nodes[v]
        assert (s, t) in pg.ts.transitions and s != t
        assert r == pg.b_pi.step(q, pg.ts.label(t))
        assert k in pg.Gr[q]
        assert k in pg.Gr_static[(s, t)]
    # every node is reachable from S and reaches T (the kept part)
    assert pg.T and all(pg.G.inc[v] or v == pg.source for v in range(len(pg.G.nodes)))


def test_projection_and_first_observations(example_4_2):
    pg = example_4_2
    for u in range(len(pg.G.nodes)):
        p = pg.project(u)
        assert p is not None
        assert pg.G_sys.nodes[p][0] == pg.G.nodes[u][0]
    for q, us in pg.S_G.items():
        for u in us:
            assert pg.history(u) == q
            entered = any(pg.history(pg.G.edges[k][0]) != q for k in pg.G.inc[u])
            assert entered or u == pg.source
    for vs in pg.S_Gsys.values():
        assert all(v in pg.sys_live for v in vs)


def test_unknown_proposition_is_a_spec_error():
    ts = from_grid("S.T")
    with pytest.raises(SpecError, match="labels no state"):
        build_product_graphs(ts, "F goal", "F I")


def test_pruning_drops_nodes_that_cannot_reach_T():
    # after visiting the unsafe cell u the system objective is violated forever
    ts = from_grid("S.T\nu.a", {"u": ["u"], "a": ["I"]})
    pg = build_product_graphs(ts, "F goal & G !u", "F I")
    assert all(pg.G.nodes[u][0] != "1,0" for u in range(len(pg.G.nodes)))
    assert pg.sizes()["G"][0] < 6 * pg.b_pi.n_states
