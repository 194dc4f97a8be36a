"""SUMO road networks of the ``avtest/networks/`` folder: build, describe and draw them.

Each network is a folder ``networks/<name>/`` with plain-XML sources (``<name>.nod.xml``,
``<name>.edg.xml`` and, where needed, ``<name>.con.xml`` for connections and pedestrian
crossings, ``<name>.tll.xml`` for traffic lights, ``<name>.typ.xml`` for edge types), the
``<name>.net.xml`` that :func:`build` makes from them with the ``netconvert`` of the eclipse-sumo
wheel, and a ``meta.json`` with the ids a simulator needs (routes, lanes, crossings, sidewalks).

The build is deterministic: fixed netconvert options, relative file names, and the timestamp of
netconvert's header comment removed, so building twice gives identical bytes.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any

from avtest.atomic import temporary_path
from avtest.errors import SimulationError

#: The networks avtest ships (``build()`` without a name builds every folder with sources).
NETWORKS = ("crosswalk", "two_lane", "four_way", "t_junction", "grid")

#: Options of every netconvert run (besides the input and output files).
NETCONVERT_OPTIONS = (
    "--no-turnarounds",
    "true",
    "--offset.disable-normalization",
    "true",
    "--output.original-names",
    "false",
    "--junctions.corner-detail",
    "5",
    "--default.crossing-width",
    "4.0",
    "--no-warnings",
    "true",
)

# source suffix -> netconvert option (inputs are passed in this order)
_SOURCES = (
    (".nod.xml", "--node-files"),
    (".edg.xml", "--edge-files"),
    (".con.xml", "--connection-files"),
    (".tll.xml", "--tllogic-files"),
    (".typ.xml", "--type-files"),
)

_HEADER_DATE = re.compile(rb"<!-- generated on \S+ by ")


def networks_dir() -> Path:
    """The folder of networks: ``$AVTEST_NETWORKS`` if set, else the networks that ship with
    avtest (``avtest/networks/``, package data: found from any folder, installed or not)."""
    env = os.environ.get("AVTEST_NETWORKS")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[1] / "networks"


def available() -> list[str]:
    """Names of the networks that have sources: plain XML (a ``<name>/<name>.nod.xml``) or an
    OpenStreetMap extract (``<name>/<name>.osm``)."""
    root = networks_dir()
    if not root.is_dir():
        return []
    return sorted(p.name for p in root.iterdir() if _has_sources(p))


def _has_sources(folder: Path) -> bool:
    name = folder.name
    return (folder / f"{name}.nod.xml").is_file() or (folder / f"{name}.osm").is_file()


def _check_name(name: str) -> Path:
    folder = networks_dir() / name
    if not re.fullmatch(r"[A-Za-z0-9_-]+", name) or not _has_sources(folder):
        known = ", ".join(available()) or "none"
        raise SimulationError(
            f"unknown network {name!r} (known networks in {networks_dir()}: {known})"
        )
    return folder


def network_path(name: str) -> Path:
    """The ``.net.xml`` of network *name*; a :class:`SimulationError` if it is unknown or unbuilt."""
    folder = _check_name(name)
    path = folder / f"{name}.net.xml"
    if not path.is_file():
        raise SimulationError(
            f"network {name!r} is not built yet: run 'avtest networks build {name}'"
        )
    return path


def netconvert_binary() -> Path:
    """The ``netconvert`` of the eclipse-sumo wheel."""
    try:
        import sumo
    except ImportError:
        raise SimulationError(
            "the eclipse-sumo package is not installed (pip install eclipse-sumo)"
        ) from None
    for exe in ("netconvert", "netconvert.exe"):
        path = Path(sumo.SUMO_HOME) / "bin" / exe
        if path.is_file():
            return path
    raise SimulationError(f"no netconvert in {sumo.SUMO_HOME}/bin")


def _netconvert(name: str, folder: Path) -> bytes:
    """Run netconvert on the sources of *name* in a scratch folder; the bytes of the net."""
    sources = [(folder / f"{name}{suffix}", opt) for suffix, opt in _SOURCES]
    inputs = [(p, opt) for p, opt in sources if p.is_file()]
    return _run_netconvert(inputs, NETCONVERT_OPTIONS, f"{name}.net.xml", f"network {name!r}")


def _run_netconvert(
    inputs: list[tuple[Path, str]], options: tuple[str, ...], out_name: str, what: str
) -> bytes:
    """netconvert on copies of ``inputs`` ((file, option) pairs) in a scratch folder, under
    their own names (so the header comment names no absolute path); the net's bytes with the
    header's timestamp removed (the same inputs give the same bytes)."""
    import sumo

    env = dict(os.environ, SUMO_HOME=str(sumo.SUMO_HOME))
    with tempfile.TemporaryDirectory(prefix="avtest-netconvert-") as scratch:
        args = [str(netconvert_binary())]
        for path, opt in inputs:
            shutil.copyfile(path, Path(scratch) / path.name)
            args += [opt, path.name]
        args += [*options, "--output-file", out_name]
        try:
            proc = subprocess.run(args, cwd=scratch, env=env, capture_output=True, text=True)
        except OSError as e:
            raise SimulationError(f"cannot run netconvert: {e}") from None
        out = Path(scratch) / out_name
        if proc.returncode != 0 or not out.is_file():
            msg = " ".join((proc.stderr or proc.stdout).split()) or f"exit {proc.returncode}"
            raise SimulationError(f"netconvert failed on {what}: {msg}")
        data = out.read_bytes()
    return _HEADER_DATE.sub(b"<!-- generated by ", data, count=1)


