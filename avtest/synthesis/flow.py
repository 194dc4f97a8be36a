"""Flow MILPs of test synthesis: MILP-STATIC (4.14), MILP-REACTIVE (4.13), MILP-MIXED (4.15).

Variables: the edge cuts d (binary, one per group of edges that must share a value), the flow f on
G, the partition potentials μ and, for the reactive and mixed settings, the system-perspective
flows on G_sys. Objective (4.9): F − (1/(|E|+1)) Σ_e d^e, so that the flow always wins over the
number of cuts (the +1 keeps the penalty strictly below one unit of flow).

Constraints, in the thesis's numbering: (c1) d binary and 0 outside the harness; (c2) flow on G
(2.2)–(2.4); (c3) d + f ≤ 1; (c4) 0 ≤ μ ≤ 1, μ^S = 1, μ^T = 0; (c5) d^{uv} − μ^u + μ^v ≥ 0 on
E∖E(I); (c6)–(c8) for every history variable q a flow from S_Gsys(q) to T_sys on G_sys under the
cuts of Gr(q) (c7); (c9) static groups Gr_static share one cut value; (c14) optionally, a cut
blocks both directions. F ≥ 1 is required (Sec. 4.5: a test needs a strictly positive flow).

Two exact reformulations keep the model small without changing its feasible cut vectors:
edges that must share a cut value get a single binary; and (c6)–(c8) use, by default, one flow per
history variable with a unit supply at each source and capacity |S_Gsys(q)|·(1 − d) per edge
(feasible iff every source reaches T_sys, as with one network per source). ``per_source=True``
builds the thesis's one network per (q, s) instead. Edges into or out of I are never worth cutting
unless tied to another edge, so their cut is fixed to 0 (their cut only lowers F); (c4)–(c5) are
written only on the bypass region (edges on some S → T path of G minus I), the only place a cut
can matter.

Valid inequalities (``strengthen=True``, default) tighten the weak relaxation of the potential
formulation without removing any optimal answer: with μ = 1 exactly on the nodes S reaches in
G_by after the cuts, a flow path has μ = 1 until it meets I (so μ ≥ f on region edges and no flow
on a bypass edge into T), and an optimal cut group contains an edge from μ = 1 to μ = 0 (else
uncutting it keeps every bypass blocked and saves cuts). The exhaustive-search tests check that
the answers are unchanged; on 5×5 random grids they cut the median solve time by about 10×.

Region classes (:func:`_region_classes`, also with ``strengthen``) close the relaxation's worst
leak: with μ fractional everywhere (0.75 on a whole grid, say), a fraction of the system's flow
(c6)–(c8), or (asked for) of the flow of G behind a static wall, slips out of the region R that the test
reaches without passing I through cuts of one half, so no flow level above the answer could be
proven empty. Split each such flow into its part at places inside R and the rest; inside flow
stays inside along uncut moves and leaves only where the history changes. On a 10×10 instance of
``bench flow`` the level above the answer, unproven after 30 s before, is now empty in 0.2 s.

Where MILP-STATIC needs no (c6)–(c8) (Lemma 4.3), a greedy answer by graph search
(:mod:`avtest.synthesis.greedy`) is the solver's starting solution, and under a time limit the
answer is never worse than it: the 10×10 sequencing grid of Exp. 4.1, where HiGHS alone found
no answer in 540 s, has a certified one at once.

Where the system cannot undo its moves, static walls can trap it: one flow network on G_sys
(:func:`_static_liveness`) keeps a way to T_sys from every state the test can reach, exactly,
and a SAT search over the walls (:mod:`avtest.synthesis.static_walls`) decides each flow level
first — a proof that no static test exists, or the solver's starting solution with the levels
above it proven empty.

Without a time limit the model is solved flow level by level (:func:`_solve_by_levels`): the objective
ranks cut sets by flow first, so for L = U, U − 1, … (U the max flow of G without cuts) the same
model is solved with F ≥ L and the fewest cuts as objective, and the first level with an answer
is the optimum once the levels above are proven empty. Proving the bound on the flow is where
the one-shot model (``method="direct"``) spends most of its time: its relaxation lets fractional
cuts route fractional flow, and the dual bound on F barely moves; an empty level is usually
proven in under a second, a level's fewest cuts in seconds. With a time limit the one-shot
model is the default: cut short, it still has an incumbent and a bound where the levels may
have spent the time on a level above the answer.
"""

from __future__ import annotations

import time
from collections.abc import Container, Iterable, Mapping, Sequence
from dataclasses import dataclass, field

from avtest.errors import Inconsistent, Infeasible, SynthesisError
from avtest.synthesis import static_walls
from avtest.synthesis.cut_decisions import cut_key, physical_move, sys_move_walls
from avtest.synthesis.milp import new_var as _var
from avtest.synthesis.milp import resolve_solver
from avtest.synthesis.milp import run_solver as _run_solver
from avtest.synthesis.product import ProductGraphs, max_flow, sys_reach
from avtest.synthesis.static_region import flow_after_i_outside_region

MODES = ("static", "reactive", "mixed")
METHODS = ("auto", "levels", "direct")


@dataclass
class FlowResult:
    """The optimal (or best found) cuts and what they mean (Sec. 4.5–4.6).

    ``cuts``: edge ids of G with d = 1 (the set C of (4.16), E(I) included for static groups);
    ``reactive_map[q]``: C(q) (4.17) as sorted transitions; ``static_obstacles``: Obs (4.19),
    the transitions of T its static cuts block; ``walls``: the same as physical moves between
    places (one per direction; a fuel level is no place);
    ``status``: ``optimal`` (proven), ``feasible`` (time limit hit with a solution; ``gap`` is the
    relative MIP gap) — infeasible and inconsistent problems raise instead.
    """

    mode: str
    status: str
    solver: str
    flow: int
    cuts: list[int]
    reactive_map: dict[int, list[tuple[str, str]]]
    static_obstacles: list[tuple[str, str]]
    static_transitions: frozenset[tuple[str, str]]
    objective: float
    bound: float | None
    gap: float | None
    model: dict[str, int]
    seconds: float
    solver_status: str = ""
    bidirectional: bool = False
    extra: dict = field(default_factory=dict)
    walls: list[tuple[str, str]] = field(default_factory=list)

    @property
    def n_cuts(self) -> int:
        """|C|: number of cut edges on G."""
        return len(self.cuts)

    @property
    def optimal(self) -> bool:
        """Whether optimality was proven."""
        return self.status == "optimal"


# ---------------------------------------------------------------------------------------------
# Inconsistent problem data (Sec. 4.5)


def check_consistency(pg: ProductGraphs) -> None:
    """Raise Inconsistent for case (i) (no path S → T) or case (ii) (no path S → I → T)."""
    if not pg.T:
        raise Inconsistent(
            "inconsistent problem data, case (i) of Sec. 4.5: the virtual product graph has no "
            "path from the source S to the target nodes T (the system cannot reach its goal)"
        )
    if pg.source in pg.I:
        return
    if not pg.I:
        raise Inconsistent(
            "inconsistent problem data, case (ii) of Sec. 4.5: S reaches T, but no path from S "
            "through an intermediate node I to T exists (the test objective cannot be observed "
            "on the way to the goal)"
        )


# ---------------------------------------------------------------------------------------------
# The bypass region


