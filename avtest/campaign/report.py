"""``report.html``: a table of runs and verdicts; per run a plot and the test structure used."""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path

from avtest.campaign.animation import ANIMATION_SCRIPT, animation_html
from avtest.campaign.figures import actor_tracks, speed_chart_svg, track_map_svg
from avtest.errors import LogError
from avtest.logs.mcap_log import RunLog

__all__ = [
    "write_report",
    "run_figures_html",
    "run_map_png",
    "tester_decisions",
    "search_plot_png",
    "failures_found",
]

_COLOURS = {
    "pass": "#1a7f37",
    "fail": "#cf222e",
    "inconclusive": "#9a6700",
    "error": "#6e7781",
    "invalid": "#6e7781",
}


def run_map_png(log: RunLog) -> bytes | None:
    """The network drawing with the positions over time of the SUT and of every tester.

    None when the log has no network or no x/y positions (e.g. a run that failed at once).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from avtest.sim.networks import draw_network

    meta = log.meta or {}
    network = meta.get("network_file") or meta.get("network")  # a user's own network: its file
    steps = log.steps
    tracks = actor_tracks(log)
    if not network or not tracks:
        return None
    fig, ax = plt.subplots(figsize=(7, 5))
    try:
        draw_network(ax, network, labels=False)
        colours = ["#0969da", "#cf222e", "#bf8700", "#8250df", "#1a7f37", "#e16f24"]
        xs = [p[0] for t in tracks.values() for p in t]
        ys = [p[1] for t in tracks.values() for p in t]
        last = max(p[2] for t in tracks.values() for p in t) or 1
        for i, (name, track) in enumerate(tracks.items()):
            c = colours[i % len(colours)]
            ax.plot([p[0] for p in track], [p[1] for p in track], color=c, lw=1, alpha=0.5)
            ax.scatter(
                [p[0] for p in track],
                [p[1] for p in track],
                c=[p[2] / last for p in track],
                cmap="viridis",
                s=9,
                zorder=7,
                edgecolors=c,
                linewidths=0.6,
            )
            ax.annotate(name, track[-1][:2], color=c, fontsize=8, zorder=8)
        if any("closures" in s for s in steps):  # route tests: closures and the SUT's path
            from avtest.sim.networks import draw_route_overlay

            draw_route_overlay(ax, network, steps)
        margin = 12.0
        ax.set_xlim(min(xs) - margin, max(xs) + margin)
        ax.set_ylim(min(ys) - margin, max(ys) + margin)
        ax.set_aspect("equal")
        name = meta.get("network", network)
        ax.set_title(f"{name}: positions over time (dark: early, light: late)", fontsize=9)
        fig.subplots_adjust(left=0.1, right=0.98, top=0.94, bottom=0.08)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=90)
    finally:
        plt.close(fig)
    return buf.getvalue()


def run_figures_html(log: RunLog) -> str:
    """A run's figures for the report: the position and speed chart and the map of the actors'
    positions, as inline SVG (:mod:`avtest.campaign.figures`). A route test's map (closed roads
    and the path driven) and a log without a scene keep the network drawing (a PNG)."""
    out = []
    chart = speed_chart_svg(log)
    if chart is not None:
        out.append(chart)
    where = None if any("closures" in s for s in log.steps) else track_map_svg(log)
    if where is not None:
        out.append(where)
    else:
        png = run_map_png(log)
        if png is not None:
            data = base64.b64encode(png).decode()
            out.append(f"<img alt='positions on the network' src='data:image/png;base64,{data}'>")
    return "".join(out)


def tester_decisions(log: RunLog) -> list[tuple[int, str, object, object]]:
    """(step, tester, commanded, state) wherever a tester's commanded state changed."""
    out = []
    previous: dict[str, object] = {}
    for s in log.steps:
        for name, t in s.get("testers", {}).items():
            if not isinstance(t, dict) or "commanded" not in t:
                continue
            cmd = t["commanded"]
            if previous.get(name, object()) != cmd:
                out.append((s["k"], name, cmd, t.get("state")))
                previous[name] = cmd
    return out


def readable(value: object) -> str:
    """A tester's command or state as a person reads it: a cell ``{"state": "conflict", "k": 2,
    …}`` as "conflict (round 2)", a mapping as "key value, …", a list joined; else as it is."""
    if isinstance(value, dict):
        if "state" in value:
            k = value.get("k")
            return str(value["state"]) + (f" (round {k})" if k else "")
        return ", ".join(f"{key} {readable(v)}" for key, v in value.items())
    if isinstance(value, (list, tuple)):
        return ", ".join(readable(v) for v in value)
    if value is None:
        return "–"
    return str(value)


