"""The single-entry labels problem on a grid, exactly: a cheapest simple cycle of the planar dual.

Where every run meets the test objective at one node P of G (:mod:`single_entry
<avtest.synthesis.single_entry>`) and the states before it are cells of a grid with moves to
the four neighbours, an answer is a region R of cells (label 0: where a run reaches before p)
holding S, neither p nor a goal; its cuts are the moves out of R but into p, and its flow
(Lemma 4.7) runs from S into p through the neighbours of p in R (the set A) and on from p
through the others (B). Filling a hole of R, or dropping a part of R that S does not reach,
never costs cuts and keeps every constraint, so some optimal R and the rest of the grid are
both connected: the border of R is one simple cycle of the grid's dual (a vertex per inner
corner, one for the outside), passing p's sides to A (a wall there is never needed: the move
into p is the test's way on).

Each side of the dual costs what walling it would (the fewest cut edges of either direction of
the move; nothing beside a cell no run may enter, and around p). A cell path crosses the cycle
an odd number of times exactly when its ends lie on different sides: so S is apart from each
goal and from p, and a neighbour of p is in A exactly when the cycle takes the side between
them. The cheapest such simple cycle (a MILP: a path through the graph of corner × parities
from a corner of p back to it, each corner once; every cycle that passes a side of p passes
p's top-left or bottom-right corner) with |A| ≥ F, |B| ≥ 1 (from p the system must still reach
its goal, (c6)–(c8); |B| ≥ F for static walls, whose flow after p stays outside R) and at
least F of S's moves inside bounds the cuts of every answer at flow F from below. The region it
cuts out around S (the cells a run reaches without crossing it) costs at most that; where it
carries the flow level and the certificate holds (:mod:`avtest.synthesis.certificate`), it is
optimal. Where it does not (a narrow neck, a pocket that cuts p off the goal) the next cheapest
cycle is asked for (the bound stays: the failed region is no answer), MAX_CYCLES times, and
then the level is left to the labels MILPs. The same optimum as the MILP on 144 small instances
(tests/synthesis).

Measured (bench flow, 20×20, instance 0, one core): ``F p1`` with reactive cuts, the labels
MILP had 3/41 with a bound of 10 after 60 s, the cycle proves 3/21 in 3 s; every single-entry
family in both modes but one proven in 2–5 s (the reaction's, reactive: 33 s).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

from avtest.errors import SpecError
from avtest.synthesis.certificate import certify
from avtest.synthesis.milp import new_var, run_solver
from avtest.synthesis.product import ProductGraphs, max_flow
from avtest.synthesis.single_entry import SingleEntry
from avtest.synthesis.transition_system import parse_cell
from avtest.synthesis.visit_labels import LabelAnswer

MAX_GOAL_CELLS = 3  # goal cells beside the region, one parity each

Cell = tuple[int, int]


@dataclass(frozen=True)
class PlanarRegion:
    """The grid the region lives on: the label-0 candidates by cell (the nodes before I but
    the goals), the goals' cells, p's cell, the cut cost of each side between two cells
    (``side_cost[(a, b)]``: a in R, b not; absent: nothing to cut; None: a move no cut group
    holds), and the edges of G between candidates (for the region a walk cuts out)."""

    node_at: dict[Cell, int]
    goal_cells: tuple[Cell, ...]
    entry_cell: Cell
    side_cost: dict[tuple[Cell, Cell], int | None]
    group_sides: dict[tuple[Cell, Cell], tuple[int, ...]]
    rows: range
    cols: range
    entry_moves: frozenset[Cell]  # the cells the system moves to from p
    # cells every way of the system from p to its goal passes after its last visit of p
    # (a reaction's place): never in R (module docstring)
    required: tuple[Cell, ...] = ()


def planar_structure(
    pg: ProductGraphs, entry: SingleEntry, groups: Sequence[Sequence[int]]
) -> PlanarRegion | None:
    """The grid of the module docstring, read off G, or None where it does not apply (a state
    that is not a grid cell, a move that is not to a neighbour cell, more goal cells than
    MAX_GOAL_CELLS)."""
    G, T = pg.G, pg.T
    cell_of: dict[int, Cell] = {}
    ts = pg.ts
    p_state = G.nodes[entry.entry][0]
    try:
        for u in [*entry.before, entry.entry]:
            cell_of[u] = parse_cell(ts.position(G.nodes[u][0]))
        entry_moves = frozenset(
            parse_cell(ts.position(t)) for t in ts.successors(p_state) if t != p_state
        )
    except SpecError:
        return None
    if len(set(cell_of.values())) != len(cell_of):
        return None
    node_at = {cell_of[u]: u for u in entry.before if u not in T}
    goal_cells = tuple(sorted({cell_of[u] for u in entry.before if u in T}))
    if not goal_cells or len(goal_cells) > MAX_GOAL_CELLS:
        return None
    group_of = {k: gi for gi, g in enumerate(groups) for k in g}
    side_cost: dict[tuple[Cell, Cell], int | None] = {}
    group_sides: dict[tuple[Cell, Cell], set[int]] = {}
    for k, (u, v) in enumerate(G.edges):
        if u == v or u in T or u not in entry.before or v == entry.entry:
            continue
        if v not in entry.before:
            continue  # into I elsewhere (single entry: none) or off the part a run passes
        a, b = cell_of[u], cell_of[v]
        if abs(a[0] - b[0]) + abs(a[1] - b[1]) != 1:
            return None  # not a planar grid move
        gi = group_of.get(k)
        key = (a, b)
        if gi is None:
            side_cost[key] = None
            continue
        chosen = group_sides.setdefault(key, set())
        if gi not in chosen:
            chosen.add(gi)
            cost = side_cost.get(key, 0)
            side_cost[key] = None if cost is None else cost + len(groups[gi])
    cells = list(cell_of.values())
    rows = range(min(r for r, _ in cells), max(r for r, _ in cells) + 1)
    cols = range(min(c for _, c in cells), max(c for _, c in cells) + 1)
    required = _required_outside(pg, cell_of[entry.entry], set(node_at) - set(goal_cells))
    if required is None:
        return None
    return PlanarRegion(
        node_at,
        goal_cells,
        cell_of[entry.entry],
        side_cost,
        {key: tuple(sorted(g)) for key, g in group_sides.items()},
        rows,
        cols,
        entry_moves - {cell_of[entry.entry]},
        tuple(required[: MAX_GOAL_CELLS + 1 - len(goal_cells)]),
    )


def _required_outside(pg: ProductGraphs, p: Cell, candidates: set[Cell]) -> list[Cell] | None:
    """The candidate cells on every path of G_sys from a node at p to T_sys that does not
    come back to p. Under the cuts of R, the system's way to its goal (c6)–(c8) leaves R only
    through p, so after its last visit of p it stays outside R: such a cell is never in R.
    None where a state of G_sys is not a grid cell."""
    Gs, ts = pg.G_sys, pg.ts
    try:
        cells = [parse_cell(ts.position(s)) for s, _ in Gs.nodes]
    except SpecError:
        return None
    starts = [i for i, c in enumerate(cells) if c == p]
    goals = set(pg.T_sys)

    def path_without(banned: Cell | None) -> list[int] | None:
        parent = {i: i for i in starts}
        stack = list(starts)
        while stack:
            u = stack.pop()
            if u in goals:
                way = [u]
                while parent[way[-1]] != way[-1]:
                    way.append(parent[way[-1]])
                return way
            for k in Gs.out[u]:
                v = Gs.edges[k][1]
                if v not in parent and cells[v] != p and cells[v] != banned:
                    parent[v] = u
                    stack.append(v)
        return None

    way = path_without(None)
    if way is None:
        return []  # no way at all: the certificate refuses every region
    on_it = sorted({cells[u] for u in way} & candidates)
    return [c for c in on_it if path_without(c) is None]


def solve_planar_region(
    pg: ProductGraphs,
    entry: SingleEntry,
    grid: PlanarRegion,
    mode: str,
    groups: Sequence[Sequence[int]],
    upper: int,
    solver: str = "auto",
    time_limit: float | None = None,
) -> LabelAnswer | None:
    """The best region the cycles give (module docstring), level by level from ``upper``:
    proven optimal in both terms of (4.9) where every level above was empty and its cuts
    meet the cycles' bound; None when no cycle gave a region that carries its level in time."""
    t0 = time.perf_counter()
    src_cell = next(c for c, u in grid.node_at.items() if u == pg.source)
    p = grid.entry_cell
    around = [(p[0] + dr, p[1] + dc) for dr, dc in ((-1, 0), (0, 1), (1, 0), (0, -1))]
    # p's neighbours a run passes before p: candidates for A, goals (always outside R)
    neighbours = [x for x in around if x in grid.node_at or x in grid.goal_cells]
    # a move from p to a cell no run passes before it still leads on (the system's way to its
    # goal, the flow after p): counted outside R, with no side to decide
    elsewhere = len(grid.entry_moves - set(neighbours))
    dual = _Dual(grid, src_cell, neighbours)
    if dual.unplanar:
        return None
    after_outside = mode == "static" and entry.after_on_labels
    upper = min(upper, _flow_through_entry(pg, entry))
    proven_empty = True
    solves: list[dict] = []
    for level in range(upper, 0, -1):
        most_inside = len(neighbours) + elsewhere - (level if after_outside else 1)
        if level > most_inside:
            continue  # no choice of p's neighbours carries this level: empty
        excluded: list[list[int]] = []
        bound: int | None = None
        empty = False  # proven: no cycle at all at this level
        for _ in range(MAX_CYCLES):
            left = None if time_limit is None else time_limit - (time.perf_counter() - t0)
            if left is not None and left <= 0.05:
                return None
            t = time.perf_counter()
            status, cost, sides = dual.cheapest_cycle(level, most_inside, excluded, solver, left)
            solves.append(
                {
                    "flow": level,
                    "order": "planar cycle",
                    "status": status,
                    "seconds": time.perf_counter() - t,
                    "model": dual.size,
                }
            )
            if status == "infeasible":
                empty = bound is None
                break
            if status != "optimal":
                return None
            if bound is None:
                bound = cost  # every answer at this level costs at least this
            chosen = _region_groups(grid, src_cell, sides)
            if chosen is not None:
                cut_edges = sorted({k for gi in chosen for k in groups[gi]})
                cert = certify(pg, cut_edges, level, mode=mode)
                flow = cert.max_flow
                if flow > level:  # (more than asked for: certified at its own flow)
                    cert = certify(pg, cut_edges, flow, mode=mode)
                if flow >= level and cert.holds:
                    edges = sum(len(groups[gi]) for gi in chosen)
                    flow_proven = proven_empty and flow == level
                    return LabelAnswer(
                        groups=sorted(chosen),
                        flow=flow,
                        proven=flow_proven and edges <= bound,
                        flow_proven=flow_proven,
                        cuts_at_least=min(bound, edges) if flow == level else 0,
                        seconds=time.perf_counter() - t0,
                        solves=solves,
                    )
            excluded.append(dual.used(sides))  # its region fails: the next cheapest cycle
        if not empty:
            proven_empty = False  # cycles, but none whose region carried the level
    return None


