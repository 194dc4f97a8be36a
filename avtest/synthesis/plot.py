"""Pictures of synthesized tests on grid worlds: labels, obstacles and cuts per history variable.

One panel per history variable q with restrictions (as Figs. 4.8, 4.9, 4.12): walls dark, start
and goal cells coloured, static obstacles as yellow bars, the reactive restrictions C(q) as red
bars on the side of the cell the blocked move leaves from, with an arrow for its direction.
"""

from __future__ import annotations

import math
from pathlib import Path

from avtest.atomic import save_figure
from avtest.errors import SynthesisError
from avtest.synthesis.product import ProductGraphs
from avtest.synthesis.transition_system import parse_cell


def _draw_grid(ax, pg: ProductGraphs, agent=None) -> None:
    from matplotlib.patches import Rectangle

    ts = pg.ts
    rows = ts.grid or ()
    goals = {ts.position(g) for g in ts.goals}
    start = ts.position(ts.initial)
    labels: dict[str, set[str]] = {}
    for s in ts.states:
        labels.setdefault(ts.position(s), set()).update(ts.label(s))
    places = set(agent.places) if agent is not None else set()
    for r, row in enumerate(rows):
        for c, ch in enumerate(row):
            name = f"{r},{c}"
            color = "#ffffff"
            if ch == "#":
                color = "#555555"
            elif name == start:
                color = "#f4c2f4"
            elif name in goals:
                color = "#fff2a8"
            elif labels.get(name, set()) - {"goal"}:
                color = "#cfe3ff"
            hatch = "//" if name in places else None
            ax.add_patch(
                Rectangle((c, -r - 1), 1, 1, facecolor=color, edgecolor="#999999", hatch=hatch)
            )
            if ch == "#":
                continue
            text = []
            if name == start:
                text.append("S")
            props = sorted(labels.get(name, set()) - {"goal"})
            if name in goals:
                text.append("T")
            text += props
            if text:
                ax.text(c + 0.5, -r - 0.5, "\n".join(text), ha="center", va="center", fontsize=8)
    xs, ys = [0, max(len(r) for r in rows)], [-len(rows), 0]
    if agent is not None:
        for p in agent.park:
            r, c = parse_cell(p)
            ax.add_patch(
                Rectangle((c, -r - 1), 1, 1, facecolor="#ffe0b0", edgecolor="#999999", ls="--")
            )
            ax.text(c + 0.5, -r - 0.5, "park", ha="center", va="center", fontsize=6)
            xs += [c, c + 1]
            ys += [-r - 1, -r]
    ax.set_xlim(min(xs) - 0.1, max(xs) + 0.1)
    ax.set_ylim(min(ys) - 0.1, max(ys) + 0.1)
    ax.set_aspect("equal")
    ax.axis("off")


def _draw_path(ax, cells: list[str], color: str, offset: float, label: str) -> None:
    pts = [parse_cell(c) for c in cells]
    xs = [c + 0.5 + offset for _, c in pts]
    ys = [-r - 0.5 + offset for r, _ in pts]
    ax.plot(xs, ys, color=color, linewidth=1.6, alpha=0.85, label=label)
    ax.plot(xs[:1], ys[:1], "o", color=color, markersize=5)
    ax.plot(xs[-1:], ys[-1:], "s", color=color, markersize=5)


def _draw_cut(ax, a: str, b: str, color: str) -> None:
    (r1, c1), (r2, c2) = parse_cell(a), parse_cell(b)
    x1, y1 = c1 + 0.5, -r1 - 0.5
    dx, dy = c2 - c1, -(r2 - r1)
    norm = math.hypot(dx, dy) or 1.0
    ux, uy = dx / norm, dy / norm
    # a bar across the move, just inside the cell it leaves
    mx, my = x1 + 0.38 * ux, y1 + 0.38 * uy
    px, py = -uy * 0.3, ux * 0.3
    ax.plot(
        [mx - px, mx + px], [my - py, my + py], color=color, linewidth=3.5, solid_capstyle="butt"
    )
    ax.annotate(
        "",
        xy=(x1 + 0.45 * ux, y1 + 0.45 * uy),
        xytext=(x1 + 0.15 * ux, y1 + 0.15 * uy),
        arrowprops={"arrowstyle": "->", "color": color, "lw": 1.2},
    )


def plot_result(
    pg: ProductGraphs, result, path: str | Path, title: str = "", run=None, agent=None
) -> None:
    """Draw the test of a FlowResult on its grid; written atomically (temp file, then rename).

    With a test ``agent`` its places are hatched, its park cells drawn outside the grid and the
    panels show the agent's part of the cuts, R(q) (4.22), as in Figs. 4.24 and 4.29; with a
    ``run`` (an :class:`~avtest.synthesis.agent_runner.AgentRun`) a last panel draws the trace of
    the system and of the agent.
    """
    if pg.ts.grid is None:
        raise SynthesisError("--plot needs a grid-world problem (the system has no grid layout)")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    pos = pg.ts.position
    static = {(pos(a), pos(b)) for a, b in result.static_obstacles}
    panels = [
        (q, sorted({(pos(a), pos(b)) for a, b in ts} - static))
        for q, ts in result.reactive_map.items()
    ]
    panels = [(q, ts) for q, ts in panels if ts]
    if not panels:
        panels = [(None, [])]
    if run is not None:
        panels.append(("run", []))
    n = len(panels)
    cols = min(n, 4)
    nrows = math.ceil(n / cols)
    width = max(len(r) for r in pg.ts.grid)
    height = len(pg.ts.grid)
    fig, axes = plt.subplots(
        nrows,
        cols,
        figsize=(cols * (0.7 * width + 0.6), nrows * (0.7 * height + 0.9)),
        squeeze=False,
    )
    for i, (q, cuts) in enumerate(panels):
        ax = axes[i // cols][i % cols]
        _draw_grid(ax, pg, agent)
        for a, b in sorted(static):
            _draw_cut(ax, a, b, "#e0b000")
        for a, b in cuts:
            _draw_cut(ax, a, b, "#d62728")
        if q == "run":
            _draw_path(ax, [pos(s) for s in run.trace], "#1f77b4", -0.1, "system")
            _draw_path(ax, run.testers, "#ff7f0e", 0.1, "test agent")
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, 0.0), fontsize=7, ncol=2)
            ax.set_title(f"a run: {run.steps} steps", fontsize=8)
        elif q is None:
            ax.set_title("static obstacles" if static else "no restrictions", fontsize=9)
        else:
            qs, qt = pg.components[q]
            ax.set_title(
                f"q{q}: sys {pg.b_sys.names[qs]} / test {pg.b_test.names[qt]}",
                fontsize=7,
                wrap=True,
            )
    for j in range(n, nrows * cols):
        axes[j // cols][j % cols].axis("off")
    head = f"{title}: " if title else ""
    mode = "agent" if agent is not None else result.mode
    fig.suptitle(f"{head}{mode}, flow {result.flow}, {result.n_cuts} cuts", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, SynthesisError)
