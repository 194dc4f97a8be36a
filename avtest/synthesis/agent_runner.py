"""The discrete runner with a test agent (Sec. 4.7, 4.9): system and agent move in turns.

Each round the system moves (or stays), then the agent answers with its GR(1) strategy. The
system knows its model and objective (G_sys), not the test objective, and sees where the agent
stands. Two correct systems:

* ``random``: half of the time a uniformly random move after which its goal is still reachable,
  otherwise a shortest-path move; both avoid the static obstacles and the moves it has found
  blocked by the agent (it remembers them, and forgets all but the current ones when what it
  remembers cuts it off from its goal: blocks depend on the test's history, which it cannot see);
* ``gr1``: a GR(1) controller for □◇ goal on G_sys, re-synthesized with the blocked moves it has
  seen whenever the agent blocks its next move (as in Exp. 4.11); when the moves it remembers cut
  it off from its goal, it forgets all but the current ones.

Every system turn is checked: the agent never stands on the system (g5, a5), it blocks exactly
the moves of R(q) from the system's state (g6, g7), and at the end the test objective was observed
and the system reached its goal (monitors of :mod:`avtest.logic.monitor` on the trace).
"""

from __future__ import annotations

import random
from collections import deque
from dataclasses import dataclass, field

from avtest.errors import SynthesisError
from avtest.logic.monitor import evaluate
from avtest.synthesis.agent import AgentResult
from avtest.synthesis.gr1 import GR1Game, solve_gr1

AGENT_SYSTEMS = ("random", "gr1")


@dataclass
class AgentRun:
    """One discrete test with the agent, and the checks of every system turn."""

    trace: list[str]
    testers: list[str]
    histories: list[int]
    collisions: list[int] = field(default_factory=list)
    missed_cuts: list[int] = field(default_factory=list)  # steps where (g6) did not hold
    extra_blocks: list[int] = field(default_factory=list)  # steps where (g7) did not hold
    test_objective_observed: bool = False
    goal_reached: bool = False
    system_objective_met: bool = False
    stuck: bool = False
    steps: int = 0
    resyntheses: int = 0

    @property
    def ok(self) -> bool:
        """Every check holds."""
        return (
            not self.collisions
            and not self.missed_cuts
            and not self.extra_blocks
            and self.test_objective_observed
            and self.goal_reached
            and self.system_objective_met
            and not self.stuck
        )

    def problems(self) -> list[str]:
        """What failed, in words."""
        out = []
        if self.collisions:
            out.append(f"agent and system on the same place at steps {self.collisions[:5]}")
        if self.missed_cuts:
            out.append(f"a move of R(q) was left open at steps {self.missed_cuts[:5]}")
        if self.extra_blocks:
            out.append(f"a move outside R(q) was blocked at steps {self.extra_blocks[:5]}")
        if not self.test_objective_observed:
            out.append("test objective not observed")
        if not self.goal_reached:
            out.append("goal not reached" + (" (stuck)" if self.stuck else ""))
        elif not self.system_objective_met:
            out.append("system objective violated")
        return out

    def to_json(self) -> dict:
        """The run as plain data."""
        return {
            "trace": self.trace,
            "testers": self.testers,
            "histories": self.histories,
            "ok": self.ok,
            "problems": self.problems(),
            "steps": self.steps,
            "resyntheses": self.resyntheses,
        }


class _Gr1System:
    """The system's own GR(1) controller, re-synthesized with the moves it found blocked."""

    def __init__(self, result: AgentResult):
        self.pg = result.game.pg
        self.obstacles = result.game.obstacles
        self.known: frozenset[tuple[str, str]] = frozenset()
        self.cache: dict[tuple[int, frozenset], object] = {}
        self.resyntheses = 0

    def _controller(self, start: int, blocked: frozenset[tuple[str, str]]):
        key = (start, blocked)
        if key not in self.cache:
            Gs = self.pg.G_sys
            closed = self.obstacles | blocked
            succ: list[list[int]] = [[u] for u in range(len(Gs.nodes))]
            for u, v in Gs.edges:
                if (Gs.nodes[u][0], Gs.nodes[v][0]) not in closed:
                    succ[u].append(v)
            goal = self.pg.T_sys
            game = GR1Game(
                {},
                {"n": list(range(len(Gs.nodes)))},
                sys_init=lambda x, y: y["n"] == start,
                sys_next=lambda st, x: ({"n": v} for v in succ[st["n"]]),
                sys_justice=[lambda st: st["n"] in goal],
            )
            sol = solve_gr1(game)
            self.cache[key] = sol.strategy() if sol.realizable else None
        return self.cache[key]

    def move(self, here: int, tester: str) -> int:
        ts, Gs = self.pg.ts, self.pg.G_sys
        s = Gs.nodes[here][0]
        strategy = self._controller(here, self.known)
        if strategy is not None:
            nxt = strategy.move({"n": here}, {}, 0)[0]["n"]
            if nxt == here or ts.position(Gs.nodes[nxt][0]) != tester:
                return nxt
        # blocked: re-synthesize knowing the moves the agent blocks now
        self.resyntheses += 1
        now = frozenset((s, t) for t in ts.successors(s) if t != s and ts.position(t) == tester)
        self.known = self.known | now
        strategy = self._controller(here, self.known)
        if strategy is None:
            self.known = now
            strategy = self._controller(here, self.known)
        if strategy is None:
            return here  # every way is blocked for now: wait
        return strategy.move({"n": here}, {}, 0)[0]["n"]


