"""Static obstacles are static (issue #21): on random grid problems with fuel, a static answer
blocks a move between two cells at every fuel level or at none, in every history, and in both
directions when bidirectional; the walls it names, built into the grid and the product rebuilt
from scratch, leave exactly the answer's flow and no bypass. A reactive answer blocks a move at
every fuel level of a history or at none."""

from __future__ import annotations

import dataclasses
import random

import pytest

from avtest.errors import Inconsistent, Infeasible, SpecError
from avtest.synthesis.certificate import max_flow
from avtest.synthesis.certified import solve_certified
from avtest.synthesis.product import build_product_graphs
from avtest.synthesis.transition_system import from_grid, with_fuel

from .instances import random_grid

OBJECTIVES = [("F goal", "F I"), ("F goal", "F I & F J"), ("F goal", "F(I & F J)")]


def _instance(seed: int):
    rng = random.Random(seed)
    family = rng.randrange(len(OBJECTIVES))
    text, letters = random_grid(rng, family)
    grid = from_grid(text, letters)
    cells = [s for s in grid.states if s != grid.initial]
    refuel = rng.sample(cells, rng.choice([0, 1]))
    capacity = rng.randint(6, 9)
    harness = [m for m in sorted(grid.harness) if rng.random() < 0.9]
    phi_sys, phi_test = OBJECTIVES[family]
    return grid, capacity, refuel, harness, phi_sys, phi_test


def _moves(pg, edges) -> set[tuple[str, str]]:
    pos = pg.ts.position
    return {(pos(pg.G.transition(k)[0]), pos(pg.G.transition(k)[1])) for k in edges}


def _walled(grid, walls):
    """The grid with the walls built in: those moves are gone from the system."""
    return dataclasses.replace(
        grid, transitions=grid.transitions - walls, harness=grid.harness - walls, _succ={}
    )


SEEDS = range(100)


def _answers(mode: str, bidirectional: bool = False):
    """(seed, instance, product graphs, certified answer) of every seed with an answer."""
    for seed in SEEDS:
        instance = _instance(seed)
        grid, capacity, refuel, harness, phi_sys, phi_test = instance
        ts = with_fuel(grid, capacity, refuel, harness=harness)
        try:
            pg = build_product_graphs(ts, phi_sys, phi_test)
            answer = solve_certified(pg, mode, bidirectional=bidirectional)
        except (Infeasible, Inconsistent, SpecError):
            continue
        yield seed, instance, pg, answer


@pytest.mark.parametrize("bidirectional", [False, True])
def test_static_answers_on_fuel_problems_are_walls(bidirectional):
    checked = 0
    for seed, instance, pg, answer in _answers("static", bidirectional):
        grid, capacity, refuel, harness, phi_sys, phi_test = instance
        res = answer.result
        checked += 1
        assert answer.certificate.holds, (seed, answer.certificate.problems)
        walls = _moves(pg, res.cuts)
        assert walls == set(res.walls), seed
        # every harness edge of a walled move is cut: in every history, at every fuel level
        open_walls = [k for k in pg.harness_edges if k not in set(res.cuts)]
        assert not (_moves(pg, open_walls) & walls - {(a, a) for a, _ in walls}), seed
        if bidirectional:
            reverse = {(b, a) for a, b in walls}
            assert not (_moves(pg, open_walls) & reverse), seed
        # built as walls, from scratch: the same flow and no bypass
        built = {m for m in walls} | ({(b, a) for a, b in walls} if bidirectional else set())
        built &= set(grid.transitions)
        walled = with_fuel(_walled(grid, frozenset(built)), capacity, refuel, harness=harness)
        try:
            pg2 = build_product_graphs(walled, phi_sys, phi_test)
        except (Infeasible, Inconsistent):
            pytest.fail(f"seed {seed}: the walls of the answer leave the system no way")
        G = pg2.G
        every = set(range(len(G.edges)))
        assert max_flow(len(G.nodes), G.edges, {pg2.source}, set(pg2.T), every) == res.flow, seed
        outside = {k for k, (u, v) in enumerate(G.edges) if u not in pg2.I and v not in pg2.I}
        bypass = (
            0
            if pg2.source in pg2.I
            else max_flow(len(G.nodes), G.edges, {pg2.source}, set(pg2.T), outside)
        )
        assert bypass == 0, seed
    assert checked >= 15  # enough instances have an answer


