"""``avtest bench agent``: the test-agent problems of Exp. 4.9–4.11 beside Table A.5.

For each problem file (campaigns/problems/exp-4-*-agent-*.toml) the median over repeats of the
product-graph construction, the MILP-AGENT solves (all of Algorithm 4.2's iterations) and the
controller synthesis (our GR(1) solver; the thesis used TuLiP), with |C_ex|, flow and cuts.
"""

from __future__ import annotations

import json
import statistics
import time
from pathlib import Path

from avtest.bench.table import format_table, progress_bar
from avtest.errors import SynthesisError
from avtest.synthesis.agent import solve_agent
from avtest.synthesis.problem import load_problem
from avtest.synthesis.product import build_product_graphs

CONTROLLER_GOAL = 1.0  # seconds

# Table A.5 (graph [s], opt [s], controller [s], |C_ex|, flow, cuts) and Table A.4 (|T|)
THESIS = {
    "exp-4-9-agent-row": ("Exp. 4.9", 1.6226, 0.0010, 100.0, 4, 1, 3, (26, 80)),
    "exp-4-10-agent-patrol": ("Exp. 4.10", 0.4573, 6.0535, 16.1191, 0, 1, 13, (386, 1153)),
    "exp-4-11-agent-cross": ("Exp. 4.11", 0.2195, 0.0292, 7.151, 8, 2, 8, (21, 66)),
}


def problems_dir() -> Path:
    """campaigns/problems of the checkout."""
    return Path(__file__).resolve().parents[2] / "campaigns" / "problems"


def run_agent_bench(repeats: int = 3, as_json: bool = False) -> int:
    """Print the table; exit code 1 when a controller synthesis takes 1 s or more."""
    rows = []
    folder = problems_dir()
    with progress_bar("bench agent", len(THESIS) * repeats, lines=True) as advance:
        for stem, thesis in THESIS.items():
            path = folder / f"{stem}.toml"
            if not path.is_file():
                raise SynthesisError(f"bench agent: problem file {path} not found")
            problem = load_problem(path)
            graph, opt, ctrl = [], [], []
            for _ in range(repeats):
                t0 = time.perf_counter()
                pg = build_product_graphs(problem.ts, problem.phi_sys, problem.phi_test)
                graph.append(time.perf_counter() - t0)
                result = solve_agent(pg, problem.agent, bidirectional=problem.bidirectional)
                opt.append(result.times["opt"])
                ctrl.append(result.times["controller"])
                advance()
            rows.append(
                {
                    "problem": stem,
                    "experiment": thesis[0],
                    "T": list(problem.ts.size),
                    "G": list(pg.G.size),
                    "graph": statistics.median(graph),
                    "opt": statistics.median(opt),
                    "controller": statistics.median(ctrl),
                    "n_excluded": result.n_excluded,
                    "flow": result.flow.flow,
                    "cuts": result.flow.n_cuts,
                    "game_states": result.game.game.n_states,
                    "thesis": {
                        "graph": thesis[1],
                        "opt": thesis[2],
                        "controller": thesis[3],
                        "n_excluded": thesis[4],
                        "flow": thesis[5],
                        "cuts": thesis[6],
                        "T": list(thesis[7]),
                    },
                }
            )
    ok = all(r["controller"] < CONTROLLER_GOAL for r in rows)
    for r in rows:
        r["same_problem"] = r["T"] == r["thesis"]["T"]
    if as_json:
        print(json.dumps({"rows": rows, "controller_goal_s": CONTROLLER_GOAL, "ok": ok}, indent=2))
        return 0 if ok else 1
    headers = [
        "experiment",
        "|T|",
        "graph s",
        "(thesis)",
        "opt s",
        "(thesis)",
        "controller s",
        "(thesis)",
        "|C_ex|",
        "(thesis)",
        "flow",
        "(thesis)",
        "cuts",
        "(thesis)",
    ]
    table = []
    for r in rows:
        t = r["thesis"]
        same = r["same_problem"]
        table.append(
            [
                r["experiment"] + ("" if same else " (modelled on)"),
                f"{r['T'][0]}/{r['T'][1]}",
                f"{r['graph']:.4f}",
                f"{t['graph']:.4f}",
                f"{r['opt']:.3f}",
                f"{t['opt']:.4f}",
                f"{r['controller']:.3f}",
                f"{t['controller']:.1f}",
                r["n_excluded"],
                t["n_excluded"],
                r["flow"],
                t["flow"],
                r["cuts"],
                t["cuts"],
            ]
        )
    print(format_table(headers, table))
    print(
        f"median of {repeats}; thesis figures from Table A.5 (TuLiP controllers, M2 Mac); "
        "modelled on: our problem file is not the thesis's (|T| differs from Table A.4), so its "
        "figures are not comparable one to one"
    )
    slower = [
        f"{r['experiment']} ({r['opt']:.2f} s, thesis {r['thesis']['opt']:.4f} s)"
        for r in rows
        if r["opt"] > r["thesis"]["opt"]
    ]
    if slower:
        print("MILP-AGENT slower than the thesis: " + "; ".join(slower))
    print(f"goal: controller below {CONTROLLER_GOAL:.0f} s: {'met' if ok else 'NOT met'}")
    return 0 if ok else 1
