"""MILP-REACTIVE by blocks of the test's progress: one small labels model per block.

A reactive cut is one decision per move in one history (4.13). The nodes of G that a run
passes before I fall into *blocks* by the state of the test's automaton (its progress: for
``F p1 & F p2``, nothing met, p1 met, p2 met). Where every block but the start's is entered at
one node (the place whose visit makes that progress), two blocks meet only there:

* the labels of one block (:mod:`avtest.synthesis.reactive_labels`: 0 where a run reaches a
  node) bind another only through its entry: reached (label 0, then the entered block must
  keep its runs from T by its own cuts) or not (label 1: every open edge into it from a
  reached node is cut);
* a flow (Lemma 4.7) crosses from block to block only at the entries, and into I at its
  entry nodes, in whole amounts (unit capacities: some max flow is integral);
* (c6)–(c8) are per history, and a history lies in one block.

So given which entries are reached and the amount of flow over each boundary, the fewest cuts
are the sum of each block's fewest cuts for them: small labels models, each solved to
optimality on its own, where the joint model's branch and bound must close all their gaps
at once. The choices are enumerated: a block reached or not, and the flow's amounts along the
blocks' order (a DAG: the test's progress never goes back), within Gale's conditions after I
(:func:`avtest.synthesis.reactive_labels.gale_capacities`). Every answer of MILP-REACTIVE is one
such choice with an answer of each block's model, and conversely; the best over all choices
at the highest flow level with any is the optimum (10×10 ``F p1 & F p2``: the joint labels
model left 3/27 cut edges with a bound of 14 after 60 s).

A block on a grid (one node per cell, moves to the four neighbours) is first asked of the
cheapest cycles of the planar dual (:class:`BlockCycles`, :mod:`avtest.synthesis.planar_region`):
a cycle's cost bounds the block's cut edges for a choice from below, and its region, checked
by the block's labels model with the labels fixed, is the block's optimum where it costs no
more. Its labels model runs only where the cycles leave a choice open (15×15 ``F p1 & F p2``,
instance 0: 4/31 proven in 48 s; the labels of all of G had 4/58 after 60 s).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass

from avtest.synthesis.milp import add_unit_flow, new_var
from avtest.synthesis.planar_region import PlanarDual, cheapest_region, planar_grid
from avtest.synthesis.product import ProductGraphs
from avtest.synthesis.reactive_labels import gale_capacities, keeps_a_way, nodes_before_i
from avtest.synthesis.transition_system import parse_cell
from avtest.synthesis.visit_labels import CutVariables, LabelAnswer, fewest_cuts

MAX_BLOCKS = 8  # blocks of progress before I (2^(blocks − 1) choices of reached ones)


@dataclass(frozen=True)
class Blocks:
    """The blocks of G before I (block 0 holds S), each later one's entry node, the blocks and
    the nodes of I each block's edges enter, the goal nodes of each block's histories, and the
    max flow after I from each set of I's entry nodes (Gale's conditions)."""

    nodes: tuple[frozenset[int], ...]
    entry: tuple[int | None, ...]
    into_blocks: tuple[tuple[int, ...], ...]
    into_i: tuple[tuple[int, ...], ...]
    goals: tuple[frozenset[int], ...]
    after: dict[frozenset[int], int]


def block_structure(pg: ProductGraphs) -> Blocks | None:
    """The blocks where the decomposition applies (module docstring), else None: at least two
    blocks, each but the first entered at one node, in an order the edges never go back on,
    few nodes of I entered (reactive_labels.MAX_ENTRIES)."""
    if pg.source in pg.I:
        return None
    parts = nodes_before_i(pg)
    before, _ = parts
    G, T = pg.G, pg.T
    after = gale_capacities(pg, parts)
    if after is None:
        return None

    def progress(u: int) -> object:
        return pg.components[pg.history(u)][1]

    keys = sorted({progress(u) for u in before if u not in T}, key=repr)
    key_of = {k: i for i, k in enumerate(keys)}
    first = key_of[progress(pg.source)]
    order = [first] + [i for i in range(len(keys)) if i != first]
    index = {k: order.index(i) for k, i in key_of.items()}  # block ids, S's block first
    if not 2 <= len(keys) <= MAX_BLOCKS:
        return None
    nodes: list[set[int]] = [set() for _ in keys]
    goals: list[set[int]] = [set() for _ in keys]
    for u in before:
        (goals if u in T else nodes)[index[progress(u)]].add(u)
    entries: list[set[int]] = [set() for _ in keys]
    into_blocks: list[set[int]] = [set() for _ in keys]
    into_i: list[set[int]] = [set() for _ in keys]
    in_i = parts[1]
    block_of = {u: b for b, ns in enumerate(nodes) for u in ns}
    for u, v in G.edges:
        b = block_of.get(u)
        if b is None:
            continue
        c = block_of.get(v)
        if c is not None and c != b:
            entries[c].add(v)
            into_blocks[b].add(c)
        elif v in in_i:
            into_i[b].add(v)
    if entries[0] or any(len(e) != 1 for e in entries[1:]):
        return None  # S's block entered again, or a block with several entries
    if _topological(into_blocks) is None:
        return None
    return Blocks(
        nodes=tuple(frozenset(n) for n in nodes),
        entry=(None, *(next(iter(e)) for e in entries[1:])),
        into_blocks=tuple(tuple(sorted(x)) for x in into_blocks),
        into_i=tuple(tuple(sorted(x)) for x in into_i),
        goals=tuple(frozenset(g) for g in goals),
        after=after,
    )


def solve_progress_blocks(
    pg: ProductGraphs,
    blocks: Blocks,
    groups: Sequence[Sequence[int]],
    upper: int,
    solver: str = "auto",
    time_limit: float | None = None,
    threads: int | None = None,
    cycles: BlockCycles | None = None,
) -> LabelAnswer | None:
    """MILP-REACTIVE's optimum block by block (module docstring), flow level by level from
    ``upper``. ``groups``: MILP-REACTIVE's cut groups, each within one history. None when a
    group spans two blocks, or no level was decided before the time ran out. ``cycles``: the
    blocks' planar duals where the caller has made them already."""
    t0 = time.perf_counter()
    group_block = group_blocks(pg, blocks, groups)
    if group_block is None:
        return None
    solves: list[dict] = []
    exact: dict[tuple, tuple[str, list[int], float]] = {}  # optimal or infeasible
    lower: dict[tuple, float] = {}  # proven lower bounds on a block's cut edges
    tried: set[tuple] = set()  # the least and most flows asked for first, once each
    by_cycles: set[tuple] = set()  # choices the planar cycles were asked about
    if cycles is None:
        cycles = BlockCycles(pg, blocks, groups, solver, threads)
    floors: dict[tuple, float] = {}  # a bound for every split of a block's inflow

    def floor(key: tuple) -> float:
        """The cheapest cycle of a block with several ways out for its inflow, whatever the
        split: a bound of each of its choices, found once for all of them."""
        b, inflow, outs, unreached = key
        if len(outs) < 2 or inflow == 0:
            return 0.0
        at = (b, inflow, unreached)
        if at not in floors:
            rest = left()
            floors[at] = (
                0.0
                if rest is not None and rest <= 0.05
                else cycles.floor(b, inflow, unreached, rest, solves)
            )
        return floors[at]

    def left() -> float | None:
        if time_limit is None:
            return None
        if given_up:
            return 0.0
        return time_limit - (time.perf_counter() - t0)

    given_up: list[bool] = []  # a block model went unsolved in the time left: stop asking

    def evaluate(key: tuple, cutoff: float | None, level: int) -> tuple[str, list[int], float]:
        """A block's fewest cut edges for one choice: ("optimal", groups, edges),
        ("infeasible", …), ("above", [], bound: more than ``cutoff``) or ("undecided", [],
        bound)."""
        if key in exact:
            return exact[key]
        rest = left()
        if rest is not None and rest <= 0.05:
            return "undecided", [], lower.get(key, 0.0)
        if key not in by_cycles:  # a block on a grid: the planar dual's cycles first
            by_cycles.add(key)
            found = cycles.solve(key, level, left(), solves)
            if found is not None and found[0] in ("optimal", "infeasible"):
                exact[key] = found
                return found
            if found is not None:
                lower[key] = max(lower.get(key, 0.0), found[2])
        # a block's fewest cuts never fall as its flows grow (an answer for more flow is one
        # for less): answers for less flow bound it from below, for more from above
        b, inflow, outs, unreached = key
        bound, above = lower.get(key, 0.0), None
        for other, (status, chosen, edges) in exact.items():
            if other[0] != b or other[3] != unreached or other == key:
                continue
            if all(o[2] <= k[2] for o, k in zip(other[2], outs)):
                if status == "infeasible":
                    exact[key] = exact[other]
                    return exact[key]
                bound = max(bound, edges)
            elif status == "optimal" and all(o[2] >= k[2] for o, k in zip(other[2], outs)):
                if above is None or edges < above[2]:
                    above = (status, chosen, edges)
        if above is not None and above[2] <= bound:
            exact[key] = above
            return above
        if above is not None and (cutoff is None or above[2] - 1 < cutoff):
            cutoff = above[2] - 1  # only a better answer than the larger flow's is news
        if cutoff is not None and bound > cutoff:  # (above > bound: answered just before)
            return "above", [], bound
        if inflow > 0 and b != 0:  # the least flow first: a bound for every other
            zero = (b, 0, tuple((kind, at, 0) for kind, at, _ in outs), unreached)
            top = (b, level, tuple((kind, at, level) for kind, at, _ in outs), unreached)
            ends = [zero] + ([top] if len(outs) == 1 and inflow < level else [])
            for end in ends:  # and the most: equal ends settle every flow between
                if end not in exact and end not in tried:
                    tried.add(end)
                    evaluate(end, None, level)
                    return evaluate(key, cutoff if above is None else None, level)
        if bound > 0 and (cutoff is None or bound <= cutoff):
            # an answer at the bound is the best: asking for one is often quicker
            status, chosen, edges, _, size = _block_model(
                pg, blocks, b, inflow, outs, unreached, groups, group_block, solver, left(),
                threads, bound,
            )  # fmt: skip
            if status not in ("optimal", "infeasible"):
                given_up.append(True)
                return "undecided", [], bound
            if status == "optimal":
                exact[key] = (status, chosen, edges)
                return exact[key]
            if status == "infeasible":
                lower[key] = bound = bound + 1
                if cutoff is not None and bound > cutoff:
                    return "above", [], bound
        rest = left()
        if rest is not None and rest <= 0.05:
            return "undecided", [], bound
        t = time.perf_counter()
        status, chosen, edges, solver_bound, size = _block_model(
            pg, blocks, b, inflow, outs, unreached, groups, group_block, solver, left(),
            threads, cutoff,
        )  # fmt: skip
        solves.append(
            {
                "flow": level,
                "order": [b, inflow, [list(o) for o in outs], sorted(unreached)],
                "status": status if cutoff is None or status != "infeasible" else "no better",
                "seconds": time.perf_counter() - t,
                "model": size,
            }
        )
        if status == "optimal" or (status == "infeasible" and cutoff is None):
            exact[key] = (status, chosen, edges)
            return exact[key]
        if status == "infeasible":  # none with at most cutoff cut edges
            lower[key] = max(bound, cutoff + 1)
            if above is not None and above[2] <= lower[key]:
                exact[key] = above  # the larger flow's answer is the best
                return above
            return "above", [], lower[key]
        if solver_bound is not None:
            lower[key] = max(bound, math.ceil(solver_bound - 1e-6))
        given_up.append(True)
        return "undecided", [], lower.get(key, bound)

    for level in range(upper, 0, -1):
        best: tuple[float, list[int]] | None = None
        undecided = False
        open_least = math.inf  # the least total (its blocks' bounds) of a choice left open
        for reached, plan in _choices(blocks, level):
            keys = [
                (b, inflow, outs, frozenset(c for c in blocks.into_blocks[b] if c not in reached))
                for b, inflow, outs in plan
            ]
            if any(exact.get(key, ("",))[0] == "infeasible" for key in keys):
                continue
            # the cheapest choice first: known costs and bounds of its blocks
            value = {
                k: exact[k][2] if k in exact else max(lower.get(k, 0.0), floor(k)) for k in keys
            }
            open_ = False
            # known ones first, then the later blocks (one way out, small models: a choice one
            # of them refutes costs S's block nothing)
            for key in sorted(keys, key=lambda k: (k not in exact, -k[0])):
                total = sum(value.values())
                if total == math.inf or best is not None and total >= best[0]:
                    break
                if key in exact:
                    continue
                cutoff = None if best is None else best[0] - 1 - (total - value[key])
                status, _, amount = evaluate(key, cutoff, level)
                if status == "infeasible":
                    value[key] = math.inf
                    break
                value[key] = amount
                open_ |= status == "undecided"
            total = sum(value.values())
            if total == math.inf or (best is not None and total >= best[0]):
                continue  # a block without an answer, or no better than the best so far
            if open_ or any(k not in exact for k in keys):
                undecided = True
                open_least = min(open_least, total)
                continue
            best = (total, [gi for k in keys for gi in exact[k][1]])
        if best is not None:
            # left open: every answer costs at least the best or an open choice's bound (a
            # choice skipped for the best so far costs at least that)
            at_least = min(best[0], math.ceil(open_least - 1e-6)) if undecided else best[0]
            return LabelAnswer(
                groups=sorted(best[1]),
                flow=level,
                proven=at_least >= best[0],  # (open choices the best found later beats)
                flow_proven=True,
                cuts_at_least=int(round(at_least)),
                seconds=time.perf_counter() - t0,
                solves=solves,
            )
        if undecided:
            return None  # a level neither refuted nor solved
    return None


