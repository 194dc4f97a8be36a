"""Discrete problem files (DESIGN.md, ``avtest synth problem.toml``) and the synthesis pipeline.

:func:`load_problem` validates a TOML problem file (every error names the file and line);
:func:`synthesize` runs Algorithm 4.1 on it: product graphs, the MILP of the chosen mode, the
independent certificate (a failed certificate is an error), the test strategy, and returns the
JSON object that ``avtest synth --json`` prints.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, field
from pathlib import Path

from avtest.errors import AvtestError, CampaignError, SpecError, SynthesisError
from avtest.logic.ltl import Compare, atoms, parse
from avtest.synthesis.agent import TesterAgent, solve_agent, tester_on_grid
from avtest.synthesis.certified import solve_certified
from avtest.synthesis.definitions import with_definitions
from avtest.synthesis.flow import MODES
from avtest.synthesis.product import ProductGraphs, build_product_graphs
from avtest.synthesis.strategy import REALIZATIONS, Strategy, strategy_from_result
from avtest.synthesis.transition_system import (
    TransitionSystem,
    from_grid,
    from_transitions,
    grid_values,
    parse_cell,
    with_fuel,
    with_values,
)
from avtest.tomlfile import TomlLines, tomllib

ALL_MODES = (*MODES, "agent")
MAX_CELLS = 10_000  # grid cells of a problem file (the product graphs grow with them)
KEYS = {
    "problem": {"name", "mode", "bidirectional", "static", "realization"},
    "system": {
        "grid",
        "labels",
        "cells",
        "definitions",
        "objective",
        "moves",
        "harness",
        "exclude",
        "fuel",
        "states",
        "transitions",
        "initial",
        "goals",
    },
    "test": {"objective"},
    "tester": {"cells", "park", "start", "moves", "block", "block_budget"},
}
FUEL_KEYS = {"capacity", "refuel", "start"}


@dataclass
class Problem:
    """A validated problem file."""

    path: str
    name: str
    mode: str
    ts: TransitionSystem
    phi_sys: str
    phi_test: str
    bidirectional: bool = False
    static: frozenset[tuple[str, str]] = frozenset()
    realization: str = "instantaneous"
    tester: dict = field(default_factory=dict)
    agent: TesterAgent | None = None


def _line_of(text: str, section: str, key: str | None = None) -> int | None:
    """1-based line of ``key =`` inside ``[section]`` (or of the section header)."""
    lines = TomlLines(text)
    return lines.of(section, key) if key is not None else lines.of(section)


def load_problem(path: str | Path) -> Problem:
    """Read and validate a problem file; CampaignError (file, line, what is wrong) otherwise."""
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise CampaignError("no such problem file", p) from None
    except IsADirectoryError:
        raise CampaignError("is a directory, not a problem file", p) from None
    except UnicodeDecodeError:
        raise CampaignError("not a text file", p) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"line (\d+)", str(e))
        msg = re.sub(r"\s*\(at line \d+, column \d+\)", "", str(e))
        raise CampaignError(f"not valid TOML: {msg}", p, int(m.group(1)) if m else None) from None

    def fail(msg: str, section: str, key: str | None = None, offset: int = 0):
        line = _line_of(text, section, key)
        raise CampaignError(msg, p, None if line is None else line + offset)

    for section, value in data.items():
        if section not in KEYS:
            fail(f"unknown section [{section}] (expected {', '.join(KEYS)})", section)
        if not isinstance(value, dict):
            fail(f"{section} must be a table [{section}]", section)
        for key in value:
            if key not in KEYS[section]:
                fail(
                    f"unknown key {key!r} in [{section}] (expected {', '.join(sorted(KEYS[section]))})",
                    section,
                    key,
                )
    for section in ("problem", "system", "test"):
        if section not in data:
            raise CampaignError(f"missing section [{section}]", p, None)
    prob, system, test = data["problem"], data["system"], data["test"]

    def need(section: str, key: str, table: dict, kind=str):
        if key not in table:
            fail(f"[{section}] needs {key!r}", section)
        v = table[key]
        if not isinstance(v, kind):
            fail(f"[{section}] {key} must be {kind.__name__}, not {type(v).__name__}", section, key)
        return v

    name = prob.get("name", p.stem)
    if not isinstance(name, str):
        fail("[problem] name must be text", "problem", "name")
    mode = prob.get("mode", "reactive")
    if mode not in ALL_MODES:
        fail(f"[problem] mode {mode!r} is not one of {', '.join(ALL_MODES)}", "problem", "mode")
    bidirectional = prob.get("bidirectional", False)
    if not isinstance(bidirectional, bool):
        fail("[problem] bidirectional must be true or false", "problem", "bidirectional")
    realization = prob.get("realization", "instantaneous")
    if realization not in REALIZATIONS:
        fail(
            f"[problem] realization {realization!r} is not one of {', '.join(REALIZATIONS)}",
            "problem",
            "realization",
        )
    explicit = "grid" not in system and ("states" in system or "transitions" in system)
    if explicit:
        for key in ("cells", "moves", "fuel"):
            if key in system:
                fail(f"[system] {key} needs a grid (not states and transitions)", "system", key)
    else:
        for key in ("states", "transitions", "initial", "goals"):
            if key in system:
                fail(
                    f"[system] {key} describes a transition system without a grid; "
                    "remove it or the grid",
                    "system",
                    key,
                )
    grid = "" if explicit else need("system", "grid", system)
    n_cells = sum(len(row.strip()) for row in grid.splitlines())
    if n_cells > MAX_CELLS:
        fail(
            f"[system] grid has {n_cells} cells; at most {MAX_CELLS} (100 × 100) are supported",
            "system",
            "grid",
        )
    labels = system.get("labels", {})
    cells = system.get("cells", {})
    for key, table in (("labels", labels), ("cells", cells)):
        if not isinstance(table, dict) or not all(
            isinstance(v, list) and all(isinstance(x, str) for x in v) for v in table.values()
        ):
            fail(f"[system] {key} maps names to lists of propositions", "system", key)
    moves = str(system.get("moves", "4"))
    phi_sys = need("system", "objective", system)
    phi_test = need("test", "objective", test)
    for section, key, formula in (
        ("system", "objective", phi_sys),
        ("test", "objective", phi_test),
    ):
        try:
            parse(formula)
        except SpecError as e:
            fail(f"[{section}] objective: {e.one_line()}", section, key)
    if explicit:
        ts = _explicit_system(system, labels, fail)
    else:
        ts = _grid_system(text, system, grid, labels, cells, moves, fail)

    def transitions(section: str, key: str, value) -> set[tuple[str, str]]:
        """Moves ["r,c", "r,c"], or a cell "r,c" for every move into it."""
        if not isinstance(value, list) or not all(isinstance(x, str) or _pairs([x]) for x in value):
            fail(
                f'[{section}] {key} is a list of ["r,c", "r,c"] moves or "r,c" cells (every '
                "move into the cell)",
                section,
                key,
            )
        out = set()
        for x in value:
            if isinstance(x, str):
                if not explicit:
                    try:
                        parse_cell(x)
                    except SpecError as e:
                        fail(e.one_line(), section, key)
                into = {(a, b) for a, b in ts.transitions if b == x and a != b}
                if x not in ts.states:
                    where = "not a state" if explicit else "a wall or outside the grid"
                    fail(f"[{section}] {key}: {x!r} is {where}", section, key)
                out |= into
                continue
            a, b = x
            if not explicit:
                try:
                    parse_cell(a), parse_cell(b)
                except SpecError as e:
                    fail(e.one_line(), section, key)
            if (a, b) not in ts.transitions or a == b:
                what = "system" if explicit else "grid"
                fail(f"[{section}] {key}: [{a!r}, {b!r}] is not a move of the {what}", section, key)
            out.add((a, b))
        return out

    harness = set(ts.harness)
    if "harness" in system:
        harness = transitions("system", "harness", system["harness"])
    if "exclude" in system:
        harness -= transitions("system", "exclude", system["exclude"])
    ts = ts.with_harness(harness)
    fuel = system.get("fuel")
    if fuel is not None:
        if "static" in prob:
            fail("[problem] static is not supported with fuel", "problem", "static")
        ts = _fuel_system(ts, fuel, grid, fail)
    compared = {a for f in (phi_sys, phi_test) for a in atoms(parse(f)) if isinstance(a, Compare)}
    definitions = system.get("definitions", {})
    if not isinstance(definitions, dict) or not all(
        isinstance(v, str) for v in definitions.values()
    ):
        fail(
            '[system] definitions is a table of propositions, e.g. { low = "f <= d - 2" }',
            "system",
            "definitions",
        )
    if explicit and compared:
        fail(
            "[system] comparisons need a grid's state variables (r, c, d, f); a system of "
            "states and transitions has propositions only",
            "system",
            "states",
        )
    if (compared or definitions) and not ts.values and not explicit:
        ts = with_values(ts, grid_values(ts))
    if definitions:
        try:
            ts = with_definitions(ts, definitions)
        except SpecError as e:
            fail(f"[system] {e.one_line()}", "system", "definitions")
    static: set[tuple[str, str]] = set()
    if "static" in prob:
        static = transitions("problem", "static", prob["static"])
        if mode != "mixed":
            fail('[problem] static lists T.E_static and needs mode = "mixed"', "problem", "static")
    tester = data.get("tester", {})
    if mode == "agent" and not tester:
        raise CampaignError(
            'mode = "agent" needs a [tester] section', p, _line_of(text, "problem", "mode")
        )
    agent = None
    if tester:
        agent = _tester(ts, tester, fail)
    return Problem(
        path=str(p),
        name=name,
        mode=mode,
        ts=ts,
        phi_sys=phi_sys,
        phi_test=phi_test,
        bidirectional=bidirectional,
        static=frozenset(static),
        realization=realization,
        tester=tester,
        agent=agent,
    )


def _pairs(value) -> bool:
    """Whether ``value`` is a list of [from, to] pairs of names (moves, transitions)."""
    return isinstance(value, list) and all(
        isinstance(m, list) and len(m) == 2 and all(isinstance(x, str) for x in m) for m in value
    )


def _grid_system(text: str, system: dict, grid: str, labels, cells, moves: str, fail):
    """T from ``[system] grid`` (its letters' labels, cells' labels, 4 or 8 moves)."""
    try:
        return from_grid(grid, labels, cells, moves)
    except SpecError as e:
        offset = 0
        m = re.search(r"row (\d+)", str(e))
        line = _line_of(text, "system", "grid")
        if m and line is not None:
            head = text.splitlines()[line - 1].rstrip()
            offset = int(m.group(1)) + (1 if head.endswith(('"""', "'''")) else 0)
        key = "cells" if str(e).startswith("grid labels: cell") else "grid"
        fail(e.one_line(), "system", key if key in system else "grid", offset)


