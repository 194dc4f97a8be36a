"""TRACE and DIAGNOSE (Algorithms 5.1 and 5.2) on an assignment of values or on a run log.

Statements are evaluated exactly (rational arithmetic) against the values a component logged
(its inputs and outputs); every statement evaluated is counted once: ``L`` of the ``K``
component-level terms (Proposition 5.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

from avtest.diagnostics.graph import DiagnosticsGraph
from avtest.diagnostics.system_file import Statement, SystemSpec
from avtest.errors import LogError, SpecError
from avtest.jsonfile import read_json


@dataclass
class Assignment:
    """Values at one instant: per component (its logged inputs and outputs) and system-wide."""

    components: dict[str, dict[str, Fraction]]
    system: dict[str, Fraction]
    step: int | None = None
    time: float | None = None
    notes: list[str] = field(default_factory=list)


@dataclass
class Check:
    """One statement evaluated against the values (a line of the report)."""

    statement: Statement
    values: dict[str, Fraction]
    lhs: Fraction
    holds: bool
    why: str


@dataclass
class Diagnosis:
    """The outcome of DIAGNOSE for every violated system-level guarantee at one instant."""

    status: str  # "diagnosed" | "no-failure" | "assumptions-violated"
    violated: list[str]  # vertex ids of violated system-level guarantees
    failed_assumptions: list[str]
    maps: dict[str, list[str]]  # violated guarantee → CM leaves (vertex ids)
    checks: list[Check]
    blamed: list[str]
    total: int
    assignment: Assignment
    traced: set[str] = field(default_factory=set)  # vertices TRACE was called on

    @property
    def checked(self) -> int:
        """L: the number of component-level statements evaluated."""
        return len(self.checks)


def _num(x: Fraction) -> int | float:
    return int(x) if x.denominator == 1 else float(x)


def _value(raw, where: str) -> Fraction:
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        raise SpecError(f"{where}: {raw!r} is not a number")
    if isinstance(raw, float) and not math.isfinite(raw):
        raise SpecError(f"{where}: {raw!r} is not a finite number")
    return Fraction(raw)


class _Tracer:
    def __init__(self, dg: DiagnosticsGraph, values: Assignment):
        self.dg = dg
        self.values = values
        self.done: dict[str, Check] = {}
        self.blamed: list[str] = []
        self.traced: set[str] = set()

    def holds(self, st: Statement, why: str) -> bool:
        """NOTSATISFIED's complement, evaluated once per statement (counted in L)."""
        if st.id in self.done:
            return self.done[st.id].holds
        view = self.values.components.get(st.component, {})
        missing = sorted(v for v in st.term.vars if v not in view)
        if missing:
            raise SpecError(
                f"no value for {', '.join(missing)} of component {st.component} "
                f"(needed to check {st})"
            )
        vals = {v: view[v] for v in sorted(st.term.vars)}
        lhs = st.term.lhs(vals)
        check = Check(st, vals, lhs, lhs <= st.term.const, why)
        self.done[st.id] = check
        return check.holds

    def trace(self, vertex: str, why: str) -> None:
        """Algorithm 5.1 (TRACE) for the term at *vertex*."""
        if vertex in self.traced:
            return
        self.traced.add(vertex)
        spec = self.dg.spec
        for leaf in self.dg.diagnostics_map(vertex):
            st = leaf.statement
            assert st is not None
            if st.kind != "guarantee":
                continue
            if self.holds(st, why):
                continue
            comp = spec.component(st.component)
            assumptions_ok = True
            for a in comp.assumptions:
                if not self.holds(a, f"assumption of {comp.name} (its guarantee {st} fails)"):
                    assumptions_ok = False
                    for c in self.dg.find_cause_for_assumption(a.id):
                        self.trace(c, f"refines {comp.name}'s assumption {a}")
            if assumptions_ok and comp.name not in self.blamed:
                self.blamed.append(comp.name)