MAX_CYCLES = 8  # cycles whose region fails, tried per level before the level is left open


def _flow_through_entry(pg: ProductGraphs, entry: SingleEntry) -> int:
    """The most flow any cuts leave (Lemma 4.7): every flow path passes P, so at most the max
    flow S → P over the moves before it and the max flow P → T after it, both uncut."""
    G = pg.G
    before = entry.before
    into = {
        k
        for k, (u, v) in enumerate(G.edges)
        if u in before and u not in pg.T and (v in before or v == entry.entry)
    }
    first = max_flow(len(G.nodes), G.edges, {pg.source}, {entry.entry}, into)
    on = {k for k, (u, v) in enumerate(G.edges) if u in entry.after and v in entry.after}
    second = max_flow(len(G.nodes), G.edges, {entry.entry}, set(pg.T) & entry.after, on)
    return min(first, second)


def _side_weight(grid: PlanarRegion, a: Cell, b: Cell) -> int | None:
    """What walling the side between cells a and b costs at least, whichever of them is in R
    (None: neither way can be cut; 0: nothing to cut)."""
    if grid.entry_cell in (a, b):
        return 0
    costs = []
    for x, y in ((a, b), (b, a)):
        if x not in grid.node_at:
            continue  # x is never in R
        costs.append(grid.side_cost.get((x, y), 0))
    if not costs:
        return 0
    known = [c for c in costs if c is not None]
    return min(known) if known else None


