"""``avtest bench flow``: flow-based test synthesis on random grids (Sec. 4.10, Tables 4.2–4.4).

For each grid size n×n and each specification family of Tables 4.2–4.4, ``instances`` random
layouts (fixed seeds; a layout whose problem data are inconsistent or whose reactive MILP is
infeasible is replaced by another, as in the thesis) are built and solved with MILP-REACTIVE and
MILP-STATIC under a time limit. Reported per row: median and interquartile range of the
graph-construction time and of what each MILP makes the user wait (model building and every
solve; a capped run counts at its full time and is marked), how many instances were proven
optimal, capped with an answer, or capped with none, how many answers the certificate accepts,
median flow and cuts, next to the thesis's means (Gurobi, M2 Mac, its own random grids: modelled
on, not the same instances). The defaults finish in a few minutes; the thesis's tables are
``--sizes 5,10,15,20 --instances 25 --time-limit 60`` (hours).
"""

from __future__ import annotations

import json
import math
import random
import statistics
import time

from avtest.bench.table import format_table, progress_bar
from avtest.errors import Inconsistent, Infeasible, SpecError, SynthesisError
from avtest.synthesis.certificate import certify_result
from avtest.synthesis.flow import solve_flow
from avtest.synthesis.product import build_product_graphs
from avtest.synthesis.transition_system import from_grid

# (family, |AP|, system objective, test objective, propositions placed on cells)
FAMILIES = [
    ("reachability", 2, "F goal", "F p1", ["p1"]),
    ("reachability", 3, "F goal", "F p1 & F p2", ["p1", "p2"]),
    ("reach+reaction", 3, "F goal & G(p2 -> F q2)", "F p2", ["p2", "q2"]),
    (
        "reach+reaction",
        5,
        "F goal & G(p2 -> F q2) & G(p3 -> F q3)",
        "F p2 & F p3",
        ["p2", "q2", "p3", "q3"],
    ),
    ("reach+safety", 3, "F goal & G !p2", "F p0", ["p0", "p2"]),
    ("reach+safety", 4, "F goal & G !p2 & G !p3", "F p0", ["p0", "p2", "p3"]),
]

# Table 4.2 (graph construction [s], mean) and Tables 4.3 / 4.4 (optimization [s], mean)
THESIS_GRAPH = [
    [0.046, 0.224, 0.554, 1.078],
    [0.344, 1.661, 4.004, 7.376],
    [0.090, 0.424, 1.037, 2.044],
    [1.628, 7.560, 18.019, 33.539],
    [0.102, 0.508, 1.278, 2.557],
    [0.116, 0.590, 1.485, 2.918],
]
THESIS_REACTIVE = [
    [5.63, 64.62, 67.38, 68.63],
    [23.36, 61.68, 91.54, 117.82],
    [5.97, 61.06, 71.64, 85.20],
    [17.19, 78.44, 159.91, 280.16],
    [0.76, 70.82, 63.68, 80.58],
    [0.150, 71.47, 59.59, 76.02],
]
THESIS_STATIC = [
    [8.17, 54.07, 60.168, 60.17],
    [27.78, 60.17, 60.484, 74.02],
    [10.62, 60.09, 60.23, 60.34],
    [20.41, 67.77, 95.35, 268.68],
    [1.27, 60.08, 57.27, 60.32],
    [0.17, 60.06, 60.14, 60.30],
]
THESIS_SIZES = [5, 10, 15, 20]


def random_layout(n: int, props: list[str], rng: random.Random) -> tuple[str, dict]:
    """An open n×n grid with S, one goal T and one random cell per proposition."""
    cells = [(r, c) for r in range(n) for c in range(n)]
    picks = rng.sample(cells, 2 + len(props))
    grid = [["." for _ in range(n)] for _ in range(n)]
    (sr, sc), (tr, tc) = picks[0], picks[1]
    grid[sr][sc], grid[tr][tc] = "S", "T"
    labels = {f"{r},{c}": [p] for (r, c), p in zip(picks[2:], props)}
    return "\n".join("".join(row) for row in grid), labels


def _quartiles(xs: list[float]) -> tuple[float, float, float]:
    if not xs:
        return (float("nan"),) * 3
    if len(xs) == 1:
        return xs[0], xs[0], xs[0]
    q = statistics.quantiles(xs, n=4, method="inclusive")
    return q[0], statistics.median(xs), q[2]


