"""Composition with Pacti, composition graphs (Def. 5.3), the diagnostics graph (Def. 5.5) and map.

The system is composed in its composition order (Def. 5.4), ``C_comp,m = C_comp,m-1 || C_m``,
with Pacti's :class:`PolyhedralIoContract`. Pacti is used as is; which operand terms produced a
composed term is recovered afterwards from exact Farkas certificates (:mod:`.provenance`):

* a composed guarantee ``t`` is implied by the operands' terms and the composed assumptions;
  its in-edges come from the terms of a minimal-support certificate (guarantees preferred);
* every operand assumption ``x`` is implied by the composed assumptions together with the other
  operand's terms (the context Pacti refines ``x`` with). That *cause certificate* is what
  FINDCAUSEFORASSUMPTION returns (Section 5.3); it also gives the in-edges of the composed
  assumptions it uses (from ``x`` and from the context terms used).

The diagnostics map ``CM(s)`` (Eq. 5.2) is the set of component-level vertices (no in-edges)
with a path to ``s``.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from fractions import Fraction

import networkx as nx

from avtest.diagnostics.provenance import Certificate, implication_certificate
from avtest.diagnostics.system_file import Statement, SystemSpec, keep_at
from avtest.diagnostics.terms import Term
from avtest.errors import CampaignError


@dataclass(frozen=True)
class Vertex:
    """A term of a component contract or of a composition ``C_comp,m``."""

    id: str
    term: Term
    kind: str  # "assumption" | "guarantee"
    owner: str  # component name, or "C_comp,m"
    level: int  # the m of C_comp,m; 0 for component terms
    statement: Statement | None = None

    def __str__(self) -> str:
        return str(self.term)


@dataclass
class ContractTerms:
    """The vertex ids of one contract's assumptions and guarantees, with its interface."""

    name: str
    inputs: list[str]
    outputs: list[str]
    assumptions: list[str]
    guarantees: list[str]

    @property
    def all(self) -> list[str]:
        """Assumptions, then guarantees."""
        return self.assumptions + self.guarantees


@dataclass
class Step:
    """One composition ``C_comp,m = left || right`` and its certificates (Def. 5.3)."""

    m: int
    left: ContractTerms
    right: ContractTerms
    result: ContractTerms
    generation: dict[str, Certificate] = field(default_factory=dict)  # composed g → cert
    causes: dict[str, Certificate | None] = field(default_factory=dict)  # operand a → cert


@dataclass
class DiagnosticsGraph:
    """Def. 5.5: the union of the composition graphs of every step of the composition order."""

    spec: SystemSpec
    vertices: dict[str, Vertex]
    steps: list[Step]
    graph: nx.DiGraph
    system: ContractTerms

    def diagnostics_map(self, vertex: str) -> list[Vertex]:
        """Eq. (5.2): the component-level terms with a path to *vertex*, in composition order."""
        if self.vertices[vertex].statement is not None:
            leaves = {vertex}
        else:
            leaves = {
                u
                for u in nx.ancestors(self.graph, vertex)
                if self.graph.in_degree(u) == 0 and self.vertices[u].statement is not None
            }
        order = {s.id: n for n, s in enumerate(self.spec.statements)}
        return [self.vertices[u] for u in sorted(leaves, key=order.__getitem__)]

    def step_of(self, vertex: str) -> int | None:
        """The first step at which *vertex* is an operand term, or None (a system term)."""
        for step in self.steps:
            if vertex in step.left.all or vertex in step.right.all:
                return step.m
        return None

    def find_cause_for_assumption(self, vertex: str) -> list[str]:
        """FINDCAUSEFORASSUMPTION (Section 5.3): the context terms used to refine an assumption.

        Follows the assumption through the composition: at each step its cause certificate
        names context terms of the other operand (collected) and composed assumptions that carry
        it on to the next step (followed); system-level assumptions end the walk.
        """
        found: list[str] = []
        seen: set[str] = set()
        frontier = [vertex]
        while frontier:
            x = frontier.pop(0)
            if x in seen:
                continue
            seen.add(x)
            m = self.step_of(x)
            if m is None:
                continue
            cert = self.steps[m - 2].causes.get(x)
            if cert is None:
                continue
            result = set(self.steps[m - 2].result.assumptions)
            for u in cert.ids:
                if u in result:
                    frontier.append(u)
                elif u not in found:
                    found.append(u)
        return found


