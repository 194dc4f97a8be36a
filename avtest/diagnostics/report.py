"""HTML report of a diagnosis, with the diagnostics graph drawn like Figs. 5.8, 5.12 and 5.15.

Columns are compositions: column ``c`` holds ``C_comp,c+1`` on top (the first component for
``c = 0``) and the next component of the order below it; assumptions are yellow, guarantees
blue; the edges on the traced paths are red; statements checked are outlined green (holds) or
red (fails).
"""

from __future__ import annotations

import html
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


# the drawing's measures in pixels: a monospace character, a row, the gap between columns
_CHAR, _ROW, _GAP, _PAD, _TOP = 7.2, 26.0, 70.0, 5.0, 34.0
_FACE = {"assumption": "#fff2a8", "guarantee": "#cfe3ff"}
_OUTLINE = {True: "#2ca02c", False: "#d62728"}
_RED, _GREY = "#d62728", "#b0b0b0"


def draw_svg(dg: DiagnosticsGraph, d: Diagnosis | None = None) -> str:
    """The diagnostics graph as an SVG string, written directly (no plotting library): the
    columns of :func:`layout`, each vertex a box with its statement (assumptions yellow,
    guarantees blue, outlined green or red where checked), each edge an arrow from the right
    of one box to the left of the next (red on the traced paths, drawn over the grey)."""
    e = html.escape
    pos = layout(dg)
    hot = traced_edges(dg, d) if d is not None else set()
    checks = {c.statement.id: c.holds for c in d.checks} if d is not None else {}
    violated = set(d.violated) if d is not None else set()
    labels = {u: str(dg.vertices[u]) for u in pos}
    widths = {u: len(text) * _CHAR + 2 * _PAD for u, text in labels.items()}
    n_cols = 1 + len(dg.steps)
    column_of = {u: round(x / 3.0) for u, (x, _) in pos.items()}
    col_width = [0.0] * n_cols
    for u, c in column_of.items():
        col_width[c] = max(col_width[c], widths[u])
    left = [10.0]
    for c in range(1, n_cols):
        left.append(left[-1] + col_width[c - 1] + _GAP)
    where = {u: (left[column_of[u]], _TOP + (-y) * _ROW) for u, (_, y) in pos.items()}
    width = left[-1] + col_width[-1] + 10.0
    height = _TOP + max((-y for _, y in pos.values()), default=0.0) * _ROW + _ROW
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0f}" height="{height:.0f}" '
        f'viewBox="0 0 {width:.0f} {height:.0f}" font-family="monospace" font-size="11">',
        "<defs>",
        *(
            f'<marker id="arrow-{name}" viewBox="0 0 10 10" refX="10" refY="5" '
            f'markerWidth="7" markerHeight="7" orient="auto-start-reverse">'
            f'<path d="M0,0 L10,5 L0,10 z" fill="{colour}"/></marker>'
            for name, colour in (("red", _RED), ("grey", _GREY))
        ),
        "</defs>",
    ]
    edges = [(u, v) for u, v in dg.graph.edges if u in where and v in where]
    for red in (False, True):  # the traced paths over the rest
        for u, v in edges:
            if ((u, v) in hot) != red:
                continue
            (x0, y0), (x1, y1) = where[u], where[v]
            colour, name, lw = (_RED, "red", 1.6) if red else (_GREY, "grey", 0.7)
            out.append(
                f'<line x1="{x0 + widths[u]:.1f}" y1="{y0:.1f}" x2="{x1 - 2:.1f}" y2="{y1:.1f}" '
                f'stroke="{colour}" stroke-width="{lw}" marker-end="url(#arrow-{name})"/>'
            )
    for u, (x, y) in where.items():
        vert = dg.vertices[u]
        outline = _RED if u in violated else _OUTLINE.get(checks.get(u), "#777777")
        out.append(
            f'<g><title>{e(u)}</title><rect x="{x:.1f}" y="{y - _ROW / 2 + 3:.1f}" '
            f'width="{widths[u]:.1f}" height="{_ROW - 6:.1f}" rx="4" '
            f'fill="{_FACE.get(vert.kind, "#eeeeee")}" stroke="{outline}" stroke-width="1.2"/>'
            f'<text x="{x + _PAD:.1f}" y="{y + 4:.1f}">{e(labels[u])}</text></g>'
        )
    for c in range(n_cols):
        name = dg.spec.components[0].name if c == 0 else dg.steps[c - 1].result.name
        out.append(f'<text x="{left[c]:.1f}" y="16" font-weight="bold">{e(name)}</text>')
        if c < len(dg.steps) and dg.steps[c].right.all:
            x, y = where[dg.steps[c].right.all[0]]
            label = e(dg.steps[c].right.name)
            out.append(
                f'<text x="{x:.1f}" y="{y - _ROW / 2 - 2:.1f}" font-weight="bold">{label}</text>'
            )
    out.append("</svg>")
    return "\n".join(out)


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
