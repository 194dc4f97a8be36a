"""``avtest bench thesis``: every experiment of Section 4.9 from its problem file, beside the
thesis's Tables A.1–A.6 (and the text's figures for the experiments the tables leave out).

Each experiment is solved once, as ``avtest synth --method levels`` would (Algorithm 4.1, or
Algorithm 4.2 in agent mode), with a time limit per MILP (levels: the flow levels above the
answer proven empty within a quarter of it each, the answer's level given what is left): sizes of B_pi, T and G, graph and solve seconds, the
answer's status, flow, cuts, static obstacles, |C_ex| and the model's variables and constraints.
Every answer printed is certified (:func:`avtest.synthesis.problem.synthesize` refuses an
uncertified one); a proof that no test exists (an unsatisfiable wall formula, static_walls.py)
is a row with flow 0 and the proof's reason; an experiment with neither in time, or with no
problem file yet, is a row that says so. Where our figures differ from the thesis's by a counting convention or by
what an obstacle is, the row's note says why (README, "Flow-based test synthesis").
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass

from avtest.bench.agent import problems_dir
from avtest.bench.table import format_table, progress_bar
from avtest.errors import AvtestError, Infeasible
from avtest.synthesis.problem import load_problem, synthesize
from avtest.synthesis.product import build_product_graphs

TIME_LIMIT = 120.0  # seconds per MILP, the bound per experiment on 2 cores


@dataclass(frozen=True)
class Experiment:
    """One experiment of Section 4.9 and the thesis's figures for it (None: not given)."""

    label: str
    stem: str  # problem file in campaigns/problems ("" : none yet)
    B_pi: tuple[int, int] | None = None  # Tables A.1 / A.4
    T: tuple[int, int] | None = None
    G: tuple[int, int] | None = None
    graph: float | None = None  # Tables A.2 / A.5, seconds (Gurobi, M2 Mac)
    opt: float | None = None
    flow: int | None = None
    cuts: int | None = None
    obstacles: int | None = None  # the text
    n_excluded: int | None = None  # Table A.5
    binary: int | None = None  # Tables A.3 / A.6
    continuous: int | None = None
    constraints: int | None = None
    note: str = ""  # why our figures differ, where they do
    flow_differs_because: str = ""  # a flow other than the thesis's, explained (else a defect)


# Exp. 4.6's figures (Tables A.1-A.3), beside both wall variants
_MARS: dict = dict(
    B_pi=(36, 354),
    T=(376, 1146),
    G=(4073, 17251),
    graph=77.6323,
    opt=0.1716,
    flow=2,
    cuts=1641,
    binary=13178,
    continuous=17251,
    constraints=1647774,
)