def _choices(blocks: Blocks, level: int) -> Iterator[tuple[frozenset[int], list[tuple]]]:
    """Every choice of reached blocks and whole flow amounts (module docstring): (the reached
    blocks, per reached block its inflow and its outflow per boundary — the blocks it enters,
    then the nodes of I — in the blocks' order), within Gale's conditions after I."""
    later = range(1, len(blocks.nodes))
    order = _topological(blocks.into_blocks)
    for r in range(len(blocks.nodes) - 1, -1, -1):
        for subset in itertools.combinations(later, r):
            reached = frozenset((0, *subset))
            yield from _flows(blocks, order, reached, level)


def _flows(blocks: Blocks, order: list[int], reached: frozenset[int], level: int):
    def spread(i: int, inflow: dict[int, int], into_i: dict[int, int], plan: list):
        if i == len(order):
            if all(sum(into_i.get(v, 0) for v in a) <= most for a, most in blocks.after.items()):
                yield reached, list(plan)
            return
        b = order[i]
        if b not in reached:
            if inflow.get(b, 0) == 0:
                yield from spread(i + 1, inflow, into_i, plan)
            return
        amount = level if b == 0 else inflow.get(b, 0)
        targets = [c for c in blocks.into_blocks[b] if c in reached]
        ends = list(targets) + list(blocks.into_i[b])
        for split in _compositions(amount, len(ends)):
            outs = dict(zip(ends, split))
            inflow2 = dict(inflow)
            for c in targets:
                inflow2[c] = inflow2.get(c, 0) + outs[c]
            into_i2 = dict(into_i)
            for v in blocks.into_i[b]:
                into_i2[v] = into_i2.get(v, 0) + outs[v]
            boundary = tuple(
                [("block", c, outs[c]) for c in targets]
                + [("node", v, outs[v]) for v in blocks.into_i[b]]
            )
            yield from spread(i + 1, inflow2, into_i2, [*plan, (b, amount, boundary)])

    yield from spread(0, {}, {}, [])