def diagnose(dg: DiagnosticsGraph, values: Assignment) -> Diagnosis:
    """Algorithm 5.2 (DIAGNOSE) for every system-level guarantee violated by *values*.

    A system-level failure needs satisfied system-level assumptions; otherwise nothing is
    traced (status ``assumptions-violated``).
    """
    sysview = values.system
    failed_a: list[str] = []
    violated: list[str] = []
    for kind, ids, out in (
        ("assumption", dg.system.assumptions, failed_a),
        ("guarantee", dg.system.guarantees, violated),
    ):
        for u in ids:
            term = dg.vertices[u].term
            missing = sorted(v for v in term.vars if v not in sysview)
            if missing:
                raise SpecError(
                    f"no value for {', '.join(missing)} (needed to check the system-level "
                    f"{kind} {term})"
                )
            if not term.holds(sysview):
                out.append(u)
    tracer = _Tracer(dg, values)
    maps: dict[str, list[str]] = {}
    if failed_a:
        status = "assumptions-violated"
        violated_report = violated
    elif not violated:
        status = "no-failure"
        violated_report = []
    else:
        status = "diagnosed"
        violated_report = violated
        for g in violated:
            maps[g] = [v.id for v in dg.diagnostics_map(g)]
            tracer.trace(g, f"in CM({dg.vertices[g]})")
    return Diagnosis(
        status,
        violated_report,
        failed_a,
        maps,
        list(tracer.done.values()),
        tracer.blamed,
        len(dg.spec.statements),
        values,
        tracer.traced,
    )


# -- inputs -----------------------------------------------------------------------------------


def assignment_from_values(spec: SystemSpec, path: str | Path) -> Assignment:
    """A trace given as one assignment (JSON object variable → number), as in Examples 5.4–5.5."""
    data = read_json(path, "values file", SpecError)
    if isinstance(data, dict) and isinstance(data.get("values"), dict):
        data = data["values"]
    if not isinstance(data, dict):
        raise SpecError(f"{path}: a values file is a JSON object of variable → number")
    vals = {str(k): _value(v, f"{path}: {k}") for k, v in data.items()}
    known = {v for c in spec.components for v in c.inputs + c.outputs}
    unknown = sorted(set(vals) - known)
    if unknown:
        raise SpecError(f"{path}: unknown variable(s) {', '.join(unknown)} for system {spec.name}")
    return Assignment({c.name: vals for c in spec.components}, vals)


def component_topics(spec: SystemSpec) -> dict[str, str]:
    """Component name → the log topic its inputs and outputs are read from."""
    return {c.name: "/avtest/component/" + c.topic for c in spec.components}


def assignments_from_log(spec: SystemSpec, log) -> list[Assignment]:
    """One :class:`Assignment` per step of a run log (``RunLog``), from its component topics."""
    topics = component_topics(spec)
    missing = [topics[c.name] for c in spec.components if c.topic not in log.components]
    if missing:
        raise LogError(
            f"{log.path}: the log has no topic {', '.join(missing)} needed by system {spec.name} "
            f"(it has {', '.join('/avtest/component/' + n for n in sorted(log.components)) or 'none'})"
        )
    per: dict[str, dict[int, dict]] = {}
    for c in spec.components:
        per[c.name] = {}
        for msg in log.components[c.topic]:
            per[c.name][msg["k"]] = msg
    ks = sorted(set.intersection(*(set(d) for d in per.values())))
    producer = {v: c.name for c in spec.components for v in c.outputs}
    out: list[Assignment] = []
    for k in ks:
        views: dict[str, dict[str, Fraction]] = {}
        system: dict[str, Fraction] = {}
        notes: list[str] = []
        for c in spec.components:
            msg = per[c.name][k]
            view: dict[str, Fraction] = {}
            for part, names in (("inputs", c.inputs), ("outputs", c.outputs)):
                got = msg.get(part) or {}
                if not isinstance(got, dict):
                    raise LogError(
                        f"{log.path}: {topics[c.name]} step {k}: '{part}' is not an object"
                    )
                for v in names:
                    if v not in got:
                        raise LogError(
                            f"{log.path}: {topics[c.name]} step {k}: no value for {part[:-1]} {v!r}"
                        )
                    try:
                        view[v] = _value(got[v], f"{topics[c.name]} step {k}: {v}")
                    except SpecError as e:
                        raise LogError(f"{log.path}: {e}") from None
            views[c.name] = view
        for c in spec.components:
            for v in c.outputs:
                system[v] = views[c.name][v]
        for c in spec.components:
            for v in c.inputs:
                if v in producer:
                    if views[c.name][v] != system[v]:
                        notes.append(
                            f"{v}: {producer[v]} output {_num(system[v])}, {c.name} input "
                            f"{_num(views[c.name][v])}"
                        )
                else:
                    system.setdefault(v, views[c.name][v])
        time = per[spec.components[0].name][k].get("time")
        out.append(Assignment(views, system, k, time, notes))
    return out


