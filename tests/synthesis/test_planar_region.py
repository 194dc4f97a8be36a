"""The single-entry problem by a cheapest cycle of the planar dual (planar_region.py) against
the plain MILP on small open grids (bench flow's single-visit families, both modes), on a
20×20 instance whose optimum the labels MILP proved in 25 minutes, and where it applies."""

from __future__ import annotations

import random

import pytest

from avtest.bench.flow import FAMILIES, random_layout
from avtest.errors import Inconsistent, Infeasible, SpecError
from avtest.synthesis.certificate import certify_result
from avtest.synthesis.flow import cut_groups, solve_flow, uncut_max_flow
from avtest.synthesis.planar_region import planar_structure, solve_planar_region
from avtest.synthesis.product import build_product_graphs
from avtest.synthesis.single_entry import single_entry_structure
from avtest.synthesis.transition_system import from_grid

SINGLE_ENTRY = (0, 2, 4, 5)  # F p1; F p2 with a reaction; F p0 with one and two safety terms


def _instance(n: int, family: int, seed: int, moves: str = "4"):
    """A bench flow layout (an open n×n grid) of the family, the first consistent one."""
    _, _, phi_sys, phi_test, props = FAMILIES[family]
    rng = random.Random(seed)
    for _ in range(50):
        text, labels = random_layout(n, props, rng)
        ts = from_grid(text, cell_labels=labels, moves=moves)
        try:
            pg = build_product_graphs(ts, phi_sys, phi_test)
        except (Inconsistent, SpecError):
            continue
        if pg.T and pg.I and pg.source not in pg.I:
            return pg
    return None


def _planar(pg, mode: str):
    entry = single_entry_structure(pg)
    groups = cut_groups(pg, mode)
    grid = planar_structure(pg, entry, groups)
    assert grid is not None
    return solve_planar_region(pg, entry, grid, mode, groups, uncut_max_flow(pg)), groups


@pytest.mark.parametrize("mode", ["reactive", "static"])
def test_a_proven_region_is_the_plain_milps_optimum(mode):
    # the instances include starts beside p (the move from S into p is a way out of S that
    # no wall takes) and goals beside p; the cycle proves most, never more than the optimum
    proven = compared = 0
    for n in (4, 5):
        for family in SINGLE_ENTRY:
            for i in range(5):
                pg = _instance(n, family, 100 + i)
                if pg is None or single_entry_structure(pg) is None:
                    continue
                answer, groups = _planar(pg, mode)
                compared += 1
                try:
                    plain = solve_flow(pg, mode, labels=False)
                except Infeasible:
                    assert answer is None
                    continue
                if answer is None:
                    continue
                cuts = sum(len(groups[gi]) for gi in answer.groups)
                assert (answer.flow, cuts) <= (plain.flow, 10**9)
                if answer.flow == plain.flow:
                    assert cuts >= plain.n_cuts
                    assert answer.cuts_at_least <= plain.n_cuts
                if answer.proven:
                    proven += 1
                    assert (answer.flow, cuts) == (plain.flow, plain.n_cuts), (n, family, i)
    assert compared >= 32 and proven >= 0.6 * compared


def test_the_cycle_proves_a_20x20_optimum_the_labels_milp_needs_minutes_for():
    # bench flow 20×20, F p1, reactive cuts, instance 0: the labels MILP proved 3 / 21 cut
    # edges in 1469 s (its answer after 60 s: 3 / 41); the cycle, as solve_flow takes it
    pg = _instance(20, 0, 0 * 1009 + 20 * 101 + 0)
    res = solve_flow(pg, "reactive", time_limit=60)
    assert (res.status, res.flow, res.n_cuts) == ("optimal", 3, 21)
    assert res.extra["levels"][-1]["order"] == "planar cycle"
    assert certify_result(pg, res).holds


def test_the_cycle_applies_to_grids_with_moves_to_the_four_neighbours_only():
    pg = _instance(5, 0, 7)
    entry = single_entry_structure(pg)
    assert planar_structure(pg, entry, cut_groups(pg, "reactive")) is not None
    diagonal = _instance(5, 0, 7, moves="8")
    entry = single_entry_structure(diagonal)
    if entry is not None:
        assert planar_structure(diagonal, entry, cut_groups(diagonal, "reactive")) is None
