"""A primal heuristic for MILP-STATIC: greedy walls, checked by graph search.

Where the system can undo its moves (Lemma 4.3), a cut vector is an answer of MILP-STATIC
(4.14) exactly when it blocks every bypass path S → T of G_by (the bypass region) and leaves
the max flow S → T at least 1. One such answer is built without a solver:

1. a corridor — a shortest path of G from S through a node of I to T; every cut group ((c9),
   (c14): one wall) that holds none of its edges is cut, so the corridor stays open;
2. if a bypass survives, the corridor passed some wall twice (there and back: a shortcut) or
   used a move the harness cannot restrict; the next corridor avoids those walls, up to
   REPAIRS times; then a depth-first search for a corridor that passes no place twice;
3. failing that, the bypasses are blocked one by one, each by the smallest wall on it that
   keeps a flow;
4. the walls are then taken down one at a time, the largest first (each saves the most cut
   edges), keeping down every wall whose removal opens no bypass. Removing walls never lowers
   the flow, so the result is an answer whose every wall is needed.

The answer is a warm start for the MILP and its fallback under a time limit; it is no optimum.
"""

from __future__ import annotations

import heapq
from collections import Counter, deque
from collections.abc import Sequence

from avtest.synthesis.product import ProductGraphs, max_flow

SEARCH_BUDGET = 200_000  # expansions of the search for a corridor that passes no place twice
REPAIRS = 200  # corridors that left a bypass open, each making the next avoid its walls


def greedy_static_cuts(
    pg: ProductGraphs, groups: Sequence[Sequence[int]], region: frozenset[int]
) -> list[int] | None:
    """Indices of the cut groups of a greedy MILP-STATIC answer (module docstring), or None
    when none of its ways finds one."""
    G = pg.G
    if pg.source in pg.I:
        return None
    group_of = {k: gi for gi, g in enumerate(groups) for k in g}
    region_out: list[list[int]] = [[] for _ in G.nodes]
    for k in region:
        u, v = G.edges[k]
        if u != v:
            region_out[u].append(k)
    targets = frozenset(pg.T)

    def bypass_path(cut_edges: set[int]) -> list[int] | None:
        parent = {pg.source: -1}
        queue = deque(parent)
        while queue:
            x = queue.popleft()
            for k in region_out[x]:
                if k in cut_edges:
                    continue
                y = G.edges[k][1]
                if y in parent:
                    continue
                parent[y] = k
                if y in targets:
                    path = []
                    while parent[y] != -1:
                        path.append(parent[y])
                        y = G.edges[parent[y]][0]
                    return path[::-1]
                queue.append(y)
        return None

    def bypass(cut_edges: set[int]) -> bool:
        return bypass_path(cut_edges) is not None

    all_edges = set(range(len(G.edges)))

    def flows(cut_edges: set[int]) -> bool:
        return max_flow(len(G.nodes), G.edges, {pg.source}, set(targets), all_edges - cut_edges) > 0

    def thin(cut_edges: set[int]) -> list[int]:
        cut = sorted({group_of[k] for k in cut_edges})
        for gi in sorted(cut, key=lambda g: (-len(groups[g]), g)):
            trial = cut_edges - set(groups[gi])
            if not bypass(trial):
                cut_edges = trial
        return sorted({group_of[k] for k in cut_edges})

    def all_but(corridor: list[int]) -> set[int]:
        """The edges of every wall the corridor does not pass."""
        keep = {group_of[k] for k in corridor if k in group_of}
        return {k for gi in range(len(groups)) if gi not in keep for k in groups[gi]}

    forbidden: set[int] = set()  # walls a corridor may not pass: they opened a bypass
    for _ in range(REPAIRS):
        corridor = _corridor(pg, {k for gi in forbidden for k in groups[gi]})
        if corridor is None:
            break
        cut_edges = all_but(corridor)
        path = bypass_path(cut_edges)
        if path is None:
            return thin(cut_edges)
        # a corridor that passes a wall twice (there and back) gives the system a shortcut
        # there: the next corridor avoids such walls, else the bypass's last one
        used = Counter(group_of[k] for k in corridor if k in group_of)
        twice = {gi for gi, n in used.items() if n > 1}
        on_path = [group_of[k] for k in reversed(path) if k in group_of]
        if not twice and not on_path:
            return None  # a bypass that no wall can block: there is no static answer
        forbidden |= twice or {on_path[0]}
    simple = _simple_corridor(pg)
    if simple is not None and not bypass(all_but(simple)):
        return thin(all_but(simple))
    # no corridor alone blocks every bypass: block the bypasses one by one instead, each by
    # the smallest wall on it that keeps a flow
    cut_edges: set[int] = set()
    while True:
        path = bypass_path(cut_edges)
        if path is None:
            return thin(cut_edges)
        options = sorted({group_of[k] for k in path if k in group_of}, key=lambda g: len(groups[g]))
        for gi in options:
            trial = cut_edges | set(groups[gi])
            if flows(trial):
                cut_edges = trial
                break
        else:
            return None


