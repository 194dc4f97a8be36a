"""MILP-REACTIVE by blocks of the test's progress: one small labels model per block.

A reactive cut is one decision per move in one history (4.13). The nodes of G that a run
passes before I fall into *blocks*: by history where that meets the conditions below, else by
the state of the test's automaton (its progress: for ``F p1 & F p2``, nothing met, p1 met, p2
met). By history, a reaction's obligation makes layers of its own: with ``G(p2 -> F q2)``, the
layer where p2 is met and q2 pending (entered at p2, left at q2) and the one where q2 is met
(entered at q2; its moves back into p2 return to the pending layer's entry). Where every block
but the start's is entered at one node, two blocks meet only there:

* the labels of one block (:mod:`avtest.synthesis.reactive_labels`: 0 where a run reaches a
  node) bind another only through its entry: reached (label 0, then the entered block must
  keep its runs from T by its own cuts) or not (label 1: every open edge into it from a
  reached node is cut);
* a flow (Lemma 4.7) crosses from block to block only at the entries, and into I at its
  entry nodes, in whole amounts (unit capacities: some max flow is integral);
* (c6)–(c8) are per history, and a history lies in one block.

Arcs back into the entry of a block every way to them passes (a met layer into its pending
layer) carry no flow (a flow path would pass that entry twice) and need no cut (the entry is
reached whenever the block they leave is); the other arcs must form a DAG.

So given which entries are reached and the amount of flow over each boundary, the fewest cuts
are the sum of each block's fewest cuts for them: small labels models, each solved to
optimality on its own, where the joint model's branch and bound must close all their gaps
at once. The choices are enumerated: a block reached or not (some answer's labels are 0 just
where a run reaches, so a reached block is entered from a reached one), and the flow's amounts
along the blocks' order, within Gale's conditions after I
(:func:`avtest.synthesis.reactive_labels.gale_capacities`). Every answer of MILP-REACTIVE is one
such choice with an answer of each block's model, and conversely; the best over all choices
at the highest flow level with any is the optimum (10×10 ``F p1 & F p2``: the joint labels
model left 3/27 cut edges with a bound of 14 after 60 s). A block's choice costs at least the
fewest cut edges that part its source from what it must wall (:func:`wall_floor`, a minimum
cut), found once for every split of its flow.

A block on a grid (one node per cell, moves to the four neighbours) is first asked of the
cheapest cycles of the planar dual (:class:`BlockCycles`, :mod:`avtest.synthesis.planar_region`):
a cycle's cost bounds the block's cut edges for a choice from below, and its region, checked
by the block's labels model with the labels fixed, is the block's optimum where it costs no
more. Its labels model runs only where the cycles leave a choice open (15×15 ``F p1 & F p2``,
instance 0: 4/31 proven in 48 s; the labels of all of G had 4/58 after 60 s), or first where
the block is small and its cycle models track many parities. A pending layer has no goal; with
its met layer's entry walled off, that entry takes the goal's place (:func:`_first_target`).

Per flow level the choices are taken by their bounds, least first (those with every block
reached before the rest: their models are quick, and the best bounds the others); each block
model is boxed at BLOCK_SECONDS in a first pass under a time limit (one that runs long leaves
its choice open with its bound, and its best answer so far, not the level), then the choices
left open get the time that is left. Where no choice is decided, the best with every block
answered (some unproven) is the level's answer, with the least bound of the open choices.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass

from avtest.synthesis.milp import add_unit_flow, new_var
from avtest.synthesis.planar_region import PlanarDual, cheapest_region, planar_grid
from avtest.synthesis.product import ProductGraphs, coreachable
from avtest.synthesis.reactive_labels import gale_capacities, keeps_a_way, nodes_before_i
from avtest.synthesis.transition_system import parse_cell
from avtest.synthesis.visit_labels import CutVariables, LabelAnswer, fewest_cuts

MAX_BLOCKS = 8  # blocks of progress before I (2^(blocks − 1) choices of reached ones)
# seconds for one block model in a level's first pass: one the solver cannot settle leaves its
# choice open (bench flow, 10×10, F p2 & F p3 with reactions, instance 1: S's block with a
# pending layer walled off ran 28 s unsolved, and the level ended with no answer)
BLOCK_SECONDS = 5.0
# under a time limit, blocks off the grid only up to this many nodes each (flow's gate), and
# the size up to which a block's labels model may go before its cycles: measured, blocks of
# about 100 nodes (10×10, two visits) solve in 1–12 s each; of 200 (10×10 with reactions by
# the test's progress, 15×15) in 10–25 s or not within a minute, and then the time they take
# costs the labels of all of G their answer
SMALL_BLOCK = 150
FEW_PARITIES = 3  # the most parities of a small block whose cycle models go first


@dataclass(frozen=True)
class Blocks:
    """The blocks of G before I (block 0 holds S), each later one's entry node, the blocks and
    the nodes of I each block's edges enter (``into_blocks``: forward, in an order the blocks
    never go back on; ``back``: the entries of blocks it returns to, each passed by every run
    that reaches it), the goal nodes of each block's histories, and the max flow after I from
    each set of I's entry nodes (Gale's conditions)."""

    nodes: tuple[frozenset[int], ...]
    entry: tuple[int | None, ...]
    into_blocks: tuple[tuple[int, ...], ...]
    into_i: tuple[tuple[int, ...], ...]
    goals: tuple[frozenset[int], ...]
    after: dict[frozenset[int], int]
    back: tuple[tuple[int, ...], ...] = ()

    def returns_to(self, b: int) -> tuple[int, ...]:
        """The blocks whose entries block b's edges return to (reached whenever b is)."""
        return self.back[b] if self.back else ()


