"""Tests of avtest.logic.ltl: parsing, printing, precedence, syntax errors, NNF, simplification."""

from __future__ import annotations

import pickle

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from avtest.errors import AvtestError, SpecError
from avtest.logic.ltl import (
    FALSE,
    TRUE,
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
    atoms,
    conj,
    disj,
    is_propositional,
    neg,
    nnf,
    parse,
)
from avtest.logic.monitor import evaluate_lasso
from tests.logic.strategies import any_formula, lasso

A, B, C = Prop("a"), Prop("b"), Prop("c")

MANY = settings(
    max_examples=2000,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
SOME = settings(
    max_examples=400,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


def cmp(left, op, right) -> Compare:
    return Compare(left, op, right)


def walk(f: Formula):
    """Every node of f (own traversal, independent of ltl.subformulas)."""
    yield f
    for child in f.children:
        yield from walk(child)


# ---------------------------------------------------------------------------------------------
# Round trip


@MANY
@given(any_formula())
def test_round_trip_parse_of_str_is_identity(f):
    text = str(f)
    g = parse(text)
    assert g == f
    assert str(g) == text
    assert pickle.loads(pickle.dumps(f)) == f  # formulas travel to worker processes


# Names that are not plain identifiers: quotes, backslashes, spaces, keywords, F/G/X initials.
name_text = st.one_of(
    st.text(min_size=1, max_size=6),
    st.sampled_from(
        [
            "Goal",
            "Xray",
            "F",
            "G",
            "X",
            "U",
            "R",
            "W",
            "M",
            "xor",
            "true",
            "false",
            "1",
            "0",
            "-3",
            'say "hi"',
            "back\\slash",
            "a b",
            "\\",
            '"',
            "é",
        ]
    ),
)


@SOME
@given(name_text)
def test_round_trip_of_arbitrary_names(name):
    p = Prop(name)
    for f in (
        p,
        Not(p),
        Finally(p),
        Until(p, Globally(p)),
        And((p, A)),
        Compare(name, "=", 1),
        Compare("x", "!=", name),
        Compare(name, "<=", name),
    ):
        text = str(f)
        assert parse(text) == f, text
        assert str(parse(text)) == text


# ---------------------------------------------------------------------------------------------
# Precedence and associativity

PRECEDENCE = [
    ("a | b & c", Or((A, And((B, C))))),
    ("a & b | c", Or((And((A, B)), C))),
    ("a -> b -> c", Implies(A, Implies(B, C))),
    ("(a -> b) -> c", Implies(Implies(A, B), C)),
    ("a <-> b <-> c", Equiv(A, Equiv(B, C))),
    ("a -> b <-> c", Implies(A, Equiv(B, C))),
    ("a <-> b -> c", Equiv(A, Implies(B, C))),
    ("a U b U c", Until(A, Until(B, C))),
    ("(a U b) U c", Until(Until(A, B), C)),
    ("a R b W c", Release(A, WeakUntil(B, C))),
    ("a M b U c", StrongRelease(A, Until(B, C))),
    ("a W b R c", WeakUntil(A, Release(B, C))),
    ("a xor b xor c", Xor(Xor(A, B), C)),
    ("a xor (b xor c)", Xor(A, Xor(B, C))),
    ("a xor b | c", Xor(A, Or((B, C)))),
    ("a | b xor c", Xor(Or((A, B)), C)),
    ("a -> b xor c", Implies(A, Xor(B, C))),
    ("a xor b -> c", Implies(Xor(A, B), C)),
    ("! a U b", Until(Not(A), B)),
    ("!(a U b)", Not(Until(A, B))),
    ("F a & b", And((Finally(A), B))),
    ("F (a & b)", Finally(And((A, B)))),
    ("X a U b", Until(Next(A), B)),
    ("G a | F b", Or((Globally(A), Finally(B)))),
    ("a U b & c", And((Until(A, B), C))),
    ("a & b U c", And((A, Until(B, C)))),
    ("a U b | c U a", Or((Until(A, B), Until(C, A)))),
    ("x <= 3 & y = 1", And((cmp("x", "<=", 3), cmp("y", "=", 1)))),
    ("! x = 1", Not(cmp("x", "=", 1))),
    ("F x > 2", Finally(cmp("x", ">", 2))),
    ("x < 1 U y >= 2", Until(cmp("x", "<", 1), cmp("y", ">=", 2))),
    ("a & b & c", And((A, B, C))),
    ("(a & b) & c", And((And((A, B)), C))),
    ("a & (b & c)", And((A, And((B, C))))),
    ("a | b | c", Or((A, B, C))),
    ("(a | b) | c", Or((Or((A, B)), C))),
    ("!!a", Not(Not(A))),
    ("X X a", Next(Next(A))),
    ("G F a", Globally(Finally(A))),
    ("((a))", A),
]


@pytest.mark.parametrize(("text", "expected"), PRECEDENCE, ids=[t for t, _ in PRECEDENCE])
def test_precedence_and_associativity(text, expected):
    assert parse(text) == expected


PRINTED = [
    (Or((A, And((B, C)))), "a | b & c"),
    (And((Or((A, B)), C)), "(a | b) & c"),
    (And((And((A, B)), C)), "(a & b) & c"),
    (And((A, B, C)), "a & b & c"),
    (Until(Until(A, B), C), "(a U b) U c"),
    (Until(A, Until(B, C)), "a U b U c"),
    (Xor(Xor(A, B), C), "a xor b xor c"),
    (Xor(A, Xor(B, C)), "a xor (b xor c)"),
    (Implies(Implies(A, B), C), "(a -> b) -> c"),
    (Implies(A, Implies(B, C)), "a -> b -> c"),
    (Not(Until(A, B)), "!(a U b)"),
    (Until(Not(A), B), "!a U b"),
    (Finally(A), "F a"),
    (Not(A), "!a"),
    (Next(Not(A)), "X !a"),
    (Globally(Finally(A)), "G F a"),
    (Finally(And((A, B))), "F(a & b)"),
    (And((Finally(A), B)), "F a & b"),
    (Until(A, And((B, C))), "a U (b & c)"),
    (And((Until(A, B), C)), "a U b & c"),
    (Or((TRUE, FALSE)), "true | false"),
    (cmp("x", "<=", 3), "x <= 3"),
]


@pytest.mark.parametrize(("formula", "text"), PRINTED, ids=[t for _, t in PRINTED])
def test_printing_uses_fewest_parentheses(formula, text):
    assert str(formula) == text
    assert parse(text) == formula


# ---------------------------------------------------------------------------------------------
# Aliases, Spot-style words, quoted names

ALIASES = [
    ("a && b", And((A, B))),
    ("a /\\ b", And((A, B))),
    ("a || b", Or((A, B))),
    ("a \\/ b", Or((A, B))),
    ("a => b", Implies(A, B)),
    ("a <=> b", Equiv(A, B)),
    ("a ^ b", Xor(A, B)),
    ("~a", Not(A)),
    ("~ a && b", And((Not(A), B))),
    ("1", TRUE),
    ("0", FALSE),
    ("1 | 0", Or((TRUE, FALSE))),
    ("true & false", And((TRUE, FALSE))),
    ("x == 2", cmp("x", "=", 2)),
    ("a || b && c", Or((A, And((B, C))))),
    ("a => b <=> c", Implies(A, Equiv(B, C))),
    ("a ^ b ^ c", Xor(Xor(A, B), C)),
]


@pytest.mark.parametrize(("text", "expected"), ALIASES, ids=[t for t, _ in ALIASES])
def test_aliases(text, expected):
    assert parse(text) == expected


def test_alias_printing_is_canonical():
    assert str(parse("a && b || ~c")) == "a & b | !c"
    assert str(parse("a => b <=> c")) == "a -> b <-> c"
    assert str(parse("a ^ b")) == "a xor b"
    assert str(parse("1 /\\ 0")) == "true & false"


def test_spot_style_words_start_with_an_operator():
    assert parse("GFa") == Globally(Finally(A))
    assert parse("GFa") == parse("G F a")
    assert parse("XFGa") == Next(Finally(Globally(A)))
    assert parse("Fa U b") == Until(Finally(A), B)
    assert parse("Goal") == Globally(Prop("oal"))
    assert parse("Xor") == Next(Prop("or"))


def test_quoted_names():
    assert parse('"Goal"') == Prop("Goal")
    assert parse('F "Goal"') == Finally(Prop("Goal"))
    assert parse('"a b" & "U"') == And((Prop("a b"), Prop("U")))
    assert parse('"say \\"hi\\""') == Prop('say "hi"')
    assert parse('"true"') == Prop("true")


def test_names_that_would_be_read_otherwise_are_printed_quoted():
    assert str(Prop("Goal")) == '"Goal"'
    assert parse(str(Prop("Goal"))) == Prop("Goal")
    assert str(Finally(Prop("Goal"))) == 'F "Goal"'
    assert str(Prop("true")) == '"true"'
    assert str(Prop("U")) == '"U"'
    assert str(Prop("xor")) == '"xor"'
    assert str(Prop("a b")) == '"a b"'
    assert str(Prop("goal")) == "goal"
    assert str(Prop("x_1")) == "x_1"


def test_prop_needs_a_name():
    with pytest.raises(SpecError):
        Prop("")


# ---------------------------------------------------------------------------------------------
# Comparisons

COMPARISONS = [
    ("x <= 3", cmp("x", "<=", 3)),
    ("v = 0", cmp("v", "=", 0)),
    ("x != y", cmp("x", "!=", "y")),
    ("3 >= x", cmp(3, ">=", "x")),
    ("x > -2", cmp("x", ">", -2)),
    ("-1 < x", cmp(-1, "<", "x")),
    ("v = high", cmp("v", "=", "high")),
    ("x < 10", cmp("x", "<", 10)),
]


@pytest.mark.parametrize(("text", "expected"), COMPARISONS, ids=[t for t, _ in COMPARISONS])
def test_comparisons_parse_and_print(text, expected):
    f = parse(text)
    assert f == expected
    assert isinstance(f, Compare)
    assert str(f) == text


def test_double_equals_prints_as_single():
    f = parse("x == 2")
    assert f == Compare("x", "=", 2)
    assert f.op == "="
    assert str(f) == "x = 2"
    assert Compare("x", "==", 2) == Compare("x", "=", 2)
    assert str(Compare("x", "==", 2)) == "x = 2"


def test_comparison_fields_and_variables():
    f = parse("3 >= x")
    assert (f.left, f.op, f.right) == (3, ">=", "x")
    assert parse("x != y").variables == ("x", "y")
    assert parse("x <= -4").right == -4


def test_bad_comparisons_are_rejected():
    with pytest.raises(SpecError):
        Compare(1, "<", 2)
    with pytest.raises(SpecError):
        Compare("x", "=>", 2)
    with pytest.raises(SpecError):
        parse("1 < 2")


# ---------------------------------------------------------------------------------------------
# Syntax errors

SYNTAX_ERRORS = [
    ("F (a", 5, "')'"),
    ("(a", 3, "')'"),
    ("a &", 4, "expected a formula"),
    ("a b", 3, "expected an operator or the end of the formula"),
    ("& a", 1, "expected a formula"),
    ("x <=", 5, "expected a variable or an integer"),
    ("x <= true", 6, "expected a variable or an integer"),
    ("5", 1, "comparison"),
    ("a & 7", 5, "comparison"),
    ("a $ b", 3, "unexpected character '$'"),
    ("a)", 2, "expected an operator or the end of the formula"),
    ("a U", 4, "expected a formula"),
    ("GFa &", 6, "expected a formula"),
    ("a & & b", 5, "expected a formula"),
    ("a -> ", 6, "expected a formula"),
    ('"abc', 1, "unexpected character '\"'"),
    ("()", 2, "expected a formula"),
]


@pytest.mark.parametrize(
    ("text", "column", "expected"), SYNTAX_ERRORS, ids=[t for t, _, _ in SYNTAX_ERRORS]
)
def test_syntax_errors_name_column_and_expectation(text, column, expected):
    with pytest.raises(SpecError) as info:
        parse(text)
    message = str(info.value)
    assert f"at column {column} " in message
    assert expected in message
    assert isinstance(info.value, AvtestError)


def test_unclosed_parenthesis_names_the_opening_column():
    with pytest.raises(SpecError) as info:
        parse("a & F (b")
    assert "at column 9 " in str(info.value)
    assert "'(' at column 7" in str(info.value)


@pytest.mark.parametrize("text", ["", "   ", "\t\n"])
def test_empty_formula(text):
    with pytest.raises(SpecError, match="empty"):
        parse(text)


def test_parse_rejects_non_text_and_passes_formulas_through():
    with pytest.raises(SpecError):
        parse(42)  # type: ignore[arg-type]
    f = And((A, B))
    assert parse(f) is f


# ---------------------------------------------------------------------------------------------
# Negation normal form


def assert_nnf_shape(f: Formula) -> None:
    for g in walk(f):
        assert not isinstance(g, (Implies, Equiv, Xor)), str(f)
        if isinstance(g, Not):
            assert isinstance(g.arg, (Prop, Compare)), str(f)


@MANY
@given(any_formula(), lasso())
def test_nnf_preserves_truth_and_has_nnf_shape(f, word):
    prefix, loop = word
    g = nnf(f)
    assert_nnf_shape(g)
    assert evaluate_lasso(g, prefix, loop) == evaluate_lasso(f, prefix, loop)


@MANY
@given(any_formula(), lasso())
def test_nnf_of_negation_is_the_complement(f, word):
    prefix, loop = word
    g = nnf(Not(f))
    assert_nnf_shape(g)
    assert evaluate_lasso(g, prefix, loop) == (not evaluate_lasso(f, prefix, loop))


NNF_EXAMPLES = [
    ("!(a U b)", Release(Not(A), Not(B))),
    ("!(a R b)", Until(Not(A), Not(B))),
    ("!(a W b)", StrongRelease(Not(A), Not(B))),
    ("!(a M b)", WeakUntil(Not(A), Not(B))),
    ("!F a", Globally(Not(A))),
    ("!G a", Finally(Not(A))),
    ("!X a", Next(Not(A))),
    ("!!a", A),
    ("a -> b", Or((Not(A), B))),
    ("!(a -> b)", And((A, Not(B)))),
    ("!(a & b)", Or((Not(A), Not(B)))),
    ("!(a | b)", And((Not(A), Not(B)))),
    ("a <-> b", Or((And((A, B)), And((Not(A), Not(B)))))),
    ("a xor b", Or((And((A, Not(B))), And((Not(A), B))))),
    ("F F a", Finally(A)),
    ("G G a", Globally(A)),
    ("a U true", TRUE),
    ("true U b", Finally(B)),
    ("false R b", Globally(B)),
    ("a W false", Globally(A)),
    ("a M true", Finally(A)),
    ("!true", FALSE),
    ("X false", FALSE),
    ("x = 1", cmp("x", "=", 1)),
    ("!(x = 1)", Not(cmp("x", "=", 1))),
    ("G (a -> F b)", Globally(Or((Not(A), Finally(B))))),
]


@pytest.mark.parametrize(("text", "expected"), NNF_EXAMPLES, ids=[t for t, _ in NNF_EXAMPLES])
def test_nnf_examples(text, expected):
    assert nnf(parse(text)) == expected


# ---------------------------------------------------------------------------------------------
# Simplifying constructors


def test_conj_examples():
    assert conj(A, B) == And((A, B))
    assert conj(A, conj(B, C)) == And((A, B, C))
    assert conj(And((A, B)), C) == And((A, B, C))
    assert conj(A, TRUE) == A
    assert conj(TRUE, TRUE) == TRUE
    assert conj() == TRUE
    assert conj(A) == A
    assert conj(A, FALSE, B) == FALSE
    assert conj(A, A) == A
    assert conj(A, B, A) == And((A, B))
    assert conj(A, Not(A)) == FALSE
    assert conj(Not(A), B, A) == FALSE
    assert conj(And((A, B)), Not(B)) == FALSE


def test_disj_examples():
    assert disj(A, B) == Or((A, B))
    assert disj(Or((A, B)), C) == Or((A, B, C))
    assert disj(A, disj(B, C)) == Or((A, B, C))
    assert disj(A, FALSE) == A
    assert disj() == FALSE
    assert disj(A, TRUE, B) == TRUE
    assert disj(A, A) == A
    assert disj(A, Not(A)) == TRUE
    assert disj(Or((Not(A), B)), A) == TRUE
    # conj and disj flatten only their own operator
    assert disj(And((A, B)), C) == Or((And((A, B)), C))


def test_conj_flattens_nested_conjunctions():
    # "Conjunction, flattened, without duplicates": a conjunction nested inside an argument
    # (as parse produces for "(a & b) & c") must be flattened too.
    assert conj(parse("(a & b) & c")) == And((A, B, C))
    assert conj(A, parse("b & (a & c)")) == And((A, B, C))
    assert disj(parse("(a | b) | c")) == Or((A, B, C))


def test_neg_and_operators():
    assert neg(TRUE) == FALSE
    assert neg(FALSE) == TRUE
    assert neg(A) == Not(A)
    assert neg(Not(A)) == A
    assert (A & B) == conj(A, B)
    assert (A | B) == disj(A, B)
    assert ~A == Not(A)
    assert ~~A == A
    assert (A & ~A) == FALSE


@SOME
@given(st.lists(any_formula(max_leaves=4), max_size=4), lasso())
def test_conj_disj_are_semantically_and_or(fs, word):
    prefix, loop = word
    truths = [evaluate_lasso(f, prefix, loop) for f in fs]
    c, d = conj(*fs), disj(*fs)
    assert evaluate_lasso(c, prefix, loop) == all(truths)
    assert evaluate_lasso(d, prefix, loop) == any(truths)
    for result, cls, unit in ((c, And, TRUE), (d, Or, FALSE)):
        if isinstance(result, cls):
            assert unit not in result.args
            assert len(set(result.args)) == len(result.args)


# ---------------------------------------------------------------------------------------------
# Immutability, hashing, equality, helpers


@pytest.mark.parametrize(
    ("formula", "attribute"),
    [
        (Prop("a"), "name"),
        (Const(True), "value"),
        (Compare("x", "=", 1), "op"),
        (Not(Prop("a")), "arg"),
        (And((Prop("a"), Prop("b"))), "args"),
        (Until(Prop("a"), Prop("b")), "left"),
        (Prop("a"), "something_new"),
    ],
)
def test_setting_an_attribute_raises(formula, attribute):
    before = str(formula)
    with pytest.raises(AttributeError):
        setattr(formula, attribute, Prop("z"))
    assert str(formula) == before


def test_deleting_an_attribute_raises():
    p = Prop("a")
    with pytest.raises(AttributeError):
        del p.name
    assert p.name == "a"


@SOME
@given(any_formula())
def test_equal_formulas_hash_equal_and_work_as_keys(f):
    g = parse(str(f))
    assert g == f
    assert hash(g) == hash(f)
    table = {f: "value"}
    assert table[g] == "value"
    assert g in {f}


def test_structural_equality():
    assert Prop("a") == Prop("a")
    assert Prop("a") != Prop("b")
    assert And((A, B)) == And([A, B])
    assert And((A, B)) != And((B, A))
    assert And((A, B)) != Or((A, B))
    assert Until(A, B) != WeakUntil(A, B)
    assert Release(A, B) != StrongRelease(A, B)
    assert Const(1) == TRUE
    assert Compare("x", "=", 1) != Compare("x", "!=", 1)
    assert A != "a"
    assert len({Prop("a"), Prop("a"), parse("a"), parse("b")}) == 2


def test_constructors_check_their_operands():
    with pytest.raises(ValueError):
        And((A,))
    with pytest.raises(TypeError):
        Not("a")  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        Until(A, "b")  # type: ignore[arg-type]


def test_atoms_and_is_propositional():
    f = parse("G (b -> F a) & x = 1 & a")
    assert atoms(f) == (A, B, cmp("x", "=", 1))
    assert atoms(TRUE) == ()
    assert is_propositional(parse("a & !b -> x = 1 xor c"))
    assert not is_propositional(parse("a & X b"))
    assert not is_propositional(parse("a | (b U c)"))
    assert not is_propositional(parse("!(a M b)"))


def test_a_text_is_parsed_once_and_a_bad_text_fails_every_time():
    assert parse("G (a -> F b)") is parse("G (a -> F b)")
    for _ in range(2):
        with pytest.raises(SpecError):
            parse("G (a ->")
