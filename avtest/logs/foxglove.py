"""Foxglove's well-known message types in a run log: the road and the actors as a 3D scene.

A run log carries, besides avtest's own topics (:mod:`avtest.logs.schemas`), three topics that
Foxglove draws and plots without configuration (JSON encoding, Foxglove's schema names):

* ``/avtest/scene`` (``foxglove.SceneUpdate``): at time 0 the road (entity ``road``: every
  lane as a line as wide as the lane, sidewalks in green, crossings striped, junction areas as
  grey triangles), then every discrete step every actor as a box of its size and heading (the
  system under test blue, tester cars red, pedestrians orange), with its name above it;
* ``/avtest/tf`` (``foxglove.FrameTransform``): the frame ``sut`` of the system's car within
  the fixed frame ``map``, every step (follow it in the 3D panel);
* ``/avtest/truth`` (``avtest.Truth``): the propositions the monitors judge, every step, as
  numbers (a Boolean or a number as itself, a named value ``var=value`` as 1 or 0), for
  Foxglove's plot panel.

The message dicts follow Foxglove's published schemas field for field (every field present, as
they require); the channel schemas are written here in avtest's words
(:func:`scene_update_schema`, :func:`frame_transform_schema`).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import orjson

__all__ = [
    "SCENE_TOPIC",
    "TF_TOPIC",
    "TRUTH_TOPIC",
    "Actor",
    "road_update",
    "actors_update",
    "actors_update_bytes",
    "frame_transform",
    "frame_transform_bytes",
    "scene_bytes",
    "truth",
    "stamp",
    "scene_update_schema",
    "frame_transform_schema",
    "truth_schema",
]

SCENE_TOPIC = "/avtest/scene"
TF_TOPIC = "/avtest/tf"
TRUTH_TOPIC = "/avtest/truth"
MAP_FRAME = "map"
SUT_FRAME = "sut"

Point = tuple[float, float]

# RGBA by what a thing is
COLOURS = {
    "sut": (0.13, 0.4, 0.85, 0.95),
    "car": (0.85, 0.2, 0.2, 0.95),
    "pedestrian": (0.95, 0.55, 0.1, 0.95),
    "lane": (0.35, 0.35, 0.38, 1.0),
    "sidewalk": (0.45, 0.7, 0.45, 1.0),
    "crossing": (0.95, 0.95, 0.95, 1.0),
    "junction": (0.5, 0.5, 0.52, 1.0),
    "text": (1.0, 1.0, 1.0, 1.0),
}
# length, width, height of an actor's box (metres)
SIZES = {"sut": (5.0, 1.8, 1.5), "car": (5.0, 1.8, 1.5), "pedestrian": (0.5, 0.5, 1.7)}


class Actor:
    """One actor at one step: its name, kind (``sut``, ``car``, ``pedestrian``), where its
    reference point is (SUMO: a vehicle's front bumper, a pedestrian's centre) and its heading
    (radians, counter-clockwise from +x)."""

    __slots__ = ("name", "kind", "x", "y", "heading")

    def __init__(self, name: str, kind: str, x: float, y: float, heading: float):
        self.name, self.kind, self.x, self.y, self.heading = name, kind, x, y, heading


def stamp(seconds: float) -> dict[str, int]:
    """A Foxglove time: whole seconds and nanoseconds."""
    ns = int(round(seconds * 1e9))
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


_ZERO = {"sec": 0, "nsec": 0}


def _colour(kind: str) -> dict[str, float]:
    r, g, b, a = COLOURS[kind]
    return {"r": r, "g": g, "b": b, "a": a}


def _pose(x: float = 0.0, y: float = 0.0, z: float = 0.0, heading: float = 0.0) -> dict:
    """A pose turned ``heading`` radians about the vertical axis."""
    return {
        "position": {"x": x, "y": y, "z": z},
        "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(heading / 2), "w": math.cos(heading / 2)},
    }


def _entity(ident: str, time: dict, **primitives: list) -> dict[str, Any]:
    """A scene entity in the fixed frame with the given primitives (the rest empty)."""
    entity: dict[str, Any] = {
        "timestamp": time,
        "frame_id": MAP_FRAME,
        "id": ident,
        "lifetime": _ZERO,
        "frame_locked": False,
        "metadata": [],
    }
    for kind in (
        "arrows",
        "cubes",
        "spheres",
        "cylinders",
        "lines",
        "triangles",
        "texts",
        "models",
    ):
        entity[kind] = primitives.get(kind, [])
    return entity


def _line(points: Sequence[Point], width: float, kind: str, z: float) -> dict[str, Any]:
    return {
        "type": 0,  # LINE_STRIP
        "pose": _pose(),
        "thickness": width,
        "scale_invariant": False,
        "points": [{"x": x, "y": y, "z": z} for x, y in points],
        "color": _colour(kind),
        "colors": [],
        "indices": [],
    }


def _fan(polygon: Sequence[Point], kind: str) -> dict[str, Any]:
    """A polygon as a triangle fan from its first point (junction areas: near convex)."""
    points = []
    for a, b in zip(polygon[1:], polygon[2:]):
        points += [polygon[0], a, b]
    return {
        "pose": _pose(),
        "points": [{"x": x, "y": y, "z": 0.0} for x, y in points],
        "color": _colour(kind),
        "colors": [],
        "indices": [],
    }


def road_update(
    lanes: Iterable[tuple[Sequence[Point], float, str]], areas: Iterable[Sequence[Point]] = ()
) -> dict[str, Any]:
    """The road as one scene entity (``road``, at time 0, drawn until replaced): each lane
    (shape, width, kind: ``lane``, ``sidewalk`` or ``crossing``) as a line as wide as it, a
    crossing striped over its width, and every junction area (a polygon) filled."""
    lines, triangles = [], []
    for shape, width, kind in lanes:
        if len(shape) < 2:
            continue
        z = {"lane": 0.02, "sidewalk": 0.03, "crossing": 0.04}[kind]
        lines.append(_line(shape, width if kind != "crossing" else width, kind, z))
    for polygon in areas:
        if len(polygon) >= 3:
            triangles.append(_fan(list(polygon), "junction"))
    return {"deletions": [], "entities": [_entity("road", _ZERO, lines=lines, triangles=triangles)]}


_STATIC: dict[tuple[str, str], tuple[dict, dict, dict]] = {}


def _static(name: str, kind: str) -> tuple[dict, dict, dict]:
    """The parts of an actor's entity that never change (shared by every step's message)."""
    parts = _STATIC.get((name, kind))
    if parts is None:
        length, width, height = SIZES[kind]
        entity = _entity(name, _ZERO)
        cube = {"size": {"x": length, "y": width, "z": height}, "color": _colour(kind)}
        text = {
            "billboard": True,
            "font_size": 14.0,
            "scale_invariant": True,
            "color": _colour("text"),
            "text": name,
        }
        parts = _STATIC[(name, kind)] = (entity, cube, text)
    return parts


_UPRIGHT = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def actors_update(seconds: float, actors: Iterable[Actor]) -> dict[str, Any]:
    """Every actor at one time as a box of its kind's size, centred behind its front bumper
    (cars) or on it (pedestrians), turned to its heading, with its name above it."""
    time = stamp(seconds)
    return {"deletions": [], "entities": [_actor_entity(time, a) for a in actors]}


def _actor_entity(time: dict[str, int], a: Actor) -> dict[str, Any]:
    entity, cube, text = _static(a.name, a.kind)
    length, _, height = SIZES[a.kind]
    back = length / 2 if a.kind != "pedestrian" else 0.0
    c, s = math.cos(a.heading), math.sin(a.heading)
    cx, cy = a.x - back * c, a.y - back * s
    turned = {"x": 0.0, "y": 0.0, "z": math.sin(a.heading / 2), "w": math.cos(a.heading / 2)}
    box = {**cube, "pose": {"position": {"x": cx, "y": cy, "z": height / 2}, "orientation": turned}}
    label = {
        **text,
        "pose": {"position": {"x": cx, "y": cy, "z": height + 1.0}, "orientation": _UPRIGHT},
    }
    return {**entity, "timestamp": time, "cubes": [box], "texts": [label]}


def frame_transform(seconds: float, sut: Actor) -> dict[str, Any]:
    """The system's frame (``sut``: its front bumper, x along its heading) in the map."""
    return {
        "timestamp": stamp(seconds),
        "parent_frame_id": MAP_FRAME,
        "child_frame_id": SUT_FRAME,
        "translation": {"x": sut.x, "y": sut.y, "z": 0.0},
        "rotation": _pose(heading=sut.heading)["orientation"],
    }


