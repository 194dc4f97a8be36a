"""Arenas: the variables and dynamics that give formulas their meaning, and decision procedures.

An :class:`Arena` declares finite-domain variables (integer ranges, enumerations such as
visibility ``low|high``, Boolean propositions), named definitions (``stop_cw`` for
``x_car <= 9 & v = 0``), and optional dynamics: safety formulas that every behaviour obeys, or an
explicit transition relation over valuations. The universe of behaviours (Def. 2.1) is the set of
infinite sequences of valuations allowed by the dynamics.

Decisions are made by automata (:mod:`avtest.logic.automata`): a formula is a Boolean function of
its temporal blocks (:mod:`avtest.logic.boolean`); each clause (positive blocks P, negative
blocks N) is non-empty iff the product of the arena with the deterministic Büchi automata of P
(Büchi condition) and of N (co-Büchi condition: the complement of a deterministic automaton)
has a reachable strongly connected component, avoiding N's accepting states, that has a cycle
through an accepting state of P. The accepting lasso found is returned as a witness.
"""

from __future__ import annotations

import functools
import itertools
import sys
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from avtest.diskcache import DiskCache, module_files, source_version
from avtest.errors import SpecError
from avtest.logic.automata import Automaton, translate
from avtest.logic.boolean import boolean_clauses
from avtest.logic.ltl import (
    FALSE,
    TRUE,
    Compare,
    Formula,
    Prop,
    conj,
    disj,
    neg,
    parse,
    subformulas,
)

__all__ = ["Arena", "Domain", "IntRange", "Enum", "Boolean", "Lasso", "Verdict"]

Value = bool | int | str


@dataclass(frozen=True)
class IntRange:
    """Integers lo..hi (inclusive)."""

    lo: int
    hi: int

    def values(self) -> tuple[int, ...]:
        return tuple(range(self.lo, self.hi + 1))

    def __str__(self) -> str:
        return f"{self.lo}..{self.hi}"


@dataclass(frozen=True)
class Enum:
    """One of a few named values (``low|high``)."""

    names: tuple[str, ...]

    def values(self) -> tuple[str, ...]:
        return self.names

    def __str__(self) -> str:
        return "|".join(self.names)


@dataclass(frozen=True)
class Boolean:
    """An atomic proposition: true or false."""

    def values(self) -> tuple[bool, ...]:
        return (False, True)

    def __str__(self) -> str:
        return "bool"


Domain = IntRange | Enum | Boolean


@dataclass(frozen=True)
class Lasso:
    """An ultimately periodic behaviour prefix · loop^ω of valuations (a witness)."""

    prefix: tuple[Mapping[str, Value], ...]
    loop: tuple[Mapping[str, Value], ...]

    def to_json(self) -> dict:
        return {"prefix": [dict(s) for s in self.prefix], "loop": [dict(s) for s in self.loop]}

    def __str__(self) -> str:
        def step(s: Mapping[str, Value]) -> str:
            parts = []
            for k, v in sorted(s.items()):
                if v is True:
                    parts.append(k)
                elif v is False:
                    parts.append(f"!{k}")
                else:
                    parts.append(f"{k}={v}")
            return "{" + ", ".join(parts) + "}"

        head = " ".join(step(s) for s in self.prefix)
        loop = " ".join(step(s) for s in self.loop)
        return (head + " " if head else "") + f"({loop})^ω"


@dataclass(frozen=True)
class Verdict:
    """Answer of a decision procedure, with a witness or counterexample lasso when there is one."""

    holds: bool
    lasso: Lasso | None = None

    def __bool__(self) -> bool:
        return self.holds


