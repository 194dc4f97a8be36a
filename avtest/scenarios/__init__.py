"""The case library: test structures with the arenas that give them meaning.

``pedestrian`` (Example 3.1), ``aircraft`` (Example 3.2), ``lane_change`` (Example 3.3) and
``left_turn`` (Example 3.4). Each case module provides ``arena()`` and ``unit_tests()``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib import import_module

from avtest.contracts.arena import Arena
from avtest.contracts.structure import TestStructure
from avtest.errors import SpecError

CASES = ("pedestrian", "aircraft", "lane_change", "left_turn")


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
    module = import_module(f"avtest.scenarios.{name}")
    return Case(name, module.arena(), module.unit_tests())
