"""HTML report of a diagnosis, with the diagnostics graph drawn like Figs. 5.8, 5.12 and 5.15.

Columns are compositions: column ``c`` holds ``C_comp,c+1`` on top (the first component for
``c = 0``) and the next component of the order below it; assumptions are yellow, guarantees
blue; the edges on the traced paths are red; statements checked are outlined green (holds) or
red (fails).
"""

from __future__ import annotations

import html
import io
import os
from pathlib import Path

import networkx as nx

from avtest.atomic import temporary_path
from avtest.diagnostics.diagnose import Diagnosis
from avtest.diagnostics.graph import DiagnosticsGraph
from avtest.errors import AvtestError


def layout(dg: DiagnosticsGraph) -> dict[str, tuple[float, float]]:
    """Vertex → (x, y): one column per composition step (Def. 5.5), terms stacked downwards."""
    columns: list[tuple[list[str], list[str]]] = []
    first = dg.spec.components[0]
    top = [s.id for s in first.statements]
    for step in dg.steps:
        columns.append((top, step.right.all))
        top = step.result.all
    columns.append((top, []))
    pos: dict[str, tuple[float, float]] = {}
    for x, (upper, lower) in enumerate(columns):
        y = 0.0
        for u in upper:
            pos[u] = (x * 3.0, -y)
            y += 1.0
        y += 0.8
        for u in lower:
            pos[u] = (x * 3.0, -y)
            y += 1.0
    return pos


def traced_edges(dg: DiagnosticsGraph, d: Diagnosis) -> set[tuple[str, str]]:
    """The edges on a path from a component-level term to a traced vertex."""
    out: set[tuple[str, str]] = set()
    for t in d.traced:
        if t not in dg.graph:
            continue
        anc = nx.ancestors(dg.graph, t) | {t}
        out |= {(u, v) for u, v in dg.graph.subgraph(anc).edges}
    return out


def draw_svg(dg: DiagnosticsGraph, d: Diagnosis | None = None) -> str:
    """The diagnostics graph as an SVG string (matplotlib, Agg backend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pos = layout(dg)
    hot = traced_edges(dg, d) if d is not None else set()
    checks = {c.statement.id: c.holds for c in d.checks} if d is not None else {}
    n_cols = 1 + len(dg.steps)
    height = max(-y for _, y in pos.values()) + 1
    fig, ax = plt.subplots(figsize=(2.6 * n_cols + 1, 0.42 * height + 1))
    for u, v in dg.graph.edges:
        if u not in pos or v not in pos:
            continue
        (x0, y0), (x1, y1) = pos[u], pos[v]
        red = (u, v) in hot
        ax.annotate(
            "",
            xy=(x1 - 0.05, y1),
            xytext=(x0 + 1.9, y0),
            arrowprops={
                "arrowstyle": "->",
                "color": "#d62728" if red else "#b0b0b0",
                "lw": 1.6 if red else 0.7,
                "zorder": 2 if red else 1,
            },
        )
    for u, (x, y) in pos.items():
        vert = dg.vertices[u]
        face = "#fff2a8" if vert.kind == "assumption" else "#cfe3ff"
        edge = {True: "#2ca02c", False: "#d62728"}.get(checks.get(u), "#777777")
        if u in (d.violated if d is not None else []):
            edge = "#d62728"
        ax.text(
            x,
            y,
            str(vert),
            fontsize=7,
            va="center",
            ha="left",
            family="monospace",
            bbox={"boxstyle": "round,pad=0.25", "fc": face, "ec": edge, "lw": 1.2},
            zorder=3,
        )
    for c in range(n_cols):
        name = dg.spec.components[0].name if c == 0 else dg.steps[c - 1].result.name
        ax.text(c * 3.0, 1.0, name, fontsize=8, weight="bold")
        if c < len(dg.steps) and dg.steps[c].right.all:
            x, y = pos[dg.steps[c].right.all[0]]
            ax.text(x, y + 0.6, dg.steps[c].right.name, fontsize=8, weight="bold")
    ax.set_xlim(-0.3, 3.0 * n_cols)
    ax.set_ylim(-height, 1.6)
    ax.axis("off")
    buf = io.StringIO()
    with matplotlib.rc_context({"svg.hashsalt": "avtest"}):  # same inputs, same bytes
        fig.savefig(buf, format="svg", bbox_inches="tight", metadata={"Date": None})
    plt.close(fig)
    svg = buf.getvalue()
    return svg[svg.find("<svg") :]


def render_html(dg: DiagnosticsGraph, d: Diagnosis, out: dict) -> str:
    """The report page: verdict, diagnostics map, statements checked, blame, L of K, graph."""
    e = html.escape
    rows = "".join(
        f"<tr class={'ok' if c['holds'] else 'bad'}><td>{e(c['component'])}</td>"
        f"<td>{e(c['kind'])}</td><td><code>{e(c['statement'])}</code></td>"
        f"<td>{e(', '.join(f'{k} = {v}' for k, v in c['values'].items()))}</td>"
        f"<td>{'holds' if c['holds'] else 'VIOLATED'}</td><td>{e(c['why'])}</td></tr>"
        for c in out["checks"]
    )
    maps = "".join(
        f"<li><code>{e(g)}</code>: CM = {{"
        + ", ".join(f"(<code>{e(t)}</code>, {e(c)})" for t, c in pairs)
        + "}</li>"
        for g, pairs in out["maps"].items()
    )
    sc = out["system_contract"]
    status = {
        "diagnosed": "blamed: " + (", ".join(out["blamed"]) or "none found"),
        "no-failure": "no system-level guarantee fails under satisfied assumptions",
        "assumptions-violated": "system-level assumptions violated: "
        + ", ".join(out["failed_assumptions"]),
    }[out["status"]]
    step = "" if out["step"] is None else f", step {out['step']}"
    if out.get("examined") and out.get("monitor_step") is not None:
        step += f" ({out['examined']}; the monitor's failing step: {out['monitor_step']})"
    notes = "".join(f"<li>logged values disagree: {e(n)}</li>" for n in out["notes"])
    return f"""<!doctype html>
