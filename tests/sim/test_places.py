"""Places found from a network's geometry (:mod:`avtest.sim.sumo.places` and the finders of the
pedestrian, left-turn and lane-change groundings), checked against truth found another way:
networks netgenerate builds here (held out: no file of the repository names or describes them),
their geometry read with sumolib directly and computed by hand, SUMO's own pedestrians walking
the places' paths, and runs of the cases at the places found."""

from __future__ import annotations

import functools
import math
import os
import re
import subprocess
from pathlib import Path

import pytest
import sumolib

from avtest.campaign.files import load_campaign
from avtest.campaign.verdict import judge
from avtest.errors import SimulationError
from avtest.sim import networks
from avtest.sim.groundings import grounding_class, run_case
from avtest.sim.sumo import SumoSession
from avtest.sim.sumo.common import DETERMINISTIC_PEDESTRIANS, PEDESTRIAN_TYPE
from avtest.sim.sumo.lane_change import stretch_places
from avtest.sim.sumo.left_turn import left_turn_places
from avtest.sim.sumo.pedestrian import crossing_places
from avtest.sim.sumo.places import (
    RoadNetwork,
    distance_to_polygon,
    resolve_net_file,
    strip_span,
)
from avtest.sim.systems import make_sut

from .writers import Recorder

REPO = Path(__file__).resolve().parents[2]
CAMPAIGNS = REPO / "campaigns"

WALK = 1.5  # m/s: the pedestrian tester's walk
DT = 0.25  # s: one discrete step
H = 0.05  # s: one SUMO step
HALF_STEP = WALK * DT / 2  # 0.1875 m: where the tester waits, before the crossing
MERGE_ZONE = 30.0 + 11 * 2.0 * 6.0  # origin + (track 10 + 1) cells of 2 s at the slowest 6 m/s
FINDERS = {
    "pedestrian": crossing_places,
    "left_turn": left_turn_places,
    "lane_change": stretch_places,
}

# --- held-out networks, built by netgenerate -------------------------------------------------

GRID = ["--grid", "--sidewalks.guess", "--crossings.guess"]
ALLWAY = ["--default-junction-type", "allway_stop"]
# 2 x 3 junctions, 110 m and 130 m arms, 60 m arms attached at the fringe (every junction has
# four arms), one lane each way
HELD = [
    "--grid.x-number=2",
    "--grid.y-number=3",
    "--grid.x-length=110",
    "--grid.y-length=130",
    "--grid.attach-length=60",
    "-L",
    "1",
]
NETWORKS = {
    # the grid of all-way stops
    "held": [*GRID, *ALLWAY, *HELD],
    # the same grid with priority junctions (the turns yield to the road with priority) and
    # with traffic lights
    "prio": [*GRID, "--default-junction-type", "priority", *HELD],
    "signal": [*GRID, "--default-junction-type", "traffic_light", *HELD],
    # 2 x 3 all-way stops, 110 m and 190 m arms, two lanes each way (long enough to merge)
    "wide": [
        *GRID,
        *ALLWAY,
        "--grid.x-number=2",
        "--grid.y-number=3",
        "--grid.x-length=110",
        "--grid.y-length=190",
        "-L",
        "2",
    ],
    # a straight road west-east through one all-way stop with a crossing, 120 m arms
    "line": [
        *GRID,
        *ALLWAY,
        "--grid.x-number=3",
        "--grid.y-number=1",
        "--grid.length=120",
        "-L",
        "1",
    ],
    # 3 x 3 all-way stops 30 m apart, two lanes each way: every approach too short
    "short": [*GRID, *ALLWAY, "--grid.number=3", "--grid.length=30", "-L", "2"],
    # five arms around an (unregulated) centre, at angles no grid has
    "spider": [
        "--spider",
        "--spider.arm-number=5",
        "--spider.circle-number=1",
        "--spider.space-radius=110",
        "--sidewalks.guess",
        "--crossings.guess",
        *ALLWAY,
    ],
}


def _sumo_bin(tool: str) -> Path:
    import sumo

    return Path(sumo.SUMO_HOME) / "bin" / tool


