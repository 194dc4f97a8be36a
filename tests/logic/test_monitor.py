"""Tests of avtest.logic.monitor against hand-computed verdicts and a brute-force reference."""

from __future__ import annotations

import operator
from collections.abc import Mapping

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from avtest.errors import AvtestError, SpecError, TraceError
from avtest.logic.ltl import (
    And,
    Compare,
    Const,
    Equiv,
    Finally,
    Formula,
    Globally,
    Implies,
    Next,
    Not,
    Or,
    Prop,
    Release,
    StrongRelease,
    Until,
    WeakUntil,
    Xor,
    parse,
)
from avtest.logic.monitor import (
    as_valuation,
    evaluate,
    evaluate_lasso,
    holds_atom,
    positions,
    progress,
)
from tests.logic.strategies import any_formula, lasso

MANY = settings(
    max_examples=2000,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
SOME = settings(
    max_examples=500,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

# ---------------------------------------------------------------------------------------------
# Brute-force reference: bounded search over the unrolled lasso (no fixpoints).

_OPS = {
    "=": operator.eq,
    "!=": operator.ne,
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
}


class Word:
    """The ultimately periodic word prefix · loop^ω.

    Position i >= len(prefix) + len(loop) has the same future as position i - len(loop), so
    every position maps to a canonical one below len(prefix) + len(loop). From position i, the
    positions i .. max(i, len(prefix)) + len(loop) - 1 visit every step that is ever reached,
    hence the first future position where a formula holds (if any) lies in that window.
    """

    def __init__(self, prefix, loop):
        self.steps = [self._step(s) for s in list(prefix) + list(loop)]
        self.p = len(prefix)
        self.l = len(loop)
        assert self.l > 0
        self.memo: dict[tuple[Formula, int], bool] = {}

    @staticmethod
    def _step(s):
        return dict(s) if isinstance(s, Mapping) else {name: True for name in s}

    def canon(self, i: int) -> int:
        if i < self.p + self.l:
            return i
        return self.p + (i - self.p) % self.l

    def window(self, i: int) -> range:
        return range(i, max(i, self.p) + self.l)

    def term(self, t, step):
        if isinstance(t, int):
            return t
        return step.get(t, t)

    def holds(self, f: Formula, i: int = 0) -> bool:
        i = self.canon(i)
        key = (f, i)
        if key not in self.memo:
            self.memo[key] = self._holds(f, i)
        return self.memo[key]

    def _holds(self, f: Formula, i: int) -> bool:
        h = self.holds
        win = self.window(i)
        step = self.steps[i]
        if isinstance(f, Const):
            return f.value
        if isinstance(f, Prop):
            return bool(step.get(f.name, False))
        if isinstance(f, Compare):
            return _OPS[f.op](self.term(f.left, step), self.term(f.right, step))
        if isinstance(f, Not):
            return not h(f.arg, i)
        if isinstance(f, And):
            return all(h(g, i) for g in f.args)
        if isinstance(f, Or):
            return any(h(g, i) for g in f.args)
        if isinstance(f, Implies):
            return (not h(f.left, i)) or h(f.right, i)
        if isinstance(f, Equiv):
            return h(f.left, i) == h(f.right, i)
        if isinstance(f, Xor):
            return h(f.left, i) != h(f.right, i)
        if isinstance(f, Next):
            return h(f.arg, i + 1)
        if isinstance(f, Finally):
            return any(h(f.arg, j) for j in win)
        if isinstance(f, Globally):
            return all(h(f.arg, j) for j in win)
        if isinstance(f, (Until, WeakUntil)):
            a, b = f.left, f.right
            until = any(h(b, j) and all(h(a, k) for k in range(i, j)) for j in win)
            if isinstance(f, Until):
                return until
            return until or all(h(a, j) for j in win)
        if isinstance(f, (Release, StrongRelease)):
            a, b = f.left, f.right
            strong = any(h(a, j) and all(h(b, k) for k in range(i, j + 1)) for j in win)
            if isinstance(f, StrongRelease):
                return strong
            return strong or all(h(b, j) for j in win)
        raise TypeError(f)


def reference(f: Formula | str, prefix, loop) -> bool:
    return Word(prefix, loop).holds(parse(f))


def reference_trace(f: Formula | str, trace) -> bool:
    return reference(f, trace[:-1], trace[-1:])


# ---------------------------------------------------------------------------------------------
# Hand-computed verdicts (checked against both the monitor and the reference)

E: list = []  # an empty step: nothing holds

HAND = [
    ("F a", [E, E, ["a"]], True),
    ("F a", [["a"], E], True),
    ("F a", [E, E], False),
    ("G a", [["a"], ["a"]], True),
    ("G a", [["a"], E], False),
    ("G a", [E, ["a"]], False),
    # the last step repeats forever
    ("G F a", [E, ["a"]], True),
    ("G F a", [["a"], E], False),
    ("F G a", [E, ["a"]], True),
    ("F G a", [["a"], E], False),
    ("F G a", [["a"], E, ["a"]], True),
    ("F !a", [["a"], ["a"]], False),
    ("X a", [["a"]], True),
    ("X a", [E], False),
    ("X a", [["a"], E], False),
    ("X a", [E, ["a"]], True),
    ("X X X a", [E, ["a"]], True),
    ("X X a", [E, ["a"], E], False),
    ("a", [["b"]], False),
    ("!a", [["b"]], True),
    ("a & b", [["a", "b"]], True),
    ("a & b", [["a"]], False),
    ("a | b", [["b"]], True),
    ("a -> b", [E], True),
    ("a -> b", [["a"]], False),
    ("a <-> b", [E], True),
    ("a xor b", [["a"]], True),
    ("a xor b", [["a", "b"]], False),
    ("G (a -> F b)", [["a"], E, ["b"], E], True),
    ("G (a -> F b)", [["a"], ["b"], ["a"], E], False),
    ("G (a -> X b)", [["a"], ["b"], E], True),
    ("G (a -> X b)", [["a"], E, E], False),
    # a U b, a W b, a R b, a M b where they differ
    # a forever, b never: only W holds (R and M need b at the first step)
    ("a U b", [["a"]], False),
    ("a W b", [["a"]], True),
    ("a R b", [["a"]], False),
    ("a M b", [["a"]], False),
    # b forever, a never: U, W (b now) and R (b forever) hold; M needs a to come
    ("a U b", [["b"]], True),
    ("a W b", [["b"]], True),
    ("a R b", [["b"]], True),
    ("a M b", [["b"]], False),
    # a, a, then b: U and W; R and M fail at once (no b at the first step)
    ("a U b", [["a"], ["a"], ["b"], E], True),
    ("a W b", [["a"], ["a"], ["b"], E], True),
    ("a R b", [["a"], ["a"], ["b"], E], False),
    ("a M b", [["a"], ["a"], ["b"], E], False),
    # a, then neither: U and W fail
    ("a U b", [["a"], E], False),
    ("a W b", [["a"], E], False),
    # b, b, then a without b: R and M fail (b must hold when a comes)
    ("a R b", [["b"], ["b"], ["a"]], False),
    ("a M b", [["b"], ["b"], ["a"]], False),
    # b, b, then a with b: R and M hold
    ("a R b", [["b"], ["b"], ["a", "b"], E], True),
    ("a M b", [["b"], ["b"], ["a", "b"], E], True),
    # b, b, then nothing: R and M fail
    ("a R b", [["b"], ["b"], E], False),
    ("a M b", [["b"], ["b"], E], False),
    # nothing: all four fail
    ("a U b", [E], False),
    ("a W b", [E], False),
    ("a R b", [E], False),
    ("a M b", [E], False),
    ("!a U b", [E, E, ["b"]], True),
    ("!a U b", [E, ["a"], ["b"]], False),
]


@pytest.mark.parametrize(
    ("formula", "trace", "expected"), HAND, ids=[f"{f} on {t}" for f, t, _ in HAND]
)
def test_hand_computed_verdicts(formula, trace, expected):
    assert evaluate(formula, trace) is expected
    assert evaluate(parse(formula), trace) is expected
    assert reference_trace(formula, trace) is expected


VALUED = [
    ("x <= 3", [{"x": 2}], True),
    ("x <= 3", [{"x": 3}], True),
    ("x <= 3", [{"x": 4}], False),
    ("x < 3", [{"x": 3}], False),
    ("x > -1", [{"x": 0}], True),
    ("x >= 2", [{"x": 1}], False),
    ("3 >= x", [{"x": 3}], True),
    ("3 >= x", [{"x": 4}], False),
    ("v = 0", [{"v": 0}], True),
    ("x != y", [{"x": 1, "y": 2}], True),
    ("x != y", [{"x": 2, "y": 2}], False),
    ("x = y", [{"x": 2, "y": 2}], True),
    ("x < y", [{"x": 1, "y": 2}], True),
    ("v = high", [{"v": "high"}], True),
    ("v = high", [{"v": "low"}], False),
    ("v != high", [{"v": "low"}], True),
    ("high = v", [{"v": "high"}], True),
    ("x == 2", [{"x": 2}], True),
    ("F x >= 2", [{"x": 0}, {"x": 1}, {"x": 2}], True),
    ("G x < 2", [{"x": 0}, {"x": 1}, {"x": 2}], False),
    ("G x < 2", [{"x": 0}, {"x": 1}], True),
    ("F v = high", [{"v": "low"}, {"v": "high"}, {"v": "low"}], True),
    ("G F v = high", [{"v": "low"}, {"v": "high"}, {"v": "low"}], False),
    ("a & x = 3", [{"a": True, "x": 3}], True),
    ("a & x = 3", [{"a": False, "x": 3}], False),
    ("goal", [{"x": 1}], False),
    ("a", [{"a": True}], True),
    ("a", [{"a": False}], False),
    ("a", [{"a": 1}], True),
    ("a", [{"a": 0}], False),
    ("!goal U x = 2", [{"x": 0}, {"x": 1}, {"x": 2, "goal": True}], True),
]


@pytest.mark.parametrize(
    ("formula", "trace", "expected"), VALUED, ids=[f"{f} on {t}" for f, t, _ in VALUED]
)
def test_valuation_steps(formula, trace, expected):
    assert evaluate(formula, trace) is expected
    assert reference_trace(formula, trace) is expected


def test_holds_atom_and_as_valuation():
    assert holds_atom(Prop("a"), {"a": True})
    assert not holds_atom(Prop("a"), {})
    assert holds_atom(Compare("v", "=", "high"), {"v": "high"})
    assert not holds_atom(Compare("x", ">", 1), {"x": 1})
    assert as_valuation(["a", "b"]) == {"a": True, "b": True}
    assert as_valuation(()) == {}
    assert as_valuation({"x": 3, "v": "high", "a": False}) == {"x": 3, "v": "high", "a": False}


LASSOS = [
    ("G F a", [], [["a"], E], True),
    ("F G a", [], [["a"], E], False),
    ("F G a", [E], [["a"]], True),
    ("a", [["a"]], [E], True),
    ("X a", [["a"]], [E], False),
    ("X X a", [E, E], [["a"]], True),
    ("G (a <-> X !a)", [], [["a"], E], True),
    ("G (a <-> X !a)", [["a"]], [["a"], E], False),
    ("a U b", [["a"], ["a"]], [["b"]], True),
    ("a U b", [["a"]], [["a"], ["a"]], False),
    ("a W b", [["a"]], [["a"], ["a"]], True),
    ("G F b -> G F a", [], [["b"], ["a"]], True),
    ("G F b -> G F a", [], [["b"], E], False),
]


@pytest.mark.parametrize(
    ("formula", "prefix", "loop", "expected"),
    LASSOS,
    ids=[f"{f} on {p}{lp}^w" for f, p, lp, _ in LASSOS],
)
def test_lasso_verdicts(formula, prefix, loop, expected):
    assert evaluate_lasso(formula, prefix, loop) is expected
    assert reference(formula, prefix, loop) is expected


def test_positions_and_progress_examples():
    trace = [E, ["a"], E]
    assert positions("F a", trace) == [True, True, False]
    assert progress("F a", trace) == [False, True, True]
    assert positions("G !a", trace) == [False, False, True]
    assert progress("G !a", trace) == [True, False, False]
    assert progress("G F a", trace) == [False, True, False]


# ---------------------------------------------------------------------------------------------
# Against the reference


@MANY
@given(any_formula(), lasso())
def test_evaluate_lasso_matches_reference(f, word):
    prefix, loop = word
    assert evaluate_lasso(f, prefix, loop) == reference(f, prefix, loop)


traces = lasso(max_prefix=5, max_loop=1).map(lambda w: w[0] + w[1])


@SOME
@given(any_formula(), traces)
def test_evaluate_and_positions_match_reference(f, trace):
    assert evaluate(f, trace) == reference_trace(f, trace)
    word = Word(trace[:-1], trace[-1:])
    assert positions(f, trace) == [word.holds(f, k) for k in range(len(trace))]


@SOME
@given(any_formula(), traces)
def test_positions_are_suffix_verdicts(f, trace):
    pos = positions(f, trace)
    assert len(pos) == len(trace)
    assert pos == [evaluate(f, trace[k:]) for k in range(len(trace))]
    assert pos[0] == evaluate(f, trace)


@SOME
@given(any_formula(), traces)
def test_progress_is_verdict_on_prefixes(f, trace):
    prog = progress(f, trace)
    assert len(prog) == len(trace)
    assert prog == [evaluate(f, trace[: k + 1]) for k in range(len(trace))]
    assert prog[-1] == evaluate(f, trace)


prop_formula = st.recursive(
    st.sampled_from([Prop("a"), Prop("b"), Prop("c")]),
    lambda kids: st.one_of(
        *[kids.map(u) for u in (Not, Next, Finally, Globally)],
        *[st.builds(b, kids, kids) for b in (Until, Release, WeakUntil, StrongRelease, Xor)],
        st.lists(kids, min_size=2, max_size=3).map(lambda xs: And(tuple(xs))),
        st.lists(kids, min_size=2, max_size=3).map(lambda xs: Or(tuple(xs))),
    ),
    max_leaves=6,
)
label_traces = st.lists(
    st.lists(st.sampled_from(["a", "b", "c"]), max_size=3), min_size=1, max_size=5
)


@SOME
@given(prop_formula, label_traces)
def test_label_list_steps_equal_boolean_mappings(f, trace):
    as_maps = [{p: p in s for p in ("a", "b", "c")} for s in trace]
    verdict = evaluate(f, trace)
    assert verdict == evaluate(f, as_maps)
    assert verdict == reference_trace(f, as_maps)


# ---------------------------------------------------------------------------------------------
# Errors


@pytest.mark.parametrize("call", [evaluate, positions, progress])
def test_empty_trace(call):
    with pytest.raises(TraceError):
        call("a", [])


def test_step_that_is_plain_text():
    with pytest.raises(TraceError, match="step 1"):
        evaluate("a", [["a"], "b"])
    with pytest.raises(TraceError):
        evaluate("a", ["a"])
    with pytest.raises(TraceError):
        evaluate_lasso("a", [], ["a"])


@pytest.mark.parametrize("step", [3, None, [1], {"a": 1.5}, {"a": None}, {1: True}])
def test_malformed_steps(step):
    with pytest.raises(TraceError):
        evaluate("a", [step])


@pytest.mark.parametrize(
    ("formula", "step"),
    [
        ("x <= 3", {"y": 1}),
        ("x = 3", {"y": 1}),
        ("x != 3", {"y": 1}),
        ("v = high", {"y": 1}),
        ("x = 3", ["a"]),
    ],
)
def test_comparison_with_missing_variable(formula, step):
    with pytest.raises(TraceError):
        evaluate(formula, [step])


def test_ordering_a_name():
    with pytest.raises(TraceError):
        evaluate("x < high", [{"x": "low"}])
    with pytest.raises(TraceError):
        evaluate("x >= 1", [{"x": "low"}])


def test_proposition_with_a_non_boolean_value():
    with pytest.raises(TraceError):
        evaluate("a", [{"a": 2}])
    with pytest.raises(TraceError):
        evaluate("v", [{"v": "high"}])


def test_lasso_with_empty_loop():
    with pytest.raises(TraceError):
        evaluate_lasso("a", [["a"]], [])
    with pytest.raises(TraceError):
        evaluate_lasso("a", [], [])


def test_errors_are_avtest_errors_and_bad_formulas_are_spec_errors():
    with pytest.raises(AvtestError):
        evaluate("a", [])
    with pytest.raises(SpecError):
        evaluate("a &", [["a"]])
