"""``avtest strategy CASE``: the testers' strategy for a library case's combined test (Sec. 3.6).

Builds the case's game graph, computes the testers' exact winning set (Lemma 3.4 rejects a test
they cannot force), and plays one execution of the Monte Carlo strategy against the case's system
model; reports its difficulty (Def. 3.18) and the execution.
"""

from __future__ import annotations

import random
import time

from avtest.errors import SpecError
from avtest.scenarios.lane_change import lane_change_game, merge_cell, random_system
from avtest.synthesis.mcts import MCTSStrategy, run_execution

__all__ = ["STRATEGY_CASES", "find_strategy"]

STRATEGY_CASES = ("lane_change",)


def find_strategy(case: str, rollouts: int = 200, seed: int = 0, track: int = 10) -> dict:
    """Winning set, strategy and one execution for a case (only the lane change so far)."""
    if case not in STRATEGY_CASES:
        raise SpecError(
            f"no tester strategy for case {case!r} yet (available: {', '.join(STRATEGY_CASES)})"
        )
    if rollouts < 1:
        raise SpecError("--rollouts must be at least 1")
    t0 = time.perf_counter()
    game = lane_change_game(track)
    solution = game.solve()
    t1 = time.perf_counter()
    strategy = MCTSStrategy(game, random_system, merge_cell, rollouts=rollouts, seed=seed)
    execution = run_execution(game, strategy, random_system, random.Random(seed))
    t2 = time.perf_counter()
    return {
        "case": case,
        "track": track,
        "seed": seed,
        "rollouts": rollouts,
        "winning_states": int(solution.winning.sum()),
        "states": int(solution.game.n_states),
        "objective_met": bool(game.goal(*execution[-1])),
        "difficulty": merge_cell(execution),
        "merge_cell": merge_cell(execution),
        "execution": [
            {"system": {"x": s[0], "lane": s[1]}, "testers": {"x_t1": t[0], "x_t2": t[1]}}
            for s, t in execution
        ],
        "times": {"winning_set": t1 - t0, "search": t2 - t1},
    }


def render(d: dict) -> str:
    """The execution as a small drawing of the two lanes, round by round."""
    lines = [
        f"{d['case']}, track {d['track']}: winning set {d['winning_states']} of {d['states']} "
        f"states; merge at cell {d['merge_cell']} "
        f"({'objective met' if d['objective_met'] else 'objective NOT met'})",
        f"times: winning set {d['times']['winning_set']:.3f} s, search {d['times']['search']:.3f} s",
    ]
    lo = min([step["system"]["x"] for step in d["execution"]] + [0])
    for k, step in enumerate(d["execution"]):
        top = ["."] * (d["track"] - lo + 1)
        bottom = ["."] * (d["track"] - lo + 1)
        x, lane = step["system"]["x"], step["system"]["lane"]
        (top if lane == 1 else bottom)[x - lo] = "S"
        bottom[step["testers"]["x_t1"] - lo] = "1"
        bottom[step["testers"]["x_t2"] - lo] = "2"
        lines.append(f"  {k:>2}  {''.join(top)}")
        lines.append(f"      {''.join(bottom)}")
    return "\n".join(lines)