def block_structure(pg: ProductGraphs) -> Blocks | None:
    """The blocks where the decomposition applies (module docstring), else None: at least two
    blocks, each but the first entered at one node, in an order the edges never go back on but
    into the entry of a block every run to them passes, few nodes of I entered
    (reactive_labels.MAX_ENTRIES). Blocks by history (the system's state and the test's) where
    they apply — a reaction's pending and met layers are blocks of their own, each one node
    per place — else by the test's progress alone."""
    if pg.source in pg.I:
        return None
    parts = nodes_before_i(pg)
    after = gale_capacities(pg, parts)
    if after is None:
        return None
    for by in (lambda q: pg.components[q], lambda q: pg.components[q][1]):
        blocks = _blocks_by(pg, parts, after, by)
        if blocks is not None:
            return blocks
    return None


def _blocks_by(pg: ProductGraphs, parts, after, by) -> Blocks | None:
    """The blocks of the nodes before I by ``by`` of their history, or None where they do not
    meet the conditions of :func:`block_structure`."""
    before, in_i = parts
    G, T = pg.G, pg.T
    keys = sorted({by(pg.history(u)) for u in before if u not in T}, key=repr)
    if not 2 <= len(keys) <= MAX_BLOCKS:
        return None
    key_of = {k: i for i, k in enumerate(keys)}
    first = key_of[by(pg.history(pg.source))]
    order = [first] + [i for i in range(len(keys)) if i != first]
    index = {k: order.index(i) for k, i in key_of.items()}  # block ids, S's block first
    nodes: list[set[int]] = [set() for _ in keys]
    goals: list[set[int]] = [set() for _ in keys]  # the goal nodes each block's edges enter
    for u in before:
        if u not in T:
            nodes[index[by(pg.history(u))]].add(u)
    entries: list[set[int]] = [set() for _ in keys]
    arcs: list[set[int]] = [set() for _ in keys]
    into_i: list[set[int]] = [set() for _ in keys]
    block_of = {u: b for b, ns in enumerate(nodes) for u in ns}
    for u, v in G.edges:
        b = block_of.get(u)
        if b is None:
            continue
        c = block_of.get(v)
        if v in T and v in before:
            goals[b].add(v)
        elif c is not None and c != b:
            entries[c].add(v)
            arcs[b].add(c)
        elif v in in_i:
            into_i[b].add(v)
    if entries[0] or any(len(e) != 1 for e in entries[1:]):
        return None  # S's block entered again, or a block with several entries
    dominators = _dominators(arcs)
    # an arc into a block that every way to it passes carries no flow (a flow path would pass
    # that block's entry twice) and needs no cut (that entry is reached)
    back = [{c for c in arcs[b] if c in dominators[b]} for b in range(len(keys))]
    forward = [arcs[b] - back[b] for b in range(len(keys))]
    if _topological(forward) is None:
        return None
    return Blocks(
        nodes=tuple(frozenset(n) for n in nodes),
        entry=(None, *(next(iter(e)) for e in entries[1:])),
        into_blocks=tuple(tuple(sorted(x)) for x in forward),
        into_i=tuple(tuple(sorted(x)) for x in into_i),
        goals=tuple(frozenset(g) for g in goals),
        after=after,
        back=tuple(tuple(sorted(x)) for x in back),
    )