def _generate(root: Path, name: str, options: list[str]) -> dict[str, Path]:
    """Network ``name`` as netgenerate makes it (``raw``: its guessed crossings give way to
    cars) and the same network rebuilt by netconvert from netgenerate's plain XML with every
    crossing giving pedestrians priority, as the shipped networks' .con.xml files do (``zebra``);
    each ``.net.xml`` in a folder of its own name."""
    import sumo

    env = {**os.environ, "SUMO_HOME": sumo.SUMO_HOME}
    raw = root / f"{name}_raw" / f"{name}_raw.net.xml"
    zebra = root / name / f"{name}.net.xml"
    plain = root / "plain" / name
    for folder in (raw.parent, zebra.parent, plain.parent):
        folder.mkdir(parents=True, exist_ok=True)
    run = {"check": True, "capture_output": True, "env": env}
    subprocess.run(
        [_sumo_bin("netgenerate"), *options, "-o", raw, "--plain-output-prefix", plain], **run
    )
    con = Path(f"{plain}.con.xml")
    con.write_text(con.read_text().replace('priority="0"', 'priority="1"'))
    subprocess.run(
        [
            _sumo_bin("netconvert"),
            "-n",
            f"{plain}.nod.xml",
            "-e",
            f"{plain}.edg.xml",
            "-x",
            con,
            "--offset.disable-normalization",
            "-o",
            zebra,
        ],
        **run,
    )
    return {"raw": raw, "zebra": zebra}


@pytest.fixture(scope="session")
def nets(tmp_path_factory) -> dict[str, Path]:
    """The held-out networks (their ``.net.xml``): ``<name>`` with crossings that give
    pedestrians priority, ``<name>_raw`` as netgenerate makes them."""
    root = tmp_path_factory.mktemp("places")
    out = {}
    for name, options in NETWORKS.items():
        built = _generate(root, name, options)
        out[name], out[f"{name}_raw"] = built["zebra"], built["raw"]
    return out


@functools.cache
def _places(case: str, net: Path) -> list:
    """The places of ``case`` on a network (a ``.net.xml`` or its folder), found once."""
    return FINDERS[case](RoadNetwork.open(net))


def _usable(case: str, net: Path) -> list:
    return [p for p in _places(case, net) if p.usable]


def _sumolib(net: Path):
    """The network read by sumolib itself (not through avtest's RoadNetwork)."""
    return sumolib.net.readNet(str(net), withInternal=True, withPedestrianConnections=True)


# --- shipped networks ------------------------------------------------------------------------


def _shipped(name: str) -> Path:
    return networks.network_path(name).parent


def test_crosswalk_first_place_is_the_documented_approach():
    place = _places("pedestrian", _shipped("crosswalk"))[0]
    ids = place.ids
    assert place.id == "cw_c0@east_1" and place.usable
    assert ids["route"] == ["east_1", "east_2"]
    assert ids["crossing_span"] == [78.0, 82.0]
    assert ids["kerb"] == ":cw_w1" and ids["walk"] == ["east_1", "west_2"]


def test_two_lane_has_exactly_one_lane_change_place():
    (place,) = _places("lane_change", _shipped("two_lane"))
    assert place.id == "road:0-1" and place.usable
    assert place.ids["lanes"] == ["road_0", "road_1"]


def test_four_way_has_four_left_turns_and_eight_crossing_approaches():
    folder = _shipped("four_way")
    assert len(_usable("left_turn", folder)) == len(_places("left_turn", folder)) == 4
    assert len(_usable("pedestrian", folder)) == len(_places("pedestrian", folder)) == 8


def test_a_network_folder_and_its_file_are_one_network(nets, tmp_path):
    folder = nets["line"].parent
    assert resolve_net_file(folder) == nets["line"]
    assert RoadNetwork.open(folder) is RoadNetwork.open(nets["line"])
    with pytest.raises(SimulationError, match="no such .net.xml"):
        resolve_net_file(tmp_path)


def test_a_network_is_read_again_when_its_file_changes_and_by_any_name(nets, tmp_path, monkeypatch):
    import shutil

    path = tmp_path / "mine.net.xml"
    shutil.copy(nets["line"], path)
    first = RoadNetwork.open(path)
    assert RoadNetwork.open(path) is first
    monkeypatch.chdir(tmp_path)
    assert RoadNetwork.open("mine.net.xml") is first  # a relative name of the same file
    assert RoadNetwork.open(Path(".") / "mine.net.xml") is first
    shutil.copy(nets["wide"], path)
    os.utime(path, ns=(first.key[2] + 10**9, first.key[2] + 10**9))
    changed = RoadNetwork.open("mine.net.xml")
    assert changed is not first
    assert {e.getID() for e in changed.net.getEdges()} == {
        e.getID() for e in _sumolib(nets["wide"]).getEdges()
    }
    assert RoadNetwork.open(path) is changed
    path.unlink()
    with pytest.raises(SimulationError, match="no such .net.xml"):
        RoadNetwork.open("mine.net.xml")
    gone = tmp_path / "gone"
    gone.mkdir()
    monkeypatch.chdir(gone)
    gone.rmdir()  # a working directory that no longer exists: an absolute name still opens
    assert RoadNetwork.open(nets["line"]) is RoadNetwork.open(nets["line"])


