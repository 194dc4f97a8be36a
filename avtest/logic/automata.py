"""LTL → complete deterministic Büchi automata (Def. 2.4), and their product (Def. 2.5).

:func:`translate` builds the automaton by formula progression (:mod:`avtest.logic.progression`)
for the fragment every specification of Chapter 4 lives in (the patterns of Table 4.1 and their
combinations):

* co-safety formulas: ``X F U M`` and ``& |`` over propositional formulas;
* safety formulas: ``X G R W`` and ``& |`` over propositional formulas;
* recurrences ``G F q`` and reactions ``G(p -> F q)``, p and q propositional;
* every conjunction and disjunction of those.

The formula (in negation normal form) is split into *leaves* of those three kinds joined by a
positive Boolean structure. Each leaf is progressed on its own: a co-safety leaf is satisfied once
its residual is ``true``, a safety leaf is violated once its residual is ``false``, a recurrence
leaf is satisfied when infinitely often nothing is pending. The automaton is the product of the
leaves; a clause of the structure's disjunctive normal form with several recurrence leaves is a
generalized Büchi condition, degeneralized with a counter. Finally the states are reduced by
bisimulation. Outside the fragment :func:`translate` raises :class:`SpecError`, unless Spot is
importable, in which case Spot translates the formula.

Letters are bit masks over the automaton's atomic propositions ``aps`` (bit i ↔ ``aps[i]``).
By default the automaton is built over the full alphabet 2^AP; given ``letters`` (the label sets
or valuations that actually occur, e.g. a transition system's labels) it is built over those only.
"""

from __future__ import annotations

import json
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from itertools import product as cartesian

import numpy as np

from avtest.errors import SpecError
from avtest.logic.boolean import cover
from avtest.logic.ltl import (
    FALSE,
    TRUE,
    And,
    Compare,
    Const,
    Finally,
    Formula,
    Globally,
    Next,
    Not,
    Or,
    Prop,
    Release,
    StrongRelease,
    Until,
    WeakUntil,
    atoms,
    conj,
    disj,
    is_propositional,
    neg,
    nnf,
    parse,
)
from avtest.logic.monitor import Step, as_valuation, holds_atom
from avtest.logic.progression import (
    DNF_FALSE,
    DNF_TRUE,
    Progression,
    dnf_formula,
    dnf_of,
)

__all__ = [
    "Automaton",
    "FRAGMENT",
    "MAX_FULL_ALPHABET_APS",
    "translate",
    "product",
    "classify",
    "spot_available",
]

FRAGMENT = (
    "co-safety formulas (X F U M over propositional formulas), safety formulas (X G R W over "
    "propositional formulas), G F q and G(p -> F q) with p, q propositional, and conjunctions "
    "and disjunctions of these"
)
MAX_FULL_ALPHABET_APS = 16


# ---------------------------------------------------------------------------------------------
# The fragment


def _is_cosafe(f: Formula) -> bool:
    if isinstance(f, (Globally, Release, WeakUntil)):
        return False
    return all(_is_cosafe(c) for c in f.children)


def _is_safety(f: Formula) -> bool:
    if isinstance(f, (Finally, Until, StrongRelease)):
        return False
    return all(_is_safety(c) for c in f.children)


def _recurrence_form(f: Formula) -> Formula | None:
    """``G(ℓ | F q)`` (ℓ, q propositional; ℓ = false for ``G F q``) in canonical form, or None."""
    if not isinstance(f, Globally):
        return None
    parts = f.arg.args if isinstance(f.arg, Or) else (f.arg,)
    now: list[Formula] = []
    later: list[Formula] = []
    for p in parts:
        if isinstance(p, Finally) and is_propositional(p.arg):
            later.append(p.arg)
        elif is_propositional(p):
            now.append(p)
        else:
            return None
    if not later:
        return None
    eventually = Finally(disj(*later))
    return Globally(disj(*now, eventually) if now else eventually)


@dataclass(frozen=True)
class _Leaf:
    kind: str  # "cosafe" | "safety" | "recurrence"
    formula: Formula


def classify(formula: Formula | str) -> str:
    """The kind of a formula in the fragment: cosafe, safety, recurrence or mixed.

    Raises SpecError when the formula is outside the supported fragment.
    """
    f = nnf(parse(formula))
    structure = _split(f, str(formula))
    if isinstance(structure, _Leaf):
        return structure.kind
    return "mixed"