def bypass_region(pg: ProductGraphs) -> frozenset[int]:
    """Edges on some path S → T of G_by = G minus I: the only edges a cut ever needs (Thm. 4.4).

    The partition constraints (c4)–(c5) need only these edges: every bypass path uses them only,
    so a cut vector blocks all bypass paths iff it does so on this region.
    """
    G = pg.G
    if pg.source in pg.I:
        return frozenset()
    ok = [
        k not in pg.no_flow and u not in pg.I and v not in pg.I for k, (u, v) in enumerate(G.edges)
    ]
    fwd = {pg.source}
    stack = [pg.source]
    while stack:
        x = stack.pop()
        for k in G.out[x]:
            y = G.edges[k][1]
            if ok[k] and y not in fwd:
                fwd.add(y)
                stack.append(y)
    bwd = set(pg.T)
    stack = list(bwd)
    while stack:
        y = stack.pop()
        for k in G.inc[y]:
            x = G.edges[k][0]
            if ok[k] and x not in bwd:
                bwd.add(x)
                stack.append(x)
    return frozenset(k for k, (u, v) in enumerate(G.edges) if ok[k] and u in fwd and v in bwd)


def _test_acceptance_absorbing(pg: ProductGraphs) -> bool:
    """Whether B_test never leaves its accepting states (visit tasks, Def. 4.4)."""
    acc = pg.b_test.accepting
    return all(int(r) in acc for q in acc for r in pg.b_test.table[q])


# ---------------------------------------------------------------------------------------------
# Cut groups


class _UnionFind:
    def __init__(self, n: int):
        self.parent = list(range(n))

    def find(self, a: int) -> int:
        while self.parent[a] != a:
            self.parent[a] = self.parent[self.parent[a]]
            a = self.parent[a]
        return a

    def union(self, a: int, b: int) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[max(ra, rb)] = min(ra, rb)


def reversible(ts) -> bool:
    """Every move of the system can be undone: with (s, s') also (s', s), moves into a goal
    (a sink) aside (Lemma 4.3's premise, under which MILP-STATIC needs no system-feasibility
    constraints)."""
    goals = set(ts.goals)
    return all((t, s) in ts.transitions for s, t in ts.transitions if t not in goals)


def cut_groups(
    pg: ProductGraphs,
    mode: str,
    static_transitions: frozenset[tuple[str, str]] = frozenset(),
    bidirectional: bool = False,
    keep_inner: bool = False,
) -> list[list[int]]:
    """Edges of G that share one cut variable: (c9) for static transitions, (c14) if asked.

    Only harness edges (c1) are in groups; edges whose cuts are one decision share a group
    (:func:`cut_key`). Static: every edge of a physical move, in all histories and at every
    level of the system's state variables (Gr_static, 4.24, over places). Reactive: the edges
    of one physical move within one history (one edge without state variables). Mixed: static
    grouping for ``static_transitions``, reactive otherwise. (c14), bidirectional: a move and
    its reverse are tied — within one history in the reactive setting, across all of them for
    static moves. Groups of E(I) edges only are dropped (cutting them never helps: it only
    removes flow) unless ``keep_inner`` (a wall that keeps the test from a trap may stand
    where the test objective is already seen); sorted by first edge.
    """
    if mode not in MODES:
        raise SynthesisError(f"unknown mode {mode!r}: use static, reactive or mixed")
    G = pg.G
    uf = _UnionFind(len(G.edges))
    harness = pg.harness_edges
    if mode == "static":
        static_transitions = frozenset(pg.Gr_static)
    elif mode == "reactive":
        static_transitions = frozenset()
    first: dict[tuple[object, tuple[str, str]], int] = {}
    for k in sorted(harness):
        key = cut_key(pg, k, static_transitions)
        if key in first:
            uf.union(first[key], k)
        else:
            first[key] = k
    if bidirectional:
        for (where, (a, b)), k in first.items():
            r = first.get((where, (b, a)))
            if r is not None:
                uf.union(k, r)
    groups: dict[int, list[int]] = {}
    for k in sorted(harness):
        groups.setdefault(uf.find(k), []).append(k)
    EI = pg.E_I()
    blocked = unbuildable_moves(pg, bidirectional)
    out = [
        g
        for g in groups.values()
        if (keep_inner or any(k not in EI for k in g))
        and not any(physical_move(pg, G.transition(k)) in blocked for k in g)
    ]
    return sorted(out, key=lambda g: g[0])


def unbuildable_moves(pg: ProductGraphs, bidirectional: bool = False) -> frozenset:
    """Physical moves no obstacle may block: the move at some level of the system's state (a
    fuel level) is outside the test harness, or, ``bidirectional``, its reverse is (a wall
    blocks both ways)."""
    ts = pg.ts
    moves = {physical_move(pg, tr) for tr in ts.transitions}
    outside = {physical_move(pg, tr) for tr in ts.transitions - ts.harness}
    outside = {m for m in outside if m[0] != m[1]}
    if not bidirectional:
        return frozenset(m for m in moves if m in outside)
    return frozenset(m for m in moves if m in outside or (m[1], m[0]) in outside)


# ---------------------------------------------------------------------------------------------
# ---------------------------------------------------------------------------------------------
# The MILP


