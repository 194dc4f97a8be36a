"""Pictures of synthesized tests on grid worlds: labels, obstacles and cuts per history variable.

One panel per history variable q with restrictions (as Figs. 4.8, 4.9, 4.12): walls dark, start
and goal cells coloured, static obstacles as yellow bars, the reactive restrictions C(q) as red
bars on the side of the cell the blocked move leaves from, with an arrow for its direction.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from avtest.atomic import temporary_path
from avtest.errors import SynthesisError
from avtest.synthesis.product import ProductGraphs
from avtest.synthesis.transition_system import parse_cell


def _draw_grid(ax, pg: ProductGraphs) -> None:
    from matplotlib.patches import Rectangle

    ts = pg.ts
    rows = ts.grid or ()
    goals = set(ts.goals)
    for r, row in enumerate(rows):
        for c, ch in enumerate(row):
            name = f"{r},{c}"
            color = "#ffffff"
            if ch == "#":
                color = "#555555"
            elif name == ts.initial:
                color = "#f4c2f4"
            elif name in goals:
                color = "#fff2a8"
            elif ts.label(name):
                color = "#cfe3ff"
            ax.add_patch(Rectangle((c, -r - 1), 1, 1, facecolor=color, edgecolor="#999999"))
            if ch == "#":
                continue
            text = []
            if name == ts.initial:
                text.append("S")
            props = sorted(ts.label(name) - {"goal"})
            if name in goals:
                text.append("T")
            text += props
            if text:
                ax.text(c + 0.5, -r - 0.5, "\n".join(text), ha="center", va="center", fontsize=8)
    ax.set_xlim(-0.1, max(len(r) for r in rows) + 0.1)
    ax.set_ylim(-len(rows) - 0.1, 0.1)
    ax.set_aspect("equal")
    ax.axis("off")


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


def plot_result(pg: ProductGraphs, result, path: str | Path, title: str = "") -> None:
    """Draw the test of a FlowResult on its grid; written atomically (temp file, then rename)."""
    if pg.ts.grid is None:
        raise SynthesisError("--plot needs a grid-world problem (the system has no grid layout)")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    static = set(result.static_obstacles)
    panels = [(q, [t for t in ts if t not in static]) for q, ts in result.reactive_map.items()]
    panels = [(q, ts) for q, ts in panels if ts]
    if not panels:
        panels = [(None, [])]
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
        _draw_grid(ax, pg)
        for a, b in sorted(static):
            _draw_cut(ax, a, b, "#e0b000")
        for a, b in cuts:
            _draw_cut(ax, a, b, "#d62728")
        if q is None:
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
    fig.suptitle(f"{head}{result.mode}, flow {result.flow}, {result.n_cuts} cuts", fontsize=10)
    fig.tight_layout()
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        plt.close(fig)
        raise SynthesisError(f"--plot: directory {str(directory)!r} does not exist")
    tmp = temporary_path(path)
    try:
        fig.savefig(tmp, format=fmt, dpi=120)
        os.replace(tmp, path)
    except ValueError as e:
        raise SynthesisError(f"--plot: cannot write {fmt!r} images ({e})") from None
    finally:
        plt.close(fig)
        tmp.unlink(missing_ok=True)
        if os.path.exists(tmp):
            os.unlink(tmp)