def _split(f: Formula, text: str) -> _Leaf | tuple[str, list]:
    """The formula as leaves under a positive Boolean structure ('and'/'or', children)."""
    if _is_cosafe(f):
        return _Leaf("cosafe", f)
    if _is_safety(f):
        return _Leaf("safety", f)
    rec = _recurrence_form(f)
    if rec is not None:
        return _Leaf("recurrence", rec)
    if isinstance(f, Globally) and isinstance(f.arg, And):  # G(a & b) = G a & G b
        return _split(conj(*(Globally(a) for a in f.arg.args)), text)
    if isinstance(f, Globally) and isinstance(f.arg, Or):  # G(p | (a & b)) = G(p | a) & G(p | b)
        clauses = _cnf(f.arg)
        if clauses is not None and len(clauses) > 1:
            return _split(conj(*(Globally(c) for c in clauses)), text)
    if isinstance(f, (And, Or)):
        op = "and" if isinstance(f, And) else "or"
        join = conj if op == "and" else disj
        cosafe: list[Formula] = []
        safety: list[Formula] = []
        propositional: list[Formula] = []
        rest: list = []
        for g in f.args:
            part = _split(g, text)
            if isinstance(part, _Leaf) and is_propositional(part.formula):
                propositional.append(part.formula)
            elif isinstance(part, _Leaf) and part.kind == "cosafe":
                cosafe.append(part.formula)
            elif isinstance(part, _Leaf) and part.kind == "safety":
                safety.append(part.formula)
            else:
                rest.append(part)
        if cosafe or not safety:
            cosafe.extend(propositional)
        else:
            safety.extend(propositional)
        children: list = []
        if cosafe:
            children.append(_Leaf("cosafe", join(*cosafe)))
        if safety:
            children.append(_Leaf("safety", join(*safety)))
        children.extend(rest)
        return children[0] if len(children) == 1 else (op, children)
    raise SpecError(f"{text} is outside the supported fragment: {FRAGMENT} (Spot is not installed)")


def _cnf(f: Formula, limit: int = 64) -> list[Formula] | None:
    """Clauses of f's conjunctive normal form over its non-Boolean parts (None if too many)."""
    if isinstance(f, And):
        out: list[Formula] = []
        for a in f.args:
            part = _cnf(a, limit)
            if part is None:
                return None
            out.extend(part)
        return out if len(out) <= limit else None
    if isinstance(f, Or):
        out = [FALSE]
        for a in f.args:
            part = _cnf(a, limit)
            if part is None or len(out) * len(part) > limit:
                return None
            out = [disj(x, y) for x in out for y in part]
        return out
    return [f]


def _structure_dnf(node: _Leaf | tuple[str, list], leaves: list[_Leaf]) -> list[frozenset[int]]:
    """Clauses (sets of leaf indices) of the structure's disjunctive normal form."""
    if isinstance(node, _Leaf):
        if node not in leaves:
            leaves.append(node)
        return [frozenset({leaves.index(node)})]
    op, children = node
    parts = [_structure_dnf(c, leaves) for c in children]
    if op == "or":
        clauses = [c for p in parts for c in p]
    else:
        clauses = [frozenset().union(*combo) for combo in cartesian(*parts)]
    kept: list[frozenset[int]] = []
    for c in sorted(set(clauses), key=lambda c: (len(c), sorted(c))):
        if not any(k <= c for k in kept):
            kept.append(c)
    return kept


# ---------------------------------------------------------------------------------------------
# The automaton


