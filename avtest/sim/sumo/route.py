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
  moves one place (edge) per system move, standing still in the middle of its edge: it blocks
  a connection (s, t) by standing on t (placed there, not driven: see below).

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

The tester does not drive yet (issue 16, item 1): it is *placed* in the middle of its commanded
edge every step. Every commanded move is checked against a tester that would drive on the
network's connections (SUMO's ``findRoute``, vClass authority) within TESTER_MAX_SPEED,
TESTER_ACCEL, TESTER_DECEL from standstill to standstill (:func:`drive_time`), against the time
the car needs at its top speed to reach the junction at the end of its new edge, where the block
matters; the check is logged with the step (``testers.blocker.move``) and a move that has no
drivable route, or matters and is not in time, is a run event. On the grid it fails: the park
spur is a dead end and the network has no turnarounds (``--no-turnarounds``), so the GR(1)
strategy's first move out of ``park_east`` has no route at all, a move between two edges into
n23 is a loop of ~300 m, and even a move through n23 (~75 m, >= 9.5 s) takes longer than the
car's ~5 s along its edge. The tester model of :func:`avtest.synthesis.road_network.edge_tester`
(any two places sharing a junction, one move per system move) is not realizable by a vehicle on
this network's connections; see docs/propositions.md.

Options: ``closures=False`` runs the same system without any obstacle or tester (the control
run that shows the obstacles matter).
"""

from __future__ import annotations

import math
import time

from avtest.errors import SimulationError
from avtest.sim.engine import Step
from avtest.sim.groundings import register
from avtest.sim.sumo.common import DT, SIM_STEP, SumoGrounding, load_meta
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
# The limits of a tester that would drive between its places (the streets' limit, and the
# acceleration and braking of the other cases' tester cars): the realizability check of each
# commanded move uses them (see the module docstring).
TESTER_MAX_SPEED = 13.89  # m/s
TESTER_ACCEL = 2.6  # m/s²
TESTER_DECEL = 4.5  # m/s²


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
        if self.agent:
            sim.vehicle_type("tester", max_speed=13.89, sigma=0.0, speed_deviation=0.0)
            lib.vehicletype.setVehicleClass("tester", TESTER_CLASS)
            self.tester_state, self.memory = self.rs.tester_start()
            place = self.tester_state["tester"]
            sim.add_vehicle(TESTER, [place], "tester", depart_pos=self.net.lengths[place] / 2)

    def _meta(self) -> dict:
        summary = {
            k: v for k, v in self.rs.summary.items() if k not in ("times", "synthesis_seconds")
        }
        closures = "lane.setDisallowed on the target edge while the SUT is on the source edge"
        grounding = {"dt": DT, "sim_step": SIM_STEP, "states": "edges", "closures": closures}
        if self.agent:
            grounding["closures"] += "; reactive cuts by the tester vehicle"
            grounding["tester"] = {
                "realization": "placed at the middle of its commanded edge (moveToXY) each step",
                "drive_check": {
                    "max_speed": TESTER_MAX_SPEED,
                    "accel": TESTER_ACCEL,
                    "decel": TESTER_DECEL,
                    "route": "SUMO's findRoute on the network's connections (vClass authority)",
                },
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
        if "ego" not in sim.vehicles():  # it arrived at the end of its route (the goal)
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
            before = self.tester_state["tester"]
            self.tester_state, self.memory = self.rs.tester_move(
                {"node": prev, **self.tester_state}, self.node, self.memory
            )
            if self.tester_state["tester"] != before:
                self.move = self._check_move(lib, before, self.tester_state["tester"], k)
        self.active = self._active()

    def _check_move(self, lib, old: str, new: str, k: int) -> dict:
        """Could a tester driving on the network's connections within its limits
        (TESTER_MAX_SPEED, TESTER_ACCEL, TESTER_DECEL) stand on ``new`` by the time the car,
        at its top speed, reaches the junction at the end of its new edge? A move that is not
        drivable, or not in time where its block matters there, is a run event."""
        route = lib.simulation.findRoute(old, new, vType="tester")
        edges = [str(e) for e in route.edges]
        check = {"step": k, "from": old, "to": new, "route": edges}
        window = self.net.lengths[self.edge] / self.sut_speed
        check["window_s"] = round(window, 3)
        check["matters"] = new in self.ts.successors(self.edge) and new != self.edge
        if not edges:
            check.update(drivable=False, in_time=False)
            self.events.append(f"step {k}: tester move {old} -> {new}: no drivable route")
            return check
        distance = route.length - (self.net.lengths[old] + self.net.lengths[new]) / 2
        need = drive_time(distance, TESTER_MAX_SPEED, TESTER_ACCEL, TESTER_DECEL)
        check.update(
            drivable=True,
            distance_m=round(distance, 3),
            need_s=round(need, 3),
            in_time=need <= window,
        )
        if check["matters"] and not check["in_time"]:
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
        record = {
            "state": state,
            "commanded": commanded,
            **sim.vehicle_state(TESTER),
            "accel": float(lib.vehicle.getAcceleration(TESTER)),
            "move": self.move,
        }
        self.move = None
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
        if self.agent:  # the tester stands still in the middle of its commanded edge
            place = self.tester_state["tester"]
            lib.vehicle.moveToXY(TESTER, place, 0, *self.net.midpoint(place), keepRoute=2)
            lib.vehicle.setSpeed(TESTER, 0.0)
        sim.step(self.substeps)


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


def drive_time(distance: float, max_speed: float, accel: float, decel: float) -> float:
    """The least time (s) to drive ``distance`` metres from standstill to standstill within a
    top speed, an acceleration and a braking limit (trapezoid or triangle speed profile)."""
    if distance <= 0:
        return 0.0
    ramp = max_speed**2 / (2 * accel) + max_speed**2 / (2 * decel)
    if distance >= ramp:
        return max_speed / accel + max_speed / decel + (distance - ramp) / max_speed
    peak = math.sqrt(2 * distance * accel * decel / (accel + decel))
    return peak / accel + peak / decel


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