def run_instance(
    n: int, family: int, seed: int, modes, time_limit: float, solver: str, method: str = "auto"
) -> dict:
    """One layout (replaced until consistent and reactive-feasible); per mode what the user
    waits for (model building and every solve, ``seconds``), the answer, and its certificate."""
    _, _, phi_sys, phi_test, props = FAMILIES[family]
    rng = random.Random(seed)
    for attempt in range(50):
        text, labels = random_layout(n, props, rng)
        ts = from_grid(text, cell_labels=labels)
        t0 = time.perf_counter()
        try:
            pg = build_product_graphs(ts, phi_sys, phi_test)
        except (Inconsistent, SpecError):
            continue
        t_graph = time.perf_counter() - t0
        if not pg.T or not (pg.I or pg.source in pg.I):
            continue
        out: dict = {"graph": t_graph, "attempt": attempt, "G": list(pg.G.size), "modes": {}}
        replaced = False
        for mode in modes:
            t1 = time.perf_counter()
            try:
                res = solve_flow(pg, mode, solver=solver, time_limit=time_limit, method=method)
            except Infeasible as e:
                timed_out = getattr(e, "timed_out", False)
                if mode == modes[0] and not timed_out:
                    replaced = True  # an infeasible layout is replaced (Sec. 4.10)
                    break
                out["modes"][mode] = {
                    "status": "none" if timed_out else "infeasible",
                    "seconds": time.perf_counter() - t1,
                    "capped": timed_out,
                }
                continue
            seconds = time.perf_counter() - t1
            flow_proven, cuts_at_least = proven_terms(res)
            out["modes"][mode] = {
                "status": res.status,
                "flow_proven": flow_proven,
                "cuts_at_least": cuts_at_least,
                "seconds": seconds,
                "solver_seconds": res.seconds,
                "capped": res.status != "optimal",
                "flow": res.flow,
                "cuts": res.n_cuts,
                "gap": res.gap,
                "binary": res.model["binary"],
                "certified": certify_result(pg, res).holds,
            }
        if not replaced:
            return out
    return {"graph": None, "modes": {}, "failed": True}


def proven_terms(res) -> tuple[bool, int | None]:
    """What a (possibly capped) answer proves about the two terms of the objective (4.9):
    whether its flow is the largest (the bound leaves no room for one more unit: any answer with
    flow F + 1 scores above F + 1/(|E|+1)), and then the fewest cuts any answer with that flow
    can have (from the bound, in whole cuts; the answer's own count when optimal)."""
    if res.status == "optimal":
        return True, res.n_cuts
    weight = res.extra.get("weight")
    if res.bound is None or not weight:
        return False, None
    if res.bound >= res.flow + weight - 1e-9:
        return False, None
    # objective = flow − weight × (cut edges); the bound caps it from above
    return True, max(0, math.ceil((res.flow - res.bound) / weight - 1e-6))


