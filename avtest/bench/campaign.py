"""``avtest bench campaign``: runs per minute of a campaign on 1 and 2 local processes and Dask.

The campaign is the pedestrian test (t2 ‖ t3, a correct and a faulty component-av) over a range of
seeds, written to a temporary folder; each executor runs it from
scratch (process start-up included), and the verdicts must agree.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

from avtest.bench.table import format_table, progress_bar
from avtest.campaign.executors import Executor
from avtest.campaign.files import load_campaign
from avtest.campaign.runner import plan_campaign, run_campaign
from avtest.errors import AvtestError

SPEEDUP_GOAL = 1.7

_CAMPAIGN = """
[campaign]
name = "bench-campaign"
seeds = {seeds}

[sut]
kind = "component-av"
params = {{ visibility = "high" }}

[tests]
t2 = {{ case = "pedestrian", unit = "t2" }}
t3 = {{ case = "pedestrian", unit = "t3" }}

[[run]]
compose = ["t2", "t3"]

[[run]]
compose = ["t2", "t3"]
faults = ["planner_ignores_pedestrians"]
"""


def run_campaign_bench(seeds: int = 24, as_json: bool = False) -> int:
    """Print the table (exit code 0: the speed-up is reported, not enforced)."""
    executors = [
        ("1 local process", Executor(workers=1)),
        ("2 local processes", Executor(workers=2)),
        ("Dask, 2 local workers", Executor(dask_local=2)),
    ]
    rows, verdicts = [], []
    with tempfile.TemporaryDirectory() as tmp, progress_bar("bench campaign", 3) as advance:
        root = Path(tmp)
        (root / "campaigns").mkdir()
        path = root / "campaigns" / "bench.toml"
        path.write_text(_CAMPAIGN.format(seeds=list(range(1, seeds + 1))))
        # planning (structure checks, the same for every executor) is timed once and reported
        # apart: the executors differ only in how the runs execute
        t0 = time.perf_counter()
        plan_campaign(load_campaign(path))
        planning = time.perf_counter() - t0
        for i, (name, executor) in enumerate(executors):
            t0 = time.perf_counter()
            try:
                summary = run_campaign(path, root / f"out{i}", executor=executor)
            except AvtestError as e:
                rows.append({"executor": name, "error": e.one_line()})
                advance()
                continue
            seconds = time.perf_counter() - t0
            n = len(summary["runs"])
            verdicts.append([r["verdict"] for r in summary["runs"]])
            running = max(seconds - planning, 1e-9)
            rows.append(
                {
                    "executor": name,
                    "runs": n,
                    "seconds": seconds,
                    "running_seconds": running,
                    "runs_per_min": 60 * n / running,
                }
            )
            advance()
    base = rows[0].get("running_seconds")
    for r in rows:
        if base and "running_seconds" in r:
            r["speedup"] = base / r["running_seconds"]
    agree = all(v == verdicts[0] for v in verdicts)
    if as_json:
        print(
            json.dumps(
                {"rows": rows, "planning_seconds": planning, "verdicts_agree": agree}, indent=2
            )
        )
        return 0
    table = [
        [
            r["executor"],
            r.get("runs", "-"),
            f"{r['seconds']:.1f}" if "seconds" in r else r.get("error", "-"),
            f"{r['running_seconds']:.1f}" if "running_seconds" in r else "-",
            f"{r['runs_per_min']:.0f}" if "runs_per_min" in r else "-",
            f"{r['speedup']:.2f}" if "speedup" in r else "-",
        ]
        for r in rows
    ]
    headers = ["executor", "runs", "total s", "running s", "runs/min", "speed-up"]
    print(format_table(headers, table))
    print(
        f"planning (load, compose, check the structures; the same for every executor) "
        f"{planning:.1f} s, not in 'running'"
    )
    print(
        f"pedestrian campaign, {seeds} seeds x 2 runs; verdicts "
        f"{'agree' if agree else 'DIFFER'} across executors; goal: speed-up >= {SPEEDUP_GOAL}"
        " on 2 cores"
    )
    return 0