#: netconvert's options for an OpenStreetMap import: roads for cars only (footways and paths
#: dropped), sidewalks and crossings guessed where the roads allow pedestrians, OSM's traffic
#: signals and stop signs kept, junctions of a divided road joined, geometry nodes removed
OSM_OPTIONS = (
    "--keep-edges.by-vclass",
    "passenger",
    "--remove-edges.isolated",
    "true",
    "--geometry.remove",
    "true",
    "--junctions.join",
    "true",
    "--roundabouts.guess",
    "true",
    "--ramps.guess",
    "true",
    "--tls.guess-signals",
    "true",
    "--tls.discard-simple",
    "true",
    "--tls.join",
    "true",
    "--sidewalks.guess",
    "true",
    "--crossings.guess",
    "true",
    "--osm.crossings",
    "true",
    "--no-turnarounds",
    "true",
    "--output.original-names",
    "false",
    "--default.crossing-width",
    "4.0",
    "--no-warnings",
    "true",
)


def import_osm(osm_file: str | Path, out: str | Path | None = None) -> Path:
    """Build a ``.net.xml`` from an OpenStreetMap file (``.osm``, XML) with the wheel's
    netconvert and OSM_OPTIONS; written to ``out`` (default: beside the input, ``<stem>.net.xml``)
    by a temporary name and a rename. SimulationError for a missing input or a failed import."""
    osm = Path(osm_file)
    if not osm.is_file():
        raise SimulationError(f"{osm}: no such file")
    if not osm.name.endswith((".osm", ".osm.xml")):
        raise SimulationError(f"{osm}: not an .osm file (OpenStreetMap XML)")
    stem = osm.name.removesuffix(".xml").removesuffix(".osm")
    target = Path(out) if out is not None else osm.with_name(f"{stem}.net.xml")
    if not target.name.endswith(".net.xml"):
        raise SimulationError(f"{target}: the output must be a .net.xml file")
    if not target.parent.is_dir():
        raise SimulationError(f"{target.parent}: no such directory")
    with tempfile.TemporaryDirectory(prefix="avtest-osm-") as scratch:
        # first the network's plain-XML description; its crossings take the right of way where
        # OpenStreetMap marks a zebra there, its junctions OSM's stop signs; then the network
        plain = Path(scratch) / "plain"
        options = (*OSM_OPTIONS, "--plain-output-prefix", str(plain))
        _run_netconvert([(osm, "--osm-files")], options, "first.net.xml", str(osm))
        connections, node_file = plain.with_suffix(".con.xml"), plain.with_suffix(".nod.xml")
        geometry, tagged = _plain_geometry(plain), _osm_zebras(osm)
        connections.write_text(_zebras(connections.read_text(), tagged, geometry))
        node_file.write_text(_stop_signs(node_file.read_text(), tagged, geometry))
        inputs = [
            (plain.with_suffix(suffix), opt)
            for suffix, opt in _SOURCES
            if plain.with_suffix(suffix).is_file()
        ]
        data = _run_netconvert(inputs, PLAIN_OPTIONS, target.name, str(osm))
    _write_atomic(target, data)
    return target