class Automaton:
    """A complete deterministic automaton with state-based (generalized) Büchi acceptance.

    ``table[q, column]`` is the successor of state q on the letter of that column. With the full
    alphabet, column = letter mask; otherwise ``columns`` lists the letter masks it was built over.
    ``acceptance`` holds one set of states for a Büchi automaton, one per component for a
    product (Def. 2.5 keeps both so that B_π knows which objective is met, Def. 4.6).
    """

    def __init__(
        self,
        aps: Sequence[Formula],
        table: np.ndarray,
        initial: int,
        acceptance: Sequence[frozenset[int]],
        names: Sequence[str],
        columns: Sequence[int] | None = None,
        formula: Formula | None = None,
    ):
        self.aps: tuple[Formula, ...] = tuple(aps)
        self.table = np.asarray(table, dtype=np.int32)
        self.initial = int(initial)
        self.acceptance: tuple[frozenset[int], ...] = tuple(frozenset(a) for a in acceptance)
        self.names: Sequence[str] = names if isinstance(names, _LazyNames) else tuple(names)
        self.columns: tuple[int, ...] | None = None if columns is None else tuple(columns)
        self.formula = formula
        self._column_of = None if columns is None else {m: i for i, m in enumerate(columns)}

    # --- sizes -------------------------------------------------------------------------------

    @property
    def n_states(self) -> int:
        """Number of states."""
        return int(self.table.shape[0])

    def edges(self) -> set[tuple[int, int]]:
        """Pairs (q, q') with at least one letter leading from q to q'."""
        out: set[tuple[int, int]] = set()
        for q in range(self.n_states):
            for r in np.unique(self.table[q]):
                out.add((q, int(r)))
        return out

    @property
    def n_edges(self) -> int:
        """Number of pairs (q, q') with some letter between them."""
        return sum(len(np.unique(self.table[q])) for q in range(self.n_states))

    @property
    def accepting(self) -> frozenset[int]:
        """States in every acceptance set (F = F1 × F2 for a product, Def. 2.5)."""
        if not self.acceptance:
            return frozenset(range(self.n_states))
        return frozenset.intersection(*self.acceptance)

    @property
    def full_alphabet(self) -> bool:
        """Built over all 2^|AP| letters."""
        return self.columns is None

    # --- running -----------------------------------------------------------------------------

    def letter(self, step: Step | int) -> int:
        """The letter mask of a trace step (label set or valuation), or a mask as is."""
        if isinstance(step, (int, np.integer)) and not isinstance(step, bool):
            return int(step)
        val = as_valuation(step)
        mask = 0
        for i, ap in enumerate(self.aps):
            if holds_atom(ap, val):
                mask |= 1 << i
        return mask

    def column(self, step: Step | int) -> int:
        """Column of the table for a step; SpecError for a letter the automaton was not built on."""
        mask = self.letter(step)
        if self._column_of is None:
            return mask
        col = self._column_of.get(mask)
        if col is None:
            raise SpecError(
                f"letter {self.describe_letter(mask)} was not among the letters this automaton "
                "was built over"
            )
        return col

    def step(self, state: int, step: Step | int) -> int:
        """Successor of a state on one letter."""
        return int(self.table[state, self.column(step)])

    def run(self, word: Iterable[Step | int], start: int | None = None) -> list[int]:
        """States visited reading the word: start, then one state per letter."""
        q = self.initial if start is None else start
        out = [q]
        for s in word:
            q = self.step(q, s)
            out.append(q)
        return out

    def accepts_lasso(self, prefix: Sequence[Step | int], loop: Sequence[Step | int]) -> bool:
        """Whether the word prefix · loop^ω is accepted (each acceptance set visited infinitely often)."""
        if not loop:
            raise SpecError("the loop of a lasso must have at least one letter")
        cols = [self.column(s) for s in loop]
        q = self.initial
        for s in prefix:
            q = int(self.table[q, self.column(s)])
        seen: dict[int, int] = {}
        starts: list[int] = []
        while q not in seen:
            seen[q] = len(starts)
            starts.append(q)
            for c in cols:
                q = int(self.table[q, c])
        visited: set[int] = set()
        for start in starts[seen[q] :]:
            r = start
            for c in cols:
                r = int(self.table[r, c])
                visited.add(r)
        return all(visited & acc for acc in self.acceptance)

    # --- describing --------------------------------------------------------------------------

    def describe_letter(self, mask: int) -> str:
        """A letter as the set of atoms that hold in it."""
        true = [str(ap) for i, ap in enumerate(self.aps) if mask >> i & 1]
        return "{" + ", ".join(true) + "}"

    def _letter_masks(self) -> list[int]:
        return list(range(1 << len(self.aps))) if self.columns is None else list(self.columns)

    def guard(self, src: int, dst: int) -> Formula:
        """Propositional formula of the letters leading from src to dst (false if none)."""
        masks = self._letter_masks()
        hits = {masks[c] for c in np.flatnonzero(self.table[src] == dst)}
        if not hits:
            return FALSE
        dont_care = set() if self.columns is None else set(range(1 << len(self.aps))) - set(masks)
        return _cover_formula(hits, dont_care, self.aps)

    def transitions(self) -> list[tuple[int, int, Formula]]:
        """Every edge (q, q', guard), sorted."""
        return [(q, r, self.guard(q, r)) for q, r in sorted(self.edges())]

    def to_json(self) -> dict:
        """The automaton as a JSON-ready object."""
        acc = sorted(self.accepting)
        return {
            "formula": None if self.formula is None else str(self.formula),
            "aps": [str(a) for a in self.aps],
            "n_states": self.n_states,
            "n_edges": self.n_edges,
            "initial": self.initial,
            "accepting": acc,
            "acceptance": [sorted(a) for a in self.acceptance],
            "full_alphabet": self.full_alphabet,
            "states": [
                {"id": q, "name": self.names[q], "accepting": q in self.accepting}
                for q in range(self.n_states)
            ],
            "transitions": [
                {"src": q, "dst": r, "guard": str(g)} for q, r, g in self.transitions()
            ],
        }

    def to_dot(self) -> str:
        """Graphviz text: accepting states double circles, edges labeled with guards."""
        lines = [
            "digraph automaton {",
            "  rankdir=LR;",
            '  node [shape=circle, fontname="monospace"];',
        ]
        lines.append('  init [shape=point, label=""];')
        for q in range(self.n_states):
            shape = "doublecircle" if q in self.accepting else "circle"
            label = json.dumps(f"{q}\n{self.names[q]}")
            lines.append(f"  {q} [shape={shape}, label={label}];")
        lines.append(f"  init -> {self.initial};")
        for q, r, g in self.transitions():
            lines.append(f"  {q} -> {r} [label={json.dumps(str(g))}];")
        lines.append("}")
        return "\n".join(lines) + "\n"

    def to_text(self) -> str:
        """A readable listing of states, acceptance and edges."""
        out = []
        if self.formula is not None:
            out.append(f"formula:   {self.formula}")
        out.append(f"states:    {self.n_states}")
        out.append(f"edges:     {self.n_edges}")
        out.append(f"initial:   {self.initial}")
        out.append(f"accepting: {', '.join(map(str, sorted(self.accepting))) or '(none)'}")
        for q in range(self.n_states):
            mark = "*" if q in self.accepting else " "
            out.append(f"  {mark} {q}: {self.names[q]}")
            for r, g in ((r, g) for (s, r, g) in self.transitions() if s == q):
                out.append(f"        --[{g}]--> {r}")
        return "\n".join(out) + "\n"

    def to_hoa(self, ap_names: Sequence[str] | None = None) -> str:
        """The automaton in the Hanoi Omega-Automata format (for Spot and other tools).

        ``ap_names`` renames the atomic propositions (default: their printed form).
        """
        names = [str(a) for a in self.aps] if ap_names is None else list(ap_names)
        k = len(self.acceptance)
        acc = " & ".join(f"Inf({i})" for i in range(k)) if k else "t"
        lines = [
            "HOA: v1",
            f"States: {self.n_states}",
            f"Start: {self.initial}",
            f"AP: {len(self.aps)}" + "".join(" " + json.dumps(a) for a in names),
            f"Acceptance: {k} {acc}",
            "properties: state-acc deterministic complete",
            "--BODY--",
        ]
        for q in range(self.n_states):
            sets = [str(i) for i, a in enumerate(self.acceptance) if q in a]
            lines.append(f"State: {q}" + (" {" + " ".join(sets) + "}" if sets else ""))
            for r in sorted({int(x) for x in self.table[q]}):
                hits = {m for m, c in zip(self._letter_masks(), self.table[q]) if c == r}
                cubes = cover(hits, set(), len(self.aps))
                label = " | ".join(_hoa_cube(c, len(self.aps)) for c in cubes)
                lines.append(f"  [{label}] {r}")
        lines.append("--END--")
        return "\n".join(lines) + "\n"