def _explicit_system(system: dict, labels: dict, fail) -> TransitionSystem:
    """T from ``[system] states``, ``transitions`` (directed ``[from, to]`` pairs), ``initial``,
    ``goals`` and ``labels`` (state → propositions): a transition system of Def. 2.3 that is no
    grid (Exp. 4.7's motion primitives)."""
    states = system.get("states")
    if not isinstance(states, list) or not states or not all(isinstance(x, str) for x in states):
        fail("[system] states is a non-empty list of state names", "system", "states")
    moves = system.get("transitions", [])
    if not _pairs(moves):
        fail("[system] transitions is a list of [from, to] state pairs", "system", "transitions")
    known = set(states)
    for a, b in moves:
        for x in (a, b):
            if x not in known:
                fail(
                    f"[system] transitions: {x!r} is not one of the states", "system", "transitions"
                )
    initial = system.get("initial", states[0])
    if initial not in known:
        fail(f"[system] initial {initial!r} is not one of the states", "system", "initial")
    goals = system.get("goals", [])
    if not isinstance(goals, list) or any(g not in known for g in goals):
        fail("[system] goals is a list of states", "system", "goals")
    for state in labels:
        if state not in known:
            fail(f"[system] labels: {state!r} is not one of the states", "system", "labels")
    try:
        return from_transitions(states, [tuple(m) for m in moves], initial, labels, goals)
    except SpecError as e:
        fail(f"[system] {e.one_line()}", "system", "states")


