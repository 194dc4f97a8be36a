"""Route tests in SUMO (Chapter 4 on roads): closures and a tester vehicle route the system
through the labelled edges the test objective asks for.

Grounding: the discrete state is the edge the system's car is on (on a junction: the edge it
goes to — the move is committed when it enters the junction, which is when the strategy
observes it, the tester moves and the closures out of the new edge are put in place); one
discrete step = DT seconds = DT / SIM_STEP simulation steps; the trace's propositions are the
labels of that edge, and ``closed`` holds at the step the car entered an edge through a
connection closed at that moment. While the car is on a junction the system does not act (the
step's observation is None).

π_test (4.18) is synthesized on the network's transition system
(:mod:`avtest.synthesis.road_network`, through the case's strategy factory
:func:`avtest.scenarios.route.flow_strategy`) and realized on the network, one grounding per
mode (:class:`RouteGrounding`):

* ``route_static`` (MILP-STATIC): the static obstacles Obs (4.19) are in force from the start;
* ``route_reactive`` (MILP-REACTIVE): C(q) of the current history variable q (instantaneous
  realization, Sec. 4.6): the strategy observes every edge the car enters;
* ``route_agent`` (MILP-AGENT + GR(1), Sec. 4.7): the static area's cuts are road works from
  the start; the reactive ones are realized by a tester vehicle that the agent's GR(1) strategy
  moves one place (edge) per system move along the network's connections: it blocks a
  connection (s, t) by being on t (driven by SUMO: see below).

A closure (s, t) is realized in SUMO while the car is on s, by disallowing the car's vehicle
class on the lanes of t (``lane.setDisallowed``): only the car drives on the network, so while
it is on s that closes exactly the connection (s, t) (closing t for good would be coarser than
the cut: it would also close (s', t) for other s'). The car sees the closed connections out of
its edge (the signs at the junction ahead) and vehicles standing on the edges ahead
(:class:`avtest.sim.views.RouteView`); it re-plans its route (``component-av``:
avtest/sim/route_planner.py; ``sumo-default``: SUMO's ``rerouteTraveltime`` on the
permissions, in ``apply``) and never knows the test objective.

Scenario (each seed, :func:`avtest.scenarios.route.scenario_parameters`): where the car's front
starts on the start edge (``sut_depart``), its top speed (``sut_speed``) and, when SUMO's own
driver is the SUT, its imperfection (``sigma``); the seed also breaks ties between equal routes.

The tester drives (issue 16): it is inserted once, standing at the end of its start edge, and
SUMO moves it within TESTER_MAX_SPEED, TESTER_ACCEL and TESTER_DECEL (its vehicle type; the
emergency braking is capped at TESTER_DECEL too). A commanded move extends its route to the new
edge (``changeTarget``) and moves its stop there, STOP_MARGIN before the edge's end: on every
place it drives on to wait at the junction its next edge leaves. Its places
(:func:`avtest.synthesis.road_network.edge_tester`) are the grid's tester loop (``park_*``,
``allow="authority"``: short edges out of n33 and back into n23, which the car's class may not
use) and the system's edge n23_n33 between them, its moves the connections: so the move that
blocks (park_east -> n23_n33) is a junction away (~15 m, ~3.5 s from a stand, while the car
needs >= 4.7 s along its 65.6 m edge), the moves along the loop are at most ~40 m, and
n23_n33, too long to cross within one system move, is never left at the turn after it was
entered (synthesis refuses such a strategy:
:func:`avtest.synthesis.road_network.quick_exits`). Every move is checked twice and logged
with the step: when commanded (``testers.blocker.move``: the route, the distance to the new
edge from where the tester is, ``need_s`` the least time to put its front there from its current
speed (:func:`reach_time`),
``window_s`` the car's time along its new edge at its top speed, ``in_time``), and at the car's
next commit (``testers.blocker.arrival``: whether and when its front got onto the commanded
edge); a move with no route, not in time, or not realized by the car's next junction (when the
next system move begins) is a run event.

Options: ``closures=False`` runs the same system without any obstacle or tester (the control
run that shows the obstacles matter).
"""

from __future__ import annotations

import math
import time

