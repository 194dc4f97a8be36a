"""MILP-STATIC where the system cannot undo its moves, decided exactly by a SAT solver over walls.

Static obstacles are walls: one decision per physical move, at every level of the system's state
(fuel) and in every history (c9). Lemma 4.3 needs moves the system can undo; with fuel or one-way
roads a wall can leave the system a dead end, so an answer must keep a path to T_sys from every
state the test can reach (Theorem 4.5, Corollary 4.6). HiGHS on the flow form of these
conditions (:func:`avtest.synthesis.flow._static_liveness`) is exact but its relaxation is weak:
on Exp. 4.6 it explored 7 % of its tree in 600 s. The same conditions are a propositional
formula over the walls, which a CDCL solver (CaDiCaL, through python-sat) decides in seconds:

* x_w: wall w stands (its cut group is cut);
* bypass (Theorem 4.4), Horn clauses: b_S; b_u ∧ ¬x_w(u,v) → b_v on every edge of the bypass
  region; ¬b_t for t ∈ T — so no path S → T avoids I;
* reach: r_S; r_u ∧ ¬x_w(u,v) → r_v on every edge of G that carries flow (r_u holds wherever
  the test can get without crossing a wall);
* no new dead ends: r_u → ℓ_p for p = P(u) ∈ G_sys that could reach T_sys before the walls, and
  ℓ_s for every s ∈ S_Gsys(q) (4.11); ℓ_p = ℓ_p^K, with ℓ_p^k → ∨ (¬x_w(p,p') ∧ ℓ_{p'}^{k−1})
  over the moves p → p' (ℓ^k true on T_sys, false at k = 0): a path of at most K moves to T_sys.
  K bounds every shortest path (:func:`path_length_bound`), so the formula is exact.

The flow F ≥ L of a level is checked on the solver's answer, and when it is short a clause says
that one of the walls on the boundary of the residual graph's source side must come down
(lazy: a max-flow oracle). A level whose formula is unsatisfiable is proven empty; level 1
unsatisfiable proves that no static test exists. An answer's walls are then taken down one at a
time while the certificate still holds (fewer cuts); it is the MILP's warm start, and its
answer under a time limit.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass

from avtest.synthesis.cut_decisions import sys_move_walls
from avtest.synthesis.product import ProductGraphs, max_flow, max_flow_and_cut


@dataclass
class WallsAnswer:
    """Walls (cut group indices) of an answer, its flow, and the proven bound on the flow."""

    groups: list[int]
    flow: int
    flow_bound: int  # every level above it proven empty
    path_bound: int  # K
    rounds: int
    seconds: float


class NoStaticTest(Exception):
    """The formula of level 1 is unsatisfiable: no set of walls is a static test."""

    def __init__(self, n_walls: int, path_bound: int, seconds: float):
        super().__init__(n_walls, path_bound, seconds)
        self.n_walls, self.path_bound, self.seconds = n_walls, path_bound, seconds


def path_length_bound(pg: ProductGraphs) -> int:
    """An upper bound K on the length of every shortest path to T_sys in G_sys under any walls.

    A shortest path passes each node once, so the number of nodes that can reach T_sys bounds
    it. Sharper where a state variable v (fuel) drops by at least one on every move except
    into a set Z of nodes (a refuel station fills the tank): a path passes each node of Z at
    most once, and between two of them v drops on every move, so it has at most
    (|Z| + 1)·(max v − min v + 1) moves (Exp. 4.6: the stations at full tank in the states
    the rover can be in, 5·10 = 50 instead of 367)."""
    Gs = pg.G_sys
    live = pg.sys_live
    bound = len(live)
    values = pg.ts.values or {}
    for var in sorted(pg.ts.variables):

        def value(p: int, var: str = var):
            return values.get(Gs.nodes[p][0], {}).get(var)

        nodes = [value(p) for p in live]
        if any(v is None for v in nodes):
            continue
        resets: set[int] = set()
        for a, b in Gs.edges:
            if a == b or a not in live or b not in live or a in pg.T_sys:
                continue
            if value(b) > value(a) - 1:
                resets.add(b)
        bound = min(bound, (len(resets) + 1) * (max(nodes) - min(nodes) + 1))
    return bound


class _Formula:
    """The clauses of the module docstring, with variable numbering."""

    def __init__(self, pg: ProductGraphs, groups: Sequence[Sequence[int]], region, K: int):
        G, Gs = pg.G, pg.G_sys
        self.n = 0
        self.clauses: list[list[int]] = []
        self.x = [self.var() for _ in groups]
        group_of = {k: gi for gi, g in enumerate(groups) for k in g}
        self.group_of = group_of
        self.sys_wall = sys_move_walls(pg, group_of, frozenset(pg.Gr_static))

        def edge_clause(head_lit: int, tail_lit: int, k: int) -> None:
            c = [-tail_lit, head_lit]
            if k in group_of:
                c.append(self.x[group_of[k]])
            self.clauses.append(c)

        # bypass
        bypass = {}
        for k in sorted(region):
            u, v = G.edges[k]
            if u == v or u in pg.I or v in pg.I:
                continue
            for w in (u, v):
                if w not in bypass:
                    bypass[w] = self.var()
            edge_clause(bypass[v], bypass[u], k)
        if pg.source in bypass:
            self.clauses.append([bypass[pg.source]])
            self.clauses += [[-bypass[t]] for t in pg.T if t in bypass]
        # reach
        reach = [self.var() for _ in G.nodes]
        self.clauses.append([reach[pg.source]])
        for k, (u, v) in enumerate(G.edges):
            if k not in pg.no_flow and u != v:
                edge_clause(reach[v], reach[u], k)
        # no new dead ends: the test reaching u needs a path of at most K moves from P(u)
        level: dict[tuple[int, int], int] = {}
        live, goal = pg.sys_live, pg.T_sys
        todo: list[tuple[int, int]] = []

        def at_level(p: int, k: int) -> int | bool:
            if p in goal:
                return True
            if p not in live or k == 0:
                return False
            if (p, k) not in level:
                level[(p, k)] = self.var()
                todo.append((p, k))
            return level[(p, k)]

        for u in range(len(G.nodes)):
            p = pg.project(u)
            if u not in pg.T and p is not None and p in live and p not in goal:
                self.clauses.append([-reach[u], at_level(p, K)])
        for sources in pg.S_Gsys.values():
            for s in sources:
                lit = at_level(s, K) if s in live else False
                if lit is False:
                    self.clauses.append([])  # a source without a way: no wall set helps
                elif lit is not True:
                    self.clauses.append([lit])
        while todo:
            p, k = todo.pop()
            options: list[int] = []
            for e in Gs.out[p]:
                a, b = Gs.edges[e]
                if a == b:
                    continue
                nxt = at_level(b, k - 1)
                if nxt is False:
                    continue
                w = self.sys_wall[e]
                if nxt is True:
                    if w is None:
                        options = []
                        break  # an unwalled move into T_sys: p is live at every level
                    options.append(-self.x[w])
                elif w is None:
                    options.append(nxt)
                else:
                    both = self.var()
                    self.clauses += [[-both, -self.x[w]], [-both, nxt]]
                    options.append(both)
            else:
                self.clauses.append([-level[(p, k)]] + options)

    def var(self) -> int:
        self.n += 1
        return self.n


def search_static_walls(
    pg: ProductGraphs,
    groups: Sequence[Sequence[int]],
    region: frozenset[int],
    time_limit: float | None = None,
    bidirectional: bool = False,
) -> WallsAnswer | None:
    """The highest flow level that some wall set reaches, and such a wall set (module
    docstring), each level above proven empty; None when ``time_limit`` (s) ran out first.
    Raises :class:`NoStaticTest` when level 1 is proven empty."""
    from pysat.solvers import Solver

    t0 = time.perf_counter()
    G = pg.G
    usable = {
        k for k in range(len(G.edges)) if k not in pg.no_flow and G.edges[k][0] != G.edges[k][1]
    }
    top = max_flow(len(G.nodes), G.edges, {pg.source}, set(pg.T), usable)
    K = path_length_bound(pg)
    formula = _Formula(pg, groups, region, K)
    if any(not c for c in formula.clauses):
        raise NoStaticTest(len(groups), K, time.perf_counter() - t0)
    solver = Solver(name="cadical153", bootstrap_with=formula.clauses)
    timer = None
    if time_limit is not None:
        timer = threading.Timer(max(time_limit - (time.perf_counter() - t0), 0.0), solver.interrupt)
        timer.start()
    rounds = 0
    try:
        for level in range(top, 0, -1):
            switch = formula.var()  # the lazy flow clauses of this level hold under it
            while True:
                rounds += 1
                sat = solver.solve_limited(assumptions=[switch], expect_interrupt=True)
                if sat is None:
                    return None
                if not sat:
                    break  # level proven empty
                model = set(lit for lit in solver.get_model() if lit > 0)
                walls = [gi for gi, x in enumerate(formula.x) if x in model]
                cut = {k for gi in walls for k in groups[gi]}
                flow, side = max_flow_and_cut(
                    len(G.nodes), G.edges, {pg.source}, set(pg.T), usable - cut, level
                )
                if flow >= level:
                    walls = _thinned(pg, groups, walls, level, bidirectional)
                    final = {k for gi in walls for k in groups[gi]}
                    return WallsAnswer(
                        groups=walls,
                        flow=max_flow(
                            len(G.nodes), G.edges, {pg.source}, set(pg.T), usable - final
                        ),
                        flow_bound=level,
                        path_bound=K,
                        rounds=rounds,
                        seconds=time.perf_counter() - t0,
                    )
                exits = {
                    formula.group_of[k]
                    for k in cut
                    if k in usable and G.edges[k][0] in side and G.edges[k][1] not in side
                }
                solver.add_clause([-switch] + [-formula.x[gi] for gi in sorted(exits)])
        raise NoStaticTest(len(groups), K, time.perf_counter() - t0)
    finally:
        if timer is not None:
            timer.cancel()
        solver.delete()


def _thinned(
    pg: ProductGraphs, groups, walls: list[int], level: int, bidirectional: bool
) -> list[int]:
    """Take walls down one at a time, the largest first, while the certificate holds with at
    least ``level`` flow (the solver's answer may hold walls nothing needs)."""
    from avtest.synthesis.certificate import certify

    kept = list(walls)
    for gi in sorted(walls, key=lambda g: (-len(groups[g]), g)):
        trial = [g for g in kept if g != gi]
        cuts = [k for g in trial for k in groups[g]]
        cert = certify(pg, cuts, 0, mode="static", bidirectional=bidirectional)
        if cert.bypass_flow == 0 and cert.no_new_dead_ends and cert.system_paths_ok:
            if cert.max_flow >= level:
                kept = trial
    return kept
