"""The package's shape, as docs/architecture.md states it: no import cycles, no import up the
layers, no case names outside the cases and their groundings, short functions in sim/."""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

from avtest.scenarios import case, case_names
from avtest.sim.groundings import SIMULATORS, grounded_cases, grounding_class

PACKAGE = Path(__file__).resolve().parents[1] / "avtest"
# from the top down: a module may import only from its own layer or those below it
LAYERS = [
    ("__main__", "cli"),
    ("commands",),
    ("bench",),
    ("campaign",),
    ("sim",),
    ("diagnostics",),
    ("scenarios",),
    ("synthesis", "contracts"),
    ("logs", "logic"),
    ("errors", "atomic", "diskcache", "progress", "jsonfile", "tomlfile", "__init__"),
]


def _module(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path, modules: set[str]) -> set[str]:
    """Every avtest module a file imports (at module level or inside functions)."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        for name in names:
            if name in modules:
                out.add(name)
    return out


def _graph() -> nx.DiGraph:
    files = {_module(p): p for p in PACKAGE.rglob("*.py")}
    graph = nx.DiGraph()
    for name, path in files.items():
        graph.add_node(name)
        for target in _imports(path, set(files)):
            if target != name and not name.startswith(target + "."):  # a package's own face
                graph.add_edge(name, target)
    return graph


def _layer(module: str) -> int:
    top = module.split(".")[1] if module.count(".") else "__init__"
    for i, names in enumerate(LAYERS):
        if top in names:
            return i
    raise AssertionError(f"{module} is in no layer")


def test_no_module_imports_a_module_that_imports_it():
    graph = _graph()
    cycles = [c for c in nx.simple_cycles(graph) if len(c) > 1]
    assert cycles == []


def test_no_import_goes_up_the_layers():
    graph = _graph()
    up = [(a, b) for a, b in graph.edges if _layer(b) < _layer(a)]
    assert up == []


def _is_case_name(node: ast.AST, names: set[str]) -> bool:
    if isinstance(node, ast.Constant):
        return node.value in names
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return any(_is_case_name(e, names) for e in node.elts)
    return False


def test_nothing_outside_a_case_branches_on_its_name():
    """In sim/, campaign/ and commands/ no comparison tests a case's name (``case == ...``,
    ``d["case"] in (...)``): what differs between cases is the case's or its grounding's."""
    names = set(case_names())
    found = []
    for folder in ("sim", "campaign", "commands"):
        for path in (PACKAGE / folder).rglob("*.py"):
            source = path.read_text()
            for node in ast.walk(ast.parse(source)):
                if not isinstance(node, ast.Compare):
                    continue
                sides = [node.left, *node.comparators]
                if any(_is_case_name(s, names) for s in sides):
                    text = ast.get_source_segment(source, node) or ""
                    if "case" in text:
                        found.append(f"{path.relative_to(PACKAGE)}:{node.lineno} {text}")
    assert found == []


def test_functions_in_sim_are_short():
    longest = []
    for path in (PACKAGE / "sim").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                longest.append((lines, f"{path.relative_to(PACKAGE)}:{node.name}"))
    assert max(longest)[0] <= 65, sorted(longest)[-5:]


def test_every_case_is_grounded_where_it_says_and_nowhere_else():
    for simulator in SIMULATORS:
        for name in grounded_cases(simulator):
            assert simulator in case(name).simulators, (name, simulator)
    for name in case_names():
        for simulator in case(name).simulators:
            cls = grounding_class(name, simulator)
            assert cls.case == name and cls.simulator == simulator