def _hoa_cube(cube: tuple[int, int], n: int) -> str:
    care, value = cube
    lits = [(str(i) if value >> i & 1 else f"!{i}") for i in range(n) if care >> i & 1]
    return "&".join(lits) if lits else "t"


def _cover_formula(minterms: set[int], dont_care: set[int], aps: Sequence[Formula]) -> Formula:
    if len(minterms | dont_care) == 1 << len(aps) and not dont_care:
        return TRUE
    cubes = cover(minterms, dont_care, len(aps))
    clauses = []
    for care, value in cubes:
        lits = [ap if value >> i & 1 else neg(ap) for i, ap in enumerate(aps) if care >> i & 1]
        clauses.append(conj(*lits))
    return disj(*clauses)


# ---------------------------------------------------------------------------------------------
# Translation


class _Builder:
    """Explores the product of the leaf automata with the degeneralization counters."""

    def __init__(
        self, formula: Formula, aps: tuple[Formula, ...], text: str, generalized: bool = False
    ):
        self.aps = aps
        bit = {ap: i for i, ap in enumerate(aps)}
        self.prog = Progression(bit.__getitem__)
        self._progressions: dict[tuple, tuple[list, np.ndarray]] = {}
        structure = _split(formula, text)
        self.leaves: list[_Leaf] = []
        self.clauses = _structure_dnf(structure, self.leaves)
        self.initial_residual = [dnf_of(leaf.formula) for leaf in self.leaves]
        # per clause: recurrence leaves (ordered) and co-safety leaves
        self.recur = [
            sorted(i for i in c if self.leaves[i].kind == "recurrence") for c in self.clauses
        ]
        self.cosafe = [
            sorted(i for i in c if self.leaves[i].kind == "cosafe") for c in self.clauses
        ]
        self.k = [max(1, len(r)) for r in self.recur]
        # one clause with several recurrences: keep one acceptance set per recurrence
        self.generalized = generalized and len(self.clauses) == 1 and self.k[0] > 1
        if self.generalized:
            self.n_sets, self.k = self.k[0], [1]
        else:
            self.n_sets = 1

    def acceptance_sets(self, state: tuple) -> list[bool]:
        """Membership of a state in each acceptance set (one set unless generalized)."""
        if not self.generalized:
            return [self.accepting(state)]
        if state == ("T",):
            return [True] * self.n_sets
        if state == ("F",):
            return [False] * self.n_sets
        res = state[0]
        if any(res[i] is None or res[i] == DNF_FALSE for i in self.clauses[0]):
            return [False] * self.n_sets
        return [self._condition(0, j, res) for j in range(self.n_sets)]

    # state: ("T",) | ("F",) | (residuals tuple, counters tuple)
    def canonical(self, residuals: list, counters: list) -> tuple:
        live = [
            ci
            for ci, c in enumerate(self.clauses)
            if all(residuals[i] is not None and residuals[i] != DNF_FALSE for i in c)
        ]
        if not live:
            return ("F",)
        for ci in live:
            if all(residuals[i] == DNF_TRUE for i in self.clauses[ci]):
                return ("T",)
        needed = set().union(*(self.clauses[ci] for ci in live))
        res = tuple(r if i in needed else None for i, r in enumerate(residuals))
        cnt = tuple(c if ci in live and self.k[ci] > 1 else None for ci, c in enumerate(counters))
        return (res, cnt)

    def _condition(self, ci: int, j: int, residuals: Sequence) -> bool:
        if not all(residuals[i] == DNF_TRUE for i in self.cosafe[ci]):
            return False
        if not self.recur[ci]:
            return True
        i = self.recur[ci][j]
        return residuals[i] == self.initial_residual[i]

    def _advance(self, ci: int, counter: int, residuals: Sequence) -> int:
        k = self.k[ci]
        c = 0 if counter == k else counter
        while c < k and self._condition(ci, c, residuals):
            c += 1
        return c

    def initial(self) -> tuple:
        res = list(self.initial_residual)
        counters = [self._advance(ci, 0, res) for ci in range(len(self.clauses))]
        return self.canonical(res, counters)

    def accepting(self, state: tuple) -> bool:
        if state == ("T",):
            return True
        if state == ("F",):
            return False
        res, cnt = state
        for ci in range(len(self.clauses)):
            if cnt[ci] is not None:
                if cnt[ci] == self.k[ci]:
                    return True
            elif all(res[i] is not None for i in self.clauses[ci]) and all(
                res[i] != DNF_FALSE for i in self.clauses[ci]
            ):
                if self.k[ci] == 1 and self._condition(ci, 0, res):
                    return True
        return False

    def care(self, state: tuple) -> int:
        if len(state) == 1:
            return 0
        c = 0
        for r in state[0]:
            if r is not None:
                c |= self.prog.dnf_care(r)
        return c

    def successor(self, state: tuple, letter: int) -> tuple:
        if len(state) == 1:
            return state
        res, cnt = state
        return self._state_after(
            [None if r is None else self.prog.after(r, letter) for r in res], cnt
        )

    def _state_after(self, new: list, cnt: tuple) -> tuple:
        """The state with these progressed residuals, its counters advanced from ``cnt``."""
        counters = [None if c is None else self._advance(ci, c, new) for ci, c in enumerate(cnt)]
        return self.canonical(new, counters)

    def successors(
        self, state: tuple, care: int, letters: np.ndarray
    ) -> tuple[list[tuple], np.ndarray]:
        """:meth:`successor` of the state at each of the ``letters`` (the distinct letters of
        the alphabet restricted to the state's ``care`` bits): the distinct successors, in the
        order of the first letter that reaches each, and for each letter the index of its own.
        Each residual is progressed once per value of the bits it cares about (once per
        automaton: a residual recurs in many states), and the successor state is built once per
        distinct combination of those progressions (a state of a conjunction of many residuals
        has far fewer successors than letters)."""
        if len(state) == 1:
            return [state], np.zeros(len(letters), dtype=np.intp)
        res, cnt = state
        live = [i for i, r in enumerate(res) if r is not None]
        if not live:
            return [self.successor(state, 0)], np.zeros(len(letters), dtype=np.intp)
        progressed = [self._progressed(res[i], care, letters) for i in live]
        key = np.zeros(len(letters), dtype=np.int64)
        for outcomes, ids in progressed:  # the combination's id, kept dense letter by letter
            _, key = np.unique(key * len(outcomes) + ids, return_inverse=True)
            key = key.reshape(-1)
        _, first, which = np.unique(key, return_index=True, return_inverse=True)
        order = np.argsort(first, kind="stable")
        rank = np.empty(len(order), dtype=np.intp)
        rank[order] = np.arange(len(order))
        targets = []
        for j in first[order].tolist():
            new: list = [None] * len(res)
            for i, (outcomes, ids) in zip(live, progressed):
                new[i] = outcomes[ids[j]]
            targets.append(self._state_after(new, cnt))
        return targets, rank[which.reshape(-1)]

    def _progressed(self, residual, care: int, letters: np.ndarray) -> tuple[list, np.ndarray]:
        """The residual's distinct progressions at the letters of a state with ``care`` bits,
        and for each letter the index of its own."""
        key = (residual, care)
        out = self._progressions.get(key)
        if out is None:
            prog = self.prog
            part, which = np.unique(letters & prog.dnf_care(residual), return_inverse=True)
            outcomes: dict = {}  # equal progressions share an index
            ids = [
                outcomes.setdefault(prog.after(residual, m), len(outcomes)) for m in part.tolist()
            ]
            out = self._progressions[key] = (
                list(outcomes),
                np.asarray(ids, dtype=np.int64)[which.reshape(-1)],
            )
        return out

    def name(self, state: tuple) -> str:
        if state == ("T",):
            return "true"
        if state == ("F",):
            return "false"
        res, cnt = state
        parts = []
        for c in self.clauses:
            if all(res[i] is not None and res[i] != DNF_FALSE for i in c):
                parts.append(conj(*(dnf_formula(res[i]) for i in sorted(c))))
        text = str(disj(*parts))
        marks = [f"{c}/{self.k[ci]}" for ci, c in enumerate(cnt) if c is not None]
        return text + (" [" + " ".join(marks) + "]" if marks else "")