def _compositions(total: int, parts: int) -> Iterator[tuple[int, ...]]:
    """Every way to write ``total`` as ``parts`` whole numbers ≥ 0 (none for no parts but 0)."""
    if parts == 0:
        if total == 0:
            yield ()
        return
    if parts == 1:
        yield (total,)
        return
    for first in range(total, -1, -1):
        for rest in _compositions(total - first, parts - 1):
            yield (first, *rest)


def _topological(arcs: Sequence[Iterable[int]]) -> list[int] | None:
    """The blocks in an order every arc goes forward in; None when the arcs have a cycle."""
    order: list[int] = []
    state: dict[int, int] = {}  # 1: on the stack, 2: done

    def visit(b: int) -> bool:
        state[b] = 1
        for c in arcs[b]:
            if state.get(c) == 1 or (c not in state and not visit(c)):
                return False
        state[b] = 2
        order.append(b)
        return True

    if not all(b in state or visit(b) for b in range(len(arcs))):
        return None
    return order[::-1]


def _block_model(
    pg: ProductGraphs,
    blocks: Blocks,
    b: int,
    inflow: int,
    boundary: tuple,
    unreached: frozenset[int],
    groups: Sequence[Sequence[int]],
    group_block: dict[int, int],
    solver: str,
    time_limit: float | None,
    threads: int | None,
    cutoff: float | None = None,
    labels: Mapping[int, int] | None = None,
) -> tuple:
    """Block b's labels model: its entry (S for block 0) reached, its goals and the entries of
    ``unreached`` blocks at label 1, ``inflow`` from the entry split as ``boundary`` says (per
    entered block or node of I, its amount), at most ``cutoff`` cut edges; (status, cut
    groups, cut edges, bound, size). ``labels``: every node's label given (the model then
    checks that labelling and counts its cuts)."""
    import pulp

    started = time.perf_counter()
    G = pg.G
    nodes = blocks.nodes[b]
    source = pg.source if b == 0 else blocks.entry[b]
    # label 1: the entries of unreached blocks, and the goals (T outside I: entering one
    # before I is a bypass)
    walled = {blocks.entry[c] for c in unreached} | {v for v in pg.T if v not in pg.I}
    amounts: dict[int, int] = {}  # the flow's amount into each boundary node it enters
    for kind, where, amount in boundary:
        if amount > 0:
            amounts[blocks.entry[where] if kind == "block" else where] = amount
    prob = pulp.LpProblem("progress_block", pulp.LpMinimize)
    x: dict[int, object] = {
        u: labels[u]
        if labels is not None
        else 0
        if u == source
        else new_var(prob, f"x{u}", 0, 1, "Binary")
        for u in sorted(nodes)
    }
    group_of = {k: gi for gi, g in enumerate(groups) if group_block.get(gi) == b for k in g}
    cuts = CutVariables(prob, group_of)
    cut, cut_of = cuts.by_group, cuts.of

    used = []
    for k, (u, v) in enumerate(G.edges):
        if u not in nodes or u == v:
            continue
        if v in nodes or v in walled:
            if not cuts.at_least(k, (x[v] if v in nodes else 1) - x[u]):
                return "infeasible", [], 0.0, None, None
            if v in nodes:
                used.append(k)
        elif v in amounts:
            used.append(k)

    def flow_bounds(k: int) -> list:
        u, v = G.edges[k]
        return [1 - x[w] for w in (u, v) if w in x] + [1 - cut_of(k)]

    if inflow > 0:
        into = add_unit_flow(prob, "f", G.edges, used, {source}, set(amounts), inflow, flow_bounds)
        for v, amount in amounts.items():
            prob += pulp.lpSum(into.get(v, ())) == amount
    labels = {**x, **{g: 1 for g in blocks.goals[b]}}
    if not keeps_a_way(prob, pg, frozenset(labels), labels, cut, group_of):
        return "infeasible", [], 0.0, None, None
    return fewest_cuts(prob, cut, groups, solver, time_limit, threads, cutoff, started)