def _usable(pg: ProductGraphs, avoid: set[int] = frozenset()) -> list[bool]:
    """Per edge of G: it can carry flow (no self-loop, not into S or out of T), not avoided."""
    G = pg.G
    return [
        k not in pg.no_flow and k not in avoid and G.edges[k][0] != G.edges[k][1]
        for k in range(len(G.edges))
    ]


def _corridor(pg: ProductGraphs, avoid: set[int]) -> list[int] | None:
    """A shortest path S → i → T (edge ids of G carrying flow, none in ``avoid``) over the
    nodes i of I, or None."""
    G = pg.G
    usable = _usable(pg, avoid)
    to_i = _bfs_parents(G, [pg.source], usable, G.out, 1)
    from_t = _bfs_parents(G, sorted(pg.T), usable, G.inc, 0)
    via = [(to_i[i][0] + from_t[i][0], i) for i in pg.I if i in to_i and i in from_t]
    if not via:
        return None
    _, i = min(via)
    return _path(G, to_i, i, 0) + _path(G, from_t, i, 1)[::-1]


def _simple_corridor(pg: ProductGraphs, budget: int = SEARCH_BUDGET) -> list[int] | None:
    """A path S → I → T of G that passes no place twice (so its walls leave no shortcut), by
    depth-first search, most promising move first: the one whose node is closest to T through
    I (an exact distance in G, which ignores the places already passed). None when ``budget``
    expansions find none."""
    G = pg.G
    usable = _usable(pg)
    to_t = {x: d for x, (d, _) in _bfs_parents(G, sorted(pg.T), usable, G.inc, 0).items()}
    # distance to T through I: to a node of I, then on to T (Dijkstra from I, by backward edges)
    through = {i: to_t[i] for i in pg.I if i in to_t}
    heap = [(d, i) for i, d in through.items()]
    heapq.heapify(heap)
    while heap:
        d, y = heapq.heappop(heap)
        if d > through.get(y, d):
            continue
        for k in G.inc[y]:
            x = G.edges[k][0]
            if usable[k] and x not in pg.I and d + 1 < through.get(x, 1 << 30):
                through[x] = d + 1
                heapq.heappush(heap, (d + 1, x))
    if pg.source not in through:
        return None
    place = [s for s, _ in G.nodes]
    path: list[int] = []
    passed = {place[pg.source]}
    stack = [(pg.source, iter(_ranked(G, pg.source, usable, through)))]
    seen_i = [False]
    expansions = 0
    while stack:
        node, moves = stack[-1]
        k = next(moves, None)
        if k is None:
            stack.pop()
            if path:
                passed.discard(place[node])
                path.pop()
                seen_i.pop()
            continue
        expansions += 1
        if expansions > budget:
            return None
        y = G.edges[k][1]
        if place[y] in passed:
            continue
        reached_i = seen_i[-1] or y in pg.I
        if y in pg.T:
            if reached_i:
                return path + [k]
            continue
        table = to_t if reached_i else through
        if y not in table:
            continue
        path.append(k)
        passed.add(place[y])
        seen_i.append(reached_i)
        stack.append((y, iter(_ranked(G, y, usable, table))))
    return None


def _ranked(G, node: int, usable: list[bool], distance: dict[int, int]) -> list[int]:
    """The usable moves out of ``node``, the one whose head is nearest (``distance``) first."""
    far = 1 << 30
    moves = (k for k in G.out[node] if usable[k])
    return sorted(moves, key=lambda k: (distance.get(G.edges[k][1], far), k))


def _bfs_parents(
    G, starts: list[int], usable: list[bool], adjacency, end: int
) -> dict[int, tuple[int, int]]:
    """Breadth-first distances and parent edges from ``starts`` along ``adjacency`` (G.out:
    forwards, ``end`` 1; G.inc: backwards, ``end`` 0)."""
    parent = {s: (0, -1) for s in starts}
    queue = deque(starts)
    while queue:
        x = queue.popleft()
        for k in adjacency[x]:
            y = G.edges[k][end]
            if usable[k] and y not in parent:
                parent[y] = (parent[x][0] + 1, k)
                queue.append(y)
    return parent


def _path(G, parent: dict[int, tuple[int, int]], node: int, back: int) -> list[int]:
    """The parent edges from ``node`` back to a start, ordered from the start (``back`` 0: the
    edges were followed forwards, so each leads back to its tail)."""
    out = []
    while parent[node][1] != -1:
        k = parent[node][1]
        out.append(k)
        node = G.edges[k][back]
    return out[::-1]
