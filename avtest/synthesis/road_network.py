"""A transition system from a SUMO road network, and its route tests (Secs. 4.1–4.7 on roads).

States are the vehicle edges of the network (internal junction edges and the tester's park
edges excluded), transitions the connections between them (Def. 2.3; every state keeps its stay
move, Def. 4.1), labels the edge parameter ``avtest.labels`` (space-separated propositions), the
goal edge is a sink carrying ``goal`` and the start edge is the initial state. The test harness H
(Def. 4.2) is every connection, unless some edges carry ``avtest.closable="true"``: then it is the
connections into those edges (the streets road works may close).

:func:`synthesize` runs Algorithm 4.1 (MILP-STATIC / MILP-REACTIVE, Sec. 4.5) or Algorithm 4.2
(MILP-AGENT + GR(1), Sec. 4.7) on it, certifies the cuts by graph search alone
(:func:`avtest.synthesis.certificate.certify`) and returns π_test (4.18).

The tester agent of Sec. 4.7 (:func:`edge_tester`) is a vehicle that drives on the network's
connections: its places are the ``avtest.park`` edges (a loop that only the tester's vehicle
class may use: the SUT never enters it) and the system's edges it can cross between two park
edges; its moves are the connections between its places (and the stay move), so one move puts
its front onto the next edge of its loop. It blocks a connection (s, t) by being on t. A move
is realizable within one system move (the car's ~4.7 s along a 65.6 m grid edge) because the
tester waits at the end of its edge, at the junction its next edge leaves, and every park edge
is short (< LONG_EDGE): from a stand the next edge begins a junction away, and a park edge it
has just entered it crosses in time. A longer place (the shared n23_n33) takes it two system
moves to cross, so :func:`synthesize` refuses an agent strategy that, on any play it allows,
leaves a long place at the turn after it entered it (:func:`quick_exits`; none on the grid:
it holds n23_n33 until both zones are seen). The grounding (:mod:`avtest.sim.sumo.route`)
checks every move against the car's time in SUMO.
"""

from __future__ import annotations

import functools
import random
import time
from collections import deque
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from avtest.errors import SimulationError, SpecError
from avtest.synthesis.agent import AgentResult, TesterAgent, solve_agent
from avtest.synthesis.certified import solve_certified
from avtest.synthesis.product import ProductGraphs, build_product_graphs
from avtest.synthesis.strategy import Strategy, strategy_from_result
from avtest.synthesis.transition_system import TransitionSystem, from_transitions

__all__ = [
    "RouteNetwork",
    "read_route_network",
    "route_system",
    "edge_tester",
    "RouteStrategy",
    "synthesize",
    "quick_exits",
    "LONG_EDGE",
    "shortest_route",
    "MODES",
    "PHI_SYS",
    "PHI_TEST",
]

LABELS_PARAM = "avtest.labels"
PARK_PARAM = "avtest.park"
CLOSABLE_PARAM = "avtest.closable"
PHI_SYS = "F goal"  # the system's objective (Def. 4.3): reach the goal edge
PHI_TEST = "F school_zone & F work_zone"  # the test objective: see both zones
MODES = ("static", "reactive", "agent")
# a place at least this long (m) takes the tester two system moves to cross (module docstring)
LONG_EDGE = 40.0


@dataclass(frozen=True)
class RouteNetwork:
    """What the route tests need of a SUMO network: edges, connections, labels, places."""

    edges: tuple[str, ...]  # vehicle edges, internal ones excluded (park spurs included)
    connections: frozenset[tuple[str, str]]  # (from edge, to edge)
    labels: dict[str, frozenset[str]]
    park: tuple[str, ...]
    closable: frozenset[str]  # edges marked avtest.closable: their incoming connections form H
    lengths: dict[str, float]
    nodes: dict[str, tuple[str, str]]  # edge -> (from junction, to junction)
    shapes: dict[str, tuple[tuple[float, float], ...]] = field(default_factory=dict)
    lane_counts: dict[str, int] = field(default_factory=dict)


