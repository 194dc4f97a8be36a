"""A dynamic test agent (Sec. 4.7): MILP-AGENT, the agent's GR(1) game, Algorithm 4.2.

The test agent is a transition system T_tester over places: cells it shares with the system
(S_∩ = T.S ∩ T_tester.S, by position) and *park* cells the system cannot enter. It blocks a move
of the system by standing on the move's target. Moves into places the agent can never stand on
form the static area T.E_static (4.20); a cut there is a static obstacle.

:func:`solve_agent` is Algorithm 4.2: solve MILP-AGENT (4.23) — MILP-MIXED with T.E_static,
(c10) and the objective (4.21) — take the reactive map R (4.22) of the cuts outside the static
area, build the agent's GR(1) game from (a1)–(a5) and (g1)–(g8) and solve it with our explicit
solver (:mod:`avtest.synthesis.gr1`); when it is unrealizable, exclude the cut set (c15) and solve
again, until a strategy is found or the MILP becomes infeasible.

The game is the turn-based one of the thesis with the turn variable folded into the step: one
game step is the system's turn (the environment of the game picks the next node (s', q') of G,
(a2), never onto the agent (a5), the agent standing still (g3)) followed by the agent's turn (it
picks its next place, (g2), never onto the system (g5), the system standing still (a3)). The
states of the game are the states where it is the system's turn (turn = 0), which is where (g6)
and (g7) are read: when the system is at s with history q, the agent stands on the target of
every move of R(q) from s, and on the target of no other move from s. (g8) is a tie-breaker: the
agent may stand on a *blocking* place (by default one whose occupation cuts the system's start
from every goal) for at most ``block_budget`` system turns in a row. The system's progress
assumption (a4) is the game's environment justice: the goal is reached.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

from avtest.errors import Infeasible, SpecError, SynthesisError
from avtest.synthesis.certificate import certify_result
from avtest.synthesis.certified import add_dead_ends, only_dead_ends
from avtest.synthesis.flow import FlowResult, solve_flow
from avtest.synthesis.gr1 import (
    GR1Game,
    GR1Solution,
    GR1Strategy,
    safety_counterexample,
    solve_gr1,
)
from avtest.synthesis.product import ProductGraphs
from avtest.synthesis.transition_system import TransitionSystem, cell, parse_cell

__all__ = [
    "TesterAgent",
    "AgentResult",
    "tester_on_grid",
    "static_area",
    "agent_reactive_map",
    "agent_game",
    "solve_agent",
    "MAX_EXCLUDED",
]

MAX_EXCLUDED = 500  # counterexamples (c15) before Algorithm 4.2 gives up


@dataclass(frozen=True)
class TesterAgent:
    """T_tester (Sec. 4.7): places, moves (each with a stay move), start places, park places.

    ``block``: the blocking places T.S_block of (g8) (None: computed, see :func:`blocking_places`);
    ``block_budget``: how many system turns in a row the agent may stand on one of them.
    """

    places: tuple[str, ...]
    moves: frozenset[tuple[str, str]]
    start: tuple[str, ...]
    park: tuple[str, ...]
    block: frozenset[str] | None = None
    block_budget: int = 1
    _succ: dict[str, tuple[str, ...]] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        index = set(self.places)
        for a, b in self.moves:
            if a not in index or b not in index:
                raise SpecError(f"tester: move ({a!r}, {b!r}) uses an unknown place")
        for s in self.start:
            if s not in index:
                raise SpecError(f"tester: start {s!r} is not one of its places")
        if self.block_budget < 1:
            raise SpecError(f"tester: block_budget must be at least 1, not {self.block_budget}")
        succ: dict[str, set[str]] = {p: {p} for p in self.places}
        for a, b in self.moves:
            succ[a].add(b)
        self._succ.update({p: tuple(sorted(v)) for p, v in succ.items()})

    def successors(self, place: str) -> tuple[str, ...]:
        """Places reachable in one move (the stay move included), sorted (g2)."""
        return self._succ[place]


def tester_on_grid(
    ts: TransitionSystem,
    cells: Iterable[str],
    park: Iterable[str],
    start: Iterable[str] | None = None,
    moves: str | Iterable[Sequence[str]] = "4",
    block: Iterable[str] | None = None,
    block_budget: int = 1,
) -> TesterAgent:
    """A test agent on grid cells ``"r,c"``: ``cells`` it shares with the system, ``park`` cells
    outside the system's states. ``moves``: ``"4"`` or ``"8"`` (between neighbouring places, both
    ways) or the agent's moves as directed pairs (from, to) of its places (the dynamics of
    T_tester, Sec. 4.7; staying is always a move). ``start`` defaults to the park cells (the agent
    enters the test from outside)."""
    cells, park = list(dict.fromkeys(cells)), list(dict.fromkeys(park))
    system_places = {ts.position(s) for s in ts.states}
    goals = {ts.position(g) for g in ts.goals}
    for c in cells:
        parse_cell(c)
        if c not in system_places:
            raise SpecError(f"tester: cell {c!r} is a wall or outside the grid")
        if c in goals:
            raise SpecError(f"tester: cell {c!r} is a goal of the system")
    for c in park:
        parse_cell(c)
        if c in system_places:
            raise SpecError(
                f"tester: park cell {c!r} is a cell the system can enter (park cells are not)"
            )
    if not park:
        raise SpecError("tester: needs at least one park cell (a place the system cannot enter)")
    if not cells:
        raise SpecError("tester: needs at least one cell it shares with the system")
    places = cells + [p for p in park if p not in cells]
    index = set(places)
    edges = set()
    if isinstance(moves, str):
        steps = [(-1, 0), (0, 1), (1, 0), (0, -1)]
        if moves == "8":
            steps += [(-1, -1), (-1, 1), (1, -1), (1, 1)]
        elif moves != "4":
            raise SpecError(f'tester: moves must be "4", "8" or a list of moves, not {moves!r}')
        for p in places:
            r, c = parse_cell(p)
            for dr, dc in steps:
                q = cell(r + dr, c + dc)
                if q in index:
                    edges.add((p, q))
    else:
        for move in moves:
            if isinstance(move, str) or len(move) != 2:
                raise SpecError(f"tester: a move is a pair [from, to] of places, not {move!r}")
            a, b = move
            for p in (a, b):
                if p not in index:
                    raise SpecError(f"tester: moves {a!r} -> {b!r}: {p!r} is not one of its places")
            if a != b:
                edges.add((a, b))
    start = tuple(park if start is None else start)
    for s in start:
        if s not in index:
            raise SpecError(f"tester: start {s!r} is not one of its cells or park cells")
    initial = ts.position(ts.initial)
    if initial in start and len(start) == 1:
        raise SpecError(f"tester: start {initial!r} is where the system starts")
    return TesterAgent(
        tuple(places),
        frozenset(edges),
        start,
        tuple(park),
        None if block is None else frozenset(block),
        block_budget,
    )


def static_area(ts: TransitionSystem, agent: TesterAgent) -> frozenset[tuple[str, str]]:
    """T.E_static (4.20): the moves into places the agent cannot occupy."""
    places = set(agent.places)
    return frozenset((u, v) for u, v in ts.transitions if u != v and ts.position(v) not in places)


def blocking_places(ts: TransitionSystem, agent: TesterAgent) -> frozenset[str]:
    """Default T.S_block of (g8): shared places whose occupation cuts the start from every goal."""
    if agent.block is not None:
        return agent.block
    shared = {ts.position(s) for s in ts.states} & set(agent.places)
    start = ts.initial
    goals = set(ts.goals)
    out = set()
    for p in sorted(shared):
        if p == ts.position(start):
            continue
        seen, queue = {start}, deque([start])
        found = False
        while queue and not found:
            u = queue.popleft()
            for v in ts.successors(u):
                if v in seen or ts.position(v) == p:
                    continue
                if v in goals:
                    found = True
                    break
                seen.add(v)
                queue.append(v)
        if not found:
            out.add(p)
    return frozenset(out)


def agent_reactive_map(
    pg: ProductGraphs, cuts: Iterable[int], static: frozenset[tuple[str, str]]
) -> dict[int, frozenset[tuple[str, str]]]:
    """R(q) (4.22): the cut moves of history q outside the static area."""
    G = pg.G
    out: dict[int, set[tuple[str, str]]] = {}
    for k in cuts:
        tr = G.transition(k)
        if tr not in static:
            out.setdefault(pg.history(G.edges[k][0]), set()).add(tr)
    return {q: frozenset(v) for q, v in out.items()}


@dataclass
class AgentGame:
    """The agent's GR(1) game and what its states mean."""

    game: GR1Game
    pg: ProductGraphs
    agent: TesterAgent
    obstacles: frozenset[tuple[str, str]]
    reactive: dict[int, frozenset[tuple[str, str]]]
    block: frozenset[str]
    required: dict[int, str | None]  # node of G → place (g6) demands, None: no demand
    forbidden: dict[int, frozenset[str]]  # node of G → places (g7) forbids (and the system's own)
    conflict: frozenset[int]  # nodes where (g6) demands two places at once