def _to_term(pacti_term) -> Term:
    coeffs = {
        str(v.name): Fraction(float(c)).limit_denominator(10**6)
        for v, c in pacti_term.variables.items()
    }
    return Term.make(coeffs, Fraction(float(pacti_term.constant)).limit_denominator(10**6))


def _to_pacti(inputs: list[str], outputs: list[str], a: list[Term], g: list[Term]):
    from pacti.contracts import PolyhedralIoContract
    from pacti.iocontract import Var
    from pacti.terms.polyhedra import PolyhedralTerm, PolyhedralTermList

    def terms(ts: list[Term]):
        return PolyhedralTermList(
            [PolyhedralTerm({Var(v): float(c) for v, c in t.coeffs}, float(t.const)) for t in ts]
        )

    return PolyhedralIoContract(
        terms(a), terms(g), [Var(v) for v in inputs], [Var(v) for v in outputs], simplify=False
    )


def _weights(ids: list[str], vertices: dict[str, Vertex], cheap: set[str]) -> list[float]:
    """Tie-breaking weights in [1, 1 + 1/n): *cheap* first, then guarantees, then by position."""
    n = len(ids) + 1
    out = []
    for j, u in enumerate(ids):
        w = 1.0
        if u not in cheap:
            w += (0.25 if vertices[u].kind == "guarantee" else 0.5) / n
        out.append(w + 0.2 * j / (n * n))
    return out


@dataclass(frozen=True)
class Composed:
    """One composition ``C_comp,m`` as Pacti computed it: its interface and its terms."""

    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    assumptions: tuple[Term, ...]
    guarantees: tuple[Term, ...]

    def to_json(self) -> dict:
        return {
            "inputs": list(self.inputs),
            "outputs": list(self.outputs),
            "assumptions": [_term_json(t) for t in self.assumptions],
            "guarantees": [_term_json(t) for t in self.guarantees],
        }

    @staticmethod
    def from_json(data: dict) -> Composed:
        return Composed(
            tuple(data["inputs"]),
            tuple(data["outputs"]),
            tuple(_term_of(t) for t in data["assumptions"]),
            tuple(_term_of(t) for t in data["guarantees"]),
        )


def _term_json(t: Term) -> list:
    return [[[v, str(c)] for v, c in t.coeffs], str(t.const)]


def _term_of(data: list) -> Term:
    coeffs, const = data
    return Term.make({v: Fraction(c) for v, c in coeffs}, Fraction(const))


def _spec_json(spec: SystemSpec) -> str:
    """What the compositions of a system file depend on: each component's interface and terms
    in the order, and the variables kept."""
    import json

    return json.dumps(
        {
            "keep": spec.keep,
            "components": [
                [
                    c.inputs,
                    c.outputs,
                    [_term_json(s.term) for s in c.assumptions],
                    [_term_json(s.term) for s in c.guarantees],
                ]
                for c in spec.components
            ],
        },
        sort_keys=True,
    )


def compositions(spec: SystemSpec) -> list[Composed]:
    """Algorithm 5.2, lines 2–4: ``C_comp,m = C_comp,m-1 || C_m`` for m = 2, …, n, with Pacti.

    Kept on disk (:mod:`avtest.diskcache`), keyed by the components' interfaces and terms, what
    is kept, Pacti's version and this module's code: every failing run of a campaign diagnoses
    against the same system file, and Pacti takes most of a diagnosis's time (measured: 0.7 of
    1.0 s on the pedestrian's six components)."""
    from importlib.metadata import version

    from avtest.diskcache import DiskCache, module_files, source_version

    cache = DiskCache(
        "compositions", source_version(module_files(sys.modules[__name__])) + version("pacti")
    )
    key = cache.key([_spec_json(spec)])
    stored = cache.get(key)
    if isinstance(stored, list) and len(stored) == len(spec.components) - 1:
        try:
            return [Composed.from_json(step) for step in stored]
        except (KeyError, TypeError, ValueError):
            pass  # an entry of another shape: computed again
    out = _compose_with_pacti(spec)
    cache.put(key, [c.to_json() for c in out])
    return out


