"""MILP-STATIC / REACTIVE / MIXED on the thesis's examples, solvers, inconsistency, anytime."""

from __future__ import annotations

import time

import pytest

from avtest.errors import Inconsistent, Infeasible, SynthesisError
from avtest.synthesis.certificate import certify
from avtest.synthesis.flow import cut_groups, solve_flow
from avtest.synthesis.product import build_product_graphs
from avtest.synthesis.transition_system import from_grid


def example_4_2():
    ts = from_grid("..T\nS..", cell_labels={"0,0": ["I1"], "1,2": ["I2"]})
    return build_product_graphs(ts, "F goal", "F I1 & F I2")


def example_4_1():
    ts = from_grid("T.a.T\n.....\na.S.a", {"a": ["I"]})
    return build_product_graphs(ts, "F goal", "F I")


def _certify(pg, res):
    return certify(pg, res.cuts, res.flow, res.static_transitions, set(res.static_obstacles))


@pytest.mark.parametrize("solver", ["highs", "cbc"])
def test_example_4_2_reactive_flow_2_with_4_cuts(solver):
    pg = example_4_2()
    res = solve_flow(pg, "reactive", solver=solver, labels=False)  # MILP-REACTIVE itself
    assert (res.status, res.flow, res.n_cuts) == ("optimal", 2, 4)  # Table A.2
    assert res.model["binary"] == 25  # Table A.3
    assert res.solver == solver
    by_labels = solve_flow(pg, "reactive", solver=solver)  # reactive_labels.py
    assert (by_labels.status, by_labels.flow, by_labels.n_cuts) == ("optimal", 2, 4)
    assert by_labels.extra["method"] == "labels"
    cert = _certify(pg, res)
    assert cert.holds and cert.bypass_flow == 0 and cert.max_flow == 2
    # every restriction is a move of the harness out of a node of its history
    for moves in res.reactive_map.values():
        for s, t in moves:
            assert (s, t) in pg.ts.harness


def test_example_4_1_static_flow_3_four_obstacles_no_bypass():
    pg = example_4_1()
    res = solve_flow(pg, "static")
    assert (res.flow, len(res.static_obstacles)) == (3, 4)
    assert _certify(pg, res).bypass_flow == 0
    # with walls that block both directions (c14): the thesis's 14 cuts on G (Table A.2)
    res = solve_flow(pg, "static", bidirectional=True)
    assert (res.flow, res.n_cuts) == (3, 14)
    walls = {frozenset(t) for t in res.static_obstacles}
    assert len(walls) == 4
    for s, t in res.static_obstacles:
        assert (t, s) in res.static_obstacles or t in pg.ts.goals
    assert _certify(pg, res).holds


def test_static_cuts_are_grouped_by_transition():
    pg = example_4_1()
    res = solve_flow(pg, "static")
    cut = set(res.cuts)
    for tr in res.static_obstacles:
        assert set(pg.Gr_static[tr]) <= cut
    assert len({tuple(v) for v in res.reactive_map.values()}) == 1  # C(q) = C(q') (Sec. 4.6)


def test_reactive_is_never_more_restrictive_than_static():
    for pg in (example_4_1(), example_4_2()):
        r, s = solve_flow(pg, "reactive"), solve_flow(pg, "static")
        assert r.flow >= s.flow
        assert r.objective >= s.objective - 1e-9


def test_mixed_between_static_and_reactive():
    pg = example_4_2()
    static = frozenset({("1,1", "0,1"), ("0,1", "1,1")})
    m = solve_flow(pg, "mixed", static)
    r = solve_flow(pg, "reactive")
    all_static = solve_flow(pg, "mixed", frozenset(pg.ts.harness))
    s = solve_flow(pg, "static")
    assert r.objective >= m.objective >= all_static.objective - 1e-9
    assert all_static.flow >= s.flow  # the same cuts plus (c6)-(c8) can only lose answers
    assert set(m.static_obstacles) <= static
    assert _certify(pg, m).holds


def test_per_source_networks_give_the_same_answer():
    for pg in (example_4_1(), example_4_2()):  # the MILP's own networks (no labels first)
        a = solve_flow(pg, "reactive", labels=False)
        b = solve_flow(pg, "reactive", per_source=True, labels=False)
        assert (a.flow, a.n_cuts) == (b.flow, b.n_cuts)
        assert b.model["system_flows"] >= a.model["system_flows"]


