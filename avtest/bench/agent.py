"""``avtest bench agent``: the test-agent problems of Exp. 4.9–4.11 beside Tables A.4/A.5, and a
harder problem of our own.

For each problem file the median over repeats of the product-graph construction, the MILP-AGENT
solves (all of Algorithm 4.2's rounds), the controller synthesis (our GR(1) solver; the thesis
used TuLiP) and the whole of Algorithm 4.2, with its rounds, |C_ex|, flow and cuts. A problem is
"the thesis's" only when its T and G have the sizes of Table A.4; otherwise it is marked
"modelled on".
"""

from __future__ import annotations

import json
import statistics
import time
from dataclasses import dataclass
from pathlib import Path

from avtest.bench.table import format_table, progress_bar
from avtest.errors import SynthesisError
from avtest.synthesis.agent import AgentRound, solve_agent
from avtest.synthesis.problem import load_problem
from avtest.synthesis.product import build_product_graphs

CONTROLLER_GOAL = 1.0  # seconds, every problem
EXP_4_9_MILP_GOAL = 1.0  # seconds, Exp. 4.9's MILP-AGENT (Table A.5: 0.001 s)
CONVERGE_GOAL = 60.0  # seconds, our harder problem, all of Algorithm 4.2
MAX_ROUNDS = 20  # rounds of Algorithm 4.2, every problem
ONCE_AFTER = 10.0  # seconds: a problem whose first solve takes longer is not repeated


@dataclass(frozen=True)
class Thesis:
    """Table A.4 (sizes of T and G) and Table A.5 (times, |C_ex|, flow, cuts) for one experiment."""

    graph: float
    opt: float
    controller: float
    n_excluded: int
    flow: int
    cuts: int
    T: tuple[int, int]
    G: tuple[int, int]
    original: bool = False  # our problem file is translated from the thesis's experiment code


# problem file stem → (label, the thesis's figures or None for a problem of our own)
PROBLEMS: dict[str, tuple[str, Thesis | None]] = {
    "exp-4-9-agent-row": (
        "Exp. 4.9",
        Thesis(1.6226, 0.0010, 100.0, 4, 1, 3, (26, 80), (196, 604), original=True),
    ),
    "exp-4-10-agent-patrol": (
        "Exp. 4.10",
        Thesis(0.4573, 6.0535, 16.1191, 0, 1, 13, (386, 1153), (210, 831), original=True),
    ),
    "exp-4-11-agent-cross": (
        "Exp. 4.11",
        Thesis(0.2195, 0.0292, 7.151, 8, 2, 8, (21, 66), (80, 252), original=True),
    ),
    "agent-two-visits-branching": ("two visits, branching agent (ours)", None),
}


def problems_dir() -> Path:
    """campaigns/problems of the checkout."""
    return Path(__file__).resolve().parents[2] / "campaigns" / "problems"


def _bench_one(stem: str, repeats: int, advance) -> dict:
    path = problems_dir() / f"{stem}.toml"
    if not path.is_file():
        raise SynthesisError(f"bench agent: problem file {path} not found")
    problem = load_problem(path)
    graph, opt, ctrl, total = [], [], [], []
    for i in range(repeats):
        if total and total[0] > ONCE_AFTER:
            advance(repeats - i)
            break
        rounds: list[AgentRound] = []
        t0 = time.perf_counter()
        pg = build_product_graphs(problem.ts, problem.phi_sys, problem.phi_test)
        graph.append(time.perf_counter() - t0)
        result = solve_agent(
            pg, problem.agent, bidirectional=problem.bidirectional, progress=rounds.append
        )
        total.append(time.perf_counter() - t0)
        opt.append(result.times["opt"])
        ctrl.append(result.times["controller"])
        advance()
    sizes = pg.sizes()
    return {
        "problem": stem,
        "T": sizes["T"],
        "G": sizes["G"],
        "graph": statistics.median(graph),
        "opt": statistics.median(opt),
        "controller": statistics.median(ctrl),
        "total": statistics.median(total),
        "repeats": len(total),
        "rounds": len(rounds),
        "n_excluded": result.n_excluded,
        "flow": result.flow.flow,
        "cuts": result.flow.n_cuts,
        "static_obstacles": len(result.static_obstacles),
        "game_states": result.game.game.n_states,
    }


