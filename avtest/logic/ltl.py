"""LTL syntax: an immutable AST, a parser for Spot's syntax, printing, negation normal form.

The syntax follows Spot (Sec. 2.2 of the thesis uses the same operators): ``true false``, atomic
propositions (identifiers, or double-quoted names), comparisons over finite-domain integer
variables (``x <= 3``, ``v = 0``, ``x != y``), ``! & | -> <-> xor``, ``X F G U R W M``, and
parentheses. Precedence from loosest to tightest: ``-> <->`` (right associative), ``xor``, ``|``,
``&``, ``U R W M`` (right associative), the unary operators, comparisons. Aliases accepted:
``&& /\\`` for ``&``, ``|| \\/`` for ``|``, ``=> <=>`` for ``-> <->``, ``^`` for ``xor``, ``~``
for ``!``, ``1 0`` for ``true false``, ``==`` for ``=``. As in Spot, a word that starts with
``F``, ``G`` or ``X`` starts with that operator (``GFa`` is ``G F a``); such names must be quoted
(``"Goal"``), and are printed quoted.

``str(f)`` prints with the fewest parentheses that make ``parse(str(f)) == f``.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Iterable, Iterator

from avtest.errors import SpecError

__all__ = [
    "Formula",
    "Const",
    "Prop",
    "Compare",
    "Not",
    "And",
    "Or",
    "Implies",
    "Equiv",
    "Xor",
    "Next",
    "Finally",
    "Globally",
    "Until",
    "Release",
    "WeakUntil",
    "StrongRelease",
    "TRUE",
    "FALSE",
    "parse",
    "conj",
    "disj",
    "neg",
    "nnf",
    "atoms",
    "is_propositional",
    "is_literal",
    "subformulas",
]

Term = str | int  # a variable name or an integer constant in a comparison

# Precedence levels (higher binds tighter); used by the printer and documented above.
_LEVEL_IMPLIES = 1
_LEVEL_XOR = 2
_LEVEL_OR = 3
_LEVEL_AND = 4
_LEVEL_UNTIL = 5
_LEVEL_UNARY = 6
_LEVEL_ATOM = 7


class Formula:
    """Base class of LTL formulas. Immutable, hashable, compared structurally."""

    __slots__ = ("_hash",)
    level = _LEVEL_ATOM

    def _fields(self) -> tuple:
        raise NotImplementedError

    @property
    def children(self) -> tuple[Formula, ...]:
        """Direct subformulas, left to right."""
        return ()

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"{type(self).__name__} is immutable")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"{type(self).__name__} is immutable")

    def __reduce__(self):
        # immutable objects cannot be unpickled attribute by attribute: rebuild from the text
        # (printing round-trips), so formulas travel to worker processes
        return (parse, (str(self),))

    def __eq__(self, other: object) -> bool:
        if self is other:
            return True
        if type(self) is not type(other):
            return False
        return hash(self) == hash(other) and self._fields() == other._fields()  # type: ignore[attr-defined]

    def __hash__(self) -> int:
        try:
            return self._hash
        except AttributeError:
            h = hash((type(self).__name__, self._fields()))
            object.__setattr__(self, "_hash", h)
            return h

    def __repr__(self) -> str:
        return f"parse({str(self)!r})"

    def __str__(self) -> str:
        return _print(self)

    # Convenience operators build simplified formulas (see conj, disj, neg).
    def __and__(self, other: Formula) -> Formula:
        return conj(self, other)

    def __or__(self, other: Formula) -> Formula:
        return disj(self, other)

    def __invert__(self) -> Formula:
        return neg(self)


class Const(Formula):
    """``true`` or ``false``."""

    __slots__ = ("value",)

    def __init__(self, value: bool):
        object.__setattr__(self, "value", bool(value))

    def _fields(self) -> tuple:
        return (self.value,)


TRUE = Const(True)
FALSE = Const(False)


class Prop(Formula):
    """An atomic proposition."""

    __slots__ = ("name",)

    def __init__(self, name: str):
        if not name:
            raise SpecError("an atomic proposition needs a name")
        object.__setattr__(self, "name", name)

    def _fields(self) -> tuple:
        return (self.name,)


_COMPARE_OPS = ("=", "!=", "<", "<=", ">", ">=")


class Compare(Formula):
    """A comparison ``left op right`` over finite-domain variables and integers (an atom)."""

    __slots__ = ("left", "op", "right")

    def __init__(self, left: Term, op: str, right: Term):
        if op == "==":
            op = "="
        if op not in _COMPARE_OPS:
            raise SpecError(f"unknown comparison operator {op!r}")
        if isinstance(left, int) and isinstance(right, int):
            raise SpecError(f"comparison {left} {op} {right} has no variable")
        object.__setattr__(self, "left", left)
        object.__setattr__(self, "op", op)
        object.__setattr__(self, "right", right)

    def _fields(self) -> tuple:
        return (self.left, self.op, self.right)

    @property
    def variables(self) -> tuple[str, ...]:
        """Names on either side (an identifier may also be an enumeration constant)."""
        return tuple(t for t in (self.left, self.right) if isinstance(t, str))


class _Unary(Formula):
    __slots__ = ("arg",)
    symbol = "?"
    level = _LEVEL_UNARY

    def __init__(self, arg: Formula):
        if not isinstance(arg, Formula):
            raise TypeError(f"{type(self).__name__} expects a Formula, got {arg!r}")
        object.__setattr__(self, "arg", arg)

    def _fields(self) -> tuple:
        return (self.arg,)

    @property
    def children(self) -> tuple[Formula, ...]:
        return (self.arg,)


class Not(_Unary):
    """Negation ``!f``."""

    __slots__ = ()
    symbol = "!"


class Next(_Unary):
    """``X f``: f holds at the next step."""

    __slots__ = ()
    symbol = "X"


class Finally(_Unary):
    """``F f``: f holds at some step from now on."""

    __slots__ = ()
    symbol = "F"


class Globally(_Unary):
    """``G f``: f holds at every step from now on."""

    __slots__ = ()
    symbol = "G"


class _NAry(Formula):
    __slots__ = ("args",)
    symbol = "?"

    def __init__(self, args: Iterable[Formula]):
        args = tuple(args)
        if len(args) < 2:
            raise ValueError(f"{type(self).__name__} needs at least two operands")
        for a in args:
            if not isinstance(a, Formula):
                raise TypeError(f"{type(self).__name__} expects Formulas, got {a!r}")
        object.__setattr__(self, "args", args)

    def _fields(self) -> tuple:
        return self.args

    @property
    def children(self) -> tuple[Formula, ...]:
        return self.args


class And(_NAry):
    """Conjunction of two or more formulas."""

    __slots__ = ()
    symbol = "&"
    level = _LEVEL_AND


class Or(_NAry):
    """Disjunction of two or more formulas."""

    __slots__ = ()
    symbol = "|"
    level = _LEVEL_OR


class _Binary(Formula):
    __slots__ = ("left", "right")
    symbol = "?"
    right_assoc = True

    def __init__(self, left: Formula, right: Formula):
        for a in (left, right):
            if not isinstance(a, Formula):
                raise TypeError(f"{type(self).__name__} expects Formulas, got {a!r}")
        object.__setattr__(self, "left", left)
        object.__setattr__(self, "right", right)

    def _fields(self) -> tuple:
        return (self.left, self.right)

    @property
    def children(self) -> tuple[Formula, ...]:
        return (self.left, self.right)


class Implies(_Binary):
    """``a -> b``."""

    __slots__ = ()
    symbol = "->"
    level = _LEVEL_IMPLIES


class Equiv(_Binary):
    """``a <-> b``."""

    __slots__ = ()
    symbol = "<->"
    level = _LEVEL_IMPLIES


class Xor(_Binary):
    """``a xor b``."""

    __slots__ = ()
    symbol = "xor"
    level = _LEVEL_XOR
    right_assoc = False


class Until(_Binary):
    """``a U b``: b eventually holds, and a holds at every step before."""

    __slots__ = ()
    symbol = "U"
    level = _LEVEL_UNTIL


class Release(_Binary):
    """``a R b``: b holds up to and including the first step where a holds, or forever."""

    __slots__ = ()
    symbol = "R"
    level = _LEVEL_UNTIL


class WeakUntil(_Binary):
    """``a W b``: a U b, or a forever."""

    __slots__ = ()
    symbol = "W"
    level = _LEVEL_UNTIL


class StrongRelease(_Binary):
    """``a M b``: b holds up to and including a step where a holds, and that step comes."""

    __slots__ = ()
    symbol = "M"
    level = _LEVEL_UNTIL


# ---------------------------------------------------------------------------------------------
# Printing

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_KEYWORDS = frozenset({"true", "false", "xor", "U", "R", "W", "M"})


def _name(name: str) -> str:
    if _IDENT.match(name) and name not in _KEYWORDS and name[0] not in "FGX":
        return name
    return '"' + name.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _term(t: Term) -> str:
    return str(t) if isinstance(t, int) else _name(t)


def _print(f: Formula) -> str:
    if isinstance(f, Const):
        return "true" if f.value else "false"
    if isinstance(f, Prop):
        return _name(f.name)
    if isinstance(f, Compare):
        return f"{_term(f.left)} {f.op} {_term(f.right)}"
    if isinstance(f, _Unary):
        inner = _print(f.arg)
        if f.arg.level < _LEVEL_UNARY or isinstance(f.arg, Compare):
            return f"{f.symbol}({inner})"
        return f"{f.symbol}{inner}" if isinstance(f, Not) else f"{f.symbol} {inner}"
    if isinstance(f, _NAry):
        parts = [_wrap(a, a.level <= f.level) for a in f.args]
        return f" {f.symbol} ".join(parts)
    if isinstance(f, _Binary):
        if f.right_assoc:
            left = _wrap(f.left, f.left.level <= f.level)
            right = _wrap(f.right, f.right.level < f.level)
        else:
            left = _wrap(f.left, f.left.level < f.level)
            right = _wrap(f.right, f.right.level <= f.level)
        return f"{left} {f.symbol} {right}"
    raise TypeError(f"not a formula: {f!r}")


def _wrap(f: Formula, parens: bool) -> str:
    text = _print(f)
    return f"({text})" if parens else text


# ---------------------------------------------------------------------------------------------
# Parsing

_TOKEN = re.compile(
    r"""
    (?P<space>\s+)
  | (?P<quoted>"(?:[^"\\]|\\.)*")
  | (?P<number>-?\d+)
  | (?P<word>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<op><->|<=>|->|=>|&&|\|\||/\\|\\/|!=|<=|>=|==|=|<|>|!|~|&|\||\^|\(|\))
    """,
    re.VERBOSE,
)

_OP_ALIASES = {
    "<=>": "<->",
    "=>": "->",
    "&&": "&",
    "/\\": "&",
    "||": "|",
    "\\/": "|",
    "^": "xor",
    "~": "!",
    "==": "=",
}
_BINARY_TEMPORAL = {"U": Until, "R": Release, "W": WeakUntil, "M": StrongRelease}
_UNARY = {"!": Not, "X": Next, "F": Finally, "G": Globally}


class _Token:
    __slots__ = ("kind", "text", "col")

    def __init__(self, kind: str, text: str, col: int):
        self.kind, self.text, self.col = kind, text, col

    def describe(self) -> str:
        if self.kind == "end":
            return "the end of the formula"
        return repr(self.text)


def _tokens(text: str) -> list[_Token]:
    out: list[_Token] = []
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            raise SpecError(
                f"syntax error at column {pos + 1} of {text!r}: unexpected character {text[pos]!r}"
            )
        kind = m.lastgroup or ""
        tok = m.group()
        if kind == "word" and tok[0] in "FGX" and len(tok) > 1:
            # As in Spot, a word starting with F, G or X starts with that operator: GFa = G F a.
            out.append(_Token("op", tok[0], pos + 1))
            pos += 1
            continue
        if kind == "word" and (tok in _BINARY_TEMPORAL or tok in _UNARY or tok == "xor"):
            out.append(_Token("op", tok, pos + 1))
        elif kind == "op":
            out.append(_Token("op", _OP_ALIASES.get(tok, tok), pos + 1))
        elif kind != "space":
            out.append(_Token(kind, tok, pos + 1))
        pos = m.end()
    out.append(_Token("end", "", len(text) + 1))
    return out


class _Parser:
    def __init__(self, text: str):
        self.text = text
        self.toks = _tokens(text)
        self.i = 0

    @property
    def tok(self) -> _Token:
        return self.toks[self.i]

    def take(self) -> _Token:
        t = self.toks[self.i]
        self.i += 1
        return t

    def is_op(self, *ops: str) -> bool:
        return self.tok.kind == "op" and self.tok.text in ops

    def fail(self, expected: str) -> SpecError:
        t = self.tok
        return SpecError(
            f"syntax error at column {t.col} of {self.text!r}: expected {expected}, "
            f"found {t.describe()}"
        )

    def formula(self) -> Formula:
        f = self.implies()
        if self.tok.kind != "end":
            raise self.fail("an operator or the end of the formula")
        return f

    def implies(self) -> Formula:
        left = self.xor()
        if self.is_op("->", "<->"):
            op = self.take().text
            right = self.implies()
            return Implies(left, right) if op == "->" else Equiv(left, right)
        return left

    def xor(self) -> Formula:
        left = self.disjunction()
        while self.is_op("xor"):
            self.take()
            left = Xor(left, self.disjunction())
        return left

    def disjunction(self) -> Formula:
        items = [self.conjunction()]
        while self.is_op("|"):
            self.take()
            items.append(self.conjunction())
        return items[0] if len(items) == 1 else Or(items)

    def conjunction(self) -> Formula:
        items = [self.until()]
        while self.is_op("&"):
            self.take()
            items.append(self.until())
        return items[0] if len(items) == 1 else And(items)

    def until(self) -> Formula:
        left = self.unary()
        if self.tok.kind == "op" and self.tok.text in _BINARY_TEMPORAL:
            cls = _BINARY_TEMPORAL[self.take().text]
            return cls(left, self.until())
        return left

    def unary(self) -> Formula:
        if self.tok.kind == "op" and self.tok.text in _UNARY:
            cls = _UNARY[self.take().text]
            return cls(self.unary())
        return self.primary()

    def primary(self) -> Formula:
        t = self.tok
        if self.is_op("("):
            self.take()
            f = self.implies()
            if not self.is_op(")"):
                raise self.fail("')' to close the '(' at column " + str(t.col))
            self.take()
            return f
        if t.kind == "word" and t.text in ("true", "false"):
            self.take()
            return Const(t.text == "true")
        if t.kind in ("word", "quoted", "number"):
            self.take()
            if self.is_op(*_COMPARE_OPS):
                op = self.take().text
                right = self.term()
                return Compare(self._term_of(t), op, right)
            if t.kind == "number":
                if t.text in ("0", "1"):
                    return Const(t.text == "1")
                raise SpecError(
                    f"syntax error at column {t.col} of {self.text!r}: the number {t.text} "
                    "must be part of a comparison such as x <= 3"
                )
            return Prop(self._term_of(t))  # type: ignore[arg-type]
        raise self.fail("a formula")

    def term(self) -> Term:
        t = self.tok
        if t.kind in ("word", "quoted", "number") and t.text not in ("true", "false"):
            self.take()
            return self._term_of(t)
        raise self.fail("a variable or an integer")

    @staticmethod
    def _term_of(t: _Token) -> Term:
        if t.kind == "number":
            return int(t.text)
        if t.kind == "quoted":
            return re.sub(r"\\(.)", r"\1", t.text[1:-1])
        return t.text


def parse(text: str | Formula) -> Formula:
    """Parse an LTL formula in Spot's syntax (see the module docstring); raises SpecError."""
    if isinstance(text, Formula):
        return text
    if not isinstance(text, str):
        raise SpecError(f"a formula must be text, got {type(text).__name__}")
    if not text.strip():
        raise SpecError("the formula is empty")
    try:
        return _parse_text(text)
    except RecursionError:
        raise SpecError("the formula is nested too deeply to parse") from None