def test_reactive_answers_block_a_move_at_every_fuel_level_of_a_history():
    checked = 0
    for seed, _, pg, answer in _answers("reactive"):
        res = answer.result
        checked += 1
        assert answer.certificate.holds, (seed, answer.certificate.problems)

        def decision(k, pg=pg):
            tr = pg.G.transition(k)
            return pg.history(pg.G.edges[k][0]), pg.ts.position(tr[0]), pg.ts.position(tr[1])

        cut = {decision(k) for k in res.cuts}
        left_open = {decision(k) for k in pg.harness_edges if k not in set(res.cuts)}
        assert not cut & left_open, seed
    assert checked >= 15


def test_the_certificate_refuses_a_wall_at_some_fuel_levels_only():
    """The defect this guards against: a static cut set that blocks a move between two cells at
    some fuel levels and leaves it open at others is no obstacle, and the certificate says so."""
    from avtest.synthesis.certificate import certify

    for _, _, pg, answer in _answers("static"):
        res = answer.result
        by_move: dict = {}
        for k in res.cuts:
            by_move.setdefault(_moves(pg, [k]).pop(), []).append(k)
        split = next((ks for ks in by_move.values() if len(ks) > 1), None)
        if split is None:
            continue
        partial = [k for k in res.cuts if k != split[0]]
        cert = certify(pg, partial, res.flow, mode="static")
        assert not cert.grouping_ok and not cert.holds
        assert any("an obstacle blocks a move at every level" in p for p in cert.problems)
        return
    pytest.fail("no answer blocks a move on several edges")


# --- static_walls.py: walls that can trap the system, decided exactly (SAT) ---------------------


def _small_trap_instances(count: int, max_walls: int = 9):
    """Random fuel problems (small tanks, so walls can leave the system dead ends) with at most
    ``max_walls`` possible walls, and their product graphs and walls."""
    from avtest.synthesis.flow import check_consistency, cut_groups

    found = 0
    for seed in range(1000, 4000):
        rng = random.Random(seed)
        family = rng.randrange(len(OBJECTIVES))
        text, letters = random_grid(rng, family)
        grid = from_grid(text, letters)
        cells = [s for s in grid.states if s != grid.initial]
        refuel = rng.sample(cells, rng.choice([0, 1, 1]))
        bidirectional = rng.random() < 0.5
        ts = with_fuel(grid, rng.randint(3, 6), refuel)
        phi_sys, phi_test = OBJECTIVES[family]
        try:
            pg = build_product_graphs(ts, phi_sys, phi_test)
            check_consistency(pg)
        except (Infeasible, Inconsistent, SpecError):
            continue
        if pg.source in pg.I:
            continue
        groups = cut_groups(pg, "static", frozenset(), bidirectional, keep_inner=True)
        if not 2 <= len(groups) <= max_walls:
            continue
        yield seed, pg, groups, bidirectional
        found += 1
        if found == count:
            return


def _brute_force(pg, groups, bidirectional):
    """The best (flow, -cuts) over every set of walls whose certificate holds, or None."""
    import itertools

    from avtest.synthesis.certificate import certify

    best = None
    for n in range(len(groups) + 1):
        for walls in itertools.combinations(range(len(groups)), n):
            cuts = [k for gi in walls for k in groups[gi]]
            cert = certify(pg, cuts, 0, mode="static", bidirectional=bidirectional)
            ok = cert.bypass_flow == 0 and cert.no_new_dead_ends and cert.system_paths_ok
            if ok and cert.max_flow >= 1 and cert.grouping_ok:
                key = (cert.max_flow, -len(cuts))
                best = key if best is None or key > best else best
    return best


def test_static_answers_where_walls_can_trap_are_optimal_by_brute_force():
    """Against every set of walls (each checked by the certificate): the MILP with the exact
    liveness network, warm-started by the SAT search, has the best flow and the fewest cuts;
    where no set of walls is a test, the SAT search proves it."""
    from avtest.synthesis.flow import solve_flow

    kinds = {"answer": 0, "none": 0}
    for seed, pg, groups, bidirectional in _small_trap_instances(14):
        best = _brute_force(pg, groups, bidirectional)
        try:
            res = solve_flow(pg, "static", bidirectional=bidirectional)
        except Infeasible as e:
            assert best is None, (seed, best)
            assert "(proven)" in str(e), seed
            kinds["none"] += 1
            continue
        assert best is not None, seed
        assert res.status == "optimal", seed
        assert (res.flow, -res.n_cuts) == best, (seed, res.flow, res.n_cuts, best)
        kinds["answer"] += 1
    assert kinds["answer"] >= 4 and kinds["none"] >= 2, kinds