# --- the same messages as bytes, from templates ------------------------------------------------
#
# A scene message has the same shape every step; only its numbers change. Its canonical JSON
# (the bytes avtest's logs hold: json.dumps with sorted keys, no spaces) is written once, with a
# named hole where each number goes, and compiled into one f-string of the numbers' JSON text:
# orjson writes the numbers (five times faster than repr here), as json.dumps does except for
# exponents and floats below 1e-4, which go through repr. Measured 3× faster than building and
# encoding the dicts; tests/logs/test_foxglove.py checks the bytes against the dicts' encoding.


def _canonical(data: Any) -> str:
    return json.dumps(
        data, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False
    )


_HOLE = re.compile(r'"\\u0000([a-z]+)"')


def _hole(name: str) -> str:
    """Where a number goes in a template (a string no message holds)."""
    return f"\x00{name}"


def _template(message: Any) -> Callable[..., str]:
    """The message's canonical JSON as a function of its holes' numbers (keyword arguments: their
    JSON text)."""
    pieces = _HOLE.split(_canonical(message))
    literals, names = pieces[0::2], pieces[1::2]
    code = []
    for i, literal in enumerate(literals):
        code.append("f" + repr(literal.replace("{", "{{").replace("}", "}}")))
        if i < len(names):
            code.append(f"f'{{{names[i]}}}'")
    args = ", ".join(sorted(set(names)))
    return eval(f"lambda *, {args}: " + " ".join(code))  # noqa: S307 - our own JSON, no input


