"""``avtest bench strategy``: the lane-change test strategy for track lengths 5–13.

Per track length: the time to compute the testers' exact winning set (the filter), the time of
the Monte Carlo search for one execution, and the difficulty reached (the merge cell; the most
difficult possible is track - 1).
"""

from __future__ import annotations

import json
import random
import statistics
import time

from avtest.bench.table import format_table, progress_bar
from avtest.scenarios.lane_change import lane_change_game, merge_cell, random_system
from avtest.synthesis.mcts import MCTSStrategy, run_execution

TARGET_SECONDS = 1.0  # winning set at track 13 (the thesis's reference needs TuLiP)


def run_strategy_bench(
    tracks: tuple[int, ...] = tuple(range(5, 14)),
    repeats: int = 3,
    rollouts: int = 100,
    as_json: bool = False,
) -> int:
    """Print the table; the exit code is 1 if the winning set at the longest track misses 1 s."""
    rows = []
    with progress_bar("bench strategy", len(tracks)) as advance:
        for track in tracks:
            filter_times, search_times, cells = [], [], []
            for r in range(repeats):
                t0 = time.perf_counter()
                game = lane_change_game(track)
                game.solve()
                t1 = time.perf_counter()
                strategy = MCTSStrategy(game, random_system, merge_cell, rollouts=rollouts, seed=r)
                execution = run_execution(game, strategy, random_system, random.Random(r))
                t2 = time.perf_counter()
                filter_times.append(t1 - t0)
                search_times.append(t2 - t1)
                cells.append(merge_cell(execution))
            rows.append(
                {
                    "track": track,
                    "states": game.solve().game.n_states,
                    "winning": int(game.solve().winning.sum()),
                    "filter_s": statistics.median(filter_times),
                    "search_s": statistics.median(search_times),
                    "merge_cell": statistics.median(cells),
                    "best_possible": track - 1,
                }
            )
            advance()
    ok = rows[-1]["filter_s"] < TARGET_SECONDS
    if as_json:
        print(
            json.dumps({"rows": rows, "rollouts": rollouts, "repeats": repeats, "ok": ok}, indent=2)
        )
    else:
        print(
            f"lane change: winning set (filter) and Monte Carlo search, median of {repeats}, {rollouts} rollouts per decision"
        )
        print(
            format_table(
                ["track", "states", "winning", "filter s", "search s", "merge cell", "best"],
                [
                    [
                        r["track"],
                        r["states"],
                        r["winning"],
                        r["filter_s"],
                        r["search_s"],
                        r["merge_cell"],
                        r["best_possible"],
                    ]
                    for r in rows
                ],
            )
        )
        print(
            f"\nwinning set at track {rows[-1]['track']}: {rows[-1]['filter_s']:.3f} s (goal < {TARGET_SECONDS:.0f} s: {'ok' if ok else 'TOO SLOW'})"
        )
    return 0 if ok else 1