@dataclass
class Arena:
    """Finite-domain variables, definitions and dynamics that give formulas their meaning.

    ``definitions`` name formulas (expanded before deciding); ``enforced`` names properties
    that the explicit ``transitions`` guarantee on every behaviour (they expand to true);
    ``dynamics`` are formulas every behaviour obeys (conjoined to every question).
    """

    variables: dict[str, Domain]
    definitions: dict[str, Formula] = field(default_factory=dict)
    dynamics: tuple[Formula, ...] = ()
    transitions: Callable[[Mapping[str, Value]], Iterable[Mapping[str, Value]]] | None = None
    initial_states: tuple[Mapping[str, Value], ...] = ()
    enforced: dict[str, str] = field(default_factory=dict)
    name: str = "arena"

    def __post_init__(self) -> None:
        self.definitions = {k: parse(v) for k, v in self.definitions.items()}
        self.dynamics = tuple(parse(d) for d in self.dynamics)
        for k in list(self.definitions) + list(self.enforced):
            if k in self.variables:
                raise SpecError(f"{k} is both a variable and a definition of arena {self.name}")
        self._expanded: dict[Formula, Formula] = {}
        self._automata: dict[tuple[Formula, tuple[str, ...]], Automaton] = {}
        self._sat: dict[Formula, Verdict] = {}
        self._dynamics = conj(*(self.expand(d) for d in self.dynamics))
        if self.transitions is not None and not self.initial_states:
            raise SpecError(
                f"arena {self.name}: an explicit transition relation needs initial states"
            )

    # --- formulas over the arena ---------------------------------------------------------------

    def expand(self, formula: Formula | str) -> Formula:
        """The formula with definitions substituted and every name checked against the arena."""
        f = parse(formula)
        out = self._expanded.get(f)
        if out is None:
            out = self._expand(f, ())
            self._expanded[f] = out
        return out

    def _expand(self, f: Formula, stack: tuple[str, ...]) -> Formula:
        if isinstance(f, Prop):
            if f.name in self.enforced:  # guaranteed by the transition relation itself
                return TRUE
            if f.name in self.definitions:
                if f.name in stack:
                    raise SpecError(f"definition {f.name} of arena {self.name} refers to itself")
                return self._expand(self.definitions[f.name], stack + (f.name,))
            dom = self.variables.get(f.name)
            if dom is None:
                raise SpecError(self._unknown(f.name))
            if not isinstance(dom, Boolean):
                raise SpecError(
                    f"{f.name} is a variable with values {dom} in arena {self.name}; "
                    f"compare it (e.g. {f.name} = {dom.values()[0]}) instead of using it as a proposition"
                )
            return f
        if isinstance(f, Compare):
            self._check_compare(f)
            return f
        if not f.children:
            return f
        kids = tuple(self._expand(c, stack) for c in f.children)
        if kids == f.children:
            return f
        if hasattr(f, "args"):
            return type(f)(kids)  # type: ignore[call-arg]
        return type(f)(*kids)  # type: ignore[call-arg]

    def _unknown(self, name: str) -> str:
        known = sorted(set(self.variables) | set(self.definitions) | set(self.enforced))
        return f"unknown name {name}: arena {self.name} has {', '.join(known) or 'no variables'}"

    def _check_compare(self, f: Compare) -> None:
        doms = []
        for t in (f.left, f.right):
            if isinstance(t, str) and t in self.variables:
                doms.append(self.variables[t])
            else:
                doms.append(None)
        if doms == [None, None]:
            names = [t for t in (f.left, f.right) if isinstance(t, str)]
            raise SpecError(self._unknown(names[0]) if names else f"{f} compares no variable")
        for t, d, other in ((f.left, doms[0], doms[1]), (f.right, doms[1], doms[0])):
            if d is not None:
                if isinstance(d, Boolean):
                    raise SpecError(
                        f"{t} is a proposition in arena {self.name}; it cannot be compared in {f}"
                    )
                continue
            if isinstance(other, Enum):
                if not isinstance(t, str) or t not in other.names:
                    raise SpecError(f"{t} is not one of {other} in {f}")
                if f.op not in ("=", "!="):
                    raise SpecError(f"{f}: enumeration values can only be compared with = or !=")
            elif isinstance(other, IntRange):
                if not isinstance(t, int):
                    raise SpecError(self._unknown(t))  # type: ignore[arg-type]

    def variables_of(self, f: Formula) -> tuple[str, ...]:
        """Arena variables an (expanded) formula reads."""
        names: set[str] = set()
        for g in subformulas(f):
            if isinstance(g, Prop):
                names.add(g.name)
            elif isinstance(g, Compare):
                names.update(t for t in g.variables if t in self.variables)
        return tuple(sorted(names))

    def valuations(self, names: Sequence[str]) -> list[dict[str, Value]]:
        """Every valuation of the named variables."""
        domains = [self.variables[n].values() for n in names]
        return [dict(zip(names, combo)) for combo in itertools.product(*domains)]

    # --- decision procedures -------------------------------------------------------------------

    def satisfiable(self, formula: Formula | str) -> Verdict:
        """Whether some behaviour of the arena satisfies the formula (witness lasso if so)."""
        f = conj(self.expand(formula), self._dynamics)
        cached = self._sat.get(f)
        if cached is not None:
            return cached
        disk = _satisfiable_cache()
        key = disk.key((self._fingerprint(), str(f)))
        stored = disk.get(key)
        verdict = _verdict_of(stored) if stored is not None else None
        if verdict is None:
            verdict = Verdict(False)
            for pos, negs in boolean_clauses(f):
                lasso = self._clause_witness(conj(*pos), disj(*negs))
                if lasso is not None:
                    verdict = Verdict(True, lasso)
                    break
            disk.put(
                key, {"holds": verdict.holds, "lasso": verdict.lasso and verdict.lasso.to_json()}
            )
        self._sat[f] = verdict
        return verdict

    def _fingerprint(self) -> str:
        """What the arena's behaviours depend on, as text (the disk cache's key): its
        variables and domains, dynamics, enforced names and, when explicit, its reachable
        states and their successors."""
        if not hasattr(self, "_print"):
            parts = [
                self.name,
                repr([(k, type(d).__name__, str(d)) for k, d in sorted(self.variables.items())]),
                str(self._dynamics),
                repr(sorted(self.enforced.items())),
            ]
            if self.transitions is not None:
                states = self._arena_states()
                parts.append(repr([sorted(s.items()) for s in states]))
                parts.append(repr(self._succ))
            self._print = "\n".join(parts)
        return self._print

    def valid(self, formula: Formula | str) -> Verdict:
        """Whether every behaviour satisfies the formula (counterexample lasso if not)."""
        v = self.satisfiable(neg(parse(formula)))
        return Verdict(not v.holds, v.lasso)

    def implies(self, f: Formula | str, g: Formula | str) -> Verdict:
        """Whether f → g on every behaviour (counterexample: a behaviour of f & !g)."""
        v = self.satisfiable(conj(parse(f), neg(parse(g))))
        return Verdict(not v.holds, v.lasso)

    def equivalent(self, f: Formula | str, g: Formula | str) -> Verdict:
        """Whether f and g hold on the same behaviours (counterexample if not)."""
        a = self.implies(f, g)
        if not a:
            return a
        return self.implies(g, f)

    # --- emptiness ------------------------------------------------------------------------------

    def _automaton(
        self, f: Formula, names: tuple[str, ...], letters: list[dict], generalized: bool
    ) -> Automaton:
        key = (f, names, generalized)
        aut = self._automata.get(key)
        if aut is None:
            aut = translate(f, letters=letters, generalized=generalized)
            self._automata[key] = aut
        return aut

    def _clause_witness(self, positive: Formula, negative: Formula) -> Lasso | None:
        """A behaviour satisfying positive and not negative, or None."""
        if positive == FALSE or negative == TRUE:
            return None
        if self.transitions is None:
            names = tuple(
                sorted(set(self.variables_of(positive)) | set(self.variables_of(negative)))
            )
            letters = self.valuations(names)
        else:
            names = tuple(sorted(self.variables))
            letters = self._arena_states()
        pa = self._automaton(positive, names, letters, True)
        na = self._automaton(negative, names, letters, False)
        lasso = _lasso_search(pa, na, letters, self._arena_graph() if self.transitions else None)
        if lasso is None or self.transitions is not None:
            return lasso
        # the clause does not read the other variables: give them their first value
        rest = {k: d.values()[0] for k, d in self.variables.items() if k not in names}
        return Lasso(
            tuple({**rest, **s} for s in lasso.prefix), tuple({**rest, **s} for s in lasso.loop)
        )

    def _arena_states(self) -> list[dict]:
        if not hasattr(self, "_states"):
            assert self.transitions is not None
            seen: dict[tuple, int] = {}
            states: list[dict] = []
            queue = deque()
            for s in self.initial_states:
                key = tuple(sorted(s.items()))
                if key not in seen:
                    seen[key] = len(states)
                    states.append(dict(s))
                    queue.append(dict(s))
            succ: list[list[int]] = []
            while queue:
                s = queue.popleft()
                row = []
                for t in self.transitions(s):
                    key = tuple(sorted(t.items()))
                    if key not in seen:
                        seen[key] = len(states)
                        states.append(dict(t))
                        queue.append(dict(t))
                    row.append(seen[key])
                succ.append(row)
            self._states = states
            self._succ = succ
            self._initial_ids = list(
                range(len({tuple(sorted(s.items())) for s in self.initial_states}))
            )
        return self._states

    def _arena_graph(self) -> tuple[list[list[int]], list[int]]:
        """Successor lists of the reachable arena states, and the initial states' indices."""
        self._arena_states()
        return self._succ, self._initial_ids