def _numbers(*xs: float) -> list[str]:
    """The numbers as json.dumps writes them; ValueError for NaN and infinity (as json.dumps)."""
    text = orjson.dumps(xs).decode()
    if "e" in text or "0.0000" in text or "n" in text:  # an exponent, below 1e-4, null (NaN)
        for x in xs:
            if not math.isfinite(x):  # json.dumps refuses them too (allow_nan=False)
                raise ValueError(f"out of range float value {x!r}")
        return [repr(x) for x in xs]
    return text[1:-1].split(",")


_ACTOR_TEMPLATES: dict[tuple[str, str], Callable[..., str]] = {}


def _actor_template(name: str, kind: str) -> Callable[..., str]:
    template = _ACTOR_TEMPLATES.get((name, kind))
    if template is None:
        entity, cube, text = _static(name, kind)
        height = SIZES[kind][2]
        turned = {"x": 0.0, "y": 0.0, "z": _hole("qz"), "w": _hole("qw")}
        at = {"x": _hole("x"), "y": _hole("y")}
        box = {**cube, "pose": {"position": {**at, "z": height / 2}, "orientation": turned}}
        label = {**text, "pose": {"position": {**at, "z": height + 1.0}, "orientation": _UPRIGHT}}
        time = {"sec": _hole("sec"), "nsec": _hole("nsec")}
        message = {**entity, "timestamp": time, "cubes": [box], "texts": [label]}
        template = _ACTOR_TEMPLATES[(name, kind)] = _template(message)
    return template


def actors_update_bytes(seconds: float, actors: Sequence[Actor]) -> bytes:
    """:func:`actors_update` as its canonical JSON bytes (from templates)."""
    return scene_bytes(seconds, actors, frame=False)[0]


