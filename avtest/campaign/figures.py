"""A run's two report figures as inline SVG, written directly from its log (no plotting library).

* :func:`speed_chart_svg`: the position and the speed of the system under test over time, with
  the steps where a tester changed what it does dashed red and the crossing (where the case has
  one) as a grey line;
* :func:`track_map_svg`: the road as the log's scene draws it (:mod:`avtest.logs.foxglove`) with
  every actor's positions over time, dark early and light late.

Rendering them with matplotlib cost 0.6 s per run, most of a run's time in a campaign (a SUMO
run simulates in 0.05–0.3 s); written as SVG text they take milliseconds, so the report makes
them itself and the workers only simulate.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence

from avtest.campaign.animation import road_polylines, scene_frames
from avtest.logs.mcap_log import RunLog

__all__ = ["speed_chart_svg", "track_map_svg", "actor_tracks", "nice_ticks", "tester_changes"]

_BLUE, _PURPLE, _RED, _GREY = "#0969da", "#8250df", "#cf222e", "#6e7781"
_TRACK_COLOURS = ["#0969da", "#cf222e", "#bf8700", "#8250df", "#1a7f37", "#e16f24"]
# viridis at 0, ¼, ½, ¾, 1: early positions dark, late ones light
_RAMP = [(68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)]


def nice_ticks(low: float, high: float, count: int = 5) -> list[float]:
    """About ``count`` round tick values (1, 2 or 5 times a power of ten apart) within
    [low, high]: the smallest such step at least (high − low) / count, or a finer one where
    that step puts fewer than two ticks in the range."""
    if not (math.isfinite(low) and math.isfinite(high)):
        return []
    if high <= low:
        return [low]
    raw = (high - low) / max(count, 1)
    mantissa, power = 1, 10.0 ** math.floor(math.log10(raw))
    while mantissa * power < raw:
        mantissa, power = {1: (2, power), 2: (5, power), 5: (1, power * 10)}[mantissa]
    for _ in range(4):  # finer steps (5 → 2 → 1 → 0.5 …) until two ticks fit
        step = mantissa * power
        first, last = math.ceil(low / step - 1e-9), math.floor(high / step + 1e-9)
        if last > first:
            return [round(i * step, 10) for i in range(first, last + 1)]
        mantissa, power = {5: (2, power), 2: (1, power), 1: (5, power / 10)}[mantissa]
    return [low]


def _label(x: float) -> str:
    return f"{x:g}"


def tester_changes(steps: Sequence[dict]) -> list[float]:
    """The times at which some tester's state differs from the step before."""

    def state(s: dict) -> tuple:
        testers = s.get("testers", {})
        return tuple(sorted((k, v.get("state")) for k, v in testers.items() if isinstance(v, dict)))

    return [s["time"] for prev, s in zip(steps, steps[1:]) if state(prev) != state(s)]


def _panel(
    top: float,
    height: float,
    times: list[float],
    values: list[float],
    colour: str,
    ylabel: str,
    box: tuple[float, float, float],
    marks: list[float],
    level: tuple[float, str] | None = None,
    xticks: bool = False,
) -> list[str]:
    """One chart of the figure: axes, ticks, the line, the marks and the level line."""
    left, width, _ = box
    t0, t1 = times[0], times[-1]
    lo, hi = min(values), max(values)
    if level is not None:
        lo, hi = min(lo, level[0]), max(hi, level[0])
    if hi - lo < 1e-9:
        lo, hi = lo - 1.0, hi + 1.0
    pad = 0.05 * (hi - lo)
    lo, hi = lo - pad, hi + pad
    span_t = (t1 - t0) or 1.0

    def x_of(t: float) -> float:
        return left + (t - t0) / span_t * width

    def y_of(v: float) -> float:
        return top + (hi - v) / (hi - lo) * height

    out = [
        f'<rect x="{left}" y="{top}" width="{width}" height="{height}" fill="none" '
        f'stroke="#57606a" stroke-width="0.8"/>'
    ]
    for v in nice_ticks(lo, hi, 4):
        y = y_of(v)
        out.append(
            f'<line x1="{left - 4}" y1="{y:.1f}" x2="{left}" y2="{y:.1f}" stroke="#57606a"/>'
            f'<text x="{left - 6}" y="{y + 3.5:.1f}" text-anchor="end">{_label(v)}</text>'
        )
    if xticks:
        for t in nice_ticks(t0, t1, 6):
            x = x_of(t)
            bottom = top + height
            out.append(
                f'<line x1="{x:.1f}" y1="{bottom}" x2="{x:.1f}" y2="{bottom + 4}" '
                f'stroke="#57606a"/><text x="{x:.1f}" y="{bottom + 16}" '
                f'text-anchor="middle">{_label(t)}</text>'
            )
    out.append(
        f'<text transform="translate({left - 42},{top + height / 2:.1f}) rotate(-90)" '
        f'text-anchor="middle">{html.escape(ylabel)}</text>'
    )
    if level is not None:
        y = y_of(level[0])
        out.append(
            f'<line x1="{left}" y1="{y:.1f}" x2="{left + width}" y2="{y:.1f}" stroke="{_GREY}" '
            f'stroke-width="0.8"/><text x="{left + 4}" y="{y - 3:.1f}" fill="{_GREY}">'
            f"{html.escape(level[1])}</text>"
        )
    for t in marks:
        x = x_of(t)
        out.append(
            f'<line x1="{x:.1f}" y1="{top}" x2="{x:.1f}" y2="{top + height}" stroke="{_RED}" '
            f'stroke-dasharray="4 3"/>'
        )
    points = " ".join(f"{x_of(t):.1f},{y_of(v):.1f}" for t, v in zip(times, values))
    out.append(f'<polyline points="{points}" fill="none" stroke="{colour}" stroke-width="1.5"/>')
    return out