def solve_flow(
    pg: ProductGraphs,
    mode: str = "reactive",
    static_transitions: frozenset[tuple[str, str]] | set | None = None,
    bidirectional: bool = False,
    solver: str = "auto",
    time_limit: float | None = None,
    per_source: bool = False,
    threads: int | None = None,
    exclude: list[list[int]] | None = None,
    strengthen: bool = True,
    state_penalty: bool = False,
    keep_live: Mapping[int, Iterable[int]] | None = None,
    method: str = "auto",
    at_most_one: Iterable[Iterable[int]] = (),
    nogoods: Iterable[tuple[Iterable[int], Iterable[int]]] = (),
    flow_at_most: int | None = None,
    fix_cuts: Iterable[int] | None = None,
    region_classes: bool | None = None,
    labels: bool = True,
) -> FlowResult:
    """Solve MILP-STATIC (4.14), MILP-REACTIVE (4.13) or MILP-MIXED (4.15) on the product graphs.

    ``static_transitions``: T.E_static for the mixed setting. ``time_limit`` (s): anytime — the
    best solution found is returned with status ``feasible`` and its gap (Appendix A).
    ``exclude``: cut sets (edge ids) to exclude as in (c15). ``strengthen``: add the valid
    inequalities of the module docstring (they never change the answer, only the solve time).
    ``state_penalty``: MILP-AGENT's (c10) and objective (4.21) — among the cut sets with the
    most flow and fewest cuts, prefer those whose cut edges enter the fewest nodes of G.
    ``keep_live[q]``: nodes of G_sys that must keep a path to T_sys under C(q) too, as the
    sources of (c6)–(c8) do (the dead ends a certificate found, Remark 4.3).
    ``method``: ``levels`` solves the same MILP flow level by level (:func:`_solve_by_levels`:
    faster to a proof where the proof is within reach), ``direct`` hands the solver the
    objective (4.9) at once (a better anytime answer when the time limit cuts it short);
    ``auto`` (default): ``levels`` without a time limit, ``direct`` with one.
    ``at_most_one``: sets of edges of which at most one cut group may be cut (MILP-AGENT: a
    test agent blocks one place at a time).
    ``nogoods``: pairs (cut, uncut) of edge lists; the answer must decide at least one of these
    edges otherwise (a generalized (c15): Algorithm 4.2's unrealizable core).
    ``region_classes``: add the valid inequalities of :func:`_region_classes` (with
    ``strengthen``); default: on the system flows (c6)–(c8), but for MILP-AGENT
    (``state_penalty``) on a system whose moves are reversible, where they were measured to slow
    Algorithm 4.2 down (our branching problem: 27 s → 68 s) and only pay where the system cannot
    undo its moves (Exp. 4.10: 50 s → 2 s); on the flow of G behind static walls only with
    ``region_classes=True`` (measured slower by default, see the code).
    ``fix_cuts``: evaluate one given cut set (edge ids of G): every cut group holding one of them
    is cut, every other group is not; Infeasible if that cut set violates a constraint (with
    ``strengthen``, also when one of its cut groups is redundant: the valid inequalities keep
    only answers without one, among them every optimal answer).
    ``flow_at_most``: a bound on the flow proven by an earlier solve of a less constrained model
    (a loop that only adds constraints: exclusions, nogoods, dead ends); ``levels`` starts there
    instead of proving the levels above empty again.
    ``labels``: solve over labels first — of the nodes before I for reactive cuts
    (:mod:`avtest.synthesis.reactive_labels`), of states for static walls where the structure
    allows (visits to places in any order, :mod:`avtest.synthesis.visit_labels`; a test
    objective met at one node of G, :mod:`avtest.synthesis.single_entry`): the same optimum,
    proven where the MILP's bound stays open, else its warm start and a bound; False: the MILP
    alone.
    Raises Inconsistent (Sec. 4.5) and Infeasible (no cut vector satisfies the constraints, or
    none was found in time; then ``timed_out`` is set on the error).
    """
    import pulp

    check_consistency(pg)
    if method not in METHODS:
        raise SynthesisError(f"unknown method {method!r}: use {', '.join(METHODS)}")
    t0 = time.perf_counter()
    undoable = reversible(pg.ts)
    # the classes of a flow of G behind static walls only when asked: measured slower on
    # multiple visits (3×5, three visits: 2.8 s → 12 s; Exp. 4.3 0.7 → 1.5 s; Exp. 4.4 156 →
    # 192 cuts at 60 s) and even on the static 10×10 rows of bench flow
    wall_classes = bool(region_classes) and strengthen
    if region_classes is None:
        region_classes = not (state_penalty and undoable)
    classes = strengthen and region_classes
    static = frozenset(static_transitions or ())
    if mode == "mixed":
        unknown = [tr for tr in static if tr not in pg.ts.transitions]
        if unknown:
            raise SynthesisError(f"static transition {unknown[0]} is not a move of the system")
    G = pg.G
    nE = len(G.edges)
    weight = 1.0 / (nE + 1)
    # walls that can trap the system (Lemma 4.3 fails): one exact network for every dead end
    static_liveness = mode == "static" and not undoable
    groups = cut_groups(pg, mode, static, bidirectional, keep_inner=static_liveness)
    group_of: dict[int, int] = {}
    for gi, g in enumerate(groups):
        for k in g:
            group_of[k] = gi
    # the time limit counts from here: the labels, building the MILP and solving it
    deadline = None if time_limit is None else t0 + time_limit
    live = {q: frozenset(v) for q, v in (keep_live or {}).items() if v}
    plain = fix_cuts is None and not exclude and not nogoods and not state_penalty and not live
    by_labels = None  # the answer by labels (reactive_labels, visit_labels, single_entry)
    if plain and labels and (mode == "reactive" or (mode == "static" and undoable)):
        # before the MILP is built: an answer the labels prove needs no MILP at all
        by_labels = _by_labels(pg, mode, groups, solver, _left(deadline), threads)
        if by_labels is not None and by_labels.proven:
            answer = _labels_optimum(pg, mode, groups, static, bidirectional, weight, by_labels)
            if answer is not None:
                answer.solver = resolve_solver(solver)
                answer.extra["build_seconds"] = time.perf_counter() - t0 - by_labels.seconds
                return answer
        if by_labels is None and deadline is not None:
            # no answer from the labels: the MILP (built and solved) keeps a quarter of the
            # limit for its own anytime answer (a level the labels left open has none), past
            # the limit: such an answer is capped, and says so
            deadline = max(deadline, time.perf_counter() + 0.25 * time_limit)

    prob = pulp.LpProblem("flow_test_synthesis", pulp.LpMaximize)
    d = [_var(prob, f"d{gi}", 0, 1, "Binary") for gi in range(len(groups))]
    # (2.2); edges into S or out of T carry no flow (2.4) and get no variable
    f = {k: _var(prob, f"f{k}", 0, 1) for k in range(nE) if k not in pg.no_flow}
    n_cont = len(f)
    n_cons = 0
    src, Tn, In = pg.source, pg.T, pg.I
    F = pulp.lpSum(f[k] for k in G.out[src] if k in f)
    one_shot = method == "direct" or (method == "auto" and time_limit is not None)
    if one_shot and not state_penalty:
        # the flow's value as an integer: every cut vector's max flow is one (unit capacities),
        # and the solver may round a fractional bound on F down (1.5 proves no flow 2). Solved
        # level by level the flow is fixed anyway (and the variable measured to slow Exp. 4.5
        # from 17 s to 37 s); not in MILP-AGENT: there it changes which of the optimal cut sets
        # comes first, measured to cost Algorithm 4.2 cut-set exclusions (Exp. 4.9: 1 → 3)
        F_value = _var(prob, "F_value", 0, len(G.out[src]), "Integer")
        prob += F_value == F
        n_cons += 1
        F = F_value
    penalty = weight * pulp.lpSum(len(g) * d[gi] for gi, g in enumerate(groups))
    d_state: dict[int, object] = {}
    if state_penalty:
        # (c10): d^(u,v) <= d_state^v; (4.21): the third term stays below one cut's weight
        for gi, g in enumerate(groups):
            for k in g:
                v = G.edges[k][1]
                if v not in d_state:
                    d_state[v] = _var(prob, f"ds{v}", 0, 1)
                    n_cont += 1
                prob += d[gi] <= d_state[v]
                n_cons += 1
        penalty = penalty + weight / len(G.nodes) * pulp.lpSum(d_state.values())
    prob += F - penalty
    # (c2) conservation (no flow into S or out of T: such edges are not in G's flow network)
    for v in range(len(G.nodes)):
        if v == src or v in Tn:
            continue
        if G.out[v] or G.inc[v]:
            prob += pulp.lpSum(f[k] for k in G.inc[v] if k in f) == pulp.lpSum(
                f[k] for k in G.out[v] if k in f
            )
            n_cons += 1
    prob += (F >= 1, "flow_level")
    n_cons += 1
    # (c3)
    for k, gi in group_of.items():
        if k in f:
            prob += f[k] + d[gi] <= 1
            n_cons += 1
    # (c4), (c5) partition
    region = bypass_region(pg)
    if src not in In:
        mu: dict[int, object] = {src: 1}
        for k in sorted(region):
            for v in G.edges[k]:
                if v not in mu:
                    if v in Tn:
                        mu[v] = 0
                    else:
                        mu[v] = _var(prob, f"mu{v}", 0, 1)
                        n_cont += 1
        for k in sorted(region):
            u, v = G.edges[k]
            mu_u, mu_v = mu[u], mu[v]
            if isinstance(mu_u, int) and isinstance(mu_v, int):
                if mu_u - mu_v > 0:  # S → T directly: must be cut
                    if k not in group_of:
                        raise Infeasible(
                            "no test exists: the system can move from S straight to its goal "
                            "on a transition the test harness cannot restrict"
                        )
                    prob += d[group_of[k]] >= 1
                    n_cons += 1
                continue
            lhs = (d[group_of[k]] if k in group_of else 0) - mu_u + mu_v
            prob += lhs >= 0
            n_cons += 1
        if _test_acceptance_absorbing(pg) and strengthen:
            # Valid inequalities (they cut off no optimal answer, they tighten the relaxation):
            # with the potential μ = 1 exactly on the nodes S reaches in G_by without the cuts
            # (which satisfies (c4)–(c5) for every cut vector that blocks all bypasses), every
            # region node a flow path passes before it meets I has μ = 1, so μ ≥ f on its
            # edges; for a bypass edge into T (μ = 0) that means no flow.
            for k in sorted(region):
                if G.edges[k][1] in Tn and k in f:
                    f[k].upBound = 0
            for v, m in mu.items():
                if isinstance(m, int):
                    continue
                for k in G.inc[v] + G.out[v]:
                    if k in f:
                        prob += m >= f[k]
                        n_cons += 1
            # An optimal answer has no redundant cut: a cut on an edge alone in its group
            # leaves a node S reaches (μ = 1) for one it does not (μ = 0).
            # For a group (c9), (c14) some edge of it must do so, or uncutting the whole group
            # keeps every bypass blocked. Not where a wall can trap the system: there a wall
            # may be needed to keep the test away from a trap, on no bypass at all.
            for gi, g in enumerate(groups if not static_liveness else ()):
                ends = [G.edges[k] for k in g if k in region]
                if not ends:  # on no bypass path: a cut here only removes flow
                    d[gi].upBound = 0
                    continue
                prob += d[gi] <= pulp.lpSum(mu[u] for u, _ in ends)
                prob += d[gi] <= pulp.lpSum(1 - mu[v] for _, v in ends)
                n_cons += 2
    if strengthen and mode == "static" and src not in In:
        # behind static walls the flow never needs to come back into R after I (Thm. 4.4's
        # region read at places; static_region.py): f ≤ 1 − μ on edges inside I into R
        for k, z in flow_after_i_outside_region(pg, region, mu):
            if k in f:
                m = mu[z]
                if isinstance(m, int):
                    if m == 1:
                        f[k].upBound = 0
                    continue
                prob += f[k] <= 1 - m
                n_cons += 1
    walls = frozenset(pg.Gr_static) if mode == "static" else static
    harness = pg.ts.harness
    if wall_classes and src not in In and mode != "reactive" and walls & harness:
        # a static wall stands in every history: the flow of G in a later history cannot leave
        # the region R of an earlier one through its walls either
        place = [s for s, _ in G.nodes]
        walled = frozenset(
            k for k in f if G.transition(k) in walls or G.transition(k) not in harness
        )
        absorbing = _test_acceptance_absorbing(pg)
        by_history: dict[int, set[int]] = {}
        for k in f:
            by_history.setdefault(pg.history(G.edges[k][0]), set()).add(k)
        for q in sorted({pg.history(u) for u, m in mu.items() if not isinstance(m, int)}):
            # in history q itself the strengthening above keeps the flow inside (f ≤ μ)
            own = by_history.get(q, set()) if absorbing else ()
            cons, conts = _region_classes(
                prob, pg, q, mu, region, f, G.edges, place, 1, f"f{q}", walled, own
            )
            n_cons += cons
            n_cont += conts
    # (c6)–(c8) system-perspective feasibility (reactive and mixed settings; static too when
    # the system cannot undo its moves, where Lemma 4.3 does not hold: fuel, one-way roads)
    n_sys_flows = 0
    reached = _reachability(prob, pg, d, group_of, live) if live and not static_liveness else {}
    n_cont += len(reached)
    if static_liveness:
        cons, conts = _static_liveness(prob, pg, d, group_of, walls)
        n_cons += cons
        n_cont += conts
        n_sys_flows = 1
    elif mode in ("reactive", "mixed") or not undoable or live:
        potential = mu if (classes and src not in In) else None
        cons, conts, nets = _feasibility(
            prob, pg, d, group_of, per_source, walls, live, reached, potential, region
        )
        n_cons += cons
        n_cont += conts
        n_sys_flows = nets
    for edges in at_most_one:
        gis = sorted({group_of[k] for k in edges if k in group_of})
        if len(gis) > 1:
            prob += pulp.lpSum(d[gi] for gi in gis) <= 1
            n_cons += 1
    if fix_cuts is not None:
        fixed = {group_of[k] for k in fix_cuts if k in group_of}
        for gi, x in enumerate(d):
            x.lowBound = x.upBound = 1 if gi in fixed else 0
    # (c15) excluded cut sets
    for ex in exclude or ():
        gis = sorted({group_of[k] for k in ex if k in group_of})
        if gis:
            prob += pulp.lpSum(d) - pulp.lpSum(d[gi] for gi in gis) >= 1
            n_cons += 1
    for cut, uncut in nogoods:
        ones = sorted({group_of[k] for k in cut if k in group_of})
        zeros = sorted({group_of[k] for k in uncut if k in group_of} - set(ones))
        prob += pulp.lpSum(1 - d[gi] for gi in ones) + pulp.lpSum(d[gi] for gi in zeros) >= 1
        n_cons += 1
    # a starting answer found without the MILP: the solver's warm start, and the answer under
    # a time limit when the solver has found nothing better
    heuristic: FlowResult | None = None
    chosen: list[int] | None = None
    start: dict[str, float] = {}
    if by_labels is not None and by_labels.flow_proven:
        flow_at_most = min(flow_at_most or by_labels.flow, by_labels.flow)
    if plain and mode == "static" and undoable:
        from avtest.synthesis.greedy import greedy_static_cuts

        chosen, source = greedy_static_cuts(pg, groups, region), "greedy"
    elif plain and mode == "static":
        # walls that can trap the system: decided exactly by SAT (static_walls.py), the
        # levels above its answer proven empty
        budget = None if time_limit is None else time_limit / 2
        try:
            walls_answer = static_walls.search_static_walls(
                pg, groups, region, budget, bidirectional
            )
        except static_walls.NoStaticTest as proof:
            raise Infeasible(
                f"no static test exists (proven): no set of the {proof.n_walls} possible walls "
                "routes every run through the test objective while every state the test can "
                "reach keeps a way to the system's goal (the SAT formula of static_walls.py, "
                f"paths of up to {proof.path_bound} moves, is unsatisfiable; "
                f"{proof.seconds:.1f} s)"
            ) from None
        if walls_answer is not None:
            chosen, source = walls_answer.groups, "walls-sat"
            flow_at_most = min(flow_at_most or walls_answer.flow_bound, walls_answer.flow_bound)
    candidates = [] if chosen is None else [(chosen, source)]
    if by_labels is not None:
        candidates.append((by_labels.groups, "labels"))
    for on, name in candidates:
        on = set(on)
        values = [1.0 if gi in on else 0.0 for gi in range(len(groups))]
        answer = _result(
            pg, mode, groups, values, static, bidirectional, weight,
            state_penalty=False, status="feasible", solver_name=name, bound=None,
            gap=None, model={}, seconds=0.0, raw=name, extra={"source": name},
        )  # fmt: skip
        if name == "labels":  # named by the solver that solved them
            answer.solver = resolve_solver(solver)
        if heuristic is None or answer.objective > heuristic.objective + 1e-12:
            heuristic = answer
            start = {x.name: v for x, v in zip(d, values)}
    build = time.perf_counter() - t0
    # the bound the labels prove: no answer with more flow, none with fewer cuts at theirs
    label_bound = None
    if by_labels is not None and by_labels.flow_proven:
        label_bound = by_labels.flow - weight * by_labels.cuts_at_least

    # an absolute gap below the smallest objective difference between two cut sets
    gap_abs = weight / (4 * len(G.nodes)) if state_penalty else weight / 4
    model = {
        "binary": len(d),
        "continuous": n_cont,
        "constraints": n_cons,
        "system_flows": n_sys_flows,
    }
    t1 = time.perf_counter()
    if method == "auto":
        method = "levels" if time_limit is None else "direct"
    if deadline is not None:  # what the labels, the SAT search and the build took is gone
        time_limit = max(_left(deadline), 1.0)
    if method == "levels":
        solver_name, (status, bound, gap, raw, values, levels) = _solve_by_levels(
            prob,
            F,
            penalty,
            d,
            pg,
            solver,
            time_limit,
            gap_abs,
            threads,
            flow_at_most,
            start,
            heuristic.flow if heuristic is not None else 0,
        )
    else:
        solver_name, (status, bound, gap, raw) = _run_solver(
            prob, solver, time_limit, gap_abs, threads, start
        )
        levels = []
        values = [v.value() or 0.0 for v in d]
    seconds = time.perf_counter() - t1
    if status == "infeasible":
        raise Infeasible(
            f"no {mode} test exists: every cut set that routes all runs through the test "
            "objective leaves some history without a path to the system's goal "
            f"(MILP-{mode.upper()} is infeasible; solver {solver_name}: {raw})"
        )
    if status == "none" and heuristic is None:
        err = Infeasible(
            f"no {mode} test found within the time limit of {time_limit} s "
            f"(solver {solver_name}: {raw})"
        )
        err.timed_out = True  # type: ignore[attr-defined]
        raise err
    extra = {"build_seconds": build, "weight": weight, "method": method, "levels": levels}
    if bound is None and status in ("feasible", "none"):
        # cut short before the solver had a bound: the max flow of G without cuts is one
        bound = float(uncut_max_flow(pg))
    if status == "none":  # nothing from the solver, but a starting answer (checked above)
        return _bounded(_kept(heuristic, bound, seconds, model, raw, extra), label_bound)
    result = _result(
        pg,
        mode,
        groups,
        values,
        static,
        bidirectional,
        weight,
        state_penalty,
        status,
        solver_name,
        bound,
        gap,
        model,
        seconds,
        raw,
        extra,
    )
    if status == "feasible" and gap is None:
        result.gap = _relative_gap(bound, result.objective)
    if heuristic is not None and result.objective < heuristic.objective - 1e-9:
        result = _kept(heuristic, bound, seconds, model, raw, extra)
    return _bounded(result, label_bound)


