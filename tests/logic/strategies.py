"""Hypothesis strategies: random formulas (any LTL, and the translator's fragment) and lassos."""

from __future__ import annotations

from hypothesis import strategies as st

from avtest.logic.ltl import (
    FALSE,
    TRUE,
    And,
    Compare,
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
)

PROPS = ("a", "b", "c")
VARIABLE = "x"  # an integer variable with values 0..2 in random lassos
X_VALUES = (0, 1, 2)

prop = st.sampled_from([Prop(p) for p in PROPS])
comparison = st.builds(
    Compare,
    st.just(VARIABLE),
    st.sampled_from(["=", "!=", "<", "<=", ">", ">="]),
    st.sampled_from(X_VALUES),
)
atom = st.one_of(prop, prop, comparison)


def _nary(cls, children):
    return st.lists(children, min_size=2, max_size=3).map(lambda xs: cls(tuple(xs)))


def propositional(max_leaves: int = 4) -> st.SearchStrategy[Formula]:
    """Boolean combinations of atoms and (rarely) constants."""
    base = st.one_of(atom, atom, atom, atom, atom, st.sampled_from([TRUE, FALSE]))
    return st.recursive(
        base,
        lambda kids: st.one_of(
            kids.map(Not),
            _nary(And, kids),
            _nary(Or, kids),
            st.builds(Implies, kids, kids),
            st.builds(Equiv, kids, kids),
            st.builds(Xor, kids, kids),
        ),
        max_leaves=max_leaves,
    )


def any_formula(max_leaves: int = 10) -> st.SearchStrategy[Formula]:
    """Every operator of the syntax, nested arbitrarily (for parsing and printing)."""
    base = st.one_of(atom, st.just(TRUE), st.just(FALSE))
    unary = [Not, Next, Finally, Globally]
    binary = [Implies, Equiv, Xor, Until, Release, WeakUntil, StrongRelease]
    return st.recursive(
        base,
        lambda kids: st.one_of(
            *[kids.map(u) for u in unary],
            *[st.builds(b, kids, kids) for b in binary],
            _nary(And, kids),
            _nary(Or, kids),
        ),
        max_leaves=max_leaves,
    )


def _temporal(ops_unary, ops_binary, leaf, max_leaves):
    return st.recursive(
        leaf,
        lambda kids: st.one_of(
            *[kids.map(u) for u in ops_unary],
            *[st.builds(b, kids, kids) for b in ops_binary],
            _nary(And, kids),
            _nary(Or, kids),
        ),
        max_leaves=max_leaves,
    )


def cosafe(max_leaves: int = 5) -> st.SearchStrategy[Formula]:
    """X F U M, & and | over propositional formulas."""
    return _temporal([Next, Finally], [Until, StrongRelease], propositional(2), max_leaves)


def safety(max_leaves: int = 5) -> st.SearchStrategy[Formula]:
    """X G R W, & and | over propositional formulas."""
    return _temporal([Next, Globally], [Release, WeakUntil], propositional(2), max_leaves)


def recurrence() -> st.SearchStrategy[Formula]:
    """G F q and G(p -> F q) with p, q propositional."""
    p, q = propositional(2), propositional(2)
    return st.one_of(
        q.map(lambda x: Globally(Finally(x))),
        st.builds(lambda x, y: Globally(Implies(x, Finally(y))), p, q),
    )


def fragment(max_leaves: int = 4) -> st.SearchStrategy[Formula]:
    """The translator's fragment: conjunctions and disjunctions of the three kinds (and negated
    co-safety/safety parts, which are safety/co-safety)."""
    part = st.one_of(
        cosafe(),
        safety(),
        recurrence(),
        recurrence(),
        cosafe().map(Not),
        safety().map(Not),
    )
    return st.recursive(
        part, lambda kids: st.one_of(_nary(And, kids), _nary(Or, kids)), max_leaves=max_leaves
    )


_STEPS = 2 ** len(PROPS) * len(X_VALUES)


def _step(draw) -> dict:
    """One valuation, drawn as one number (one draw instead of four; it shrinks to all false
    and the first value of x, as the four draws did)."""
    code = draw(st.integers(0, _STEPS - 1))
    step = {p: bool(code >> i & 1) for i, p in enumerate(PROPS)}
    step[VARIABLE] = X_VALUES[code >> len(PROPS)]
    return step


@st.composite
def lasso(draw, max_prefix: int = 4, max_loop: int = 4) -> tuple[list[dict], list[dict]]:
    """A lasso word (prefix, loop) over valuations of a, b, c and x."""
    prefix = [_step(draw) for _ in range(draw(st.integers(0, max_prefix)))]
    loop = [_step(draw) for _ in range(draw(st.integers(1, max_loop)))]
    return prefix, loop