def _cell_list(value, section: str, key: str, fail) -> list[str]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
        fail(f'[{section}] {key} is a list of "r,c" cells', section, key)
    for x in value:
        try:
            parse_cell(x)
        except SpecError as e:
            fail(f"[{section}] {key}: {e.one_line()}", section, key)
    return list(value)


def _fuel_system(ts: TransitionSystem, fuel, grid: str, fail) -> TransitionSystem:
    """[system] fuel = { capacity = N, refuel = "r" or ["r,c", …], start = N } (Exp. 4.10).

    The harness of the grid (moves between cells) carries over to every fuel level."""
    if not isinstance(fuel, dict):
        fail("[system] fuel is a table { capacity = …, refuel = … }", "system", "fuel")
    for key in fuel:
        if key not in FUEL_KEYS:
            fail(
                f"[system] fuel: unknown key {key!r} (expected {', '.join(sorted(FUEL_KEYS))})",
                "system",
                "fuel",
            )
    capacity = fuel.get("capacity")
    if not isinstance(capacity, int) or isinstance(capacity, bool):
        fail("[system] fuel needs an integer capacity", "system", "fuel")
    start = fuel.get("start", capacity)
    if not isinstance(start, int) or isinstance(start, bool):
        fail("[system] fuel start must be an integer", "system", "fuel")
    refuel = fuel.get("refuel", [])
    if isinstance(refuel, str) and len(refuel) == 1 and refuel.islower():
        rows = [r.strip() for r in grid.strip("\n").splitlines() if r.strip()]
        cells = [
            f"{r},{c}" for r, row in enumerate(rows) for c, ch in enumerate(row) if ch == refuel
        ]
        if not cells:
            fail(f"[system] fuel: no grid cell has the letter {refuel!r}", "system", "fuel")
    else:
        cells = _cell_list(refuel, "system", "fuel", fail)
    try:
        return with_fuel(ts, capacity, cells, start)
    except SpecError as e:
        fail(f"[system] {e.one_line()}", "system", "fuel")
    raise AssertionError  # unreachable: fail raises


