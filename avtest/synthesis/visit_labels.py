"""MILP-STATIC where the test asks for visits in any order, solved over labels of places.

Where the test objective is ``F p1 & … & F pk`` (2 ≤ k ≤ MAX_VISITS places, each proposition
true at exactly one state, neither the start nor a goal), the system's objective is to reach
its goal (``F goal``, goals are sinks), states are places (no fuel) and the walls are static
(MILP-STATIC (4.14): one decision per move, in every history; one-way, or tied both ways as in
(c14)), the walls that block every bypass (Thm. 4.4) are those of a *labelling*:

* every run to a goal visits each place; states on every path to a goal (its dominators) are
  met in one order along every path, so there is an order p_σ1, …, p_σk of the places in which
  every run first meets them;
* a state's label ℓ(s) is the number of places a run that reaches s has seen at least (0 at S,
  i at p_σi, k at the goals). An open move never raises the label, except the move into the
  next place: ℓ(v) ≤ ℓ(u), or v = p_σ(ℓ(u)+1). Conversely, walls on every other move that
  raises a labelling block every bypass (a run can only climb through the places, in order);
* the flow (Lemma 4.7) is the least of the max flows in each label's region, from the place
  that enters it to the next one (a history of G changes only at the places, and a flow path
  that leaves its region can only come back through the place it left from: a cycle).

So for each order σ and flow level F: binary thresholds x_t(s) = [ℓ(s) ≥ t], a wall per cut
group, w_g ≥ x_t(v) − x_t(u) on each of its moves (but for t on the move into p_σt), a flow
of F in every region under f ≤ [ℓ = r] at both ends and f ≤ 1 − w, and the fewest cut edges
Σ |g| w_g (the objective (4.9) counts edges of G). The same optimum as MILP-STATIC (tests/synthesis:
against exhaustive search and the plain model); the solver branches on where places lie instead
of on walls, and a flow level no labelling can carry (a place on the border has three moves:
a flow of 1 through it at most) is empty at the root.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from avtest.logic.ltl import And, Finally, Prop, parse
from avtest.synthesis.milp import add_unit_flow, new_var, run_solver
from avtest.synthesis.product import ProductGraphs

MAX_VISITS = 3  # orders tried: k! (6 for three places)


@dataclass(frozen=True)
class Visits:
    """The structure :mod:`visit_labels <avtest.synthesis.visit_labels>` needs: the start, the
    state of each place to visit (in the objective's order) and the goals."""

    start: str
    places: tuple[str, ...]
    goals: frozenset[str]


@dataclass
class LabelAnswer:
    """The best labelling found: its cut groups, flow, whether it is proven optimal in both
    terms of (4.9) and whether its flow is proven the largest, the fewest cut edges any answer
    with that flow can have (the solver's bound), and a record per solve."""

    groups: list[int]
    flow: int
    proven: bool
    flow_proven: bool
    cuts_at_least: int
    seconds: float
    solves: list[dict] = field(default_factory=list)


def visit_structure(pg: ProductGraphs) -> Visits | None:
    """The places and goals where the labelling applies (module docstring), else None."""
    ts = pg.ts
    try:
        test, system = parse(pg.phi_test), parse(pg.phi_sys)
    except Exception:  # pragma: no cover - the product graphs parsed them already
        return None
    terms = test.args if isinstance(test, And) else (test,)
    if not 2 <= len(terms) <= MAX_VISITS or not _is_visit(system):
        return None
    if not all(_is_visit(t) for t in terms):
        return None
    names = [t.arg.name for t in terms]
    goal = system.arg.name
    if len(set(names)) != len(names) or goal in names:
        return None
    if any(ts.position(s) != s for s in ts.states):
        return None  # a state variable (fuel): a place is several states
    goals = frozenset(s for s in ts.states if goal in ts.labels.get(s, ()))
    if not goals or ts.initial in goals:
        return None
    if any(t != s for s in goals for t in ts.successors(s)):
        return None  # the system's goal must end its run
    places = []
    for name in names:
        at = [s for s in ts.states if name in ts.labels.get(s, ())]
        if len(at) != 1 or at[0] == ts.initial or at[0] in goals:
            return None
        places.append(at[0])
    if len(set(places)) != len(places):
        return None
    return Visits(ts.initial, tuple(places), goals)


def _is_visit(f) -> bool:
    return isinstance(f, Finally) and isinstance(f.arg, Prop)


def solve_visit_labels(
    pg: ProductGraphs,
    visits: Visits,
    groups: Sequence[Sequence[int]],
    upper: int,
    solver: str = "auto",
    time_limit: float | None = None,
    threads: int | None = None,
) -> LabelAnswer | None:
    """MILP-STATIC's optimum by labels (module docstring): flow levels F = ``upper``, …, 1,
    every order of the places at each; the first level with an answer has the optimum once the
    levels above are proven empty and every order at it is solved. ``groups``: the cut groups
    of MILP-STATIC (one per wall; a move without one cannot be walled). None when no labelling
    was found (every level empty, or the time ran out first)."""
    G = pg.G
    move_group: dict[tuple[str, str], int] = {}
    for gi, group in enumerate(groups):
        for k in group:
            move_group[G.transition(k)] = gi
    moves = sorted({m for m in map(G.transition, range(len(G.edges))) if m[0] != m[1]})
    orders = sorted(itertools.permutations(visits.places), key=lambda o: _tour(pg, visits, o))

    def solve(order, level: int, budget, cutoff):
        return _solve_order(
            visits, order, moves, move_group, groups, level, solver, budget, threads, cutoff
        )

    return solve_levels(orders, solve, upper, time_limit)


Solve = Callable[[object, int, "float | None", "float | None"], tuple]


def solve_levels(
    orders: Sequence[object], solve: Solve, upper: int, time_limit: float | None = None
) -> LabelAnswer | None:
    """The level loop of a labels model: flow levels F = ``upper``, …, 1, every order at each
    (``solve(order, F, seconds, cutoff)`` → status, cut groups, cut edges, the solver's bound,
    the model's size);
    the first level with an answer has the optimum once the levels above are proven empty and
    every order at it is solved. None when no level has an answer (every level empty, or the
    time ran out first)."""
    t0 = time.perf_counter()
    solves: list[dict] = []
    unknown_above = False

    def left() -> float | None:
        return None if time_limit is None else time_limit - (time.perf_counter() - t0)

    def attempt(level: int, order, budget, cutoff) -> dict:
        t = time.perf_counter()
        status, walls, cost, bound, size = solve(order, level, budget, cutoff)
        if status not in ("optimal", "feasible"):
            walls, cost = None, math.inf  # no answer from this solve
        if cutoff is not None and status == "infeasible":
            status, bound = "no better", cutoff + 1  # none with fewer cut edges than cutoff + 1
        elif status == "optimal":
            bound = cost
        elif status == "infeasible":
            bound = math.inf
        elif status == "none" and bound is not None and cutoff is not None:
            bound = min(bound, cutoff + 1)  # answers above the cutoff were not asked for
        solves.append(
            {
                "flow": level,
                "order": list(order) if order is not None else None,
                "status": status,
                "seconds": time.perf_counter() - t,
                "model": size,  # None: refuted before a model was built
            }
        )
        return {"status": status, "walls": walls, "cost": cost, "bound": bound}

    for level in range(upper, 0, -1):
        # one order after the other, the shortest tour first (the cheapest walls, as measured),
        # each later one asked only for a better answer than the best so far (cut edges are
        # whole numbers): an order with none is proven so, usually much faster
        state: dict[int, dict] = {}
        for i, order in enumerate(orders):
            rest = left()
            budget = None if rest is None else rest / (len(orders) - i)
            if budget is not None and budget <= 0.05:
                state[i] = {"status": "none", "walls": None, "cost": math.inf, "bound": None}
                continue
            best = min((x["cost"] for x in state.values()), default=math.inf)
            state[i] = attempt(level, order, budget, None if best == math.inf else best - 1)
        found = [x for x in state.values() if x["walls"] is not None]
        if not found:
            if any(x["status"] != "infeasible" for x in state.values()):
                unknown_above = True
            continue
        answer = min(found, key=lambda x: x["cost"])
        solved = all(x["status"] in ("optimal", "infeasible", "no better") for x in state.values())
        bounds = [x["bound"] if x["bound"] is not None else 0.0 for x in state.values()]
        at_least = min(int(math.ceil(min(bounds) - 1e-6)), int(round(answer["cost"])))
        return LabelAnswer(
            groups=answer["walls"],
            flow=level,
            proven=solved and not unknown_above,
            flow_proven=not unknown_above,
            cuts_at_least=max(at_least, 0),
            seconds=time.perf_counter() - t0,
            solves=solves,
        )
    return None


def _tour(pg: ProductGraphs, visits: Visits, order: tuple[str, ...]) -> float:
    """The moves of the shortest run from the start through the places in this order to a goal."""
    ts, total, here = pg.ts, 0, visits.start
    for there in (*order, None):
        targets = visits.goals if there is None else {there}
        seen, frontier, steps = {here}, {here}, 0
        while not seen & targets:
            if not frontier:
                return math.inf
            steps += 1
            frontier = {t for s in frontier for t in ts.successors(s)} - seen
            seen |= frontier
        total, here = total + steps, there
    return total


def _solve_order(
    visits: Visits,
    order: tuple[str, ...],
    moves: list[tuple[str, str]],
    move_group: dict[tuple[str, str], int],
    groups: Sequence[Sequence[int]],
    flow: int,
    solver: str,
    time_limit: float | None,
    threads: int | None,
    cutoff: float | None = None,
) -> tuple[str, list[int], float, float | None]:
    """One order and flow level: (status, cut groups, cut edges, the solver's bound on them);
    ``cutoff``: at most that many cut edges."""
    import pulp

    started = time.perf_counter()

    k = len(order)
    prob = pulp.LpProblem("visit_labels", pulp.LpMinimize)
    states = sorted({s for m in moves for s in m} | {visits.start, *order, *visits.goals})
    fixed = {visits.start: 0, **{p: i + 1 for i, p in enumerate(order)}}
    fixed.update({g: k for g in visits.goals})
    x: dict[tuple[int, str], object] = {}  # x[t, s] = [label(s) >= t]
    for s in states:
        for t in range(1, k + 1):
            if s in fixed:
                x[t, s] = 1 if fixed[s] >= t else 0
            else:
                x[t, s] = new_var(prob, f"x{t}_{len(x)}", 0, 1, "Binary")
            if t > 1 and not isinstance(x[t, s], int):
                prob += x[t, s] <= x[t - 1, s]
    # one wall per cut group: a move's own, or a move and its reverse tied (c14, bidirectional)
    by_group: dict[int, object] = {}
    wall: dict[tuple[str, str], object] = {}
    for m in moves:
        gi = move_group.get(m)
        if gi is None:
            wall[m] = 0  # a move no wall may block: its labels may not rise
            continue
        if gi not in by_group:
            by_group[gi] = new_var(prob, f"w{gi}", 0, 1)
        wall[m] = by_group[gi]
    for (u, v), w in wall.items():
        for t in range(1, k + 1):
            if v == order[t - 1]:
                continue  # the move into the t-th place raises the label to t
            rise = x[t, v] - x[t, u]
            if isinstance(rise, int) and isinstance(w, int):
                if rise > w:
                    return "infeasible", [], 0.0, None, None
                continue
            prob += w >= rise

    def in_region(r: int, s: str):
        upper_part = x[r, s] if r >= 1 else 1
        return upper_part - (x[r + 1, s] if r < k else 0)

    for r in range(k + 1):
        source = visits.start if r == 0 else order[r - 1]
        sinks = {order[r]} if r < k else set(visits.goals)

        def bounds(i: int, r=r, sinks=sinks) -> list:
            u, v = moves[i]
            out = [in_region(r, u), 1 - wall[u, v]]
            return out if v in sinks else [*out, in_region(r, v)]

        add_unit_flow(prob, f"f{r}_", moves, range(len(moves)), {source}, sinks, flow, bounds)
    return fewest_cuts(prob, by_group, groups, solver, time_limit, threads, cutoff, started)


class CutVariables:
    """The cut variable d_g ∈ [0, 1] of each cut group of a labels model, made on first use:
    ``of(k)`` is the variable of edge k's group (0 for an edge no group holds: it cannot be
    cut), ``by_group`` the variables made (for :func:`fewest_cuts`)."""

    def __init__(self, prob, group_of: dict[int, int]):
        self.prob, self.group_of = prob, group_of
        self.by_group: dict[int, object] = {}

    def of(self, k: int):
        gi = self.group_of.get(k)
        if gi is None:
            return 0
        d = self.by_group.get(gi)
        if d is None:
            d = self.by_group[gi] = new_var(self.prob, f"d{gi}", 0, 1)
        return d

    def at_least(self, k: int, rise) -> bool:
        """Edge k cut wherever the labelling rises along it (d ≥ ``rise``); False when that is
        impossible (a rise of 1 between fixed labels on an edge no group holds)."""
        d = self.of(k)
        if isinstance(rise, int) and isinstance(d, int):
            return rise <= d
        self.prob += d >= rise
        return True


def fewest_cuts(
    prob,
    cuts: dict[int, object],
    groups: Sequence[Sequence[int]],
    solver: str,
    time_limit: float | None,
    threads: int | None,
    cutoff: float | None,
    since: float,
) -> tuple[str, list[int], float, float | None]:
    """Solve a labels model for the fewest cut edges Σ |g| d_g ((4.9); ``cuts``: the variable
    of each cut group), at most ``cutoff`` of them: (status, cut groups, cut edges, the
    solver's bound on them, the model's size); the time limit counts from ``since``."""
    import pulp

    cost = pulp.lpSum(len(groups[gi]) * d for gi, d in cuts.items())
    prob += cost
    if cutoff is not None:
        prob += cost <= cutoff
    variables = prob.variables()
    binary = sum(1 for v in variables if v.cat == pulp.LpInteger)
    size = {
        "binary": binary,
        "continuous": len(variables) - binary,
        "constraints": prob.numConstraints(),
    }
    # cut edges are whole numbers: a bound within 1 of the incumbent proves it
    _, (status, bound, _, _) = run_solver(prob, solver, time_limit, 0.99, threads, since=since)
    if bound is not None:
        bound = -bound  # solver_status flips the bound back for a maximization
    if status not in ("optimal", "feasible"):
        return status, [], 0.0, bound, size
    chosen = sorted(gi for gi, d in cuts.items() if d.value() > 0.5)
    return status, chosen, float(sum(len(groups[gi]) for gi in chosen)), bound, size
