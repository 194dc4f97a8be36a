"""The case library: test structures with the arenas that give them meaning.

``pedestrian`` (Example 3.1), ``aircraft`` (Example 3.2), ``lane_change`` (Example 3.3) and
``left_turn`` (Example 3.4); ``alice_four_way`` and ``alice_t_junction`` (Section 5.4, both in
:mod:`avtest.scenarios.alice`). Each case provides ``arena()`` and ``unit_tests()``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib import import_module

from avtest.contracts.arena import Arena
from avtest.contracts.structure import TestStructure
from avtest.errors import SpecError

CASES = (
    "pedestrian",
    "aircraft",
    "lane_change",
    "left_turn",
    "alice_four_way",
    "alice_t_junction",
    "route_static",
    "route_reactive",
    "route_agent",
)

# cases defined inside a module with others: name -> "module:attribute" (Section 5.4's Alice)
_WHERE = {
    "alice_four_way": "alice:four_way",
    "alice_t_junction": "alice:t_junction",
    # Chapter 4 on roads: one arena, three test environments (avtest/sim/route.py)
    "route_static": "route:static",
    "route_reactive": "route:reactive",
    "route_agent": "route:agent",
}


@dataclass(frozen=True)
class Case:
    """A library case: its name, arena and unit tests."""

    name: str
    arena: Arena
    units: dict[str, TestStructure]


@cache
def case(name: str) -> Case:
    """The library case of that name (SpecError naming the known ones otherwise)."""
    if name not in CASES:
        raise SpecError(f"unknown case {name!r}: the library has {', '.join(CASES)}")
    module_name, _, attribute = _WHERE.get(name, name).partition(":")
    module = import_module(f"avtest.scenarios.{module_name}")
    if attribute:
        module = getattr(module, attribute)
    return Case(name, module.arena(), module.unit_tests())