def _dominators(arcs: Sequence[Iterable[int]]) -> list[frozenset[int]]:
    """Per block, the blocks every way from block 0 to it passes (itself among them; every
    block for one no way reaches)."""
    n = len(arcs)
    preds: list[set[int]] = [set() for _ in range(n)]
    for b, targets in enumerate(arcs):
        for c in targets:
            preds[c].add(b)
    everything = frozenset(range(n))
    dom = [frozenset({0})] + [everything] * (n - 1)
    changed = True
    while changed:
        changed = False
        for b in range(1, n):
            common = frozenset.intersection(*(dom[p] for p in preds[b])) if preds[b] else everything
            new = common | {b}
            if new != dom[b]:
                dom[b], changed = new, True
    return dom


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
        """A bound of a block's choice found once for many: the fewest cut edges that part its
        source from what it must wall (every split of its inflow), and for a block with several
        ways out the cheapest cycle for its inflow, whatever the split."""
        b, inflow, outs, unreached = key
        if (b, unreached) not in floors:
            floors[(b, unreached)] = wall_floor(pg, blocks, b, unreached, groups, group_block)
        bound = floors[(b, unreached)]
        if len(outs) < 2 or inflow == 0 or bound == math.inf:
            return bound
        at = (b, inflow, unreached)
        if at not in floors:
            rest = left()
            floors[at] = (
                0.0
                if rest is not None and rest <= 0.05
                else cycles.floor(b, inflow, unreached, rest, solves)
            )
        return max(bound, floors[at])

    def left() -> float | None:
        if time_limit is None:
            return None
        if given_up:
            return 0.0
        return time_limit - (time.perf_counter() - t0)

    given_up: list[bool] = []  # a block model went unsolved in the time left: stop asking
    box: list[float | None] = [None]  # seconds per block model in this pass (None: no box)
    boxed: set[tuple] = set()  # choices of a block left open in the boxed pass
    incumbent: dict[tuple, tuple[list[int], float]] = {}  # a block's answers left unproven

    def budget() -> float | None:
        rest, most = left(), box[0]
        return rest if most is None else most if rest is None else min(rest, most)

    def unsolved(key: tuple) -> None:
        """A block model ran out of its time: left open for this pass, or for good."""
        rest = left()
        if box[0] is not None and (rest is None or rest > 0.05):
            boxed.add(key)
        else:
            given_up.append(True)

    def evaluate(key: tuple, cutoff: float | None, level: int) -> tuple[str, list[int], float]:
        """A block's fewest cut edges for one choice: ("optimal", groups, edges),
        ("infeasible", …), ("above", [], bound: more than ``cutoff``) or ("undecided", [],
        bound)."""
        if key in exact:
            return exact[key]
        if key in boxed:
            return "undecided", [], lower.get(key, 0.0)
        if lower.get(key) == math.inf:  # no cut parts the block's source from its walls
            exact[key] = ("infeasible", [], 0.0)
            return exact[key]
        rest = left()
        if rest is not None and rest <= 0.05:
            return "undecided", [], lower.get(key, 0.0)
        if key not in by_cycles and cycles.first(key[0], key[3]):
            # a block on a grid: the planar dual's cycles first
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
        if inflow > 0 and b != 0 and len(outs) == 1 and inflow < level:
            # the most flow first: an answer for every flow below it, and a bound where equal
            # (not the least: with no flow to carry a met layer's model took over 5 s where
            # its real flows took 1 s, bench flow 10×10 F p2 & F p3 with reactions)
            top = (b, level, tuple((kind, at, level) for kind, at, _ in outs), unreached)
            ends = [top]
            for end in ends:  # and the most: equal ends settle every flow between
                if end not in exact and end not in tried:
                    tried.add(end)
                    evaluate(end, None, level)
                    return evaluate(key, cutoff if above is None else None, level)
        if bound > 0 and (cutoff is None or bound <= cutoff):
            # an answer at the bound is the best: asking for one is often quicker
            status, chosen, edges, _, size = _block_model(
                pg, blocks, b, inflow, outs, unreached, groups, group_block, solver, budget(),
                threads, bound,
            )  # fmt: skip
            if status == "feasible" and edges <= bound:
                status = "optimal"  # at the bound: none is cheaper
            if status not in ("optimal", "infeasible"):
                unsolved(key)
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
            pg, blocks, b, inflow, outs, unreached, groups, group_block, solver, budget(),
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
        if status == "feasible" and (key not in incumbent or edges < incumbent[key][1]):
            incumbent[key] = (chosen, edges)  # an answer of the block, not proven the best
        unsolved(key)
        return "undecided", [], lower.get(key, bound)

    for level in range(upper, 0, -1):
        # under a time limit every block model boxed first (one that runs long leaves its
        # choice open, not the level), then the choices left open with the time that is left;
        # without one, each to its end (the same answer every run)
        for limit in (BLOCK_SECONDS, None) if time_limit is not None else (None,):
            box[0] = limit
            boxed.clear()
            best: tuple[float, list[int]] | None = None
            fallback: tuple[float, list[int]] | None = None  # the best with unproven blocks
            undecided = False
            open_least = math.inf  # the least total (its blocks' bounds) of a choice left open
            plans = list(choice_keys(blocks, level))

            def known(k: tuple) -> float:
                """A choice's block: its cost where known, else its bound (the floors' at least)."""
                if k in exact:
                    return math.inf if exact[k][0] == "infeasible" else exact[k][2]
                lower[k] = max(lower.get(k, 0.0), floor(k))
                return lower[k]

            # the choices by their bounds, least first: the first answers found are good ones, and
            # every later choice costs at least its bound (a stable sort: the same order each
            # run); those with every block reached first (their models are quick, and the best
            # of them bounds the rest: a block walling off another's entry is a hard model)
            ranked = sorted(
                plans,
                key=lambda keys: (any(k[3] for k in keys), sum(known(k) for k in keys)),
            )
            for keys in ranked:
                if any(exact.get(key, ("",))[0] == "infeasible" for key in keys):
                    continue
                value = {k: known(k) for k in keys}
                if best is not None and sum(value.values()) >= best[0]:
                    # (ranked by bounds: a later one may still be lower where bounds rose since)
                    continue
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
                    answers = [exact[k] if k in exact else incumbent.get(k) for k in keys]
                    if all(a is not None and a[0] != "infeasible" for a in answers):
                        cost = sum(a[-1] for a in answers)  # every block with an answer
                        if fallback is None or cost < fallback[0]:
                            fallback = (cost, [gi for a in answers for gi in a[-2]])
                    continue
                best = (total, [gi for k in keys for gi in exact[k][1]])
            if not undecided or best is not None and open_least >= best[0]:
                break  # (every open choice costs at least the best: nothing to resume)
            if best is None and fallback is None:
                break  # no answer from boxed models: the time left is the caller's
        if best is None and fallback is not None and fallback[0] < math.inf:
            best = fallback  # no choice decided: the best answer of those left open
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