def _lasso_search(
    pa: Automaton,
    na: Automaton,
    letters: list[dict],
    arena: tuple[list[list[int]], list[int]] | None,
) -> Lasso | None:
    """Accepting lasso of Büchi(pa) ∧ co-Büchi(na) over the letters (and the arena graph).

    The product's nodes (arena state or -1, state of pa, state of na) are numbered in
    breadth-first order from the start; the lasso's loop lies in a strongly connected part of
    the nodes where na does not accept (the first, in that order, that meets every acceptance
    set of pa), its prefix is the breadth-first path to the loop's first node."""
    col_p = np.array([pa.column(v) for v in letters], dtype=np.intp)
    col_n = np.array([na.column(v) for v in letters], dtype=np.intp)
    if arena is None:
        # every valuation may follow every valuation: the letter need not be part of the node
        distinct: dict[tuple[int, int], int] = {}
        for i, (a, b) in enumerate(zip(col_p.tolist(), col_n.tolist())):
            distinct.setdefault((a, b), i)
        moves = list(distinct.values())
        succ = None
        columns = {-1: (col_p[moves], col_n[moves])}
        starts = [(-1, pa.initial, na.initial)]
    else:
        succ, initial_ids = arena
        columns = {}
        starts = [
            (s, int(pa.table[pa.initial, col_p[s]]), int(na.table[na.initial, col_n[s]]))
            for s in initial_ids
        ]
    index: dict[tuple, int] = {}
    nodes: list[tuple] = []
    parent: list[int] = []  # the breadth-first tree: each node's first predecessor (-1: a start)
    entered: list[int] = []  # the letter read on the tree edge into each node
    out: list[list[tuple[int, int]]] = []  # (successor, letter) per node, in order
    for node in starts:
        if node not in index:
            index[node] = len(nodes)
            nodes.append(node)
            parent.append(-1)
            entered.append(node[0])
            out.append([])
    head = 0
    while head < len(nodes):
        s, qp, qn = nodes[head]
        steps = moves if succ is None else succ[s]
        cols = columns.get(s)
        if cols is None:  # the columns of the letters the arena may read after s
            cols = columns[s] = (col_p[steps], col_n[steps])
        # both automata's next states at once, per node (not per edge)
        next_p = pa.table[qp, cols[0]].tolist()
        next_n = na.table[qn, cols[1]].tolist()
        edges = out[head]
        for t, rp, rn in zip(steps, next_p, next_n):
            nxt = (-1 if succ is None else t, rp, rn)
            j = index.get(nxt)
            if j is None:
                j = index[nxt] = len(nodes)
                nodes.append(nxt)
                parent.append(head)
                entered.append(t)
                out.append([])
            edges.append((j, t))
        head += 1
    acc_n = na.accepting
    good = [n[2] not in acc_n for n in nodes]
    for comp in _components(out, good):
        members = set(comp)
        hits = [sorted(nodes[u] for u in comp if nodes[u][1] in acc) for acc in pa.acceptance]
        if not all(hits):
            continue
        stops = [index[h[0]] for h in hits]
        stops = list(dict.fromkeys(stops))
        if len(stops) == 1:
            cycle = _shortest_path(out, members, stops[0], stops[0])
        else:
            cycle = []
            for a, b in zip(stops, stops[1:] + stops[:1]):
                cycle.extend(_shortest_path(out, members, a, b) or [])
        if not cycle:
            continue  # one node without a loop on itself
        prefix_nodes = []
        u = stops[0]
        while u != -1:
            prefix_nodes.append(u)
            u = parent[u]
        prefix_nodes.reverse()
        prefix = [letters[entered[m]] for m in prefix_nodes[1:]]
        if arena is not None:
            prefix.insert(0, letters[nodes[prefix_nodes[0]][0]])
        return Lasso(tuple(prefix), tuple(letters[t] for t in cycle))
    return None


