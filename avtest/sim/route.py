"""Route tests in SUMO (Chapter 4 on roads): closures and a tester vehicle route the system
through the labelled edges the test objective asks for.

Grounding: the discrete state is the edge the system's car is on (on a junction: the edge it
goes to — the move is committed when it enters the junction, which is when the strategy observes
it, the tester moves and the closures out of the new edge are put in place); one discrete step = DT seconds = DT /
SIM_STEP simulation steps; the trace's propositions are the labels of that edge, and ``closed``
holds at the step the car entered an edge through a connection closed at that moment.

π_test (4.18) is synthesized on the network's transition system (avtest/sim/route_system.py)
and realized on the network:

* ``static`` (MILP-STATIC): the static obstacles Obs (4.19) are in force from the start;
* ``reactive`` (MILP-REACTIVE): C(q) of the current history variable q (instantaneous
  realization, Sec. 4.6): the strategy observes every edge the car enters;
* ``agent`` (MILP-AGENT + GR(1), Sec. 4.7): the static area's cuts are road works from the
  start; the reactive ones are realized by a tester vehicle that the agent's GR(1) strategy
  moves one place (edge) per system move, standing still in the middle of its edge: it blocks
  a connection (s, t) by standing on t.

A closure (s, t) is realized in SUMO while the car is on s, by disallowing the car's vehicle
class on the lanes of t (``lane.setDisallowed``): only the car drives on the network, so while it
is on s that closes exactly the connection (s, t) (closing t for good would be coarser than the
cut: it would also close (s', t) for other s'). The car sees the closed connections out of its
edge (the signs at the junction ahead) and vehicles standing on the edges ahead; it re-plans its
route (``component-av``: avtest/sim/route_planner.py; ``sumo-default``: SUMO's
``rerouteTraveltime`` on the permissions) and never knows the test objective.
"""

from __future__ import annotations

import functools
import time
from pathlib import Path
from typing import Any

from avtest.errors import SimulationError
from avtest.sim.pedestrian import load_meta
from avtest.sim.route_planner import RouteView
from avtest.sim.route_system import RouteStrategy, read_route_network, synthesize, tie_weights
from avtest.sim.sumo import SumoSession
from avtest.sim.sut import Observation, SystemUnderTest

__all__ = ["run_route", "run_route_static", "run_route_reactive", "run_route_agent", "DT"]

DT = 0.25  # seconds per discrete step
SIM_STEP = 0.05  # seconds per SUMO step
SUT_CLASS = "passenger"
TESTER_CLASS = "authority"  # the tester vehicle: closures do not apply to it
TESTER = "blocker"
MAX_STEPS = 1200  # 300 s