@functools.lru_cache(maxsize=8)
def read_route_network(net_file: Path) -> RouteNetwork:
    """Edges, connections and ``avtest.*`` parameters of a .net.xml (sumolib)."""
    import sumolib

    try:
        net = sumolib.net.readNet(str(net_file), withInternal=False)
    except Exception as e:
        raise SimulationError(f"cannot read network {net_file}: {e}") from None
    edges, labels, park, closable, lengths, nodes, shapes, lanes = [], {}, [], set(), {}, {}, {}, {}
    conns = set()
    for e in sorted(net.getEdges(withInternal=False), key=lambda e: e.getID()):
        eid = e.getID()
        if eid.startswith(":"):
            continue
        edges.append(eid)
        params = e.getParams() if hasattr(e, "getParams") else {}
        labels[eid] = frozenset(str(params.get(LABELS_PARAM, "")).split())
        if str(params.get(PARK_PARAM, "false")).lower() == "true":
            park.append(eid)
        if str(params.get(CLOSABLE_PARAM, "false")).lower() == "true":
            closable.add(eid)
        lengths[eid] = float(e.getLength())
        nodes[eid] = (e.getFromNode().getID(), e.getToNode().getID())
        shapes[eid] = tuple((float(x), float(y)) for x, y in e.getShape())
        lanes[eid] = len(e.getLanes())
        for to in e.getOutgoing():
            conns.add((eid, to.getID()))
    return RouteNetwork(
        tuple(edges),
        frozenset(conns),
        labels,
        tuple(park),
        frozenset(closable),
        lengths,
        nodes,
        shapes,
        lanes,
    )


def route_system(
    net: RouteNetwork, start: str, goal: str, harness: set[tuple[str, str]] | None = None
) -> TransitionSystem:
    """T of the network (Defs. 2.3, 4.1, 4.2): edges, connections, labels, start, goal sink, H.

    ``harness`` defaults to the connections into the closable edges, or all when none is marked.
    """
    states = [e for e in net.edges if e not in net.park]
    for name, e in (("start", start), ("goal", goal)):
        if e not in states:
            raise SpecError(f"route system: {name} edge {e!r} is not a vehicle edge of the network")
    index = set(states)
    trans = sorted((a, b) for a, b in net.connections if a in index and b in index)
    if harness is None:
        harness = {
            (a, b) for a, b in trans if a != goal and (not net.closable or b in net.closable)
        }
    labels = {e: net.labels.get(e, frozenset()) for e in states}
    ts = from_transitions(states, trans, start, labels, goals=[goal], harness=harness)
    # only the goal edge is a goal: a dead end elsewhere would be a sink that is not one
    return replace(ts, goal_states=frozenset([goal]), _succ={})


def edge_tester(ts: TransitionSystem, net: RouteNetwork, block_budget: int = 1) -> TesterAgent:
    """T_tester of Sec. 4.7 over edges: the park edges and the system's edges (not its start or
    goal) entered from a park edge and left into one; moves along the network's connections
    between them (one edge per system move, see the module docstring); it starts on the park
    edges that lead into a system edge (it waits there at the junction). Cuts into edges it
    cannot stand on form the static area (4.20): road works. See
    :func:`avtest.synthesis.agent.tester_on_grid` for the grid version."""
    if not net.park:
        raise SpecError("tester: the network has no park edge (avtest.park) for the tester")
    park = set(net.park)
    into = {b for a, b in net.connections if a in park and b not in park}
    out_of = {a for a, b in net.connections if b in park and a not in park}
    shared = [e for e in ts.states if e in into & out_of and e != ts.initial and e not in ts.goals]
    places = shared + list(net.park)
    index = set(places)
    moves = {(a, b) for a, b in net.connections if a in index and b in index and a != b}
    start = tuple(p for p in net.park if any((p, e) in moves for e in shared))
    if not start:
        raise SpecError("tester: no park edge leads into an edge of the system")
    return TesterAgent(tuple(places), frozenset(moves), start, tuple(net.park), None, block_budget)