def agent_game(
    pg: ProductGraphs,
    agent: TesterAgent,
    reactive: dict[int, frozenset[tuple[str, str]]],
    obstacles: Iterable[tuple[str, str]] = (),
) -> AgentGame:
    """The GR(1) game of (a1)–(a5) ⇒ (g1)–(g8) for the reactive map R and static obstacles Obs.

    Environment variable ``node``: the system's state and history as a node (s, q) of G (the
    states (a2) can reach); system (agent) variables ``tester`` (its place) and ``held`` (system
    turns spent on a blocking place, for (g8)).
    """
    G, ts = pg.G, pg.ts
    obstacles = frozenset(obstacles)
    block = blocking_places(ts, agent)
    budget = agent.block_budget if block else 0
    required: dict[int, str | None] = {}
    forbidden: dict[int, frozenset[str]] = {}
    conflict = set()
    for u, (s, q) in enumerate(G.nodes):
        cut = reactive.get(q, frozenset())
        need = {ts.position(t) for (a, t) in cut if a == s}
        if len(need) > 1:
            conflict.add(u)
        required[u] = min(need) if len(need) == 1 else None
        banned = {ts.position(t) for t in ts.successors(s) if t != s and (s, t) not in cut}
        banned.add(ts.position(s))  # (g5), (a5): never on the system
        forbidden[u] = frozenset(banned - need)
    succ_nodes: list[list[int]] = []
    for u in range(len(G.nodes)):
        if u in pg.T:  # the test is over: the system rests at its goal
            succ_nodes.append([u])
            continue
        nxt = {u}
        for k in G.out[u]:
            if G.transition(k) not in obstacles:
                nxt.add(G.edges[k][1])
        succ_nodes.append(sorted(nxt))

    def allowed(u: int, place: str) -> bool:
        if u in conflict or place in forbidden[u]:
            return False
        need = required[u]
        return need is None or place == need

    def env_init(x) -> bool:  # (a1)
        return x["node"] == pg.source

    def sys_init(x, y) -> bool:  # (g1) and the invariants at time 0
        return (
            y["tester"] in agent.start
            and allowed(x["node"], y["tester"])
            and y["held"] == (1 if y["tester"] in block else 0)
        )

    def env_next(st):  # (a2), (a5), static obstacles
        u = st["node"]
        here = st["tester"]
        for v in succ_nodes[u]:
            if v == u or ts.position(G.nodes[v][0]) != here:
                yield {"node": v}

    def sys_next(st, x):  # (g2), (g3), (g5)–(g8)
        v = x["node"]
        for p in agent.successors(st["tester"]):
            if not allowed(v, p):
                continue
            if p in block:
                held = st["held"] + 1 if st["tester"] in block else 1
                if held > budget:
                    continue
            else:
                held = 0
            yield {"tester": p, "held": held}

    goal_nodes = pg.T

    game = GR1Game(
        {"node": list(range(len(G.nodes)))},
        {"tester": list(agent.places), "held": list(range(budget + 1))},
        env_init=env_init,
        sys_init=sys_init,
        env_next=env_next,
        sys_next=sys_next,
        env_justice=[lambda st: st["node"] in goal_nodes],  # (a4)
    )
    return AgentGame(
        game, pg, agent, obstacles, reactive, block, required, forbidden, frozenset(conflict)
    )


