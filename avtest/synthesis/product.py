"""Product graphs of flow-based test synthesis (Sec. 4.4).

From a transition system T and the objectives, :func:`build_product_graphs` constructs the
specification product B_π = B_sys ⊗ B_test (Def. 4.6), the virtual product graph G = T ⊗ B_π
(Def. 4.12) and the system product graph G_sys = T ⊗ B_sys (Def. 4.13), with the products taken as
in Def. 2.6: (s, q) → (s', δ(q, L(s'))) for every move (s, s'), initial node (s0, δ(q0, L(s0))).

Only the part of G reachable from its source S is built, and nodes that cannot reach T are
dropped (no flow, cut or feasibility constraint can involve them: a path of G_sys from such a node
to T_sys would lift to a path of G to T). The stay moves are not edges of the graphs (they carry
no flow and cannot be restricted); edges into S or out of T are kept (they count in Gr_static)
but carry no flow (2.4) and are listed in ``no_flow``. The construction is one breadth-first
search per product: linear in the number of edges of G and G_sys.
"""

from __future__ import annotations

import functools
import time
from collections import deque
from dataclasses import dataclass, field

from avtest.errors import SpecError
from avtest.logic.automata import Automaton, product, translate
from avtest.logic.ltl import Compare, atoms, parse
from avtest.synthesis.transition_system import TransitionSystem

Node = tuple[str, int]  # (state of T, state of the automaton)


@dataclass
class Graph:
    """A directed product graph: ``nodes[i] = (s, q)``, ``edges[k] = (i, j)``."""

    nodes: list[Node]
    edges: list[tuple[int, int]]
    index: dict[Node, int] = field(default_factory=dict)
    out: list[list[int]] = field(default_factory=list)  # node → outgoing edge ids
    inc: list[list[int]] = field(default_factory=list)  # node → incoming edge ids

    def __post_init__(self) -> None:
        if not self.index:
            self.index = {n: i for i, n in enumerate(self.nodes)}
        self.out = [[] for _ in self.nodes]
        self.inc = [[] for _ in self.nodes]
        for k, (u, v) in enumerate(self.edges):
            self.out[u].append(k)
            self.inc[v].append(k)

    @property
    def size(self) -> tuple[int, int]:
        """[nodes, edges]."""
        return len(self.nodes), len(self.edges)

    def transition(self, k: int) -> tuple[str, str]:
        """The move (u.s, v.s) of T that edge k takes."""
        u, v = self.edges[k]
        return self.nodes[u][0], self.nodes[v][0]


