"""``avtest bench search``: how often each search method finds a failure within its budget.

The campaign is ``campaigns/search.toml`` of the checkout: the lane change with component-av's
``merge_lift_off`` fault, which fails only in a corner of the searched box (a slow merge zone
and tester 1 close behind). For each method (random sampling, the cross-entropy method,
Bayesian optimisation) and each search seed 1 … N, the whole search runs (``avtest run`` with
``--seed s``, two local processes) with the file's budget; the table gives the share of seeds
that found a failing run, the median run of the first failure among those, and the seconds.
"""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from pathlib import Path

from avtest.bench.agent import problems_dir
from avtest.bench.table import format_table, progress_bar
from avtest.campaign.executors import Executor
from avtest.campaign.files import SEARCH_METHODS
from avtest.campaign.runner import run_campaign
from avtest.errors import CampaignError
from avtest.tomlfile import tomllib

__all__ = ["run_search_bench", "search_campaign"]


def search_campaign() -> Path:
    """campaigns/search.toml of the checkout."""
    path = problems_dir().parent / "search.toml"
    if not path.is_file():
        raise CampaignError(f"bench search: campaign {path} not found (run from a checkout)")
    return path


def _with_method(text: str, method: str) -> str:
    lines = text.splitlines()
    out = [f'method = "{method}"' if ln.strip().startswith("method =") else ln for ln in lines]
    return "\n".join(out) + "\n"


def run_search_bench(seeds: int = 10, as_json: bool = False) -> int:
    """Print the table (exit code 0: the rates are reported, not enforced)."""
    source = search_campaign()
    text = source.read_text(encoding="utf-8")
    budget = tomllib.loads(text)["search"]["budget"]
    rows = []
    with (
        tempfile.TemporaryDirectory() as tmp,
        progress_bar("bench search", len(SEARCH_METHODS) * seeds, lines=True) as advance,
    ):
        folder = Path(tmp)
        campaign = folder / "campaigns" / "search.toml"
        campaign.parent.mkdir()
        for method in SEARCH_METHODS:
            campaign.write_text(_with_method(text, method), encoding="utf-8")
            found, first, seconds = [], [], []
            for s in range(1, seeds + 1):
                t0 = time.perf_counter()
                summary = run_campaign(
                    campaign, folder / f"out-{method}-{s}", s, Executor(workers=2)
                )
                seconds.append(time.perf_counter() - t0)
                search = summary["search"]
                found.append(search["first_failure"] is not None)
                if search["first_failure"] is not None:
                    first.append(search["first_failure"])
                advance()
            rows.append(
                {
                    "method": method,
                    "seeds": seeds,
                    "budget": budget,
                    "found": sum(found),
                    "rate": sum(found) / seeds,
                    "median_first_failure": statistics.median(first) if first else None,
                    "seconds_per_search": statistics.median(seconds),
                }
            )
    if as_json:
        print(json.dumps({"campaign": str(source), "rows": rows}, indent=2))
        return 0
    print(
        f"{source.name}: the lane change with merge_lift_off (a failure only in a corner of the "
        f"box), {budget} runs per search, search seeds 1-{seeds}, 2 local processes"
    )
    print(
        format_table(
            ["method", "found a failure", "rate", "median first failure", "s per search"],
            [
                [
                    r["method"],
                    f"{r['found']}/{r['seeds']}",
                    f"{100 * r['rate']:.0f} %",
                    "–" if r["median_first_failure"] is None else r["median_first_failure"],
                    r["seconds_per_search"],
                ]
                for r in rows
            ],
        )
    )
    return 0
