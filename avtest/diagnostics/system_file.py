"""System files: components as IO contracts (Def. 5.1) in a composition order (Def. 5.4).

A system file is TOML::

    [system]
    name = "example-5.5"
    order = ["C1", "C2", "C3"]        # CompOrd of Def. 5.4
    keep = []                          # optional: variables Pacti must keep as outputs

    [components.C1]
    inputs = ["i"]
    outputs = ["a"]
    assumptions = ["i <= 2", "i >= 0"]
    guarantees = ["a <= 2"]
    topic = "C1"                       # optional: log topic /avtest/component/<topic>

Every error names the file and line (:class:`CampaignError`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from avtest.diagnostics.terms import Term, parse_terms
from avtest.errors import CampaignError, SpecError
from avtest.tomlfile import TomlLines, tomllib

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_TOPIC = re.compile(r"[A-Za-z0-9_.-]+")
_COMPONENT_KEYS = {"inputs", "outputs", "assumptions", "guarantees", "topic", "description"}
_SYSTEM_KEYS = {"name", "order", "keep", "description"}


@dataclass(frozen=True)
class Statement:
    """One component-level term: an assumption or a guarantee of a component."""

    component: str
    kind: str  # "assumption" | "guarantee"
    index: int
    term: Term
    text: str  # as written in the file (an equality gives two statements with one text)

    @property
    def id(self) -> str:
        """The vertex id of this statement in the diagnostics graph."""
        return f"{self.component}.{self.kind[0]}{self.index}"

    def __str__(self) -> str:
        return str(self.term)


@dataclass
class Component:
    """A component's IO contract (Def. 5.1): inputs, outputs, assumptions, guarantees."""

    name: str
    inputs: list[str]
    outputs: list[str]
    assumptions: list[Statement]
    guarantees: list[Statement]
    topic: str
    line: int | None = None

    @property
    def statements(self) -> list[Statement]:
        """Assumptions, then guarantees."""
        return self.assumptions + self.guarantees


@dataclass
class SystemSpec:
    """A loaded system file: its components in composition order (Def. 5.4)."""

    name: str
    path: str
    components: list[Component]
    keep: list[str] = field(default_factory=list)
    description: str = ""

    def component(self, name: str) -> Component:
        """The component called *name*."""
        for c in self.components:
            if c.name == name:
                return c
        raise KeyError(name)

    @property
    def statements(self) -> list[Statement]:
        """All K component-level terms (Proposition 5.1), in composition order."""
        return [s for c in self.components for s in c.statements]


def _err(path: str, line: int | None, message: str) -> CampaignError:
    return CampaignError(message, path, line)


def _strings(value, what: str, path: str, line: int | None) -> list[str]:
    if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
        raise _err(path, line, f"{what} must be a list of strings")
    return list(value)


def load_system(path: str | Path) -> SystemSpec:
    """Load and check a system file; a :class:`CampaignError` names the file and line."""
    p = Path(path)
    spath = str(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CampaignError("no such file", spath) from None
    except IsADirectoryError:
        raise CampaignError("is a directory, not a system file", spath) from None
    except (OSError, UnicodeDecodeError) as e:
        raise CampaignError(f"cannot read ({e})", spath) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"line (\d+)", str(e))
        raise CampaignError(
            f"not valid TOML ({e})", spath, int(m.group(1)) if m else None
        ) from None
    return parse_system(data, text, spath)