@dataclass
class ProductGraphs:
    """B_π, G, G_sys and the node sets and maps of Sec. 4.4–4.5 (Defs. 4.6, 4.12–4.15).

    History variables q are the states of ``b_pi``; ``components[q] = (q_sys, q_test)``.
    ``S_G[q]`` (4.10), ``S_Gsys[q]`` (4.11), ``Gr[q]`` (4.12) and ``Gr_static[(s, s')]`` (4.24)
    hold node and edge ids of G (G_sys for ``S_Gsys``).
    """

    ts: TransitionSystem
    phi_sys: str
    phi_test: str
    b_sys: Automaton
    b_test: Automaton
    b_pi: Automaton
    components: list[tuple[int, int]]
    G: Graph
    G_sys: Graph
    source: int
    I: frozenset[int]  # noqa: E741 (the thesis's name)
    T: frozenset[int]
    T_sys: frozenset[int]
    sys_source: int
    S_G: dict[int, list[int]]
    S_Gsys: dict[int, list[int]]
    Gr: dict[int, list[int]]
    Gr_static: dict[tuple[str, str], list[int]]
    harness_edges: frozenset[int]
    sys_live: frozenset[int]
    no_flow: frozenset[int] = frozenset()
    stay_counts: tuple[int, int] = (0, 0)
    seconds: float = 0.0

    # --- maps -------------------------------------------------------------------------------

    def history(self, u: int) -> int:
        """The history variable q of node u = (s, q) of G."""
        return self.G.nodes[u][1]

    def project(self, u: int) -> int | None:
        """P_{G→G_sys}(u) (4.7): the G_sys node (u.s, q_sys), or None when it is not in G_sys."""
        s, q = self.G.nodes[u]
        return self.G_sys.index.get((s, self.components[q][0]))

    @functools.cached_property
    def _moves_out(self) -> dict[tuple[int, str], int]:
        return {(u, self.G.nodes[v][0]): k for k, (u, v) in enumerate(self.G.edges)}

    def edge_on_move(self, u: int, state: str) -> int | None:
        """The edge of G out of node u whose move goes to ``state`` (at most one: the product
        is deterministic), or None."""
        return self._moves_out.get((u, state))

    def E_I(self) -> frozenset[int]:
        """E(I): edges of G into or out of an intermediate node."""
        return frozenset(k for k, (u, v) in enumerate(self.G.edges) if u in self.I or v in self.I)

    def sizes(self, full_alphabet: bool = True) -> dict[str, list[int]]:
        """[states, edges] of B_sys, B_test, B_π, T, G and G_sys, counted as Table A.1 does.

        Edges of T, G and G_sys are the moves without the stay moves of goal states (a sink's stay
        move is implicit in the thesis's counts: Example 4.2's 2×3 grid has 17, not 18).
        The automata are counted over the full alphabet 2^AP (as the thesis's tables) when that is
        at most 2^10 letters, else over the letters of T.
        """
        autos = {"B_sys": self.b_sys, "B_test": self.b_test, "B_pi": self.b_pi}
        out: dict[str, list[int]] = {}
        n_aps = len(set(self.b_sys.aps) | set(self.b_test.aps))
        if full_alphabet and n_aps <= 10:
            full_sys, full_test = translate(self.phi_sys), translate(self.phi_test)
            autos = {"B_sys": full_sys, "B_test": full_test, "B_pi": product(full_sys, full_test)}
        for k, a in autos.items():
            out[k] = [a.n_states, a.n_edges]
        n, m = self.ts.size
        out["T"] = [n, m - len(self.ts.goals)]
        out["G"] = [len(self.G.nodes), len(self.G.edges) + self.stay_counts[0]]
        out["G_sys"] = [len(self.G_sys.nodes), len(self.G_sys.edges) + self.stay_counts[1]]
        return out


def _bfs_product(
    ts: TransitionSystem, auto: Automaton, cols: dict[str, int]
) -> tuple[list[Node], list[tuple[int, int]], int]:
    """Reachable part of T ⊗ B (Def. 2.6): nodes, all edges (self-loops included), initial node."""
    table = auto.table
    s0 = ts.initial
    start = (s0, int(table[auto.initial, cols[s0]]))
    index = {start: 0}
    nodes = [start]
    edges: list[tuple[int, int]] = []
    queue = deque([0])
    while queue:
        i = queue.popleft()
        s, q = nodes[i]
        row = table[q]
        for t in ts.successors(s):
            n = (t, int(row[cols[t]]))
            j = index.get(n)
            if j is None:
                j = index[n] = len(nodes)
                nodes.append(n)
                queue.append(j)
            edges.append((i, j))
    return nodes, edges, 0


def coreachable(n: int, edges: list[tuple[int, int]], targets: set[int]) -> set[int]:
    """Nodes 0..n-1 with a path to one of the targets along the edges (backward search)."""
    pred: list[list[int]] = [[] for _ in range(n)]
    for u, v in edges:
        pred[v].append(u)
    seen = set(targets)
    stack = list(targets)
    while stack:
        v = stack.pop()
        for u in pred[v]:
            if u not in seen:
                seen.add(u)
                stack.append(u)
    return seen


def sys_reach(pg: ProductGraphs, sources) -> set[int]:
    """The nodes of G_sys reachable from the sources through live nodes (``sys_live``)."""
    Gs = pg.G_sys
    seen, stack = set(sources), list(sources)
    while stack:
        a = stack.pop()
        for k in Gs.out[a]:
            b = Gs.edges[k][1]
            if b not in seen and b in pg.sys_live:
                seen.add(b)
                stack.append(b)
    return seen


def _columns(ts: TransitionSystem, auto: Automaton) -> dict[str, int]:
    return {s: auto.column(ts.letter(s)) for s in ts.states}