def speed_chart_svg(log: RunLog) -> str | None:
    """Position and speed of the system under test over time, the tester's actions marked;
    None when the log has no steps."""
    steps = log.steps
    if not steps:
        return None
    times = [float(s["time"]) for s in steps]
    if len(times) == 1:
        times = [times[0], times[0] + 1e-3]
        steps = [steps[0], steps[0]]
    position = [float(s["sut"].get("position", 0.0)) for s in steps]
    speed = [float(s["sut"].get("speed", 0.0)) for s in steps]
    marks = tester_changes(steps)
    crossing = (log.meta or {}).get("crossing_position")
    level = (float(crossing), "crossing") if crossing else None
    width, height, left = 640, 330, 62
    box = (left, width - left - 14, 0.0)
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
        f'viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="11" '
        f'role="img"><title>positions and speeds</title>'
    ]
    out += _panel(12, 128, times, position, _BLUE, "position (m)", box, marks, level)
    out += _panel(156, 128, times, speed, _PURPLE, "speed (m/s)", box, marks, xticks=True)
    out.append(
        f'<text x="{left + box[1] / 2}" y="{height - 8}" text-anchor="middle">time (s)</text>'
    )
    if marks:
        x = left + (marks[0] - times[0]) / ((times[-1] - times[0]) or 1.0) * box[1]
        out.append(f'<text x="{x + 4:.1f}" y="134" fill="{_RED}">tester acts</text>')
    out.append("</svg>")
    return "".join(out)


def _ramp(f: float) -> str:
    """The colour of a fraction in [0, 1] of the run (viridis, interpolated)."""
    f = min(max(f, 0.0), 1.0) * (len(_RAMP) - 1)
    i = min(int(f), len(_RAMP) - 2)
    a, b = _RAMP[i], _RAMP[i + 1]
    w = f - i
    return "#{:02x}{:02x}{:02x}".format(*(round(x + (y - x) * w) for x, y in zip(a, b)))


def actor_tracks(log: RunLog) -> dict[str, list[tuple[float, float, int]]]:
    """Each actor's logged positions (x, y, step), the system under test as ``SUT``."""
    tracks: dict[str, list[tuple[float, float, int]]] = {}
    for s in log.steps:
        sut = s.get("sut", {})
        if "x" in sut and "y" in sut:
            tracks.setdefault("SUT", []).append((sut["x"], sut["y"], s["k"]))
        for name, t in s.get("testers", {}).items():
            if isinstance(t, dict) and "x" in t and "y" in t:
                tracks.setdefault(name, []).append((t["x"], t["y"], s["k"]))
    return tracks


def track_map_svg(log: RunLog, margin: float = 12.0) -> str | None:
    """The road (from the log's scene) with the positions over time of the system under test
    and of every tester; None when the log has no road or no x/y positions."""
    road, _, _, _ = scene_frames(log)
    tracks = actor_tracks(log)
    if not road or not tracks:
        return None
    xs = [p[0] for t in tracks.values() for p in t]
    ys = [-p[1] for t in tracks.values() for p in t]  # SVG's y grows downwards
    x0, x1 = min(xs) - margin, max(xs) + margin
    y0, y1 = min(ys) - margin, max(ys) + margin
    scale = 560 / max(x1 - x0, y1 - y0)
    width, height = round((x1 - x0) * scale), round((y1 - y0) * scale)
    last = max(p[2] for t in tracks.values() for p in t) or 1
    font = 11 / scale
    meta = log.meta or {}
    where = meta.get("network") or meta.get("env") or "road"  # highway-env: its environment
    title = f"{where}: positions over time (dark: early, light: late)"
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height + 18}" '
        f'viewBox="{x0:.2f} {y0 - 18 / scale:.2f} {x1 - x0:.2f} {y1 - y0 + 18 / scale:.2f}" '
        f'font-family="sans-serif" font-size="{font:.2f}" role="img">'
        f"<title>{html.escape(title)}</title>",
        f'<rect x="{x0:.2f}" y="{y0:.2f}" width="{x1 - x0:.2f}" height="{y1 - y0:.2f}" '
        f'fill="#f6f8fa"/>',
        *road_polylines(road, (x0, y0, x1, y1)),
    ]
    dot = 2.6 / scale
    for i, (name, track) in enumerate(tracks.items()):
        colour = _TRACK_COLOURS[i % len(_TRACK_COLOURS)]
        points = " ".join(f"{x:.2f},{-y:.2f}" for x, y, _ in track)
        out.append(
            f'<polyline points="{points}" fill="none" stroke="{colour}" '
            f'stroke-width="{1.2 / scale:.3f}" opacity="0.6"/>'
        )
        out += [
            f'<circle cx="{x:.2f}" cy="{-y:.2f}" r="{dot:.3f}" fill="{_ramp(k / last)}" '
            f'stroke="{colour}" stroke-width="{0.6 / scale:.3f}"/>'
            for x, y, k in track
        ]
        x, y, _ = track[-1]
        out.append(
            f'<text x="{x + dot * 2:.2f}" y="{-y:.2f}" fill="{colour}">{html.escape(name)}</text>'
        )
    out.append(
        f'<text x="{x0 + 4 / scale:.2f}" y="{y0 - 5 / scale:.2f}">{html.escape(title)}</text>'
    )
    out.append("</svg>")
    return "".join(out)
