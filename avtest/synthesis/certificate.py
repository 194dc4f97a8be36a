"""Independent check of synthesized cuts by graph search — no solver involved (Sec. 4.5).

A :class:`Certificate` re-derives, from the product graphs and the cut edges alone:

* the bypass flow on G_by = (V ∖ I, E ∖ (E(I) ∪ C)) is 0 (Theorem 4.4);
* for every history variable q and every s ∈ S_Gsys(q), a path to T_sys on G_sys avoiding the
  transitions of C(q) (Theorem 4.5);
* no new dead ends (Corollary 4.6): every node the test can reach (from S on G without the cut
  edges) whose projection could reach T_sys before the cuts still can under C(q);
* the max flow from S to T on G without the cuts equals the reported flow F (Lemma 4.7);
* the cuts respect the harness (c1) and, for static transitions, the grouping (c9).
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, field
from typing import Protocol

from avtest.synthesis.cut_decisions import cut_key, physical_move
from avtest.synthesis.product import ProductGraphs, coreachable, max_flow


class CutAnswer(Protocol):
    """What the certificate reads of an answer (a :class:`avtest.synthesis.flow.FlowResult`;
    named by its fields so that the certificate depends on no solver)."""

    mode: str
    flow: int
    cuts: list[int]
    static_transitions: frozenset[tuple[str, str]]
    static_obstacles: Collection[tuple[str, str]]
    bidirectional: bool


@dataclass
class Certificate:
    """The outcome of the independent checks; ``holds`` when every one passed."""

    bypass_flow: int
    system_paths_ok: bool
    no_new_dead_ends: bool
    max_flow: int
    reported_flow: int
    harness_ok: bool
    grouping_ok: bool
    problems: list[str] = field(default_factory=list)
    dead_ends: list[tuple[int, int]] = field(default_factory=list)  # (history, G_sys node)

    @property
    def flow_ok(self) -> bool:
        """The max flow under the cuts equals the reported F."""
        return self.max_flow == self.reported_flow

    @property
    def holds(self) -> bool:
        """All checks passed."""
        return (
            self.bypass_flow == 0
            and self.system_paths_ok
            and self.no_new_dead_ends
            and self.flow_ok
            and self.harness_ok
            and self.grouping_ok
            and self.reported_flow >= 1
        )

    def to_json(self) -> dict:
        """The certificate as plain data."""
        return {
            "holds": self.holds,
            "bypass_flow": self.bypass_flow,
            "system_paths_ok": self.system_paths_ok,
            "no_new_dead_ends": self.no_new_dead_ends,
            "max_flow": self.max_flow,
            "flow_ok": self.flow_ok,
            "harness_ok": self.harness_ok,
            "grouping_ok": self.grouping_ok,
            "problems": list(self.problems),
        }


def reachable(
    starts: list[int] | set[int], out: list[list[int]], edges: list[tuple[int, int]], ok
) -> set[int]:
    """Nodes reachable from ``starts`` over the edges k with ``ok(k)``."""
    seen = set(starts)
    stack = list(starts)
    while stack:
        x = stack.pop()
        for k in out[x]:
            y = edges[k][1]
            if y not in seen and ok(k):
                seen.add(y)
                stack.append(y)
    return seen


def sys_can_reach_goal(pg: ProductGraphs, blocked: set[tuple[str, str]]) -> set[int]:
    """G_sys nodes with a path to T_sys avoiding the transitions in ``blocked``."""
    Gs = pg.G_sys
    open_edges = [(u, v) for u, v in Gs.edges if (Gs.nodes[u][0], Gs.nodes[v][0]) not in blocked]
    return coreachable(len(Gs.nodes), open_edges, set(pg.T_sys))


def certify(
    pg: ProductGraphs,
    cuts: list[int],
    reported_flow: int,
    static_transitions: frozenset[tuple[str, str]] = frozenset(),
    static_obstacles: frozenset[tuple[str, str]] | set = frozenset(),
    *,
    mode: str | None = None,
    bidirectional: bool = False,
) -> Certificate:
    """Check cut edges of G (edge ids) by graph search alone (Theorems 4.4, 4.5, Cor. 4.6).

    What is checked is what the mode promises, the obstacles as they would be built: each cut
    is one decision per physical move (:func:`~avtest.synthesis.flow.cut_key`: in every
    history and at every fuel level for a static one, at every fuel level of its history for a
    reactive one), so the checks run on the *realized* cuts — every edge of G whose move and
    history (or staticness) a cut shares — and every harness edge of a realized decision (and,
    ``bidirectional``, of its reverse) must be among the cuts. ``static_obstacles`` (4.19) are
    in place in every history, so the system's paths must avoid them (at every fuel level) in
    every history too. ``mode`` ``static`` makes every transition static (default: those in
    ``static_transitions``).
    """

    G = pg.G
    static = frozenset(pg.Gr_static) if mode == "static" else frozenset(static_transitions)
    problems: list[str] = []
    # the realized obstacles: every edge whose cut decision is one of the cuts'
    decisions = {cut_key(pg, k, static) for k in cuts}
    if bidirectional:  # a wall blocks both ways
        decisions |= {(where, (b, a)) for where, (a, b) in decisions}
    key_of = [cut_key(pg, k, static) for k in range(len(G.edges))]
    realized = {k for k in range(len(G.edges)) if key_of[k] in decisions}
    grouping_ok = True
    EI = pg.E_I()
    missing = sorted(k for k in realized - set(cuts) if k in pg.harness_edges and k not in EI)
    if missing:
        grouping_ok = False
        where, move = key_of[missing[0]]
        at = "in every history" if where == "static" else f"in history {where}"
        ways = " and both ways" if bidirectional else ""
        problems.append(
            f"the move {move[0]} -> {move[1]} is left open {at} on {len(missing)} edge(s) where "
            f"an obstacle of the answer blocks it (an obstacle blocks a move at every level of "
            f"the system's state{ways}): no obstacle does what these cuts do"
        )
    cutset = realized | set(cuts)
    nodes = list(range(len(G.nodes)))
    # Theorem 4.4: bypass flow on G_by
    by_edges = {
        k for k, (u, v) in enumerate(G.edges) if k not in cutset and u not in pg.I and v not in pg.I
    }
    bypass = (
        0 if pg.source in pg.I else max_flow(len(nodes), G.edges, {pg.source}, set(pg.T), by_edges)
    )
    if bypass:
        problems.append(
            f"bypass flow {bypass}: some run reaches the goal without the test objective"
        )
    # Lemma 4.7: max flow with the cuts
    kept = {k for k in range(len(G.edges)) if k not in cutset}
    mf = max_flow(len(nodes), G.edges, {pg.source}, set(pg.T), kept)
    if mf != reported_flow:
        problems.append(f"max flow with the cuts is {mf}, reported {reported_flow}")
    # (c1) harness
    harness_ok = all(k in pg.harness_edges for k in cutset)
    if not harness_ok:
        problems.append(
            "a cut (every level of its move, as the obstacle it is) is not in the test harness"
        )
    # reactive map C(q) of the realized cuts, and the static walls at every level of the
    # system's state (also on transitions G has no edge of)
    C: dict[int, set[tuple[str, str]]] = {}
    for k in cutset:
        C.setdefault(pg.history(G.edges[k][0]), set()).add(G.transition(k))
    walls = {physical_move(pg, tr) for tr in static_obstacles}
    walls |= {move for where, move in decisions if where == "static"}
    walled = {tr for tr in pg.ts.transitions if physical_move(pg, tr) in walls}
    cache: dict[int, set[int]] = {}

    def live_under(q: int) -> set[int]:
        if q not in cache:
            cache[q] = sys_can_reach_goal(pg, C.get(q, set()) | walled)
        return cache[q]

    # Theorem 4.5
    sys_ok = True
    for q, sources in pg.S_Gsys.items():
        ok = live_under(q)
        for s in sources:
            if s not in ok:
                sys_ok = False
                problems.append(
                    f"history {q}: the system at {pg.G_sys.nodes[s][0]} has no path to its goal "
                    "under the cuts C(q)"
                )
    # Corollary 4.6, on the nodes a test can reach
    reach = reachable(
        [pg.source], G.out, G.edges, lambda k: k not in cutset and k not in pg.no_flow
    )
    dead_ok = True
    dead_ends: list[tuple[int, int]] = []
    for u in sorted(reach):
        if u in pg.T:
            continue
        p = pg.project(u)
        if p is None or p not in pg.sys_live:
            continue
        if p not in live_under(pg.history(u)):
            dead_ok = False
            dead_ends.append((pg.history(u), p))
            problems.append(
                f"dead end: reachable state {G.nodes[u][0]} in history {pg.history(u)} lost its "
                "path to the goal"
            )
    return Certificate(
        bypass_flow=bypass,
        system_paths_ok=sys_ok,
        no_new_dead_ends=dead_ok,
        max_flow=mf,
        reported_flow=reported_flow,
        harness_ok=harness_ok,
        grouping_ok=grouping_ok,
        problems=problems[:10],
        dead_ends=sorted(set(dead_ends)),
    )


def certify_result(pg: ProductGraphs, res: CutAnswer) -> Certificate:
    """:func:`certify` a solver's answer as its mode promises (static, reactive or mixed
    grouping, bidirectional walls)."""
    return certify(
        pg,
        res.cuts,
        res.flow,
        res.static_transitions,
        set(res.static_obstacles),
        mode=res.mode,
        bidirectional=res.bidirectional,
    )