# --- geometry helpers ------------------------------------------------------------------------


class _Lane:
    """A sumolib-like lane: a polyline and SUMO's length of it."""

    def __init__(self, shape, length=None):
        self.shape = shape
        self.length = length if length is not None else math.dist(shape[0], shape[-1])

    def getShape(self):
        return self.shape

    def getLength(self):
        return self.length


@pytest.mark.parametrize(
    "lane, expected",
    [
        # along x through a strip 4 m wide around x = 50 (a crossing from y = -10 up to 10)
        (_Lane([(0.0, 0.0), (100.0, 0.0)]), (48.0, 52.0, 10.0)),
        # the same drawn lane, 10 % longer in SUMO's metres: offsets in SUMO's metres
        (_Lane([(0.0, 0.0), (100.0, 0.0)], 110.0), (52.8, 57.2, 10.0)),
        # at 45 degrees: inside while |d / sqrt(2) - 50| <= 2, nearest the centre at (50, 50)
        (_Lane([(0.0, 0.0), (100.0, 100.0)]), (48 * 2**0.5, 52 * 2**0.5, 60.0)),
    ],
)
def test_strip_span_is_where_a_lane_runs_through_a_crossing(lane, expected):
    first, last, along = strip_span(lane, (50.0, -10.0), (50.0, 70.0), 2.0)
    assert (first, last, along) == pytest.approx(expected, abs=0.06)


def test_strip_span_of_a_lane_that_misses_the_crossing_is_none():
    lane = _Lane([(0.0, 20.0), (40.0, 20.0)])
    assert strip_span(lane, (50.0, -10.0), (50.0, 70.0), 2.0) is None


@pytest.mark.parametrize(
    "point, distance", [((0.5, 0.5), 0.0), ((3.0, 0.5), 2.0), ((-1, -1), 2**0.5)]
)
def test_distance_to_polygon(point, distance):
    square = [(0, 0), (1, 0), (1, 1), (0, 1)]
    assert distance_to_polygon(point, square) == pytest.approx(distance)


# --- the finders on held-out networks -------------------------------------------------------


@pytest.mark.parametrize(
    "net, case",
    [
        ("held", "pedestrian"),
        ("held", "left_turn"),
        ("wide", "pedestrian"),
        ("wide", "left_turn"),
        ("wide", "lane_change"),
        ("line", "pedestrian"),
        ("spider", "pedestrian"),
    ],
)
def test_every_finder_lists_usable_places_on_held_out_networks(nets, net, case):
    folder = nets[net].parent
    assert not (folder / "meta.json").exists()  # nothing but netgenerate's .net.xml
    assert _usable(case, folder)


@pytest.mark.parametrize("case", sorted(FINDERS))
def test_each_grounding_finds_its_places_with_its_finder(nets, case):
    network = RoadNetwork.open(nets["wide"])  # what a campaign and a run ask
    assert grounding_class(case, "sumo").places(network) == _places(case, nets["wide"])


@pytest.mark.parametrize("net", ["held", "wide", "line", "short", "spider"])
@pytest.mark.parametrize("case", sorted(FINDERS))
def test_place_ids_are_unique_per_case_and_network(nets, net, case):
    """A campaign names a place by its id (Place: unique per case and network)."""
    ids = [p.id for p in _places(case, nets[net])]
    twice = sorted({i for i in ids if ids.count(i) > 1})
    assert not twice, f"{case} on {net}: the ids {twice} name more than one place"


def _straight_crossing_approaches(net: Path) -> set[str]:
    """Found with sumolib alone: each crossing and each approach whose rightmost car lane goes
    straight through the crossing's junction over the crossed road (its approach arm or its
    exit arm), as ``<crossing>@<approach>``."""
    n = _sumolib(net)
    out = set()
    for crossing in (e for e in n.getEdges(withInternal=True) if e.getFunction() == "crossing"):
        crossed = {e.getID() for e in crossing.getCrossingEdges()}
        node = crossing.getFromNode()
        for approach in node.getIncoming():
            lanes = [lane for lane in approach.getLanes() if lane.allows("passenger")]
            if approach.getFunction() or not lanes:
                continue
            for c in lanes[0].getOutgoing():
                road = {approach.getID(), c.getToLane().getEdge().getID()}
                if c.getDirection() == "s" and road & crossed:
                    out.add(f"{crossing.getID().lstrip(':')}@{approach.getID()}")
    return out