def _by_labels(pg: ProductGraphs, mode: str, groups, solver: str, time_limit, threads):
    """The MILP by labels where they apply, else None: reactive cuts (any structure,
    :mod:`avtest.synthesis.reactive_labels`); static walls for visits in any order
    (:mod:`avtest.synthesis.visit_labels`) or for a test objective met at one node of G
    (:mod:`avtest.synthesis.single_entry`)."""
    upper = uncut_max_flow(pg)
    # a test objective met at one node of a grid: the region's border as a cycle of the
    # planar dual first (seconds where the labels take minutes), the labels where it is left
    # open (its answer then competes with theirs)
    started = time.perf_counter()
    planar = _by_planar_region(pg, mode, groups, upper, solver, time_limit)
    if planar is not None and planar.proven:
        return planar
    if time_limit is not None:  # (the cycles' time, with an answer or without one)
        time_limit = max(time_limit - (time.perf_counter() - started), 0.0)
    return _better_labels(
        planar, _by_labels_models(pg, mode, groups, upper, solver, time_limit, threads), groups
    )


def _by_planar_region(pg: ProductGraphs, mode: str, groups, upper: int, solver: str, time_limit):
    """The single-entry labels problem by :mod:`avtest.synthesis.planar_region` where G is a
    grid's, with PLANAR_SHARE of the time; None where it does not apply or found nothing."""
    from avtest.synthesis.planar_region import planar_structure, solve_planar_region
    from avtest.synthesis.single_entry import single_entry_structure

    if mode not in ("reactive", "static"):
        return None
    entry = single_entry_structure(pg)
    if entry is None:
        return None
    grid = planar_structure(pg, entry, groups)
    if grid is None:
        return None
    budget = None if time_limit is None else time_limit * PLANAR_SHARE
    return solve_planar_region(pg, entry, grid, mode, groups, upper, solver, budget)


