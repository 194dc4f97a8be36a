"""Definitions in problem files: arithmetic over state variables, against direct evaluation."""

from __future__ import annotations

import random

import pytest

from avtest.errors import SpecError
from avtest.synthesis.definitions import compile_definition, with_definitions
from avtest.synthesis.transition_system import from_grid, grid_values, with_values

VARS = frozenset({"f", "d", "r", "c"})


def _random_term(rng: random.Random, depth: int = 0) -> tuple[str, object]:
    """A random integer term as text and as a function of the values (the reference)."""
    kind = rng.choice(["int", "var", "var"] + (["+", "-", "*", "neg"] if depth < 2 else []))
    if kind == "int":
        n = rng.randint(0, 9)
        return str(n), lambda v: n
    if kind == "var":
        name = rng.choice(sorted(VARS))
        return name, lambda v: v[name]
    if kind == "neg":
        text, f = _random_term(rng, depth + 1)
        return f"-({text})", lambda v: -f(v)
    (lt, lf), (rt, rf) = _random_term(rng, depth + 1), _random_term(rng, depth + 1)
    op = {"+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b}[kind]
    return f"({lt} {kind} {rt})", lambda v: op(lf(v), rf(v))


@pytest.mark.parametrize("seed", range(30))
def test_comparisons_of_random_terms_agree_with_direct_evaluation(seed):
    rng = random.Random(seed)
    ops = {"=": int.__eq__, "!=": int.__ne__, "<": int.__lt__, "<=": int.__le__}
    ops |= {">": int.__gt__, ">=": int.__ge__}
    for _ in range(20):
        (lt, lf), (rt, rf) = _random_term(rng), _random_term(rng)
        op = rng.choice(sorted(ops))
        holds = compile_definition(f"{lt} {op} {rt}", VARS)
        for _ in range(10):
            v = {name: rng.randint(-3, 12) for name in VARS}
            assert holds(v, frozenset()) == ops[op](lf(v), rf(v)), (lt, op, rt, v)


def test_chained_comparisons_boolean_operators_and_propositions():
    low = compile_definition("1 <= f <= d - 2 & !ice", VARS)
    v = {"f": 3, "d": 5, "r": 0, "c": 0}
    assert low(v, frozenset()) and not low(v, frozenset({"ice"}))
    assert not low({**v, "f": 4}, frozenset()) and not low({**v, "f": 0}, frozenset())
    implies = compile_definition("(ice | rock) -> f >= 2 * (r + 1)", VARS)
    w = {**v, "r": 1}  # 3 >= 4 fails
    assert implies(w, frozenset()) and not implies(w, frozenset({"rock"}))
    assert implies({**w, "f": 4}, frozenset({"ice"}))
    assert compile_definition("(f + 1) * 2 = 8", VARS)(v, frozenset())


@pytest.mark.parametrize(
    "text, message",
    [
        ("f <= q - 2", "'q' is not a variable"),
        ("f <=", "expected"),
        ("f + 1", "expected a comparison"),
        ("f < 3 )", "expected an operator or the end"),
        ("f # 3", "unexpected"),
        ("", "non-empty"),
    ],
)
def test_bad_definitions_say_what_is_wrong(text, message):
    with pytest.raises(SpecError, match=message):
        compile_definition(text, VARS)


def test_definitions_label_states_in_order_and_see_earlier_ones():
    ts = from_grid("S..\n..T")
    ts = with_values(ts, grid_values(ts))
    out = with_definitions(
        ts, {"far": "d >= 2", "start": "r = 0 & c = 0", "far_only": "far & !start"}
    )
    far = {s for s in out.states if "far" in out.labels[s]}
    assert far == {s for s in ts.states if ts.values[s]["d"] >= 2} == {"0,0", "0,1", "1,0"}
    assert {s for s in out.states if "far_only" in out.labels[s]} == {"0,1", "1,0"}
    assert out.labels["1,2"] == ts.labels["1,2"]  # nothing defined there: labels unchanged
    with pytest.raises(SpecError, match="new identifier"):
        with_definitions(ts, {"d": "r = 0"})


def test_exp_4_10_low_fuel_is_the_originals_low_fuel():
    """The shipped Exp. 4.10 defines low fuel as 1 <= f <= d - 2: exactly the states of the
    original's LOW_FUEL (1 <= f < min((5 - z) + x - 1, 10) at cell (z, x)), computed here from
    the state names."""
    from pathlib import Path

    from avtest.synthesis.problem import load_problem

    path = Path(__file__).resolve().parents[2] / "campaigns/problems/exp-4-10-agent-patrol.toml"
    ts = load_problem(path).ts
    labelled = {s for s in ts.states if "lowfuel" in ts.labels[s]}
    original = set()
    for s in ts.states:
        z, x, f = (int(v) for v in s.split(","))
        if 1 <= f < min((5 - z) + x - 1, 10):
            original.add(s)
    assert labelled == original and len(original) > 50


def test_a_bad_definition_in_a_problem_file_is_one_line_with_its_place(tmp_path):
    from avtest.errors import CampaignError
    from avtest.synthesis.problem import load_problem

    path = tmp_path / "p.toml"
    path.write_text(
        '[problem]\nmode = "static"\n[system]\ngrid = "S.T"\n'
        'definitions = { near = "d <= q" }\nobjective = "F goal"\n[test]\nobjective = "F near"\n'
    )
    with pytest.raises(CampaignError) as e:
        load_problem(path)
    text = e.value.one_line()
    assert f"{path}:5" in text and "'q' is not a variable" in text and "\n" not in text