@pytest.mark.parametrize("net", ["held", "wide", "line"])
def test_pedestrian_places_are_every_straight_drive_over_a_crossing(nets, net):
    expected = _straight_crossing_approaches(nets[net])
    assert len(expected) >= 2
    assert {p.id for p in _places("pedestrian", nets[net])} == expected


def _hand_geometry(net: Path, ids: dict) -> dict:
    """The pedestrian place's geometry by hand on a straight, axis-aligned route: where the car
    lane's centre enters and leaves the crossing's strip (the crossing lane's coordinate ± half
    its width) in metres along the route (the lanes' lengths), where on the crossing lane the
    car lane's centre is, which kerb is on the car's right, and which side each sidewalk of the
    walk is on (+1 right of the car, -1 left)."""
    n = _sumolib(net)
    approach = n.getEdge(ids["route"][0]).getLane(ids["lane_index"])
    exit_edge = n.getEdge(ids["route"][1])
    (c,) = [c for c in approach.getOutgoing() if c.getToLane().getEdge() is exit_edge]
    via = n.getLane(c.getViaLaneID())
    assert [o.getToLane() for o in via.getOutgoing()] == [c.getToLane()]  # one internal lane
    pieces = [approach, via, c.getToLane()]
    xs = {round(x, 6) for x, _ in approach.getShape()}
    axis = 1 if len(xs) == 1 else 0  # the route runs along y (1) or x (0)
    across = 1 - axis
    for piece in pieces:  # straight along the axis: the hand computation holds
        assert len({round(p[across], 6) for p in piece.getShape()}) == 1, piece.getID()
    start, end = pieces[0].getShape()[0][axis], pieces[-1].getShape()[-1][axis]
    sign = 1.0 if end > start else -1.0
    crossing = n.getEdge(ids["crossing"]).getLanes()[0]
    a, b = crossing.getShape()[0], crossing.getShape()[-1]
    assert a[axis] == pytest.approx(b[axis])  # the crossing is square to the road
    centre, half = a[axis], crossing.getWidth() / 2

    def along(coordinate: float) -> float:
        offset = 0.0
        for piece in pieces:
            c0, c1 = piece.getShape()[0][axis], piece.getShape()[-1][axis]
            if min(c0, c1) - 1e-6 <= coordinate <= max(c0, c1) + 1e-6:
                return offset + abs(coordinate - c0) * piece.getLength() / abs(c1 - c0)
            offset += piece.getLength()
        raise AssertionError(f"{coordinate} is not on the route")

    car = approach.getShape()[0][across]
    heading = (sign, 0.0) if axis == 0 else (0.0, sign)
    right = (heading[1], -heading[0])

    def side(coordinate: float) -> int:
        return 1 if (coordinate - car) * right[across] > 0 else -1

    def sidewalk(edge: str) -> float:
        (lane,) = [x for x in n.getEdge(edge).getLanes() if x.getPermissions() == {"pedestrian"}]
        return lane.getShape()[0][across]

    scale = crossing.getLength() / math.dist(a, b)
    return {
        "crossing_span": [along(centre - sign * half), along(centre + sign * half)],
        "route_length": sum(p.getLength() for p in pieces),
        "stand_at": abs(car - a[across]) * scale,
        "crossing_forward": side(a[across]) == 1,
        "walk_sides": [side(sidewalk(e)) for e in ids["walk"]],
        "crossed": {e.getID() for e in n.getEdge(ids["crossing"]).getCrossingEdges()},
    }


@pytest.mark.parametrize("net", ["held", "wide", "line"])
def test_crossing_span_and_stand_at_match_the_hand_computed_geometry(nets, net):
    places = _places("pedestrian", nets[net])
    assert places
    for p in places:
        hand = _hand_geometry(nets[net], p.ids)
        assert p.ids["crossing_span"] == pytest.approx(hand["crossing_span"], abs=0.1), p.id
        assert p.ids["route_length"] == pytest.approx(hand["route_length"], abs=0.01), p.id
        assert p.ids["stand_at"] == pytest.approx(hand["stand_at"], abs=0.1), p.id
        assert p.ids["crossing_forward"] == hand["crossing_forward"], p.id
        # the tester starts on the sidewalk on the car's right and ends on the one on its left,
        # both of the crossed road
        assert hand["walk_sides"] == [1, -1], p.id
        assert set(p.ids["walk"]) <= hand["crossed"], p.id