# the share of the time limit the planar cycles get before the labels models (bench flow,
# 20×20, one visit: proven in 2–35 s where the labels left gaps after 60 s)
PLANAR_SHARE = 1 / 2


def _by_labels_models(
    pg: ProductGraphs, mode: str, groups, upper: int, solver, time_limit, threads
):
    """The labels MILPs of :func:`_by_labels` (blocks of progress, the labels of all of G,
    visits, a single entry)."""
    from avtest.synthesis.progress_blocks import (
        SMALL_BLOCK,
        BlockCycles,
        block_structure,
        solve_progress_blocks,
    )
    from avtest.synthesis.reactive_labels import solve_reactive_labels
    from avtest.synthesis.single_entry import single_entry_structure, solve_single_entry
    from avtest.synthesis.visit_labels import solve_visit_labels, visit_structure

    if mode == "reactive":
        # blocks of the test's progress first (BLOCKS_SHARE of the time), where they apply:
        # one small model per block; then the labels of all of G for the rest
        blocks, by_blocks = block_structure(pg), None
        cycles = None if blocks is None else BlockCycles(pg, blocks, groups, solver, threads)
        # the most nodes of a block only its labels model solves (on a grid: the cycles first)
        largest = 0
        if cycles is not None:
            on_grid = cycles.on_grid()
            largest = max(
                (len(ns) for b, ns in enumerate(blocks.nodes) if b not in on_grid), default=0
            )
        if blocks is not None and (time_limit is None or largest <= SMALL_BLOCK):
            t = time.perf_counter()
            share = BLOCKS_SHARE if largest else GRID_BLOCKS_SHARE
            budget = None if time_limit is None else time_limit * share
            by_blocks = solve_progress_blocks(
                pg, blocks, groups, upper, solver, budget, threads, cycles
            )
            if by_blocks is not None and by_blocks.proven:
                return by_blocks
            if time_limit is not None:
                time_limit = max(time_limit - (time.perf_counter() - t), 0.0)
        joint = solve_reactive_labels(pg, groups, upper, solver, time_limit, threads)
        return _better_labels(by_blocks, joint, groups)
    visits = visit_structure(pg)
    if visits is not None:
        return solve_visit_labels(pg, visits, groups, upper, solver, time_limit, threads)
    entry = single_entry_structure(pg)
    if entry is None:
        return None
    return solve_single_entry(pg, entry, groups, upper, solver, time_limit, threads)


# the share of the time limit the blocks of progress get before the labels of all of G
# (bench flow, F p1 & F p2, 10×10, 60 s: blocks prove instances 0 and 1 in 23 and 29 s, where
# the joint labels took 34 s and left 1 open; halves left instance 2 at 3/42 where either
# alone found 3/27)
BLOCKS_SHARE = 2 / 3
# where every block is on a grid (the planar dual's cycles): bench flow, 15×15, F p1 & F p2,
# instance 0: the blocks prove 4 / 31 in 51 s; the labels of all of G had 4 / 58 after 60 s
GRID_BLOCKS_SHARE = 0.9


def _better_labels(a, b, groups):
    """Of two labels answers (either may be None) the better — more flow, then fewer cut
    edges — with what both prove: the flow the largest if either proves it, and the fewest
    cut edges at that flow the larger of their bounds."""
    if a is None or b is None:
        return a or b

    def edges(x) -> int:
        return sum(len(groups[gi]) for gi in x.groups)

    best, other = sorted((a, b), key=lambda x: (-x.flow, edges(x)))
    if other.flow == best.flow:
        # a bound at a flow level holds there, whether or not a larger flow was ruled out
        flow_proven = best.flow_proven or other.flow_proven
        at_least = max(best.cuts_at_least, other.cuts_at_least)
        best.flow_proven, best.cuts_at_least = flow_proven, min(at_least, edges(best))
        best.proven = flow_proven and best.cuts_at_least == edges(best)
    best.solves = a.solves + b.solves
    return best


