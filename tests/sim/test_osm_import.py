"""OpenStreetMap import (avtest networks import): zebra crossings, determinism, errors, the shipped
Helsinki extract and its campaign.

The nets are read back with xml.etree, not with avtest's helpers: a crossing's right of way is the
state of SUMO's connection from a walking area onto it (M: pedestrians first, m: they give way).
"""

from __future__ import annotations

import math
import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from avtest.cli import main
from avtest.sim import networks
from avtest.sim.sumo.left_turn import left_turn_places
from avtest.sim.sumo.pedestrian import crossing_places
from avtest.sim.sumo.places import RoadNetwork
from avtest.sim.sumo.stop_sign import stop_sign_places
from avtest.tomlfile import tomllib  # tomli before Python 3.11

REPO = Path(__file__).resolve().parents[2]
HELSINKI = REPO / "avtest" / "networks" / "helsinki"

LAT, LON = 60.0, 24.9
J = "1001"  # the junction's OSM node


def _lat_lon(east: float, north: float) -> tuple[float, float]:
    """The position ``east``, ``north`` metres from J."""
    return (
        LAT + north / 111320,
        LON + east / (111320 * math.cos(math.radians(LAT))),
    )


def _write_osm(path: Path, nodes: dict[str, tuple[float, float, dict]], ways: dict) -> Path:
    """An OSM file: nodes id → (east, north, tags) in metres from J; ways id → node ids (every
    way a residential street with sidewalks on both sides)."""
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', '<osm version="0.6" generator="test">']
    for ident, (east, north, tags) in nodes.items():
        lat, lon = _lat_lon(east, north)
        tag_xml = "".join(f'<tag k="{k}" v="{v}"/>' for k, v in tags.items())
        lines.append(
            f'<node id="{ident}" version="1" lat="{lat:.8f}" lon="{lon:.8f}">{tag_xml}</node>'
        )
    for ident, refs in ways.items():
        nds = "".join(f'<nd ref="{r}"/>' for r in refs)
        lines.append(
            f'<way id="{ident}" version="1">{nds}<tag k="highway" v="residential"/>'
            '<tag k="sidewalk" v="both"/></way>'
        )
    lines.append("</osm>")
    path.write_text("\n".join(lines) + "\n")
    return path


ARM = 120.0
ZEBRA = {"highway": "crossing", "crossing": "zebra"}
UNMARKED = {"highway": "crossing", "crossing": "unmarked"}
ZEBRA_REF = {"highway": "crossing", "crossing_ref": "zebra"}

# four ways, one per arm (their far ends 2001..2004), each with an OSM crossing node:
#   north: a zebra 8 m from J, east: an unmarked crossing 8 m from J,
#   south: crossing_ref=zebra 8 m from J, west: a zebra 30 m from J (past ZEBRA_REACH = 20 m)
# the junction and the far ends of its four arms (north, east, south, west)
ENDS = {
    J: (0.0, 0.0, {}),
    "2001": (0.0, ARM, {}),
    "2002": (ARM, 0.0, {}),
    "2003": (0.0, -ARM, {}),
    "2004": (-ARM, 0.0, {}),
}
FOUR_ARMS = {
    "nodes": {
        **ENDS,
        "3001": (0.0, 8.0, ZEBRA),
        "3002": (8.0, 0.0, UNMARKED),
        "3003": (0.0, -8.0, ZEBRA_REF),
        "3004": (-30.0, 0.0, ZEBRA),
    },
    "ways": {
        "501": [J, "3001", "2001"],
        "502": [J, "3002", "2002"],
        "503": [J, "3003", "2003"],
        "504": [J, "3004", "2004"],
    },
}
WAY_OF_ARM = {"2001": "501", "2002": "502", "2003": "503", "2004": "504"}
EXPECTED_STATE = {"2001": "M", "2002": "m", "2003": "M", "2004": "m"}