from avtest.errors import SimulationError
from avtest.sim.engine import Step
from avtest.sim.groundings import register
from avtest.sim.sumo.common import DT, SIM_STEP, SumoGrounding, load_meta, tester_vehicle_type
from avtest.sim.sumo.session import SumoSession
from avtest.sim.sut import Command, Observation
from avtest.sim.views import RouteView
from avtest.synthesis.road_network import (
    RouteNetwork,
    RouteStrategy,
    read_route_network,
    shortest_route,
    tie_weights,
)

__all__ = [
    "RouteGrounding",
    "RouteStaticGrounding",
    "RouteReactiveGrounding",
    "RouteAgentGrounding",
]

SUT_CLASS = "passenger"
TESTER_CLASS = "authority"  # the tester vehicle: closures do not apply to it
TESTER = "blocker"
# The tester's limits (the streets' limit, and the acceleration and braking of the other cases'
# tester cars): its vehicle type, and the realizability check of each commanded move.
TESTER_MAX_SPEED = 13.89  # m/s
TESTER_ACCEL = 2.6  # m/s²
TESTER_DECEL = 4.5  # m/s²
STOP_MARGIN = 1.0  # m: where the tester waits, before the end of its edge
ENTRY = 0.1  # m: its front is on an edge this far in
HOLD = 1e6  # s: a stop's duration (until the next command)


