"""Linear inequality terms with exact rational coefficients (the term algebra of Def. 5.1).

A :class:`Term` is ``sum(coef * var) <= const``. Component files write terms as text
(``n + i <= 3``, ``1 - n_T - v <= safe``, ``0 <= dist <= 1``, ``o = i``); :func:`parse_terms`
turns one such string into one or more terms (an equality or a chain gives two).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from fractions import Fraction
from math import gcd

from avtest.errors import SpecError

_TOKEN = re.compile(
    r"\s*(?:(?P<num>\d+(?:\.\d*)?(?:/\d+)?|\.\d+)|(?P<var>[A-Za-z_][A-Za-z0-9_]*)"
    r"|(?P<op><=|>=|==|=|<|>|\+|-|\*))"
)


@dataclass(frozen=True)
class Term:
    """``sum(coef * var) <= const`` with rational coefficients; zero coefficients dropped."""

    coeffs: tuple[tuple[str, Fraction], ...]
    const: Fraction

    @staticmethod
    def make(coeffs: dict[str, Fraction], const: Fraction) -> Term:
        """A term from a variable → coefficient dict (sorted, zeros dropped)."""
        items = tuple(sorted((v, Fraction(c)) for v, c in coeffs.items() if c != 0))
        return Term(items, Fraction(const))

    @property
    def vars(self) -> frozenset[str]:
        """The variables with a non-zero coefficient."""
        return frozenset(v for v, _ in self.coeffs)

    def coeff(self, var: str) -> Fraction:
        """The coefficient of *var* (0 when absent)."""
        return dict(self.coeffs).get(var, Fraction(0))

    def lhs(self, values: dict[str, Fraction]) -> Fraction:
        """The value of the left-hand side under *values* (every variable must be present)."""
        return sum((c * values[v] for v, c in self.coeffs), Fraction(0))

    def holds(self, values: dict[str, Fraction]) -> bool:
        """Whether the term is satisfied by *values*, exactly."""
        return self.lhs(values) <= self.const

    def key(self) -> tuple:
        """A canonical form: the same half-space gives the same key (positive scaling)."""
        nums = [c for _, c in self.coeffs] + [self.const]
        den = 1
        for x in nums:
            den = den * x.denominator // gcd(den, x.denominator)
        ints = [int(x * den) for x in nums]
        g = 0
        for x in ints[:-1]:
            g = gcd(g, abs(x))
        if g == 0:  # a constant term: true or false
            return ((), 1 if self.const >= 0 else -1)
        return (
            tuple((v, ints[i] // g) for i, (v, _) in enumerate(self.coeffs)),
            Fraction(ints[-1], g),
        )

    def __str__(self) -> str:
        if not self.coeffs:
            return f"0 <= {_num(self.const)}"
        neg = sum(1 for _, c in self.coeffs if c < 0)
        if self.const == 0 and 0 < neg < len(self.coeffs):  # x - y <= 0 reads x <= y
            pos = [(v, c) for v, c in self.coeffs if c > 0]
            rest = [(v, -c) for v, c in self.coeffs if c < 0]
            return f"{_expr(pos)} <= {_expr(rest)}"
        if neg > len(self.coeffs) - neg:  # mostly negative: print as >=
            return f"{_expr([(v, -c) for v, c in self.coeffs])} >= {_num(-self.const)}"
        return f"{_expr(list(self.coeffs))} <= {_num(self.const)}"

    def to_pacti_string(self) -> str:
        """The term in Pacti's string syntax (floats)."""
        parts = [f"{float(c)!r}*{v}" for v, c in self.coeffs] or ["0"]
        return " + ".join(parts) + f" <= {float(self.const)!r}"


def _num(x: Fraction) -> str:
    return str(x.numerator) if x.denominator == 1 else f"{x.numerator}/{x.denominator}"


def _expr(items: list[tuple[str, Fraction]]) -> str:
    out = ""
    for v, c in items:
        mag = abs(c)
        body = v if mag == 1 else f"{_num(mag)}{v}" if mag.denominator == 1 else f"{_num(mag)}*{v}"
        if not out:
            out = body if c > 0 else f"-{body}"
        else:
            out += f" + {body}" if c > 0 else f" - {body}"
    return out