@dataclass
class _RootedModel:
    """One rooted cycle model: the problem, its arc variables and arcs, each side's use, and
    how many excluded cycles it holds."""

    prob: object
    x: list
    arcs: list[tuple]
    y: dict[int, object]
    excluded: int = 0


class _Dual:
    """The grid's dual: a vertex per inner corner and one for the outside (every corner on the
    grid's border), an edge per side between two cells of the grid, weighted by
    :func:`_side_weight`; a simple cycle in it is the border of a region whose two sides are
    both connected. The parities of the module docstring are primal paths: S → each goal and
    S → p, each crossing the sides it steps over."""

    def __init__(self, grid: PlanarRegion, src: Cell, neighbours: list[Cell]):
        r0, c0 = grid.rows.start, grid.cols.start
        r1, c1 = grid.rows.stop, grid.cols.stop  # one past the last cell: the last corner
        self.unplanar = len(grid.rows) < 2 or len(grid.cols) < 2

        def vertex(i: int, j: int) -> tuple[int, int] | str:
            return "out" if i in (r0, r1) or j in (c0, c1) else (i, j)

        self.sides: list[tuple[Cell, Cell]] = []  # (a, b), a before b
        self.ends: list[tuple[object, object]] = []
        self.weight: list[int] = []
        for i in range(r0, r1 + 1):
            for j in range(c0, c1 + 1):
                if r0 < i < r1 and j < c1:  # horizontal: cells (i - 1, j) above, (i, j) below
                    self._side(grid, (i - 1, j), (i, j), vertex(i, j), vertex(i, j + 1))
                if r0 <= i < r1 and c0 < j < c1:  # vertical: cells (i, j - 1), (i, j)
                    self._side(grid, (i, j - 1), (i, j), vertex(i, j), vertex(i + 1, j))
        self.index = {side: e for e, side in enumerate(self.sides)}
        self.paths = [self._crossings(src, g) for g in (*grid.goal_cells, *grid.required)]
        self.paths.append(self._crossings(src, grid.entry_cell))
        p = grid.entry_cell
        self.p_sides = {x: self.index.get((min(p, x), max(p, x))) for x in neighbours}
        self.goal_neighbours = {x for x in neighbours if x in grid.goal_cells}
        self.corners = [vertex(p[0], p[1]), vertex(p[0] + 1, p[1] + 1)]  # top-left, bottom-right
        # S's moves to cells that may be in R: a flow of F leaves S over F of them
        r, c = src
        moves = [
            (min(src, x), max(src, x))
            for x in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1))
            if x in grid.node_at and (src, x) in grid.side_cost
        ]
        self.source_sides = [self.index[m] for m in moves if m in self.index]
        # (a side no region borders on is never walled; a move into p is always open)
        self.source_moves = len(moves) + (abs(r - p[0]) + abs(c - p[1]) == 1)
        self.size = {"binary": 0, "continuous": 0, "constraints": 0}  # the last model's
        # the parities each side flips, and the models made so far (by root and level: a
        # cycle whose region fails is excluded from the same model, with what it learned)
        self.flips = [0] * len(self.sides)
        for bit, path in enumerate(self.paths):
            for e in path:
                self.flips[e] ^= 1 << bit
        self.models: dict[tuple, _RootedModel] = {}

    def _side(self, grid: PlanarRegion, a: Cell, b: Cell, u, v) -> None:
        w = _side_weight(grid, a, b)
        if w is None:
            return  # never on the border of a region
        if u == v:
            self.unplanar = True  # a side from the outside to the outside (a one-cell strip)
            return
        self.sides.append((a, b))
        self.ends.append((u, v))
        self.weight.append(w)

    def _crossings(self, a: Cell, b: Cell) -> list[int]:
        """The sides a primal path from a to b steps over (along the row, then the column);
        a side no region can have on its border is never used, so it is left out."""
        out = []
        r, c = a
        while c != b[1]:
            step = 1 if b[1] > c else -1
            side = ((r, min(c, c + step)), (r, max(c, c + step)))
            out.append(side)
            c += step
        while r != b[0]:
            step = 1 if b[0] > r else -1
            side = ((min(r, r + step), c), (max(r, r + step), c))
            out.append(side)
            r += step
        return [self.index[s] for s in out if s in self.index]

    def used(self, sides: list[tuple[Cell, Cell]]) -> list[int]:
        return [self.index[s] for s in sides]

    def cheapest_cycle(
        self, level: int, most_inside: int, excluded: list[list[int]], solver: str, left
    ) -> tuple[str, int, list[tuple[Cell, Cell]]]:
        """The cheapest simple cycle through at least ``level`` and at most ``most_inside``
        sides of p (A), with the parities, other than the ``excluded`` edge sets: (status,
        its cost, its sides). Every such cycle passes p's top-left or bottom-right corner:
        one model each, the second without the first corner."""
        best: tuple[str, int, list[tuple[Cell, Cell]]] = ("infeasible", 0, [])
        roots = list(dict.fromkeys(self.corners))
        for n, root in enumerate(roots):
            answer = self._rooted(root, roots[:n], level, most_inside, excluded, solver, left)
            if answer[0] not in ("optimal", "infeasible"):
                return answer
            if answer[0] == "optimal" and (best[0] != "optimal" or answer[1] < best[1]):
                best = answer
        return best

    def _rooted(self, root, banned, level, most_inside, excluded, solver, left):
        """A path in the graph of (vertex, parities) from (root, none) to (root, all), through
        each vertex once at most (the cycle is simple): the parities of each primal path are
        flipped by the sides it steps over, so the cycle crosses each an odd number of times."""
        import pulp

        key = (root, tuple(banned), level, most_inside)
        model = self.models.get(key)
        if model is None:
            model = self.models[key] = self._model(root, banned, level, most_inside)
        prob, x, arcs, y = model.prob, model.x, model.arcs, model.y
        for used in excluded[model.excluded :]:
            prob += pulp.lpSum(y[e] for e in used if e in y) <= len(used) - 1
        model.excluded = len(excluded)
        full = (1 << len(self.paths)) - 1
        self.size = {"binary": len(x), "continuous": 0, "constraints": prob.numConstraints()}
        started = time.perf_counter()
        while True:
            budget = None if left is None else left - (time.perf_counter() - started)
            if budget is not None and budget <= 0.05:
                return "none", 0, []
            _, (status, _, _, _) = run_solver(prob, solver, budget, 0.5, None)
            if status != "optimal":
                return status, 0, []
            chosen = [n for n, var in enumerate(x) if var.value() > 0.5]
            path = [chosen[i] for i in self._path([arcs[n] for n in chosen], root, full)]
            on_path = set(path)
            apart = [n for n in chosen if n not in on_path]
            if not apart:
                cost = int(round(pulp.value(prob.objective) or 0))
                return "optimal", cost, [self.sides[arcs[n][0]] for n in path]
            # cycles apart from the path (they may take sides of p): an arc among their
            # vertices is used only where the path, which starts outside them, comes in
            inner = {arcs[n][1] for n in apart}
            entering = [var for var, arc in zip(x, arcs) if arc[1] not in inner and arc[3] in inner]
            for n in apart:
                prob += pulp.lpSum(entering) >= x[n]

    def _model(self, root, banned, level: int, most_inside: int) -> _RootedModel:
        """The model of :meth:`_rooted` before any cycle is excluded."""
        import pulp

        full = (1 << len(self.paths)) - 1
        prob = pulp.LpProblem("planar_cycle", pulp.LpMinimize)
        arcs: list[tuple[int, object, int, object, int]] = []  # (edge, from, layer, to, layer)
        for e, (u, v) in enumerate(self.ends):
            if u in banned or v in banned:
                continue
            for a, b in ((u, v), (v, u)):
                for layer in range(full + 1):
                    nxt = layer ^ self.flips[e]
                    if b == root and nxt != full or a == root and layer == full:
                        continue  # the root: left at no parity, entered at all of them
                    arcs.append((e, a, layer, b, nxt))
        x = [new_var(prob, f"x{n}", 0, 1, "Binary") for n in range(len(arcs))]
        out: dict[tuple, list] = {}
        into: dict[tuple, list] = {}
        by_vertex: dict[object, list] = {}
        by_edge: dict[int, list] = {}
        for var, (e, a, la, b, lb) in zip(x, arcs):
            out.setdefault((a, la), []).append(var)
            into.setdefault((b, lb), []).append(var)
            by_vertex.setdefault(b, []).append(var)
            by_edge.setdefault(e, []).append(var)
        for key in sorted(set(out) | set(into), key=repr):  # (a fixed order: the same model)
            supply = (1 if key == (root, 0) else 0) - (1 if key == (root, full) else 0)
            prob += pulp.lpSum(out.get(key, [])) - pulp.lpSum(into.get(key, [])) == supply
        for ins in by_vertex.values():
            prob += pulp.lpSum(ins) <= 1  # once through each vertex (the root: at the end)
        y = {e: pulp.lpSum(vs) for e, vs in by_edge.items()}
        sides = [y[e] for e in self.p_sides.values() if e is not None and e in y]
        for xcell in self.goal_neighbours:
            e = self.p_sides[xcell]
            if e is not None and e in y:
                prob += y[e] == 0
        prob += pulp.lpSum(sides) >= level
        prob += pulp.lpSum(sides) <= most_inside
        leaving = [y[e] for e in self.source_sides if e in y]
        prob += pulp.lpSum(leaving) <= self.source_moves - level
        prob += pulp.lpSum(w * y[e] for e, w in enumerate(self.weight) if w and e in y)
        return _RootedModel(prob, x, arcs, y)

    def _path(self, arcs: list[tuple], root, full: int) -> list[int]:
        """The positions in ``arcs`` of the path from (root, none) to (root, all) (a solution
        may hold cycles apart from it)."""
        step = {(a, la): n for n, (_, a, la, _, _) in enumerate(arcs)}
        at, path = (root, 0), []
        while at != (root, full):
            n = step[at]
            path.append(n)
            at = (arcs[n][3], arcs[n][4])
        return path


def _region_groups(
    grid: PlanarRegion, src: Cell, sides: list[tuple[Cell, Cell]]
) -> list[int] | None:
    """The cut groups of the region a cycle cuts out: the candidates a run reaches from S
    without crossing one of its sides; None when a move out of it has no cut group."""
    odd = set(sides)
    region = {src}
    stack = [src]
    while stack:
        a = stack.pop()
        r, c = a
        for b in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            if b in region or b not in grid.node_at or (min(a, b), max(a, b)) in odd:
                continue
            if (a, b) not in grid.side_cost:
                continue  # no move from a to b
            region.add(b)
            stack.append(b)
    chosen: set[int] = set()
    for (a, b), cost in grid.side_cost.items():
        if a in region and b not in region:
            if cost is None:
                return None
            chosen.update(grid.group_sides.get((a, b), ()))
    return sorted(chosen)