# -- the command ------------------------------------------------------------------------------


def diagnosis_json(dg: DiagnosticsGraph, d: Diagnosis, source: str) -> dict:
    """``avtest diagnose --json``: violated, map, blamed, checked (L), total (K), and details."""
    v = dg.vertices

    def pair(u: str) -> list[str]:
        return [str(v[u]), v[u].owner]

    all_map: list[list[str]] = []
    for leaves in d.maps.values():
        for u in leaves:
            if pair(u) not in all_map:
                all_map.append(pair(u))
    sys_terms = dg.system
    return {
        "system": dg.spec.name,
        "source": source,
        "step": d.assignment.step,
        "time": d.assignment.time,
        "status": d.status,
        "system_contract": {
            "inputs": sys_terms.inputs,
            "outputs": sys_terms.outputs,
            "assumptions": [str(v[u]) for u in sys_terms.assumptions],
            "guarantees": [str(v[u]) for u in sys_terms.guarantees],
        },
        "violated": [str(v[u]) for u in d.violated],
        "failed_assumptions": [str(v[u]) for u in d.failed_assumptions],
        "map": all_map,
        "maps": {str(v[g]): [pair(u) for u in leaves] for g, leaves in d.maps.items()},
        "checks": [
            {
                "component": c.statement.component,
                "kind": c.statement.kind,
                "statement": str(c.statement),
                "values": {k: _num(x) for k, x in c.values.items()},
                "lhs": _num(c.lhs),
                "bound": _num(c.statement.term.const),
                "holds": c.holds,
                "why": c.why,
            }
            for c in d.checks
        ],
        "blamed": d.blamed,
        "checked": d.checked,
        "total": d.total,
        "notes": d.assignment.notes,
    }


def format_text(out: dict) -> str:
    """The text ``avtest diagnose`` prints."""
    where = f" at step {out['step']}" if out["step"] is not None else ""
    lines = [f"system    {out['system']}  ({out['source']}{where})"]
    sc = out["system_contract"]
    lines.append(f"contract  A: {', '.join(sc['assumptions']) or 'true'}")
    lines.append(f"          G: {', '.join(sc['guarantees']) or 'true'}")
    if out["status"] == "no-failure":
        lines.append("no system-level guarantee fails under satisfied system-level assumptions")
        return "\n".join(lines)
    if out["status"] == "assumptions-violated":
        lines.append(
            "system-level assumptions violated: "
            + ", ".join(out["failed_assumptions"])
            + " (not a system failure; nothing to diagnose)"
        )
        return "\n".join(lines)
    for g, pairs in out["maps"].items():
        lines.append(f"violated  {g}")
        lines.append(f"  CM({g}) = {{" + ", ".join(f"({t}, {c})" for t, c in pairs) + "}")
    lines.append("checked:")
    width = max(len(c["component"]) for c in out["checks"]) if out["checks"] else 0
    for c in out["checks"]:
        vals = ", ".join(f"{k}={x}" for k, x in c["values"].items())
        mark = "ok  " if c["holds"] else "FAIL"
        lines.append(
            f"  {mark} {c['component']:<{width}} {c['kind']:<10} {c['statement']:<28} [{vals}]"
            f"  ({c['why']})"
        )
    blamed = ", ".join(out["blamed"]) or "none found"
    lines.append(f"blamed    {blamed}")
    lines.append(f"checked   L = {out['checked']} of K = {out['total']} statements")
    for n in out["notes"]:
        lines.append(f"note      logged values disagree: {n}")
    return "\n".join(lines)


