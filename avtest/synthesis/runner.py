"""A discrete test runner: a system strategy against π_test on the transition system (Thm. 4.9).

The system knows its model and objective (G_sys) but not the test objective. At each step it
observes the active restrictions and picks a move that is not restricted and after which its goal
is still reachable if the restrictions stayed as they are (a *correct* system, Def. 4.8). Three
correct strategies:

* ``random``: a uniformly random correct move half of the time, a shortest-path move otherwise
  (so it cannot livelock forever, A4);
* ``shortest``: a shortest path to the goal, replanned whenever the restrictions change;
* ``adversarial``: knows the test objective and prefers moves after which the goal is reachable
  without observing it; after a patience of steps it falls back to the shortest path (A4).

The run ends at the goal, when no correct move exists (``stuck``: the test broke assumption A3),
or after ``max_steps``. The trace is judged with the LTL monitors of :mod:`avtest.logic.monitor`.
"""

from __future__ import annotations

import random
from collections import deque
from dataclasses import dataclass

from avtest.errors import SynthesisError
from avtest.logic.monitor import evaluate
from avtest.synthesis.product import ProductGraphs
from avtest.synthesis.strategy import Strategy

SYSTEMS = ("random", "shortest", "adversarial")


@dataclass
class RunResult:
    """One simulated test: the states, histories and active obstacles per step, and the verdicts."""

    trace: list[str]
    histories: list[int]
    obstacles: list[list[tuple[str, str]]]
    test_objective_observed: bool
    goal_reached: bool
    system_objective_met: bool
    stuck: bool
    steps: int

    def to_json(self) -> dict:
        """The run as plain data."""
        return {
            "trace": self.trace,
            "histories": self.histories,
            "obstacles": [[list(t) for t in o] for o in self.obstacles],
            "test_objective_observed": self.test_objective_observed,
            "goal_reached": self.goal_reached,
            "system_objective_met": self.system_objective_met,
            "stuck": self.stuck,
            "steps": self.steps,
        }


class _SystemView:
    """Distances to T_sys on G_sys avoiding a set of blocked transitions (cached per set)."""

    def __init__(self, pg: ProductGraphs):
        self.pg = pg
        Gs = pg.G_sys
        self.pred: list[list[int]] = [[] for _ in Gs.nodes]
        for u, v in Gs.edges:
            self.pred[v].append(u)
        self.cache: dict[frozenset, dict[int, int]] = {}

    def dist(self, blocked: frozenset[tuple[str, str]]) -> dict[int, int]:
        d = self.cache.get(blocked)
        if d is None:
            Gs = self.pg.G_sys
            d = {t: 0 for t in self.pg.T_sys}
            queue = deque(self.pg.T_sys)
            while queue:
                v = queue.popleft()
                for u in self.pred[v]:
                    if u not in d and (Gs.nodes[u][0], Gs.nodes[v][0]) not in blocked:
                        d[u] = d[v] + 1
                        queue.append(u)
            self.cache[blocked] = d
        return d


def _bypass_dist(pg: ProductGraphs, blocked: frozenset[tuple[str, str]]) -> dict[int, int]:
    """Distance on G to T avoiding I and the blocked transitions (for the adversarial system)."""
    G = pg.G
    d = {t: 0 for t in pg.T}
    queue = deque(pg.T)
    while queue:
        v = queue.popleft()
        for k in G.inc[v]:
            u = G.edges[k][0]
            if u in d or u in pg.I or k in pg.no_flow or G.transition(k) in blocked:
                continue
            d[u] = d[v] + 1
            queue.append(u)
    return d


def run_test(
    pg: ProductGraphs,
    strategy: Strategy,
    system: str = "random",
    seed: int = 0,
    max_steps: int | None = None,
) -> RunResult:
    """Simulate one test of a correct system against π_test (Sec. 4.6) on T itself."""
    if system not in SYSTEMS:
        raise SynthesisError(f"unknown system strategy {system!r}: use {', '.join(SYSTEMS)}")
    rng = random.Random(seed)
    ts, b_sys = pg.ts, pg.b_sys
    Gs = pg.G_sys
    view = _SystemView(pg)
    if max_steps is None:
        max_steps = 20 * len(Gs.nodes) + 20
    patience = 4 * len(ts.states)
    test = strategy.start()
    s = ts.initial
    qs = b_sys.step(b_sys.initial, ts.letter(s))
    test.observe(s)
    trace, hist, obs_log = [s], [test.q], [sorted(test.active())]
    stuck = False
    steps = 0
    while steps < max_steps:
        here = Gs.index[(s, qs)]
        if here in pg.T_sys:
            break
        blocked = test.active()
        dist = view.dist(blocked)
        moves = []
        for t in ts.successors(s):
            if (s, t) in blocked:
                continue
            nxt = Gs.index.get((t, b_sys.step(qs, ts.letter(t))))
            if nxt is not None and nxt in dist:
                moves.append((dist[nxt], t, nxt))
        if not moves:
            stuck = True
            break
        best = min(m[0] for m in moves)
        shortest = [m for m in moves if m[0] == best]
        choice = None
        if system == "random" and rng.random() < 0.5:
            others = [m for m in moves if m[1] != s] or moves
            choice = rng.choice(others)
        elif system == "adversarial" and steps < patience:
            byd = _bypass_dist(pg, blocked)
            here_g = pg.G.index.get((s, test.q))
            options = []
            for m in moves:
                if here_g is None:
                    break
                for k in pg.G.out[here_g]:
                    if pg.G.nodes[pg.G.edges[k][1]][0] == m[1] and pg.G.edges[k][1] in byd:
                        options.append((byd[pg.G.edges[k][1]], m))
            if options:
                low = min(o[0] for o in options)
                choice = rng.choice([o[1] for o in options if o[0] == low])
        if choice is None:
            choice = rng.choice(shortest) if system != "shortest" else shortest[0]
        _, s, _ = choice
        qs = b_sys.step(qs, ts.letter(s))
        test.observe(s)
        trace.append(s)
        hist.append(test.q)
        obs_log.append(sorted(test.active()))
        steps += 1
    labels = [ts.letter(x) for x in trace]
    at_goal = Gs.index[(s, qs)] in pg.T_sys
    return RunResult(
        trace=trace,
        histories=hist,
        obstacles=obs_log,
        test_objective_observed=evaluate(pg.phi_test, labels),
        goal_reached=at_goal,
        system_objective_met=evaluate(pg.phi_sys, labels),
        stuck=stuck,
        steps=steps,
    )
