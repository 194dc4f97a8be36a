"""Route tests on a road network (Chapter 4 on roads): reach the goal, see the labelled zones.

The discrete state of a route test is the edge the system is on, read through its labels
(``avtest.labels`` of the network's edges, :mod:`avtest.synthesis.road_network`): ``school_zone``,
``work_zone``, ``goal`` (the goal edge, a sink, Def. 4.1). ``closed`` holds at a step where the
system entered its edge through a connection the test environment had closed (an obstacle or a
tester vehicle it drove through): the system's guarantee forbids it. The system's objective is
φ_sys = F goal (Def. 4.3); the test objectives are φ_test = F school_zone & F work_zone (the
campaigns' unit ``zones``), or one zone alone.
"""

from __future__ import annotations

from avtest.contracts.algebra import Contract
from avtest.contracts.arena import Arena, Boolean
from avtest.contracts.structure import TestStructure
from avtest.scenarios.case import Case, Parameter, register

PROPOSITIONS = ("school_zone", "work_zone", "goal")


def arena(name: str = "route") -> Arena:
    """school_zone, work_zone, goal (labels of the current edge), closed (a closure violated).

    ``name``: the case (route_static, route_reactive, route_agent): one arena, three test
    environments; campaigns tell the cases apart by their arena's name."""
    return Arena(
        variables={
            "school_zone": Boolean(),
            "work_zone": Boolean(),
            "goal": Boolean(),
            "closed": Boolean(),
        },
        definitions={
            "reach_goal": "F goal",
            "obey_closures": "G !closed",
            "zones": "F school_zone & F work_zone",
        },
        dynamics=("G (goal -> X goal)",),
        name=name,
    )


A_SYS = "true"
G_SYS = "G !closed & F goal"


def unit_tests() -> dict[str, TestStructure]:
    """zones (Sec. 4.8's two-label objective), school, work."""
    system = Contract(A_SYS, G_SYS)
    return {
        "zones": TestStructure(Contract("true", "F school_zone & F work_zone"), system, "zones"),
        "school": TestStructure(Contract("true", "F school_zone"), system, "school"),
        "work": TestStructure(Contract("true", "F work_zone"), system, "work"),
    }


def flow_strategy(mode: str):
    """The factory of π_test for a route case (Algorithm 4.1 for static and reactive, 4.2 for
    agent): ``(net_file, start, goal) -> RouteStrategy``, synthesized on the road network's
    transition system and certified (:func:`avtest.synthesis.road_network.synthesize`)."""

    def build(net_file, start: str, goal: str):
        from avtest.synthesis.road_network import synthesize

        return synthesize(net_file, start, goal, mode)

    build.__doc__ = f"π_test of MILP-{mode.upper()} on a road network"
    return build


def scenario_parameters() -> dict[str, Parameter]:
    """What each seed of a route run draws (docs/propositions.md): where the system's car
    starts on its start edge, its top speed, and SUMO's driver imperfection for sumo-default."""
    return {
        "sut_depart": Parameter(
            "sut_depart",
            0.0,
            0.0,
            30.0,
            sampled=True,
            doc="metres along the start edge where the car's front starts (at rest)",
        ),
        "sut_speed": Parameter(
            "sut_speed",
            13.89,
            10.0,
            13.89,
            sampled=True,
            doc="the car's top (cruising) speed in m/s (the streets' limit is 13.89)",
        ),
        "sigma": Parameter(
            "sigma",
            0.0,
            0.0,
            0.5,
            sampled=True,
            doc="SUMO's driver imperfection (Krauss sigma) of the car when sumo-default drives",
        ),
    }


def _route_case(name: str, mode: str, strategy: str, title: str) -> Case:
    return register(
        Case(
            name=name,
            title=title,
            make_arena=lambda: arena(name),
            make_units=unit_tests,
            strategies={strategy: flow_strategy(mode)},
            parameters=scenario_parameters(),
            simulators=("sumo",),
        )
    )


# one arena, three test environments (Chapter 4 on roads)
static = _route_case(
    "route_static", "static", "flow", "Sec. 4.5 on roads: road works (MILP-STATIC)"
)
reactive = _route_case(
    "route_reactive", "reactive", "flow", "Sec. 4.6 on roads: reactive closures (MILP-REACTIVE)"
)
agent = _route_case(
    "route_agent", "agent", "agent", "Sec. 4.7 on roads: a tester vehicle (MILP-AGENT + GR(1))"
)