class BlockCycles:
    """Blocks on a grid (one node per cell, moves to the four neighbours) by the cheapest
    cycles of the planar dual (:mod:`avtest.synthesis.planar_region`): a block's region R
    holds its entry, its moves into the blocks it enters and into I are the test's way on
    (exits), into the entries of unreached blocks walled. The cycle's cost bounds the block's
    cut edges for a choice from below; the region it cuts out, where the block's labels
    model with those labels fixed accepts it at that cost, is the block's optimum."""

    def __init__(
        self,
        pg: ProductGraphs,
        blocks: Blocks,
        groups: Sequence[Sequence[int]],
        solver: str = "auto",
        threads: int | None = None,
    ):
        self.pg, self.blocks, self.groups = pg, blocks, groups
        self.group_block = group_blocks(pg, blocks, groups) or {}
        self.solver, self.threads = solver, threads
        self.duals: dict[tuple[int, frozenset[int]], PlanarDual | None] = {}

    def dual(self, b: int, unreached: frozenset[int]) -> PlanarDual | None:
        """Block b's dual with the entries of ``unreached`` walled, or None where the block
        is not a grid's (made once per pair)."""
        key = (b, unreached)
        if key not in self.duals:
            blocks, pg = self.blocks, self.pg
            targets = [c for c in blocks.into_blocks[b] if c not in unreached]
            exits = [blocks.entry[c] for c in targets] + list(blocks.into_i[b])
            walled = [blocks.entry[c] for c in unreached]
            part = blocks.nodes[b] | blocks.goals[b]
            grid = planar_grid(pg, part, exits, walled, self.groups)
            dual = None
            if grid is not None:
                source = pg.source if b == 0 else blocks.entry[b]
                src = next((c for c, u in grid.node_at.items() if u == source), None)
                if src is not None:
                    dual = PlanarDual(grid, src)
                    dual = None if dual.unplanar else dual
            self.duals[key] = dual
        return self.duals[key]

    def on_grid(self) -> set[int]:
        """The blocks the cycles take (on a grid, every later block reached)."""
        return {b for b in range(len(self.blocks.nodes)) if self.dual(b, frozenset()) is not None}

    def floor(
        self,
        b: int,
        inflow: int,
        unreached: frozenset[int],
        time_limit: float | None,
        solves: list[dict],
    ) -> float:
        """The cut edges block b costs at least for ``inflow``, however it is split over its
        exits (the cycles with no share asked of any exit); inf where no cycle meets even
        that, 0 where the block is not a grid's or nothing was learnt in time."""
        dual = self.dual(b, unreached)
        if dual is None:
            return 0.0
        t = time.perf_counter()
        status, cost, _, least = dual.cheapest_cycle({}, inflow, False, [], self.solver, time_limit)
        solves.append(
            {
                "flow": inflow,
                "order": [b, inflow, [], sorted(unreached)],
                "by": "planar cycle, any split",
                "status": status,
                "seconds": time.perf_counter() - t,
                "model": dual.size,
            }
        )
        if status == "infeasible":
            return math.inf
        if status == "optimal":
            return float(cost)
        return float(least or 0.0)

    def solve(
        self, key: tuple, level: int, time_limit: float | None, solves: list[dict]
    ) -> tuple[str, list[int], float] | None:
        """(status, cut groups, cut edges) for a choice: "optimal", "infeasible" (no cycle
        meets the conditions), or "bound" with the cut edges every answer costs at least;
        None where the block is not a grid's or nothing was learnt in time."""
        b, inflow, outs, unreached = key
        dual = self.dual(b, unreached)
        if dual is None:
            return None
        blocks, pg = self.blocks, self.pg
        cell = {u: c for c, u in dual.grid.node_at.items()}
        amounts = {}
        for kind, where, amount in outs:
            node = blocks.entry[where] if kind == "block" else where
            amounts[_cell(pg, node)] = amount

        def check(region):
            labels = {u: 0 if cell.get(u) in region else 1 for u in blocks.nodes[b]}
            status, chosen, edges, _, _ = _block_model(
                pg, blocks, b, inflow, outs, unreached, self.groups, self.group_block,
                self.solver, None, self.threads, None, labels,
            )  # fmt: skip
            return (chosen, edges) if status == "optimal" else None

        first = len(solves)
        outcome, bound, found = cheapest_region(
            dual, amounts, inflow, False, check, self.solver, time_limit, solves, level
        )
        for record in solves[first:]:  # (as the labels models' records name a choice)
            record["order"] = [b, inflow, [list(o) for o in outs], sorted(unreached)]
            record["by"] = "planar cycle"
        if outcome == "infeasible":
            return "infeasible", [], 0.0
        if outcome == "found" and found[1] <= bound:
            return "optimal", found[0], found[1]
        if bound is None:
            return None
        return "bound", [], float(bound)


def group_blocks(
    pg: ProductGraphs, blocks: Blocks, groups: Sequence[Sequence[int]]
) -> dict[int, int] | None:
    """The block each cut group's edges leave (groups of no block's edges left out); None
    when a group spans two blocks."""
    block_of = {u: b for b, ns in enumerate(blocks.nodes) for u in ns}
    group_block: dict[int, int] = {}
    for gi, g in enumerate(groups):
        owners = {block_of.get(pg.G.edges[k][0]) for k in g} - {None}
        if len(owners) > 1:
            return None
        if owners:
            group_block[gi] = owners.pop()
    return group_block


def _cell(pg: ProductGraphs, node: int) -> tuple[int, int]:
    return parse_cell(pg.ts.position(pg.G.nodes[node][0]))