def _parse_side(tokens: list[tuple[str, str]], text: str) -> tuple[dict[str, Fraction], Fraction]:
    """A linear expression: a sum of ``[number][*]variable`` and numbers."""
    coeffs: dict[str, Fraction] = {}
    const = Fraction(0)
    i = 0
    if not tokens:
        raise SpecError(f"{text!r}: an empty side of an inequality")
    while i < len(tokens):
        sign = Fraction(1)
        while i < len(tokens) and tokens[i] in (("op", "+"), ("op", "-")):
            if tokens[i][1] == "-":
                sign = -sign
            i += 1
        num: Fraction | None = None
        if i < len(tokens) and tokens[i][0] == "num":
            num = Fraction(tokens[i][1])
            i += 1
            if i < len(tokens) and tokens[i] == ("op", "*"):
                i += 1
                if i >= len(tokens) or tokens[i][0] != "var":
                    raise SpecError(f"{text!r}: '*' must be followed by a variable")
        if i < len(tokens) and tokens[i][0] == "var":
            var = tokens[i][1]
            i += 1
            coeffs[var] = coeffs.get(var, Fraction(0)) + sign * (1 if num is None else num)
        elif num is not None:
            const += sign * num
        else:
            got = tokens[i][1] if i < len(tokens) else "the end"
            raise SpecError(f"{text!r}: expected a number or a variable, not {got!r}")
        if i < len(tokens) and tokens[i] not in (("op", "+"), ("op", "-")):
            raise SpecError(f"{text!r}: expected '+' or '-' before {tokens[i][1]!r}")
    return coeffs, const


def parse_terms(text: str) -> list[Term]:
    """Terms of one inequality string: ``e1 <= e2``, ``e1 >= e2``, ``e1 = e2``, or a chain.

    Strict inequalities are refused (Pacti's polyhedra are closed). A :class:`SpecError` names
    what is wrong.
    """
    if not isinstance(text, str):
        raise SpecError(f"{text!r}: a term is a string such as 'x + y <= 3'")
    tokens: list[tuple[str, str]] = []
    pos = 0
    stripped = text.rstrip()
    while pos < len(stripped):
        m = _TOKEN.match(stripped, pos)
        if m is None or m.end() == pos:
            raise SpecError(f"{text!r}: unexpected {stripped[pos:].lstrip()[:1]!r}")
        kind = m.lastgroup or ""
        tokens.append((kind, m.group(kind)))
        pos = m.end()
    rel_at = [
        i
        for i, t in enumerate(tokens)
        if t[0] == "op" and t[1] in ("<=", ">=", "=", "==", "<", ">")
    ]
    if not rel_at:
        raise SpecError(f"{text!r}: no '<=', '>=' or '=' (a term is a linear inequality)")
    for i in rel_at:
        if tokens[i][1] in ("<", ">"):
            raise SpecError(f"{text!r}: strict '{tokens[i][1]}' is not supported; use <= or >=")
    sides = []
    start = 0
    for i in rel_at + [len(tokens)]:
        sides.append(_parse_side(tokens[start:i], text))
        start = i + 1
    out: list[Term] = []
    for n, i in enumerate(rel_at):
        (lc, lk), (rc, rk) = sides[n], sides[n + 1]
        diff = {v: lc.get(v, Fraction(0)) - rc.get(v, Fraction(0)) for v in set(lc) | set(rc)}
        le = Term.make(diff, rk - lk)  # left - right <= 0
        ge = Term.make({v: -c for v, c in diff.items()}, lk - rk)
        op = tokens[i][1]
        if op == "<=":
            out.append(le)
        elif op == ">=":
            out.append(ge)
        else:
            out.extend([le, ge])
    for t in out:
        if not t.coeffs:
            raise SpecError(f"{text!r}: has no variable (a constant comparison)")
    return out
