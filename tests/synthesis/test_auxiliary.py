"""The auxiliary game graph (Sec. 3.6, Fig. 3.5) for n progress propositions, against brute force."""

from __future__ import annotations

import itertools
import random

import pytest

from avtest.errors import Infeasible, SpecError
from avtest.scenarios.left_turn import _props, left_turn_base_game
from avtest.synthesis.auxiliary import AuxiliaryGraph, advance, auxiliary_game

# a → b → d → e (goal, a sink); a → c → d; b → a; c → c
EDGES = {"a": ["b", "c"], "b": ["d", "a"], "c": ["d", "c"], "d": ["e"], "e": ["e"]}
LABELS = {"a": set(), "b": {0}, "c": {1}, "d": {2}, "e": set()}


def hand_graph(n: int) -> AuxiliaryGraph:
    props = [lambda v, k=k: k in LABELS[v] for k in range(n)]
    return AuxiliaryGraph(list(EDGES), EDGES.__getitem__, props, lambda v: v == "e")


@pytest.mark.parametrize("n", [1, 2, 3])
def test_copies_and_edges(n):
    aux = hand_graph(n)
    assert len(aux.copies()) == 2**n
    assert len(aux.aux_vertices()) == 5 * 2**n
    assert aux.goals() == [("e", 2**n - 1)]
    for v, copy in aux.aux_vertices():
        seen_here = sum(1 << k for k in LABELS[v] if k < n)
        # an edge leaves copy S for copy S ∪ {k : v ⊨ p_k}, to the same vertices as in G
        assert aux.edges((v, copy)) == [(u, copy | seen_here) for u in EDGES[v]]
    n_edges = sum(len(aux.edges(w)) for w in aux.aux_vertices())
    assert n_edges == 2**n * sum(len(s) for s in EDGES.values())
    changing = {w for w in aux.aux_vertices() if any(u[1] != w[1] for u in aux.edges(w))}
    assert {v for v, _ in changing} == {v for v in "bcd" if any(k < n for k in LABELS[v])}


def _accepted(path, n) -> bool:
    """The objective on a finite path: every p_k strictly before the last state, g at the last."""
    seen = set().union(*(LABELS[v] for v in path[:-1])) if len(path) > 1 else set()
    return path[-1] == "e" and set(range(n)) <= seen


def _paths(start, length):
    paths = [[start]]
    for _ in range(length):
        paths = [p + [u] for p in paths for u in EDGES[p[-1]]]
        yield from paths


@pytest.mark.parametrize("n", [1, 2, 3])
def test_visit_semantics_against_paths(n):
    aux = hand_graph(n)
    goals = set(aux.goals())
    for start in EDGES:
        shortest = None
        for path in _paths(start, 7):
            w = (path[0], 0)
            for u in path[1:]:
                (w,) = [x for x in aux.edges(w) if x[0] == u]  # the aux path is unique
            assert (w in goals) == _accepted(path, n), path
            if _accepted(path, n) and shortest is None:
                shortest = len(path) - 1
        layers = aux.partial_order(aux.goals())
        k = [i for i, layer in enumerate(layers) if (start, 0) in layer]
        assert (k[0] if k else None) == shortest
        assert aux.in_some_partial_order((start, 0)) == (shortest is not None)


def _by_orders(edges, labels, goal, start, n) -> bool:
    """Independent truth: some order σ of the propositions and states u_1 … u_n with
    start →* u_1 →* … →* u_n →+ a goal state, u_k ⊨ p_σ(k)."""

    def reach(frontier, plus=False):
        seen = set() if plus else set(frontier)
        todo = list(frontier)
        while todo:
            v = todo.pop()
            for u in edges[v]:
                if u not in seen:
                    seen.add(u)
                    todo.append(u)
        return seen

    for order in itertools.permutations(range(n)):
        at = {start}
        for k in order:
            at = {u for u in reach(at) if k in labels[u]}
        if any(goal(u) for u in reach(at, plus=True)):
            return True
    return False


def test_random_graphs_against_orders():
    for seed in range(60):
        rng = random.Random(seed)
        n = rng.randint(1, 3)
        vs = list(range(rng.randint(3, 8)))
        edges = {v: rng.sample(vs, rng.randint(1, 2)) for v in vs}
        labels = {v: {k for k in range(n) if rng.random() < 0.25} for v in vs}
        goals = {v for v in vs if rng.random() < 0.2}
        props = [lambda v, k=k, labels=labels: k in labels[v] for k in range(n)]
        aux = AuxiliaryGraph(vs, edges.__getitem__, props, goals.__contains__)
        for v in vs:
            want = _by_orders(edges, labels, goals.__contains__, v, n)
            assert aux.in_some_partial_order((v, 0)) == want, (seed, v)