# --- where the tester waits, against SUMO's pedestrians --------------------------------------


def _place_with(net: Path, forward: bool):
    return next(p for p in _places("pedestrian", net) if p.ids["sidewalk_forward"] is forward)


def _walker(sim: SumoSession, ids: dict) -> None:
    """A pedestrian 2 m before the kerb on the place's walk, walking WALK exactly."""
    sim.vehicle_type(PEDESTRIAN_TYPE, base="DEFAULT_PEDTYPE", speed_factor=1.0, speed_deviation=0.0)
    pos = ids["sidewalk_length"] - 2.0 if ids["sidewalk_forward"] else 2.0
    sim.add_person("p", ids["walk"][0], pos, ids["walk"], ids["arrival"], ptype=PEDESTRIAN_TYPE)
    sim.set_person_speed("p", WALK)
    sim.step()


def _walk_to_crossing(net: Path, ids: dict) -> list[tuple[str, float]]:
    """(edge, position) of a pedestrian walking the place's walk at WALK, every SUMO step until
    it is on the crossing."""
    trail = []
    with SumoSession(net, H, 1, extra=DETERMINISTIC_PEDESTRIANS) as sim:
        _walker(sim, ids)
        for _ in range(400):
            s = sim.person_state("p")
            trail.append((s["edge"], s["lane_pos"]))
            if s["edge"] == ids["crossing"]:
                return trail
            sim.step()
    raise AssertionError(f"the pedestrian never reached {ids['crossing']}: {trail[-1]}")


@pytest.mark.parametrize("forward", [True, False], ids=["forward kerb", "backward kerb"])
@pytest.mark.parametrize("net", ["held", "spider"])
def test_hold_at_is_half_a_step_before_the_crossing_on_sumos_walking_path(nets, net, forward):
    place = _place_with(nets[net], forward)
    ids = place.ids
    trail = _walk_to_crossing(nets[net], ids)
    edges = [e for i, (e, _) in enumerate(trail) if i == 0 or trail[i - 1][0] != e]
    assert edges == [ids["walk"][0], ids["kerb"], ids["crossing"]], place.id
    kerb = [pos for e, pos in trail if e == ids["kerb"]]
    step = WALK * H
    if forward:  # SUMO counts up to the path's length: the last position and the step's rest
        assert kerb == sorted(kerb)
        crossing_length = _sumolib(nets[net]).getLane(ids["crossing_lane"]).getLength()
        on = trail[-1][1]
        into = on if ids["crossing_forward"] else crossing_length - on
        path = kerb[-1] + step - into
        assert path - 2 * HALF_STEP < ids["hold_at"] < path, place.id
        assert ids["hold_at"] == pytest.approx(path - HALF_STEP, abs=0.01), place.id
    else:  # down to 0: the first position and what the step took off the sidewalk
        assert kerb == sorted(kerb, reverse=True)
        last_sidewalk = [pos for e, pos in trail if e == ids["walk"][0]][-1]
        path = kerb[0] + step - last_sidewalk
        assert 0.0 < ids["hold_at"] < 2 * HALF_STEP < path, place.id
        assert ids["hold_at"] == pytest.approx(HALF_STEP, abs=0.01), place.id


@pytest.mark.parametrize("forward", [True, False], ids=["forward kerb", "backward kerb"])
@pytest.mark.parametrize("net", ["held", "spider"])
def test_one_discrete_step_from_hold_at_takes_the_tester_onto_the_crossing(nets, net, forward):
    """Brought to a stop exactly at hold_at, the tester is on the crossing one discrete step
    after it walks on at WALK, and still on the kerb after two SUMO steps (0.15 m)."""
    place = _place_with(nets[net], forward)
    ids = place.ids
    sign = 1 if forward else -1
    with SumoSession(nets[net], H, 1, extra=DETERMINISTIC_PEDESTRIANS) as sim:
        _walker(sim, ids)
        for _ in range(400):
            s = sim.person_state("p")
            gap = sign * (ids["hold_at"] - s["lane_pos"]) if s["edge"] == ids["kerb"] else None
            if gap is not None and gap <= 1e-6:
                break
            if gap is not None and gap < WALK * H:
                sim.set_person_speed("p", gap / H)
            sim.step()
        assert sim.person_state("p")["edge"] == ids["kerb"], place.id
        sim.set_person_speed("p", 0.0)
        sim.step(20)  # it waits a second
        assert sim.person_state("p")["lane_pos"] == pytest.approx(ids["hold_at"], abs=1e-3)
        sim.set_person_speed("p", WALK)
        sim.step(2)
        assert sim.person_state("p")["edge"] == ids["kerb"], place.id
        sim.step(int(round(DT / H)) - 2)
        assert sim.person_state("p")["edge"] == ids["crossing"], place.id