def _left(deadline: float | None) -> float | None:
    """Seconds left until a ``time.perf_counter()`` deadline (None: no limit)."""
    return None if deadline is None else max(deadline - time.perf_counter(), 0.0)


def _labels_optimum(
    pg: ProductGraphs, mode: str, groups, static, bidirectional: bool, weight: float, by_labels
) -> FlowResult | None:
    """The labels' answer where they prove it optimal in both terms of (4.9) (the MILP is not
    built): its flow and cuts as the graph search counts them, or None if those differ from
    the labels' (then the MILP decides)."""
    on = set(by_labels.groups)
    values = [1.0 if gi in on else 0.0 for gi in range(len(groups))]
    answer = _result(
        pg, mode, groups, values, static, bidirectional, weight,
        state_penalty=False, status="optimal", solver_name="labels", bound=None, gap=0.0,
        model=_largest_model(by_labels.solves), seconds=by_labels.seconds, raw="labels",
        extra={},
    )  # fmt: skip
    bound = by_labels.flow - weight * by_labels.cuts_at_least
    if answer.objective < bound - 1e-12:
        return None
    answer.bound = answer.objective
    answer.solver_status = f"labels of states: {len(by_labels.solves)} solves"
    answer.extra = {"weight": weight, "method": "labels", "levels": by_labels.solves}
    return answer


def _largest_model(solves: list[dict]) -> dict:
    """The size of the largest model the labels solved (binary and continuous variables,
    constraints), as a result's ``model``."""
    sizes = [s["model"] for s in solves if s.get("model")]
    return max(sizes, key=lambda m: (m["binary"], m["constraints"]), default={"binary": 0})


def uncut_max_flow(pg: ProductGraphs) -> int:
    """The max flow S → T of G without cuts (Lemma 4.7): every answer's flow is at most it."""
    G = pg.G
    return max_flow(len(G.nodes), G.edges, {pg.source}, set(pg.T), set(range(len(G.edges))))


def _bounded(result: FlowResult, bound: float | None) -> FlowResult:
    """The result under a bound proven elsewhere (the labels'): the lower of the two
    bounds, and optimal when the answer reaches it."""
    if bound is None:
        return result
    if result.bound is None or bound < result.bound:
        result.bound = bound
    if result.objective >= result.bound - 1e-12:
        result.status, result.gap = "optimal", 0.0
    else:
        result.gap = _relative_gap(result.bound, result.objective)
    return result


def _relative_gap(bound: float, objective: float) -> float:
    return max(bound - objective, 0.0) / max(abs(objective), 1e-9)


def _kept(
    start: FlowResult, bound: float, seconds: float, model: dict, raw: str, extra: dict
) -> FlowResult:
    """The starting answer (greedy.py, static_walls.py), where the solver, cut short, has
    nothing better: with the solver's bound (or the max flow of G without cuts) and its gap."""
    top = max(bound, start.objective)
    start.status, start.bound, start.seconds = "feasible", top, seconds
    start.gap = _relative_gap(top, start.objective)
    source = start.extra.get("source", start.solver)
    start.model, start.solver_status = model, f"{raw}; the {source} answer kept"
    start.extra = extra | {"greedy": source == "greedy", "start": source}
    return start


def _result(
    pg: ProductGraphs,
    mode: str,
    groups: Sequence[Sequence[int]],
    values: Sequence[float],
    static: frozenset,
    bidirectional: bool,
    weight: float,
    state_penalty: bool,
    status: str,
    solver_name: str,
    bound: float | None,
    gap: float | None,
    model: dict,
    seconds: float,
    raw: str,
    extra: dict,
) -> FlowResult:
    """The FlowResult of a cut vector (one value per cut group): its cut edges, the flow they
    leave (Lemma 4.7, by graph search), C(q) (4.17), Obs (4.19) and the walls."""
    G = pg.G
    nE = len(G.edges)
    src, Tn = pg.source, pg.T
    cut_groups_on = [gi for gi, x in enumerate(values) if x > 0.5]
    cuts = sorted(k for gi in cut_groups_on for k in groups[gi])
    # the flow of the answer's cuts (Lemma 4.7: the max flow of G without them), by graph
    # search: an anytime incumbent's flow variables need not carry it
    kept = set(range(nE)) - set(cuts)
    flow = max_flow(len(G.nodes), G.edges, {src}, set(Tn), kept)
    rmap = reactive_map(pg, cuts)
    if mode == "static":
        obstacles = sorted({G.transition(k) for k in cuts})
    elif mode == "mixed":
        obstacles = sorted({G.transition(k) for k in cuts if G.transition(k) in static})
    else:
        obstacles = []
    walls = sorted({physical_move(pg, tr) for tr in obstacles})
    objective = flow - weight * len(cuts)
    if state_penalty:
        objective -= weight / len(G.nodes) * len({G.edges[k][1] for k in cuts})
    return FlowResult(
        mode=mode,
        status=status,
        solver=solver_name,
        flow=flow,
        cuts=cuts,
        reactive_map=rmap,
        static_obstacles=obstacles,
        walls=walls,
        static_transitions=static if mode == "mixed" else frozenset(),
        objective=objective,
        bound=bound,
        gap=gap,
        model=model,
        seconds=seconds,
        solver_status=raw,
        bidirectional=bidirectional,
        extra=extra,
    )


