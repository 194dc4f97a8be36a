"""Places on a SUMO network where a case can be grounded, found from the network's geometry.

A *place* is where one case's actors go on one network: the crossing and the approach of the
pedestrian case, the junction and the arms of a left turn, the stretch of road of a lane change.
Each SUMO grounding finds its places with its classmethod ``places(network)`` (the *finder*:
from the lanes, junctions, crossings and walking areas of the ``.net.xml``, never from
per-network metadata) and reads what it needs at run time from the place's ``ids``. A place the
finder sees but cannot use (an approach too short, a crossing without sidewalks on both sides)
is listed with its ``problems``, so a campaign can say why before it runs.

:class:`RoadNetwork` is a network read once per process (sumolib, internal lanes and pedestrian
connections), keyed by the file's path, size and modification time.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from avtest.diskcache import remember
from avtest.errors import SimulationError

__all__ = [
    "Place",
    "RoadNetwork",
    "resolve_net_file",
    "strip_span",
    "walking_path_length",
    "unit",
    "side_of",
    "start_range",
]

Point = tuple[float, float]

#: samples per metre where a search runs along a lane's shape
SAMPLES_PER_METRE = 20
#: SUMO's POSITION_EPS: shorter extensions of a walking-area path are left out
POSITION_EPS = 0.1


@dataclass(frozen=True)
class Place:
    """One place of a case on a network: its ``id`` (unique per case and network), what is
    there (``why``, one line), the ids and positions its grounding reads (``ids``, JSON), the
    ranges of the case's scenario parameters that fit the place (``ranges``: name → [low,
    high]) and, when it cannot be used, why (``problems``)."""

    case: str
    id: str
    why: str
    ids: dict[str, Any] = field(default_factory=dict)
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)
    problems: tuple[str, ...] = ()

    @property
    def usable(self) -> bool:
        """No problem stops a run here."""
        return not self.problems

    def to_json(self) -> dict[str, Any]:
        return {
            "case": self.case,
            "id": self.id,
            "why": self.why,
            "usable": self.usable,
            "problems": list(self.problems),
            "ranges": {k: list(v) for k, v in self.ranges.items()},
            "ids": self.ids,
        }


def resolve_net_file(network: str | Path) -> Path:
    """The ``.net.xml`` of ``network``: the file itself, or ``<folder>/<folder name>.net.xml``
    for a network folder (the shipped layout); SimulationError when there is none."""
    path = Path(network)
    if path.is_dir():
        path = path / f"{path.name}.net.xml"
    if not path.is_file():
        raise SimulationError(f"network {network}: no such .net.xml file")
    return path


_OPENED: dict[tuple[str, int, int], RoadNetwork] = {}
# the same by the name a caller gave (its text and the working directory): RoadNetwork.open
# resolving the name costs 15 times the one stat that checks the file is unchanged
_OPENED_AS: dict[tuple[str, str], RoadNetwork] = {}


class RoadNetwork:
    """A SUMO network read with sumolib (internal lanes, crossings and walking areas)."""

    def __init__(self, path: Path, net: Any, key: tuple = ()):
        self.path = path
        self.net = net
        self.key = key or (str(path),)  # the file it was read from: path, size, mtime
        self.name = path.name.removesuffix(".net.xml")

    @classmethod
    def open(cls, network: str | Path) -> RoadNetwork:
        """The network of a ``.net.xml`` (or a network folder), read once per process while the
        file is unchanged; SimulationError for a missing or unreadable file."""
        try:
            given = (os.fspath(network), os.getcwd())  # as the caller names it: one stat
        except OSError:  # the working directory is gone: the name resolves as it can
            return cls._open(network)
        opened = _OPENED_AS.get(given)
        if opened is not None:
            try:
                stat = os.stat(opened.key[0])
            except OSError:
                stat = None
            if stat is not None and (stat.st_size, stat.st_mtime_ns) == opened.key[1:]:
                return opened
        return remember(_OPENED_AS, given, cls._open(network), 64)

    @classmethod
    def _open(cls, network: str | Path) -> RoadNetwork:
        path = resolve_net_file(network).resolve()
        stat = path.stat()
        key = (str(path), stat.st_size, stat.st_mtime_ns)
        opened = _OPENED.get(key)
        if opened is None:
            import sumolib

            try:
                net = sumolib.net.readNet(
                    str(path), withInternal=True, withPedestrianConnections=True
                )
            except Exception as e:  # sumolib raises many kinds on a foreign file
                raise SimulationError(
                    f"network {path}: not a readable SUMO network ({e})"
                ) from None
            opened = remember(_OPENED, key, cls(path, net, key), 8)
        return opened

    # --- what the finders ask ------------------------------------------------------------------

    def pedestrians_first(self, crossing: Any) -> bool:
        """Whether pedestrians have the right of way on a crossing (a zebra: SUMO's link state
        M from its walking areas onto it; elsewhere they wait for a gap between cars)."""
        states = self._crossing_states()
        return "M" in states.get(crossing.getID(), ())

    def _crossing_states(self) -> dict[str, set[str]]:
        states = getattr(self, "_states", None)
        if states is None:  # sumolib keeps no link state onto a crossing: read them once
            import xml.etree.ElementTree as ET

            crossings = {c.getID() for c in self.crossings()}
            states = {}
            for _, element in ET.iterparse(self.path):
                if element.tag == "connection" and element.get("to") in crossings:
                    states.setdefault(element.get("to"), set()).add(element.get("state", ""))
                element.clear()
            self._states = states
        return states

    def edges(self) -> list[Any]:
        """The normal edges (no internal, crossing or walking-area edges), sorted by id."""
        return sorted(
            (e for e in self.net.getEdges(withInternal=False) if not e.getFunction()),
            key=lambda e: e.getID(),
        )

    def crossings(self) -> list[Any]:
        """The pedestrian crossings, sorted by id."""
        return sorted(
            (e for e in self.net.getEdges(withInternal=True) if e.getFunction() == "crossing"),
            key=lambda e: e.getID(),
        )

    def walking_areas(self, node: Any) -> list[Any]:
        """The walking-area lanes of a junction."""
        return [
            e.getLanes()[0]
            for e in self.net.getEdges(withInternal=True)
            if e.getFunction() == "walkingarea" and e.getFromNode() is node
        ]

    @staticmethod
    def vehicle_lanes(edge: Any) -> list[Any]:
        """The lanes of an edge a passenger car may use, right to left."""
        return [lane for lane in edge.getLanes() if lane.allows("passenger")]

    @staticmethod
    def sidewalk(edge: Any) -> Any | None:
        """The edge's sidewalk: a lane for pedestrians and not for cars (None: it has none)."""
        for lane in edge.getLanes():
            if lane.allows("pedestrian") and not lane.allows("passenger"):
                return lane
        return None

    def internal_chain(self, via: Any) -> list[Any]:
        """The internal lanes a connection's car drives, its via lane first (SUMO splits a
        lane at an internal junction, where a turning car waits inside the junction)."""
        chain = [via]
        while len(chain) <= 8:
            nexts = [c.getViaLaneID() or c.getToLane().getID() for c in chain[-1].getOutgoing()]
            nexts = [n for n in nexts if n.startswith(":")]
            if not nexts:
                break
            chain.append(self.net.getLane(nexts[0]))
        return chain

    @staticmethod
    def link_state(from_lane: Any, via: Any) -> str:
        """SUMO's link state of the connection from ``from_lane`` through the internal lane
        ``via`` (M major, m minor, s stop, w all-way stop, = equal; M if there is none)."""
        return next(
            (c.getState() for c in from_lane.getOutgoing() if c.getViaLaneID() == via.getID()),
            "M",
        )

    @staticmethod
    def reverse(edge: Any) -> Any | None:
        """The normal edge back along ``edge`` (from its end to its start), if there is one."""
        for e in edge.getToNode().getOutgoing():
            if e.getToNode() is edge.getFromNode() and not e.getFunction():
                return e
        return None

    def arm(self, edge_in: Any, lane_in: Any, edge_out: Any, via: Any = None) -> dict[str, str]:
        """A route through a junction as the groundings read it: the approach edge and lane,
        the exit edge and the lane the connection through ``via`` (its internal lane) leads
        into (without ``via``: the exit's first car lane)."""
        out_lane = self.vehicle_lanes(edge_out)[0] if via is None else self.lane_after(via)
        return {
            "in": edge_in.getID(),
            "in_lane": lane_in.getID(),
            "out": edge_out.getID(),
            "out_lane": out_lane.getID(),
        }

    def lane_after(self, via: Any) -> Any:
        """The normal lane a connection's internal lanes lead into."""
        last = self.internal_chain(via)[-1]
        for c in last.getOutgoing():
            if not c.getToLane().getID().startswith(":"):
                return c.getToLane()
        raise SimulationError(f"network {self.name}: the internal lane {via.getID()} leads nowhere")

    def turn(self, edge: Any, direction: str) -> tuple[Any, Any, Any] | None:
        """The first (from lane, internal lane, to edge) out of ``edge`` in ``direction``."""
        found = self.connections(edge, direction)
        return found[0] if found else None

    def turns(self, edge: Any, direction: str) -> list[tuple[Any, Any, Any]]:
        """One (from lane, internal lane, to edge) per exit out of ``edge`` in ``direction``:
        from the leftmost lane for a left turn, else the rightmost (where a car turns from)."""
        chosen: dict[str, tuple[Any, Any, Any]] = {}
        for c in self.connections(edge, direction):
            key, old = c[2].getID(), chosen.get(c[2].getID())
            left = direction in ("l", "L", "t")
            if old is None or (left and c[0].getIndex() > old[0].getIndex()):
                chosen[key] = c
        return [chosen[k] for k in sorted(chosen)]

    def straight_connections(self, edge: Any) -> list[tuple[Any, Any, Any]]:
        """(from lane, internal lane, to edge) of every straight connection out of ``edge``
        from a lane cars may use."""
        return self.connections(edge, "s")

    def connections(self, edge: Any, direction: str) -> list[tuple[Any, Any, Any]]:
        """(from lane, internal lane, to edge) of every connection out of ``edge`` in SUMO's
        ``direction`` ("s" straight, "l" left, "r" right, …) from a lane cars may use."""
        out = []
        for to_edge, connections in sorted(
            edge.getOutgoing().items(), key=lambda item: item[0].getID()
        ):
            if to_edge.getFunction():
                continue
            for c in connections:
                if c.getDirection() != direction or not c.getFromLane().allows("passenger"):
                    continue
                if not c.getToLane().allows("passenger"):
                    continue
                via = c.getViaLaneID()
                if via:
                    out.append((c.getFromLane(), self.net.getLane(via), to_edge))
        return out