def run_flow_bench(
    sizes=(5, 10),
    instances: int = 2,
    time_limit: float = 10.0,
    modes=("reactive", "static"),
    solver: str = "auto",
    seed: int = 0,
    method: str = "auto",
    as_json: bool = False,
) -> int:
    """Print the Section 4.10 tables; returns the exit code. ``modes=["graph"]``: graphs only."""
    modes = [m for m in modes if m != "graph"]
    unknown = [m for m in modes if m not in ("static", "reactive", "mixed")]
    if unknown:
        raise SynthesisError(f"bench flow: unknown mode {unknown[0]!r} (static, reactive, graph)")
    jobs = [(fi, n, i) for fi in range(len(FAMILIES)) for n in sizes for i in range(instances)]
    results: dict[tuple[int, int], list[dict]] = {}
    with progress_bar("flow bench", len(jobs), lines=True) as advance:
        for fi, n, i in jobs:
            r = run_instance(
                n, fi, seed * 100003 + fi * 1009 + n * 101 + i, modes, time_limit, solver, method
            )
            results.setdefault((fi, n), []).append(r)
            advance()
    rows = []
    for (fi, n), rs in results.items():
        fam, n_ap, phi_sys, phi_test, _ = FAMILIES[fi]
        ok = [r for r in rs if not r.get("failed")]
        g25, g50, g75 = _quartiles([r["graph"] for r in ok])
        row = {
            "family": fam,
            "AP": n_ap,
            "size": n,
            "instances": len(ok),
            "G_nodes": statistics.median([r["G"][0] for r in ok]) if ok else None,
            "G_edges": statistics.median([r["G"][1] for r in ok]) if ok else None,
            "graph_median": g50,
            "graph_iqr": [g25, g75],
            "thesis_graph": _thesis(THESIS_GRAPH, fi, n),
        }
        for mode in modes:
            ms = [r["modes"].get(mode) for r in ok if r["modes"].get(mode)]
            s25, s50, s75 = _quartiles([m["seconds"] for m in ms])
            flows = [m["flow"] for m in ms if "flow" in m]
            cuts = [m["cuts"] for m in ms if "cuts" in m]
            row[mode] = {
                "solve_median": s50,
                "solve_iqr": [s25, s75],
                "instances": len(ms),
                # proven within the time limit; proven after it (a MILP given extra time
                # where the labels found nothing) counted apart
                "optimal": sum(m["status"] == "optimal" and m["seconds"] <= time_limit for m in ms),
                "optimal_late": sum(
                    m["status"] == "optimal" and m["seconds"] > time_limit for m in ms
                ),
                "capped_with_answer": sum(m["status"] == "feasible" for m in ms),
                "capped_flow_proven": sum(
                    m["status"] == "feasible" and bool(m.get("flow_proven")) for m in ms
                ),
                "capped_no_answer": sum(m["status"] == "none" for m in ms),
                "infeasible": sum(m["status"] == "infeasible" for m in ms),
                "certified": sum(bool(m.get("certified")) for m in ms),
                "optimal_share": (
                    sum(m["status"] == "optimal" and m["seconds"] <= time_limit for m in ms)
                    / len(ms)
                )
                if ms
                else None,
                "flow_median": statistics.median(flows) if flows else None,
                "cuts_median": statistics.median(cuts) if cuts else None,
                "thesis_solve": _thesis(
                    THESIS_REACTIVE if mode == "reactive" else THESIS_STATIC, fi, n
                ),
            }
        rows.append(row)
    if as_json:
        print(
            json.dumps(
                {
                    "rows": rows,
                    "time_limit": time_limit,
                    "instances": instances,
                    "method": method,
                    "seconds": "model building and every solve (what the user waits for)",
                    "thesis": "means over the thesis's own random grids (Gurobi, M2 Mac): "
                    "modelled on, not the same instances",
                },
                indent=2,
            )
        )
        return 0
    print(
        f"flow synthesis on random n×n grids, {instances} instances per row, seed {seed}, "
        f"time limit {time_limit:g} s, method {method} (medians; [25%, 75%])"
    )
    head = ["family", "|AP|", "n", "G nodes", "graph s", "thesis s", "x faster"]
    table = []
    for r in rows:
        ratio = (
            (r["thesis_graph"] / r["graph_median"])
            if r["thesis_graph"] and r["graph_median"]
            else None
        )
        table.append(
            [
                r["family"],
                r["AP"],
                r["size"],
                _num(r["G_nodes"]),
                r["graph_median"],
                r["thesis_graph"],
                ratio,
            ]
        )
    print("\nGraph construction (Table 4.2; thesis: its own grids, modelled on)")
    print(format_table(head, table))
    for mode in modes:
        print(f"\nMILP-{mode.upper()} (Table {'4.3' if mode == 'reactive' else '4.4'})")
        head = [
            "family",
            "|AP|",
            "n",
            "solve s",
            "25%",
            "75%",
            "optimal",
            "capped",
            "flow proven",
            "no answer",
            "certified",
            "flow",
            "cuts",
            "thesis s*",
        ]
        table = []
        for r in rows:
            m = r[mode]
            k = m["instances"]
            table.append(
                [
                    r["family"],
                    r["AP"],
                    r["size"],
                    _capped(m["solve_median"], time_limit),
                    _capped(m["solve_iqr"][0], time_limit),
                    _capped(m["solve_iqr"][1], time_limit),
                    f"{m['optimal']}/{k}"
                    + (f" +{m['optimal_late']} late" if m["optimal_late"] else ""),
                    m["capped_with_answer"],
                    m["capped_flow_proven"],
                    m["capped_no_answer"],
                    f"{m['certified']}/{k - m['capped_no_answer'] - m['infeasible']}",
                    _num(m["flow_median"]),
                    _num(m["cuts_median"]),
                    m["thesis_solve"],
                ]
            )
        print(format_table(head, table))
    print(
        "\nsolve s: model building and every solve, what the user waits for; a time at the "
        "limit (marked >=) is a capped run, counted under capped (an answer, not proven "
        "optimal) or no answer; flow proven: capped answers whose flow the bound proves the "
        "largest (only the fewest cuts left open); optimal: proven (flow and cuts, gap 0) "
        "within the time limit (+k late: proven only after it); "
        "certified: answers "
        "that pass the graph-search certificate. * thesis: means over its own random grids "
        "(Gurobi, M2 Mac), modelled on, not the same instances."
    )
    return 0


def _num(x: float | None) -> str | None:
    """A median count as printed: 3, 2.5."""
    return None if x is None else f"{x:g}"


def _capped(seconds: float | None, time_limit: float) -> str | None:
    """A time, marked when it reached the time limit (a capped run, not a solve time)."""
    if seconds is None:
        return None
    return f">={seconds:.1f}" if seconds >= time_limit else f"{seconds:.3f}"


def _thesis(table, fi: int, n: int):
    return table[fi][THESIS_SIZES.index(n)] if n in THESIS_SIZES else None