def _decisions_html(log: RunLog) -> str:
    rows = tester_decisions(log)
    if not rows:
        return ""
    strategy = (log.meta or {}).get("strategy")
    name = strategy.get("name") if isinstance(strategy, dict) else strategy
    head = f"<p><b>Tester strategy</b>: {html.escape(str(name))}</p>" if name else ""
    cells = "".join(
        f"<tr><td>{k}</td><td>{html.escape(str(t))}</td><td>{html.escape(readable(c))}</td>"
        f"<td>{html.escape(readable(st))}</td></tr>"
        for k, t, c, st in rows[:60]
    )
    return (
        f"{head}<table><tr><th>step</th><th>tester</th><th>commanded</th><th>state</th></tr>"
        f"{cells}</table>"
    )


def _overview_html(summary: dict) -> str:
    """Verdict counts per test, and the time spent per phase over the campaign."""
    tests: dict[str, dict[str, int]] = {}
    phases = {"synthesis": 0.0, "simulation": 0.0, "judging": 0.0, "diagnosis": 0.0}
    for r in summary["runs"]:
        row = tests.setdefault(r["test"], {})
        row[r["verdict"]] = row.get(r["verdict"], 0) + 1
        for p, v in (r.get("times") or {}).items():
            phases[p] = phases.get(p, 0.0) + v
    verdicts = ("pass", "fail", "inconclusive", "error", "invalid")
    head = "".join(f"<th>{v}</th>" for v in verdicts)
    body = "".join(
        f"<tr><td>{html.escape(t)}</td>"
        + "".join(f"<td>{c.get(v, 0) or ''}</td>" for v in verdicts)
        + "</tr>"
        for t, c in tests.items()
    )
    total = sum(phases.values()) or 1.0
    times = "".join(
        f"<tr><td>{p}</td><td>{v:.2f} s</td><td>{100 * v / total:.0f} %</td></tr>"
        for p, v in phases.items()
    )
    return (
        f"<h2>Overview</h2><table><tr><th>test</th>{head}</tr>{body}</table>"
        f"<p>Time per phase (all runs; strategy synthesis as reported by the case, the online "
        f"search is part of the simulation):</p><table>{times}</table>"
    )


def failures_found(search: dict) -> str:
    """``3 failing runs, the first at run 9`` (or ``no failing run``)."""
    failures = search["failures"]
    if not failures:
        return "no failing run"
    return (
        f"{len(failures)} failing run{'s' * (len(failures) != 1)}, the first at run "
        f"{search['first_failure']}"
    )


