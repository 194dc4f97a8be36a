"""LTL → deterministic Büchi automata: the thesis's sizes, exactness against the monitor."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from avtest.errors import SpecError
from avtest.logic.automata import FRAGMENT, classify, product, spot_available, translate
from avtest.logic.ltl import parse
from avtest.logic.monitor import evaluate_lasso, holds_atom
from tests.logic.strategies import PROPS, VARIABLE, X_VALUES, fragment, lasso

# [states, edges] of the complete automaton over the full alphabet (issue 2, Table A.1, A.4)
SIZES = {
    "F a": (2, 3),
    "F a & F b": (4, 9),
    "F a & F b & F c": (8, 27),
    "F(a & F(b & F c))": (4, 10),
    "F(beaver & F goal)": (3, 6),
    "G !a": (2, 3),
    "G(p -> F q)": (2, 4),
    "F goal & G !empty": (3, 6),
    "F goal": (2, 3),
    "F I1 & F I2": (4, 9),
    "true": (1, 1),
    "false": (1, 1),
}

PRODUCT_SIZES = [
    ("F goal", "F I1 & F I2", (8, 27)),  # Example 4.2 (Table A.1)
    ("F(beaver & F goal)", "F door_1 & F door_2", (12, 54)),  # Exp. 4.7 (Table A.1)
    ("F goal & G !empty", "F low", (6, 18)),  # Exp. 4.10 (Table A.4)
]


@pytest.mark.parametrize("formula", SIZES)
def test_sizes(formula):
    aut = translate(formula)
    assert (aut.n_states, aut.n_edges) == SIZES[formula]


@pytest.mark.parametrize("sys_obj,test_obj,size", PRODUCT_SIZES)
def test_specification_product_sizes(sys_obj, test_obj, size):
    b_sys, b_test = translate(sys_obj), translate(test_obj)
    b_pi = product(b_sys, b_test)
    assert (b_pi.n_states, b_pi.n_edges) == size
    assert len(b_pi.acceptance) == 2
    # Def. 2.5: F = F1 x F2; both component sets are kept
    f_sys, f_test = b_pi.acceptance
    assert b_pi.accepting == f_sys & f_test
    for i, (qs, qt) in enumerate(b_pi.components):
        assert (i in f_sys) == (qs in b_sys.accepting)
        assert (i in f_test) == (qt in b_test.accepting)


def test_product_steps_both_components():
    b_sys, b_test = translate("F goal"), translate("F I1 & F I2")
    b_pi = product(b_sys, b_test)
    word = [{"I1"}, {"I2"}, {"goal"}]
    runs = b_pi.run(word)
    assert [b_pi.components[q] for q in runs] == list(zip(b_sys.run(word), b_test.run(word)))
    assert runs[-1] in b_pi.accepting


def test_state_names_follow_progression():
    aut = translate("F(beaver & F goal)")
    assert aut.names[aut.initial] == "F(beaver & F goal)"
    after_beaver = aut.step(aut.initial, {"beaver"})
    assert aut.names[after_beaver] == "F goal | F(beaver & F goal)"
    assert aut.names[aut.step(after_beaver, {"goal"})] == "true"


def test_reaction_acceptance_means_nothing_pending():
    aut = translate("G(p -> F q)")
    q0 = aut.initial
    pending = aut.step(q0, {"p"})
    assert q0 in aut.accepting and pending not in aut.accepting
    assert aut.step(pending, set()) == pending
    assert aut.step(pending, {"q"}) == q0
    assert aut.step(q0, {"p", "q"}) == q0


# --- exactness: the automaton accepts a lasso iff the monitor (direct semantics) says true ---


# drawing the formulas is most of this test's time (hypothesis); a lasso is one draw per step:
# 1000 formulas with 6 lassos each check as many words as 2000 with 3 did, in half the time
@settings(max_examples=1000, deadline=None, suppress_health_check=list(HealthCheck))
@given(fragment(), st.lists(lasso(), min_size=6, max_size=6))
def test_automaton_agrees_with_semantics(formula, words):
    aut = translate(formula)
    for prefix, loop in words:
        assert aut.accepts_lasso(prefix, loop) == evaluate_lasso(formula, prefix, loop)


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(fragment(max_leaves=6))
def test_successors_of_a_state_are_its_successor_at_each_letter(formula):
    """The exploration's successors (each residual progressed once per value of its care bits,
    states built once per combination) against progressing the state letter by letter."""
    from collections import deque

    from avtest.logic.automata import _Builder
    from avtest.logic.ltl import atoms, nnf

    f = formula
    builder = _Builder(nnf(f), atoms(f), str(f), False)
    letters = np.arange(1 << len(atoms(f)), dtype=np.int64)
    start = builder.initial()
    seen, queue = {start}, deque([start])
    while queue and len(seen) < 200:
        state = queue.popleft()
        care = builder.care(state)
        distinct = np.unique(letters & care)
        targets, which = builder.successors(state, care, distinct)
        expected = [builder.successor(state, int(m)) for m in distinct]
        assert [targets[j] for j in which] == expected
        # new states are met in the order the letters first reach them (the numbering of the
        # letter-by-letter exploration; two combinations may make one state)
        assert list(dict.fromkeys(targets)) == list(dict.fromkeys(expected))
        for t in targets:
            if t not in seen:
                seen.add(t)
                queue.append(t)


@settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
@given(fragment(), st.lists(lasso(), min_size=3, max_size=3))
def test_reduction_keeps_language_and_is_a_fixpoint(formula, words):
    full = translate(formula, reduce=False)
    reduced = translate(formula)
    assert reduced.n_states <= full.n_states
    for prefix, loop in words:
        assert full.accepts_lasso(prefix, loop) == reduced.accepts_lasso(prefix, loop)
    # no two states of the reduced automaton are bisimilar: reducing again changes nothing
    again = _requotient(reduced)
    assert again == reduced.n_states


def _requotient(aut):
    from avtest.logic.automata import _reduce

    acc = np.array([q in aut.accepting for q in range(aut.n_states)])
    table, _, _ = _reduce(aut.table, [acc], aut.initial)
    return table.shape[0]


@settings(max_examples=200, deadline=None, suppress_health_check=list(HealthCheck))
@given(fragment())
def test_guards_partition_the_alphabet(formula):
    aut = translate(formula)
    for q in range(aut.n_states):
        targets = sorted({int(r) for r in aut.table[q]})
        guards = {r: aut.guard(q, r) for r in targets}
        for mask in range(1 << len(aut.aps)):
            val = {str(ap): bool(mask >> i & 1) for i, ap in enumerate(aut.aps)}
            holding = [r for r, g in guards.items() if _holds(g, aut.aps, mask)]
            assert holding == [aut.step(q, mask)], (q, val, guards)


def _holds(guard, aps, mask):
    from avtest.logic.ltl import And, Const, Not, Or

    index = {ap: i for i, ap in enumerate(aps)}

    def ev(g):
        if isinstance(g, Const):
            return g.value
        if isinstance(g, Not):
            return not ev(g.arg)
        if isinstance(g, And):
            return all(ev(a) for a in g.args)
        if isinstance(g, Or):
            return any(ev(a) for a in g.args)
        return bool(mask >> index[g] & 1)

    return ev(guard)


# --- building over the letters that occur ---


ALL_STEPS = [
    {**dict(zip(PROPS, bits)), VARIABLE: x}
    for bits in itertools.product([False, True], repeat=len(PROPS))
    for x in X_VALUES
]


@settings(max_examples=200, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    fragment(),
    st.lists(st.sampled_from(ALL_STEPS), min_size=1, max_size=5, unique_by=str),
    st.data(),
)
def test_lazy_letters_agree_with_full_alphabet(formula, letters, data):
    full = translate(formula)
    lazy = translate(formula, letters=letters)
    assert lazy.n_states <= full.n_states
    for _ in range(3):
        prefix = data.draw(st.lists(st.sampled_from(letters), max_size=3))
        loop = data.draw(st.lists(st.sampled_from(letters), min_size=1, max_size=3))
        assert lazy.accepts_lasso(prefix, loop) == full.accepts_lasso(prefix, loop)


def test_lazy_build_rejects_unknown_letters():
    aut = translate("F a & G !b", letters=[["a"], []])
    assert aut.columns is not None and len(aut.columns) == 2
    assert aut.step(aut.initial, ["a"]) in aut.accepting
    with pytest.raises(SpecError, match="not among the letters"):
        aut.step(aut.initial, ["b"])


def test_lazy_build_never_enumerates_the_full_alphabet():
    props = [f"p{i}" for i in range(30)]
    formula = (
        " & ".join(f"F {p}" for p in props[:3]) + " & " + " & ".join(f"G !{p}" for p in props[3:])
    )
    with pytest.raises(SpecError, match="too large"):
        translate(formula)
    labels = [[], ["p0"], ["p1"], ["p2"], ["p5"]]
    aut = translate(formula, letters=labels)
    assert aut.table.shape[1] == len(labels)
    assert aut.accepts_lasso([["p0"], ["p1"], ["p2"]], [[]])
    assert not aut.accepts_lasso([["p0"], ["p1"], ["p5"], ["p2"]], [[]])


def test_comparisons_are_atoms_evaluated_on_valuations():
    aut = translate("F(x >= 2) & G(x != 1)")
    assert aut.accepts_lasso([{"x": 0}, {"x": 2}], [{"x": 0}])
    assert not aut.accepts_lasso([{"x": 1}, {"x": 2}], [{"x": 0}])
    assert all(holds_atom(ap, {"x": 2}) in (True, False) for ap in aut.aps)


# --- the fragment ---


@pytest.mark.parametrize(
    "formula,kind",
    [
        ("F a & X(b U c)", "cosafe"),
        ("G(a -> X b) & (c W d)", "safety"),
        ("G F a", "recurrence"),
        ("G(p -> F q)", "recurrence"),
        ("G(p -> F q) & G(r -> F s) & F goal & G !crash", "mixed"),
        ("!G a", "cosafe"),
        ("!(F a)", "safety"),
    ],
)
def test_classify(formula, kind):
    assert classify(formula) == kind


@pytest.mark.parametrize(
    "formula", ["F G a", "G F G a", "G(a -> F(b & X c))", "F(a & G b)", "a U G b"]
)
def test_outside_the_fragment(formula):
    if spot_available():
        pytest.skip("Spot is installed: formulas outside the fragment go to Spot")
    with pytest.raises(SpecError) as info:
        translate(formula)
    assert FRAGMENT in str(info.value)
    with pytest.raises(SpecError):
        translate(formula, backend="avtest")


def test_generalized_buchi_is_degeneralized():
    aut = translate("G F a & G F b")
    assert len(aut.acceptance) == 1
    assert aut.accepts_lasso([], [["a"], ["b"]])
    assert not aut.accepts_lasso([["a", "b"]], [["a"]])
    assert aut.accepts_lasso([], [["a", "b"]])


# --- output formats ---


def test_json_shape():
    data = translate("F a & F b").to_json()
    assert data["n_states"] == 4 and data["n_edges"] == 9
    assert data["initial"] == 0 and len(data["accepting"]) == 1
    assert len(data["transitions"]) == 9
    assert {
        t["guard"] for t in data["transitions"] if t["src"] == t["dst"] == data["accepting"][0]
    } == {"true"}


def test_dot_and_hoa():
    aut = translate("G(p -> F q)")
    dot = aut.to_dot()
    assert dot.startswith("digraph") and dot.count("->") == 1 + aut.n_edges
    hoa = aut.to_hoa()
    assert "States: 2" in hoa and "Acceptance: 1 Inf(0)" in hoa and hoa.strip().endswith("--END--")


# --- Spot, when it is there ---


@pytest.mark.skipif(
    not spot_available(), reason="Spot is not installed (not on the package registries we use)"
)
@settings(max_examples=500, deadline=None, suppress_health_check=list(HealthCheck))
@given(fragment())
def test_language_equivalent_to_spot(formula):
    import spot

    from avtest.logic.automata import spot_formula

    ours = translate(formula)
    text, back = spot_formula(parse(formula))
    name_of = {atom: name for name, atom in back.items()}
    theirs = spot.automaton(ours.to_hoa([name_of[a] for a in ours.aps]))
    assert spot.are_equivalent(theirs, spot.formula(text))