#: netconvert's options when it builds the imported network from its plain-XML description
PLAIN_OPTIONS = (
    "--no-turnarounds",
    "true",
    "--default.crossing-width",
    "4.0",
    "--no-warnings",
    "true",
)

#: OSM's values of ``crossing`` (on a node tagged highway=crossing) where pedestrians have the
#: right of way over cars
ZEBRA = {"zebra", "uncontrolled", "marked"}
ZEBRA_REACH = 20.0  # metres: an OSM crossing this close to a junction is that junction's


def _osm_zebras(osm: Path) -> dict[str, Any]:
    """From an OSM file: every node's position (lon, lat), the zebra crossings (``crossing`` in
    ZEBRA, or ``crossing_ref=zebra``) and the stop signs (``highway=stop``, with their ``stop``
    tag)."""
    import xml.etree.ElementTree as ET

    positions: dict[str, tuple[float, float]] = {}
    zebra_nodes: set[str] = set()
    stops: dict[str, str] = {}  # stop sign node -> its ``stop`` tag ("all": an all-way stop)
    try:
        for _, element in ET.iterparse(osm):
            if element.tag == "node":
                ident = element.get("id", "")
                positions[ident] = (float(element.get("lon", 0)), float(element.get("lat", 0)))
                tags = {t.get("k"): t.get("v") for t in element.iter("tag")}
                if tags.get("highway") == "crossing" and (
                    tags.get("crossing") in ZEBRA or tags.get("crossing_ref") == "zebra"
                ):
                    zebra_nodes.add(ident)
                if tags.get("highway") == "stop":
                    stops[ident] = tags.get("stop", "")
                element.clear()
            elif element.tag == "way":
                element.clear()
    except ET.ParseError as e:
        raise SimulationError(f"{osm}: not readable OpenStreetMap XML ({e})") from None
    return {"positions": positions, "zebra_nodes": zebra_nodes, "stops": stops}


def _metres(a: tuple[float, float], b: tuple[float, float]) -> float:
    """The distance between two (lon, lat) points (equirectangular: exact enough at metres)."""
    lat = math.radians((a[1] + b[1]) / 2)
    dx = math.radians(b[0] - a[0]) * math.cos(lat) * 6_371_000
    dy = math.radians(b[1] - a[1]) * 6_371_000
    return math.hypot(dx, dy)


def _plain_geometry(plain: Path) -> tuple[dict, dict, dict]:
    """From netconvert's plain-XML description: node id → (x, y), edge id → its shape (its
    ``shape``, else the straight line between its nodes), and edge id → (from, to)."""
    import xml.etree.ElementTree as ET

    nodes = {
        n.get("id", ""): (float(n.get("x", 0)), float(n.get("y", 0)))
        for n in ET.parse(plain.with_suffix(".nod.xml")).getroot().iter("node")
    }
    edges, ends = {}, {}
    for e in ET.parse(plain.with_suffix(".edg.xml")).getroot().iter("edge"):
        shape = e.get("shape")
        if shape:
            points = [tuple(float(v) for v in p.split(",")[:2]) for p in shape.split()]
        else:
            points = [nodes.get(e.get("from", ""), (0, 0)), nodes.get(e.get("to", ""), (0, 0))]
        edges[e.get("id", "")] = points
        ends[e.get("id", "")] = (e.get("from", ""), e.get("to", ""))
    return nodes, edges, ends


ZEBRA_ON_EDGE = 3.0  # metres: a zebra (or a stop sign) this close to an edge's shape is on it
STOP_REACH = 30.0  # metres: a stop sign this close before a junction is its approach's


def _in_plane(anchor: tuple[float, float], at: tuple[float, float], point: tuple) -> tuple:
    """An OSM point (lon, lat) in the network's plane, placed from a junction whose OSM node is
    at ``anchor`` and whose plain-XML position is ``at`` (metres east and north of it)."""
    lon0, lat0 = anchor
    east = math.radians(point[0] - lon0) * math.cos(math.radians(lat0)) * 6_371_000
    north = math.radians(point[1] - lat0) * 6_371_000
    return at[0] + east, at[1] + north