def _dist_to_goal(pg, blocked: frozenset[tuple[str, str]]) -> dict[int, int]:
    """Distance to T_sys on G_sys without the ``blocked`` moves."""
    Gs = pg.G_sys
    pred: list[list[int]] = [[] for _ in Gs.nodes]
    for u, v in Gs.edges:
        pred[v].append(u)
    d = {t: 0 for t in pg.T_sys}
    queue = deque(pg.T_sys)
    while queue:
        v = queue.popleft()
        for u in pred[v]:
            if u not in d and (Gs.nodes[u][0], Gs.nodes[v][0]) not in blocked:
                d[u] = d[v] + 1
                queue.append(u)
    return d


def run_agent_test(
    result: AgentResult, system: str = "random", seed: int = 0, max_steps: int | None = None
) -> AgentRun:
    """Simulate one test of a correct system against the agent's strategy and Obs (Thm. 4.12)."""
    if system not in AGENT_SYSTEMS:
        raise SynthesisError(f"unknown system {system!r}: use {', '.join(AGENT_SYSTEMS)}")
    ag = result.game
    pg, ts, G, Gs = ag.pg, ag.pg.ts, ag.pg.G, ag.pg.G_sys
    b_sys, b_pi = pg.b_sys, pg.b_pi
    rng = random.Random(seed)
    obstacles = ag.obstacles
    if max_steps is None:
        max_steps = 20 * len(Gs.nodes) + 50
    succ: list[list[int]] = [[u] for u in range(len(Gs.nodes))]
    for u, v in Gs.edges:
        succ[u].append(v)
    gr1 = _Gr1System(result) if system == "gr1" else None
    dist_cache: dict[frozenset, dict[int, int]] = {}

    def dist_under(blocked: frozenset[tuple[str, str]]) -> dict[int, int]:
        d = dist_cache.get(blocked)
        if d is None:
            d = dist_cache[blocked] = _dist_to_goal(pg, obstacles | blocked)
        return d

    known: frozenset[tuple[str, str]] = frozenset()  # moves the random system found blocked

    node = pg.source
    s, q = G.nodes[node]
    qs = b_sys.step(b_sys.initial, ts.letter(s))
    y, memory = result.strategy.initial({"node": node})
    run = AgentRun(trace=[s], testers=[y["tester"]], histories=[q])

    def check(step: int, s: str, q: int, place: str) -> None:
        if ts.position(s) == place:
            run.collisions.append(step)
        cut = ag.reactive.get(q, frozenset())
        for t in ts.successors(s):
            if t == s:
                continue
            blocked = ts.position(t) == place
            if (s, t) in cut and not blocked:
                run.missed_cuts.append(step)
            elif (s, t) not in cut and blocked:
                run.extra_blocks.append(step)

    check(0, s, q, y["tester"])
    while run.steps < max_steps:
        here = Gs.index[(s, qs)]
        if here in pg.T_sys:
            break
        place = y["tester"]
        if gr1 is not None:
            nxt_sys = gr1.move(here, place)
        else:
            now = frozenset(
                (s, Gs.nodes[v][0]) for v in succ[here] if ts.position(Gs.nodes[v][0]) == place
            ) - {(s, s)}
            known = known | now
            if here not in dist_under(known):
                known = now
            dist = dist_under(known)
            closed = obstacles | known
            options = [v for v in succ[here] if v in dist and (s, Gs.nodes[v][0]) not in closed]
            if not options:
                run.stuck = True
                break
            if rng.random() < 0.5:
                nxt_sys = rng.choice(options)
            else:
                best = min(dist[v] for v in options)
                nxt_sys = rng.choice([v for v in options if dist[v] == best])
        t = Gs.nodes[nxt_sys][0]
        if t != s and ((s, t) in obstacles or ts.position(t) == place):
            raise SynthesisError(f"the {system} system moved through a blocked move {s} -> {t}")
        qs = Gs.nodes[nxt_sys][1]
        q = b_pi.step(q, ts.letter(t))
        s = t
        prev, node = node, G.index.get((s, q))
        if node is None:
            raise SynthesisError(f"the {system} system left the product graph at {s}")
        y, memory = result.strategy.move({"node": prev, **y}, {"node": node}, memory)
        run.steps += 1
        run.trace.append(s)
        run.testers.append(y["tester"])
        run.histories.append(q)
        check(run.steps, s, q, y["tester"])
    letters = [ts.letter(x) for x in run.trace]
    run.goal_reached = Gs.index[(s, qs)] in pg.T_sys
    run.test_objective_observed = evaluate(pg.phi_test, letters)
    run.system_objective_met = evaluate(pg.phi_sys, letters)
    if gr1 is not None:
        run.resyntheses = gr1.resyntheses
    return run
