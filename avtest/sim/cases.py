"""Which library cases can run in SUMO, on which network, with which tester strategies."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from avtest.contracts.arena import Arena
from avtest.scenarios import alice, lane_change, left_turn, pedestrian, route
from avtest.sim.alice import run_alice_four_way, run_alice_t_junction
from avtest.sim.lane_change import run_lane_change
from avtest.sim.left_turn import run_left_turn
from avtest.sim.pedestrian import run_pedestrian
from avtest.sim.route import run_route_agent, run_route_reactive, run_route_static

__all__ = ["SumoCase", "SUMO_CASES"]


@dataclass(frozen=True)
class SumoCase:
    """A case's SUMO grounding: its network, strategies, the function that runs it (returning
    the discrete trace and the grounding's geometry), and the arena that judges the trace."""

    name: str
    network: str
    strategies: tuple[str, ...]
    run: Callable
    arena: Callable[..., Arena]


SUMO_CASES = {
    "pedestrian": SumoCase(
        "pedestrian",
        "crosswalk",
        ("agent", "rule"),
        run_pedestrian,
        lambda geometry: pedestrian.arena(geometry, enforce_dynamics=False),
    ),
    "left_turn": SumoCase(
        "left_turn",
        "four_way",
        ("mcts",),
        run_left_turn,
        lambda geometry: left_turn.arena(),
    ),
    "lane_change": SumoCase(
        "lane_change",
        "two_lane",
        ("mcts",),
        run_lane_change,
        lambda track: lane_change.trace_arena(track),
    ),
    # Section 5.4: Alice at the all-way stop and at the T junction (avtest/sim/alice.py)
    "alice_four_way": SumoCase(
        "alice_four_way",
        "four_way",
        ("agent",),
        run_alice_four_way,
        lambda geometry: alice.four_way_arena(),
    ),
    "alice_t_junction": SumoCase(
        "alice_t_junction",
        "t_junction",
        ("agent",),
        run_alice_t_junction,
        lambda geometry: alice.t_junction_arena(),
    ),
    # Chapter 4 on roads: closures and a tester vehicle on the grid (avtest/sim/route.py)
    "route_static": SumoCase(
        "route_static",
        "grid",
        ("flow",),
        run_route_static,
        lambda geometry: route.arena("route_static"),
    ),
    "route_reactive": SumoCase(
        "route_reactive",
        "grid",
        ("flow",),
        run_route_reactive,
        lambda geometry: route.arena("route_reactive"),
    ),
    "route_agent": SumoCase(
        "route_agent",
        "grid",
        ("agent",),
        run_route_agent,
        lambda geometry: route.arena("route_agent"),
    ),
}