def _solve_by_levels(
    prob,
    F,
    penalty,
    d,
    pg: ProductGraphs,
    solver: str,
    time_limit,
    gap_abs,
    threads,
    flow_at_most: int | None = None,
    warm_start: Mapping[str, float] | None = None,
    start_flow: int = 0,
):
    """The MILP's optimum flow level by level: the objective (4.9) ranks cut sets by flow first
    and cuts second (the penalty stays below one unit of flow), so for L = U, U − 1, …, 1 (U the
    max flow of G without cuts) the same model is solved with F ≥ L and the objective −penalty
    (fewest cuts); the first level with an answer is the optimum once every level above it is
    proven empty. Fixing F takes from the solver what it proves worst, a bound on the flow, and
    leaves it a min-cut-like problem per level.

    With a time limit, a level may take at most a quarter of it to be proven empty (an empty
    level is usually proven in well under a second, or not at all), the last level what is
    left. A level left unproven makes the answer below it ``feasible`` with that level as the
    bound. ``warm_start`` (values by variable name: a cut set whose flow is ``start_flow``) is
    handed to the solver at the levels it satisfies. Returns the solver's name and (status,
    bound, gap, raw status, cut values, per-level record)."""
    import pulp

    start = time.perf_counter()
    upper = uncut_max_flow(pg)
    levels: list[dict] = []
    if flow_at_most is not None and flow_at_most < upper:
        # proven empty by an earlier solve of a less constrained model
        for level in range(upper, max(flow_at_most, 0), -1):
            levels.append({"flow": level, "status": "empty before", "seconds": 0.0})
        upper = max(flow_at_most, 0)
    prob.setObjective(-penalty)
    unknown_above: int | None = None  # the highest level neither proven empty nor solved
    name = solver

    def remaining() -> float | None:
        return None if time_limit is None else time_limit - (time.perf_counter() - start)

    def attempt(level: int, budget: float | None) -> tuple[str, float | None, str]:
        nonlocal name
        t = time.perf_counter()
        given = warm_start if level <= start_flow else None
        name, (status, bound, _, raw) = _run_solver(prob, solver, budget, gap_abs, threads, given)
        levels.append({"flow": level, "status": status, "seconds": time.perf_counter() - t})
        return status, bound, raw

    for level in range(upper, 0, -1):
        prob.constraints["flow_level"].constant = -level  # F − level ≥ 0
        left = remaining()
        if left is not None and left <= 0.01:
            return name, ("none", None, None, "time limit: no level solved", [], levels)
        budget = left if (left is None or level == 1) else min(left, max(time_limit / 4, 1.0))
        status, bound, raw = attempt(level, budget)
        if status == "infeasible":
            continue
        if status == "none":
            unknown_above = unknown_above or level
            continue
        values = [v.value() or 0.0 for v in d]
        cut_term = pulp.value(-penalty) or 0.0
        left = remaining()
        if status == "feasible" and left is not None and left > 1.0:
            # this level has answers: give the fewest cuts what is left of the time
            again, bound2, raw2 = attempt(level, left)
            better = again in ("optimal", "feasible") and (pulp.value(-penalty) or 0.0) >= cut_term
            if better:
                status, bound, raw = again, bound2, raw2
                values = [v.value() or 0.0 for v in d]
                cut_term = pulp.value(-penalty) or 0.0
        objective = level + cut_term
        if unknown_above is None:
            top = objective if status == "optimal" else level + (bound or 0.0)
        else:
            top = float(unknown_above)
        proven = status == "optimal" and unknown_above is None
        gap = 0.0 if proven else max(top - objective, 0.0) / max(abs(objective), 1e-9)
        return name, (("optimal" if proven else "feasible"), top, gap, raw, values, levels)
    if unknown_above is None:
        return name, ("infeasible", None, None, f"every flow level 1..{upper} is empty", [], levels)
    return name, ("none", None, None, "time limit: no level solved", [], levels)


def _reach_vars(prob, pg: ProductGraphs, d, group_of: dict[int, int]) -> tuple[list, int]:
    """r_u in [0, 1] per node of G with r_S = 1 and r_v ≥ r_u − d_k on every edge k = (u, v)
    that carries flow: r_u = 1 wherever the test gets without crossing a cut (and may be 0
    elsewhere). Returns (r, constraints added)."""
    G = pg.G
    r = [_var(prob, f"r{u}", 0, 1) for u in range(len(G.nodes))]
    prob += r[pg.source] >= 1
    n_cons = 1
    for k, (u, v) in enumerate(G.edges):
        if k in pg.no_flow or u == v:
            continue
        prob += r[v] >= r[u] - (d[group_of[k]] if k in group_of else 0)
        n_cons += 1
    return r, n_cons


def _reachability(
    prob, pg: ProductGraphs, d, group_of: dict[int, int], keep_live: Mapping[int, frozenset[int]]
) -> dict[tuple[int, int], object]:
    """Whether the test can reach a node of G under the cuts, as variables: r_u in [0, 1] with
    r_S = 1 and r_v >= r_u - d_k on every edge k = (u, v) that carries flow, so r_u = 1 on
    every node reachable without a cut edge (and may be 0 elsewhere); for each (q, p) of
    ``keep_live``, r_(q,p) >= r_u over the nodes u of G in history q that project to p."""
    G = pg.G
    wanted = {(q, p) for q, ps in keep_live.items() for p in ps}
    over: dict[tuple[int, int], list[int]] = {}
    for u in range(len(G.nodes)):
        key = (pg.history(u), pg.project(u))
        if key in wanted:
            over.setdefault(key, []).append(u)
    r, _ = _reach_vars(prob, pg, d, group_of)
    out: dict[tuple[int, int], object] = {}
    for key in sorted(wanted):
        x = _var(prob, f"r_live{key[0]}_{key[1]}", 0, 1)
        for u in over.get(key, ()):
            prob += x >= r[u]
        out[key] = x
    return out


def _static_liveness(prob, pg: ProductGraphs, d, group_of: dict[int, int], walls: frozenset):
    """No new dead ends behind static walls, exactly, in one network (Theorem 4.5 and
    Corollary 4.6 where Lemma 4.3 does not hold: fuel, one-way roads).

    A static wall stands in every history, so the places of G_sys that keep a path to T_sys
    under the walls are the same in every history: one flow on G_sys proves them all. Whether
    the test can reach a node u of G is r_u (:func:`_reachability`: r_S = 1, r_v ≥ r_u − d on
    every edge that carries flow, so r_u = 1 wherever the test gets without crossing a wall);
    each G_sys node p that could reach T_sys before the walls gets a demand δ_p ≥ r_u over the
    nodes u of G (outside T) projecting to p, δ_p = 1 at every s ∈ S_Gsys(q) (4.11); a flow g on
    G_sys with supply δ at each node, absorbed at T_sys, and capacity M·(1 − d) on a walled move
    (M the number of demands) exists iff every demanded node keeps a path to T_sys. A
    fractional δ needs as much flow, so δ and r stay continuous. Returns (constraints,
    continuous variables)."""
    import pulp

    G, Gs = pg.G, pg.G_sys
    live = pg.sys_live
    r, n_cons = _reach_vars(prob, pg, d, group_of)
    n_cont = len(r)
    over: dict[int, list[int]] = {}
    for u in range(len(G.nodes)):
        p = pg.project(u)
        if u not in pg.T and p is not None and p in live:
            over.setdefault(p, []).append(u)
    sources = {s for ss in pg.S_Gsys.values() for s in ss if s in live}
    demand: dict[int, object] = {}
    for p in sorted(set(over) | sources):
        if p in pg.T_sys:
            continue
        if p in sources:
            demand[p] = 1
            continue
        demand[p] = x = _var(prob, f"live{p}", 0, 1)
        n_cont += 1
        for u in over[p]:
            prob += x >= r[u]
            n_cons += 1
    if not demand:
        return n_cons, n_cont
    wall_of = sys_move_walls(pg, group_of, walls)
    cap = len(demand)
    g: dict[int, object] = {}
    inc: dict[int, list[int]] = {}
    out: dict[int, list[int]] = {}
    for k, (a, b) in enumerate(Gs.edges):
        if a == b or a not in live or b not in live or a in pg.T_sys:
            continue
        g[k] = _var(prob, f"gl{k}", 0, cap)
        out.setdefault(a, []).append(k)
        inc.setdefault(b, []).append(k)
        gi = wall_of[k]
        if gi is not None:
            prob += g[k] <= cap * (1 - d[gi])
            n_cons += 1
    n_cont += len(g)
    for x in live:
        if x in pg.T_sys or (x not in out and x not in inc and x not in demand):
            continue
        balance = pulp.lpSum(g[k] for k in out.get(x, ())) - pulp.lpSum(
            g[k] for k in inc.get(x, ())
        )
        prob += balance == demand.get(x, 0)
        n_cons += 1
    return n_cons, n_cont