EXPERIMENTS: tuple[Experiment, ...] = (
    Experiment(
        "Exp. 4.1 (sequencing)",
        "exp-4-1-sequencing",
        flow=1,
        note="the thesis's Gurobi run stopped unproven at flow 1; HiGHS alone found no answer in "
        "540 s, the greedy warm start (greedy.py) gives one at once",
    ),
    Experiment(
        "Exp. 4.2 (Example 4.1)",
        "example-4-1-static",
        B_pi=(4, 9),
        T=(15, 53),
        G=(27, 96),
        graph=0.0273,
        opt=0.0152,
        flow=3,
        cuts=14,
        obstacles=4,
        binary=73,
        continuous=100,
        constraints=566,
        note="variables and constraints: our model keeps one binary per cut decision (a wall "
        "both ways) and adds valid inequalities",
    ),
    Experiment(
        "Exp. 4.3 (triggered reaction)",
        "exp-4-3-triggered-reaction",
        note="the thesis gives a figure, no numbers",
    ),
    Experiment(
        "Exp. 4.4 (multiple visits)",
        "exp-4-4-multiple-visits",
        flow=1,
        cuts=148,
        obstacles=10,
        note="the thesis's answer was unproven (stopped after 5 minutes without improvement); "
        "its 148 cuts are the optimum (proven by visit labels, README)",
    ),
    Experiment(
        "Exp. 4.5 (refueling)",
        "exp-4-5-refueling",
        B_pi=(6, 18),
        T=(265, 1047),
        G=(332, 1346),
        graph=0.6205,
        opt=0.0018,
        flow=2,
        cuts=199,
        binary=1014,
        continuous=1346,
        constraints=19989,
        note="T and G: we count the refuel station at every fuel level and the stay moves; "
        "cuts: walls (one decision per move, at every fuel level, both ways), found with the "
        "SAT search of static_walls.py and proven optimal with the exact liveness network",
    ),
    Experiment(
        "Exp. 4.6 (Mars exploration)",
        "exp-4-6-mars-exploration",
        **_MARS,
        note="T counts the refuel stations at every fuel level and the stay moves; G only the "
        "nodes the rover can reach",
        flow_differs_because="walls block a move both ways at every fuel level; the thesis's "
        "cuts block a move at some fuel levels only, without system-feasibility constraints "
        "(c6)-(c8), so its answer strands the rover; with one-way walls the thesis's flow 2 "
        "(next row)",
    ),
    Experiment(
        "Exp. 4.6, one-way walls",
        "exp-4-6-mars-one-way",
        **_MARS,
        note="as the row above, a wall blocking one direction of a move at every fuel level",
    ),
    Experiment(
        "Example 4.2",
        "example-4-2-reactive",
        B_pi=(8, 27),
        T=(6, 17),
        G=(20, 56),
        graph=0.0430,
        opt=0.0001,
        flow=2,
        cuts=4,
        binary=25,
        continuous=120,
        constraints=419,
    ),
    Experiment(
        "Exp. 4.7 (beaver rescue)",
        "exp-4-7-beaver-rescue",
        B_pi=(12, 54),
        T=(7, 19),
        G=(15, 39),
        graph=0.0532,
        opt=0.0012,
        flow=2,
        cuts=2,
        binary=8,
        continuous=159,
        constraints=451,
        note="T and G: the goal's stay moves are not counted",
    ),
    Experiment(
        "Exp. 4.8 (motion primitives)",
        "exp-4-8-motion-primitives",
        B_pi=(16, 81),
        T=(15, 42),
        G=(72, 207),
        graph=0.4597,
        opt=0.0005,
        flow=3,
        cuts=15,
        binary=106,
        continuous=774,
        constraints=2632,
        note="T and G: the goal's stay moves are not counted",
    ),
    Experiment(
        "Exp. 4.9 (grid world 1, agent)",
        "exp-4-9-agent-row",
        B_pi=(16, 81),
        T=(26, 80),
        G=(196, 604),
        graph=1.6226,
        opt=0.0010,
        flow=1,
        cuts=3,
        n_excluded=4,
        binary=355,
        continuous=1327,
        constraints=5130,
        note="|C_ex| depends on which of the tied optima the solver proposes first",
    ),
    Experiment(
        "Exp. 4.10 (patrolling, agent)",
        "exp-4-10-agent-patrol",
        B_pi=(6, 18),
        T=(386, 1153),
        G=(210, 831),
        graph=0.4573,
        opt=6.0535,
        flow=1,
        cuts=13,
        n_excluded=0,
        binary=621,
        continuous=6658,
        constraints=47885,
        note="T counts the refuel station at every fuel level and the stay moves; G only the "
        "nodes the system can reach; cuts are walls at every fuel level",
    ),
    Experiment(
        "Exp. 4.11 (grid world 2, agent)",
        "exp-4-11-agent-cross",
        B_pi=(8, 27),
        T=(21, 66),
        G=(80, 252),
        graph=0.2195,
        opt=0.0292,
        flow=2,
        cuts=8,
        n_excluded=8,
        binary=176,
        continuous=546,
        constraints=2438,
        note="|C_ex| depends on which of the tied optima the solver proposes first",
    ),
)


def bench_experiment(exp: Experiment, time_limit: float) -> dict:
    """Solve one experiment's problem file as ``avtest synth`` does; a row of the table."""
    row: dict = {"experiment": exp.label, "problem": exp.stem or None, "thesis": _thesis(exp)}
    row["note"] = exp.note
    if not exp.stem:
        return row | {"status": "no problem file", "answer": False}
    path = problems_dir() / f"{exp.stem}.toml"
    if not path.is_file():
        return row | {"status": f"missing {path.name}", "answer": False}
    problem = load_problem(path)
    start = time.perf_counter()
    try:
        out = synthesize(problem, time_limit=time_limit, method="levels")
    except AvtestError as e:
        seconds = time.perf_counter() - start
        proven = isinstance(e, Infeasible) and not getattr(e, "timed_out", False)
        row |= {"reason": e.one_line(), "seconds": seconds, "mode": problem.mode}
        if not proven:
            return row | {"status": "no answer", "answer": False}
        # a proof that no test exists is an answer too: flow 0, with the problem's sizes
        pg = build_product_graphs(problem.ts, problem.phi_sys, problem.phi_test)
        sizes = pg.sizes()
        row |= {"status": "no test (proven)", "answer": True, "proven_none": True, "flow": 0}
        row |= {"B_pi": sizes["B_pi"], "T": sizes["T"], "G": sizes["G"], "graph": pg.seconds}
        row["opt"] = seconds - pg.seconds
        row["flow_as_thesis"] = exp.flow is None or exp.flow == 0
        row["flow_differs_because"] = exp.flow_differs_because if not row["flow_as_thesis"] else ""
        return row
    seconds = time.perf_counter() - start
    sizes = out["sizes"]
    row |= {
        "status": out["status"],
        "answer": True,
        "certified": out["certificate"]["holds"],
        "mode": out["mode"],
        "B_pi": sizes["B_pi"],
        "T": sizes["T"],
        "G": sizes["G"],
        "graph": out["times"]["graph"],
        "opt": out["times"]["opt"],
        "seconds": seconds,
        "gap": out["gap"],
        "flow": out["flow"],
        "cuts": out["n_cuts"],
        "obstacles": out["n_static_obstacles"],
        "n_excluded": out.get("n_excluded") if out["mode"] == "agent" else None,
        "binary": out["model"].get("binary"),
        "continuous": out["model"].get("continuous"),
        "constraints": out["model"].get("constraints"),
    }
    row["flow_as_thesis"] = exp.flow is None or out["flow"] == exp.flow
    row["flow_differs_because"] = exp.flow_differs_because if not row["flow_as_thesis"] else ""
    return row