def parse_system(data: dict, text: str, path: str) -> SystemSpec:
    """Check a parsed system file (see the module docstring)."""
    lines = TomlLines(text)
    sys_line = lines.header("system")
    for key in data:
        if key not in ("system", "components"):
            raise _err(path, lines.find(key, 1), f"unknown table or key {key!r}")
    system = data.get("system")
    if not isinstance(system, dict):
        raise _err(path, None, "no [system] table (with name and order)")
    for key in system:
        if key not in _SYSTEM_KEYS:
            raise _err(path, lines.find(key, sys_line), f"[system]: unknown key {key!r}")
    comps = data.get("components")
    if not isinstance(comps, dict) or not comps:
        raise _err(path, None, "no [components.NAME] tables")
    order_line = lines.find("order", sys_line)
    order = _strings(system.get("order"), "[system] order", path, order_line)
    for name in order:
        if name not in comps:
            raise _err(path, order_line, f"order names {name!r}, which is not a component")
    if len(set(order)) != len(order):
        raise _err(path, order_line, "order lists a component more than once")
    missing = [n for n in comps if n not in order]
    if missing:
        raise _err(path, order_line, f"order leaves out component(s) {', '.join(missing)}")
    keep_line = lines.find("keep", sys_line)
    keep = _strings(system.get("keep", []), "[system] keep", path, keep_line)

    components: list[Component] = []
    producer: dict[str, str] = {}
    for name in order:
        body = comps[name]
        head = lines.header(f"components.{name}")
        if not _NAME.fullmatch(name):
            raise _err(path, head, f"component name {name!r}: use letters, digits and '_'")
        if not isinstance(body, dict):
            raise _err(path, head, f"components.{name} must be a table")
        for key in body:
            if key not in _COMPONENT_KEYS:
                raise _err(path, lines.find(key, head), f"{name}: unknown key {key!r}")
        ins = _strings(body.get("inputs", []), f"{name}: inputs", path, lines.find("inputs", head))
        outs = _strings(
            body.get("outputs", []), f"{name}: outputs", path, lines.find("outputs", head)
        )
        for v in ins + outs:
            if not _NAME.fullmatch(v):
                raise _err(path, lines.find(f'"{v}"', head), f"{name}: bad variable name {v!r}")
        both = set(ins) & set(outs)
        if both or len(set(ins)) != len(ins) or len(set(outs)) != len(outs):
            raise _err(
                path,
                lines.find("outputs", head),
                f"{name}: inputs and outputs must be distinct and disjoint",
            )
        for v in outs:
            if v in producer:
                raise _err(
                    path,
                    lines.find("outputs", head),
                    f"{name}: output {v!r} is already an output of {producer[v]}",
                )
            producer[v] = name
        topic = body.get("topic", name)
        if not isinstance(topic, str) or not _TOPIC.fullmatch(topic):
            raise _err(path, lines.find("topic", head), f"{name}: bad topic {topic!r}")
        stmts: dict[str, list[Statement]] = {"assumption": [], "guarantee": []}
        for kind, key, allowed in (
            ("assumption", "assumptions", set(ins)),
            ("guarantee", "guarantees", set(ins) | set(outs)),
        ):
            texts = _strings(body.get(key, []), f"{name}: {key}", path, lines.find(key, head))
            for s in texts:
                at = lines.find(s, head)
                try:
                    terms = parse_terms(s)
                except SpecError as e:
                    raise _err(path, at, f"{name}: {key}: {e}") from None
                for t in terms:
                    unknown = sorted(t.vars - allowed)
                    if unknown:
                        where = "an input" if kind == "assumption" else "an input or output"
                        raise _err(
                            path,
                            at,
                            f"{name}: {key} {s!r}: unknown variable {', '.join(unknown)} "
                            f"(not {where} of {name})",
                        )
                    stmts[kind].append(Statement(name, kind, len(stmts[kind]), t, s))
        components.append(
            Component(name, ins, outs, stmts["assumption"], stmts["guarantee"], topic, head)
        )
    topics = [c.topic for c in components]
    if len(set(topics)) != len(topics):
        raise _err(path, None, "two components share a log topic")
    for v in keep:
        if v not in producer:
            raise _err(path, keep_line, f"keep: {v!r} is not an output of any component")
    name = system.get("name", Path(path).stem)
    if not isinstance(name, str):
        raise _err(path, lines.find("name", sys_line), "[system] name must be a string")
    _check_order(components, keep, path, lines)
    return SystemSpec(name, path, components, keep, str(system.get("description", "")))


def _check_order(components: list[Component], keep: list[str], path: str, lines: TomlLines) -> None:
    """Def. 5.4: a variable hidden by the composition up to C_m must not be needed later."""
    ins: set[str] = set(components[0].inputs)
    outs: set[str] = set(components[0].outputs)
    for m in range(1, len(components)):
        q = components[m]
        kept = set(keep_at(components, keep, m))
        internal = ((outs & set(q.inputs)) | (ins & set(q.outputs))) - kept
        for later in components[m + 1 :]:
            for v in sorted(internal & (set(later.inputs) | set(later.outputs))):
                raise _err(
                    path,
                    lines.find("inputs", later.line),
                    f"{later.name}: needs {v!r}, but composing {q.name} (step {m + 1} of the "
                    f"order) makes {v!r} internal and Pacti eliminates it; put {later.name} "
                    f"before {q.name} in the order, or add {v!r} to [system] keep",
                )
        full = (outs & set(q.inputs)) | (ins & set(q.outputs))
        ins = (ins | set(q.inputs)) - full
        outs = ((outs | set(q.outputs)) - full) | (full & kept)


def keep_at(components: list[Component], keep: list[str], m: int) -> list[str]:
    """Variables of *keep* that stay outputs when ``components[m]`` is composed (0-based m).

    A kept variable is kept only while a later component still needs it, so that it does not
    end up among the system-level outputs.
    """
    later: set[str] = set()
    for c in components[m + 1 :]:
        later |= set(c.inputs) | set(c.outputs)
    return [v for v in keep if v in later]
