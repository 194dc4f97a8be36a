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
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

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

if TYPE_CHECKING:
    import networkx as nx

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
    """Accepting lasso of Büchi(pa) ∧ co-Büchi(na) over the letters (and the arena graph)."""
    col_p = [pa.column(v) for v in letters]
    col_n = [na.column(v) for v in letters]
    acc_sets, acc_n = pa.acceptance, na.accepting
    # nodes: (arena letter or -1, qp, qn); edges labeled by the letter read
    if arena is None:
        # every valuation may follow every valuation: the letter need not be part of the node
        distinct: dict[tuple[int, int], int] = {}
        for i, (a, b) in enumerate(zip(col_p, col_n)):
            distinct.setdefault((a, b), i)
        moves = list(distinct.values())
        start_nodes = [(-1, pa.initial, na.initial)]

        def successors(node):
            _, qp, qn = node
            for i in moves:
                yield i, (-1, int(pa.table[qp, col_p[i]]), int(na.table[qn, col_n[i]]))

    else:
        succ, initial_ids = arena
        start_nodes = []
        first_letter: dict[tuple, int] = {}
        for s in initial_ids:
            node = (s, int(pa.table[pa.initial, col_p[s]]), int(na.table[na.initial, col_n[s]]))
            start_nodes.append(node)
            first_letter[node] = s

        def successors(node):
            s, qp, qn = node
            for t in succ[s]:
                yield t, (t, int(pa.table[qp, col_p[t]]), int(na.table[qn, col_n[t]]))

    import networkx as nx  # imported where a counterexample is built (0.2 s at start-up)

    graph = nx.DiGraph()
    parent: dict[tuple, tuple | None] = {}
    queue = deque()
    for node in start_nodes:
        if node not in parent:
            parent[node] = None
            graph.add_node(node)
            queue.append(node)
    labels: dict[tuple, int] = {}
    while queue:
        node = queue.popleft()
        for letter, nxt in successors(node):
            graph.add_edge(node, nxt, letter=letter)
            if nxt not in parent:
                parent[nxt] = node
                labels[nxt] = letter
                queue.append(nxt)
    good = graph.subgraph([n for n in graph if n[2] not in acc_n])
    for comp in nx.strongly_connected_components(good):
        hits = [sorted(n for n in comp if n[1] in acc) for acc in acc_sets]
        if not all(hits):
            continue
        sub = good.subgraph(comp)
        if len(comp) == 1 and not sub.has_edge(hits[0][0], hits[0][0]):
            continue
        # a cycle from the first accepting state through one state of every acceptance set
        stops = list(dict.fromkeys(h[0] for h in hits))
        if len(stops) == 1:
            cycle = _cycle_through(sub, stops[0]) or []
        else:
            cycle = []
            for a, b in zip(stops, stops[1:] + stops[:1]):
                cycle.extend(_path(sub, a, b))
        if not cycle:
            continue
        prefix_nodes = []
        n: tuple | None = stops[0]
        while n is not None:
            prefix_nodes.append(n)
            n = parent[n]
        prefix_nodes.reverse()
        prefix = [letters[labels[m]] for m in prefix_nodes[1:]]
        if arena is not None:
            prefix.insert(0, letters[prefix_nodes[0][0]])
        loop = [letters[graph.edges[a, b]["letter"]] for a, b in cycle]
        return Lasso(tuple(prefix), tuple(loop))
    return None


def _path(g: nx.DiGraph, a: tuple, b: tuple) -> list[tuple[tuple, tuple]]:
    """Edges of a shortest path from a to b (both in one strongly connected component)."""
    import networkx as nx

    nodes = nx.shortest_path(g, a, b)
    return list(zip(nodes[:-1], nodes[1:]))


def _cycle_through(g: nx.DiGraph, node: tuple) -> list[tuple[tuple, tuple]] | None:
    """Edges of a shortest cycle from node back to itself, or None."""
    import networkx as nx

    best = None
    for succ in g.successors(node):
        if succ == node:
            return [(node, node)]
        try:
            path = nx.shortest_path(g, succ, node)
        except nx.NetworkXNoPath:
            continue
        if best is None or len(path) + 1 < len(best):
            best = [node] + path
    if best is None:
        return None
    return list(zip(best[:-1], best[1:]))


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