class _LazyNames(Sequence):
    """State names computed on first use (printing residuals costs more than building)."""

    def __init__(self, builder: _Builder, states: list[tuple]):
        self._builder = builder
        self._states = states
        self._cache: dict[int, str] = {}

    def __len__(self) -> int:
        return len(self._states)

    def __getitem__(self, q):  # type: ignore[override]
        if isinstance(q, slice):
            return [self[i] for i in range(len(self))[q]]
        name = self._cache.get(q)
        if name is None:
            name = self._builder.name(self._states[q])
            self._cache[q] = name
        return name


def _explore(builder: _Builder, masks: np.ndarray) -> tuple[list[tuple], np.ndarray]:
    """Reachable states in breadth-first order and their successor table over the letters."""
    start = builder.initial()
    index = {start: 0}
    states = [start]
    rows: list[np.ndarray] = []
    queue = deque([start])
    while queue:
        s = queue.popleft()
        care = builder.care(s)
        sub, inverse = np.unique(masks & care, return_inverse=True)
        targets, which = builder.successors(s, care, sub)
        succ_ids = np.empty(len(targets), dtype=np.int32)
        for j, t in enumerate(targets):  # new states numbered as the letters first reach them
            if t not in index:
                index[t] = len(states)
                states.append(t)
                queue.append(t)
            succ_ids[j] = index[t]
        rows.append(succ_ids[which][inverse.reshape(-1)])
    return states, np.vstack(rows)


