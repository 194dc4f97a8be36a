"""Arena decision procedures against brute-force enumeration of lassos and the monitor."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import HealthCheck, given, settings

from avtest.contracts.arena import Arena, Boolean, Enum, IntRange
from avtest.errors import SpecError
from avtest.logic.ltl import Formula, Implies, parse
from avtest.logic.monitor import evaluate_lasso
from tests.logic.strategies import fragment

SMALL = Arena({"a": Boolean(), "b": Boolean(), "c": Boolean(), "x": IntRange(0, 2)}, name="small")
TINY = Arena({"a": Boolean(), "b": Boolean(), "c": Boolean(), "x": IntRange(0, 0)}, name="tiny")


def _lassos(arena: Arena, names, max_prefix: int = 2, max_loop: int = 2):
    letters = arena.valuations(names)
    for p in range(max_prefix + 1):
        for prefix in itertools.product(letters, repeat=p):
            for q in range(1, max_loop + 1):
                for loop in itertools.product(letters, repeat=q):
                    yield list(prefix), list(loop)


TINY_LASSOS = list(_lassos(TINY, ["a", "b", "c"], max_prefix=1, max_loop=2))


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(fragment(max_leaves=2), fragment(max_leaves=2))
def test_implies_agrees_with_brute_force(f: Formula, g: Formula):
    verdict = TINY.implies(f, g)
    steps = [{**p, "x": 0} for p in TINY.valuations(["a", "b", "c"])]
    assert steps
    counter = None
    for prefix, loop in TINY_LASSOS:
        prefix = [{**s, "x": 0} for s in prefix]
        loop = [{**s, "x": 0} for s in loop]
        if not evaluate_lasso(Implies(f, g), prefix, loop):
            counter = (prefix, loop)
            break
    if verdict:
        assert counter is None, (str(f), str(g), counter)
    else:
        lasso = verdict.lasso
        assert lasso is not None
        assert evaluate_lasso(f, lasso.prefix, lasso.loop)
        assert not evaluate_lasso(g, lasso.prefix, lasso.loop)


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(fragment(max_leaves=3))
def test_satisfiable_witness_satisfies(f: Formula):
    v = SMALL.satisfiable(f)
    if v:
        assert evaluate_lasso(f, v.lasso.prefix, v.lasso.loop)
    else:
        for prefix, loop in itertools.islice(_lassos(SMALL, ["a", "b", "c", "x"], 1, 1), 2000):
            assert not evaluate_lasso(f, prefix, loop)


def test_valid_and_equivalent():
    assert SMALL.valid("G a | F !a")
    v = SMALL.valid("F a")
    assert not v and not evaluate_lasso("F a", v.lasso.prefix, v.lasso.loop)
    assert SMALL.equivalent("G F a & G F b", "G F b & G F a")
    assert not SMALL.equivalent("G F a", "G F a | F b")
    assert SMALL.valid("x <= 2") and not SMALL.satisfiable("F x = 3 & G x <= 2")


def test_enumerations_and_definitions():
    arena = Arena(
        {"vis": Enum(("low", "high")), "v": IntRange(0, 4)},
        definitions={"slow": "v <= 2", "careful": "G(vis = low -> slow)"},
    )
    assert not arena.satisfiable("careful & G vis = low & F v = 4")
    assert arena.satisfiable("careful & G vis = high & F v = 4")
    assert not arena.satisfiable("G vis = low & G vis = high")


@pytest.mark.parametrize(
    "formula,needle",
    [
        ("F y", "unknown name y"),
        ("F vis = medium", "not one of low|high"),
        ("G v", "compare it"),
        ("F(vis < high)", "only be compared with = or !="),
        ("loop", "refers to itself"),
    ],
)
def test_names_are_checked(formula, needle):
    arena = Arena(
        {"vis": Enum(("low", "high")), "v": IntRange(0, 4)},
        definitions={"loop": "F loop2", "loop2": "G loop"},
    )
    with pytest.raises(SpecError, match=needle):
        arena.satisfiable(formula)


def test_explicit_transition_relation():
    def succ(s):
        yield {"x": min(s["x"] + 1, 3)}

    arena = Arena({"x": IntRange(0, 3)}, transitions=succ, initial_states=({"x": 0},))
    assert arena.valid("F x = 3")
    assert arena.valid("X x = 1 & G(x = 3 -> X x = 3)")
    assert not arena.satisfiable("G x <= 2")
    w = arena.satisfiable("F x = 2").lasso
    assert [s["x"] for s in w.prefix + w.loop][:3] == [0, 1, 2]


def test_outside_fragment_blocks_are_reported():
    with pytest.raises(SpecError, match="outside the supported fragment"):
        SMALL.satisfiable(parse("F G a"))


def _ring_moves(s):
    """A small arena with moves: x steps 0 → 1 → 2 → 0 or stays, a and b change freely."""
    for a, b, step in itertools.product((False, True), (False, True), (0, 1)):
        yield {"a": a, "b": b, "c": False, "x": (s["x"] + step) % 3}


RING = Arena(
    {"a": Boolean(), "b": Boolean(), "c": Boolean(), "x": IntRange(0, 2)},
    transitions=_ring_moves,
    initial_states=tuple(
        {"a": a, "b": b, "c": False, "x": 0} for a in (False, True) for b in (False, True)
    ),
    name="ring",
)


def _ring_lassos(max_prefix: int, max_loop: int):
    """Every lasso of RING's moves with a prefix and a loop of at most these lengths."""

    def paths(start, length):
        if length == 1:
            yield [start]
            return
        for path in paths(start, length - 1):
            for t in _ring_moves(path[-1]):
                yield path + [t]

    starts = [dict(s) for s in RING.initial_states]
    for n in range(1, max_prefix + max_loop + 1):
        for s in starts:
            for path in paths(s, n):
                for cut in range(max(0, n - max_loop), min(n - 1, max_prefix) + 1):
                    loop = path[cut:]
                    if loop[0] in list(_ring_moves(path[-1])):
                        yield path[:cut], loop


RING_LASSOS = list(_ring_lassos(1, 3))


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(fragment(max_leaves=3))
def test_witnesses_on_an_arena_with_moves_follow_them(f: Formula):
    """On an arena with explicit moves, a witness satisfies the formula and starts at an
    initial state and follows the moves, its loop closing with one; without a witness, no
    short lasso of the moves satisfies the formula (brute force)."""
    v = RING.satisfiable(f)
    if v:
        prefix, loop = list(v.lasso.prefix), list(v.lasso.loop)
        assert evaluate_lasso(f, prefix, loop)
        word = prefix + loop + loop[:1]
        assert word[0] in [dict(s) for s in RING.initial_states]
        for s, t in zip(word, word[1:]):
            assert t in list(_ring_moves(s)), (s, t)
    else:
        for prefix, loop in RING_LASSOS:
            assert not evaluate_lasso(f, prefix, loop)