_TF_TEMPLATE = _template(
    {
        "timestamp": {"sec": _hole("sec"), "nsec": _hole("nsec")},
        "parent_frame_id": MAP_FRAME,
        "child_frame_id": SUT_FRAME,
        "translation": {"x": _hole("x"), "y": _hole("y"), "z": 0.0},
        "rotation": {"x": 0.0, "y": 0.0, "z": _hole("qz"), "w": _hole("qw")},
    }
)


def frame_transform_bytes(seconds: float, sut: Actor) -> bytes:
    """:func:`frame_transform` as its canonical JSON bytes (from a template)."""
    sec, nsec = divmod(int(round(seconds * 1e9)), 1_000_000_000)
    half = sut.heading / 2
    x, y, qz, qw = _numbers(sut.x, sut.y, math.sin(half), math.cos(half))
    return _TF_TEMPLATE(sec=sec, nsec=nsec, x=x, y=y, qz=qz, qw=qw).encode()


def scene_bytes(
    seconds: float, actors: Sequence[Actor], frame: bool = True
) -> tuple[bytes, bytes | None]:
    """A step's :func:`actors_update_bytes` and, with ``frame`` when the first actor is the
    system (kind ``sut``), its :func:`frame_transform_bytes`: the same bytes, with every number
    of both written in one pass."""
    sec, nsec = divmod(int(round(seconds * 1e9)), 1_000_000_000)
    cos, sin = math.cos, math.sin
    values: list[float] = []
    for a in actors:
        back = SIZES[a.kind][0] / 2 if a.kind != "pedestrian" else 0.0
        heading, half = a.heading, a.heading / 2
        values += (
            float(a.x - back * cos(heading)),
            float(a.y - back * sin(heading)),
            sin(half),
            cos(half),
        )
    sut = actors[0] if frame and actors and actors[0].kind == "sut" else None
    if sut is not None:
        values += (sut.x, sut.y)
    texts = _numbers(*values)
    entities = []
    for i, a in enumerate(actors):
        if "\x00" in a.name:  # a name that could read as a hole: the dict, encoded
            entities.append(_canonical(_actor_entity({"sec": sec, "nsec": nsec}, a)))
            continue
        x, y, qz, qw = texts[4 * i : 4 * i + 4]
        fill = _actor_template(a.name, a.kind)
        entities.append(fill(sec=sec, nsec=nsec, x=x, y=y, qz=qz, qw=qw))
    scene = ('{"deletions":[],"entities":[' + ",".join(entities) + "]}").encode()
    if sut is None:
        return scene, None
    x, y = texts[-2:]  # the frame turns as the system's box does
    return scene, _TF_TEMPLATE(sec=sec, nsec=nsec, x=x, y=y, qz=texts[2], qw=texts[3]).encode()


def truth(
    k: int, seconds: float, labels: dict[str, Any], domains: dict[str, Sequence]
) -> dict[str, Any]:
    """The propositions of one step as numbers: a Boolean as 0/1, a number as itself, a
    variable with named values (``domains``) as ``var=value`` 1 for its value and 0 for the
    others."""
    out: dict[str, Any] = {"k": k, "time": seconds}
    for name, value in labels.items():
        if isinstance(value, bool):
            out[name] = int(value)
        elif isinstance(value, (int, float)):
            out[name] = value
        else:
            for option in domains.get(name, (value,)):
                out[f"{name}={option}"] = int(option == value)
    return out


# --- the channels' JSON schemas (the structure of Foxglove's, in avtest's words) ---------------


def _object(title: str, properties: dict[str, Any], required: Sequence[str] | None = None) -> dict:
    return {
        "title": title,
        "type": "object",
        "properties": properties,
        "required": list(properties if required is None else required),
    }