@dataclass
class AgentResult:
    """Algorithm 4.2's answer: the cuts, static obstacles, R, and the agent's strategy."""

    flow: FlowResult
    game: AgentGame
    strategy: GR1Strategy
    n_excluded: int
    times: dict[str, float]
    certificate: object

    @property
    def static_obstacles(self) -> list[tuple[str, str]]:
        """Obs (4.19): the cut moves of the static area."""
        return self.flow.static_obstacles

    def controller_table(self) -> list[dict]:
        """The agent's strategy on the states a correct system can lead it to, as a table."""
        g = self.game
        game, pg = g.game, g.pg
        names = [f"q{i}" for i in range(pg.b_pi.n_states)]
        start = self.strategy.initial({"node": pg.source})[0]
        seen = {game.index(start): start}
        queue = deque([(start, 0)])
        rows = []
        while queue:
            st, mem = queue.popleft()
            s, q = pg.G.nodes[st["node"]]
            row = {"system": s, "history": names[q], "tester": st["tester"], "next": {}}
            for x in _env_moves(game, st):
                y, m2 = self.strategy.move(st, x, mem)
                nxt = {**x, **y}
                row["next"][pg.G.nodes[x["node"]][0]] = y["tester"]
                i = game.index(nxt)
                if i not in seen:
                    seen[i] = nxt
                    queue.append((nxt, m2))
            rows.append(row)
        return rows