def _components(out: list[list[tuple[int, int]]], keep: list[bool]) -> Iterator[list[int]]:
    """The strongly connected components of the nodes kept (edges between kept nodes), each
    once, in the order of their first node (Tarjan's algorithm, without recursion)."""
    n = len(out)
    order = [-1] * n  # discovery number
    low = [0] * n
    on_stack = [False] * n
    stack: list[int] = []
    found: list[list[int]] = []
    counter = 0
    for root in range(n):
        if not keep[root] or order[root] >= 0:
            continue
        work = [(root, 0)]
        order[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack[root] = True
        while work:
            u, i = work[-1]
            edges = out[u]
            while i < len(edges):
                v = edges[i][0]
                i += 1
                if not keep[v]:
                    continue
                if order[v] < 0:
                    work[-1] = (u, i)
                    order[v] = low[v] = counter
                    counter += 1
                    stack.append(v)
                    on_stack[v] = True
                    work.append((v, 0))
                    break
                if on_stack[v] and order[v] < low[u]:
                    low[u] = order[v]
            else:
                work.pop()
                if work:
                    w = work[-1][0]
                    if low[u] < low[w]:
                        low[w] = low[u]
                if low[u] == order[u]:
                    comp = []
                    while True:
                        v = stack.pop()
                        on_stack[v] = False
                        comp.append(v)
                        if v == u:
                            break
                    found.append(comp)
    found.sort(key=min)
    return iter(found)


def _shortest_path(
    out: list[list[tuple[int, int]]], members: set[int], a: int, b: int
) -> list[int] | None:
    """The letters of a shortest path from a to b through the members (a == b: a shortest
    cycle, at least one edge), or None."""
    previous: dict[int, tuple[int, int]] = {}
    frontier = [a]
    seen = {a} if a != b else set()
    while frontier:
        following = []
        for u in frontier:
            for v, letter in out[u]:
                if v not in members or v in seen:
                    continue
                seen.add(v)
                previous[v] = (u, letter)
                if v == b:
                    path = []
                    while True:
                        u2, t = previous[v]
                        path.append(t)
                        v = u2
                        if v == a:
                            return path[::-1]
                following.append(v)
        frontier = following
    return None


@functools.cache
def _satisfiable_cache() -> DiskCache:
    """Satisfiability answers on disk, for this version of the decision procedure (the
    sources of :mod:`avtest.logic` and of this module)."""
    import avtest.logic

    return DiskCache(
        "satisfiable", source_version(module_files(avtest.logic, sys.modules[__name__]))
    )


def _verdict_of(stored: object) -> Verdict | None:
    """A Verdict from its stored JSON (None when it is not one)."""
    try:
        lasso = stored["lasso"]  # type: ignore[index]
        witness = None if lasso is None else Lasso(tuple(lasso["prefix"]), tuple(lasso["loop"]))
        return Verdict(bool(stored["holds"]), witness)  # type: ignore[index]
    except (KeyError, TypeError):
        return None