def _thesis(exp: Experiment) -> dict:
    keys = ("B_pi", "T", "G", "graph", "opt", "flow", "cuts", "obstacles", "n_excluded")
    keys += ("binary", "continuous", "constraints")
    out = {}
    for k in keys:
        v = getattr(exp, k)
        if v is not None:
            out[k] = list(v) if isinstance(v, tuple) else v
    return out


def run_thesis_bench(time_limit: float = TIME_LIMIT, as_json: bool = False) -> int:
    """Print the table beside Tables A.1–A.6; exit code 1 unless every experiment has a
    certified answer whose flow is the thesis's (or differs for a reason the row states)."""
    rows = []
    with progress_bar("bench thesis", len(EXPERIMENTS), lines=True) as advance:
        for exp in EXPERIMENTS:
            rows.append(bench_experiment(exp, time_limit))
            advance()
    problems = _problems(rows)
    ok = not problems
    if as_json:
        out = {"rows": rows, "time_limit": time_limit, "problems": problems, "ok": ok}
        print(json.dumps(out, indent=2))
        return 0 if ok else 1
    print(format_table(_HEADERS, [_table_row(r) for r in rows]))
    print(
        f"thesis figures in brackets (Tables A.1-A.6: Gurobi on an M2 Mac; Exp. 4.1, 4.3 and "
        f"4.4 from the text); time limit {time_limit:g} s per MILP; every answer certified; "
        "'feasible': the time limit hit before optimality was proven (gap in the status)"
    )
    for r in rows:
        why = r.get("flow_differs_because") or ""
        text = "; ".join(t for t in (r.get("reason", ""), why, r["note"]) if t)
        if text:
            print(f"  {r['experiment']}: {text}")
    for line in problems:
        print(f"NOT met: {line}")
    if ok:
        print("every experiment: a certified answer, flows as the thesis's or explained")
    return 0 if ok else 1


def _problems(rows: list[dict]) -> list[str]:
    out = []
    for r in rows:
        if not r["answer"]:
            out.append(f"{r['experiment']}: {r['status']}")
        elif not r["flow_as_thesis"] and not r["flow_differs_because"]:
            out.append(f"{r['experiment']}: flow {r['flow']}, thesis {r['thesis']['flow']}")
    return out


_HEADERS = [
    "experiment",
    "mode",
    "B_pi",
    "T",
    "G",
    "graph s",
    "opt s",
    "status",
    "flow",
    "cuts",
    "obst.",
    "|C_ex|",
    "bin/cont/cons",
]


def _pair(v) -> str:
    return f"{v[0]}/{v[1]}"


def _beside(r: dict, key: str, fmt=str) -> str:
    theirs = r["thesis"].get(key)
    ours = r.get(key)
    text = "-" if ours is None else fmt(ours)
    if theirs is not None:
        text += f" ({fmt(theirs)})"
    return text


def _seconds(v: float) -> str:
    return f"{v:.4f}" if v < 10 else f"{v:.1f}"


def _table_row(r: dict) -> list[str]:
    status = r["status"]
    if r.get("gap"):
        status += f" gap {r['gap']:.2f}"
    if not r["answer"] and "seconds" in r:
        status += f" ({r['seconds']:.0f} s)"
    t = r["thesis"]
    model = "-"
    if r.get("binary") is not None:
        model = f"{r['binary']}/{r['continuous']}/{r['constraints']}"
    if "binary" in t:
        model += f" ({t['binary']}/{t['continuous']}/{t['constraints']})"
    return [
        r["experiment"],
        r.get("mode") or "-",
        _beside(r, "B_pi", _pair),
        _beside(r, "T", _pair),
        _beside(r, "G", _pair),
        _beside(r, "graph", _seconds),
        _beside(r, "opt", _seconds),
        status,
        _beside(r, "flow"),
        _beside(r, "cuts"),
        _beside(r, "obstacles"),
        _beside(r, "n_excluded"),
        model,
    ]
