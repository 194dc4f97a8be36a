"""MILP-REACTIVE block by block (progress_blocks.py) against exhaustive search and the
certificate, on the two-visit families of instances.py where every later block has one entry."""

from __future__ import annotations

import itertools
import random

from avtest.synthesis.certificate import certify_result
from avtest.synthesis.flow import _better_labels, cut_groups, solve_flow, uncut_max_flow
from avtest.synthesis.product import build_product_graphs
from avtest.synthesis.progress_blocks import (
    BlockCycles,
    _block_model,
    _compositions,
    block_structure,
    choice_keys,
    group_blocks,
    solve_progress_blocks,
    wall_floor,
)
from avtest.synthesis.transition_system import from_grid
from avtest.synthesis.visit_labels import LabelAnswer

from .test_exhaustive import exhaustive, small_reactive_instance

WANTED = 12


def _instances():
    """Small reactive two-visit instances (any order, in order; small_reactive_instance): the
    first WANTED with block structure."""
    found, seed = [], 0
    while len(found) < WANTED and seed < 20000:
        seed += 1
        family = 1 + seed % 2  # "F I & F J", "F(I & F J)"
        pg = small_reactive_instance(seed - 1, family)
        blocks = None if pg is None else block_structure(pg)
        if blocks is not None:
            found.append((seed - 1, family, pg, blocks))
    return found


def test_blocks_give_the_exhaustive_optimum_proven():
    cases = _instances()
    assert len(cases) == WANTED
    answers = 0
    for seed, family, pg, blocks in cases:
        assert len(blocks.nodes) >= 2 and blocks.entry[0] is None
        truth = exhaustive(pg, "reactive", frozenset())
        groups = cut_groups(pg, "reactive", frozenset(), False)
        answer = solve_progress_blocks(pg, blocks, groups, uncut_max_flow(pg))
        if truth is None:
            assert answer is None, f"seed {seed}: blocks found {answer}, the search none"
            continue
        assert answer is not None, f"seed {seed}: the search found {truth}, blocks none"
        edges = sum(len(groups[gi]) for gi in answer.groups)
        assert (answer.flow, edges) == truth, f"seed {seed} (family {family})"
        assert answer.proven and answer.flow_proven and answer.cuts_at_least == edges
        res = solve_flow(pg, "reactive")  # through the blocks first
        assert (res.flow, res.n_cuts) == truth and res.status == "optimal"
        assert certify_result(pg, res).holds, f"seed {seed}"
        answers += 1
    assert answers >= WANTED // 2


def test_where_the_blocks_apply():
    letters = {"i": ["I"], "j": ["J"]}
    one_visit = build_product_graphs(from_grid("S..\n.i.\n..T", letters), "F goal", "F I")
    assert block_structure(one_visit) is None  # a single block before I
    two = build_product_graphs(from_grid("S.j\n.i.\n..T", letters), "F goal", "F I & F J")
    blocks = block_structure(two)
    assert blocks is not None and len(blocks.nodes) == 3  # none met, I met, J met
    assert blocks.into_blocks[0] == (1, 2) and blocks.into_blocks[1:] == ((), ())
    # J on two cells: its block is entered at two nodes
    twice = build_product_graphs(from_grid("S.j\n.i.\nj.T", letters), "F goal", "F I & F J")
    assert block_structure(twice) is None


def test_compositions_are_every_split():
    for total, parts in itertools.product(range(5), range(4)):
        got = list(_compositions(total, parts))
        brute = [c for c in itertools.product(range(total + 1), repeat=parts) if sum(c) == total]
        assert sorted(got) == sorted(brute) and len(set(got)) == len(got)


def _answer(groups, flow, proven, flow_proven, at_least):
    return LabelAnswer(groups, flow, proven, flow_proven, at_least, 0.0, [])


def test_the_better_of_two_answers_keeps_both_bounds():
    groups = [[0], [1, 2], [3], [4, 5, 6]]
    blocks = _answer([0, 1], 2, False, True, 0)  # 3 edges, flow proven, no bound on cuts
    joint = _answer([3, 0, 2], 2, False, False, 3)  # 5 edges, bound 3
    best = _better_labels(blocks, joint, groups)
    assert best.groups == [0, 1] and best.flow_proven and best.proven  # 3 edges ≥ bound 3
    more_flow = _answer([3], 3, False, False, 0)
    assert _better_labels(_answer([0], 2, True, True, 1), more_flow, groups).flow == 3
    assert _better_labels(None, joint, groups) is joint


TWO_REACTIONS = ("F goal & G(p2 -> F q2) & G(p3 -> F q3)", "F p2 & F p3")


def _open_grids(count: int, n: int = 5, family=("F goal", "F p1 & F p2"), places=("p1", "p2")):
    """Open n×n grids with S, a goal and the places: by default the bench's two-visit family
    at a size the plain MILP proves (every block reached or not, several flow splits)."""
    from avtest.bench.flow import random_layout

    rng, found = random.Random(7), []
    while len(found) < count:
        text, labels = random_layout(n, list(places), rng)
        pg = build_product_graphs(from_grid(text, cell_labels=labels), *family)
        blocks = block_structure(pg)
        if pg.T and pg.I and blocks is not None:
            found.append((text, pg, blocks))
    return found


def test_blocks_agree_with_the_plain_model_on_open_grids():
    choices = 0
    for text, pg, blocks in _open_grids(3):
        groups = cut_groups(pg, "reactive", frozenset(), False)
        answer = solve_progress_blocks(pg, blocks, groups, uncut_max_flow(pg))
        plain = solve_flow(pg, "reactive", labels=False)
        assert plain.status == "optimal"
        edges = sum(len(groups[gi]) for gi in answer.groups)
        assert (answer.flow, edges) == (plain.flow, plain.n_cuts), text
        assert answer.proven
        # the search met unreached blocks, not only the first choice
        orders = [s["order"] for s in answer.solves if isinstance(s["order"], list)]
        choices += any(o[3] for o in orders)
    assert choices >= 1


