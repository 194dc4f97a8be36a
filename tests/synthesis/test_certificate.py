"""The certificate catches wrong answers by graph search alone (Thm. 4.4, 4.5, Cor. 4.6)."""

from __future__ import annotations

from avtest.synthesis.certificate import certify, max_flow
from avtest.synthesis.flow import solve_flow
from avtest.synthesis.product import build_product_graphs
from avtest.synthesis.transition_system import from_grid


def example_4_2():
    ts = from_grid("..T\nS..", cell_labels={"0,0": ["I1"], "1,2": ["I2"]})
    return build_product_graphs(ts, "F goal", "F I1 & F I2")


def test_max_flow_on_small_graphs():
    # two disjoint paths 0→1→3 and 0→2→3 plus a cross edge
    edges = [(0, 1), (1, 3), (0, 2), (2, 3), (1, 2)]
    assert max_flow(4, edges, {0}, {3}, set(range(5))) == 2
    assert max_flow(4, edges, {0}, {3}, {0, 1, 4, 3}) == 1
    assert max_flow(4, edges, {0}, {3}, set()) == 0


def test_optimal_answer_certifies():
    pg = example_4_2()
    res = solve_flow(pg, "reactive")
    cert = certify(pg, res.cuts, res.flow)
    assert cert.holds
    assert cert.to_json()["bypass_flow"] == 0 and cert.to_json()["system_paths_ok"]


def test_dropping_a_cut_opens_a_bypass():
    pg = example_4_2()
    res = solve_flow(pg, "reactive")
    for k in res.cuts:
        rest = [c for c in res.cuts if c != k]
        cert = certify(pg, rest, res.flow)
        assert not cert.holds
        assert cert.bypass_flow > 0 or not cert.flow_ok


def test_no_cuts_has_a_bypass_and_wrong_flow_is_caught():
    pg = example_4_2()
    cert = certify(pg, [], 1)
    assert cert.bypass_flow >= 1 and not cert.holds
    res = solve_flow(pg, "reactive")
    assert not certify(pg, res.cuts, res.flow + 1).holds


def test_cutting_everything_leaves_the_system_without_a_path():
    pg = example_4_2()
    cuts = sorted(pg.harness_edges)
    cert = certify(pg, cuts, 0)
    assert not cert.system_paths_ok
    assert not cert.holds


def test_cut_outside_the_harness_is_caught():
    ts = from_grid("..T\nS..", cell_labels={"0,0": ["I1"], "1,2": ["I2"]})
    pg = build_product_graphs(
        ts.with_harness([("0,1", "0,2"), ("1,1", "0,1"), ("1,2", "0,2")]), "F goal", "F I1 & F I2"
    )
    res = solve_flow(pg, "reactive")
    assert certify(pg, res.cuts, res.flow).holds
    outside = [k for k in range(len(pg.G.edges)) if k not in pg.harness_edges]
    assert not certify(pg, res.cuts + outside[:1], res.flow).harness_ok


def test_static_grouping_is_checked():
    ts = from_grid("T.a.T\n.....\na.S.a", {"a": ["I"]})
    pg = build_product_graphs(ts, "F goal", "F I")
    res = solve_flow(pg, "static")
    tr = res.static_obstacles[0]
    partial = [k for k in res.cuts if k != pg.Gr_static[tr][0]]
    cert = certify(pg, partial, res.flow, frozenset(pg.Gr_static), set(res.static_obstacles))
    assert not cert.grouping_ok