class RouteGrounding(SumoGrounding):
    """The grid network: the SUT's car from the start edge to the goal edge, the closures (and
    in ``agent`` mode the tester vehicle) of π_test in the given ``mode``."""

    mode: str = "static"  # "static" | "reactive" | "agent"
    network = "grid"
    max_steps = 1200  # 300 s

    def start(self, sim: SumoSession) -> dict:
        meta = load_meta(self.setup.network)
        self.start_edge, self.goal = meta["start_edge"], meta["goal_edge"]
        self.closures = bool(self.options.get("closures", True))
        t0 = time.perf_counter()
        factory = self.library_case.strategy(self.strategy_name)
        self.rs: RouteStrategy = factory(self.net_file.resolve(), self.start_edge, self.goal)
        self.synthesis_seconds = time.perf_counter() - t0
        self.net: RouteNetwork = read_route_network(self.net_file.resolve())
        self.ts = self.rs.ts
        self.weights = tie_weights(self.ts, self.setup.seed)
        self.static = frozenset(self.rs.strategy.static_obstacles) if self.closures else frozenset()
        self.agent = self.mode == "agent" and self.closures
        self._place_vehicles(sim)
        sim.step()
        b_pi = self.rs.pg.b_pi
        self.edge, self.run_edges = self.start_edge, 1
        self.q = b_pi.step(b_pi.initial, self.ts.label(self.start_edge))
        self.node = self.rs.pg.G.index.get((self.start_edge, self.q))
        self.realized: set[str] = set()  # lanes disallowed now
        self.active = self._active()
        return self._meta()

    def _place_vehicles(self, sim: SumoSession) -> None:
        """The SUT's car on its first shortest route; in agent mode the tester at its start."""
        lib = sim.ts
        self.sut_speed = float(self.scenario["sut_speed"])
        sigma = float(self.scenario["sigma"]) if self.own_driver else 0.0
        sim.vehicle_type(
            "sut", accel=2.5, decel=4.5, max_speed=self.sut_speed, sigma=sigma, speed_deviation=0.0
        )
        lib.vehicletype.setVehicleClass("sut", SUT_CLASS)
        first = shortest_route(
            self.ts, self.start_edge, self.goal, frozenset(), weights=self.weights
        )
        if first is None:
            raise SimulationError(f"no route from {self.start_edge} to {self.goal}")
        depart = float(self.scenario["sut_depart"])
        sim.add_vehicle("ego", first, "sut", depart_pos=depart, depart_speed=0.0)
        self.tester_state: dict | None = None
        self.memory = 0
        self.move: dict | None = None  # the realizability check of this step's tester move
        self.arrival: dict | None = None  # the check of the last move at the car's commit
        self.pending: dict | None = None  # the move the tester is realizing
        if self.agent:
            self._insert_tester(sim)

    def _insert_tester(self, sim: SumoSession) -> None:
        """The tester, standing at the end of its start place, waiting for commands."""
        lib = sim.ts
        tester_vehicle_type(sim, "tester", TESTER_MAX_SPEED, TESTER_ACCEL, TESTER_DECEL)
        lib.vehicletype.setVehicleClass("tester", TESTER_CLASS)
        self.tester_state, self.memory = self.rs.tester_start()
        place = self.tester_state["tester"]
        end = self.net.lengths[place] - STOP_MARGIN
        sim.add_vehicle(TESTER, [place], "tester", depart_pos=end - 0.5)
        lib.vehicle.setStop(TESTER, place, pos=end, laneIndex=0, duration=HOLD)

    def _meta(self) -> dict:
        summary = {
            k: v for k, v in self.rs.summary.items() if k not in ("times", "synthesis_seconds")
        }
        closures = "lane.setDisallowed on the target edge while the SUT is on the source edge"
        grounding = {"dt": DT, "sim_step": SIM_STEP, "states": "edges", "closures": closures}
        if self.agent:
            grounding["closures"] += "; reactive cuts by the tester vehicle"
            grounding["tester"] = {
                "realization": "driven by SUMO: route and stop commands (changeTarget, setStop "
                f"{STOP_MARGIN} m before the end of its commanded edge)",
                "drive_check": {
                    "max_speed": TESTER_MAX_SPEED,
                    "accel": TESTER_ACCEL,
                    "decel": TESTER_DECEL,
                    "route": "SUMO's changeTarget on the network's connections (vClass authority)",
                },
            }
            grounding["tester_limits"] = {
                TESTER: {
                    "max_speed": TESTER_MAX_SPEED,
                    "max_accel": TESTER_ACCEL,
                    "max_decel": TESTER_DECEL,
                }
            }
        return {
            "grounding": grounding,
            "start_edge": self.start_edge,
            "goal_edge": self.goal,
            "closures_enabled": self.closures,
            "strategy": summary,
            "certificate": self.rs.certificate,
        }

    def observe(self, sim: SumoSession, k: int) -> Step | None:
        if not sim.has_vehicle("ego"):  # it arrived at the end of its route (the goal)
            return None
        lib = sim.ts
        car = sim.vehicle_state("ego")
        road = lib.vehicle.getRoadID("ego")
        here = _discrete_edge(lib, road)
        entered_closed = False
        if here and here != self.edge:
            entered_closed = (self.edge, here) in self.active  # closed when the car committed
            self._enter(lib, here, k)
        self._realize(lib)
        testers = self._tester_log(sim)
        label = self.ts.label(self.edge)
        labels = {
            "school_zone": "school_zone" in label,
            "work_zone": "work_zone" in label,
            "goal": self.edge == self.goal,
            "closed": entered_closed,
        }
        view = self._view(lib, testers)
        on_junction = road.startswith(":") or road != self.edge
        obs = None
        if not on_junction:
            obs = Observation(
                k, sim.time, car["speed"], car["distance"], DT, self.setup.visibility, view
            )
        record = {
            "sut": {**car, "edge": self.edge, "road": road},
            "testers": testers,
            "history": {"q": f"q{self.q}", "run_edges": self.run_edges},
            "closures": [list(t) for t in sorted(self.active)],
            "realized": sorted(self.realized),
            "obstacles": [],
        }
        reroute = bool(view.closed_ahead or view.blocked_ahead)
        state = {"k": k, "on_junction": on_junction, "reroute": reroute}
        return Step(labels, obs, record, sim.time, state)

    def _enter(self, lib, edge: str, k: int) -> None:
        """The car committed to ``edge``: the history variable, the tester's move, Obs(σ_k)."""
        self.edge = edge
        self.run_edges += 1
        self.q = self.rs.pg.b_pi.step(self.q, self.ts.label(edge))
        prev, self.node = self.node, self.rs.pg.G.index.get((edge, self.q))
        if self.agent:
            if self.node is None or prev is None:
                raise SimulationError(f"step {k}: the SUT left the product graph at {edge}")
            self._check_arrival(k)
            before = self.tester_state["tester"]
            self.tester_state, self.memory = self.rs.tester_move(
                {"node": prev, **self.tester_state}, self.node, self.memory
            )
            if self.tester_state["tester"] != before:
                self.move = self._command_tester(lib, before, self.tester_state["tester"], k)
        self.active = self._active()

    def _check_arrival(self, k: int) -> None:
        """The car begins a new system move: the last commanded move must be realized."""
        if self.pending is None:
            return
        move, self.pending = self.pending, None
        self.arrival = move
        if move.get("arrived_s") is None:
            self.events.append(
                f"step {k}: tester move {move['from']} -> {move['to']} (step {move['step']})"
                " not realized by the car's next junction"
            )

    def _command_tester(self, lib, old: str, new: str, k: int) -> dict:
        """Drive the tester on to ``new`` (its route extended, its stop moved there)."""
        if lib.vehicle.isStopped(TESTER):
            lib.vehicle.resume(TESTER)
        while lib.vehicle.getStops(TESTER):  # a stop it has not reached yet
            lib.vehicle.replaceStop(TESTER, 0, "")
        try:
            lib.vehicle.changeTarget(TESTER, new)
            end = self.net.lengths[new] - STOP_MARGIN
            lib.vehicle.setStop(TESTER, new, pos=end, laneIndex=0, duration=HOLD)
        except Exception as e:
            check = {"step": k, "from": old, "to": new, "route": [], "matters": False}
            check.update(drivable=False, in_time=False, error=str(e))
            self.events.append(f"step {k}: tester move {old} -> {new}: no drivable route")
            return check
        check = self._check_move(lib, old, new, k)
        self.pending = {"step": k, "from": old, "to": new, "t0": None, "arrived_s": None}
        return check

    def _check_move(self, lib, old: str, new: str, k: int) -> dict:
        """Can the tester, from where it is and at its speed, within TESTER_MAX_SPEED and
        TESTER_ACCEL, put its front on ``new`` before the car, at its top speed, reaches the
        junction at the end of its new edge (the next system move)? A move not in time is a
        run event."""
        route = [str(e) for e in lib.vehicle.getRoute(TESTER)]
        route = route[lib.vehicle.getRouteIndex(TESTER) :]
        distance = float(lib.vehicle.getDrivingDistance(TESTER, new, ENTRY))
        speed = float(lib.vehicle.getSpeed(TESTER))
        window = self.net.lengths[self.edge] / self.sut_speed
        check = {"step": k, "from": old, "to": new, "route": route, "window_s": round(window, 3)}
        check["matters"] = new in self.ts.successors(self.edge) and new != self.edge
        need = reach_time(distance, speed, TESTER_MAX_SPEED, TESTER_ACCEL)
        check.update(
            drivable=distance >= 0,
            distance_m=round(distance, 3),
            need_s=round(need, 3),
            in_time=distance >= 0 and need <= window,
        )
        if not check["in_time"]:
            self.events.append(
                f"step {k}: tester move {old} -> {new} needs {need:.1f} s over {distance:.0f} m;"
                f" the SUT reaches the junction in {window:.1f} s"
            )
        return check

    def _active(self) -> frozenset[tuple[str, str]]:
        """Obs(σ_k): the restrictions in force — static obstacles, C(q) (reactive), or the moves
        into the tester's edge (agent)."""
        if not self.closures:
            return frozenset()
        if self.mode == "static":
            return self.static
        if self.mode == "reactive":
            return self.static | self.rs.strategy.reactive_map.get(self.q, frozenset())
        place = self.tester_state["tester"] if self.tester_state else None
        blocked = frozenset(tr for tr in self.ts.transitions if tr[1] == place and tr[0] != tr[1])
        return self.static | blocked

    def _tester_block(self, tr: tuple[str, str]) -> bool:
        """A cut the tester vehicle realizes (by standing on its target), not a road-works sign."""
        return self.agent and self.tester_state is not None and tr[1] == self.tester_state["tester"]

    def _realize(self, lib) -> None:
        """The closures out of the current edge, as lane permissions of their targets."""
        want = {
            lane
            for tr in self.active
            if tr[0] == self.edge and not self._tester_block(tr)
            for lane in _lanes(self.net, tr[1])
        }
        for lane in sorted(self.realized - want):
            lib.lane.setDisallowed(lane, [])
        for lane in sorted(want - self.realized):
            lib.lane.setDisallowed(lane, [SUT_CLASS])
        self.realized = want

    def _tester_log(self, sim: SumoSession) -> dict:
        """The tester vehicle's edge (read back from SUMO), command and position (agent mode)."""
        if not self.agent:
            return {}
        lib = sim.ts
        state = lib.vehicle.getRoadID(TESTER)
        commanded = self.tester_state["tester"]
        if self.pending is not None:
            if self.pending["t0"] is None:
                self.pending["t0"] = sim.time
            if self.pending["arrived_s"] is None and state == self.pending["to"]:
                self.pending["arrived_s"] = round(sim.time - self.pending["t0"], 3)
        record = {
            "state": state,
            "commanded": commanded,
            **sim.vehicle_state(TESTER),
            "accel": float(lib.vehicle.getAcceleration(TESTER)),
            "move": self.move,
            "arrival": self.arrival,
        }
        self.move = self.arrival = None
        return {TESTER: record}

    def _view(self, lib, testers: dict) -> RouteView:
        """What the car sees: the closed connections out of its edge, vehicles on edges ahead."""
        closed_ahead = frozenset(
            tr for tr in self.active if tr[0] == self.edge and not self._tester_block(tr)
        )
        blocked: frozenset[str] = frozenset()
        if testers:
            spot = testers[TESTER]["state"]
            if spot in self.ts.successors(self.edge) and spot != self.edge:
                blocked = frozenset([spot])
        route = tuple(lib.vehicle.getRoute("ego")[lib.vehicle.getRouteIndex("ego") :])
        return RouteView(self.edge, self.goal, self.ts, closed_ahead, blocked, self.weights, route)

    def apply(self, sim: SumoSession, step: Step, command: Command | None) -> None:
        lib = sim.ts
        if self.own_driver:  # SUMO re-plans on the permissions when it sees a closure
            if not step.state["on_junction"] and step.state["reroute"]:
                lib.vehicle.rerouteTraveltime("ego", False)
        elif command is not None and command.route is not None:
            try:
                lib.vehicle.setRoute("ego", list(command.route))
            except Exception as e:
                raise SimulationError(
                    f"step {step.state['k']}: cannot set route {command.route}: {e}"
                ) from None
        sim.step(self.substeps)  # SUMO drives the tester to its commanded stop