@functools.lru_cache(maxsize=4096)
def _parse_text(text: str) -> Formula:
    # formulas are immutable: a text parsed once (a case's definitions, for every run) is shared;
    # a text that fails raises again each time (exceptions are not cached)
    return _Parser(text).formula()


# ---------------------------------------------------------------------------------------------
# Simplifying constructors and normal forms


def is_literal(f: Formula) -> bool:
    """An atomic proposition, a comparison, or the negation of one."""
    if isinstance(f, Not):
        f = f.arg
    return isinstance(f, (Prop, Compare))


def is_propositional(f: Formula) -> bool:
    """True when f has no temporal operator."""
    if isinstance(f, (Next, Finally, Globally, Until, Release, WeakUntil, StrongRelease)):
        return False
    return all(is_propositional(c) for c in f.children)


def neg(f: Formula) -> Formula:
    """``!f`` with double negations and constants removed."""
    if isinstance(f, Const):
        return Const(not f.value)
    if isinstance(f, Not):
        return f.arg
    return Not(f)


def _junction(cls: type[_NAry], unit: Const, zero: Const, args: Iterable[Formula]) -> Formula:
    items: list[Formula] = []
    seen: set[Formula] = set()

    def flat(fs: Iterable[Formula]) -> Iterator[Formula]:
        for f in fs:
            if isinstance(f, cls):
                yield from flat(f.args)
            else:
                yield f

    for p in flat(args):
        if p == zero:
            return zero
        if p == unit or p in seen:
            continue
        if neg(p) in seen:
            return zero
        seen.add(p)
        items.append(p)
    if not items:
        return unit
    return items[0] if len(items) == 1 else cls(items)