def build_product_graphs(ts: TransitionSystem, phi_sys: str, phi_test: str) -> ProductGraphs:
    """Algorithm 4.1, lines 2–13: automata, B_π, G, G_sys, S/I/T, T_sys, S_G, S_Gsys, Gr, Gr_static.

    The automata are built over the label sets of T only, so 2^|AP| is never enumerated.
    Raises SpecError when an objective uses a proposition that labels no state (a typo is the
    likely cause: such a proposition is false everywhere).
    """
    t0 = time.perf_counter()
    f_sys, f_test = parse(phi_sys), parse(phi_test)
    known = ts.propositions
    variables = ts.variables
    for name, f in (("system", f_sys), ("test", f_test)):
        for a in atoms(f):
            if isinstance(a, Compare):
                for term in (a.left, a.right):
                    if isinstance(term, str) and term not in variables:
                        raise SpecError(
                            f"{name} objective: {str(a)!r} compares {term!r}, which is not a "
                            "variable of the system's states (variables: "
                            f"{', '.join(sorted(variables)) or 'none'})"
                        )
            elif str(a) not in known:
                raise SpecError(
                    f"{name} objective: proposition {str(a)!r} labels no state of the system "
                    f"(labels: {', '.join(sorted(known)) or 'none'})"
                )
    letters = ts.letters()
    b_sys = translate(f_sys, letters=letters)
    b_test = translate(f_test, letters=letters)
    b_pi = product(b_sys, b_test, letters=letters)
    components = [tuple(c) for c in b_pi.components]  # type: ignore[attr-defined]
    acc_sys = b_sys.accepting
    acc_test = b_test.accepting

    # G = T ⊗ B_π (Def. 4.12), reachable part
    nodes, edges, src = _bfs_product(ts, b_pi, _columns(ts, b_pi))
    is_T = [components[q][0] in acc_sys for _, q in nodes]
    is_I = [components[q][1] in acc_test and not is_T[i] for i, (_, q) in enumerate(nodes)]
    # edges a flow can use: no stay moves, nothing out of T or into S (2.4)
    flow_edges = [(u, v) for u, v in edges if u != v and not is_T[u] and v != src]
    reach = coreachable(len(nodes), [(v, u) for u, v in flow_edges], {src})
    live = coreachable(len(nodes), flow_edges, {i for i in reach if is_T[i]}) & reach
    live.add(src)
    keep = sorted(live)
    renum = {old: new for new, old in enumerate(keep)}
    g_nodes = [nodes[i] for i in keep]
    # every move between kept nodes but the stay moves; those out of T or into S carry no flow
    g_edges = [(renum[u], renum[v]) for u, v in edges if u != v and u in live and v in live]
    goals = set(ts.goals)
    g_loops = sum(1 for u, v in edges if u == v and u in live and nodes[u][0] not in goals)
    G = Graph(g_nodes, g_edges)
    source = renum[src]
    no_flow = frozenset(k for k, (u, v) in enumerate(g_edges) if v == source or is_T[keep[u]])
    T_set = frozenset(renum[i] for i in keep if is_T[i])
    I_set = frozenset(renum[i] for i in keep if is_I[i])

    # G_sys = T ⊗ B_sys (Def. 4.13), reachable part; T_sys (Def. 4.15)
    s_nodes, s_edges_all, s_src = _bfs_product(ts, b_sys, _columns(ts, b_sys))
    is_Ts = [q in acc_sys for _, q in s_nodes]
    s_edges = [(u, v) for u, v in s_edges_all if u != v and not is_Ts[u]]
    s_loops = sum(1 for u, v in s_edges_all if u == v and s_nodes[u][0] not in goals)
    G_sys = Graph(s_nodes, s_edges)
    T_sys = frozenset(i for i in range(len(s_nodes)) if is_Ts[i])
    sys_live = frozenset(coreachable(len(s_nodes), s_edges, set(T_sys)))

    # S_G(q) (4.10): first observations of q — entered from another history, or the source.
    # (Read literally, (4.10) asks that *no* incoming edge has the same q, which the stay move of
    # every state would make empty; the thesis's wording "possible first observations" is meant.)
    S_G: dict[int, list[int]] = {}
    for k, (u, v) in enumerate(G.edges):
        if k not in no_flow and g_nodes[u][1] != g_nodes[v][1]:
            S_G.setdefault(g_nodes[v][1], []).append(v)
    S_G.setdefault(g_nodes[source][1], []).append(source)
    for q in S_G:
        S_G[q] = sorted(set(S_G[q]))
    # S_Gsys(q) (4.11): their projections that can reach T_sys
    S_Gsys: dict[int, list[int]] = {}
    for q, us in S_G.items():
        out = set()
        for u in us:
            s, _ = g_nodes[u]
            j = G_sys.index.get((s, components[q][0]))
            if j is not None and j in sys_live:
                out.add(j)
        S_Gsys[q] = sorted(out)
    # Gr(q) (4.12) and Gr_static (4.24)
    Gr: dict[int, list[int]] = {}
    Gr_static: dict[tuple[str, str], list[int]] = {}
    harness = ts.harness
    h_edges = set()
    for k, (u, v) in enumerate(G.edges):
        Gr.setdefault(g_nodes[u][1], []).append(k)
        tr = (g_nodes[u][0], g_nodes[v][0])
        Gr_static.setdefault(tr, []).append(k)
        if tr in harness:
            h_edges.add(k)
    seconds = time.perf_counter() - t0
    return ProductGraphs(
        ts=ts,
        phi_sys=str(f_sys),
        phi_test=str(f_test),
        b_sys=b_sys,
        b_test=b_test,
        b_pi=b_pi,
        components=components,
        G=G,
        G_sys=G_sys,
        source=source,
        I=I_set,
        T=T_set,
        T_sys=T_sys,
        sys_source=s_src,
        S_G=S_G,
        S_Gsys=S_Gsys,
        Gr=Gr,
        Gr_static=Gr_static,
        harness_edges=frozenset(h_edges),
        sys_live=sys_live,
        no_flow=no_flow,
        stay_counts=(g_loops, s_loops),
        seconds=seconds,
    )


