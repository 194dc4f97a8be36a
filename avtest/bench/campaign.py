"""``avtest bench campaign``: runs per minute of a campaign on 1 and 2 local processes and Dask.

The campaign is the pedestrian test (t2 ‖ t3, a correct and a faulty component-av) over a range of
seeds, written to a temporary folder; each executor runs it from scratch (process start-up
included), interleaved and repeated, and the verdicts must agree.
"""

from __future__ import annotations

import json
import statistics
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


def run_campaign_bench(seeds: int = 24, repeats: int = 3, as_json: bool = False) -> int:
    """Print the table (exit code 0: the speed-up is reported, not enforced).

    Each executor runs the whole campaign (planning, runs, report: what the user waits for)
    ``repeats`` times, interleaved — round r starts with the r-th executor — after one warm-up
    campaign, so every executor meets the same warm state (the structure-check cache, the
    file cache); the median, min and max are reported, and the speed-up is the ratio of medians.
    """
    executors = [
        ("1 local process", Executor(workers=1)),
        ("2 local processes", Executor(workers=2)),
        ("Dask, 2 local workers", Executor(dask_local=2)),
    ]
    times: dict[str, list[float]] = {name: [] for name, _ in executors}
    errors: dict[str, str] = {}
    runs: dict[str, int] = {}
    verdicts = []
    with (
        tempfile.TemporaryDirectory() as tmp,
        progress_bar("bench campaign", 1 + repeats * len(executors), lines=True) as advance,
    ):
        root = Path(tmp)
        (root / "campaigns").mkdir()
        path = root / "campaigns" / "bench.toml"
        path.write_text(_CAMPAIGN.format(seeds=list(range(1, seeds + 1))))
        t0 = time.perf_counter()
        plan_campaign(load_campaign(path))  # warm-up: the structure checks reach the cache
        warm_up = time.perf_counter() - t0
        advance()
        for r in range(repeats):
            for i in range(len(executors)):
                name, executor = executors[(i + r) % len(executors)]
                if name in errors:
                    advance()
                    continue
                t0 = time.perf_counter()
                try:
                    summary = run_campaign(path, root / f"out{r}_{i}", executor=executor)
                except AvtestError as e:
                    errors[name] = e.one_line()
                    advance()
                    continue
                times[name].append(time.perf_counter() - t0)
                runs[name] = len(summary["runs"])
                verdicts.append([v["verdict"] for v in summary["runs"]])
                advance()
    rows = []
    for name, _ in executors:
        ts = times[name]
        if not ts:
            rows.append({"executor": name, "error": errors.get(name, "no run")})
            continue
        median = statistics.median(ts)
        rows.append(
            {
                "executor": name,
                "runs": runs[name],
                "repeats": len(ts),
                "seconds_median": median,
                "seconds_min": min(ts),
                "seconds_max": max(ts),
                "runs_per_min": 60 * runs[name] / median,
            }
        )
    base = rows[0].get("seconds_median")
    for row in rows:
        if base and "seconds_median" in row:
            row["speedup"] = base / row["seconds_median"]
    agree = all(v == verdicts[0] for v in verdicts)
    if as_json:
        print(
            json.dumps(
                {
                    "rows": rows,
                    "repeats": repeats,
                    "warm_up_planning_seconds": warm_up,
                    "verdicts_agree": agree,
                    "goal_speedup": SPEEDUP_GOAL,
                },
                indent=2,
            )
        )
        return 0
    table = [
        [
            row["executor"],
            row.get("runs", "-"),
            f"{row['seconds_median']:.1f}" if "seconds_median" in row else row.get("error", "-"),
            f"{row['seconds_min']:.1f}" if "seconds_min" in row else "-",
            f"{row['seconds_max']:.1f}" if "seconds_max" in row else "-",
            f"{row['runs_per_min']:.0f}" if "runs_per_min" in row else "-",
            f"{row['speedup']:.2f}" if "speedup" in row else "-",
        ]
        for row in rows
    ]
    headers = ["executor", "runs", "median s", "min s", "max s", "runs/min", "speed-up"]
    print(format_table(headers, table))
    print(
        f"pedestrian campaign, {seeds} seeds x 2 runs, each executor {repeats} times interleaved "
        f"after a warm-up (planning {warm_up:.1f} s); times: the whole campaign (planning, "
        f"runs, report); verdicts {'agree' if agree else 'DIFFER'} across executors; goal: "
        f"speed-up >= {SPEEDUP_GOAL} on 2 cores"
    )
    return 0