def search_plot_png(search: dict) -> bytes:
    """The search at a glance: the objective of each run in order (verdict colours, the best so
    far as a line) and the searched parameters' plane (the first two), each run a dot."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ev = search["evaluations"]
    names = list(search["parameters"])
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    a, b = axes
    minimise = search["objective"] == "robustness"
    best, line = None, []
    for e in ev:
        v = e["value"]
        if v is not None and (best is None or (v < best if minimise else v > best)):
            best = v
        line.append(best)
        if v is not None:
            a.scatter(e["n"], v, color=_COLOURS.get(e["verdict"], "#000"), s=18, zorder=3)
    a.step([e["n"] for e in ev], line, where="post", color="#6e7781", linewidth=1)
    if minimise:
        a.axhline(0.0, color="#cf222e", linewidth=0.8, linestyle="--")
    a.set_xlabel("run")
    a.set_ylabel(search["objective"] + (" (m)" if minimise else ""))
    a.set_title(f"{search['method']}: the best so far (line)", fontsize=9)
    x = [e["params"][names[0]] for e in ev]
    y = [e["params"][names[1]] if len(names) > 1 else 0.0 for e in ev]
    colours = [_COLOURS.get(e["verdict"], "#000") for e in ev]
    b.scatter(x, y, c=colours, s=18)
    for e, xi, yi in zip(ev, x, y, strict=True):
        b.annotate(str(e["n"]), (xi, yi), fontsize=6, xytext=(2, 2), textcoords="offset points")
    lo, hi = search["parameters"][names[0]]
    b.set_xlim(lo - 0.03 * (hi - lo), hi + 0.03 * (hi - lo))  # the box, dots on its edges seen
    b.set_xlabel(names[0])
    if len(names) > 1:
        lo, hi = search["parameters"][names[1]]
        b.set_ylim(lo - 0.03 * (hi - lo), hi + 0.03 * (hi - lo))
        b.set_ylabel(names[1])
    b.set_title("runs in the parameter space (red: fail)", fontsize=9)
    fig.subplots_adjust(left=0.07, right=0.98, top=0.9, bottom=0.15, wspace=0.25)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return buf.getvalue()


def _search_html(summary: dict) -> str:
    """The search's plot, its hardest runs and every failure it found."""
    search = summary.get("search")
    if not search or not search.get("evaluations"):
        return ""
    png = base64.b64encode(search_plot_png(search)).decode()
    ev = {e["n"]: e for e in search["evaluations"]}

    def row(n: int) -> str:
        e = ev[n]
        params = ", ".join(f"{k} = {v}" for k, v in e["params"].items())
        colour = _COLOURS.get(e["verdict"], "#000")
        return (
            f"<tr><td><a href='#run{n - 1}'>{n}</a></td><td>{html.escape(params)}</td>"
            f"<td>{e['value']}</td><td style='color:{colour}'>{e['verdict']}</td></tr>"
        )

    head = "<tr><th>run</th><th>parameters</th><th>objective</th><th>verdict</th></tr>"
    failures = search["failures"]
    found = failures_found(search)
    out = (
        f"<h2>Search</h2><p>{html.escape(search['method'])}, {search['budget']} runs in batches "
        f"of {search['batch']}, seed {search['seed']}, objective {search['objective']} "
        f"({'lower' if search['objective'] == 'robustness' else 'higher'} is harder): "
        f"{found}.</p><img alt='the search' src='data:image/png;base64,{png}'>"
        f"<p>Hardest runs:</p><table>{head}{''.join(row(n) for n in search['hardest'])}</table>"
    )
    if failures:
        out += f"<p>Failures:</p><table>{head}{''.join(row(n) for n in failures)}</table>"
    return out


def _coverage_html(summary: dict) -> str:
    """Unit test → the passing runs that established it (with their system under test), or
    not observed; a run's pass establishes its units only where the thesis's conditions hold
    (:func:`avtest.campaign.cover.campaign_coverage`)."""
    coverage = summary.get("coverage")
    if not coverage or not coverage.get("units"):
        return ""
    rows = []
    for u in coverage["units"]:
        by = u["established_by"]
        if by:
            cell = "; ".join(
                html.escape(
                    f"{b['test']} (seed {b['seed']}, {b.get('sut', '')}"
                    + (f" +{','.join(b['faults'])}" if b.get("faults") else "")
                    + ")"
                )
                for b in by
            )
        else:
            held = ", ".join(
                sorted({html.escape(f"{h['test']}: {h['verdict']}") for h in u["runs"]})
            )
            cell = "<b style='color:#9a6700'>not observed</b>" + (
                f" (runs: {held})" if held else ""
            )
        rows.append(
            f"<tr><td>{html.escape(u['id'])}</td><td>{html.escape(u['arena'])}</td><td>{cell}</td></tr>"
        )
    missing = coverage.get("unobserved", [])
    line = (
        f"{len(coverage['units']) - len(missing)} of {len(coverage['units'])} unit tests "
        "established by a passing run"
        + (f"; not observed: {html.escape(', '.join(missing))}" if missing else "")
    )
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in coverage.get("notes", []))
    return (
        f"<h2>Coverage</h2><p>{line}.</p><table><tr><th>unit test</th><th>arena</th>"
        f"<th>established by</th></tr>{''.join(rows)}</table>"
        + (f"<ul>{notes}</ul>" if notes else "")
    )


def _blamed(r: dict) -> str:
    d = r.get("diagnosis")
    if not d or "error" in d:
        return "–"
    return html.escape(", ".join(d.get("blamed") or []) or "none")


def _notes_html(summary: dict) -> str:
    """The simulator (when not SUMO) and the notes of a run mode (``avtest quick``'s)."""
    sim = summary.get("simulator")
    head = f"<p>Simulated in <b>{html.escape(sim)}</b>.</p>" if sim else ""
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in summary.get("notes", []))
    return head + (f"<p>Notes:</p><ul>{notes}</ul>" if notes else "")


def _scenario_html(run: dict) -> str:
    """The scenario parameters the run's seed sampled (or the campaign fixed)."""
    scenario = run.get("scenario")
    if not scenario:
        return ""
    items = ", ".join(f"{html.escape(k)} = {html.escape(str(v))}" for k, v in scenario.items())
    return f"<p><b>Scenario</b>: {items}</p>"