def _compose_with_pacti(spec: SystemSpec) -> list[Composed]:
    first = spec.components[0]
    left_name = first.name
    left_outputs = list(first.outputs)
    left_pacti = _to_pacti(
        first.inputs,
        first.outputs,
        [s.term for s in first.assumptions],
        [s.term for s in first.guarantees],
    )
    out: list[Composed] = []
    for m, comp in enumerate(spec.components[1:], start=2):
        right_pacti = _to_pacti(
            comp.inputs,
            comp.outputs,
            [s.term for s in comp.assumptions],
            [s.term for s in comp.guarantees],
        )
        keep = [
            v
            for v in keep_at(spec.components, spec.keep, m - 1)
            if v in left_outputs or v in comp.outputs
        ]
        try:
            result = left_pacti.compose(right_pacti, vars_to_keep=keep)
        except Exception as e:  # Pacti raises its own error types (feedback, elimination)
            detail = " ".join(str(e).split())
            raise CampaignError(
                f"Pacti cannot compose {left_name} with {comp.name} (step {m}): {detail[:300]}",
                spec.path,
                comp.line,
            ) from None
        composed = Composed(
            tuple(str(v.name) for v in result.inputvars),
            tuple(str(v.name) for v in result.outputvars),
            tuple(_to_term(t) for t in result.a.terms),
            tuple(_to_term(t) for t in result.g.terms),
        )
        out.append(composed)
        left_pacti, left_outputs = result, list(composed.outputs)
        left_name = "system" if m == len(spec.components) else f"C_comp,{m}"
    return out


def build_graph(spec: SystemSpec) -> DiagnosticsGraph:
    """Algorithm 5.2, lines 2–7: compose in order and build the diagnostics graph (Def. 5.5)."""
    vertices: dict[str, Vertex] = {}
    g = nx.DiGraph()
    for s in spec.statements:
        vertices[s.id] = Vertex(s.id, s.term, s.kind, s.component, 0, s)
        g.add_node(s.id)

    def comp_terms(c) -> ContractTerms:
        return ContractTerms(
            c.name,
            list(c.inputs),
            list(c.outputs),
            [s.id for s in c.assumptions],
            [s.id for s in c.guarantees],
        )

    left = comp_terms(spec.components[0])
    steps: list[Step] = []
    for (m, comp), composed in zip(enumerate(spec.components[1:], start=2), compositions(spec)):
        right = comp_terms(comp)
        name = "system" if m == len(spec.components) else f"C_comp,{m}"
        rid = "sys" if name == "system" else f"comp{m}"
        res = ContractTerms(name, list(composed.inputs), list(composed.outputs), [], [])
        for kind, terms, ids in (
            ("assumption", composed.assumptions, res.assumptions),
            ("guarantee", composed.guarantees, res.guarantees),
        ):
            for j, term in enumerate(terms):
                vid = f"{rid}.{kind[0]}{j}"
                vertices[vid] = Vertex(vid, term, kind, name, m, None)
                g.add_node(vid)
                ids.append(vid)
        step = Step(m, left, right, res)
        # composed guarantees: implied by operand terms and the composed assumptions
        cands = left.all + right.all + res.assumptions
        operand = set(left.all) | set(right.all)
        pairs = [(u, vertices[u].term) for u in cands]
        for t in res.guarantees:
            cert = implication_certificate(
                vertices[t].term, pairs, _weights(cands, vertices, operand)
            )
            if cert is None:
                raise CampaignError(
                    f"internal: no certificate for composed guarantee {vertices[t]} (step {m})",
                    spec.path,
                )
            step.generation[t] = cert
            for u in cert.ids:
                g.add_edge(u, t)
        # operand assumptions: implied by the composed assumptions and the other side's terms
        for side, other in ((left, right), (right, left)):
            ctx = res.assumptions + other.guarantees + other.assumptions
            cpairs = [(u, vertices[u].term) for u in ctx]
            w = _weights(ctx, vertices, set(res.assumptions))
            for x in side.assumptions:
                cert = implication_certificate(vertices[x].term, cpairs, w)
                step.causes[x] = cert
                if cert is None:
                    continue
                images = [u for u in cert.ids if u in set(res.assumptions)]
                context = [u for u in cert.ids if u not in set(res.assumptions)]
                for t in images:
                    g.add_edge(x, t)
                    for c in context:
                        g.add_edge(c, t)
        # a composed assumption no operand assumption needed: edges from what implies it
        for t in res.assumptions:
            if g.in_degree(t) == 0:
                ops = left.all + right.all
                cert = implication_certificate(
                    vertices[t].term, [(u, vertices[u].term) for u in ops]
                )
                for u in cert.ids if cert is not None else []:
                    g.add_edge(u, t)
        steps.append(step)
        left = res
    if not steps:
        system = left
    else:
        system = steps[-1].result
    return DiagnosticsGraph(spec, vertices, steps, g, system)