# --- plane geometry ------------------------------------------------------------------------------


def unit(a: Point, b: Point) -> Point:
    """The unit vector from a to b."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    n = math.hypot(dx, dy)
    if n == 0:
        raise SimulationError(f"a zero-length segment at {a}")
    return dx / n, dy / n


def side_of(origin: Point, direction: Point, p: Point) -> float:
    """Positive when ``p`` is left of the line through ``origin`` along ``direction``, negative
    when right (the cross product)."""
    return direction[0] * (p[1] - origin[1]) - direction[1] * (p[0] - origin[0])


def _at(shape: Sequence[Point], offset: float) -> tuple[Point, Point]:
    """The point at ``offset`` metres along a polyline and the direction of its segment."""
    remaining = offset
    for a, b in zip(shape, shape[1:]):
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        if length == 0:
            continue
        if remaining <= length:
            t = remaining / length
            return (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])), unit(a, b)
        remaining -= length
    a, b = shape[-2], shape[-1]
    return b, unit(a, b)


def shape_length(shape: Sequence[Point]) -> float:
    """The length of a polyline."""
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(shape, shape[1:]))


def strip_span(
    lane: Any, a: Point, b: Point, half_width: float
) -> tuple[float, float, float] | None:
    """Where the centre line of ``lane`` (a sumolib lane) runs through the strip of the segment
    a→b widened by ``half_width`` to each side (a crossing's area): (first, last) offsets on the
    lane in its own metres (SUMO's lane length, which may differ from the drawn shape's) and the
    distance from a to the point nearest the strip's centre line; None when it never does.
    Sampled SAMPLES_PER_METRE times per metre."""
    shape = [tuple(p) for p in lane.getShape()]
    drawn = shape_length(shape)
    if drawn == 0:
        return None
    scale = lane.getLength() / drawn
    u = unit(a, b)
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    inside: list[tuple[float, float]] = []  # (lane offset, along the strip)
    step = 1.0 / SAMPLES_PER_METRE
    done = 0.0  # the drawn length of the segments before this one
    for p, q in zip(shape, shape[1:]):
        seg = math.hypot(q[0] - p[0], q[1] - p[1])
        if seg == 0:
            continue
        first = math.ceil(done / step - 1e-9)
        last = math.floor((done + seg) / step + 1e-9)
        for i in range(first, last + 1):
            t = (i * step - done) / seg
            x, y = p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])
            along = (x - a[0]) * u[0] + (y - a[1]) * u[1]
            across = abs(u[0] * (y - a[1]) - u[1] * (x - a[0]))
            if across <= half_width and 0.0 <= along <= length:
                inside.append((min(i * step, drawn) * scale, along))
        done += seg
    if not inside:
        return None
    middle = min(inside, key=lambda item: abs(item[0] - (inside[0][0] + inside[-1][0]) / 2))
    return round(inside[0][0], 3), round(inside[-1][0], 3), round(middle[1], 3)


def walking_path_length(
    from_shape: Sequence[Point],
    from_forward: bool,
    to_shape: Sequence[Point],
    to_forward: bool,
    area_width: float,
) -> float:
    """The length of the path SUMO's striping model walks across a walking area, from the end of
    the lane ``from_shape`` (walked forward: its last point; backward: its first) to the start
    of ``to_shape``: the straight segment between them, each end first extended along its lane
    by a quarter of their distance (at most half the area's width), as SUMO builds it. A
    pedestrian's position on the walking area is measured along this path."""
    from_shape, to_shape = list(from_shape), list(to_shape)
    if from_forward:
        start, direction = from_shape[-1], unit(from_shape[-2], from_shape[-1])
    else:
        start, direction = from_shape[0], unit(from_shape[1], from_shape[0])
    if to_forward:
        end, into = to_shape[0], unit(to_shape[0], to_shape[1])
    else:
        end, into = to_shape[-1], unit(to_shape[-1], to_shape[-2])
    extend = min(math.dist(start, end) / 4, area_width / 2)
    if extend <= POSITION_EPS:
        return math.dist(start, end)
    p1 = (start[0] + extend * direction[0], start[1] + extend * direction[1])
    p2 = (end[0] - extend * into[0], end[1] - extend * into[1])
    return extend + math.dist(p1, p2) + extend


def distance_to_polygon(p: Point, polygon: Iterable[Point]) -> float:
    """The distance from a point to a closed polygon's boundary (0 inside it)."""
    from sumolib.geomhelper import distancePointToPolygon, isWithin

    polygon = [tuple(q) for q in polygon]
    if len(polygon) >= 3 and isWithin(p, polygon):
        return 0.0
    return float(distancePointToPolygon(p, polygon))


def start_range(
    lane: Any, allowed: tuple[float, float], run_up: float, problems: list[str]
) -> dict[str, tuple[float, float]]:
    """The range of ``sut_start`` (metres into the approach ``lane`` where the system starts)
    that fits: the case's ``allowed`` range, ending ``run_up`` metres before the lane's end; {}
    and a problem when the approach is too short."""
    high = min(allowed[1], lane.getLength() - run_up)
    if high < allowed[0]:
        problems.append(
            f"the approach is {round(lane.getLength(), 1)} m; the case needs "
            f"{allowed[0] + run_up} m"
        )
        return {}
    return {"sut_start": (allowed[0], round(high, 3))}