def _crossings_by_arm(net_xml: Path, junction: str) -> dict[str, dict]:
    """The crossings of ``junction``, by the far end of the arm they cross: their id, the edges
    they cross and the states of the connections from walking areas onto them."""
    root = ET.parse(net_xml).getroot()
    ends = {
        e.get("id"): {e.get("from"), e.get("to")} - {junction}
        for e in root.iter("edge")
        if e.get("function") is None
    }
    states: dict[str, set[str]] = {}
    for c in root.iter("connection"):
        if re.fullmatch(rf":{junction}_w\d+", c.get("from", "")):
            states.setdefault(c.get("to"), set()).add(c.get("state"))
    found = {}
    for e in root.iter("edge"):
        if e.get("function") != "crossing" or not e.get("id").startswith(f":{junction}_c"):
            continue
        crossed = e.get("crossingEdges").split()
        (arm,) = set().union(*(ends[c] for c in crossed))  # one arm per crossing
        assert arm not in found, f"two crossings over the arm to {arm}"
        found[arm] = {"id": e.get("id"), "edges": crossed, "states": states.get(e.get("id"))}
    return found


@pytest.fixture(scope="module")
def four_arms(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("osm")
    osm = _write_osm(folder / "four.osm", FOUR_ARMS["nodes"], FOUR_ARMS["ways"])
    return networks.import_osm(osm)


def test_import_keeps_osm_ids_and_writes_beside_the_input(four_arms):
    assert four_arms.name == "four.net.xml"
    assert sorted(p.name for p in four_arms.parent.iterdir()) == ["four.net.xml", "four.osm"]
    root = ET.parse(four_arms).getroot()
    junctions = {j.get("id"): j.get("type") for j in root.iter("junction")}
    assert junctions[J] == "priority"
    assert {"2001", "2002", "2003", "2004"} <= set(junctions)
    for e in root.iter("edge"):
        if e.get("function") is None:
            (end,) = {e.get("from"), e.get("to")} - {J}
            assert re.fullmatch(rf"-?{WAY_OF_ARM[end]}(#\d+)?", e.get("id")), e.get("id")


def test_osm_zebras_within_reach_give_pedestrians_the_right_of_way(four_arms):
    crossings = _crossings_by_arm(four_arms, J)
    assert set(crossings) == set(EXPECTED_STATE)
    for arm, crossing in crossings.items():
        assert crossing["states"] == {EXPECTED_STATE[arm]}, (arm, crossing)
        for edge in crossing["edges"]:
            assert re.fullmatch(rf"-?{WAY_OF_ARM[arm]}(#\d+)?", edge)


def test_pedestrian_places_only_at_the_zebras(four_arms):
    crossings = _crossings_by_arm(four_arms, J)
    places = crossing_places(RoadNetwork.open(four_arms))
    by_crossing: dict[str, list] = {}
    for p in places:
        by_crossing.setdefault(p.ids["crossing"], []).append(p)
    assert set(by_crossing) == {c["id"] for c in crossings.values()}
    for arm, crossing in crossings.items():
        at = by_crossing[crossing["id"]]
        # a car from this arm into the junction, and one from the opposite arm out over it
        assert len(at) == 2, [p.id for p in at]
        for p in at:
            give_way = [q for q in p.problems if "give way" in q]
            if EXPECTED_STATE[arm] == "M":
                assert p.usable, (p.id, p.problems)
            else:
                assert give_way, (p.id, p.problems)


def test_a_zebra_on_one_side_of_a_through_way_marks_only_that_side(tmp_path):
    """Way 601 runs south → J → north with a zebra 8 m north of J; way 602 runs west → J → east
    without crossings. OSM marks one crossing, the north one: the south crossing (the same OSM
    way, on the other side of J, 8 m from the zebra) is not a zebra."""
    nodes = {**ENDS, "3001": (0.0, 8.0, ZEBRA)}
    ways = {"601": ["2003", J, "3001", "2001"], "602": ["2004", J, "2002"]}
    net = networks.import_osm(_write_osm(tmp_path / "through.osm", nodes, ways))
    crossings = _crossings_by_arm(net, J)
    states = {arm: c["states"] for arm, c in crossings.items()}
    assert states == {"2001": {"M"}, "2002": {"m"}, "2003": {"m"}, "2004": {"m"}}


# --- determinism ---------------------------------------------------------------------------------


def test_importing_twice_gives_the_same_bytes(four_arms, tmp_path):
    again = tmp_path / "elsewhere"
    again.mkdir()
    shutil.copyfile(four_arms.with_name("four.osm"), again / "four.osm")
    second = networks.import_osm(again / "four.osm", again / "four.net.xml")
    assert second.read_bytes() == four_arms.read_bytes()
    assert str(tmp_path).encode() not in second.read_bytes()
    assert b"generated on" not in second.read_bytes()


def test_helsinki_rebuilds_to_the_committed_net(tmp_path):
    assert "helsinki" in networks.available()
    (built,) = networks.build("helsinki", out_dir=tmp_path)
    assert built == tmp_path / "helsinki.net.xml"
    assert built.read_bytes() == (HELSINKI / "helsinki.net.xml").read_bytes(), (
        "avtest/networks/helsinki/helsinki.net.xml is stale: run 'avtest networks build helsinki'"
    )
    assert [p.name for p in tmp_path.iterdir()] == ["helsinki.net.xml"]


# --- errors --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "args, message",
    [
        (["missing.osm"], "missing.osm: no such file"),
        (["roads.txt"], "roads.txt: not an .osm file"),
        (["good.osm", "--out", "good.xml"], "good.xml: the output must be a .net.xml file"),
        (["good.osm", "--out", "nowhere/good.net.xml"], "nowhere: no such directory"),
        (["bad.osm"], "netconvert failed on bad.osm"),
    ],
)
def test_import_errors_are_one_line_and_leave_nothing(args, message, tmp_path, capsys, monkeypatch):
    _write_osm(tmp_path / "good.osm", FOUR_ARMS["nodes"], FOUR_ARMS["ways"])
    (tmp_path / "bad.osm").write_text("<osm><node")
    (tmp_path / "roads.txt").write_text("<osm/>\n")
    before = sorted(p.name for p in tmp_path.iterdir())
    monkeypatch.chdir(tmp_path)
    assert main(["networks", "import", *args]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith(f"error: {message}"), captured.err
    assert captured.err.count("\n") == 1 and captured.err.endswith("\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_cli_import_writes_the_net(tmp_path, capsys):
    osm = _write_osm(tmp_path / "good.osm", FOUR_ARMS["nodes"], FOUR_ARMS["ways"])
    out = tmp_path / "named.net.xml"
    assert main(["networks", "import", str(osm), "--out", str(out)]) == 0
    assert capsys.readouterr().out.startswith(str(out))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["good.osm", "named.net.xml"]
    assert _crossings_by_arm(out, J)["2001"]["states"] == {"M"}


# --- the shipped extract -------------------------------------------------------------------------


def test_helsinki_extract_is_licensed_osm_xml():
    license_text = (HELSINKI / "LICENSE.md").read_text()
    assert "ODbL" in license_text or "Open Database License" in license_text
    assert "OpenStreetMap contributors" in license_text
    root = ET.parse(HELSINKI / "helsinki.osm").getroot()
    assert root.tag == "osm" and root.get("version") == "0.6"
    assert root.get("generator")
    assert root.find("node") is not None and root.find("way") is not None


def test_helsinki_extract_is_what_its_license_file_says():
    """LICENSE.md: every way tagged highway with a node in the box (24.9469 ± 0.0030 E,
    60.1781 ± 0.0015 N), with the nodes its (clipped) source has: 7 ways reach past the source's
    edge and miss 31 nodes, among them the car road 81150596."""
    root = ET.parse(HELSINKI / "helsinki.osm").getroot()
    nodes = {n.get("id"): (float(n.get("lon")), float(n.get("lat"))) for n in root.iter("node")}

    def in_box(ref: str) -> bool:
        lon, lat = nodes[ref]
        return abs(lon - 24.9469) <= 0.0030 + 1e-7 and abs(lat - 60.1781) <= 0.0015 + 1e-7

    not_roads, incomplete, outside = [], {}, []
    for way in root.iter("way"):
        tags = {t.get("k"): t.get("v") for t in way.iter("tag")}
        refs = [nd.get("ref") for nd in way.iter("nd")]
        if "highway" not in tags:
            not_roads.append(way.get("id"))
        missing = [r for r in refs if r not in nodes]
        if missing:
            incomplete[way.get("id")] = f"{len(missing)} of {len(refs)} nodes missing"
        if not any(in_box(r) for r in refs if r in nodes):
            outside.append(way.get("id"))
    assert not_roads == []
    assert outside == []
    assert len(incomplete) == 7 and "81150596" in incomplete
    missing_nodes = {
        nd.get("ref") for nd in root.iter("nd") if nd.get("ref") not in nodes
    }  # distinct: one is on two ways
    assert len(missing_nodes) == 31
    text = (HELSINKI / "LICENSE.md").read_text()
    assert "7 of these ways" in text and "31" in text and "81150596" in text


def test_package_data_ships_the_extract_and_its_license():
    data = tomllib.loads((REPO / "pyproject.toml").read_text())
    patterns = data["tool"]["setuptools"]["package-data"]["avtest"]
    assert "networks/*/*.osm" in patterns
    assert "networks/*/LICENSE.md" in patterns
    package = REPO / "avtest"
    shipped = {p for pattern in patterns for p in package.glob(pattern)}
    assert {HELSINKI / "helsinki.osm", HELSINKI / "LICENSE.md"} <= shipped
    assert HELSINKI / "helsinki.net.xml" in shipped


# --- the campaign --------------------------------------------------------------------------------

PEDESTRIAN, LEFT_TURN = "t2", "wait_car ‖ wait_ped"


@pytest.fixture(scope="module")
def helsinki_campaign(tmp_path_factory) -> dict:
    from avtest.campaign.executors import Executor
    from avtest.campaign.runner import run_campaign

    out = tmp_path_factory.mktemp("helsinki") / "out"
    return run_campaign(REPO / "campaigns" / "helsinki.toml", out, executor=Executor(workers=2))


def _helsinki_usable() -> dict[str, set[str]]:
    road = RoadNetwork.open(HELSINKI / "helsinki.net.xml")
    return {
        PEDESTRIAN: {p.id for p in crossing_places(road) if p.usable},
        LEFT_TURN: {p.id for p in left_turn_places(road) if p.usable},
    }


def test_helsinki_campaign_runs_at_every_usable_place(helsinki_campaign):
    runs = helsinki_campaign["runs"]
    usable = _helsinki_usable()
    assert all(usable.values()), usable
    assert {r["test"] for r in runs} == set(usable)
    for test, places in usable.items():
        clean = {r["place"] for r in runs if r["test"] == test and not r["faults"]}
        faulty = {r["place"] for r in runs if r["test"] == test and r["faults"]}
        assert clean == places, test
        assert faulty == places, test


def test_helsinki_pedestrian_places_are_at_crossings_pedestrians_have_first(helsinki_campaign):
    root = ET.parse(HELSINKI / "helsinki.net.xml").getroot()
    states: dict[str, set[str]] = {}
    for c in root.iter("connection"):
        if re.fullmatch(r":\d+_w\d+", c.get("from", "")) and re.search(r"_c\d+$", c.get("to")):
            states.setdefault(c.get("to"), set()).add(c.get("state"))
    for r in helsinki_campaign["runs"]:
        if r["test"] == PEDESTRIAN:
            crossing = ":" + r["place"].split("@")[0]
            assert states[crossing] == {"M"}, r["place"]


def test_helsinki_verdicts(helsinki_campaign):
    runs = helsinki_campaign["runs"]
    for r in runs:
        if not r["faults"]:
            assert r["verdict"] == "pass", r
    for test in (PEDESTRIAN, LEFT_TURN):
        faulty = [r for r in runs if r["test"] == test and r["faults"]]
        assert faulty and all(r["faults"] == ["planner_ignores_pedestrians"] for r in faulty)
        assert any(r["verdict"] == "fail" for r in faulty), test
        assert all(r["verdict"] != "error" for r in faulty), test


def test_helsinki_run_logs_name_place_and_network(helsinki_campaign):
    from avtest.logs.mcap_log import RunLog

    for r in helsinki_campaign["runs"]:
        meta = RunLog.open(r["log"]).meta
        assert meta["place"] == r["place"]
        assert meta["network"] == "helsinki"
        assert meta["test"] == r["test"] and meta["seed"] == r["seed"]
        assert meta["case"] == ("pedestrian" if r["test"] == PEDESTRIAN else "left_turn")


# --- stop signs ----------------------------------------------------------------------------------


def _stop_osm(path: Path, all_way: bool) -> Path:
    """A through road (way 10, west-east) and a side road from the south (way 11) meeting at
    node 1; a stop sign 8 m before the junction on the side road (``stop=all`` if all_way, and
    then one on every approach)."""
    lat0, lon0 = 60.0, 24.9

    def at(dx: float, dy: float) -> tuple[float, float]:
        return lat0 + dy / 111320, lon0 + dx / (111320 * math.cos(math.radians(lat0)))

    nodes = {1: (0, 0), 2: (-120, 0), 3: (120, 0), 4: (0, -120), 5: (0, -8)}
    signs = {5}
    if all_way:
        nodes |= {6: (-8, 0), 7: (8, 0)}
        signs |= {6, 7}
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', '<osm version="0.6" generator="test">']
    for ident, (x, y) in nodes.items():
        lat, lon = at(x, y)
        tags = ""
        if ident in signs:
            tags = '<tag k="highway" v="stop"/>' + ('<tag k="stop" v="all"/>' if all_way else "")
        lines.append(f'<node id="{ident}" lat="{lat:.7f}" lon="{lon:.7f}">{tags}</node>')
    through = "".join(f'<nd ref="{n}"/>' for n in ((2, 6, 1, 7, 3) if all_way else (2, 1, 3)))
    lines.append(f'<way id="10">{through}<tag k="highway" v="secondary"/></way>')
    lines.append(
        '<way id="11"><nd ref="4"/><nd ref="5"/><nd ref="1"/>'
        '<tag k="highway" v="residential"/></way>'
    )
    lines.append("</osm>")
    path.write_text("\n".join(lines))
    return path


def _junction_type(net: Path, node: str) -> str:
    root = ET.parse(net).getroot()
    return next(j.get("type") for j in root.iter("junction") if j.get("id") == node)


def test_an_osm_stop_sign_makes_its_side_road_stop(tmp_path):
    net = networks.import_osm(_stop_osm(tmp_path / "stop.osm", all_way=False))
    assert _junction_type(net, "1") == "priority_stop"
    root = ET.parse(net).getroot()
    side = [
        c.get("state") for c in root.iter("connection") if c.get("from") == "11" and c.get("via")
    ]
    through = [
        c.get("state")
        for c in root.iter("connection")
        if c.get("from", "").lstrip("-").startswith("10") and c.get("via") and c.get("dir") == "s"
    ]
    assert side and set(side) == {"s"}  # every turn out of the side road is a stop
    assert through and "s" not in through  # the through road does not stop
    places = [p for p in stop_sign_places(RoadNetwork.open(net)) if p.usable]
    assert [p.ids["sut"]["in"] for p in places] == ["11"]


def test_stop_all_makes_an_all_way_stop(tmp_path):
    net = networks.import_osm(_stop_osm(tmp_path / "allway.osm", all_way=True))
    assert _junction_type(net, "1") == "allway_stop"


def test_without_a_sign_the_junction_keeps_netconverts_type(tmp_path):
    osm = _stop_osm(tmp_path / "none.osm", all_way=False)
    osm.write_text(osm.read_text().replace('<tag k="highway" v="stop"/>', ""))
    assert _junction_type(networks.import_osm(osm), "1") == "priority"