def conj(*args: Formula) -> Formula:
    """Conjunction, flattened, without duplicates or ``true``; ``false`` if it has f and !f."""
    return _junction(And, TRUE, FALSE, args)


def disj(*args: Formula) -> Formula:
    """Disjunction, flattened, without duplicates or ``false``; ``true`` if it has f and !f."""
    return _junction(Or, FALSE, TRUE, args)


def nnf(f: Formula) -> Formula:
    """Negation normal form: only ``& | X F G U R W M`` above literals, constants folded.

    ``->``, ``<->`` and ``xor`` are expanded; negation is pushed to the atoms by the dualities
    ``!X a = X !a``, ``!F a = G !a``, ``!(a U b) = !a R !b``, ``!(a W b) = !a M !b``.
    """
    return _nnf(f, False)


def _nnf(f: Formula, negate: bool) -> Formula:
    if isinstance(f, Const):
        return Const(f.value != negate)
    if isinstance(f, (Prop, Compare)):
        return Not(f) if negate else f
    if isinstance(f, Not):
        return _nnf(f.arg, not negate)
    if isinstance(f, And):
        parts = [_nnf(a, negate) for a in f.args]
        return disj(*parts) if negate else conj(*parts)
    if isinstance(f, Or):
        parts = [_nnf(a, negate) for a in f.args]
        return conj(*parts) if negate else disj(*parts)
    if isinstance(f, Implies):
        return _nnf(Or((Not(f.left), f.right)), negate)
    if isinstance(f, Equiv):
        a, b = f.left, f.right
        if negate:
            return _nnf(Or((And((a, Not(b))), And((Not(a), b)))), False)
        return _nnf(Or((And((a, b)), And((Not(a), Not(b))))), False)
    if isinstance(f, Xor):
        return _nnf(Equiv(f.left, f.right), not negate)
    if isinstance(f, Next):
        return _temporal(Next, _nnf(f.arg, negate))
    if isinstance(f, Finally):
        return _temporal(Globally if negate else Finally, _nnf(f.arg, negate))
    if isinstance(f, Globally):
        return _temporal(Finally if negate else Globally, _nnf(f.arg, negate))
    duals: dict[type, type] = {
        Until: Release,
        Release: Until,
        WeakUntil: StrongRelease,
        StrongRelease: WeakUntil,
    }
    if type(f) in duals:
        cls = duals[type(f)] if negate else type(f)
        return _binary_temporal(cls, _nnf(f.left, negate), _nnf(f.right, negate))  # type: ignore[attr-defined]
    raise TypeError(f"not a formula: {f!r}")