def run_agent_bench(repeats: int = 3, as_json: bool = False) -> int:
    """Print the table; exit code 1 when a goal is not met (controller under 1 s everywhere,
    Exp. 4.9's MILP under 1 s, our harder problem converged in under 60 s, at most 20 rounds)."""
    rows = []
    with progress_bar("bench agent", len(PROBLEMS) * repeats, lines=True) as advance:
        for stem, (label, thesis) in PROBLEMS.items():
            row = _bench_one(stem, repeats, advance)
            row["experiment"] = label
            row["thesis"] = None
            row["same_problem"] = None
            row["original"] = thesis is not None and thesis.original
            if thesis is not None:
                row["thesis"] = {
                    "graph": thesis.graph,
                    "opt": thesis.opt,
                    "controller": thesis.controller,
                    "n_excluded": thesis.n_excluded,
                    "flow": thesis.flow,
                    "cuts": thesis.cuts,
                    "T": list(thesis.T),
                    "G": list(thesis.G),
                }
                row["same_problem"] = row["T"] == list(thesis.T) and row["G"] == list(thesis.G)
            rows.append(row)
    goals = _goals(rows)
    ok = all(met for _, met in goals)
    if as_json:
        out = {
            "rows": rows,
            "repeats": repeats,
            "goals": [{"goal": g, "met": met} for g, met in goals],
            "ok": ok,
        }
        print(json.dumps(out, indent=2))
        return 0 if ok else 1
    print(format_table(_HEADERS, [_table_row(r) for r in rows]))
    once = [r["experiment"] for r in rows if r["repeats"] < repeats]
    print(
        f"median of {repeats}"
        + (f" (once, taking over {ONCE_AFTER:.0f} s: {', '.join(once)})" if once else "")
        + "; thesis figures (in brackets) from Tables A.4/A.5 (TuLiP controllers, M2 Mac); "
        "'original': our problem file is translated from the thesis's experiment code, with "
        "other sizes by our counting conventions (README); 'modelled on': not the thesis's "
        "problem, its figures are not comparable one to one; ours: no thesis counterpart"
    )
    slower = [
        f"{r['experiment']} ({r['opt']:.2f} s, thesis {r['thesis']['opt']:.4f} s"
        + ("" if r["same_problem"] else (", original" if r["original"] else ", modelled on"))
        + ")"
        for r in rows
        if r["thesis"] is not None and r["opt"] > r["thesis"]["opt"]
    ]
    if slower:
        print("MILP-AGENT slower than the thesis: " + "; ".join(slower))
    for goal, met in goals:
        print(f"goal: {goal}: {'met' if met else 'NOT met'}")
    return 0 if ok else 1


_HEADERS = [
    "experiment",
    "T",
    "G",
    "graph s",
    "opt s",
    "controller s",
    "total s",
    "rounds",
    "|C_ex|",
    "flow",
    "cuts",
]


def _with_thesis(ours: object, thesis: dict | None, key: str, fmt: str = "{}") -> str:
    text = fmt.format(ours)
    if thesis is None:
        return text
    theirs = thesis[key]
    if isinstance(theirs, list):
        return f"{text} ({theirs[0]}/{theirs[1]})"
    return f"{text} ({fmt.format(theirs)})"


def _table_row(r: dict) -> list[str]:
    t = r["thesis"]
    label = r["experiment"]
    if t is not None and not r["same_problem"]:
        label += " (original)" if r["original"] else " (modelled on)"
    return [
        label,
        _with_thesis(f"{r['T'][0]}/{r['T'][1]}", t, "T"),
        _with_thesis(f"{r['G'][0]}/{r['G'][1]}", t, "G"),
        _with_thesis(r["graph"], t, "graph", "{:.4f}"),
        _with_thesis(r["opt"], t, "opt", "{:.4f}"),
        _with_thesis(r["controller"], t, "controller", "{:.3f}"),
        f"{r['total']:.2f}",
        str(r["rounds"]),
        _with_thesis(r["n_excluded"], t, "n_excluded"),
        _with_thesis(r["flow"], t, "flow"),
        _with_thesis(r["cuts"], t, "cuts"),
    ]


def _goals(rows: list[dict]) -> list[tuple[str, bool]]:
    by_stem = {r["problem"]: r for r in rows}
    goals = [
        (
            f"controller below {CONTROLLER_GOAL:.0f} s on every problem",
            all(r["controller"] < CONTROLLER_GOAL for r in rows),
        ),
        (
            f"at most {MAX_ROUNDS} rounds of Algorithm 4.2 on every problem",
            all(r["rounds"] <= MAX_ROUNDS for r in rows),
        ),
    ]
    if "exp-4-9-agent-row" in by_stem:
        r = by_stem["exp-4-9-agent-row"]
        goals.append(
            (f"Exp. 4.9's MILP-AGENT below {EXP_4_9_MILP_GOAL:.0f} s", r["opt"] < EXP_4_9_MILP_GOAL)
        )
    if "agent-two-visits-branching" in by_stem:
        r = by_stem["agent-two-visits-branching"]
        goals.append(
            (
                f"our harder problem converges below {CONVERGE_GOAL:.0f} s "
                f"({r['rounds']} rounds, {r['total']:.1f} s)",
                r["total"] < CONVERGE_GOAL,
            )
        )
    return goals