def _stop_signs(nodes_text: str, osm: dict[str, Any], plain: tuple[dict, dict, dict]) -> str:
    """The plain nodes file with OSM's stop signs: a junction one of whose approaches has a
    stop sign (``highway=stop`` within STOP_REACH before it, on the approach's shape) becomes
    ``priority_stop`` (its minor approaches stop), or ``allway_stop`` when every approach has
    one or a sign says ``stop=all``. Signals are left alone."""
    from sumolib.geomhelper import distancePointToPolygon

    positions, stops = osm["positions"], osm["stops"]
    nodes, edges, ends = plain
    incoming: dict[str, list[str]] = {}
    for edge, (_, to) in ends.items():
        incoming.setdefault(to, []).append(edge)

    def typed(match: re.Match) -> str:
        text, node = match.group(0), match.group("id")
        if "traffic_light" in text or node not in nodes or not stops:
            return text
        anchor = next((n for n in re.findall(r"\d+", node) if n in positions), None)
        if anchor is None:
            return text
        signed, everywhere = set(), False
        for sign, kind in stops.items():
            if _metres(positions[sign], positions[anchor]) > STOP_REACH:
                continue
            here = _in_plane(positions[anchor], nodes[node], positions[sign])
            for edge in incoming.get(node, []):
                if distancePointToPolygon(here, edges[edge]) <= ZEBRA_ON_EDGE:
                    signed.add(edge)
                    everywhere = everywhere or kind == "all"
        if not signed:
            return text
        every = everywhere or len(signed) == len(incoming.get(node, []))
        kind = "allway_stop" if every else "priority_stop"
        if 'type="' in text:
            return re.sub(r'type="[^"]*"', f'type="{kind}"', text)
        return text.replace(f'id="{node}"', f'id="{node}" type="{kind}"', 1)

    return re.sub(r'<node id="(?P<id>[^"]+)"[^>]*>', typed, nodes_text)


