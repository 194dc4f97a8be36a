"""``avtest strategy CASE``: the testers' strategy for a library case's combined test (Sec. 3.6).

Builds the case's game graph (for the left turn the auxiliary game graph of the temporal
constraint, Fig. 3.5), computes the testers' exact winning set and the receding-horizon filter
(Eqs. 3.13–3.15; a test they cannot force is rejected, Lemma 3.4), and plays one execution of the
Monte Carlo strategy over the filter against the case's system model; reports its difficulty
(Def. 3.18) and the execution.
"""

from __future__ import annotations

import random
import time
from pathlib import Path

from avtest.errors import SpecError
from avtest.logic.monitor import evaluate
from avtest.scenarios import lane_change as lc
from avtest.scenarios import left_turn as lt
from avtest.scenarios.left_turn import left_turn_game
from avtest.synthesis.auxiliary import seen
from avtest.synthesis.game import TurnGame
from avtest.synthesis.mcts import MCTSStrategy, run_execution
from avtest.synthesis.receding_horizon import receding_horizon_filter

__all__ = ["STRATEGY_CASES", "FILTERS", "find_strategy", "render"]

STRATEGY_CASES = ("lane_change", "left_turn")
FILTERS = ("exact", "receding_horizon")


def _filters(make_game) -> tuple[TurnGame, object, dict]:
    """The game, the two filters and their times (each timed on a fresh build of the game)."""
    t0 = time.perf_counter()
    game = make_game()
    game.solve()
    t1 = time.perf_counter()
    rh = receding_horizon_filter(make_game())
    t2 = time.perf_counter()
    return game, rh, {"winning_set": t1 - t0, "receding_horizon": t2 - t1}


def find_strategy(
    case: str,
    rollouts: int = 200,
    seed: int = 0,
    track: int = 10,
    plot: str | Path | None = None,
    winning_filter: str = "exact",
    conflict_rounds: int = 3,
) -> dict:
    """Winning sets, strategy and one execution for a case; ``plot``: draw it to this PNG.

    ``winning_filter`` picks the W the search keeps to: the exact winning set or the
    receding-horizon filter (a subset of it). ``track`` is the lane change's last cell,
    ``conflict_rounds`` how long a left-turn tester may stay in the system's path.
    """
    if case not in STRATEGY_CASES:
        raise SpecError(
            f"no tester strategy for case {case!r} (available: {', '.join(STRATEGY_CASES)})"
        )
    if rollouts < 1:
        raise SpecError("--rollouts must be at least 1")
    if winning_filter not in FILTERS:
        raise SpecError(f"unknown filter {winning_filter!r} (available: {', '.join(FILTERS)})")
    if case == "lane_change":
        game, rh, times = _filters(lambda: lc.lane_change_game(track))
        system, difficulty = lc.random_system, lc.merge_cell
    else:
        game, rh, times = _filters(lambda: left_turn_game(conflict_rounds=conflict_rounds))
        system, difficulty = lt.random_system, lt.waiting_rounds
    w = game if winning_filter == "exact" else rh
    t0 = time.perf_counter()
    strategy = MCTSStrategy(
        game, system, difficulty, rollouts=rollouts, seed=seed, winning_filter=w
    )
    execution = run_execution(game, strategy, system, random.Random(seed))
    times["search"] = time.perf_counter() - t0
    out = {
        "case": case,
        "seed": seed,
        "rollouts": rollouts,
        "filter": winning_filter,
        "states": int(game.graph().n_states),
        "winning_states": int(game.winning_region().sum()),
        "rh_winning_states": int(rh.winning.sum()),
        "difficulty": difficulty(execution),
    }
    if case == "lane_change":
        out |= {
            "track": track,
            "objective_met": bool(game.goal(*execution[-1])),
            "merge_cell": lc.merge_cell(execution),
            "execution": [
                {"system": {"x": s[0], "lane": s[1]}, "testers": {"x_t1": t[0], "x_t2": t[1]}}
                for s, t in execution
            ],
        }
    else:
        labels = lt.trace(execution)
        names = ("wait_car_only", "wait_ped_only")
        out |= {
            "conflict_rounds": conflict_rounds,
            "objective": lt.OBJECTIVE,
            "objective_met": evaluate(lt.arena().expand(lt.OBJECTIVE), labels),
            "waits": lt.wait_steps(execution),
            "execution": [
                {
                    "system": v["sys"],
                    "car": v["car"],
                    "ped": v["ped"],
                    "seen": [n for k, n in enumerate(names) if mask >> k & 1],
                }
                for v, mask in zip(labels, seen(execution))
            ],
        }
    out["times"] = times
    if plot is not None:
        from avtest.campaign.strategy_plot import plot_execution

        plot_execution(out, plot)
    return out


def render(d: dict) -> str:
    """The execution as text: the two lanes round by round, or the left turn's states."""
    t = d["times"]
    head = [
        f"{d['case']}: winning set {d['winning_states']} of {d['states']} states "
        f"(receding horizon {d['rh_winning_states']}); difficulty {d['difficulty']} "
        f"({'objective met' if d['objective_met'] else 'objective NOT met'})",
        f"times: winning set {t['winning_set']:.3f} s, receding horizon "
        f"{t['receding_horizon']:.3f} s, search {t['search']:.3f} s",
    ]
    if d["case"] == "left_turn":
        return "\n".join(head + _render_left_turn(d))
    head[0] = head[0].replace(d["case"], f"{d['case']}, track {d['track']}", 1)
    head[0] += f"; merge at cell {d['merge_cell']}"
    lines = head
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


def _render_left_turn(d: dict) -> list[str]:
    car, ped = set(d["waits"]["car_only"]), set(d["waits"]["ped_only"])
    lines = [
        f"waits for the car alone at rounds {sorted(car)}, for the pedestrian alone at "
        f"{sorted(ped)}"
    ]
    for k, step in enumerate(d["execution"]):
        note = " <- waits for the car alone" if k in car else ""
        note = " <- waits for the pedestrian alone" if k in ped else note
        lines.append(
            f"  {k:>2}  system {step['system']:<8}  car {step['car']:<8}  ped {step['ped']:<8}"
            f"{note}".rstrip()
        )
    return lines