def test_each_order_of_visits_is_a_layered_path():
    # s → x (p_1) or y (p_2); x ↔ y; both → g
    edges = {"s": ["x", "y"], "x": ["y", "g"], "y": ["x", "g"], "g": ["g"]}
    props = [lambda v: v == "x", lambda v: v == "y"]
    aux = AuxiliaryGraph(list(edges), edges.__getitem__, props, lambda v: v == "g")

    def copies(path):
        w, out = (path[0], 0), [0]
        for u in path[1:]:
            (w,) = [x for x in aux.edges(w) if x[0] == u]
            out.append(w[1])
        return out

    assert copies(["s", "x", "y", "g"]) == [0, 0, 0b01, 0b11]  # through copy {1}
    assert copies(["s", "y", "x", "g"]) == [0, 0, 0b10, 0b11]  # through copy {2}
    assert copies(["s", "x", "g"]) == [0, 0, 0b01]  # p_2 never seen: not a goal
    (goal,) = aux.goals()
    layers = aux.partial_order([goal])
    assert ("s", 0) in layers[3]
    assert ("y", 0b01) in layers[1] and ("x", 0b10) in layers[1]


def test_lemma_3_4_early_infeasible():
    aux = hand_graph(3)
    aux.check_feasible("a")
    with pytest.raises(Infeasible, match="Lemma 3.4") as e:
        aux.check_feasible("d")  # from d, neither b nor c can be visited
    assert "\n" not in e.value.one_line()
    with pytest.raises(SpecError):
        AuxiliaryGraph(["a"], EDGES.__getitem__, [], lambda v: False)


def test_auxiliary_game_is_the_auxiliary_graph_of_its_rounds():
    base = left_turn_base_game(conflict_rounds=2)
    props = _props()
    game = auxiliary_game(base, props)

    def rounds(s, t):
        return [
            (s2, t2)
            for s2 in base.system_moves(s, t)
            for t2 in base.tester_moves(s2, t)
            if not base.avoid(s2, t2)
        ]

    vertices = [(s, t) for s in base.system_states for t in base.tester_states]
    aux = AuxiliaryGraph(
        vertices,
        lambda v: rounds(*v),
        [lambda v, p=p: p(*v) for p in props],
        lambda v: base.goal(*v),
    )
    assert len(game.system_states) * len(game.tester_states) == len(aux.aux_vertices())
    for (s, t), copy in aux.aux_vertices():
        state = ((s, copy), t)
        assert game.goal(*state) == (((s, t), copy) in set(aux.goals()))
        got = [
            ((s2[0], t2), s2[1])
            for s2 in game.system_moves(*state)
            for t2 in game.tester_moves(s2, t)
            if not game.avoid(s2, t2)
        ]
        assert sorted(got, key=repr) == sorted(aux.edges(((s, t), copy)), key=repr)


def _chain_seen_brute(labels: list[set[int]], n: int) -> int:
    """p_k is seen along the sequence iff positions i_0 <= i_1 <= ... <= i_k exist with p_j at
    i_j (the chain F(p_0 & F(p_1 & ...)) visited up to p_k), by brute force over positions."""
    seen = 0
    for k in range(n):
        for positions in itertools.combinations_with_replacement(range(len(labels)), k + 1):
            if all(j in labels[i] for j, i in enumerate(positions)):
                seen |= 1 << k
                break
    return seen


def test_ordered_visits_against_brute_force():
    rng = random.Random(7)
    for _ in range(300):
        n = rng.randint(1, 3)
        labels = [{k for k in range(n) if rng.random() < 0.35} for _ in range(rng.randint(1, 6))]
        props = [lambda v, t, k=k: k in v for k in range(n)]
        after = [None] + list(range(n - 1))
        seen = 0
        for v in labels:
            seen = advance(props, seen, (frozenset(v), None), after)
        assert seen == _chain_seen_brute(labels, n), labels
        # without an order, each is seen where it first holds
        unordered = 0
        for v in labels:
            unordered = advance(props, unordered, (frozenset(v), None))
        assert unordered == sum(1 << k for k in range(n) if any(k in v for v in labels))


def test_after_must_name_an_earlier_proposition():
    base = left_turn_base_game(conflict_rounds=2)
    with pytest.raises(SpecError, match="earlier progress proposition"):
        auxiliary_game(base, _props(), after=[1, None])