def write_report(summary: dict, folder: Path) -> Path:
    """Write report.html into the results folder (logs are read back from runs/)."""
    rows = []
    details = []
    for i, r in enumerate(summary["runs"]):
        colour = _COLOURS.get(r["verdict"], "#000")
        log_cell = (
            f"<a href='{html.escape(r['log'])}'>{html.escape(r['log'])}</a>" if r["log"] else "–"
        )
        faults = ", ".join(r["faults"]) or "none"
        rows.append(
            f"<tr><td><a href='#run{i}'>{i}</a></td><td>{html.escape(r['test'])}</td><td>{r['seed']}</td>"
            f"<td>{html.escape(r['sut'])}</td><td>{html.escape(faults)}</td>"
            f"<td style='color:{colour};font-weight:bold'>{r['verdict']}</td>"
            f"<td>{html.escape(r['reason'])}</td><td>{_blamed(r)}</td><td>{log_cell}</td></tr>"
        )
        img = ""
        if r["log"]:
            try:
                log = RunLog.open(folder / r["log"])
                img = animation_html(log, f"anim{i}") + run_figures_html(log) + _decisions_html(log)
            except (LogError, KeyError, ValueError):
                img = "<p>(no plot: the log has no steps)</p>"
        structure = ""
        if r.get("objective"):
            structure = (
                "<table class='c'><tr><th></th><th>assume</th><th>guarantee</th></tr>"
                f"<tr><th>objective</th><td>{html.escape(r['objective']['assume'])}</td><td>{html.escape(r['objective']['guarantee'])}</td></tr>"
                f"<tr><th>system</th><td>{html.escape(r['system']['assume'])}</td><td>{html.escape(r['system']['guarantee'])}</td></tr></table>"
            )
        monitors = "".join(
            f"<li>{'✔' if m['holds'] else '✘'} {m['role']}: <code>{html.escape(m['formula'])}</code>"
            + ("" if m["holds"] else f" (fails at step {m['step']})")
            + "</li>"
            for m in r.get("monitors", [])
        )
        diag = ""
        d = r.get("diagnosis")
        if d and "error" in d:
            diag = f"<p><b>Diagnosis</b> not possible: {html.escape(d['error'])}</p>"
        elif d:
            blamed = ", ".join(d.get("blamed") or []) or "no component"
            violated = ", ".join(d.get("violated") or [])
            steps = f"at step {d.get('step')}"
            if d.get("monitor_step") is not None:
                steps += (
                    f" ({d.get('examined', '')}; the monitor found the run's guarantee failing "
                    f"at step {d['monitor_step']})"
                )
            diag = (
                f"<p><b>Diagnosis</b> (Chapter 5): {html.escape(blamed)} to blame for "
                f"<code>{html.escape(violated)}</code> {steps}, "
                f"{d.get('checked')} of {d.get('total')} statements checked "
                f"(<a href='{html.escape(d['report'])}'>diagnosis report</a>)</p>"
            )
        details.append(
            f"<h2 id='run{i}'>Run {i}: {html.escape(r['test'])}, seed {r['seed']}, "
            + (f"at {html.escape(r['place'])}, " if r.get("place") else "")
            + f"<span style='color:{colour}'>{r['verdict']}</span></h2>"
            f"<p>{html.escape(r['reason'])}</p>{_scenario_html(r)}{diag}{img}{structure}"
            f"<ul>{monitors}</ul>"
        )
    counts = ", ".join(f"{v}: {n}" for v, n in summary["counts"].items() if n)
    overview = _overview_html(summary)
    page = f"""<!doctype html><html><head><meta charset="utf-8">
<title>avtest: {html.escape(summary["campaign"])}</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:70em}} table{{border-collapse:collapse}}
td,th{{border:1px solid #d0d7de;padding:.3em .6em;vertical-align:top}} table.c td{{font-family:monospace;font-size:90%}}
code{{font-size:90%}}</style>{ANIMATION_SCRIPT}</head><body>
<h1>Campaign {html.escape(summary["campaign"])}</h1><p>{html.escape(counts)}</p>{overview}
{_search_html(summary)}
{_coverage_html(summary)}
{_notes_html(summary)}
<table><tr><th>#</th><th>test</th><th>seed</th><th>system under test</th><th>faults</th><th>verdict</th><th>reason</th><th>blamed</th><th>log</th></tr>
{"".join(rows)}</table>
{"".join(details)}
</body></html>
"""
    out = folder / "report.html"
    out.write_text(page)
    return out