@dataclass
class RouteStrategy:
    """π_test for one mode: the static/reactive obstacles or the tester's GR(1) strategy."""

    mode: str
    ts: TransitionSystem
    pg: ProductGraphs
    strategy: Strategy
    agent: AgentResult | None
    certificate: dict
    summary: dict

    def tester_start(self) -> tuple[dict, int]:
        """The tester's first valuation and memory (agent mode)."""
        assert self.agent is not None
        return self.agent.strategy.initial({"node": self.pg.source})

    def tester_move(self, state: dict, node: int, memory: int) -> tuple[dict, int]:
        """The tester's next place when the system moved to node (s, q) of G (agent mode)."""
        assert self.agent is not None
        return self.agent.strategy.move(state, {"node": node}, memory)


def quick_exits(
    agent: AgentResult, lengths: dict[str, float], long_edge: float = LONG_EDGE
) -> list[tuple[str, str]]:
    """The moves (place, next place) of the agent's strategy, on any play it allows, out of a
    place at least ``long_edge`` long that it entered at the turn before (not drivable within
    one system move: see the module docstring)."""
    game, strategy = agent.game.game, agent.strategy
    start, memory = strategy.initial({"node": agent.game.pg.source})
    seen: set[tuple[int, int, bool]] = set()
    queue = deque([(start, memory, False)])
    found: set[tuple[str, str]] = set()
    while queue:
        st, mem, entered = queue.popleft()
        key = (game.index(st), mem, entered)
        if key in seen:
            continue
        seen.add(key)
        s = key[0]
        for i in game.half_x[game.half_start[s] : game.half_start[s + 1]]:
            x = game.xs[int(i)]
            y, nxt_mem = strategy.move(st, x, mem)
            here, there = st["tester"], y["tester"]
            if entered and there != here:
                found.add((here, there))
            moved_in = there != here and lengths.get(there, 0.0) >= long_edge
            queue.append(({**x, **y}, nxt_mem, moved_in))
    return sorted(found)


@functools.lru_cache(maxsize=16)
def synthesize(
    net_file: Path,
    start: str,
    goal: str,
    mode: str,
    phi_sys: str = PHI_SYS,
    phi_test: str = PHI_TEST,
    max_excluded: int = 50,
) -> RouteStrategy:
    """Algorithm 4.1 (static, reactive) or 4.2 (agent) on the network's route system, certified.

    Raises SimulationError when no certified strategy is found (after ``max_excluded`` cut sets
    with a dead end, or when the agent's Algorithm 4.2 gives up)."""
    if mode not in MODES:
        raise SpecError(f"unknown route mode {mode!r}: use {', '.join(MODES)}")
    t0 = time.perf_counter()
    net = read_route_network(net_file)
    ts = route_system(net, start, goal)
    pg = build_product_graphs(ts, phi_sys, phi_test)
    t_graph = time.perf_counter() - t0
    agent_result = None
    excluded: list[list[int]] = []
    times: dict[str, float] = {"graphs": round(t_graph, 4)}
    if mode == "agent":
        agent = edge_tester(ts, net)
        agent_result = solve_agent(pg, agent)
        too_soon = quick_exits(agent_result, net.lengths)
        if too_soon:
            raise SimulationError(
                "route strategy: the tester would leave a long place the turn after entering"
                f" it (not drivable in one system move): {too_soon}"
            )
        res = agent_result.flow
        cert = agent_result.certificate
        times.update({k: round(v, 4) for k, v in agent_result.times.items()})
        # the agent's reactive obstacles are realized by the tester; static ones by closures
        strategy = Strategy(
            pg.b_pi,
            dict(agent_result.game.reactive),
            frozenset(res.static_obstacles),
            dict(ts.labels),
        )
    else:
        # no new dead ends are guaranteed only for bidirectional systems (Sec. 4.2), and a road
        # network without U-turns is not one: solve_certified excludes such cut sets (c15)
        answer = solve_certified(pg, mode, max_excluded=max_excluded)
        res, cert, excluded = answer.result, answer.certificate, answer.excluded
        t_opt, t_cert = answer.solve_seconds, answer.certificate_seconds
        times["opt"] = round(t_opt, 4)
        times["certificate"] = round(t_cert, 4)
        strategy = strategy_from_result(pg, res)
    if not cert.holds:
        raise SimulationError("route strategy: the certificate fails: " + "; ".join(cert.problems))
    seconds = time.perf_counter() - t0
    names = [f"q{i}" for i in range(pg.b_pi.n_states)]
    summary = {
        "name": "agent (MILP-AGENT + GR(1))" if mode == "agent" else f"flow (MILP-{mode.upper()})",
        "kind": "agent" if mode == "agent" else "flow",
        "mode": mode,
        "phi_sys": phi_sys,
        "phi_test": phi_test,
        "sizes": pg.sizes(),
        "model": dict(res.model),
        "flow": res.flow,
        "status": res.status,
        "solver": res.solver,
        "n_cuts": len(res.cuts),
        "excluded_dead_end_cut_sets": len(excluded),
        "static_obstacles": [list(t) for t in sorted(res.static_obstacles)],
        "reactive_map": strategy.to_json(names)["reactive_map"],
        "times": times,
        "synthesis_seconds": round(seconds, 4),
        "certificate": cert.to_json(),
    }
    if agent_result is not None:
        summary["agent"] = {
            "places": len(agent_result.game.agent.places),
            "park": list(agent_result.game.agent.park),
            "excluded_cut_sets": agent_result.n_excluded,
            "long_edge_m": LONG_EDGE,
            "quick_exits": 0,  # checked above: synthesis refuses a strategy with any
            "game_states": int(agent_result.game.game.n_states)
            if hasattr(agent_result.game.game, "n_states")
            else None,
        }
    return RouteStrategy(mode, ts, pg, strategy, agent_result, cert.to_json(), summary)


