"""MILP-REACTIVE over labels of the nodes of G that a run passes before I.

A reactive cut is one decision per move in one history (4.13), and G has one node per state
and history, so the cuts that block every bypass (Thm. 4.4) are those of a *labelling* of the
nodes a run can pass before I (reachable from S without I, with a path to T): ℓ(u) = 0 where
a run reaches u, 1 elsewhere (S at 0, nodes of T at 1). An open edge between two such nodes
never raises the label, and conversely cuts on every edge that raises a labelling block every
bypass (edges into I are free). This is (c4)–(c5) with the partition μ = 1 − ℓ made binary,
and three consequences the relaxation of the plain model does not see:

* the flow (Lemma 4.7) passes nodes before I only at label 0 (a flow path reaches them);
* (c6)–(c8): under the cuts of history q, a path of G_sys from each source to T_sys. Such a
  path, once it last leaves a state of label 0 in q, is outside q's label 0 for good: from
  there the only ways on are cut, or leave q (the move after the last such state: into
  another history or a node no run passes before I, or a move G has no edge for in q — the
  system, in another state of its own, may take it where q's runs could not go on). So besides
  the exact unit flow per source, a unit flow from the sources and the states where moves
  leave q, on states not at label 0 in q, is valid — and it makes the labels of a region the
  system must cross on its way to its goal whole;
* there are no cuts after I (they only remove flow: cut_groups drops them).

Per flow level F: the labels, a cut variable per cut group implied by them, the flow of F,
the two system flows per history with cuts, and the fewest cut edges Σ |g| d_g ((4.9)). The
same optimum as MILP-REACTIVE (tests/synthesis: exhaustive search and the plain model); 15×15
bench instance: the plain model's bound 7 after 60 s, the labels prove 14 cuts in about a
minute.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Sequence

from avtest.synthesis.cut_decisions import physical_move
from avtest.synthesis.milp import add_unit_flow, new_var
from avtest.synthesis.product import ProductGraphs, coreachable, max_flow, sys_reach
from avtest.synthesis.visit_labels import CutVariables, LabelAnswer, fewest_cuts, solve_levels

MAX_ENTRIES = 6  # nodes of I entered from before it, for the flow after I without variables


def solve_reactive_labels(
    pg: ProductGraphs,
    groups: Sequence[Sequence[int]],
    upper: int,
    solver: str = "auto",
    time_limit: float | None = None,
    threads: int | None = None,
) -> LabelAnswer | None:
    """MILP-REACTIVE's optimum by labels (module docstring), flow level by level from
    ``upper``. ``groups``: MILP-REACTIVE's cut groups (a move without one cannot be cut). None
    when the start already meets the test objective, or no labelling was found (every level
    empty, or the time ran out)."""
    if pg.source in pg.I:
        return None
    parts = nodes_before_i(pg)
    after = gale_capacities(pg, parts)

    def solve(_order, level: int, budget, cutoff):
        return _solve_level(pg, parts, after, groups, level, solver, budget, threads, cutoff)

    return solve_levels([None], solve, upper, time_limit)


def nodes_before_i(pg: ProductGraphs) -> tuple[frozenset[int], frozenset[int]]:
    """The nodes before I (reachable from S without I, with a path to T; goals included as
    ends) and the nodes of I with a path to T."""
    G, I, T = pg.G, pg.I, pg.T  # noqa: E741 (the thesis's names)
    live = coreachable(len(G.nodes), G.edges, set(T))
    before, stack = {pg.source}, [pg.source]
    while stack:
        u = stack.pop()
        if u in T:
            continue
        for k in G.out[u]:
            v = G.edges[k][1]
            if v in live and v not in I and v not in before:
                before.add(v)
                stack.append(v)
    return frozenset(before), frozenset(u for u in I if u in live)


def gale_capacities(pg: ProductGraphs, parts) -> dict[frozenset[int], int] | None:
    """Where few nodes of I are entered from before it: for each set A of them the max flow
    A → T after I, uncut (no cut stands there). Flows into them can go on to T exactly when
    each set A takes in at most that (Gale's theorem: the max-flow min-cut theorem with
    supplies), so the flow after I needs no variables; None: too many such nodes."""
    G, T = pg.G, pg.T
    before, in_i = parts
    entries = sorted({v for u, v in G.edges if u in before and u not in T and v in in_i})
    if len(entries) > MAX_ENTRIES:
        return None
    usable = {k for k, (u, v) in enumerate(G.edges) if u in in_i and v in in_i | T}
    return {
        frozenset(a): max_flow(len(G.nodes), G.edges, set(a), set(T), usable)
        for r in range(1, len(entries) + 1)
        for a in itertools.combinations(entries, r)
    }


def _solve_level(
    pg: ProductGraphs,
    parts: tuple[frozenset[int], frozenset[int]],
    after: dict[frozenset[int], int] | None,
    groups: Sequence[Sequence[int]],
    flow: int,
    solver: str,
    time_limit: float | None,
    threads: int | None,
    cutoff: float | None,
) -> tuple[str, list[int], float, float | None]:
    """One flow level: (status, cut groups, cut edges, the solver's bound on them)."""
    import pulp

    started = time.perf_counter()

    G, T, src = pg.G, pg.T, pg.source
    before, in_i = parts
    group_of = {k: gi for gi, g in enumerate(groups) for k in g}
    prob = pulp.LpProblem("reactive_labels", pulp.LpMinimize)
    # x[u] = label of node u before I (1: no run reaches it)
    x: dict[int, object] = {}
    for u in sorted(before):
        x[u] = 0 if u == src else 1 if u in T else new_var(prob, f"x{u}", 0, 1, "Binary")
    cuts = CutVariables(prob, group_of)
    cut, cut_of = cuts.by_group, cuts.of

    used = []  # the edges a flow may take
    for k, (u, v) in enumerate(G.edges):
        if u in T or u == v:
            continue
        if u in before and v in before:
            if not cuts.at_least(k, x[v] - x[u]):
                return "infeasible", [], 0.0, None, None
            used.append(k)
        elif (u in before or (u in in_i and after is None)) and v in in_i | T:
            used.append(k)

    def flow_bounds(k: int) -> list:
        u, v = G.edges[k]
        return [1 - x[w] for w in (u, v) if w in before] + [1 - cut_of(k)]

    if after is None:  # the flow after I on its own variables
        add_unit_flow(prob, "f", G.edges, used, {src}, T, flow, flow_bounds)
    else:  # into the nodes of I, within what goes on from each set of them (gale_capacities)
        entries = set().union(*after) if after else set()
        into = add_unit_flow(prob, "f", G.edges, used, {src}, entries | T, flow, flow_bounds)
        for a, most in after.items():
            prob += pulp.lpSum(y for v in a for y in into.get(v, ())) <= most
    if not keeps_a_way(prob, pg, before, x, cut, group_of):
        return "infeasible", [], 0.0, None, None
    return fewest_cuts(prob, cut, groups, solver, time_limit, threads, cutoff, started)


def keeps_a_way(prob, pg: ProductGraphs, before, x, cut, group_of) -> bool:
    """(c6)–(c8) for each history with cuts, and their consequence on labels (module
    docstring); False if a source has no path to T_sys even without cuts."""
    G, Gs = pg.G, pg.G_sys
    state = [s for s, _ in Gs.nodes]
    harness = pg.ts.harness
    walls: dict[int, dict[tuple[str, str], object]] = {}  # history -> move -> cut variable
    for k, gi in group_of.items():
        at = walls.setdefault(pg.history(G.edges[k][0]), {})
        if gi in cut:
            at[physical_move(pg, G.transition(k))] = cut[gi]
    for q in sorted(walls):
        sources = [s for s in pg.S_Gsys.get(q, ()) if s not in pg.T_sys]
        if not sources or pg.components[q][0] in pg.b_sys.accepting:
            continue
        own = {s: sys_reach(pg, [s]) for s in sources}
        if not all(own[s] & pg.T_sys for s in sources):
            return False  # as MILP-REACTIVE: a history that can be cut keeps its sources live
        wall_of = walls[q]
        if not wall_of:
            continue  # no cut in q: its sources keep their paths
        # the labels of q's nodes, by state; the states of the moves that leave them
        label = {G.nodes[u][0]: x[u] for u in before if pg.history(u) == q}
        leave = _leaving_moves(pg, {u for u in before if pg.history(u) == q})

        def crossing(k: int, wall_of=wall_of) -> list:
            a, b = Gs.edges[k]
            tr = (state[a], state[b])
            d = wall_of.get(physical_move(pg, tr)) if tr in harness else None
            return [] if d is None else [1 - d]

        def off_label_0(k: int, label=label, crossing=crossing) -> list:
            return crossing(k) + [label[state[a]] for a in Gs.edges[k] if state[a] in label]

        reach = sys_reach(pg, sources)
        targets = reach & pg.T_sys
        for i, s in enumerate(sources):
            ks = [k for k, (a, b) in enumerate(Gs.edges) if a in own[s] and b in own[s]]
            add_unit_flow(prob, f"g{q}_{i}_", Gs.edges, ks, {s}, own[s] & pg.T_sys, 1, crossing)
        starts = set(sources) | {a for a in reach if state[a] in leave}
        if starts & targets:
            continue  # a path may end where it leaves q: nothing more to say
        ks = [k for k, (a, b) in enumerate(Gs.edges) if a in reach and b in reach]
        add_unit_flow(prob, f"h{q}_", Gs.edges, ks, starts, targets, 1, off_label_0)
    return True


def _leaving_moves(pg: ProductGraphs, inside: set[int]) -> set[str]:
    """The states a system's path can step to from a node of ``inside`` (one history's nodes
    before I) without its label binding the step: a move of the system whose edges of G go
    to another history or to a node no run passes before I, or that has no edge of G at all
    (G keeps only the moves a run of that history can go on from: the system, in another
    state of its own automaton at the same place, may still take it — into its goal, say,
    after meeting an obligation this history still has pending). Moves into T are left out:
    from a node at label 0 they are cut."""
    G, ts = pg.G, pg.ts
    leave: set[str] = set()
    for u in sorted(inside - pg.T):
        here = G.nodes[u][0]
        heads: dict[str, list[int]] = {}
        for k in G.out[u]:
            v = G.edges[k][1]
            heads.setdefault(G.nodes[v][0], []).append(v)
        for t in ts.successors(here):
            if t == here:
                continue
            vs = heads.get(t)
            if not vs or any(v not in pg.T and v not in inside for v in vs):
                leave.add(t)
    return leave