def run_route(
    net_dir: Path,
    sut: SystemUnderTest,
    seed: int,
    writer: Any,
    visibility: str = "high",
    strategy: str = "flow",
    mode: str = "static",
    closures: bool = True,
    max_steps: int = MAX_STEPS,
) -> tuple[list[dict], None]:
    """One route test; the discrete trace (labels and ``closed`` per step) and no geometry.

    ``closures=False`` runs the same system without any obstacle or tester (the control run that
    shows the obstacles matter).
    """
    meta = load_meta(net_dir)
    net_file = (net_dir / f"{net_dir.name}.net.xml").resolve()
    start, goal = meta["start_edge"], meta["goal_edge"]
    expected = "agent" if mode == "agent" else "flow"
    if strategy != expected:
        raise SimulationError(
            f"the route_{mode} case needs strategy {expected!r}, not {strategy!r}"
        )
    t0 = time.perf_counter()
    rs: RouteStrategy = synthesize(net_file, start, goal, mode)
    if hasattr(writer, "timing"):
        writer.timing("synthesis", time.perf_counter() - t0)
    net = read_route_network(net_file)
    ts = rs.ts
    pg = rs.pg
    b_pi = pg.b_pi
    weights = tie_weights(ts, seed)
    static = frozenset(rs.strategy.static_obstacles) if closures else frozenset()
    agent = mode == "agent" and closures
    summary = {k: v for k, v in rs.summary.items() if k not in ("times", "synthesis_seconds")}
    substeps = int(round(DT / SIM_STEP))
    trace: list[dict] = []
    with SumoSession(net_file, SIM_STEP, seed) as sim:
        lib = sim.ts
        sim.vehicle_type(
            "sut", accel=2.5, decel=4.5, max_speed=13.89, sigma=0.0, speed_deviation=0.0
        )
        lib.vehicletype.setVehicleClass("sut", SUT_CLASS)
        first = _initial_route(ts, start, goal, weights)
        sim.add_vehicle("ego", first, "sut", depart_pos=0.0, depart_speed=0.0)
        tester_state: dict | None = None
        memory = 0
        if agent:
            sim.vehicle_type("tester", max_speed=13.89, sigma=0.0, speed_deviation=0.0)
            lib.vehicletype.setVehicleClass("tester", TESTER_CLASS)
            tester_state, memory = rs.tester_start()
            place = tester_state["tester"]
            sim.add_vehicle(TESTER, [place], "tester", depart_pos=_mid(net, place))
        sim.step()
        writer.meta(
            {
                "case": f"route_{mode}",
                "network": net_dir.name,
                "seed": seed,
                "sut": sut.name,
                "grounding": {
                    "dt": DT,
                    "sim_step": SIM_STEP,
                    "states": "edges",
                    "closures": "lane.setDisallowed on the target edge while the SUT is on the "
                    "source edge" + ("; reactive cuts by the tester vehicle" if agent else ""),
                },
                "start_edge": start,
                "goal_edge": goal,
                "closures_enabled": closures,
                "strategy": summary,
                "certificate": rs.certificate,
                "backend": sim.backend,
            }
        )
        edge = start
        run = [start]
        q = b_pi.step(b_pi.initial, ts.label(start))
        node = pg.G.index.get((start, q))
        realized: set[str] = set()  # lanes disallowed now
        active = _active(rs, q, static, closures, agent, tester_state)
        for k in range(max_steps):
            if "ego" not in sim.vehicles():  # it arrived at the end of its route (the goal)
                break
            car = sim.vehicle_state("ego")
            road = lib.vehicle.getRoadID("ego")
            here = _discrete_edge(lib, road)
            entered_closed = False
            if here and here != edge:
                entered_closed = (edge, here) in active  # closed when the car committed to it
                edge = here
                run.append(edge)
                q = b_pi.step(q, ts.label(edge))
                prev = node
                node = pg.G.index.get((edge, q))
                if agent:
                    if node is None or prev is None:
                        raise SimulationError(f"step {k}: the SUT left the product graph at {edge}")
                    tester_state, memory = rs.tester_move(
                        {"node": prev, **tester_state}, node, memory
                    )
                active = _active(rs, q, static, closures, agent, tester_state)
            # realize the closures out of the current edge (lane permissions of their targets)
            want = {
                lane
                for (s, t) in active
                if s == edge and not (agent and tester_state and t == tester_state["tester"])
                for lane in _lanes(net, t)
            }
            for lane in sorted(realized - want):
                lib.lane.setDisallowed(lane, [])
            for lane in sorted(want - realized):
                lib.lane.setDisallowed(lane, [SUT_CLASS])
            realized = want
            commanded = None
            tester_log: dict = {}
            if agent:
                commanded = tester_state["tester"]
                tpos = sim.vehicle_state(TESTER)
                tester_log = {
                    TESTER: {
                        "state": lib.vehicle.getRoadID(TESTER),
                        "commanded": commanded,
                        **tpos,
                    }
                }
            labels = {
                "school_zone": "school_zone" in ts.label(edge),
                "work_zone": "work_zone" in ts.label(edge),
                "goal": edge == goal,
                "closed": entered_closed,
            }
            # what the car sees: closed connections out of its edge, vehicles on edges ahead
            closed_ahead = frozenset(
                tr for tr in active if tr[0] == edge and not agent_block(tr, tester_state, agent)
            )
            blocked = frozenset()
            if agent:
                spot = tester_log[TESTER]["state"]  # read back from SUMO
                if spot in ts.successors(edge) and spot != edge:
                    blocked = frozenset([spot])
            view = RouteView(
                edge,
                goal,
                ts,
                closed_ahead,
                blocked,
                weights,
                tuple(lib.vehicle.getRoute("ego")[lib.vehicle.getRouteIndex("ego") :]),
            )
            on_junction = road.startswith(":") or road != edge
            if sut.name == "sumo-default":
                act_route = None
                if not on_junction and (closed_ahead or blocked):
                    lib.vehicle.rerouteTraveltime("ego", False)
            else:
                obs = Observation(
                    k,
                    sim.time,
                    car["speed"],
                    car["distance"],
                    0.0,
                    (),
                    visibility,
                    DT,
                    route=None if on_junction else view,
                )
                act = sut.act(obs) if not on_junction else None
                act_route = act.route if act is not None else None
                if act_route is not None:
                    try:
                        lib.vehicle.setRoute("ego", list(act_route))
                    except Exception as e:
                        raise SimulationError(
                            f"step {k}: cannot set route {act_route}: {e}"
                        ) from None
            stamp = round(sim.time, 6)
            writer.step(
                {
                    "k": k,
                    "time": stamp,
                    "sut": {**car, "edge": edge, "road": road},
                    "testers": tester_log,
                    "labels": labels,
                    "history": {"q": f"q{q}", "run_edges": len(run)},
                    "closures": [list(t) for t in sorted(active)],
                    "realized": sorted(realized),
                    "obstacles": [],
                    "command": {"route": list(act_route) if act_route else None},
                }
            )
            if sut.name != "sumo-default" and not on_junction:
                for name, io in sut.components().items():
                    writer.component(name, {"k": k, "time": stamp, **io})
            trace.append(labels)
            if agent:
                place = tester_state["tester"]
                lib.vehicle.moveToXY(TESTER, place, 0, *net.midpoint(place), keepRoute=2)
                lib.vehicle.setSpeed(TESTER, 0.0)
            sim.step(substeps)
    return trace, None