def first_failure(dg: DiagnosticsGraph, steps: list[Assignment]) -> Assignment | None:
    """The first step whose values violate a system-level guarantee under satisfied assumptions."""
    return next((a for a in steps if _violates(dg, a)), None)


def _violates(dg: DiagnosticsGraph, a: Assignment) -> bool:
    ok_a = all(dg.vertices[u].term.holds(a.system) for u in dg.system.assumptions)
    return ok_a and any(not dg.vertices[u].term.holds(a.system) for u in dg.system.guarantees)


def failure_for_monitor(
    dg: DiagnosticsGraph, steps: list[Assignment], monitor_step: int, rests_on: str
) -> tuple[Assignment | None, str]:
    """The instant DIAGNOSE (Alg. 5.2) examines for a failure a monitor reported at
    ``monitor_step``, and why that one.

    When the components' values violate a system-level guarantee at the monitor's step, the
    onset of that violation: the first step of the unbroken run of violating steps that ends
    there (the monitor's step itself when it starts there) — a component that failed at the
    onset and whose effect persisted is to blame, not one that follows from it. Otherwise the
    failure rests on other steps than the system file's instantaneous measures show: for a
    state formula (``rests_on == "step"``, G ψ) its cause lies before it, so the last violating
    step before; for an obligation (``"suffix"``, G(p -> F q): p at the step and no q after)
    on what follows, so the first violating step after. Failing that, the nearest one on the
    other side; the monitor's step when no step violates one."""
    ordered = [a for a in steps if a.step is not None]
    index = next((i for i, a in enumerate(ordered) if a.step == monitor_step), None)
    if index is not None and _violates(dg, ordered[index]):
        onset = index
        while onset > 0 and _violates(dg, ordered[onset - 1]):
            onset -= 1
        if onset == index:
            return ordered[index], "the monitor's step"
        gap = monitor_step - ordered[onset].step
        return ordered[onset], (
            f"{_steps(gap)} before the monitor's: the components' values violate a "
            f"system-level guarantee at the monitor's step and without a break since this "
            "step, the onset of that violation"
        )
    before = [a for a in ordered if a.step < monitor_step and _violates(dg, a)]
    after = [a for a in ordered if a.step > monitor_step and _violates(dg, a)]
    near = {"before": before[-1] if before else None, "after": after[0] if after else None}
    order = ("before", "after") if rests_on == "step" else ("after", "before")
    for side in order:
        a = near[side]
        if a is None:
            continue
        gap = _steps(abs(a.step - monitor_step))
        if side == order[0] and side == "after":
            why = (
                f"{gap} after the monitor's: the monitor's formula fails at its step on what "
                "follows it, and this is the first step from there where the components' "
                "values violate a system-level guarantee"
            )
        elif side == order[0]:
            why = (
                f"{gap} before the monitor's: at the monitor's step the components' values "
                "meet the system-level guarantees; the last violation before it is the cause "
                "that showed before its effect"
            )
        else:
            why = (
                f"{gap} {side} the monitor's, the nearest step where the components' values "
                "violate a system-level guarantee (none on the side the monitor's formula "
                "rests on)"
            )
        return a, why
    at = ordered[index] if index is not None else None
    return at, "the monitor's step (no step violates a system-level guarantee)"


def _steps(n: int) -> str:
    return f"{n} step{'s' if n != 1 else ''}"


__all__ = [
    "Assignment",
    "Check",
    "Diagnosis",
    "assignment_from_values",
    "assignments_from_log",
    "diagnose",
    "diagnosis_json",
    "failure_for_monitor",
    "first_failure",
    "format_text",
]
