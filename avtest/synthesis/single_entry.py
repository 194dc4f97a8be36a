"""MILP-STATIC where the test objective is met at one node of G: labels of states.

Where every run meets the test objective (enters I) at one node P of G, at one place p (a visit
``F p``, with any system objective: safety terms ``G !a``, reactions ``G(p -> F q)``), and the
part of G a run passes before it (reachable from S without I, with a path to T) has one node
per state of the system, the walls that block every bypass (Thm. 4.4) are those of a
*labelling* of those states: ℓ(s) = 0 where a run reaches s before p, 1 elsewhere (S at 0, the
goals a run could reach before p at 1). An open move never raises the label, except the move
into p; the walls are exactly the other moves that raise a labelling, and conversely walls on
them block every bypass (a run at label 0 can only leave it through p). Every flow path passes
P, so the flow (Lemma 4.7) is the smaller of the max flow S → P in the label-0 part and the max
flow P → T after it. Walls (MILP-STATIC (4.14), one-way or tied both ways (c14)) stand after p
too: a flow path after P that enters a label-0 state can only come back through P (a cycle),
so the flow after P stays on label-1 states (where every state it passes has a label and every
goal a run could reach there is at label 1; else it is only kept from the walls).

So per flow level F: a binary label per state, a wall per cut group implied by the labels, a
flow of F in the label-0 part and one after P, and the fewest cut edges Σ |g| w_g, as (4.9)
counts them. The same optimum as MILP-STATIC (tests/synthesis: against exhaustive search and
the plain model); the solver branches on where the region the test reaches before p ends
instead of on walls (15×15 bench instance: MILP-STATIC's bound 20 after 60 s, the labels prove
28 cuts in 22 s). Reactive cuts: :mod:`avtest.synthesis.reactive_labels`.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

from avtest.synthesis.milp import add_unit_flow, new_var
from avtest.synthesis.product import ProductGraphs, coreachable
from avtest.synthesis.visit_labels import CutVariables, LabelAnswer, fewest_cuts, solve_levels


@dataclass(frozen=True)
class SingleEntry:
    """The parts of G a labelling needs: the nodes before I (``before``: one per state), the
    node P where every run enters I, the nodes after it (``after``), and whether the flow after
    P may be kept on label-1 states (module docstring)."""

    before: frozenset[int]
    entry: int
    after: frozenset[int]
    after_on_labels: bool


def single_entry_structure(pg: ProductGraphs) -> SingleEntry | None:
    """The structure of the module docstring, read off G, or None where it does not hold."""
    G, I, T = pg.G, pg.I, pg.T  # noqa: E741 (the thesis's names)
    src = pg.source
    if src in I or src in T:
        return None
    live = coreachable(len(G.nodes), G.edges, set(T))
    if src not in live:
        return None
    before, stack, entries = {src}, [src], set()
    while stack:
        u = stack.pop()
        if u in T:
            continue  # a goal ends the run
        for k in G.out[u]:
            v = G.edges[k][1]
            if v not in live:
                continue
            if v in I:
                entries.add(v)
            elif v not in before:
                before.add(v)
                stack.append(v)
    if len(entries) != 1:
        return None
    (entry,) = entries
    history = pg.history(src)
    states = [G.nodes[u][0] for u in before]
    if len(set(states)) != len(states):
        return None
    if any(pg.history(u) != history for u in before if u not in T):
        return None  # (a goal node has the system's accepting state as its history)
    after, stack = {entry}, [entry]
    while stack:
        u = stack.pop()
        if u in T:
            continue
        for k in G.out[u]:
            v = G.edges[k][1]
            if v not in live or v in after:
                continue
            if v not in I and v not in T:
                return None  # the test objective is not kept once met
            after.add(v)
            stack.append(v)
    label_states = set(states)
    goal_states = {G.nodes[u][0] for u in before if u in T}
    on_labels = all(G.nodes[u][0] in label_states for u in after if u != entry) and all(
        G.nodes[u][0] in goal_states for u in after if u in T
    )
    return SingleEntry(frozenset(before), entry, frozenset(after), on_labels)


def solve_single_entry(
    pg: ProductGraphs,
    entry: SingleEntry,
    groups: Sequence[Sequence[int]],
    upper: int,
    solver: str = "auto",
    time_limit: float | None = None,
    threads: int | None = None,
) -> LabelAnswer | None:
    """MILP-STATIC's optimum by labels (module docstring), flow level by level from ``upper``.
    ``groups``: MILP-STATIC's cut groups (a move without one cannot be walled). None when no
    labelling was found (every level empty, or the time ran out)."""

    def solve(_order, level: int, budget, cutoff):
        return _solve_level(pg, entry, groups, level, solver, budget, threads, cutoff)

    return solve_levels([None], solve, upper, time_limit)


def _solve_level(
    pg: ProductGraphs,
    entry: SingleEntry,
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

    G, T = pg.G, pg.T
    state = [s for s, _ in G.nodes]
    group_of = {k: gi for gi, g in enumerate(groups) for k in g}
    prob = pulp.LpProblem("single_entry_labels", pulp.LpMinimize)
    before, after, P = entry.before, entry.after, entry.entry
    # x[s] = label of state s (1: a run cannot reach it before p)
    x: dict[str, object] = {}
    for u in sorted(before):
        s = state[u]
        if u == pg.source:
            x[s] = 0
        elif u in T:
            x[s] = 1
        else:
            x[s] = new_var(prob, f"x{len(x)}", 0, 1, "Binary")
    walls = CutVariables(prob, group_of)
    cut, wall = walls.by_group, walls.of

    # the moves before I: a cut wherever the label rises, but into P
    inner = [k for k, (u, v) in enumerate(G.edges) if u in before and v in before and u not in T]
    into = [k for k, (u, v) in enumerate(G.edges) if u in before and v == P and u not in T]
    for k in inner:
        u, v = G.edges[k]
        if not walls.at_least(k, x[state[v]] - x[state[u]]):
            return "infeasible", [], 0.0, None, None
    # the flow before I, on label-0 states, from S to P
    add_unit_flow(
        prob,
        "f",
        G.edges,
        inner + into,
        {pg.source},
        {P},
        flow,
        lambda k: [1 - x[state[e]] for e in G.edges[k] if e != P] + [1 - wall(k)],
    )
    on = [
        k for k, (u, v) in enumerate(G.edges) if u in after and v in after and u not in T and v != P
    ]

    def bounds(k: int) -> list:
        out = [1 - wall(k)]
        if entry.after_on_labels:
            out += [x[state[e]] for e in G.edges[k] if e != P]
        return out

    add_unit_flow(prob, "z", G.edges, on, {P}, set(after) & T, flow, bounds)
    return fewest_cuts(prob, cut, groups, solver, time_limit, threads, cutoff, started)