@register
class RouteStaticGrounding(RouteGrounding):
    """Sec. 4.5 on roads: road works from the start."""

    case = "route_static"
    mode = "static"


@register
class RouteReactiveGrounding(RouteGrounding):
    """Sec. 4.6 on roads: closures that follow the test's history."""

    case = "route_reactive"
    mode = "reactive"


@register
class RouteAgentGrounding(RouteGrounding):
    """Sec. 4.7 on roads: a tester vehicle and road works in the static area."""

    case = "route_agent"
    mode = "agent"


def reach_time(distance: float, speed: float, max_speed: float, accel: float) -> float:
    """The least time (s) to drive ``distance`` metres from ``speed``, accelerating at ``accel``
    up to ``max_speed`` (no stop at the end: the front only has to get there)."""
    if distance <= 0:
        return 0.0
    speed = min(speed, max_speed)
    ramp = (max_speed**2 - speed**2) / (2 * accel)
    if distance >= ramp:
        return (max_speed - speed) / accel + (distance - ramp) / max_speed
    return (math.sqrt(speed**2 + 2 * accel * distance) - speed) / accel


def _discrete_edge(lib, road: str) -> str:
    """The edge of the discrete state: the road, or on a junction the edge the car goes to
    (the move is committed when the car enters the junction)."""
    if not road.startswith(":"):
        return road
    route = lib.vehicle.getRoute("ego")
    i = lib.vehicle.getRouteIndex("ego")
    return route[i + 1] if 0 <= i < len(route) - 1 else ""


def _lanes(net: RouteNetwork, edge: str) -> tuple[str, ...]:
    """The lanes of an edge."""
    return tuple(f"{edge}_{i}" for i in range(net.lane_counts.get(edge, 1)))