def _tester(ts: TransitionSystem, tester: dict, fail) -> TesterAgent:
    """The [tester] section: cells, park cells, start, moves, block, block_budget (Sec. 4.7)."""
    if "cells" not in tester:
        fail("[tester] needs cells (the places it shares with the system)", "tester")
    if "park" not in tester:
        fail("[tester] needs park (places outside the system's cells)", "tester")
    cells = _cell_list(tester["cells"], "tester", "cells", fail)
    park = _cell_list(tester["park"], "tester", "park", fail)
    start = _cell_list(tester["start"], "tester", "start", fail) if "start" in tester else None
    block = _cell_list(tester["block"], "tester", "block", fail) if "block" in tester else None
    budget = tester.get("block_budget", 1)
    if not isinstance(budget, int) or isinstance(budget, bool) or budget < 1:
        fail("[tester] block_budget must be a positive integer", "tester", "block_budget")
    moves = tester.get("moves", "4")
    if isinstance(moves, list):
        if not _pairs(moves):
            fail(
                '[tester] moves must be "4", "8" or a list of [from, to] cell pairs',
                "tester",
                "moves",
            )
        moves = [tuple(m) for m in moves]
    else:
        moves = str(moves)
    try:
        return tester_on_grid(ts, cells, park, start, moves, block, budget)
    except SpecError as e:
        msg = e.one_line()
        key = next((k for k in ("cells", "park", "start", "moves") if f"{k} " in msg), None)
        if "park cell" in msg:
            key = "park"
        fail(f"[tester] {msg.removeprefix('tester: ')}", "tester", key)
    raise AssertionError  # unreachable: fail raises


def _names(pg: ProductGraphs) -> list[str]:
    return [f"q{i}" for i in range(pg.b_pi.n_states)]