def _zebras(connections: str, osm: dict[str, Any], plain: tuple[dict, dict, dict]) -> str:
    """The plain connections file with ``priority="1"`` on every crossing that OSM marks as a
    zebra: a zebra node within ZEBRA_REACH of the crossing's junction and within ZEBRA_ON_EDGE
    of the shape of an edge the crossing crosses (the zebra placed in the network's plane from
    the junction: its OSM node and its plain-XML position; metres east and north of it)."""
    from sumolib.geomhelper import distancePointToPolygon

    positions, zebra_nodes = osm["positions"], osm["zebra_nodes"]
    nodes, edges, _ = plain

    def is_zebra(match: re.Match) -> bool:
        node, crossed = match.group("node"), match.group("edges").split()
        anchor = next((n for n in re.findall(r"\d+", node) if n in positions), None)
        if anchor is None or node not in nodes:
            return False
        for z in zebra_nodes:
            if _metres(positions[z], positions[anchor]) > ZEBRA_REACH:
                continue
            here = _in_plane(positions[anchor], nodes[node], positions[z])
            for edge in crossed:
                shape = edges.get(edge)
                if shape and distancePointToPolygon(here, shape) <= ZEBRA_ON_EDGE:
                    return True
        return False

    def mark(match: re.Match) -> str:
        text = match.group(0)
        return re.sub(r'priority="[^"]*"', 'priority="1"', text) if is_zebra(match) else text

    pattern = r'<crossing node="(?P<node>[^"]+)" edges="(?P<edges>[^"]+)"[^>]*>'
    return re.sub(pattern, mark, connections)


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = temporary_path(path)
    try:
        tmp.write_bytes(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def build(name: str | None = None, out_dir: str | Path | None = None) -> list[Path]:
    """Build one network (or every network of the folder) with netconvert; the written paths.

    By default each ``<name>.net.xml`` is written next to its sources; with *out_dir* it goes to
    ``out_dir/<name>.net.xml`` instead (the sources are left alone). Each file is written to a
    temporary name and renamed when complete.
    """
    names = [name] if name is not None else available()
    if name is None and not names:
        raise SimulationError(f"no networks found in {networks_dir()}")
    folders = [(n, _check_name(n)) for n in names]
    if out_dir is not None:
        out_dir = Path(out_dir)
        if not out_dir.is_dir():
            raise SimulationError(f"{out_dir}: no such directory")
    written = []
    for n, folder in folders:
        target = (folder if out_dir is None else out_dir) / f"{n}.net.xml"
        if (folder / f"{n}.osm").is_file():  # an OpenStreetMap extract: imported
            written.append(import_osm(folder / f"{n}.osm", target))
            continue
        _write_atomic(target, _netconvert(n, folder))
        written.append(target)
    return written


def network_file(network: str | Path) -> Path:
    """The ``.net.xml`` a user names: a path to one (or to a network folder), else the name of a
    shipped network; SimulationError naming the shipped ones when it is neither."""
    path = Path(network)
    if str(network).endswith(".net.xml") or path.is_dir() or os.sep in str(network):
        if path.is_dir():
            path = path / f"{path.name}.net.xml"
        if not path.is_file():
            raise SimulationError(f"network {network}: no such file")
        return path
    return network_path(str(network))


def _read_net(name: str | Path) -> Any:
    from avtest.sim.sumo.places import RoadNetwork

    return RoadNetwork.open(network_file(name)).net


def display_name(network: str | Path) -> str:
    """A network's name: a shipped name, or its file's without ``.net.xml``."""
    return Path(network).name.removesuffix(".net.xml")


def meta(name: str) -> dict:
    """The ids a simulator needs (``networks/<name>/meta.json``), or ``{}`` if there is none."""
    if str(name).endswith(".net.xml") or os.sep in str(name):
        return {}
    path = _check_name(name) / "meta.json"
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise SimulationError(f"{path}:{e.lineno}: not valid JSON ({e.msg})") from None


def _r(x: float) -> float:
    return round(float(x), 2)


def _lanes_info(e) -> list[dict]:
    return [
        {
            "id": lane.getID(),
            "index": lane.getIndex(),
            "length": _r(lane.getLength()),
            "width": _r(lane.getWidth()),
            "speed": _r(lane.getSpeed()),
            "pedestrian": lane.allows("pedestrian"),
            "vehicles": lane.allows("passenger"),
        }
        for lane in e.getLanes()
    ]


def _crossing_info(e, lanes: list[dict]) -> dict:
    return {
        "id": e.getID(),
        "lane": lanes[0]["id"],
        "junction": e.getFromNode().getID(),
        "crosses": sorted(c.getID() for c in e.getCrossingEdges()),
        "length": lanes[0]["length"],
        "width": lanes[0]["width"],
        "shape": [[_r(x), _r(y)] for x, y in e.getLanes()[0].getShape()],
    }


def _bbox(net) -> list[float]:
    points = [
        p for e in net.getEdges(withInternal=True) for ln in e.getLanes() for p in ln.getShape()
    ]
    points += [p for n in net.getNodes() for p in n.getShape()]
    xs, ys = [p[0] for p in points], [p[1] for p in points]
    return [_r(min(xs)), _r(min(ys)), _r(max(xs)), _r(max(ys))]


def info(name: str | Path) -> dict:
    """Edges (with lanes, lengths, permissions), junctions, crossings and bounding box of a network.

    Internal (junction) edges are listed apart from the normal edges; walking areas are left out
    of ``edges`` but counted.
    """
    net = _read_net(name)
    edges, internal, crossings, walkingareas = [], [], [], []
    for e in sorted(net.getEdges(withInternal=True), key=lambda e: e.getID()):
        function = e.getFunction()
        lanes = _lanes_info(e)
        if function == "crossing":
            crossings.append(_crossing_info(e, lanes))
        elif function == "walkingarea":
            walkingareas.append(e.getID())
        elif function == "internal":
            internal.append({"id": e.getID(), "lanes": lanes})
        else:
            edges.append(
                {
                    "id": e.getID(),
                    "from": e.getFromNode().getID(),
                    "to": e.getToNode().getID(),
                    "length": _r(e.getLength()),
                    "lanes": lanes,
                }
            )
    junctions = [
        {"id": n.getID(), "type": n.getType(), "x": _r(n.getCoord()[0]), "y": _r(n.getCoord()[1])}
        for n in sorted(net.getNodes(), key=lambda n: n.getID())
    ]
    return {
        "name": display_name(name),
        "path": str(network_file(name)),
        "bbox": _bbox(net),
        "edges": edges,
        "internal_edges": internal,
        "crossings": crossings,
        "walkingareas": walkingareas,
        "junctions": junctions,
        "meta": meta(name),
    }


def format_info(data: dict) -> str:
    """:func:`info` as text for ``avtest networks show``."""
    x0, y0, x1, y1 = data["bbox"]
    lines = [
        f"network {data['name']}  ({data['path']})",
        f"bounding box  x {x0} .. {x1}, y {y0} .. {y1}",
        "edges:",
    ]
    for e in data["edges"]:
        lanes = ", ".join(
            f"{ln['id']} ({ln['length']} m{', sidewalk' if not ln['vehicles'] else ''})"
            for ln in e["lanes"]
        )
        lines.append(f"  {e['id']:<12} {e['from']} -> {e['to']}, {e['length']} m: {lanes}")
    lines.append("junctions:")
    for j in data["junctions"]:
        lines.append(f"  {j['id']:<12} {j['type']} at ({j['x']}, {j['y']})")
    if data["crossings"]:
        lines.append("crossings:")
        for c in data["crossings"]:
            lines.append(
                f"  {c['id']:<12} at {c['junction']}, over {' '.join(c['crosses'])}, "
                f"{c['length']} m long, {c['width']} m wide"
            )
    lines.append(
        f"{len(data['internal_edges'])} internal edges, {len(data['walkingareas'])} walking areas"
    )
    return "\n".join(lines)


def draw_network(ax, name: str | Path, labels: bool = True) -> None:
    """Draw a network's lanes, sidewalks, crossings and junctions on a matplotlib axis."""
    from matplotlib.patches import Polygon

    net = _read_net(name)
    for node in net.getNodes():
        shape = node.getShape()
        if len(shape) >= 3:
            ax.add_patch(
                Polygon(shape, closed=True, facecolor="#bbbbbb", edgecolor="none", zorder=1)
            )
        x, y = node.getCoord()
        ax.plot([x], [y], "o", color="black", markersize=3, zorder=5)
        if not labels:
            continue
        ax.annotate(
            f"{node.getID()} ({node.getType()})",
            (x, y),
            xytext=(4, 4),
            textcoords="offset points",
            fontsize=7,
            color="dimgray",
            zorder=6,
        )
    for e in net.getEdges(withInternal=True):
        function = e.getFunction()
        for lane in e.getLanes():
            xs, ys = zip(*lane.getShape())
            if function == "crossing":
                ax.plot(xs, ys, color="tab:blue", linewidth=6, alpha=0.6, zorder=4)
                ax.plot(xs, ys, color="white", linewidth=6, linestyle=(0, (0.4, 0.4)), zorder=4)
            elif function == "walkingarea":
                continue
            elif not lane.allows("passenger"):
                ax.plot(xs, ys, color="tab:green", linewidth=2, alpha=0.7, zorder=2)
            else:
                style = ":" if function == "internal" else "-"
                ax.plot(xs, ys, color="#333333", linewidth=1.5, linestyle=style, zorder=3)
        if not labels:
            continue
        if function == "crossing":
            (x, y) = e.getLanes()[0].getShape()[0]
            ax.annotate(e.getID(), (x, y), fontsize=7, color="tab:blue", zorder=6)
        elif function == "":
            # a third of the way along the edge, so the labels of opposite edges differ
            (ax0, ay0), (ax1, ay1) = (
                e.getLanes()[-1].getShape()[0],
                e.getLanes()[-1].getShape()[-1],
            )
            angle = math.degrees(math.atan2(ay1 - ay0, ax1 - ax0))
            if angle > 90 or angle <= -90:
                angle -= 180 if angle > 0 else -180
            ax.annotate(
                e.getID(),
                (ax0 + (ax1 - ax0) / 3, ay0 + (ay1 - ay0) / 3),
                fontsize=8,
                ha="center",
                va="center",
                rotation=angle,
                zorder=6,
            )


def plot(name: str | Path, out_png: str | Path, place: Any = None) -> Path:
    """Draw a network (lanes, sidewalks, crossings, junctions, edge ids) to a PNG, with one
    place's edges and lanes highlighted (``place``: a :class:`~avtest.sim.sumo.places.Place`);
    its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_png = Path(out_png)
    if not out_png.parent.is_dir():
        raise SimulationError(f"{out_png.parent}: no such directory")
    _read_net(name)  # a missing network is an error before any figure exists
    fig, ax = plt.subplots(figsize=(10, 7))
    try:
        draw_network(ax, name)
        title = "lanes (black), sidewalks (green), crossings (blue), junctions (grey)"
        if place is not None:
            _draw_place(ax, _read_net(name), place)
            title = f"{place.case} at {place.id} (orange)\n{title}"
        ax.set_aspect("equal")
        ax.set_title(f"{display_name(name)}: {title}")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        tmp = temporary_path(out_png)
        try:
            fig.savefig(tmp, format="png", dpi=120, bbox_inches="tight")
            os.replace(tmp, out_png)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    finally:
        plt.close(fig)
    return out_png


def _ids_in(value: Any) -> set[str]:
    """Every string in a place's ids (edge and lane ids among them)."""
    if isinstance(value, str):
        return {value}
    if isinstance(value, dict):
        return set().union(*(_ids_in(v) for v in value.values())) if value else set()
    if isinstance(value, (list, tuple)):
        return set().union(*(_ids_in(v) for v in value)) if value else set()
    return set()


def _draw_place(ax: Any, net: Any, place: Any) -> None:
    """A place's lanes in orange: every lane its ``ids`` name, and every lane of an edge they
    name none of whose lanes they name."""
    named = _ids_in(place.ids)
    for edge in net.getEdges(withInternal=True):
        lanes = edge.getLanes()
        listed = [lane for lane in lanes if lane.getID() in named]
        chosen = listed or (lanes if edge.getID() in named else [])
        for lane in chosen:
            xs, ys = zip(*lane.getShape())
            ax.plot(xs, ys, color="tab:orange", linewidth=5, alpha=0.55, zorder=7)


def show(name: str | Path, plot_png: str | Path | None = None, as_json: bool = False) -> str:
    """What ``avtest networks show`` prints: :func:`info` as text or JSON; draws *plot_png*."""
    data = info(name)
    if plot_png is not None:
        data["plot"] = str(plot(name, plot_png))
    if as_json:
        return json.dumps(data, indent=2)
    text = format_info(data)
    return text + (f"\nplot written to {data['plot']}" if plot_png is not None else "")


def route_overlay(steps: list[dict]) -> tuple[list[str], list[tuple[str, str]]]:
    """From a route test's logged steps: the SUT's path (its edges in order) and every closure
    that was in force at some step (``closures`` of the step messages)."""
    path: list[str] = []
    closures: set[tuple[str, str]] = set()
    for s in steps:
        edge = s.get("sut", {}).get("edge")
        if edge and (not path or path[-1] != edge):
            path.append(edge)
        for c in s.get("closures", ()):
            closures.add((str(c[0]), str(c[1])))
    return path, sorted(closures)


def draw_route_overlay(ax, network: str, steps: list[dict]) -> bool:
    """Draw the SUT's path (thick blue along its edges) and the closures (red crosses at the
    start of each closed connection's target edge, a line from its source) of a route test's log;
    False when the log has none (not a route test)."""
    from avtest.synthesis.road_network import read_route_network

    path, closures = route_overlay(steps)
    if not closures and not any("closures" in s for s in steps):
        return False
    net = read_route_network(network_path(network).resolve())
    for e in path:
        pts = net.shapes.get(e)
        if pts:
            ax.plot(
                [p[0] for p in pts],
                [p[1] for p in pts],
                color="#0969da",
                lw=4,
                alpha=0.35,
                zorder=5,
                solid_capstyle="round",
            )
    for s, t in closures:
        pts = net.shapes.get(t)
        src = net.shapes.get(s)
        if not pts:
            continue
        (x0, y0), (x1, y1) = pts[0], pts[-1]
        d = max(((x1 - x0) ** 2 + (y1 - y0) ** 2) ** 0.5, 1e-9)
        x, y = x0 + (x1 - x0) * 8.0 / d, y0 + (y1 - y0) * 8.0 / d
        if src:
            sx, sy = src[-1]
            ax.plot([sx, x], [sy, y], color="#cf222e", lw=1, alpha=0.7, zorder=6)
        ax.scatter([x], [y], marker="x", color="#cf222e", s=40, zorder=9)
    ax.plot([], [], color="#0969da", lw=4, alpha=0.35, label="SUT path")
    ax.scatter([], [], marker="x", color="#cf222e", label="closed connection")
    ax.legend(loc="upper right", fontsize=7)
    return True