def test_cut_groups_tie_both_directions_with_c14():
    pg = example_4_2()
    groups = cut_groups(pg, "reactive", bidirectional=True)
    tied = [g for g in groups if len(g) == 2]
    assert tied
    for g in tied:
        (a, b), (c, d) = (pg.G.transition(k) for k in g)
        assert (a, b) == (d, c)
        assert len({pg.history(pg.G.edges[k][0]) for k in g}) == 1


def test_inconsistent_case_i_no_path_to_goal():
    ts = from_grid("S.#.T\n..#a.", {"a": ["I"]})
    pg = build_product_graphs(ts, "F goal", "F I")
    with pytest.raises(Inconsistent, match=r"case \(i\)"):
        solve_flow(pg, "reactive")


def test_inconsistent_case_ii_no_path_through_I():
    # I lies behind the goal: S reaches T, but never through I
    ts = from_grid("S.T#\n##.a", {"a": ["I"]})
    ts = ts.with_harness(ts.harness)
    pg = build_product_graphs(ts, "F goal", "F I")
    with pytest.raises(Inconsistent, match=r"case \(ii\)"):
        solve_flow(pg, "static")


def test_infeasible_when_the_harness_cannot_block_the_bypass():
    ts = from_grid("S.T\na..", {"a": ["I"]})
    ts = ts.with_harness([])
    pg = build_product_graphs(ts, "F goal", "F I")
    with pytest.raises(Infeasible):
        solve_flow(pg, "reactive")


def test_anytime_returns_best_solution_with_status_and_certificate():
    """Under a time limit the answer is the best found so far, with its status, gap and bound;
    nothing found yet is said as such, never "infeasible". The limits are fractions and
    multiples of this machine's own exact solve time, so a slow machine shifts them alike; the
    last (twice the exact time, at least 4 s) must return an answer."""
    ts = from_grid("a...b\n.....\nT.S.c", {"a": ["I1"], "b": ["I2"], "c": ["I3"]})
    pg = build_product_graphs(ts, "F goal", "F I1 & F I2 & F I3")
    start = time.perf_counter()
    exact = solve_flow(pg, "static")
    exact_seconds = time.perf_counter() - start
    assert exact.status == "optimal"
    limits = [exact_seconds * share for share in (0.05, 0.2, 0.5)] + [max(4.0, 2 * exact_seconds)]
    seen = []
    for limit in limits:
        try:
            res = solve_flow(pg, "static", time_limit=limit)
        except Infeasible as e:
            assert limit != limits[-1], f"no solution within {limit:.1f} s"
            assert "time limit" in str(e)  # nothing found yet: said so, not "infeasible"
            continue
        seen.append(res.status)
        assert res.status in ("feasible", "optimal")
        assert 1 <= res.flow <= exact.flow
        assert res.objective <= exact.objective + 1e-9
        if res.status == "feasible":
            assert res.gap is not None and res.gap > 0
            assert res.bound is not None and res.bound >= exact.objective - 1e-6
        else:
            assert (res.flow, res.n_cuts) == (exact.flow, exact.n_cuts)
        cert = _certify(pg, res)
        assert cert.bypass_flow == 0 and cert.flow_ok
    assert seen


def test_levels_prove_the_levels_above_the_optimum_empty():
    """Solved level by level (the default), the answer is the one-shot MILP's, and each flow
    level above it was proven empty before the optimum's level was solved."""
    for pg, mode in ((example_4_2(), "reactive"), (example_4_1(), "static")):
        direct = solve_flow(pg, mode, method="direct", labels=False)
        by_levels = solve_flow(pg, mode, labels=False)
        assert by_levels.extra["method"] == "levels"
        assert (by_levels.status, by_levels.flow, by_levels.n_cuts) == (
            direct.status,
            direct.flow,
            direct.n_cuts,
        )
        assert by_levels.objective == pytest.approx(direct.objective)
        record = by_levels.extra["levels"]
        assert [r["flow"] for r in record] == list(range(record[0]["flow"], direct.flow - 1, -1))
        assert all(r["status"] == "infeasible" for r in record[:-1])
        assert record[-1]["status"] == "optimal"
    with pytest.raises(SynthesisError, match="unknown method"):
        solve_flow(example_4_2(), "reactive", method="fast")
