"""Monitors: the truth of an LTL formula on a finite trace extended by its last state forever.

Section 4.2 judges a finite execution by repeating its last state: a finite trace s_0 … s_n is
read as the infinite word s_0 … s_{n-1} (s_n)^ω. More generally any lasso u v^ω can be judged.
Truth is computed directly from the semantics of LTL by fixpoints over the lasso's positions,
independently of the automata in :mod:`avtest.logic.automata`, so the two can check each other.

A trace step is either a collection of the atomic propositions that hold (``["a", "goal"]``), or
a mapping from names to values (``{"a": true, "x": 3, "v": "high"}``). Propositions missing from a
step are false. In a comparison an identifier is the step's value of that variable if the step
has it, otherwise an enumeration constant (``v = high``).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

from avtest.errors import TraceError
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

__all__ = [
    "Step",
    "Valuation",
    "as_valuation",
    "evaluate",
    "evaluate_lasso",
    "positions",
    "progress",
    "holds_atom",
]

Value = bool | int | str
Valuation = Mapping[str, Value]
Step = Valuation | Iterable[str]


def as_valuation(step: Step, index: int | None = None) -> dict[str, Value]:
    """A trace step as a mapping from names to values (a label set maps its names to true)."""
    if isinstance(step, Mapping):
        out: dict[str, Value] = {}
        for k, v in step.items():
            if not isinstance(k, str) or not isinstance(v, (bool, int, str)):
                where = "" if index is None else f"step {index}: "
                raise TraceError(
                    f"{where}{k!r} has value {v!r}; expected true/false, an integer or a name"
                )
            out[k] = v
        return out
    if isinstance(step, str):
        where = "" if index is None else f"step {index}: "
        raise TraceError(
            f"{where}a step is a list of propositions or an object, not the text {step!r}"
        )
    try:
        names = list(step)
    except TypeError:
        where = "" if index is None else f"step {index}: "
        raise TraceError(
            f"{where}a step is a list of propositions or an object, got {step!r}"
        ) from None
    for n in names:
        if not isinstance(n, str):
            where = "" if index is None else f"step {index}: "
            raise TraceError(f"{where}proposition names must be text, got {n!r}")
    return {n: True for n in names}


def _resolve(term: str | int, val: Valuation) -> tuple[Value, bool]:
    """(value, known): a known variable's value, else the name itself as a constant."""
    if isinstance(term, int):
        return term, True
    if term in val:
        return val[term], True
    return term, False


_ORDER_OPS = {
    "<": lambda a, b: a < b,
    "<=": lambda a, b: a <= b,
    ">": lambda a, b: a > b,
    ">=": lambda a, b: a >= b,
}


def holds_atom(atom: Formula, val: Valuation) -> bool:
    """Truth of an atomic proposition or comparison in one valuation."""
    if isinstance(atom, Prop):
        v = val.get(atom.name, False)
        if isinstance(v, bool):
            return v
        if isinstance(v, int) and v in (0, 1):
            return bool(v)
        raise TraceError(f"{atom.name} is used as a proposition but has the value {v!r}")
    if isinstance(atom, Compare):
        left, lknown = _resolve(atom.left, val)
        right, rknown = _resolve(atom.right, val)
        # An unknown name is an enumeration constant only opposite a variable of the step.
        for term, known, other_is_variable in (
            (atom.left, lknown, rknown and isinstance(atom.right, str)),
            (atom.right, rknown, lknown and isinstance(atom.left, str)),
        ):
            if not known and not other_is_variable:
                raise TraceError(f"no value for the variable {term} of {atom} in this step")
        if atom.op == "=":
            return left == right
        if atom.op == "!=":
            return left != right
        if isinstance(left, str) or isinstance(right, str):
            raise TraceError(f"{atom} compares {left!r} with {right!r}; '{atom.op}' needs integers")
        return _ORDER_OPS[atom.op](left, right)
    raise TypeError(f"not an atom: {atom}")


def _atom_values(atom: Formula, steps: Sequence[Valuation]) -> list[bool]:
    """:func:`holds_atom` at every step; a comparison of a variable every step has with an
    integer is read straight from the steps (the same answers, without a call per step)."""
    if isinstance(atom, Compare) and isinstance(atom.left, str) and isinstance(atom.right, int):
        name, number = atom.left, atom.right
        if all(name in s for s in steps):
            column = [s[name] for s in steps]
            if atom.op == "=":
                return [v == number for v in column]
            if atom.op == "!=":
                return [v != number for v in column]
            if all(isinstance(v, int) for v in column):
                op = _ORDER_OPS[atom.op]
                return [op(v, number) for v in column]
    return [holds_atom(atom, s) for s in steps]


