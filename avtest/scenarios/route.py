"""Route tests on a road network (Chapter 4 on roads): reach the goal, see the labelled zones.

The discrete state of a route test is the edge the system is on, read through its labels
(``avtest.labels`` of the network's edges, :mod:`avtest.sim.route_system`): ``school_zone``,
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


class RouteCase:
    """One of the three route cases: the same arena and unit tests under the case's name."""

    def __init__(self, name: str):
        self.name = name

    def arena(self) -> Arena:
        return arena(self.name)

    def unit_tests(self) -> dict[str, TestStructure]:
        return unit_tests()


static = RouteCase("route_static")
reactive = RouteCase("route_reactive")
agent = RouteCase("route_agent")
