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
