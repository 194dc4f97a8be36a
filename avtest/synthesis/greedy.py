"""A primal heuristic for MILP-STATIC: greedy walls, checked by graph search.

Where the system can undo its moves (Lemma 4.3), a cut vector is an answer of MILP-STATIC
(4.14) exactly when it blocks every bypass path S → T of G_by (the bypass region) and leaves
the max flow S → T at least 1. One such answer is built without a solver:

1. a corridor — a shortest path of G from S to a node of I and on to T; every cut group
   ((c9), (c14): one wall) that holds none of its edges is cut, so the corridor stays open;
2. if a bypass survives (through moves the harness cannot restrict), the next corridor is
   tried, through another node of I;
3. the walls are then taken down one at a time, the largest first (each saves the most cut
   edges), keeping down every wall whose removal opens no bypass. Removing walls never lowers
   the flow, so the result is an answer whose every wall is needed.

The answer is a warm start for the MILP and its fallback under a time limit; it is no optimum.
"""

from __future__ import annotations

import heapq
from collections import deque
from collections.abc import Sequence

from avtest.synthesis.product import ProductGraphs, max_flow

CORRIDORS = 8  # corridors tried, through the nearest nodes of I
SEARCH_BUDGET = 200_000  # expansions of the search for a corridor that passes no place twice
REPAIRS = 200  # corridors that left a bypass open, each making the next avoid its walls


def greedy_static_cuts(
    pg: ProductGraphs, groups: Sequence[Sequence[int]], region: frozenset[int]
) -> list[int] | None:
    """Indices of the cut groups of a greedy MILP-STATIC answer (module docstring), or None
    when no corridor of the first few leaves every bypass blocked."""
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

    forbidden: set[int] = set()  # walls a corridor may not pass: they opened a bypass
    for _ in range(REPAIRS):
        found = False
        for corridor in _corridors(pg, {k for gi in forbidden for k in groups[gi]}):
            found = True
            keep = {group_of[k] for k in corridor if k in group_of}
            cut_edges = {k for gi in range(len(groups)) if gi not in keep for k in groups[gi]}
            path = bypass_path(cut_edges)
            if path is None:
                return thin(cut_edges)
            # a corridor that passes a wall twice (there and back) gives the system a shortcut
            # there: the next corridor avoids such walls, else the bypass's last one
            used = [group_of[k] for k in corridor if k in group_of]
            twice = {gi for gi in used if used.count(gi) > 1}
            forbidden |= twice or {next(group_of[k] for k in reversed(path) if k in group_of)}
            break
        if not found:
            break
    simple = _simple_corridor(pg)
    if simple is not None:
        keep = {group_of[k] for k in simple if k in group_of}
        cut_edges = {k for gi in range(len(groups)) if gi not in keep for k in groups[gi]}
        if not bypass(cut_edges):
            return thin(cut_edges)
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


def _corridors(pg: ProductGraphs, avoid: set[int]):
    """Shortest paths S → i → T (edge ids of G carrying flow, none in ``avoid``), through the
    nodes i of I on the shortest such paths first."""
    G = pg.G
    usable = [
        k not in pg.no_flow and k not in avoid and G.edges[k][0] != G.edges[k][1]
        for k in range(len(G.edges))
    ]
    to_i = _bfs_parents(G, [pg.source], usable, G.out, 1)
    from_t = _bfs_parents(G, sorted(pg.T), usable, G.inc, 0)
    via = sorted((to_i[i][0] + from_t[i][0], i) for i in pg.I if i in to_i and i in from_t)
    for _, i in via[:CORRIDORS]:
        yield _path(G, to_i, i, 0) + _path(G, from_t, i, 1)[::-1]


def _simple_corridor(pg: ProductGraphs, budget: int = SEARCH_BUDGET) -> list[int] | None:
    """A path S → I → T of G that passes no place twice (so its walls leave no shortcut), by
    depth-first search, most promising move first: the one whose node is closest to T through
    I (an exact distance in G, which ignores the places already passed). None when ``budget``
    expansions find none."""
    G = pg.G
    usable = [k not in pg.no_flow and G.edges[k][0] != G.edges[k][1] for k in range(len(G.edges))]
    after_i = _bfs_parents(G, sorted(pg.T), usable, G.inc, 0)  # distance to T
    # distance to T through I: to a node of I, then on to T (Dijkstra from I, by backward edges)
    through = {i: after_i[i][0] for i in pg.I if i in after_i}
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
        table = after_i if reached_i else through
        if y not in table:
            continue
        path.append(k)
        passed.add(place[y])
        seen_i.append(reached_i)
        stack.append((y, iter(_ranked(G, y, usable, table))))
    return None


def _ranked(G, node: int, usable: list[bool], table: dict) -> list[int]:
    def cost(k: int) -> int:
        v = table.get(G.edges[k][1])
        return (v[0] if isinstance(v, tuple) else v) if v is not None else 1 << 30

    return sorted((k for k in G.out[node] if usable[k]), key=lambda k: (cost(k), k))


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
