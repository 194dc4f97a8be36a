from fractions import Fraction

import pytest

from avtest.diagnostics.terms import Term, parse_terms
from avtest.errors import SpecError


def keys(text):
    return [t.key() for t in parse_terms(text)]


def test_forms_of_one_inequality_have_one_key():
    assert keys("n + i <= 3") == keys("-n - i >= -3") == keys("2n + 2i <= 6") == keys("i <= 3 - n")
    assert keys("1 - n_T - v <= safe") == keys("n_T + v + safe >= 1")
    assert keys("t <= 3v") == keys("t <= 3*v") == keys("t - 3 v <= 0")


def test_equality_and_chain_give_two_terms():
    (le, ge) = parse_terms("o = i")
    assert le.holds({"o": Fraction(1), "i": Fraction(1)}) and ge.holds({"o": 1, "i": 1})
    assert not le.holds({"o": Fraction(2), "i": Fraction(1)})
    lo, hi = parse_terms("0 <= dist <= 1")
    assert [str(lo), str(hi)] == ["dist >= 0", "dist <= 1"]


def test_printing():
    assert str(parse_terms("n_T <= n_P")[0]) == "n_T <= n_P"
    assert str(parse_terms("i - o <= 3")[0]) == "i - o <= 3"
    assert str(parse_terms("m >= 1")[0]) == "m >= 1"


def test_exact_evaluation():
    (t,) = parse_terms("0.1x + 0.2y <= 0.3")
    assert t.holds({"x": Fraction(1), "y": Fraction(1)})  # exact, unlike 0.1 + 0.2 in floats
    assert not t.holds({"x": Fraction(1), "y": Fraction(11, 10)})


@pytest.mark.parametrize(
    "bad",
    ["x + <= 3", "x < 3", "x 3 <= 1", "x + y", "3 <= 4", "x <= 2 *", "x ** 2 <= 1", "x <= $"],
)
def test_malformed(bad):
    with pytest.raises(SpecError):
        parse_terms(bad)


def test_term_make_drops_zeros():
    t = Term.make({"x": Fraction(0), "y": Fraction(2)}, Fraction(4))
    assert t.vars == {"y"} and t.key() == parse_terms("y <= 2")[0].key()