def choice_keys(blocks: Blocks, level: int) -> Iterator[list[tuple]]:
    """Per choice of :func:`_choices`, its blocks' keys: (block, inflow, outflow per
    boundary, the blocks it enters that are not reached)."""
    for reached, plan in _choices(blocks, level):
        yield [
            (b, inflow, outs, frozenset(c for c in blocks.into_blocks[b] if c not in reached))
            for b, inflow, outs in plan
        ]


def _choices(blocks: Blocks, level: int) -> Iterator[tuple[frozenset[int], list[tuple]]]:
    """Every choice of reached blocks and whole flow amounts (module docstring): (the reached
    blocks, per reached block its inflow and its outflow per boundary — the blocks it enters,
    then the nodes of I — in the blocks' order), within Gale's conditions after I."""
    later = range(1, len(blocks.nodes))
    order = _topological(blocks.into_blocks)
    for r in range(len(blocks.nodes) - 1, -1, -1):
        for subset in itertools.combinations(later, r):
            reached = frozenset((0, *subset))
            # label 0 where a run reaches (an answer's labels may be just those): a reached
            # block is entered from a reached one, the last step of a way to it forward
            if all(any(b in blocks.into_blocks[a] for a in reached) for b in subset):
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
    source = _block_source(pg, blocks, b)
    walled = _walled(pg, blocks, unreached)  # label 1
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
        self._live: frozenset[int] | None = None

    def live_sys(self) -> frozenset[int]:
        """The states of G_sys with a way to T_sys (found once)."""
        if self._live is None:
            Gs = self.pg.G_sys
            self._live = frozenset(coreachable(len(Gs.nodes), Gs.edges, set(self.pg.T_sys)))
        return self._live

    def dual(self, b: int, unreached: frozenset[int]) -> PlanarDual | None:
        """Block b's dual with the entries of ``unreached`` walled, or None where the block
        is not a grid's (made once per pair)."""
        key = (b, unreached)
        if key not in self.duals:
            blocks, pg = self.blocks, self.pg
            targets = [c for c in blocks.into_blocks[b] if c not in unreached]
            returns = [blocks.entry[c] for c in blocks.returns_to(b)]  # (no flow, never cut)
            exits = [blocks.entry[c] for c in targets] + returns + list(blocks.into_i[b])
            walled = [blocks.entry[c] for c in unreached]
            part = blocks.nodes[b] | blocks.goals[b]
            if blocks.goals[b]:
                grid = planar_grid(pg, part, exits, walled, self.groups)
            else:
                # a block whose runs cannot reach a goal (a reaction pending): the system must
                # reach the one entry walled off first, through an exit (it takes the goal's
                # place: the cycle keeps it outside, its sides cost walls)
                target = _first_target(pg, blocks, b, walled, exits, self.live_sys())
                grid = None
                if target is not None:
                    grid = planar_grid(pg, part | {target}, exits, [], self.groups, [target])
            dual = None
            if grid is not None:
                source = _block_source(pg, blocks, b)
                src = next((c for c, u in grid.node_at.items() if u == source), None)
                if src is not None:
                    dual = PlanarDual(grid, src)
                    dual = None if dual.unplanar else dual
            self.duals[key] = dual
        return self.duals[key]

    def first(self, b: int, unreached: frozenset[int]) -> bool:
        """Whether block b's cycles are asked before its labels model: on a grid, and either
        too large for the labels or with few parities (each doubles the cycle models: bench
        flow, 10×10, ``F p2 & F p3`` with reactions, a met layer's six took 39 s where its
        labels model took 6 s)."""
        dual = self.dual(b, unreached)
        if dual is None:
            return False
        return len(self.blocks.nodes[b]) > SMALL_BLOCK or dual.parities() <= FEW_PARITIES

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