def result_json(pg: ProductGraphs, res, cert, strategy: Strategy, times: dict, name: str) -> dict:
    """The JSON object of ``avtest synth --json`` (DESIGN.md)."""
    names = _names(pg)
    G = pg.G
    cuts = []
    for k in res.cuts:
        u, v = G.edges[k]
        cuts.append(
            {
                "from": G.nodes[u][0],
                "to": G.nodes[v][0],
                "history": names[G.nodes[u][1]],
            }
        )
    walls = {frozenset(m) for m in res.walls}  # a wall between two cells, either way
    sizes = pg.sizes()
    return {
        "problem": name,
        "mode": res.mode,
        "status": res.status,
        "solver": res.solver,
        "solver_status": res.solver_status,
        "gap": res.gap,
        "bound": res.bound,
        "flow_levels": [
            {"flow": r["flow"], "status": r["status"], "seconds": round(r["seconds"], 4)}
            for r in res.extra.get("levels", [])
        ],
        "flow": res.flow,
        "n_cuts": res.n_cuts,
        "cuts": cuts,
        "static_obstacles": [list(t) for t in res.static_obstacles],
        "walls": [list(m) for m in res.walls],
        "n_static_obstacles": len(walls),
        "reactive_map": {names[q]: [list(t) for t in ts] for q, ts in res.reactive_map.items()},
        "histories": {
            names[q]: {
                "B_sys": pg.b_sys.names[c[0]],
                "B_test": pg.b_test.names[c[1]],
            }
            for q, c in enumerate(pg.components)
        },
        "realization": strategy.realization,
        "bidirectional": res.bidirectional,
        "certificate": cert.to_json(),
        "sizes": sizes,
        "model": res.model,
        "times": times,
    }


def synthesize(
    problem: Problem,
    mode: str | None = None,
    solver: str = "auto",
    time_limit: float | None = None,
    plot: str | Path | None = None,
    method: str = "auto",
) -> dict:
    """Algorithm 4.1 on a problem: graphs, MILP, certificate, strategy; returns the result JSON.

    A failed certificate raises SynthesisError: no uncertified answer is ever printed. Cuts
    that would leave the system a dead end are excluded by (c15) and the MILP solved again
    (Remark 4.3), up to MAX_EXCLUDED times. ``method``: how the MILP is solved (flow level by
    level or at once, :func:`avtest.synthesis.flow.solve_flow`); not used in agent mode.
    """
    mode = mode or problem.mode
    static = problem.static if mode == "mixed" else frozenset()
    t0 = time.perf_counter()
    pg = build_product_graphs(problem.ts, problem.phi_sys, problem.phi_test)
    t_graph = time.perf_counter() - t0
    if mode == "agent":
        return synthesize_agent(problem, pg, t_graph, solver, time_limit, plot)
    from avtest.progress import progress_bar

    with progress_bar("MILP: re-solves keeping trapped states a way", None, lines=True) as advance:
        answer = solve_certified(
            pg,
            mode,
            static,
            bidirectional=problem.bidirectional,
            solver=solver,
            time_limit=time_limit,
            progress=lambda n: advance(),
            method=method,
        )
    res, cert, excluded = answer.result, answer.certificate, answer.excluded
    opt_seconds, t_cert = answer.solve_seconds, answer.certificate_seconds
    res.seconds = opt_seconds
    t1 = time.perf_counter()
    strategy = strategy_from_result(pg, res, problem.realization)
    t_ctrl = time.perf_counter() - t1
    if not cert.holds:
        raise SynthesisError(
            "the certificate of the solver's answer failed: " + "; ".join(cert.problems[:3])
        )
    times = {
        "graph": t_graph,
        "opt": res.seconds,
        "model_build": res.extra.get("build_seconds", 0.0),
        "controller": t_ctrl,
        "certificate": t_cert,
    }
    out = result_json(pg, res, cert, strategy, times, problem.name)
    out["n_excluded"] = len(excluded)
    out["dead_end_rounds"] = answer.rounds
    if plot is not None:
        from avtest.synthesis.plot import plot_result

        plot_result(pg, res, plot, title=problem.name)
        out["plot"] = str(plot)
    return out