def _reduce(
    table: np.ndarray, acceptance: Sequence[np.ndarray], initial: int
) -> tuple[np.ndarray, list[int], int]:
    """Bisimulation quotient (Moore refinement); returns table, representatives, initial."""
    n = table.shape[0]
    if acceptance:
        signature = np.stack([a.astype(np.int64) for a in acceptance], axis=1)
    else:
        signature = np.zeros((n, 1), dtype=np.int64)
    _, block = np.unique(signature, axis=0, return_inverse=True)
    block = block.reshape(-1)
    count = int(block.max()) + 1 if n else 0
    while True:
        sig = np.concatenate([block[:, None], block[table]], axis=1)
        _, new_block = np.unique(sig, axis=0, return_inverse=True)
        new_block = new_block.reshape(-1)
        new_count = int(new_block.max()) + 1
        block = new_block
        if new_count == count:
            break
        count = new_count
    # renumber blocks breadth-first from the initial block, letters in column order
    order: dict[int, int] = {}
    reps: list[int] = []
    first_member = {}
    for q in range(n):
        first_member.setdefault(int(block[q]), q)
    queue = deque([int(block[initial])])
    order[int(block[initial])] = 0
    reps.append(first_member[int(block[initial])])
    while queue:
        b = queue.popleft()
        for t in table[first_member[b]].tolist():
            tb = int(block[t])
            if tb not in order:
                order[tb] = len(order)
                reps.append(first_member[tb])
                queue.append(tb)
    new_table = np.empty((len(reps), table.shape[1]), dtype=np.int32)
    for i, q in enumerate(reps):
        new_table[i] = [order[int(block[t])] for t in table[q].tolist()]
    return new_table, reps, 0