# --- runs at the places found ----------------------------------------------------------------


def _structure(campaign: str, test: str):
    return load_campaign(CAMPAIGNS / campaign).tests[test].structure


def _run(case: str, net: Path, place: str, seed: int, faults=(), **kw) -> tuple[dict, Recorder]:
    """One run at a place, judged as a campaign judges it: (verdict, what was logged)."""
    structure = kw.pop("structure")
    writer = Recorder()
    sut = make_sut("component-av", {"visibility": "high"}, list(faults))
    result = run_case(case, sut, seed, writer, network=net, place=place, structure=structure, **kw)
    return judge(structure, result.arena, result.trace), writer


def _failures(runs: dict) -> dict:
    return {k: v for k, v in runs.items() if v != "pass"}


def test_component_av_passes_the_pedestrian_case_at_every_usable_place(nets):
    t23 = _structure("pedestrian.toml", "t23")
    places = _usable("pedestrian", nets["held"])
    assert len(places) >= 40
    verdicts = {}
    for p in places:
        try:
            verdict, log = _run("pedestrian", nets["held"], p.id, 1, structure=t23, strategy="rule")
        except SimulationError as e:
            verdicts[p.id] = f"error: {e.one_line()}"
            continue
        verdicts[p.id] = verdict["verdict"]
        assert log.data["place"] == p.id
        assert log.steps[0]["sut"]["lane"] == f"{p.ids['route'][0]}_{p.ids['lane_index']}"
        assert any(s["testers"]["ped"]["state"] == "cw" for s in log.steps), p.id
    assert not _failures(verdicts)


def test_the_planner_that_ignores_pedestrians_fails_at_every_usable_place(nets):
    t23 = _structure("pedestrian.toml", "t23")
    verdicts = {}
    for p in _usable("pedestrian", nets["held"]):
        for seed in (1, 2):
            verdict, _ = _run(
                "pedestrian",
                nets["held"],
                p.id,
                seed,
                ["planner_ignores_pedestrians"],
                structure=t23,
                strategy="rule",
            )
            verdicts[p.id] = verdict["verdict"]
            if verdict["verdict"] == "fail":
                assert "stop_cw" in verdict["reason"], p.id
                break
    assert verdicts and all(v == "fail" for v in verdicts.values()), verdicts


def test_a_pedestrian_place_whose_crossing_gives_way_to_cars_is_usable_only_if_it_runs(nets):
    """netgenerate's guessed crossings give cars priority (SUMO's link state ``m``): SUMO's
    pedestrian then does not step onto the crossing in front of the approaching car when the
    tester is commanded to. A place the finder offers as usable must still hold the run."""
    t23 = _structure("pedestrian.toml", "t23")
    place = _places("pedestrian", nets["held_raw"])[0]
    if place.usable:
        verdict, _ = _run(
            "pedestrian", nets["held_raw"], place.id, 1, structure=t23, strategy="rule"
        )
        assert verdict["verdict"] == "pass"


@pytest.mark.parametrize("net", ["held", "prio", "wide"])
def test_left_turn_crossing_is_the_one_at_the_turns_junction(nets, net):
    """The exit arm has a crossing at each end (held out: a grid): the pedestrian crosses the
    one at the turn's junction."""
    n = _sumolib(nets[net])
    wrong = {}
    for p in _usable("left_turn", nets[net]):
        crossing = n.getEdge(p.ids["crossing"])
        exit_edge = p.ids["sut_out"]["out"]
        assert exit_edge in {e.getID() for e in crossing.getCrossingEdges()}
        if crossing.getFromNode().getID() != p.ids["junction"]:
            wrong[p.id] = crossing.getID()
    assert not wrong, f"crossing at another junction: {wrong}"


def test_left_turn_exit_lane_is_the_lane_the_turn_leads_into(nets):
    """With two lanes each way SUMO's left turn leads into the exit's left lane: the system is
    done there, and the pedestrian's zone on the crossing is over that lane."""
    n = _sumolib(nets["wide"])
    places = _usable("left_turn", nets["wide"])
    assert places
    for p in places:
        ids = p.ids
        turn = n.getLane(ids["sut_via"][-1])  # the last of the turn's internal lanes
        (into,) = [c.getToLane().getID() for c in turn.getOutgoing()]
        assert ids["sut_out"]["out_lane"] == into, p.id