def one_place_at_a_time(pg: ProductGraphs, static: frozenset[tuple[str, str]]) -> list[list[int]]:
    """Per node of G, its harness edges outside the static area that lead to different places,
    when there are two or more: the agent blocks a move by standing on its target (g6), so at
    most one of those places can be blocked while the system is at that node.

    As constraints of MILP-AGENT they lose no answer: (g6) cannot hold at a node the system
    reaches with two such cuts, and a cut at a node it cannot reach removes no flow, bypass or
    system path, so dropping it gives an answer at least as good. That last step needs each cut
    decision to be a cut at that node only, so a move tied to other nodes (the same move at
    another fuel level, :func:`~avtest.synthesis.flow.cut_key`) takes no part."""
    from avtest.synthesis.cut_decisions import cut_key

    G = pg.G
    key_of = {k: cut_key(pg, k, static) for k in sorted(pg.harness_edges)}
    sources: dict[object, set[int]] = {}
    for k, key in key_of.items():
        sources.setdefault(key, set()).add(G.edges[k][0])
    by_node: dict[int, dict[str, list[int]]] = {}
    for k, key in key_of.items():
        tr = G.transition(k)
        u = G.edges[k][0]
        if tr in static or sources[key] != {u}:
            continue
        by_node.setdefault(u, {}).setdefault(pg.ts.position(tr[1]), []).append(k)
    return [
        [k for ks in places.values() for k in ks]
        for _, places in sorted(by_node.items())
        if len(places) > 1
    ]


