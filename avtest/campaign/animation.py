"""A run's animation for the report: the road and every actor step by step, in one inline SVG.

Made from the run log's own scene (``/avtest/scene``, :mod:`avtest.logs.foxglove`): the road's
lines as drawn there (width, colour) and each step's boxes (centre, heading, size, colour). The
frames are data in the page and a few lines of script draw the step a slider (or the play
button) picks: no file and no network access is needed to watch it.
"""

from __future__ import annotations

import html
import json
import math

from avtest.logs.foxglove import SCENE_TOPIC
from avtest.logs.mcap_log import RunLog

__all__ = ["animation_html", "ANIMATION_SCRIPT", "scene_frames", "road_polylines"]

MARGIN = 20.0  # metres of road shown around where the actors go
SIZE = 560  # pixels: the drawing's larger side

#: the script the report includes once: draw a frame, play and pause
ANIMATION_SCRIPT = """<script>
window.avtestAnim = window.avtestAnim || {};
function avtestFrame(id, k) {
  const a = window.avtestAnim[id];
  k = Math.max(0, Math.min(a.frames.length - 1, Number(k)));
  document.getElementById(id + "-actors").innerHTML = a.frames[k].map(function (b) {
    return '<g transform="translate(' + b[0] + ',' + b[1] + ') rotate(' + b[4] + ')">' +
      '<rect x="' + (-b[2] / 2) + '" y="' + (-b[3] / 2) + '" width="' + b[2] + '" height="' +
      b[3] + '" fill="' + b[5] + '" stroke="#000" stroke-width="0.15"/></g>';
  }).join("");
  document.getElementById(id + "-slider").value = k;
  document.getElementById(id + "-time").textContent =
    "step " + a.steps[k] + " · " + a.times[k].toFixed(2) + " s";
}
function avtestPlay(id) {
  const a = window.avtestAnim[id];
  const button = document.getElementById(id + "-play");
  if (a.timer) { clearInterval(a.timer); a.timer = null; button.textContent = "▶ play"; return; }
  button.textContent = "❚❚ pause";
  a.timer = setInterval(function () {
    const slider = document.getElementById(id + "-slider");
    const k = Number(slider.value) + 1;
    if (k >= a.frames.length) { clearInterval(a.timer); a.timer = null; button.textContent = "▶ play"; return; }
    avtestFrame(id, k);
  }, 1000 * a.dt);
}
</script>"""


def _hex(colour: dict) -> str:
    return "#{:02x}{:02x}{:02x}".format(*(round(255 * colour[c]) for c in "rgb"))


def scene_frames(log: RunLog) -> tuple[list[dict], list[list[list]], list[int], list[float]]:
    """The road's junction areas and lines and, per step, every actor's box [x, y, length, width, heading in
    degrees (SVG's: clockwise, y down), colour] from the log's scene topic; the steps' numbers
    and times."""
    if SCENE_TOPIC not in log.topics():
        return [], [], [], []
    road: list[dict] = []
    frames, times = [], []
    for message in log.messages(SCENE_TOPIC):
        entities = message.get("entities", [])
        if any(e.get("id") == "road" for e in entities):
            # junction areas (triangle lists) first, so the lanes are drawn over them
            road = [t for e in entities for t in e.get("triangles", [])]
            road += [line for e in entities for line in e.get("lines", [])]
            continue
        boxes = []
        for e in entities:
            for cube in e.get("cubes", []):
                p, q = cube["pose"]["position"], cube["pose"]["orientation"]
                heading = 2 * math.atan2(q["z"], q["w"])
                boxes.append(
                    [
                        round(p["x"], 2),
                        round(-p["y"], 2),  # SVG's y grows downwards
                        cube["size"]["x"],
                        cube["size"]["y"],
                        round(-math.degrees(heading), 1),
                        _hex(cube["color"]),
                    ]
                )
        frames.append(boxes)
        stamp = e["timestamp"] if entities else {"sec": 0, "nsec": 0}
        times.append(stamp["sec"] + stamp["nsec"] / 1e9)
    steps = [s["k"] for s in log.steps][: len(frames)]
    return road, frames, steps, times


def road_polylines(road: list[dict], box: tuple[float, float, float, float]) -> list[str]:
    """The scene's road overlapping ``box`` (x0, y0, x1, y1 in SVG coordinates: y downwards)
    as SVG: each junction area's triangles as filled polygons, each lane, sidewalk
    and crossing as a polyline as wide and coloured as the scene draws it."""
    x0, y0, x1, y1 = box
    out = []
    for shape in road:
        points = [(p["x"], -p["y"]) for p in shape["points"]]
        xs, ys = [x for x, _ in points], [y for _, y in points]
        if not points or max(xs) < x0 or min(xs) > x1 or max(ys) < y0 or min(ys) > y1:
            continue  # wholly outside (a long straight lane may have no point inside)
        colour = _hex(shape["color"])
        if "thickness" not in shape:  # a triangle list: every three points one triangle
            for i in range(0, len(points) - 2, 3):
                corners = " ".join(f"{x:.2f},{y:.2f}" for x, y in points[i : i + 3])
                out.append(
                    f'<polygon points="{corners}" fill="{colour}" stroke="{colour}" '
                    'stroke-width="0.05"/>'
                )
            continue
        coordinates = " ".join(f"{x:.2f},{y:.2f}" for x, y in points)
        out.append(
            f'<polyline points="{coordinates}" fill="none" stroke="{colour}" '
            f'stroke-width="{shape["thickness"]}" stroke-linecap="butt" opacity="0.9"/>'
        )
    return out


def animation_html(log: RunLog, ident: str) -> str:
    """The run's animation (an inline SVG, a slider and a play button), or "" when the log has
    no scene."""
    road, frames, steps, times = scene_frames(log)
    if not frames:
        return ""
    xs = [b[0] for f in frames for b in f]
    ys = [b[1] for f in frames for b in f]
    if not xs:
        return ""
    x0, x1 = min(xs) - MARGIN, max(xs) + MARGIN
    y0, y1 = min(ys) - MARGIN, max(ys) + MARGIN
    scale = SIZE / max(x1 - x0, y1 - y0)
    width, height = round((x1 - x0) * scale), round((y1 - y0) * scale)
    lines = road_polylines(road, (x0, y0, x1, y1))
    data = {
        "frames": frames,
        "steps": steps,
        "times": [round(t, 3) for t in times],
        "dt": (times[-1] - times[0]) / max(len(times) - 1, 1) if len(times) > 1 else 0.25,
    }
    last = len(frames) - 1
    safe = html.escape(ident)
    return (
        f"<div class='anim'><svg id='{safe}' width='{width}' height='{height}' "
        f"viewBox='{x0:.2f} {y0:.2f} {x1 - x0:.2f} {y1 - y0:.2f}' "
        f"style='background:#f6f8fa;border:1px solid #d0d7de'>"
        f"{''.join(lines)}<g id='{safe}-actors'></g></svg><br>"
        f"<button id='{safe}-play' onclick=\"avtestPlay('{safe}')\">▶ play</button> "
        f"<input id='{safe}-slider' type='range' min='0' max='{last}' value='0' "
        f"oninput=\"avtestFrame('{safe}', this.value)\" style='width:{max(width - 200, 120)}px'> "
        f"<span id='{safe}-time'></span></div>"
        f"<script>window.avtestAnim = window.avtestAnim || {{}};"
        f"window.avtestAnim['{safe}'] = {json.dumps(data, separators=(',', ':'))};"
        f"avtestFrame('{safe}', 0);</script>"
    )