def shortest_route(
    ts: TransitionSystem,
    here: str,
    goal: str,
    closed: set[tuple[str, str]] | frozenset[tuple[str, str]],
    avoid: set[str] | frozenset[str] = frozenset(),
    rng: random.Random | None = None,
    weights: dict[tuple[str, str], float] | None = None,
) -> list[str] | None:
    """The fewest-connections route here → goal on T minus ``closed`` moves and ``avoid`` edges
    (ties broken by ``weights``, small per-connection perturbations); None when there is none."""
    import heapq

    best = {here: 0.0}
    prev: dict[str, str] = {}
    heap = [(0.0, here)]
    while heap:
        d, u = heapq.heappop(heap)
        if d > best.get(u, float("inf")):
            continue
        if u == goal:
            break
        for v in ts.successors(u):
            if v == u or (u, v) in closed or v in avoid:
                continue
            nd = d + 1.0 + (weights or {}).get((u, v), 0.0)
            if nd < best.get(v, float("inf")):
                best[v] = nd
                prev[v] = u
                heapq.heappush(heap, (nd, v))
    if goal not in best:
        return None
    path = [goal]
    while path[-1] != here:
        path.append(prev[path[-1]])
    return path[::-1]


def tie_weights(ts: TransitionSystem, seed: int) -> dict[tuple[str, str], float]:
    """Per-connection perturbations below 1/|E|: the seed picks one of the equal routes."""
    rng = random.Random(seed)
    eps = 1.0 / (len(ts.transitions) + 1)
    return {tr: rng.random() * eps for tr in sorted(ts.transitions)}


def reachable_edges(ts: TransitionSystem, start: str) -> set[str]:
    """Edges reachable from start (for checks)."""
    seen, q = {start}, deque([start])
    while q:
        u = q.popleft()
        for v in ts.successors(u):
            if v not in seen:
                seen.add(v)
                q.append(v)
    return seen


def describe(ts: TransitionSystem) -> dict[str, Any]:
    """Sizes and labels of a route system (for logs)."""
    n, m = ts.size
    return {
        "states": n,
        "transitions": m,
        "harness": len(ts.harness),
        "labelled": {s: sorted(ts.label(s)) for s in ts.states if ts.label(s)},
    }
