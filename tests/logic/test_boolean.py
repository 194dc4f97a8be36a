"""Two-level minimization (avtest.logic.boolean.cover) against its definition on sets: random
on-sets and don't-care sets over up to 8 variables, the cubes compared one by one with a
plain set-based greedy cover, and the cover checked for what it promises."""

from __future__ import annotations

import itertools

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from avtest.logic.boolean import cover, simplify
from avtest.logic.ltl import parse
from avtest.logic.monitor import evaluate


def _members(care: int, value: int, n: int) -> set[int]:
    return {m for m in range(1 << n) if m & care == value}


def _set_cover(minterms: set[int], dont_care: set[int], n: int) -> list[tuple[int, int]]:
    """The greedy cover as its definition says, on Python sets: grow each cube from the
    smallest uncovered minterm one variable at a time (index order) while it stays inside
    minterms ∪ dont_care, then drop (in order) every cube the others cover."""
    allowed, full, remaining, cubes = minterms | dont_care, (1 << n) - 1, set(minterms), []
    while remaining:
        care, value = full, min(remaining)
        for i in range(n):
            trial = care & ~(1 << i)
            if _members(trial, value & trial, n) <= allowed:
                care, value = trial, value & trial
        cubes.append((care, value))
        remaining -= _members(care, value, n)
    kept: list[tuple[int, int]] = []
    for i, cube in enumerate(cubes):
        own = _members(*cube, n) & minterms
        others = set().union(*(_members(*o, n) for o in kept + cubes[i + 1 :]))
        if not own <= others:
            kept.append(cube)
    return kept


@st.composite
def instances(draw):
    n = draw(st.integers(0, 8))
    labels = draw(st.lists(st.sampled_from("10-"), min_size=1 << n, max_size=1 << n))
    on = {m for m, c in enumerate(labels) if c == "1"}
    dc = {m for m, c in enumerate(labels) if c == "-"}
    return on, dc, n


@settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
@given(instances())
def test_cover_is_the_set_cover_and_covers_exactly(instance):
    on, dc, n = instance
    cubes = cover(on, dc, n)
    assert cubes == _set_cover(on, dc, n)
    covered = set().union(*(_members(c, v, n) for c, v in cubes))
    assert on <= covered <= on | dc


def test_simplify_keeps_the_meaning():
    f = parse("(a & b) | (a & !b & c) | (!a & c) | (a & b & c)")
    g = simplify(f)
    names = ("a", "b", "c")
    for values in itertools.product((False, True), repeat=3):
        env = dict(zip(names, values))
        assert evaluate(f, [env]) == evaluate(g, [env])  # the monitor's reading of one state
    assert len(str(g)) < len(str(f))
