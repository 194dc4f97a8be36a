"""``avtest strategy … --plot``: a test execution (Def. 3.17) drawn round by round.

Lane change (as Fig. 3.6): the x-cell of the system and of both testers over the rounds, the
merge marked. Left turn (as Fig. 3.4): the system's, the car's and the pedestrian's states over the
rounds, with the rounds where the system waits for the car alone and for the pedestrian alone.
Written atomically (temporary file, then rename).
"""

from __future__ import annotations

from pathlib import Path

from avtest.atomic import save_figure
from avtest.errors import SpecError

__all__ = ["plot_execution"]


def _lane_change(ax, d: dict) -> None:
    ex = d["execution"]
    rounds = range(len(ex))
    ax.plot(rounds, [e["testers"]["x_t1"] for e in ex], "s-", color="#0969da", label="tester 1")
    ax.plot(rounds, [e["testers"]["x_t2"] for e in ex], "s-", color="#54aeff", label="tester 2")
    ax.plot(rounds, [e["system"]["x"] for e in ex], "o-", color="#cf222e", label="system")
    merged = [k for k, e in enumerate(ex) if e["system"]["lane"] == 2]
    if merged:
        k = merged[0]
        ax.annotate("merge", (k, ex[k]["system"]["x"]), textcoords="offset points", xytext=(6, -12))
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("round")
    ax.set_ylabel("x cell")
    ax.legend(fontsize=8)
    ax.set_title(f"lane change, track {d['track']}: merge at cell {d['merge_cell']}", fontsize=10)


def _left_turn(ax, d: dict) -> None:
    ex = d["execution"]
    rows = [
        ("system", ["approach", "wait", "turn", "done"], "#cf222e"),
        ("car", ["far", "conflict", "gone"], "#0969da"),
        ("ped", ["away", "crossing", "gone"], "#1a7f37"),
    ]
    rounds = range(len(ex))
    base = 0
    ticks, names = [], []
    for key, values, color in rows:
        ys = [base + values.index(e[key]) for e in ex]
        ax.step(rounds, ys, where="post", color=color, label=key)
        ticks += [base + i for i in range(len(values))]
        names += [f"{key}: {v}" for v in values]
        base += len(values) + 1
    for k in d["waits"]["car_only"]:
        ax.axvspan(k - 0.4, k + 0.4, color="#0969da", alpha=0.15)
    for k in d["waits"]["ped_only"]:
        ax.axvspan(k - 0.4, k + 0.4, color="#1a7f37", alpha=0.15)
    ax.set_yticks(ticks, names, fontsize=7)
    ax.set_xlabel("round (shaded: waits for the car alone / the pedestrian alone)")
    ax.set_title(f"left turn: {d['difficulty']} rounds waiting", fontsize=10)


def plot_execution(d: dict, path: str | Path) -> None:
    """Draw the execution of a :func:`~avtest.campaign.strategy_cmd.find_strategy` result."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise SpecError(f"--plot: directory {str(directory)!r} does not exist")
    fig, ax = plt.subplots(figsize=(7, 3.6))
    (_lane_change if d["case"] == "lane_change" else _left_turn)(ax, d)
    fig.tight_layout()
    save_figure(fig, path, SpecError)