def test_the_sat_search_alone_agrees_with_brute_force():
    from avtest.synthesis.certificate import certify
    from avtest.synthesis.flow import bypass_region
    from avtest.synthesis.static_walls import NoStaticTest, search_static_walls

    for seed, pg, groups, bidirectional in _small_trap_instances(14):
        best = _brute_force(pg, groups, bidirectional)
        try:
            answer = search_static_walls(pg, groups, bypass_region(pg), None, bidirectional)
        except NoStaticTest:
            assert best is None, seed
            continue
        assert best is not None and answer is not None, seed
        assert answer.flow == answer.flow_bound == best[0], (seed, answer, best)
        cuts = [k for gi in answer.groups for k in groups[gi]]
        cert = certify(pg, cuts, answer.flow, mode="static", bidirectional=bidirectional)
        assert cert.holds, (seed, cert.problems)


def test_path_length_bound_bounds_every_shortest_path_to_the_goal():
    """K of static_walls.py against the true longest shortest path of G_sys, without walls
    and under random walls."""
    from avtest.synthesis.product import coreachable
    from avtest.synthesis.static_walls import _Formula, path_length_bound

    rng = random.Random(7)
    for seed, pg, groups, _ in _small_trap_instances(10):
        K = path_length_bound(pg)
        formula = _Formula(pg, groups, frozenset(), K)
        Gs = pg.G_sys
        for _ in range(5):
            walls = {gi for gi in range(len(groups)) if rng.random() < 0.3}
            open_edges = [
                (a, b)
                for e, (a, b) in enumerate(Gs.edges)
                if a != b and formula.sys_wall[e] not in walls
            ]
            # BFS distances to T_sys backwards over the open moves
            dist = {t: 0 for t in pg.T_sys}
            frontier = list(pg.T_sys)
            while frontier:
                nxt = []
                for a, b in open_edges:
                    if b in frontier and a not in dist:
                        dist[a] = dist[b] + 1
                        nxt.append(a)
                frontier = nxt
            assert set(dist) == coreachable(len(Gs.nodes), open_edges, set(pg.T_sys)), seed
            assert max(dist.values()) <= K, (seed, max(dist.values()), K)


def test_exp_4_6_has_no_static_test_with_walls_both_ways_proven():
    """Exp. 4.6 (Mars) with walls that block both ways, as the original ties a move to its
    reverse: the SAT search proves that no set of walls is a test (the thesis's flow 2 cuts
    moves at some fuel levels only, and has no system-feasibility constraints)."""
    from pathlib import Path

    from avtest.synthesis.problem import load_problem, synthesize

    path = Path(__file__).parents[2] / "campaigns/problems/exp-4-6-mars-exploration.toml"
    with pytest.raises(Infeasible, match=r"no static test exists \(proven\)"):
        synthesize(load_problem(path))


def test_exp_4_6_with_one_way_walls_has_the_thesiss_flow():
    from pathlib import Path

    from avtest.synthesis.certificate import certify
    from avtest.synthesis.flow import bypass_region, cut_groups
    from avtest.synthesis.problem import load_problem
    from avtest.synthesis.static_walls import search_static_walls

    path = Path(__file__).parents[2] / "campaigns/problems/exp-4-6-mars-one-way.toml"
    problem = load_problem(path)
    assert not problem.bidirectional
    pg = build_product_graphs(problem.ts, problem.phi_sys, problem.phi_test)
    groups = cut_groups(pg, "static", frozenset(), False, keep_inner=True)
    answer = search_static_walls(pg, groups, bypass_region(pg), 120.0)
    assert answer is not None and answer.flow == answer.flow_bound == 2  # Table A.2
    cuts = [k for gi in answer.groups for k in groups[gi]]
    assert certify(pg, cuts, 2, mode="static").holds