def _temporal(cls: type[_Unary], arg: Formula) -> Formula:
    """X/F/G with constants folded and idempotence (``F F a = F a``, ``G G a = G a``)."""
    if isinstance(arg, Const):
        return arg
    if cls in (Finally, Globally) and isinstance(arg, cls):
        return arg
    return cls(arg)


def _binary_temporal(cls: type[_Binary], left: Formula, right: Formula) -> Formula:
    """U/R/W/M with the constant cases folded (``a U true = true``, ``true U b = F b``, ...)."""
    if cls is Until:
        if right in (TRUE, FALSE):
            return right
        if left == TRUE:
            return _temporal(Finally, right)
        if left == FALSE:
            return right
    elif cls is Release:
        if right in (TRUE, FALSE):
            return right
        if left == FALSE:
            return _temporal(Globally, right)
        if left == TRUE:
            return right
    elif cls is WeakUntil:
        if right == TRUE or left == TRUE:
            return TRUE
        if left == FALSE:
            return right
        if right == FALSE:
            return _temporal(Globally, left)
    elif cls is StrongRelease:
        if right == FALSE or left == FALSE:
            return FALSE
        if left == TRUE:
            return right
        if right == TRUE:
            return _temporal(Finally, left)
    return cls(left, right)


def subformulas(f: Formula) -> Iterator[Formula]:
    """Every subformula of f, f first, each node once per occurrence (preorder)."""
    stack = [f]
    while stack:
        g = stack.pop()
        yield g
        stack.extend(reversed(g.children))


def atoms(f: Formula) -> tuple[Formula, ...]:
    """The atomic propositions and comparisons of f, sorted by their printed form."""
    found = {g for g in subformulas(f) if isinstance(g, (Prop, Compare))}
    return tuple(sorted(found, key=str))