def _letter_masks(aps: tuple[Formula, ...], letters: Iterable[Step] | None) -> list[int] | None:
    if letters is None:
        if len(aps) > MAX_FULL_ALPHABET_APS:
            raise SpecError(
                f"the formula has {len(aps)} atomic propositions; its full alphabet of "
                f"2^{len(aps)} letters is too large to enumerate (limit "
                f"{MAX_FULL_ALPHABET_APS}): build it over the letters that occur instead"
            )
        return None
    masks: list[int] = []
    seen: set[int] = set()
    for i, step in enumerate(letters):
        val = as_valuation(step, i)
        m = 0
        for b, ap in enumerate(aps):
            if holds_atom(ap, val):
                m |= 1 << b
        if m not in seen:
            seen.add(m)
            masks.append(m)
    if not masks:
        raise SpecError("an automaton needs at least one letter")
    return masks


def translate(
    formula: Formula | str,
    letters: Iterable[Step] | None = None,
    reduce: bool = True,
    backend: str = "auto",
    generalized: bool = False,
) -> Automaton:
    """A complete deterministic Büchi automaton accepting exactly the words satisfying formula.

    ``letters``: build only over these label sets / valuations (the automaton then rejects
    stepping on other letters); default: the full alphabet 2^AP. ``reduce``: quotient by
    bisimulation. ``backend``: ``"auto"`` (own translator; Spot outside the fragment when
    importable), ``"avtest"`` or ``"spot"``. ``generalized``: for a conjunction with several
    recurrences, keep one acceptance set per recurrence instead of degeneralizing (a run is
    accepted when it visits every set infinitely often).
    """
    text = formula if isinstance(formula, str) else str(formula)
    f = parse(formula)
    if backend not in ("auto", "avtest", "spot"):
        raise SpecError(f"unknown automaton backend {backend!r}: use auto, avtest or spot")
    aps = atoms(f)
    masks = _letter_masks(aps, letters)
    if backend == "spot":
        return _translate_spot(f, aps, masks)
    g = nnf(f)
    try:
        builder = _Builder(g, aps, text, generalized)
    except SpecError:
        if backend == "auto" and spot_available():
            return _translate_spot(f, aps, masks)
        raise
    column_masks = (
        np.arange(1 << len(aps), dtype=np.int64)
        if masks is None
        else np.array(masks, dtype=np.int64)
    )
    states, table = _explore(builder, column_masks)
    sets = np.array([builder.acceptance_sets(s) for s in states], dtype=bool).reshape(
        len(states), builder.n_sets
    )
    initial = 0
    reps = list(range(len(states)))
    if reduce:
        table, reps, initial = _reduce(table, [sets[:, j] for j in range(builder.n_sets)], 0)
        sets = sets[reps]
    names = _LazyNames(builder, [states[q] for q in reps])
    acceptance = [
        frozenset(int(q) for q in np.flatnonzero(sets[:, j])) for j in range(builder.n_sets)
    ]
    return Automaton(aps, table, initial, acceptance, names, masks, f)


# ---------------------------------------------------------------------------------------------
# Product (Def. 2.5)