def _first_target(
    pg: ProductGraphs,
    blocks: Blocks,
    b: int,
    walled: Sequence[int],
    exits: Sequence[int],
    live: frozenset[int],
) -> int | None:
    """For a block none of whose edges enter a goal: the one walled node w where, from the
    block's entry, every way of the system to its goal (G_sys, live states) passes w's place
    and, until it does, steps only on the block's places and its exits — so under the block's
    cuts its first way out of R towards w is an exit, and w lies outside R beyond it. None
    where there is no such node (several walled, or a way that steps elsewhere first).
    ``live``: the states of G_sys with a way to T_sys."""
    if len(walled) != 1:
        return None
    (target,) = walled
    G, Gs = pg.G, pg.G_sys
    entry = blocks.entry[b]
    if entry is None:
        return None
    at = G.nodes[target][0]
    places = {G.nodes[u][0] for u in blocks.nodes[b]} | {G.nodes[x][0] for x in exits}
    seen = {s for s in pg.S_Gsys.get(pg.history(entry), ()) if s in live}
    stack = list(seen)
    while stack:
        a = stack.pop()
        if a in pg.T_sys or Gs.nodes[a][0] not in places:
            return None  # the goal, or a place the block's cuts cannot close, before w
        for k in Gs.out[a]:
            c = Gs.edges[k][1]
            if c in live and c not in seen and Gs.nodes[c][0] != at:
                seen.add(c)
                stack.append(c)
    return target if seen else None