def max_flow(
    n: int, edges: list[tuple[int, int]], sources: set[int], targets: set[int], usable: set[int]
) -> int:
    """Unit-capacity max flow (augmenting paths, BFS) over the edge ids in ``usable``.

    Edges into a source or out of a target carry no flow (2.4).
    """
    return max_flow_and_cut(n, edges, sources, targets, usable)[0]


def max_flow_and_cut(
    n: int,
    edges: list[tuple[int, int]],
    sources: set[int],
    targets: set[int],
    usable: set[int],
    limit: int | None = None,
) -> tuple[int, set[int]]:
    """:func:`max_flow`, stopped once it reaches ``limit``, and the nodes the residual graph
    reaches from the sources: below the limit, the source side of a minimum cut (its edges to
    the other side are all saturated)."""
    if sources & targets:
        return 0, set(sources)
    cap: dict[tuple[int, int], int] = {}
    adj: list[set[int]] = [set() for _ in range(n + 2)]
    S, T = n, n + 1
    for k in usable:
        u, v = edges[k]
        if u in targets or v in sources or u == v:
            continue
        cap[(u, v)] = cap.get((u, v), 0) + 1
        cap.setdefault((v, u), 0)
        adj[u].add(v)
        adj[v].add(u)
    big = len(usable) + 1
    for s in sources:
        cap[(S, s)] = big
        cap.setdefault((s, S), 0)
        adj[S].add(s)
        adj[s].add(S)
    for t in targets:
        cap[(t, T)] = big
        cap.setdefault((T, t), 0)
        adj[t].add(T)
        adj[T].add(t)
    flow = 0
    while True:
        parent = {S: S}
        queue = deque([S])
        while queue and T not in parent:
            x = queue.popleft()
            for y in adj[x]:
                if y not in parent and cap.get((x, y), 0) > 0:
                    parent[y] = x
                    queue.append(y)
        if T not in parent or (limit is not None and flow >= limit):
            return flow, set(parent) - {S, T}
        y = T
        while y != S:
            x = parent[y]
            cap[(x, y)] -= 1
            cap[(y, x)] += 1
            y = x
        flow += 1