def product(a: Automaton, b: Automaton, letters: Iterable[Step] | None = None) -> Automaton:
    """Synchronous product B_1 ⊗ B_2 (Def. 2.5), reachable part, keeping both acceptance sets.

    ``acceptance`` of the result lists a's sets (lifted) then b's; ``accepting`` is their
    intersection, F = F1 × F2. Two full-alphabet automata give a full-alphabet product over the
    union of their propositions; otherwise give the ``letters`` (label sets or valuations).
    """
    aps = tuple(sorted(set(a.aps) | set(b.aps), key=str))
    if letters is None:
        if not (a.full_alphabet and b.full_alphabet):
            raise SpecError("the product of automata built over given letters needs those letters")
        if len(aps) > MAX_FULL_ALPHABET_APS:
            raise SpecError(f"the product has {len(aps)} atomic propositions; give its letters")
        masks = list(range(1 << len(aps)))
    else:
        masks = _letter_masks(aps, letters)
        assert masks is not None
    pos = {ap: i for i, ap in enumerate(aps)}

    def projector(auto: Automaton) -> list[int]:
        bits = [pos[ap] for ap in auto.aps]
        cols = []
        for m in masks:
            sub = 0
            for j, i in enumerate(bits):
                if m >> i & 1:
                    sub |= 1 << j
            cols.append(auto.column(sub))
        return cols

    cols_a, cols_b = projector(a), projector(b)
    start = (a.initial, b.initial)
    index = {start: 0}
    pairs = [start]
    rows = []
    queue = deque([start])
    while queue:
        qa, qb = queue.popleft()
        row = []
        for ca, cb in zip(cols_a, cols_b):
            t = (int(a.table[qa, ca]), int(b.table[qb, cb]))
            if t not in index:
                index[t] = len(pairs)
                pairs.append(t)
                queue.append(t)
            row.append(index[t])
        rows.append(row)
    table = np.array(rows, dtype=np.int32)
    acceptance = [
        frozenset(i for i, (qa, _) in enumerate(pairs) if qa in acc) for acc in a.acceptance
    ]
    acceptance += [
        frozenset(i for i, (_, qb) in enumerate(pairs) if qb in acc) for acc in b.acceptance
    ]
    names = [f"({a.names[qa]}, {b.names[qb]})" for qa, qb in pairs]
    formula = None
    if a.formula is not None and b.formula is not None:
        formula = And((a.formula, b.formula))
    auto = Automaton(aps, table, 0, acceptance, names, None if letters is None else masks, formula)
    auto.components = pairs  # type: ignore[attr-defined]
    return auto


# ---------------------------------------------------------------------------------------------
# Spot, when it is installed


def spot_available() -> bool:
    """Whether Spot's Python bindings can be imported."""
    try:
        import spot  # noqa: F401
    except Exception:
        return False
    return True


def _spot_text(f: Formula, names: dict[Formula, str]) -> str:
    """The formula in Spot's syntax with every atom renamed (comparisons are not Spot atoms)."""
    if isinstance(f, (Prop, Compare)):
        return names[f]
    if isinstance(f, Const):
        return "1" if f.value else "0"
    if isinstance(f, Not):
        return f"!({_spot_text(f.arg, names)})"
    if isinstance(f, (And, Or)):
        sym = " & " if isinstance(f, And) else " | "
        return "(" + sym.join(_spot_text(a, names) for a in f.args) + ")"
    if isinstance(f, (Next, Finally, Globally)):
        return f"{f.symbol}({_spot_text(f.arg, names)})"  # type: ignore[attr-defined]
    return f"(({_spot_text(f.left, names)}) {f.symbol} ({_spot_text(f.right, names)}))"  # type: ignore[attr-defined]


def spot_formula(f: Formula) -> tuple[str, dict[str, Formula]]:
    """The formula as Spot text over atoms p0, p1, … and the renaming back."""
    aps = atoms(f)
    names = {ap: f"p{i}" for i, ap in enumerate(aps)}
    return _spot_text(f, names), {v: k for k, v in names.items()}


def _translate_spot(f: Formula, aps: tuple[Formula, ...], masks: list[int] | None) -> Automaton:
    if not spot_available():
        raise SpecError("the Spot backend was requested but Spot is not installed")
    import spot

    text, back = spot_formula(f)
    aut = spot.translate(spot.formula(text), "Buchi", "state-based", "complete", "deterministic")
    if not aut.is_deterministic():
        raise SpecError(f"{f} has no deterministic Büchi automaton (Spot found none)")
    bdict = aut.get_dict()
    index = {ap: i for i, ap in enumerate(aps)}
    columns = list(range(1 << len(aps))) if masks is None else masks
    n = aut.num_states()
    table = np.zeros((n, len(columns)), dtype=np.int32)
    for q in range(n):
        for e in aut.out(q):
            guard = parse(str(spot.bdd_to_formula(e.cond, bdict)))
            for c, m in enumerate(columns):
                val = {name: bool(m >> index[atom] & 1) for name, atom in back.items()}
                if _holds_propositional(guard, val):
                    table[q, c] = e.dst
    accepting = frozenset(q for q in range(n) if aut.state_is_accepting(q))
    names = [f"spot {q}" for q in range(n)]
    return Automaton(aps, table, aut.get_init_state_number(), [accepting], names, masks, f)


def _holds_propositional(f: Formula, val: dict[str, bool]) -> bool:
    if isinstance(f, Const):
        return f.value
    if isinstance(f, Prop):
        return val[f.name]
    if isinstance(f, Not):
        return not _holds_propositional(f.arg, val)
    if isinstance(f, And):
        return all(_holds_propositional(a, val) for a in f.args)
    if isinstance(f, Or):
        return any(_holds_propositional(a, val) for a in f.args)
    raise SpecError(f"unexpected guard from Spot: {f}")
