"""MILP answers against an exhaustive search over cut sets on ≥ 200 random small instances.

The search below is written from the thesis's definitions, not from avtest.synthesis.flow: a cut
set is valid when no path S → T avoids I (Thm. 4.4), the max flow is ≥ 1 (Sec. 4.5) and, in the
reactive and mixed settings, every s ∈ S_Gsys(q) keeps a path to T_sys on G_sys under the cuts
of history q (c6)–(c8). The optimum maximizes the flow, then minimizes the number of cut edges.
Max flows come from networkx. Every result must also certify, and random correct systems run
against the strategy must observe the test objective and reach their goal without getting stuck.
"""

from __future__ import annotations

import itertools

import networkx as nx
import pytest

from avtest.errors import Inconsistent, Infeasible, SpecError
from avtest.synthesis.certificate import certify
from avtest.synthesis.flow import solve_flow
from avtest.synthesis.product import build_product_graphs
from avtest.synthesis.runner import run_test
from avtest.synthesis.strategy import strategy_from_result

from .instances import random_instance

MAX_VARIABLES = 14
N_INSTANCES = 200
N_CANDIDATES = 600


def _variables(pg, mode, static):
    """Cut variables as groups of G edge ids: (c9) static transitions, single edges otherwise."""
    G = pg.G
    by_tr: dict[tuple[str, str], list[int]] = {}
    singles = []
    for k, (u, v) in enumerate(G.edges):
        tr = (G.nodes[u][0], G.nodes[v][0])
        if tr not in pg.ts.harness:
            continue
        if mode == "static" or tr in static:
            by_tr.setdefault(tr, []).append(k)
        else:
            singles.append([k])
    return list(by_tr.values()) + singles


def _flow(pg, cut: set[int]) -> int:
    G = pg.G
    g = nx.DiGraph()
    g.add_node("S*")
    g.add_node("T*")
    for k, (u, v) in enumerate(G.edges):
        if k in cut or v == pg.source or u in pg.T:
            continue
        g.add_edge(u, v, capacity=1)
    g.add_edge("S*", pg.source, capacity=10**6)
    for t in pg.T:
        g.add_edge(t, "T*", capacity=10**6)
    return int(nx.maximum_flow_value(g, "S*", "T*"))


def _blocks_bypass(pg, cut: set[int]) -> bool:
    G = pg.G
    if pg.source in pg.I:
        return True
    seen = {pg.source}
    stack = [pg.source]
    while stack:
        x = stack.pop()
        if x in pg.T:
            return False
        for k in G.out[x]:
            y = G.edges[k][1]
            if k in cut or y in pg.I or y in seen:
                continue
            seen.add(y)
            stack.append(y)
    return True


def _system_feasible(pg, cut: set[int], static_obstacles: set) -> bool:
    G, Gs = pg.G, pg.G_sys
    per_q: dict[int, set] = {}
    for k in cut:
        u, v = G.edges[k]
        per_q.setdefault(G.nodes[u][1], set()).add((G.nodes[u][0], G.nodes[v][0]))
    for q, sources in pg.S_Gsys.items():
        blocked = per_q.get(q, set()) | static_obstacles
        for s in sources:
            seen = {s}
            stack = [s]
            ok = False
            while stack:
                x = stack.pop()
                if x in pg.T_sys:
                    ok = True
                    break
                for k in Gs.out[x]:
                    y = Gs.edges[k][1]
                    if (Gs.nodes[x][0], Gs.nodes[y][0]) in blocked or y in seen:
                        continue
                    seen.add(y)
                    stack.append(y)
            if not ok:
                return False
    return True


def small_reactive_instance(seed: int, family: int):
    """The product graphs of a random grid of ``family`` (instances.py) with a random harness
    (a move kept with probability 0.8), or None where it has no goal, no I, starts in I or has
    too many reactive cut variables to enumerate."""
    import random

    from avtest.synthesis.transition_system import from_grid

    from .instances import FAMILIES, random_grid

    rng = random.Random(seed)
    text, letters = random_grid(rng, family)
    ts = from_grid(text, letters)
    ts = ts.with_harness([m for m in sorted(ts.harness) if rng.random() < 0.8])
    try:
        pg = build_product_graphs(ts, *FAMILIES[family])
    except SpecError:
        return None
    if not pg.T or not pg.I or pg.source in pg.I:
        return None
    if len(_variables(pg, "reactive", frozenset())) > MAX_VARIABLES:
        return None
    return pg


def exhaustive(pg, mode, static) -> tuple[int, int] | None:
    """(flow, number of cut edges) of the best valid cut set, None when there is none."""
    groups = _variables(pg, mode, static)
    n = len(groups)
    blocking: list[frozenset[int]] = []
    best = None
    for size in range(n + 1):
        for combo in itertools.combinations(range(n), size):
            chosen = frozenset(combo)
            # a superset of a blocking set is never better: skip it
            if any(b <= chosen for b in blocking):
                continue
            cut = {k for i in combo for k in groups[i]}
            if not _blocks_bypass(pg, cut):
                continue
            blocking.append(chosen)
            if mode in ("reactive", "mixed"):
                obstacles = {pg.G.transition(k) for k in cut if pg.G.transition(k) in static}
                if not _system_feasible(pg, cut, obstacles):
                    continue
            flow = _flow(pg, cut)
            if flow < 1:
                continue
            key = (flow, -len(cut))
            if best is None or key > best:
                best = key
    return None if best is None else (best[0], -best[1])


def _cases():
    """Seeds of instances small enough to enumerate, deterministic."""
    out = []
    seed = 0
    while len(out) < N_CANDIDATES:
        ts, phi_sys, phi_test, mode, static = random_instance(seed)
        seed += 1
        try:
            pg = build_product_graphs(ts, phi_sys, phi_test)
        except SpecError:
            continue
        if len(_variables(pg, mode, static)) <= MAX_VARIABLES and pg.T and pg.I:
            out.append((seed - 1, pg, mode, static))
    return out


@pytest.mark.parametrize("method", ["levels", "direct"])
def test_milp_matches_exhaustive_search_and_certifies(method):
    solved = agreed_infeasible = 0
    runs = 0
    for seed, pg, mode, static in _cases():
        truth = exhaustive(pg, mode, static)
        try:
            res = solve_flow(pg, mode, static, method=method)
        except Infeasible:
            assert truth is None, f"seed {seed}: MILP infeasible, exhaustive search found {truth}"
            agreed_infeasible += 1
            continue
        except Inconsistent:
            pytest.fail(f"seed {seed}: inconsistent although S→I→T exists")
        assert truth is not None, f"seed {seed}: MILP found {res.flow}/{res.n_cuts}, search none"
        assert (res.flow, res.n_cuts) == truth, f"seed {seed} ({mode})"
        assert res.status == "optimal"
        cert = certify(pg, res.cuts, res.flow, res.static_transitions, set(res.static_obstacles))
        assert cert.holds, f"seed {seed}: {cert.problems}"
        strategy = strategy_from_result(pg, res, "instantaneous" if seed % 2 else "accumulative")
        for k in range(3):
            run = run_test(pg, strategy, "random", seed=seed * 10 + k)
            runs += 1
            assert not run.stuck, f"seed {seed}: stuck at {run.trace}"
            assert run.goal_reached and run.system_objective_met, f"seed {seed}: {run.trace}"
            assert run.test_objective_observed, f"seed {seed}: missed the test: {run.trace}"
        solved += 1
    assert solved >= N_INSTANCES, (solved, agreed_infeasible)
    assert runs >= 3 * N_INSTANCES