@pytest.mark.parametrize("net", ["held", "prio", "wide"])
def test_component_av_passes_the_left_turn_at_every_usable_place(nets, net):
    both = _structure("left_turn.toml", "both")
    places = _usable("left_turn", nets[net])
    assert places
    verdicts = {}
    for p in places:
        try:
            verdict, log = _run("left_turn", nets[net], p.id, 1, structure=both, strategy="mcts")
        except SimulationError as e:
            verdicts[p.id] = f"error: {e.one_line()}"
            continue
        passed = verdict["verdict"] == "pass"
        verdicts[p.id] = "pass" if passed else f"{verdict['verdict']}: {verdict['reason']}"
        assert log.data["place"] == p.id
    assert not _failures(verdicts)


def test_the_planner_that_ignores_pedestrians_fails_a_left_turn_seed(nets):
    """As on four_way (seeds 5 and 7): it drives off while the pedestrian crosses."""
    both = _structure("left_turn.toml", "both")
    place = _usable("left_turn", nets["held"])[0]
    verdicts = {}
    for seed in (1, 5, 7):
        verdict, _ = _run(
            "left_turn",
            nets["held"],
            place.id,
            seed,
            ["planner_ignores_pedestrians"],
            structure=both,
            strategy="mcts",
        )
        verdicts[seed] = verdict
    assert all(v["verdict"] in ("pass", "fail") for v in verdicts.values())
    failed = [s for s, v in verdicts.items() if v["verdict"] == "fail"]
    assert failed and all("G yield" in verdicts[s]["reason"] for s in failed)


def test_lane_change_runs_within_the_cruise_range_its_place_allows(nets):
    merge = _structure("lane_change.toml", "merge_between")
    place = _usable("lane_change", nets["wide"])[0]
    low, high = place.ranges["cruise"]
    assert (low, high) == (6.0, pytest.approx((place.ids["length"] - 30.0) / 22.0, abs=1e-3))
    for seed in (1, 2):
        verdict, log = _run("lane_change", nets["wide"], place.id, seed, structure=merge)
        assert verdict["verdict"] == "pass", verdict["reason"]
        assert low <= log.data["scenario"]["cruise"] <= high
        assert log.data["grounding"]["lanes"] == {
            "top": place.ids["lanes"][1],
            "target": place.ids["lanes"][0],
        }
    verdict, _ = _run(
        "lane_change", nets["wide"], place.id, 1, ["tracker_overshoot"], structure=merge
    )
    assert verdict["verdict"] == "fail"