<html><head><meta charset="utf-8"><title>diagnosis: {e(out["system"])}</title>
<style>
body {{ font-family: sans-serif; margin: 2em; }}
table {{ border-collapse: collapse; }} td, th {{ border: 1px solid #ccc; padding: 3px 8px; }}
tr.bad td {{ background: #fde0e0; }} tr.ok td {{ background: #e6f6e6; }}
.verdict {{ font-size: 1.3em; font-weight: bold; }}
</style></head><body>
<h1>Diagnosis of {e(out["system"])}</h1>
<p>source: <code>{e(out["source"])}</code>{e(step)}</p>
<p class="verdict">{e(status)}</p>
<p>system-level contract: inputs {e(", ".join(sc["inputs"]))}; outputs {e(", ".join(sc["outputs"]))}<br>
A: <code>{e(", ".join(sc["assumptions"]) or "true")}</code><br>
G: <code>{e(", ".join(sc["guarantees"]) or "true")}</code></p>
<h2>Violated system-level guarantees and their diagnostics map (Eq. 5.2)</h2>
<ul>{maps or "<li>none</li>"}</ul>
<h2>Statements checked (Alg. 5.1): L = {out["checked"]} of K = {out["total"]}</h2>
<table><tr><th>component</th><th>kind</th><th>statement</th><th>values</th><th>truth</th>
<th>why checked</th></tr>{rows}</table>
<ul>{notes}</ul>
<h2>Diagnostics graph (Def. 5.5)</h2>
{draw_svg(dg, d)}
</body></html>
"""


def write_report(dg: DiagnosticsGraph, d: Diagnosis, out: dict, path: str | Path) -> Path:
    """Write the HTML report to a temporary name next to *path*, then rename it."""
    p = Path(path)
    if not p.parent.is_dir():
        raise AvtestError(f"{p}: the folder {p.parent} does not exist")
    if p.is_dir():
        raise AvtestError(f"{p}: is a directory")
    text = render_html(dg, d, out)
    try:
        tmp = temporary_path(p)
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, p)
    except OSError as e:
        _discard(locals().get("tmp"))
        raise AvtestError(f"{p}: cannot write ({e.strerror})") from None
    except BaseException:
        _discard(locals().get("tmp"))
        raise
    return p


def _discard(tmp: Path | None) -> None:
    if tmp is not None:
        tmp.unlink(missing_ok=True)