def unrealizable_core(ag: AgentGame, solution: GR1Solution) -> frozenset[int]:
    """The nodes of G whose cut decisions make the agent's game unrealizable.

    The system's winning strategy in the game (:func:`~avtest.synthesis.gr1.safety_counterexample`:
    it drives the agent to a place where (g2)–(g8) leave no move) only visits these nodes (the
    system's states with their histories, and the nodes it moves to). What the game is at a node
    u — (g6)/(g7) through R(q) from s, and the system's moves through the static obstacles —
    depends only on the cut decisions of the harness edges out of u; so every cut set that
    decides those edges as this one does is unrealizable too, and excluding them all (the
    generalized counterexample of :func:`solve_agent`) loses no realizable answer."""
    game = ag.game
    core = {ag.pg.source}
    ny_ = len(game.ys)
    cx = safety_counterexample(solution)
    for s, xi in zip(cx.states, cx.env_moves):
        core.add(game.xs[int(s) // ny_]["node"])
        core.add(game.xs[int(xi)]["node"])
    return frozenset(core)


def _env_moves(game: GR1Game, st: dict) -> list[dict]:
    s = game.index(st)
    lo, hi = game.half_start[s], game.half_start[s + 1]
    return [game.xs[int(i)] for i in game.half_x[lo:hi]]


@dataclass(frozen=True)
class AgentRound:
    """One round of Algorithm 4.2: MILP-AGENT's answer and what became of it.

    ``flow``/``cuts``: the answer's flow and cut count; when it is ``optimal``, every later round
    optimizes over fewer cut sets, so these bound the final answer (no realizable answer has a
    higher flow, or fewer cuts at this flow). ``outcome``: ``"realizable"``,
    ``"unrealizable"`` (``core`` nodes of G generalized into a counterexample) or ``"dead ends"``
    (the certificate found states the answer traps; they are kept live from now on).
    """

    number: int
    flow: int
    cuts: int
    outcome: str
    core: int
    seconds: float
    optimal: bool = True

    def line(self) -> str:
        """One progress line: the answer, the bound it proves, what became of it, time so far."""
        what = self.outcome + (
            f" (core {self.core} nodes)" if self.outcome == "unrealizable" else ""
        )
        bound = (
            f"bound: flow <= {self.flow}, at flow {self.flow} cuts >= {self.cuts}"
            if self.optimal
            else "not proven optimal: no bound"
        )
        return (
            f"MILP-AGENT round {self.number}: flow {self.flow}, {self.cuts} cuts ({bound}): "
            f"{what}, {self.seconds:.1f} s"
        )


def solve_agent(
    pg: ProductGraphs,
    agent: TesterAgent,
    solver: str = "auto",
    time_limit: float | None = None,
    bidirectional: bool = False,
    max_excluded: int = MAX_EXCLUDED,
    progress: Callable[[AgentRound], None] | None = None,
) -> AgentResult:
    """Algorithm 4.2: MILP-AGENT, R (4.22), the GR(1) game, counterexamples (c15) until realizable.

    ``progress`` is called after every round with its :class:`AgentRound`.
    Raises Infeasible when MILP-AGENT becomes infeasible (the message gives |C_ex|), or after
    ``max_excluded`` unrealizable cut sets.
    """
    ts = pg.ts
    static = static_area(ts, agent) & ts.harness
    one_place = one_place_at_a_time(pg, static)
    excluded: list[list[int]] = []  # exact cut sets (c15)
    nogoods: list[tuple[list[int], list[int]]] = []  # generalized: (cut, uncut) edges of a core
    keep_live: dict[int, set[int]] = {}  # states answers trapped (Remark 4.3, lazily)
    t_opt = t_ctrl = t_cert = 0.0
    flow_at_most: int | None = None  # each round only adds constraints: the flow cannot grow
    started = time.perf_counter()
    rounds = 0

    def report(res: FlowResult, outcome: str, core: int = 0) -> None:
        if progress is not None:
            elapsed = time.perf_counter() - started
            progress(AgentRound(rounds, res.flow, res.n_cuts, outcome, core, elapsed, res.optimal))

    while True:
        rounds += 1
        try:
            res = solve_flow(
                pg,
                "mixed",
                static,
                bidirectional=bidirectional,
                solver=solver,
                time_limit=time_limit,
                exclude=excluded,
                nogoods=nogoods,
                state_penalty=True,
                keep_live=keep_live,
                at_most_one=one_place,
                flow_at_most=flow_at_most,
            )
        except Infeasible as e:
            n = len(excluded) + len(nogoods)
            if getattr(e, "timed_out", False):
                raise
            raise Infeasible(
                f"no test agent strategy: MILP-AGENT is infeasible after excluding {n} cut "
                f"set{'s' if n != 1 else ''} the agent cannot realize (|C_ex| = {n}); use another "
                "agent or static/reactive obstacles"
            ) from None
        t_opt += res.seconds
        if res.optimal:
            flow_at_most = res.flow
        t1 = time.perf_counter()
        cert = certify_result(pg, res)
        t_cert += time.perf_counter() - t1
        ok = cert.holds
        if ok:
            t1 = time.perf_counter()
            reactive = agent_reactive_map(pg, res.cuts, static)
            ag = agent_game(pg, agent, reactive, res.static_obstacles)
            solution = solve_gr1(ag.game)
            t_ctrl += time.perf_counter() - t1
            if solution.realizable:
                report(res, "realizable")
                res.seconds = t_opt
                return AgentResult(
                    res,
                    ag,
                    solution.strategy(),
                    len(excluded) + len(nogoods),
                    {"opt": t_opt, "controller": t_ctrl, "certificate": t_cert},
                    cert,
                )
            t1 = time.perf_counter()
            core = unrealizable_core(ag, solution)
            t_ctrl += time.perf_counter() - t1
            G = pg.G
            decided = [k for u in sorted(core) for k in G.out[u] if k in pg.harness_edges]
            cut = set(res.cuts)
            nogoods.append(([k for k in decided if k in cut], [k for k in decided if k not in cut]))
            report(res, "unrealizable", len(core))
        elif not only_dead_ends(cert):
            raise SynthesisError(
                "the certificate of the solver's answer failed: " + "; ".join(cert.problems[:3])
            )
        else:
            # the cuts trap the system somewhere: those states must keep a way to the goal
            # wherever the test can reach them (exact lazy constraints, not one cut set less)
            if add_dead_ends(keep_live, cert):
                report(res, "dead ends")
                continue
        n = len(excluded) + len(nogoods)
        if n >= max_excluded:
            raise Infeasible(
                f"no test agent strategy found after excluding {n} cut sets "
                f"(|C_ex| = {n}, the limit); use another agent or obstacles"
            )
        if not ok:
            excluded.append(list(res.cuts))
            report(res, "dead ends, excluded")
