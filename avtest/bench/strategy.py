"""``avtest bench strategy``: the test strategies of Section 3.6, lane change and left turn.

Lane change, per track length 5–13: the time to compute the testers' exact winning set (the
filter) and the receding-horizon filter (Eqs. 3.13–3.15), each including the build of the game
graph, the time of the Monte Carlo search for one execution, and the difficulty reached (the
merge cell; the most difficult possible is track - 1). Left turn (the auxiliary game graph of
Fig. 3.5), per number of rounds a tester may stay in the system's path: the same columns, the
difficulty being the rounds the system waits (the most difficult possible is twice that number).
"""

from __future__ import annotations

import json
import random
import statistics
import time
from collections.abc import Callable

from avtest.bench.table import format_table, progress_bar
from avtest.scenarios import lane_change as lc
from avtest.scenarios import left_turn as lt
from avtest.synthesis.game import TurnGame
from avtest.synthesis.mcts import MCTSStrategy, run_execution
from avtest.synthesis.receding_horizon import both_filters

TARGET_SECONDS = 1.0  # winning set at track 13 (the thesis's reference needs TuLiP)


def _row(
    make_game: Callable[[], TurnGame], system, difficulty, repeats: int, rollouts: int
) -> dict:
    exact_times, rh_times, search_times, scores = [], [], [], []
    for r in range(repeats):
        game, rh, times = both_filters(make_game)
        t2 = time.perf_counter()
        strategy = MCTSStrategy(game, system, difficulty, rollouts=rollouts, seed=r)
        execution = run_execution(game, strategy, system, random.Random(r))
        t3 = time.perf_counter()
        exact_times.append(times["winning_set"])
        rh_times.append(times["receding_horizon"])
        search_times.append(t3 - t2)
        scores.append(difficulty(execution))
    return {
        "states": game.graph().n_states,
        "winning": int(game.winning_region().sum()),
        "rh_winning": int(rh.winning.sum()),
        "filter_s": statistics.median(exact_times),
        "rh_filter_s": statistics.median(rh_times),
        "search_s": statistics.median(search_times),
        "difficulty": statistics.median(scores),
    }


def run_strategy_bench(
    tracks: tuple[int, ...] = tuple(range(5, 14)),
    repeats: int = 3,
    rollouts: int = 100,
    as_json: bool = False,
    conflict_rounds: tuple[int, ...] = (2, 3, 4),
) -> int:
    """Print the tables; the exit code is 1 if a filter at the longest track misses 1 s."""
    rows, turns = [], []
    with progress_bar("bench strategy", len(tracks) + len(conflict_rounds), lines=True) as advance:
        for track in tracks:
            row = _row(
                lambda track=track: lc.lane_change_game(track),
                lc.random_system,
                lc.merge_cell,
                repeats,
                rollouts,
            )
            row["merge_cell"] = row.pop("difficulty")
            rows.append({"track": track, **row, "best_possible": track - 1})
            advance()
        for k in conflict_rounds:
            row = _row(
                lambda k=k: lt.left_turn_game(conflict_rounds=k),
                lt.random_system,
                lt.waiting_rounds,
                repeats,
                rollouts,
            )
            turns.append({"conflict_rounds": k, **row, "best_possible": 2 * k})
            advance()
    last = rows[-1]
    ok = max(last["filter_s"], last["rh_filter_s"]) < TARGET_SECONDS
    if as_json:
        out = {"rows": rows, "left_turn": turns, "rollouts": rollouts, "repeats": repeats, "ok": ok}
        print(json.dumps(out, indent=2))
        return 0 if ok else 1
    print(
        f"lane change: exact and receding-horizon filters (Eqs. 3.13-3.15) and Monte Carlo "
        f"search, median of {repeats}, {rollouts} rollouts per decision"
    )
    print(
        format_table(
            ["track", "states", "winning", "exact s", "RH s", "search s", "merge cell", "best"],
            [
                [
                    r["track"],
                    r["states"],
                    r["winning"],
                    r["filter_s"],
                    r["rh_filter_s"],
                    r["search_s"],
                    r["merge_cell"],
                    r["best_possible"],
                ]
                for r in rows
            ],
        )
    )
    print(
        "\nleft turn (auxiliary game graph, 4 copies): rounds a tester may block; difficulty = "
        "rounds the system waits"
    )
    print(
        format_table(
            ["case", "states", "winning", "exact s", "RH s", "search s", "waiting", "best"],
            [
                [
                    f"left_turn K={r['conflict_rounds']}",
                    r["states"],
                    r["winning"],
                    r["filter_s"],
                    r["rh_filter_s"],
                    r["search_s"],
                    r["difficulty"],
                    r["best_possible"],
                ]
                for r in turns
            ],
        )
    )
    print(
        f"\nfilters at track {last['track']}: exact {last['filter_s']:.3f} s, receding horizon "
        f"{last['rh_filter_s']:.3f} s (goal < {TARGET_SECONDS:.0f} s: "
        f"{'ok' if ok else 'TOO SLOW'})"
    )
    return 0 if ok else 1