def _block_source(pg: ProductGraphs, blocks: Blocks, b: int) -> int:
    """Where block b's runs start: S for block 0, else the block's entry."""
    return pg.source if b == 0 else blocks.entry[b]


def _walled(pg: ProductGraphs, blocks: Blocks, unreached: frozenset[int]) -> set[int]:
    """The nodes a block's runs are kept from (label 1): the entries of the ``unreached``
    blocks, and the goals outside I (entering one before I is a bypass)."""
    return {blocks.entry[c] for c in unreached} | {v for v in pg.T if v not in pg.I}


def wall_floor(
    pg: ProductGraphs,
    blocks: Blocks,
    b: int,
    unreached: frozenset[int],
    groups: Sequence[Sequence[int]],
    group_block: Mapping[int, int],
) -> float:
    """The fewest cut edges that part block b's source from the nodes it must keep its runs
    from (the goals outside I, the entries of ``unreached`` blocks): a minimum cut of the
    block's edges, each cut edge counted once, those of no cut group never cut. Every
    labelling's cuts hold one (its label 0 holds the source, not those nodes); inf where no
    cut parts them."""
    import networkx as nx

    nodes = blocks.nodes[b]
    source = _block_source(pg, blocks, b)
    walled = _walled(pg, blocks, unreached)
    cuttable = {k for gi, g in enumerate(groups) if group_block.get(gi) == b for k in g}
    graph = nx.DiGraph()
    for k, (u, v) in enumerate(pg.G.edges):
        if u not in nodes or u == v or (v not in nodes and v not in walled):
            continue
        head = v if v in nodes else "walled"
        known = graph.get_edge_data(u, head)
        if k not in cuttable:  # (no cut group: never cut, nor the edges beside it)
            if known is None:
                graph.add_edge(u, head)
            else:
                known.pop("capacity", None)
        elif known is None:
            graph.add_edge(u, head, capacity=1)
        elif "capacity" in known:
            known["capacity"] += 1
    if "walled" not in graph or source not in graph:
        return 0.0
    try:
        return float(nx.minimum_cut_value(graph, source, "walled"))
    except nx.NetworkXUnbounded:
        return math.inf


def _cell(pg: ProductGraphs, node: int) -> tuple[int, int]:
    return parse_cell(pg.ts.position(pg.G.nodes[node][0]))