def synthesize_agent(
    problem: Problem,
    pg: ProductGraphs,
    t_graph: float,
    solver: str = "auto",
    time_limit: float | None = None,
    plot: str | Path | None = None,
    progress=None,
) -> dict:
    """Algorithm 4.2 on a problem with a [tester]: MILP-AGENT, GR(1), counterexamples (c15)."""
    if problem.agent is None:
        raise SynthesisError("mode agent needs a [tester] section in the problem file")
    from avtest.progress import late_lines

    say = late_lines()
    result = solve_agent(
        pg,
        problem.agent,
        solver=solver,
        time_limit=time_limit,
        bidirectional=problem.bidirectional,
        progress=progress or (lambda r: say(r.line())),
    )
    res = result.flow
    strategy = strategy_from_result(pg, res, problem.realization)
    times = {
        "graph": t_graph,
        "opt": result.times["opt"],
        "model_build": res.extra.get("build_seconds", 0.0),
        "controller": result.times["controller"],
        "certificate": result.times["certificate"],
    }
    out = result_json(pg, res, result.certificate, strategy, times, problem.name)
    out["mode"] = "agent"
    names = _names(pg)
    game = result.game
    out["n_excluded"] = result.n_excluded
    out["tester"] = {
        "places": list(problem.agent.places),
        "park": list(problem.agent.park),
        "start": list(problem.agent.start),
        "blocking_places": sorted(game.block),
        "block_budget": problem.agent.block_budget,
        "static_area": len(problem.ts.harness & frozenset(res.static_transitions)),
    }
    out["agent_reactive_map"] = {
        names[q]: sorted([list(t) for t in ts]) for q, ts in sorted(game.reactive.items())
    }
    table = result.controller_table()
    out["tester_strategy"] = {
        "start": result.strategy.initial({"node": pg.source})[0]["tester"],
        "game_states": game.game.n_states,
        "states": len(table),
        "table": table,
    }
    if plot is not None:
        from avtest.synthesis.agent_runner import run_agent_test
        from avtest.synthesis.plot import plot_result

        run = run_agent_test(result, "gr1", 0)
        plot_result(pg, res, plot, title=problem.name, run=run, agent=problem.agent)
        out["plot"] = str(plot)
    return out


def synthesize_file(
    path: str | Path,
    mode: str | None = None,
    solver: str = "auto",
    time_limit: float | None = None,
    plot: str | Path | None = None,
    method: str = "auto",
) -> dict:
    """``avtest synth``: load the problem file and :func:`synthesize` it."""
    problem = load_problem(path)
    try:
        return synthesize(problem, mode, solver, time_limit, plot, method)
    except CampaignError:
        raise
    except AvtestError as e:
        if isinstance(e, SpecError):
            raise CampaignError(e.one_line(), problem.path) from None
        raise


def format_text(out: dict) -> str:
    """A short human-readable summary of a synthesis result."""
    lines = [
        f"{out['problem']}: {out['mode']} test, {out['status']} ({out['solver']})",
        f"flow {out['flow']}, {out['n_cuts']} cuts on G, "
        f"{out['n_static_obstacles']} static obstacles"
        + (
            f" ({len(out['walls'])} one-way moves between cells blocked)"
            if len(out["walls"]) != out["n_static_obstacles"]
            else ""
        ),
        f"certificate: {'holds' if out['certificate']['holds'] else 'FAILED'} "
        f"(bypass flow {out['certificate']['bypass_flow']})"
        + (
            f", after {out['dead_end_rounds']} re-solve(s) that kept the states earlier answers "
            "trapped a way to the goal"
            if out.get("dead_end_rounds")
            else ""
        ),
    ]
    if out.get("flow_levels"):
        said = {
            "infeasible": "empty",
            "none": "unknown (time limit)",
            "empty before": "empty (proven in an earlier round)",
        }
        lines.append(
            "flow levels: "
            + ", ".join(
                f"{r['flow']} {said.get(r['status'], r['status'])} ({r['seconds']:.2f} s)"
                for r in out["flow_levels"]
            )
            + (
                f"; best bound {out['bound']:.4f}"
                if out["status"] != "optimal" and out.get("bound") is not None
                else ""
            )
        )
    for q, ts in out["reactive_map"].items():
        lines.append(f"  C({q}) = " + ", ".join(f"{a}->{b}" for a, b in ts))
    if out["mode"] == "agent":
        tester = out["tester_strategy"]
        lines.append(
            f"test agent: realizable after excluding {out['n_excluded']} cut sets (|C_ex|); "
            f"starts at {tester['start']}, {tester['states']} strategy states "
            f"({tester['game_states']} game states)"
        )
        for q, ts in out["agent_reactive_map"].items():
            lines.append(f"  R({q}) = " + ", ".join(f"{a}->{b}" for a, b in ts))
    s = out["sizes"]
    lines.append("sizes: " + ", ".join(f"{k} {v[0]}/{v[1]}" for k, v in s.items()))
    t = out["times"]
    extra = f", controller {t['controller']:.4f} s" if out["mode"] == "agent" else ""
    lines.append(f"times: graph {t['graph']:.4f} s, opt {t['opt']:.4f} s{extra}")
    return "\n".join(lines)