def _campaign(folder: Path, net: Path, tests: str, runs: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "c.toml"
    network = os.path.relpath(net, folder)
    path.write_text(
        f'[campaign]\nname = "places"\nnetwork = "{network}"\nseeds = [1]\n\n'
        f"[tests]\n{tests}\n\n{runs}"
    )
    return path


def test_a_campaign_runs_every_usable_place_of_its_own_network_file(nets, tmp_path):
    from avtest.campaign.executors import Executor
    from avtest.campaign.runner import run_campaign

    path = _campaign(
        tmp_path / "campaign",
        nets["line"],
        't2 = { case = "pedestrian", unit = "t2" }\nt3 = { case = "pedestrian", unit = "t3" }',
        '[[run]]\ncompose = ["t2", "t3"]\nplace = "all"\nstrategy = "rule"\n\n'
        '[[run]]\ncompose = ["t2", "t3"]\nplace = "all"\nstrategy = "rule"\n'
        'faults = ["planner_ignores_pedestrians"]',
    )
    summary = run_campaign(path, tmp_path / "out", executor=Executor(workers=2))
    places = {p.id for p in _usable("pedestrian", nets["line"])}
    runs = summary["runs"]
    assert len(runs) == 2 * len(places)
    for faults, verdict in (([], "pass"), (["planner_ignores_pedestrians"], "fail")):
        these = [r for r in runs if r["faults"] == faults]
        assert {r["place"] for r in these} == places
        assert all(r["verdict"] == verdict for r in these), [r["reason"] for r in these]


# --- places that cannot be used say why ------------------------------------------------------


def test_short_approaches_are_listed_with_how_long_they_are(nets):
    places = _places("pedestrian", nets["short"])
    assert places and not any(p.usable for p in places)
    for p in places:
        start, end = p.ids["crossing_span"]
        assert start < 35.0  # a start 5 m in, 30 m to speed up and brake
        assert any(f"the approach is {round(start, 1)} m" in why for why in p.problems), p.id
        if p.ids["route_length"] - end < 10.0:
            assert any("of road past the crossing" in why for why in p.problems), p.id


@pytest.mark.parametrize("net", ["short", "wide"])
def test_lane_change_places_are_as_long_as_a_merge_zone_needs(nets, net):
    n = _sumolib(nets[net])
    places = {p.id: p for p in _places("lane_change", nets[net])}
    expected = set()
    for edge in n.getEdges(withInternal=False):
        lanes = [lane.getIndex() for lane in edge.getLanes() if lane.allows("passenger")]
        expected |= {f"{edge.getID()}:{i}-{j}" for i, j in zip(lanes, lanes[1:])}
    assert set(places) == expected and expected
    for ident, p in places.items():
        length = n.getEdge(p.ids["route"][0]).getLength()
        if length < MERGE_ZONE:
            (why,) = p.problems
            said = re.fullmatch(r"([\d.]+) m long; a merge zone needs ([\d.]+) m", why)
            assert said, why
            assert float(said[1]) == pytest.approx(length, abs=1e-3)
            assert float(said[2]) == pytest.approx(MERGE_ZONE)
        else:
            assert p.usable, ident
            fastest = min(7.5, (length - 30.0) / 22.0)
            assert p.ranges["cruise"] == pytest.approx((6.0, fastest), abs=1e-3)


def _turn_state(n, place_id: str) -> tuple[str, str]:
    """The junction's type and SUMO's link state of a left-turn place's turn (its id:
    ``junction:approach->exit``), read by sumolib."""
    junction, rest = place_id.split(":", 1)
    approach, exit_edge = rest.split("->")
    states = {
        c.getState()
        for lane in n.getEdge(approach).getLanes()
        for c in lane.getOutgoing()
        if c.getDirection() == "l" and c.getToLane().getEdge().getID() == exit_edge
    }
    (state,) = states
    return n.getNode(junction).getType(), state


@pytest.mark.parametrize("net", ["signal", "spider", "held", "prio"])
def test_left_turns_that_a_signal_protects_or_that_have_the_right_of_way_say_so(nets, net):
    """A signal protects the turn at a traffic light; a turn whose link has the right of way
    (SUMO's link state M or O, the spider's unregulated centre) yields to nobody: neither can
    hold the case, and each says why. A turn that yields (m, s, w, =) has neither problem."""
    n = _sumolib(nets[net])
    places = _places("left_turn", nets[net])
    assert places
    said = {"signal": 0, "right of way": 0}
    for p in places:
        kind, state = _turn_state(n, p.id)
        signal = f"the junction is {kind}: a signal protects the turn"
        priority = f"the turn has the right of way (SUMO link state {state})"
        if kind.startswith("traffic_light"):
            assert any(signal in w for w in p.problems), (p.id, p.problems)
            said["signal"] += 1
        elif state not in ("m", "s", "w", "="):
            assert any(priority in w for w in p.problems), (p.id, p.problems)
            said["right of way"] += 1
        else:
            assert not any("signal" in w or "right of way" in w for w in p.problems), p.id
    if net == "signal":
        assert said["signal"] == len(places)
    elif net == "spider":
        assert said["right of way"] > 0
    else:  # all-way stops and priority junctions: every left turn yields
        assert said == {"signal": 0, "right of way": 0}


@pytest.mark.parametrize(
    "case, unit, pick",
    [
        ("pedestrian", "t2", "first"),
        ("lane_change", "merge_front", "first"),
        ("pedestrian", "t2", "all"),
        ("pedestrian", "t2", "nowhere"),
    ],
)
def test_a_campaign_asking_for_a_place_that_cannot_hold_it_stops_with_one_line(
    nets, tmp_path, capsys, case, unit, pick
):
    from avtest.cli import main

    first = _places(case, nets["short"])[0]
    assert not first.usable
    place = first.id if pick == "first" else pick
    path = _campaign(
        tmp_path / "campaign",
        nets["short"],
        f't = {{ case = "{case}", unit = "{unit}" }}',
        f'[[run]]\ntest = "t"\nplace = "{place}"\n',
    )
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    expected = {
        "first": f"place {place} cannot hold case {case} ({first.problems[0]}",
        "all": f"has no usable place for case {case} ({first.id}: {first.problems[0]}",
        "nowhere": f"has no place 'nowhere' for case {case} (it has: {first.id}, ",
    }[pick]
    assert expected in err
    assert not (tmp_path / "out").exists()