def test_a_blocks_cycles_agree_with_its_labels_model_choice_by_choice():
    # every choice of every flow level on open grids: where the planar dual's cycles decide a
    # block (optimal or no answer) the block's labels model, solved on its own, says the same;
    # where they only bound it, no answer of the labels model is cheaper than the bound
    decided = bounded = 0
    for text, pg, blocks in _open_grids(3):
        groups = cut_groups(pg, "reactive", frozenset(), False)
        group_block = group_blocks(pg, blocks, groups)
        cycles = BlockCycles(pg, blocks, groups)
        assert cycles.on_grid() == set(range(len(blocks.nodes)))
        for level, key in _distinct_choices(pg, blocks):
            b, inflow, outs, unreached = key
            by_cycles = cycles.solve(key, level, None, [])
            status, _, edges, _, _ = _block_model(
                pg, blocks, b, inflow, outs, unreached, groups, group_block, "auto",
                None, None,
            )  # fmt: skip
            assert by_cycles is not None, (text, key)
            if by_cycles[0] == "bound":
                bounded += 1
                assert status == "infeasible" or edges >= by_cycles[2], (text, key)
                continue
            decided += 1
            assert by_cycles[0] == status, (text, key)
            assert status == "infeasible" or by_cycles[2] == edges, (text, key)
    assert decided >= 40 and decided >= 4 * bounded


def _distinct_choices(pg, blocks):
    """(flow level, a block's key) for every block of every choice of every level, once each."""
    seen = set()
    for level in range(uncut_max_flow(pg), 0, -1):
        for keys in choice_keys(blocks, level):
            for key in keys:
                if key not in seen:
                    seen.add(key)
                    yield level, key


def _two_reaction_grids(count: int):
    return _open_grids(count, 4, TWO_REACTIONS, ("p2", "q2", "p3", "q3"))


def test_two_reactions_make_blocks_by_history():
    # nothing met; p2 met with q2 pending, then q2 met; the same for p3: five blocks, each
    # one node per place, a met layer's moves back into p's pending layer are back arcs
    for text, pg, blocks in _two_reaction_grids(3):
        assert len(blocks.nodes) == 5, text
        assert all(len({pg.history(u) for u in ns}) == 1 for ns in blocks.nodes)
        pending = [b for b in range(1, 5) if not blocks.goals[b]]
        met = [b for b in range(1, 5) if blocks.goals[b]]
        assert len(pending) == 2 and len(met) == 2, text
        for b in pending:  # a pending layer leads on into its met layer
            (m,) = blocks.into_blocks[b]
            assert m in met and blocks.returns_to(m) == (b,), text
        assert sorted(blocks.into_blocks[0]) == pending, text


def test_two_reaction_blocks_agree_with_the_plain_model():
    for text, pg, blocks in _two_reaction_grids(3):
        groups = cut_groups(pg, "reactive", frozenset(), False)
        answer = solve_progress_blocks(pg, blocks, groups, uncut_max_flow(pg))
        plain = solve_flow(pg, "reactive", labels=False)
        assert plain.status == "optimal" and answer.proven, text
        edges = sum(len(groups[gi]) for gi in answer.groups)
        assert (answer.flow, edges) == (plain.flow, plain.n_cuts), text


def test_two_reaction_cycles_and_wall_floors_bound_each_choice():
    # per choice: the least cut edges parting a block's source from its walls, and the
    # cycles (a pending layer's aim its met layer's entry, walled off), against its labels
    # model solved on its own
    decided = pending_decided = floors = 0
    for text, pg, blocks in _two_reaction_grids(1):
        groups = cut_groups(pg, "reactive", frozenset(), False)
        group_block = group_blocks(pg, blocks, groups)
        cycles = BlockCycles(pg, blocks, groups)
        for level, key in _distinct_choices(pg, blocks):
            b, inflow, outs, unreached = key
            status, _, edges, _, _ = _block_model(
                pg, blocks, b, inflow, outs, unreached, groups, group_block, "auto",
                None, None,
            )  # fmt: skip
            floor = wall_floor(pg, blocks, b, unreached, groups, group_block)
            if status == "optimal":
                assert floor <= edges, (text, key)
                floors += floor > 0
            by_cycles = cycles.solve(key, level, None, [])
            if by_cycles is None:
                continue
            if by_cycles[0] == "bound":
                assert status == "infeasible" or edges >= by_cycles[2], (text, key)
                continue
            decided += 1
            pending_decided += not blocks.goals[b]
            assert by_cycles[0] == status, (text, key)
            assert status == "infeasible" or by_cycles[2] == edges, (text, key)
    assert decided >= 20 and pending_decided >= 5 and floors >= 10


def test_a_wall_floor_never_cuts_an_edge_no_group_holds():
    # S (0) reaches 1 by two ways (via 5 and 6); from 1 a cuttable edge enters an unreached
    # entry (3) and one no cut group holds enters another (2): the walls must stand before 1
    from types import SimpleNamespace

    edges = [(0, 5), (5, 1), (0, 6), (6, 1), (1, 3), (1, 2)]
    pg = SimpleNamespace(G=SimpleNamespace(edges=edges), T=set(), I=set(), source=0)
    blocks = SimpleNamespace(nodes=[frozenset({0, 1, 5, 6})], entry=[None, 2, 3])
    groups = [[k] for k in range(5)]  # every edge but 1 → 2
    floor = wall_floor(pg, blocks, 0, frozenset({1, 2}), groups, dict.fromkeys(range(5), 0))
    assert floor == 2