def _feasibility(
    prob,
    pg: ProductGraphs,
    d,
    group_of: dict[int, int],
    per_source: bool,
    static: frozenset,
    keep_live: Mapping[int, frozenset[int]] | None = None,
    reached: Mapping[tuple[int, int], object] | None = None,
    potential: Mapping[int, object] | None = None,
    region: frozenset[int] = frozenset(),
):
    """(c6)–(c8): a path from every s ∈ S_Gsys(q) to T_sys on G_sys under the cuts of Gr(q);
    and from every node p of ``keep_live[q]`` the test can reach (``reached[(q, p)]``, see
    :func:`_reachability`): Corollary 4.6 on the dead ends a certificate found.

    ``potential``: the partition μ of (c4)–(c5); then each system flow is split in two classes
    (valid inequalities, :func:`_region_classes`): flow at a place whose node of G in history q
    has μ = 1 (inside the region R the test reaches without passing I) and flow elsewhere."""
    import pulp

    Gs = pg.G_sys
    # a G edge of each cut decision (cut_key): the physical move in history q, or a static
    # move (c9), an obstacle in every history, also where G has no edge of it
    edge_at: dict[tuple[object, tuple[str, str]], int] = {}
    for k in group_of:
        edge_at.setdefault(cut_key(pg, k, static), k)
    static_at = {move: k for (where, move), k in edge_at.items() if where == "static"}
    hist_with_cuts = {q for (q, _) in edge_at if q != "static"}
    keep_live = keep_live or {}
    hist_with_cuts |= (set(pg.S_Gsys) | set(keep_live)) if static_at else set()
    harness = pg.ts.harness
    n_cons = n_cont = nets = 0
    reached = reached or {}
    sys_place = [s for s, _ in Gs.nodes]
    for q in sorted(set(pg.S_Gsys) | set(keep_live)):
        first = set(pg.S_Gsys.get(q, ()))
        sources = sorted(first | set(keep_live.get(q, ())))
        if not sources or q not in hist_with_cuts:
            continue  # no cut can be placed in q: the sources keep their paths (4.11)
        if pg.components[q][0] in pg.b_sys.accepting:
            continue  # already at the goal
        batches = [[s] for s in sources] if per_source else [sources]
        for bi, batch in enumerate(batches):
            reach = sys_reach(pg, batch)  # the part of G_sys flow from these sources can use
            cap = len(batch)
            srcset = set(batch)
            ks = [
                k
                for k in range(len(Gs.edges))
                if Gs.edges[k][0] in reach
                and Gs.edges[k][1] in reach
                and not (per_source and Gs.edges[k][1] in srcset)
            ]
            g = {k: _var(prob, f"g{q}_{bi}_{k}", 0, cap) for k in ks}
            n_cont += len(ks)
            nets += 1
            inc: dict[int, list[int]] = {}
            out: dict[int, list[int]] = {}
            for k in ks:
                a, b = Gs.edges[k]
                out.setdefault(a, []).append(k)
                inc.setdefault(b, []).append(k)
                tr = (Gs.nodes[a][0], Gs.nodes[b][0])
                move = physical_move(pg, tr)
                e = static_at.get(move, edge_at.get((q, move))) if tr in harness else None
                if e is not None:  # (c7)
                    prob += g[k] + cap * d[group_of[e]] <= cap
                    n_cons += 1
            for x in reach:
                if x in pg.T_sys:
                    continue
                balance = pulp.lpSum(g[k] for k in out.get(x, ())) - pulp.lpSum(
                    g[k] for k in inc.get(x, ())
                )
                if x in first:
                    prob += balance >= 1  # (c8)
                elif x in srcset:
                    prob += balance >= reached[(q, x)]  # (c8) where the test can reach x
                else:
                    prob += balance == 0  # (c6)
                n_cons += 1
            if potential is not None:
                cons, conts = _region_classes(
                    prob,
                    pg,
                    q,
                    potential,
                    region,
                    g,
                    Gs.edges,
                    sys_place,
                    cap,
                    f"s{q}_{bi}",
                )
                n_cons += cons
                n_cont += conts
    return n_cons, n_cont, nets


def _region_classes(
    prob,
    pg: ProductGraphs,
    q: int,
    potential: Mapping[int, object],
    region: frozenset[int],
    flow: Mapping[int, object],
    ends: Sequence[tuple[int, int]],
    place: Sequence[str],
    cap: int,
    name: str,
    shared: Container[int] | None = None,
    inside_only: Container[int] = (),
) -> tuple[int, int]:
    """Valid inequalities: a flow cannot slip out of the region R that the test reaches in history
    q without passing I, except by a move that leaves history q.

    Take μ = 1 exactly on the nodes of G_by that S reaches under the cuts (it satisfies (c4)–(c5)
    for every cut vector that blocks all bypasses). A state p is *inside* when its node (p, q) of
    G has μ = 1. ``flow[k]`` is a flow on an edge ``ends[k] = (x, y)`` of some network whose nodes
    are at the states ``place[x]``; the edges in ``shared`` (all when None) are gated by the cut
    decision of their move in history q: a system flow of history q, (c7), or the flow of G on a
    static move (c9); the others may leave R (their decision is another one). If the
    flow is inside at p and uses the (so uncut) move p → p', the edge of G from (p, q) on that
    move is uncut too; if it is an edge of G_by its head has μ = 1; if that head is (p', q) the flow
    is still inside. So the flow out of an inside state is split off, x_in ≤ cap·μ and
    flow − x_in ≤ cap·(1 − μ), it may take a bypass edge only into μ = 1 (never into T), and what
    arrives inside leaves inside. An integer answer meets these with x_in the flow on edges out of
    inside states. A fractional one can no longer leak a flow out of R through half cuts, the
    relaxation's weak spot: levels of flow it could not prove empty, it now proves at the root.
    ``flow`` must hold every edge of the network out of a node where inside flow arrives (what
    leaves there is counted); on the edges of ``inside_only`` other constraints already keep the
    flow inside (f ≤ μ). Returns (constraints, continuous variables) added."""
    import pulp

    G = pg.G
    node_in_q: dict[str, int | None] = {}

    def node_of(state: str) -> int | None:
        if state not in node_in_q:
            u = G.index.get((state, q))
            node_in_q[state] = u if u is not None and u in potential else None
        return node_in_q[state]

    inside: dict[int, object] = {}
    arriving: dict[int, list[int]] = {}
    leaving: dict[int, list[int]] = {}
    n_cons = n_cont = 0
    for k, x in flow.items():
        a, b = ends[k]
        u = node_of(place[a])
        if u is None:
            continue
        m = potential[u]
        if isinstance(m, int) and m == 0:
            continue
        if isinstance(m, int) or k in inside_only:
            xin = x  # the flow here is inside whenever it flows
        else:
            xin = _var(prob, f"in{name}_{k}", 0, cap)
            n_cont += 1
            prob += xin <= x
            prob += xin <= cap * m
            prob += x - xin <= cap * (1 - m)
            n_cons += 3
        inside[k] = xin
        leaving.setdefault(a, []).append(k)
        kq = pg.edge_on_move(u, place[b])
        if kq is None or kq not in region or (shared is not None and k not in shared):
            continue
        head = G.edges[kq][1]
        mh = potential[head]
        if isinstance(mh, int):
            if mh == 0:
                xin.upBound = 0
            continue
        prob += xin <= cap * mh
        n_cons += 1
        if head == node_of(place[b]):
            arriving.setdefault(b, []).append(k)
    for y, ins in arriving.items():
        prob += pulp.lpSum(inside[k] for k in leaving.get(y, ())) >= pulp.lpSum(
            inside[k] for k in ins
        )
        n_cons += 1
    return n_cons, n_cont


def reactive_map(pg: ProductGraphs, cuts: list[int]) -> dict[int, list[tuple[str, str]]]:
    """C(q) (4.17): the transitions (s, s') cut on an edge out of a node (s, q)."""
    out: dict[int, set[tuple[str, str]]] = {}
    for k in cuts:
        u, _ = pg.G.edges[k]
        out.setdefault(pg.G.nodes[u][1], set()).add(pg.G.transition(k))
    return {q: sorted(v) for q, v in sorted(out.items())}