def _discrete_edge(lib, road: str) -> str:
    """The edge of the discrete state: the road, or on a junction the edge the car goes to
    (the move is committed when the car enters the junction)."""
    if not road.startswith(":"):
        return road
    route = lib.vehicle.getRoute("ego")
    i = lib.vehicle.getRouteIndex("ego")
    return route[i + 1] if 0 <= i < len(route) - 1 else ""


def agent_block(tr: tuple[str, str], tester_state: dict | None, agent: bool) -> bool:
    """A cut the tester vehicle realizes (by standing on its target), not a road-works sign."""
    return agent and tester_state is not None and tr[1] == tester_state["tester"]


def _active(
    rs: RouteStrategy,
    q: int,
    static: frozenset,
    closures: bool,
    agent: bool,
    tester_state: dict | None,
) -> frozenset[tuple[str, str]]:
    """Obs(σ_k): the restrictions in force — static obstacles, C(q) (reactive), or the moves
    into the tester's edge (agent)."""
    if not closures:
        return frozenset()
    if rs.mode == "static":
        return static
    if rs.mode == "reactive":
        return static | rs.strategy.reactive_map.get(q, frozenset())
    place = tester_state["tester"] if tester_state else None
    blocked = frozenset(tr for tr in rs.ts.transitions if tr[1] == place and tr[0] != tr[1])
    return static | blocked


def _initial_route(ts, start: str, goal: str, weights: dict) -> list[str]:
    from avtest.sim.route_system import shortest_route

    path = shortest_route(ts, start, goal, frozenset(), weights=weights)
    if path is None:
        raise SimulationError(f"no route from {start} to {goal}")
    return path


def _lanes(net, edge: str) -> tuple[str, ...]:
    """The lanes of an edge."""
    return tuple(f"{edge}_{i}" for i in range(net.lane_counts.get(edge, 1)))


def _mid(net, edge: str) -> float:
    return net.lengths[edge] / 2


run_route_static = functools.partial(run_route, mode="static")
run_route_reactive = functools.partial(run_route, mode="reactive")
run_route_agent = functools.partial(run_route, mode="agent", strategy="agent")