_NUMBER = {"type": "number"}
_TIME = _object("time", {"sec": {"type": "integer"}, "nsec": {"type": "integer"}})
_VECTOR = _object("foxglove.Vector3", {"x": _NUMBER, "y": _NUMBER, "z": _NUMBER})
_POINT = _object("foxglove.Point3", {"x": _NUMBER, "y": _NUMBER, "z": _NUMBER})
_QUATERNION = _object(
    "foxglove.Quaternion", {"x": _NUMBER, "y": _NUMBER, "z": _NUMBER, "w": _NUMBER}
)
_POSE = _object("foxglove.Pose", {"position": _VECTOR, "orientation": _QUATERNION})
_COLOR = _object("foxglove.Color", {"r": _NUMBER, "g": _NUMBER, "b": _NUMBER, "a": _NUMBER})


def _array(items: dict) -> dict:
    return {"type": "array", "items": items}


def scene_update_schema() -> dict[str, Any]:
    """The JSON schema of ``/avtest/scene`` (``foxglove.SceneUpdate``): the entities with the
    primitives avtest draws (lines, triangles, cubes, texts); the other primitive lists empty."""
    line = _object(
        "foxglove.LinePrimitive",
        {
            "type": {"type": "integer", "description": "0 strip, 1 loop, 2 list"},
            "pose": _POSE,
            "thickness": _NUMBER,
            "scale_invariant": {"type": "boolean"},
            "points": _array(_POINT),
            "color": _COLOR,
            "colors": _array(_COLOR),
            "indices": _array({"type": "integer"}),
        },
    )
    triangles = _object(
        "foxglove.TriangleListPrimitive",
        {
            "pose": _POSE,
            "points": _array(_POINT),
            "color": _COLOR,
            "colors": _array(_COLOR),
            "indices": _array({"type": "integer"}),
        },
    )
    cube = _object("foxglove.CubePrimitive", {"pose": _POSE, "size": _VECTOR, "color": _COLOR})
    text = _object(
        "foxglove.TextPrimitive",
        {
            "pose": _POSE,
            "billboard": {"type": "boolean"},
            "font_size": _NUMBER,
            "scale_invariant": {"type": "boolean"},
            "color": _COLOR,
            "text": {"type": "string"},
        },
    )
    unused = _array({"type": "object"})
    entity = _object(
        "foxglove.SceneEntity",
        {
            "timestamp": _TIME,
            "frame_id": {"type": "string"},
            "id": {"type": "string"},
            "lifetime": _TIME,
            "frame_locked": {"type": "boolean"},
            "metadata": _array(
                _object(
                    "foxglove.KeyValuePair",
                    {"key": {"type": "string"}, "value": {"type": "string"}},
                )
            ),
            "arrows": unused,
            "cubes": _array(cube),
            "spheres": unused,
            "cylinders": unused,
            "lines": _array(line),
            "triangles": _array(triangles),
            "texts": _array(text),
            "models": unused,
        },
    )
    deletion = _object(
        "foxglove.SceneEntityDeletion",
        {"timestamp": _TIME, "type": {"type": "integer"}, "id": {"type": "string"}},
    )
    schema = _object(
        "foxglove.SceneUpdate", {"deletions": _array(deletion), "entities": _array(entity)}
    )
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **schema}


def frame_transform_schema() -> dict[str, Any]:
    """The JSON schema of ``/avtest/tf`` (``foxglove.FrameTransform``)."""
    schema = _object(
        "foxglove.FrameTransform",
        {
            "timestamp": _TIME,
            "parent_frame_id": {"type": "string"},
            "child_frame_id": {"type": "string"},
            "translation": _VECTOR,
            "rotation": _QUATERNION,
        },
    )
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **schema}


def truth_schema() -> dict[str, Any]:
    """The JSON schema of ``/avtest/truth``: step, time and one number per proposition."""
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "avtest.Truth",
        "description": "The propositions the monitors judge at one step, as numbers.",
        "type": "object",
        "properties": {"k": {"type": "integer"}, "time": _NUMBER},
        "required": ["k", "time"],
        "additionalProperties": {"type": "number"},
    }
