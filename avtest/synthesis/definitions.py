"""Propositions defined by arithmetic over a problem's state variables (problem files).

The thesis's experiments label states by conditions such as Exp. 4.10's low fuel,
1 ≤ f ≤ d − 2, or Exp. 4.6's samples that take precedence over low fuel. An LTL comparison
compares a variable with a variable or an integer; a definition may compute:

    lowfuel = "1 <= f <= d - 2 & !ice"

Grammar (the same operators as the objectives: ``!``, ``&``, ``|``, ``->``, parentheses;
comparisons ``= != < <= > >=``, chained as in ``1 <= f <= d - 2``; integer terms with ``+``,
``-``, ``*``, integers and the state's variables; a name alone is a proposition of the state,
an earlier definition among them). Each definition is evaluated on every state and labels the
states where it holds, so the objectives use it as any other proposition.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import replace

from avtest.errors import SpecError
from avtest.synthesis.transition_system import TransitionSystem

__all__ = ["compile_definition", "with_definitions"]

Predicate = Callable[[Mapping[str, int], frozenset[str]], bool]

_TOKEN = re.compile(r"\s*(?:(\d+)|([A-Za-z_][A-Za-z0-9_]*)|(<=|>=|!=|->|==|[<>=!&|()+\-*]))")
_COMPARE = ("=", "==", "!=", "<", "<=", ">", ">=")
_TEST = {
    "=": lambda a, b: a == b,
    "==": lambda a, b: a == b,
    "!=": lambda a, b: a != b,
    "<": lambda a, b: a < b,
    "<=": lambda a, b: a <= b,
    ">": lambda a, b: a > b,
    ">=": lambda a, b: a >= b,
}


def _tokens(text: str) -> list[str]:
    out, pos = [], 0
    text = text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            raise SpecError(f"definition {text!r}: unexpected {text[pos:].strip()[:10]!r}")
        out.append(m.group(m.lastindex))
        pos = m.end()
    return out


class _Parser:
    def __init__(self, text: str, variables: frozenset[str]):
        self.text, self.variables = text, variables
        self.toks, self.i = _tokens(text), 0

    def fail(self, what: str) -> SpecError:
        where = self.toks[self.i] if self.i < len(self.toks) else "the end"
        return SpecError(f"definition {self.text!r}: expected {what} at {where!r}")

    def peek(self) -> str | None:
        return self.toks[self.i] if self.i < len(self.toks) else None

    def take(self, tok: str | None = None) -> str:
        t = self.peek()
        if t is None or (tok is not None and t != tok):
            raise self.fail(repr(tok) if tok else "more")
        self.i += 1
        return t

    def parse(self) -> Predicate:
        p = self.implies()
        if self.peek() is not None:
            raise self.fail("an operator or the end")
        return p

    def implies(self) -> Predicate:
        left = self.disjunction()
        if self.peek() == "->":
            self.take()
            right = self.implies()
            return lambda v, p: (not left(v, p)) or right(v, p)
        return left

    def disjunction(self) -> Predicate:
        return self._chain("|", self.conjunction, any)

    def conjunction(self) -> Predicate:
        return self._chain("&", self.negation, all)

    def _chain(self, token: str, operand: Callable[[], Predicate], combine) -> Predicate:
        parts = [operand()]
        while self.peek() == token:
            self.take()
            parts.append(operand())
        return parts[0] if len(parts) == 1 else (lambda v, p: combine(f(v, p) for f in parts))

    def negation(self) -> Predicate:
        if self.peek() == "!":
            self.take()
            inner = self.negation()
            return lambda v, p: not inner(v, p)
        return self.atom()

    def atom(self) -> Predicate:
        start = self.i
        if self.peek() == "(":  # a Boolean group, unless it is the start of a comparison
            self.take()
            try:
                inner = self.implies()
                self.take(")")
            except SpecError:
                self.i = start
            else:
                if self.peek() not in _COMPARE and self.peek() not in ("+", "-", "*"):
                    return inner
                self.i = start
        t = self.peek()
        if (
            t is not None
            and re.fullmatch(r"[A-Za-z_]\w*", t)
            and t not in self.variables
            and (self.i + 1 >= len(self.toks) or self.toks[self.i + 1] not in _COMPARE)
        ):
            self.take()
            if t in ("true", "false"):
                return lambda v, p, value=t == "true": value
            return lambda v, p, name=t: name in p
        return self.comparison()

    def comparison(self) -> Predicate:
        terms = [self.sum()]
        ops = []
        while self.peek() in _COMPARE:
            ops.append(self.take())
            terms.append(self.sum())
        if not ops:
            raise self.fail("a comparison")

        def holds(v, p) -> bool:
            values = [t(v) for t in terms]
            return all(_TEST[op](a, b) for op, a, b in zip(ops, values, values[1:]))

        return holds

    def sum(self) -> Callable[[Mapping[str, int]], int]:
        parts = [(1, self.product())]
        while self.peek() in ("+", "-"):
            sign = 1 if self.take() == "+" else -1
            parts.append((sign, self.product()))
        if len(parts) == 1:
            return parts[0][1]
        return lambda v: sum(sign * t(v) for sign, t in parts)

    def product(self) -> Callable[[Mapping[str, int]], int]:
        parts = [self.factor()]
        while self.peek() == "*":
            self.take()
            parts.append(self.factor())
        if len(parts) == 1:
            return parts[0]

        def times(v) -> int:
            out = 1
            for t in parts:
                out *= t(v)
            return out

        return times

    def factor(self) -> Callable[[Mapping[str, int]], int]:
        t = self.peek()
        if t == "-":
            self.take()
            inner = self.factor()
            return lambda v: -inner(v)
        if t == "(":
            self.take()
            inner = self.sum()
            self.take(")")
            return inner
        if t is not None and t.isdigit():
            self.take()
            return lambda v, n=int(t): n
        if t is not None and t in self.variables:
            self.take()
            return lambda v, name=t: v[name]
        if t is not None and re.fullmatch(r"[A-Za-z_]\w*", t):
            raise SpecError(
                f"definition {self.text!r}: {t!r} is not a variable of the states (variables: "
                f"{', '.join(sorted(self.variables)) or 'none'})"
            )
        raise self.fail("an integer, a variable or '('")


def compile_definition(text: str, variables: frozenset[str]) -> Predicate:
    """The predicate ``(variables of a state, its propositions) -> bool`` of one definition
    (grammar in the module docstring); SpecError for a malformed one or an unknown variable."""
    if not isinstance(text, str) or not text.strip():
        raise SpecError("a definition is a non-empty text")
    return _Parser(text, variables).parse()


def with_definitions(ts: TransitionSystem, definitions: Mapping[str, str]) -> TransitionSystem:
    """``ts`` with one proposition per definition, in order, labelling the states where it holds
    (a later definition sees the earlier ones as propositions)."""
    values = ts.values or {}
    variables = frozenset(k for v in values.values() for k in v)
    labels = {s: frozenset(ts.labels.get(s, ())) for s in ts.states}
    for name, text in definitions.items():
        if not re.fullmatch(r"[A-Za-z_]\w*", name) or name in variables:
            raise SpecError(f"definition name {name!r}: use a new identifier (not a variable)")
        holds = compile_definition(text, variables)
        for s in ts.states:
            if holds(values.get(s, {}), labels[s]):
                labels[s] = labels[s] | {name}
    return replace(ts, labels=labels, _succ={})