def _lasso_values(f: Formula, steps: Sequence[Valuation], loop_start: int) -> list[bool]:
    """Truth of f at every position of the lasso steps[:loop_start] (steps[loop_start:])^ω."""
    n = len(steps)
    succ = list(range(1, n)) + [loop_start]
    memo: dict[Formula, list[bool]] = {}

    def fixpoint(init: list[bool], update) -> list[bool]:
        val = init[:]
        changed = True
        while changed:
            changed = False
            for i in range(n - 1, -1, -1):
                new = update(i, val)
                if new != val[i]:
                    val[i] = new
                    changed = True
        return val

    def values(g: Formula) -> list[bool]:
        if g in memo:
            return memo[g]
        if isinstance(g, Const):
            out = [g.value] * n
        elif isinstance(g, (Prop, Compare)):
            out = _atom_values(g, steps)
        elif isinstance(g, Not):
            out = [not v for v in values(g.arg)]
        elif isinstance(g, And):
            parts = [values(a) for a in g.args]
            out = [all(column) for column in zip(*parts)] if parts else [True] * n
        elif isinstance(g, Or):
            parts = [values(a) for a in g.args]
            out = [any(column) for column in zip(*parts)] if parts else [False] * n
        elif isinstance(g, Implies):
            a, b = values(g.left), values(g.right)
            out = [(not x) or y for x, y in zip(a, b)]
        elif isinstance(g, Equiv):
            a, b = values(g.left), values(g.right)
            out = [x == y for x, y in zip(a, b)]
        elif isinstance(g, Xor):
            a, b = values(g.left), values(g.right)
            out = [x != y for x, y in zip(a, b)]
        elif isinstance(g, Next):
            a = values(g.arg)
            out = [a[succ[i]] for i in range(n)]
        elif isinstance(g, Finally):
            a = values(g.arg)
            out = fixpoint([False] * n, lambda i, v: a[i] or v[succ[i]])
        elif isinstance(g, Globally):
            a = values(g.arg)
            out = fixpoint([True] * n, lambda i, v: a[i] and v[succ[i]])
        elif isinstance(g, Until):  # least fixpoint of b | (a & X self)
            a, b = values(g.left), values(g.right)
            out = fixpoint([False] * n, lambda i, v: b[i] or (a[i] and v[succ[i]]))
        elif isinstance(g, WeakUntil):  # greatest fixpoint of the same equation
            a, b = values(g.left), values(g.right)
            out = fixpoint([True] * n, lambda i, v: b[i] or (a[i] and v[succ[i]]))
        elif isinstance(g, Release):  # greatest fixpoint of b & (a | X self)
            a, b = values(g.left), values(g.right)
            out = fixpoint([True] * n, lambda i, v: b[i] and (a[i] or v[succ[i]]))
        elif isinstance(g, StrongRelease):  # least fixpoint of the same equation
            a, b = values(g.left), values(g.right)
            out = fixpoint([False] * n, lambda i, v: b[i] and (a[i] or v[succ[i]]))
        else:
            raise TypeError(f"not a formula: {g!r}")
        memo[g] = out
        return out

    return values(f)


def _valuations(steps: Iterable[Step], offset: int = 0) -> list[dict[str, Value]]:
    return [as_valuation(s, offset + i) for i, s in enumerate(steps)]


def evaluate_lasso(formula: Formula | str, prefix: Sequence[Step], loop: Sequence[Step]) -> bool:
    """Truth of the formula on the infinite word prefix · loop^ω (loop must be non-empty)."""
    if not loop:
        raise TraceError("the loop of a lasso must have at least one step")
    f = parse(formula)
    steps = _valuations(list(prefix) + list(loop))
    return _lasso_values(f, steps, len(prefix))[0]


def positions(formula: Formula | str, trace: Sequence[Step]) -> list[bool]:
    """Truth of the formula at each position of the trace extended by its last step forever."""
    if not trace:
        raise TraceError("the trace is empty")
    steps = _valuations(trace)
    return _lasso_values(parse(formula), steps, len(steps) - 1)


def evaluate(formula: Formula | str, trace: Sequence[Step]) -> bool:
    """Truth of the formula on the finite trace extended by its last step forever (Sec. 4.2)."""
    return positions(formula, trace)[0]


def progress(formula: Formula | str, trace: Sequence[Step]) -> list[bool]:
    """Per step k, the verdict on the trace cut after step k (what a report shows over time)."""
    if not trace:
        raise TraceError("the trace is empty")
    f = parse(formula)
    steps = _valuations(trace)
    return [_lasso_values(f, steps[: k + 1], k)[0] for k in range(len(steps))]
