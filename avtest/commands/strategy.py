"""``avtest strategy CASE``: the testers' strategy for a library case's combined test (Sec. 3.6).

Builds the case's game graph (:attr:`avtest.scenarios.case.Case.search`; for the left turn the
auxiliary game graph of the temporal constraint, Fig. 3.5), computes the testers' exact winning
set and the receding-horizon filter (Eqs. 3.13–3.15; a test they cannot force is rejected,
Lemma 3.4), and plays one execution of the Monte Carlo strategy over the filter against the
case's system model; reports its difficulty (Def. 3.18) and the execution.
"""

from __future__ import annotations

import random
import time
from pathlib import Path

from avtest.atomic import save_figure
from avtest.errors import SpecError
from avtest.scenarios import case as library_case
from avtest.scenarios import case_names
from avtest.synthesis.mcts import MCTSStrategy, run_execution
from avtest.synthesis.receding_horizon import both_filters

__all__ = ["FILTERS", "strategy_cases", "find_strategy", "render", "plot_execution"]

FILTERS = ("exact", "receding_horizon")


def strategy_cases() -> tuple[str, ...]:
    """The cases with a game for ``avtest strategy``."""
    return tuple(n for n in case_names() if library_case(n).search is not None)


def find_strategy(
    case: str,
    rollouts: int = 200,
    seed: int = 0,
    track: int | None = None,
    plot: str | Path | None = None,
    winning_filter: str = "exact",
    conflict_rounds: int | None = None,
) -> dict:
    """Winning sets, strategy and one execution for a case; ``plot``: draw it to this PNG.

    ``winning_filter`` picks the W the search keeps to: the exact winning set or the
    receding-horizon filter (a subset of it). ``track`` is the lane change's last cell,
    ``conflict_rounds`` how long a left-turn tester may stay in the system's path (each checked
    against the case's parameter range).
    """
    have = strategy_cases()
    if case not in have:
        raise SpecError(f"no tester strategy for case {case!r} (available: {', '.join(have)})")
    c = library_case(case)
    search = c.search
    if rollouts < 1:
        raise SpecError("--rollouts must be at least 1")
    if winning_filter not in FILTERS:
        raise SpecError(f"unknown filter {winning_filter!r} (available: {', '.join(FILTERS)})")
    given = {"track": track, "conflict_rounds": conflict_rounds}
    params = {p: c.parameter(p, given.get(p)) for p in search.parameters}
    game, rh, times = both_filters(lambda: search.make_game(**params))
    w = game if winning_filter == "exact" else rh
    t0 = time.perf_counter()
    strategy = MCTSStrategy(
        game, search.system_model, search.difficulty, rollouts=rollouts, seed=seed, winning_filter=w
    )
    execution = run_execution(game, strategy, search.system_model, random.Random(seed))
    times["search"] = time.perf_counter() - t0
    out = {
        "case": case,
        "seed": seed,
        "rollouts": rollouts,
        "filter": winning_filter,
        "states": int(game.graph().n_states),
        "winning_states": int(game.winning_region().sum()),
        "rh_winning_states": int(rh.winning.sum()),
        "difficulty": search.difficulty(execution),
        **search.describe(game, execution, params),
    }
    out["times"] = times
    if plot is not None:
        plot_execution(out, plot)
    return out


def render(d: dict) -> str:
    """The execution as text: the case's own lines under the winning sets and times."""
    t = d["times"]
    head = [
        f"{d['case']}: winning set {d['winning_states']} of {d['states']} states "
        f"(receding horizon {d['rh_winning_states']}); difficulty {d['difficulty']} "
        f"({'objective met' if d['objective_met'] else 'objective NOT met'})",
        f"times: winning set {t['winning_set']:.3f} s, receding horizon "
        f"{t['receding_horizon']:.3f} s, search {t['search']:.3f} s",
    ]
    return "\n".join(head + library_case(d["case"]).search.render(d))


def plot_execution(d: dict, path: str | Path) -> None:
    """Draw a :func:`find_strategy` result round by round (the case's figure: Fig. 3.6 for the
    lane change, Fig. 3.4 for the left turn), written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise SpecError(f"--plot: directory {str(directory)!r} does not exist")
    fig, ax = plt.subplots(figsize=(7, 3.6))
    library_case(d["case"]).search.plot(ax, d)
    fig.tight_layout()
    save_figure(fig, path, SpecError)
