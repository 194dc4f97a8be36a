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

The same cycles serve a block of the test's progress (:mod:`avtest.synthesis.progress_blocks`,
reactive cuts) on a grid: its region R holds the block's entry, and the moves out of it are
walled but into its *exits* (the entries of the blocks it enters, the nodes of I), whose sides
cost nothing. Where the system leaves R last (through an exit x), its way on to the goal lies
in the part K of the rest of the grid that holds x and the goal; filling R's other holes keeps
every constraint (unless a walled cell, an unreached block's entry, lies in one: then no
cycle is excluded), so the border of K is again one simple cycle. Every other exit is in K,
with at least its flow's amount of sides on the cycle and not all of them, or inside it,
with none; one model per choice of the exits inside and corner of an exit outside.

Measured (bench flow, 20×20, instance 0, one core): ``F p1`` with reactive cuts, the labels
MILP had 3/41 with a bound of 10 after 60 s, the cycle proves 3/21 in 3 s; every single-entry
family in both modes but one proven in 2–5 s (the reaction's, reactive: 33 s).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from avtest.errors import SpecError
from avtest.synthesis.certificate import certify
from avtest.synthesis.milp import new_var, run_solver
from avtest.synthesis.product import ProductGraphs, max_flow
from avtest.synthesis.single_entry import SingleEntry
from avtest.synthesis.transition_system import parse_cell
from avtest.synthesis.visit_labels import LabelAnswer

MAX_GOAL_CELLS = 1  # goal cells (one parity: the goal the system reaches is outside R)
MAX_REQUIRED = 3  # cells the system passes after an exit, one parity each

Cell = tuple[int, int]
# cycles ruled out: every cycle that takes all sides of the first list and none of the second
Exclusion = tuple[Sequence[int], Sequence[int]]


@dataclass(frozen=True)
class PlanarRegion:
    """The grid a region lives on: the label-0 candidates by cell, the goals' cells, the
    exits (cells whose moves in are the test's way on and never walled: p, or a later
    block's entry), the cut cost of each side between two cells (``side_cost[(a, b)]``: a
    in R, b not; absent: nothing to cut; None: a move no cut group holds) with its cut
    groups, the rows and columns, the cells the system moves to from each exit, and per
    exit the cells every way of the system from it to its goal passes after its last visit
    (a reaction's place): never in R when the system leaves R last through that exit."""

    node_at: dict[Cell, int]
    goal_cells: tuple[Cell, ...]
    exits: tuple[Cell, ...]
    side_cost: dict[tuple[Cell, Cell], int | None]
    group_sides: dict[tuple[Cell, Cell], tuple[int, ...]]
    rows: range
    cols: range
    exit_moves: dict[Cell, frozenset[Cell]]
    required: dict[Cell, tuple[Cell, ...]]
    walled: tuple[Cell, ...] = ()  # cells never in R whose sides cost walls (not goals)
    exit_entries: dict[Cell, frozenset[Cell]] = field(default_factory=dict)  # moves into exits


def planar_structure(
    pg: ProductGraphs, entry: SingleEntry, groups: Sequence[Sequence[int]]
) -> PlanarRegion | None:
    """The grid of the module docstring, read off G, or None where it does not apply (a state
    that is not a grid cell, a move that is not to a neighbour cell, more than one goal
    cell)."""
    return planar_grid(pg, entry.before, (entry.entry,), (), groups)


def planar_grid(
    pg: ProductGraphs,
    part: Iterable[int],
    exits: Sequence[int],
    walled: Iterable[int],
    groups: Sequence[Sequence[int]],
    goals: Iterable[int] | None = None,
) -> PlanarRegion | None:
    """The grid of a part of G a run passes (``part``: one node per cell, its goals among
    them) whose moves into the ``exits`` (nodes of G) are the test's way on and whose moves
    into ``walled`` nodes are cut; None where it is not a grid with moves to the four
    neighbours, or has more than one goal cell (a goal no run reaches may lie in a hole of
    R, apart from the cycle's parity). ``goals``: the nodes of ``part`` the system must reach
    from R's exits (default: those of T; the cells the system passes after an exit are on
    its ways to them)."""
    G, ts = pg.G, pg.ts
    part = set(part)
    T = set(pg.T) if goals is None else set(goals)
    walled = set(walled)
    cell_of: dict[int, Cell] = {}
    try:
        for u in sorted(part | walled | set(exits)):
            cell_of[u] = parse_cell(ts.position(G.nodes[u][0]))
        exit_moves = {
            cell_of[x]: frozenset(
                parse_cell(ts.position(t))
                for t in ts.successors(G.nodes[x][0])
                if t != G.nodes[x][0]
            )
            for x in exits
        }
    except SpecError:
        return None
    if len(set(cell_of.values())) != len(cell_of):
        return None  # two nodes at one cell: not a region of cells
    node_at = {cell_of[u]: u for u in part if u not in T}
    goal_cells = tuple(sorted({cell_of[u] for u in part if u in T}))
    if len(goal_cells) != MAX_GOAL_CELLS:
        return None
    group_of = {k: gi for gi, g in enumerate(groups) for k in g}
    exit_set = set(exits)
    side_cost: dict[tuple[Cell, Cell], int | None] = {}
    group_sides: dict[tuple[Cell, Cell], set[int]] = {}
    entries: dict[Cell, set[Cell]] = {}
    for k, (u, v) in enumerate(G.edges):
        if u == v or u in T or u not in part:
            continue
        if v in exit_set:
            entries.setdefault(cell_of[v], set()).add(cell_of[u])
            continue
        if v not in part and v not in walled:
            continue  # into I elsewhere or off the part a run passes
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
    candidates = set(node_at) - set(goal_cells)
    required: dict[Cell, tuple[Cell, ...]] = {}
    for x in exits:
        found = _required_outside(pg, cell_of[x], candidates, None if goals is None else goal_cells)
        if found is None:
            return None
        required[cell_of[x]] = tuple(found[:MAX_REQUIRED])
    exit_cells = tuple(cell_of[x] for x in exits)
    return PlanarRegion(
        node_at,
        goal_cells,
        exit_cells,
        side_cost,
        {key: tuple(sorted(g)) for key, g in group_sides.items()},
        range(min(r for r, _ in cells), max(r for r, _ in cells) + 1),
        range(min(c for _, c in cells), max(c for _, c in cells) + 1),
        {x: moves - {x} for x, moves in exit_moves.items()},
        required,
        tuple(sorted(cell_of[w] for w in walled)),
        {x: frozenset(cs) for x, cs in entries.items()},
    )


def _required_outside(
    pg: ProductGraphs, p: Cell, candidates: set[Cell], to: Iterable[Cell] | None = None
) -> list[Cell] | None:
    """The candidate cells on every path of G_sys from a node at p to T_sys (or to a cell of
    ``to``) that does not come back to p. Under the cuts of R, the system's way to its goal
    (c6)–(c8) leaves R only through p, so after its last visit of p it stays outside R: such
    a cell is never in R. None where a state of G_sys is not a grid cell."""
    Gs, ts = pg.G_sys, pg.ts
    try:
        cells = [parse_cell(ts.position(s)) for s, _ in Gs.nodes]
    except SpecError:
        return None
    starts = [i for i, c in enumerate(cells) if c == p]
    ends = set(to or ())
    goals = set(pg.T_sys) if to is None else {i for i, c in enumerate(cells) if c in ends}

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
    (p,) = grid.exits
    dual = PlanarDual(grid, src_cell)
    if dual.unplanar:
        return None
    after_outside = mode == "static" and entry.after_on_labels
    upper = min(upper, _flow_through_entry(pg, entry))
    proven_empty = True
    solves: list[dict] = []
    for level in range(upper, 0, -1):
        if level > dual.most_inside(p, level, after_outside):
            continue  # no choice of p's neighbours carries this level: empty

        def check(region: frozenset[Cell], level=level):
            chosen = _region_groups(grid, region)
            if chosen is None:
                return None
            cut_edges = sorted({k for gi in chosen for k in groups[gi]})
            cert = certify(pg, cut_edges, level, mode=mode)
            flow = cert.max_flow
            if flow > level:  # (more than asked for: certified at its own flow)
                cert = certify(pg, cut_edges, flow, mode=mode)
            if flow < level or not cert.holds:
                return None
            return chosen, flow

        left = None if time_limit is None else time_limit - (time.perf_counter() - t0)
        outcome, bound, found = cheapest_region(
            dual, {p: level}, level, after_outside, check, solver, left, solves, level,
            neck=lambda region, level=level: region_neck(grid, src_cell, region, {p: level}),
        )  # fmt: skip
        if outcome == "none":
            return None
        if found is not None:
            chosen, flow = found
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
        if outcome != "infeasible":
            proven_empty = False  # cycles, but none whose region carried the level
    return None


MAX_CYCLES = 8  # cycles whose region fails, tried per level before the level is left open
# seconds for one rooted model once a cycle is known: one the solver cannot settle is left
# open with its bound, and the others still run (bench flow, 15×15, F p1 & F p2 instance 2:
# one of eight models took 130 s to prove no cycle cheaper than the others' 16, the seven
# others 1 s each); before a cycle is known a model runs to its end (20×20 F p2 with a
# reaction #0: boxed at 10 s and started again, its level took 46 s instead of 23)
MODEL_SECONDS = 10.0


def cheapest_region(
    dual: PlanarDual,
    amounts: dict[Cell, int],
    inflow: int,
    after_outside: bool,
    check,
    solver: str,
    time_limit: float | None,
    solves: list[dict],
    level: int,
    neck=None,
) -> tuple[str, int | None, object]:
    """The cheapest cycle's region that ``check`` accepts (it returns what it found, or None):
    ("infeasible", None, None) when no cycle meets the conditions (no answer: module
    docstring), ("found", bound, what check returned), ("open", bound, None) when MAX_CYCLES
    regions failed or the next cycle could not be asked for soundly, ("none", …) when the
    time ran out. ``bound``: the cut edges every answer costs at least (the cheapest cycle's
    cost once the failed ones are excluded, or less where a model was left open:
    :data:`MODEL_SECONDS`). ``neck``: where a region fails, the cells on p's side of a cut
    of R narrower than the flow (with p, whose side of the cycle every model fixes), or
    None; then every cycle that agrees with the failed one on the sides around them is
    excluded, not only it."""
    t0 = time.perf_counter()
    excluded: list[Exclusion] = []
    bound: int | None = None
    for _ in range(MAX_CYCLES):
        left = None if time_limit is None else time_limit - (time.perf_counter() - t0)
        if left is not None and left <= 0.05:
            return "none", bound, None
        t = time.perf_counter()
        status, cost, sides, least = dual.cheapest_cycle(
            amounts, inflow, after_outside, excluded, solver, left
        )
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
            return ("infeasible", None, None) if bound is None else ("open", bound, None)
        if status == "none":
            return "none", bound, None
        # every answer costs at least the cheapest cycle's cost: the cycles excluded so far
        # are none of an answer's
        bound = least if bound is None else max(bound, least)
        if not sides:
            return "open", bound, None  # models left open, none with a cycle
        region = dual.region(sides)
        found = check(region)
        if found is not None:
            return "found", bound, found
        if any(dual.inside(sides, w) for w in dual.grid.walled):
            # a walled cell inside the cycle: filling R's holes could cost walls around it,
            # so a region of this cycle other than the flood's may still be an answer
            return "open", bound, None
        bottleneck = None if neck is None else neck(region)
        if bottleneck is None:
            excluded.append((dual.used(sides), []))  # no region of it is an answer: the next
        else:
            # the flow cannot pass a neck of R around these cells (and p): every answer's
            # cycle differs from this one on a side that touches them
            around = {e for c in bottleneck for e in dual.cell_sides.get(c, ())}
            on = set(dual.used(sides))
            excluded.append((sorted(around & on), sorted(around - on)))
    return "open", bound, None


def region_neck(
    grid: PlanarRegion, src: Cell, region: frozenset[Cell], amounts: dict[Cell, int]
) -> frozenset[Cell] | None:
    """Where R cannot carry the flow (one unit per move from S, ``amounts`` into the exits):
    the cells on the exits' side of a narrowest cut of R closest to them, exits included;
    None where it can."""
    import networkx as nx

    graph = nx.DiGraph()
    for a, b in grid.side_cost:
        if a in region and b in region:
            graph.add_edge(a, b, capacity=1)
    need = 0
    for x, amount in amounts.items():
        if amount > 0:
            need += amount
            for a in grid.exit_entries.get(x, ()):
                if a in region:
                    graph.add_edge(a, x, capacity=1)
            graph.add_edge(x, "sink", capacity=amount)
    if need == 0 or src not in graph or "sink" not in graph:
        return None
    if nx.maximum_flow_value(graph, src, "sink") >= need:
        return None
    _, (near_sink, _) = nx.minimum_cut(graph.reverse(copy=True), "sink", src)
    return frozenset(c for c in near_sink if c != "sink")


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
    (None: neither way can be cut; 0: nothing to cut, or beside an exit)."""
    if a in grid.exits or b in grid.exits:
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
    """One rooted cycle model: the problem, its arc variables and arcs, each side's use, the
    cost of the cycle, the sides it takes of each exit outside and of S (their bounds are set
    per call: one model serves every flow), and the constraints excluding cycles."""

    prob: object
    x: list
    arcs: list[tuple]
    y: dict[int, object]
    cost: object
    passing: dict[Cell, object]  # per exit outside: its sides on the cycle
    leaving: object  # S's sides on the cycle
    # (sides taken, sides left) of the excluded cycles → their constraints
    excluded: dict[tuple[frozenset[int], frozenset[int]], str] = field(default_factory=dict)
    made: int = 0  # exclusions made (their names)
    # whether an arc leaves the root and one comes back (else the flow constraints would
    # hold nothing of the root, and an empty path would pass for the cycle)
    rooted: bool = True


def _around(cell: Cell) -> list[Cell]:
    r, c = cell
    return [(r - 1, c), (r, c + 1), (r + 1, c), (r, c - 1)]


class PlanarDual:
    """The grid's dual: a vertex per inner corner and one for the outside (every corner on the
    grid's border), an edge per side between two cells of the grid, weighted by
    :func:`_side_weight`; a simple cycle in it is the border of a region whose two sides are
    both connected. The parities of the module docstring are primal paths from S (to the
    goal, the cells the system passes after its last exit, each exit), each crossing the sides
    it steps over."""

    def __init__(self, grid: PlanarRegion, src: Cell):
        self.grid, self.src = grid, src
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
        # per exit: its neighbours a run passes (candidates for R, goals: always outside),
        # the side to each, and its moves elsewhere (they lead on, outside R, no side to decide)
        self.exit_sides: dict[Cell, dict[Cell, int | None]] = {}
        self.elsewhere: dict[Cell, int] = {}
        self.kept_open: set[int] = set()  # sides between an exit and the goal: never taken
        for x in grid.exits:
            near = [n for n in _around(x) if n in grid.node_at or n in grid.goal_cells]
            self.exit_sides[x] = {n: self.index.get((min(x, n), max(x, n))) for n in near}
            self.elsewhere[x] = len(grid.exit_moves[x] - set(near))
            for n in near:
                e = self.exit_sides[x][n]
                if n in grid.goal_cells and e is not None:
                    self.kept_open.add(e)
        self.box_neighbours = {  # an exit's neighbour cells on the grid
            x: sum(1 for r, c in _around(x) if r in grid.rows and c in grid.cols)
            for x in grid.exits
        }
        self.cell_sides: dict[Cell, list[int]] = {}  # the sides around each cell
        for e, (a, b) in enumerate(self.sides):
            for c in (a, b):
                self.cell_sides.setdefault(c, []).append(e)
        self.enclosure = {w: self._enclosure(w) for w in grid.walled}
        self.corners = {
            x: list(dict.fromkeys([vertex(x[0], x[1]), vertex(x[0] + 1, x[1] + 1)]))
            for x in grid.exits
        }  # top-left, bottom-right: every cycle that passes a side of x passes one of them
        # S's moves to cells that may be in R: a flow leaves S over them or into an exit
        moves = [
            (min(src, x), max(src, x))
            for x in _around(src)
            if x in grid.node_at and (src, x) in grid.side_cost
        ]
        self.source_sides = [self.index[m] for m in moves if m in self.index]
        # (a side no region borders on is never walled; a move into an exit is always open)
        into_exits = sum(1 for x in _around(src) if x in grid.exits)
        self.source_moves = len(moves) + into_exits
        self.size = {"binary": 0, "continuous": 0, "constraints": 0}  # the last model's
        # the models made so far (by root and flows: a cycle whose region fails is excluded
        # from the same model, with what it learned)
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

    def _enclosure(self, w: Cell) -> int:
        """The cheapest set of sides apart S from cell w (a minimum cut of the grid's cells,
        each side as heavy as its weight, a side no region borders on never cut): what the
        walls around a hole of R that holds w cost at least."""
        import networkx as nx

        graph = nx.Graph()
        rows, cols = self.grid.rows, self.grid.cols
        for r in rows:
            for c in cols:
                for n in ((r + 1, c), (r, c + 1)):
                    if n[0] in rows and n[1] in cols:
                        e = self.index.get(((r, c), n))
                        graph.add_edge(
                            (r, c), n, **({} if e is None else {"capacity": self.weight[e]})
                        )
        if self.src not in graph or w not in graph:
            return 0
        return int(nx.minimum_cut_value(graph, w, self.src))

    def most_inside(self, x: Cell, amount: int, after_outside: bool) -> int:
        """The most neighbours of exit x in R when the system leaves R last through x: one
        of its moves must lead on outside R (from x the system reaches its goal, (c6)–(c8)),
        ``amount`` of them for static walls whose flow after x stays outside R."""
        keep = max(amount, 1) if after_outside else 1
        return len(self.exit_sides[x]) + self.elsewhere[x] - keep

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

    def inside(self, sides: list[tuple[Cell, Cell]], cell: Cell) -> bool:
        """Whether ``cell`` is on S's side of the cycle (an even number of crossings)."""
        on = set(self.used(sides))
        return sum(1 for e in self._crossings(self.src, cell) if e in on) % 2 == 0

    def region(self, sides: list[tuple[Cell, Cell]]) -> frozenset[Cell]:
        """The candidates a run reaches from S without crossing the cycle's sides."""
        grid = self.grid
        odd = set(sides)
        region = {self.src}
        stack = [self.src]
        while stack:
            a = stack.pop()
            for b in _around(a):
                if b in region or b not in grid.node_at or (min(a, b), max(a, b)) in odd:
                    continue
                if (a, b) not in grid.side_cost:
                    continue  # no move from a to b
                region.add(b)
                stack.append(b)
        return frozenset(region)

    def cheapest_cycle(
        self,
        amounts: dict[Cell, int],
        inflow: int,
        after_outside: bool,
        excluded: list[Exclusion],
        solver: str,
        left: float | None,
    ) -> tuple[str, int, list[tuple[Cell, Cell]], int | None]:
        """The cheapest simple cycle with the parities, none that the ``excluded`` pairs rule
        out, that passes a side of an exit outside (the system's last way out of R is one), with
        each exit x outside R's hole-free hull through at least amounts[x] of its sides and
        not all of them (:meth:`most_inside` where it is the only one outside), or inside with
        none, and at most S's moves less ``inflow`` of S's sides: (status, its cost, its
        sides, the cost every such cycle has at least). One model per choice of the exits
        inside and corner of an exit outside (every cycle that passes a side of x passes its
        top-left or bottom-right corner), each without the corners before it."""
        best: tuple = ("infeasible", 0, [], None)
        started = time.perf_counter()
        exits = self.grid.exits
        cells = [*exits, *self.grid.walled]
        cases: list[tuple] = []
        choices = itertools.product((True, False), repeat=len(cells))
        # fewer exits outside first: smaller cycles, often the cheapest, a cap for the rest
        for sides_of in sorted(choices, key=lambda c: -sum(c)):
            inside = frozenset(x for x, ins in zip(cells, sides_of) if ins)
            outside = [x for x in exits if x not in inside]
            if not outside:
                continue  # the system could not leave R
            if any(not self._possible(x, amounts.get(x, 0), x in inside) for x in exits):
                continue
            most = None
            if len(outside) == 1:  # the last way out: its own bounds
                most = self.most_inside(outside[0], amounts.get(outside[0], 0), after_outside)
                if max(1, amounts.get(outside[0], 0)) > most:
                    continue
            corners = list(dict.fromkeys(c for x in outside for c in self.corners[x]))
            cases.extend(
                (inside, corner, tuple(corners[:n]), most) for n, corner in enumerate(corners)
            )
        # every model for MODEL_SECONDS, then those left open for the time that is left; a
        # model left open bounds its cycles (the cheaper ones: ``below``) from below
        unsolved: dict[tuple, int] = {}
        for limit in (MODEL_SECONDS, None):
            for case in cases:
                rest = None if left is None else left - (time.perf_counter() - started)
                if rest is not None and rest <= 0.05:
                    unsolved.setdefault(case, 0)
                    continue
                # (until a cycle is found a model runs to its end: its answer is needed)
                boxed = limit is not None and best[0] == "optimal"
                budget = min(limit, rest or limit) if boxed else rest
                # a walled cell inside costs at least its cheapest enclosure, apart from it
                extra = sum(self.enclosure.get(w, 0) for w in case[0])
                below = best[1] - extra if best[0] == "optimal" else None  # cheaper is news
                answer = self._rooted(case, amounts, inflow, excluded, solver, budget, below)
                if answer[0] in ("optimal", "none", "feasible"):
                    answer = (answer[0], answer[1] + extra, answer[2], answer[3] + extra)
                if answer[0] not in ("optimal", "infeasible"):
                    unsolved[case] = max(unsolved.get(case, 0), answer[3])
                    continue
                unsolved.pop(case, None)
                if answer[0] == "optimal" and (best[0] != "optimal" or answer[1] < best[1]):
                    best = answer
            cases = [case for case in cases if case in unsolved]
            if not cases:
                break
        least = min(unsolved.values(), default=math.inf)
        if best[0] == "optimal" and best[1] <= least or best[0] == "infeasible" and not unsolved:
            return best
        if (
            left is not None
            and time.perf_counter() - started >= left - 0.05
            and best[0] != "optimal"
        ):
            return "none", 0, [], None
        if best[0] == "optimal":
            return "open", best[1], best[2], min(least, best[1])
        return "open", 0, [], least

    def _possible(self, x: Cell, amount: int, inside: bool) -> bool:
        """Whether exit x can take ``amount`` of flow from R on that side of the cycle: inside,
        from its candidate neighbours; outside, from its sides on the cycle, leaving one
        neighbour in the part outside (it holds the goal, and more than x)."""
        if inside:
            return amount <= sum(1 for n in self.exit_sides[x] if n in self.grid.node_at)
        return amount <= self.box_neighbours[x] - 1

    def _rooted(self, case, amounts, inflow, excluded, solver, left, below):
        """A path in the graph of (vertex, parities) from (root, none) back to the root, at
        the parities of the cells outside, through each vertex once at most (the cycle is
        simple): the parities of each primal path are flipped by the sides it steps over, so
        the cycle crosses each path to a cell outside an odd number of times. ``case``: (the
        exits inside, the root corner, the corners banned, the most sides of the one exit
        outside). ``below``: only a cycle cheaper than that is asked for (infeasible: none)."""
        import pulp

        model = self.models.get(case)
        if model is None:
            model = self.models[case] = self._model(case)
        prob, x, arcs, y = model.prob, model.x, model.arcs, model.y
        root = case[1]
        if not model.rooted:
            return "infeasible", 0, [], 0  # no arc leaves the root or comes back to it
        # this call's flows, cap and excluded cycles (the cuts of cycles apart from the
        # path, valid for every call, stay)
        for n, (cell, sides) in enumerate(model.passing.items()):
            prob.constraints[f"amount{n}"] = sides >= amounts.get(cell, 0)
        prob.constraints["inflow"] = model.leaving <= self.source_moves - inflow
        if below is None:
            prob.constraints.pop("cheaper", None)
        else:
            prob.constraints["cheaper"] = model.cost <= below - 1
        wanted = {(frozenset(on), frozenset(off)) for on, off in excluded}
        for pair in [u for u in model.excluded if u not in wanted]:
            del prob.constraints[model.excluded.pop(pair)]
        for on, off in sorted(
            wanted - set(model.excluded), key=lambda p: (sorted(p[0]), sorted(p[1]))
        ):
            model.made += 1
            name = model.excluded[(on, off)] = f"excluded{model.made}"
            # some side of ``on`` left, or of ``off`` taken
            prob.constraints[name] = (
                pulp.lpSum(y[e] for e in on if e in y) - pulp.lpSum(y[e] for e in off if e in y)
                <= len(on) - 1
            )
        self.size = {"binary": len(x), "continuous": 0, "constraints": prob.numConstraints()}
        started = time.perf_counter()
        bound = 0
        while True:
            budget = None if left is None else left - (time.perf_counter() - started)
            if budget is not None and budget <= 0.05:
                return "none", 0, [], bound
            _, (status, dual, _, _) = run_solver(prob, solver, budget, 0.5, None)
            if status not in ("optimal", "infeasible") and dual is not None:
                bound = max(bound, math.ceil(-dual - 1e-6))  # (the minimum's bound, flipped)
            if status != "optimal":
                return status, 0, [], bound
            path = separate(prob, x, arcs, root)
            if path is not None:
                cost = int(round(pulp.value(prob.objective) or 0))
                return "optimal", cost, [self.sides[arcs[n][0]] for n in path], cost

    def _model(self, case) -> _RootedModel:
        """The model of :meth:`_rooted` before any cycle is excluded. Parities: the goal, the
        cells the system passes after leaving through any exit outside, and every exit; the
        exits inside have none of their sides on the cycle."""
        import pulp

        inside, root, banned, most = case
        grid = self.grid
        outside = [x for x in grid.exits if x not in inside]
        passed = set.intersection(*(set(grid.required.get(x, ())) for x in outside))
        required = [c for c in grid.required.get(outside[0], ()) if c in passed]
        targets = [*grid.goal_cells, *required, *grid.exits, *grid.walled]
        flips = self.flips(targets)
        end = sum(1 << bit for bit, t in enumerate(targets) if t not in inside)
        closed = set(self.kept_open)  # sides never on the cycle
        for x in inside:  # (its neighbours are inside too)
            closed.update(self.cell_sides.get(x, ()))
        prob = pulp.LpProblem("planar_cycle", pulp.LpMinimize)
        x, arcs, y = add_cycle(prob, "x", self.ends, flips, len(targets), end, root, banned, closed)
        passing = {}
        for cell in outside:
            sides = pulp.lpSum(
                y[e] for e in self.exit_sides[cell].values() if e is not None and e in y
            )
            passing[cell] = sides
            prob += sides <= (self.box_neighbours[cell] - 1 if most is None else most)
        prob += pulp.lpSum(passing.values()) >= 1  # the system's last way out of R
        leaving = pulp.lpSum(y[e] for e in self.source_sides if e in y)
        cost = pulp.lpSum(w * y[e] for e, w in enumerate(self.weight) if w and e in y)
        prob += cost
        rooted = any(a == root and la == 0 for _, a, la, _, _ in arcs) and any(
            b == root and lb == end for _, _, _, b, lb in arcs
        )
        return _RootedModel(prob, x, arcs, y, cost, passing, leaving, rooted=rooted)

    def parities(self) -> int:
        """The most parities a model of this dual tracks: the goal, the cells passed after
        the exits (as many as any exit has), every exit and walled cell."""
        grid = self.grid
        most = max((len(r) for r in grid.required.values()), default=0)
        return len(grid.goal_cells) + most + len(grid.exits) + len(grid.walled)

    def flips(self, targets: Sequence[Cell]) -> list[int]:
        """Per side, the parities it flips: bit i for the primal path from S to targets[i]."""
        flips = [0] * len(self.sides)
        for bit, target in enumerate(targets):
            for e in self._crossings(self.src, target):
                flips[e] ^= 1 << bit
        return flips


def add_cycle(prob, name: str, ends, flips, bits: int, end: int, root, banned, closed):
    """A simple cycle of the dual through ``root`` as binaries of ``prob``: a path in the
    graph of (vertex, parities) from (root, none) to (root, ``end``), through each vertex once
    at most, avoiding the ``banned`` vertices and the ``closed`` sides (``ends``: each side's
    two vertices, ``flips``: the parities each flips). (its arc variables, the arcs (side,
    from, layer, to, layer), each side's use)."""
    import pulp

    arcs: list[tuple[int, object, int, object, int]] = []
    for e, (u, v) in enumerate(ends):
        if u in banned or v in banned or e in closed:
            continue
        for a, b in ((u, v), (v, u)):
            for layer in range(1 << bits):
                nxt = layer ^ flips[e]
                if b == root and nxt != end or a == root and layer != 0:
                    continue  # the root: left at no parity, entered at the end's
                arcs.append((e, a, layer, b, nxt))
    x = [new_var(prob, f"{name}{n}", 0, 1, "Binary") for n in range(len(arcs))]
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
        supply = (1 if key == (root, 0) else 0) - (1 if key == (root, end) else 0)
        prob += pulp.lpSum(out.get(key, [])) - pulp.lpSum(into.get(key, [])) == supply
    for ins in by_vertex.values():
        prob += pulp.lpSum(ins) <= 1  # once through each vertex (the root: at the end)
    return x, arcs, {e: pulp.lpSum(vs) for e, vs in by_edge.items()}


def separate(prob, x, arcs, root) -> list[int] | None:
    """The solved cycle's arcs (positions in ``arcs``) from the root back to it, or None where
    the solution also holds cycles apart from it: then each is cut off (an arc among their
    vertices is used only where the path, which starts outside them, comes in)."""
    import pulp

    chosen = [n for n, var in enumerate(x) if var.value() > 0.5]
    step = {(arcs[n][1], arcs[n][2]): n for n in chosen}
    at, path = (root, 0), []
    while True:
        n = step[at]
        path.append(n)
        at = (arcs[n][3], arcs[n][4])
        if at[0] == root:
            break
    on_path = set(path)
    apart = [n for n in chosen if n not in on_path]
    if not apart:
        return path
    inner = {arcs[n][1] for n in apart}
    entering = [var for var, arc in zip(x, arcs) if arc[1] not in inner and arc[3] in inner]
    for n in apart:
        prob += pulp.lpSum(entering) >= x[n]
    return None


def _region_groups(grid: PlanarRegion, region: frozenset[Cell]) -> list[int] | None:
    """The cut groups of a region: those of its moves out, but into an exit; None when a
    move out of it has no cut group."""
    chosen: set[int] = set()
    for (a, b), cost in grid.side_cost.items():
        if a in region and b not in region:
            if cost is None:
                return None
            chosen.update(grid.group_sides.get((a, b), ()))
    return sorted(chosen)
