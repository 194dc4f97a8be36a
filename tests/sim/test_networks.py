"""The SUMO networks of avtest/networks/: reproducible builds, info, plots, and a real libsumo run."""

from __future__ import annotations

import json
import re

import pytest

from avtest.cli import main
from avtest.errors import SimulationError
from avtest.sim import networks


@pytest.fixture(scope="module")
def rebuilt(tmp_path_factory):
    out = tmp_path_factory.mktemp("nets")
    return {p.name: p for p in networks.build(out_dir=out)}


def _without_netconvert_version(net: bytes) -> bytes:
    """The network without the version stamp of the netconvert that wrote it (the wheel on the
    registry moves on; the network it builds must not)."""
    return re.sub(rb"netconvert \d+(\.\d+)*", b"netconvert", net, count=1)


@pytest.mark.parametrize("name", networks.NETWORKS)
def test_committed_net_is_what_build_makes(name, rebuilt):
    committed = _without_netconvert_version(networks.network_path(name).read_bytes())
    built = _without_netconvert_version(rebuilt[f"{name}.net.xml"].read_bytes())
    assert b"netconvert\n" in built
    assert built == committed, (
        f"avtest/networks/{name}/{name}.net.xml is stale: run 'avtest networks build {name}'"
    )


def test_build_is_deterministic_and_leaves_no_temporary_files(tmp_path):
    first = networks.build("crosswalk", out_dir=tmp_path)[0].read_bytes()
    second = networks.build("crosswalk", out_dir=tmp_path)[0].read_bytes()
    assert first == second
    assert b"generated on" not in first
    assert str(tmp_path).encode() not in first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["crosswalk.net.xml"]


def test_crosswalk_info_reports_the_crossing():
    data = networks.info("crosswalk")
    (crossing,) = data["crossings"]
    assert crossing["id"] == ":cw_c0"
    assert crossing["junction"] == "cw"
    assert crossing["crosses"] == ["east_1", "west_2"]
    assert crossing["shape"][0][0] == pytest.approx(80.0)
    edges = {e["id"]: e for e in data["edges"]}
    assert set(edges) == {"east_1", "east_2", "west_1", "west_2"}
    # lane 0 of every edge is a sidewalk, lane 1 the vehicle lane
    for e in edges.values():
        sidewalk, road = e["lanes"]
        assert sidewalk["pedestrian"] and not sidewalk["vehicles"]
        assert road["vehicles"] and not road["pedestrian"]
    total = edges["east_1"]["length"] + 4.0 + edges["east_2"]["length"]
    assert total == pytest.approx(120.0)


@pytest.mark.parametrize("name", networks.NETWORKS)
def test_meta_ids_exist_in_the_network(name):
    data = networks.info(name)
    ids = {e["id"] for e in data["edges"]} | {c["id"] for c in data["crossings"]}
    ids |= set(data["walkingareas"]) | {j["id"] for j in data["junctions"]}
    ids |= {ln["id"] for e in data["edges"] for ln in e["lanes"]}
    ids |= {c["lane"] for c in data["crossings"]}

    def strings(x):
        if isinstance(x, str):
            yield x
        elif isinstance(x, dict):
            for k, v in x.items():
                if k not in ("description", "note"):
                    yield from strings(v)
        elif isinstance(x, list):
            for v in x:
                yield from strings(v)

    meta = data["meta"]
    assert meta, f"avtest/networks/{name}/meta.json is missing"
    referenced = set(strings(meta))
    assert referenced <= ids, referenced - ids


def test_four_way_is_an_all_way_stop_with_four_crossings():
    data = networks.info("four_way")
    junctions = {j["id"]: j["type"] for j in data["junctions"]}
    assert junctions["c"] == "allway_stop"
    assert sorted(c["id"] for c in data["crossings"]) == [":c_c0", ":c_c1", ":c_c2", ":c_c3"]


def test_t_junction_has_left_turns():
    import sumolib

    net = sumolib.net.readNet(str(networks.network_path("t_junction")))
    south_in, east_in = net.getEdge("south_in"), net.getEdge("east_in")
    assert net.getEdge("west_out") in south_in.getOutgoing()
    assert net.getEdge("south_out") in east_in.getOutgoing()


def test_two_lane_has_two_lanes():
    (edge,) = networks.info("two_lane")["edges"]
    assert [ln["id"] for ln in edge["lanes"]] == ["road_0", "road_1"]
    assert edge["length"] == pytest.approx(200.0)


def test_plot_writes_a_png(tmp_path):
    out = networks.plot("four_way", tmp_path / "four_way.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["four_way.png"]


def test_unknown_network_is_an_error_naming_the_known_ones():
    with pytest.raises(SimulationError, match="unknown network 'nowhere'.*crosswalk"):
        networks.network_path("nowhere")
    with pytest.raises(SimulationError, match="unknown network"):
        networks.build("../crosswalk")


def test_networks_folder_from_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("AVTEST_NETWORKS", str(tmp_path))
    assert networks.available() == []
    with pytest.raises(SimulationError, match=r"known networks in .*: none"):
        networks.info("crosswalk")


def test_cli_networks_show(capsys, tmp_path):
    assert main(["networks", "show", "crosswalk", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [c["id"] for c in data["crossings"]] == [":cw_c0"]
    png = tmp_path / "cw.png"
    assert main(["networks", "show", "crosswalk", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert ":cw_c0" in out and png.is_file()
    assert main(["networks", "show", "nowhere"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: unknown network 'nowhere'") and err.count("\n") == 1
    assert main(["networks", "show"]) == 2
    assert (
        capsys.readouterr().err
        == "error: networks show needs a network: a shipped name or a .net.xml\n"
    )
    assert main(["networks", "build", "nowhere"]) == 2
    assert capsys.readouterr().err.startswith("error: unknown network 'nowhere'")


def test_libsumo_car_drives_and_person_crosses():
    libsumo = pytest.importorskip("libsumo")
    meta = networks.meta("crosswalk")
    net = str(networks.network_path("crosswalk"))
    libsumo.start(["sumo", "-n", net, "--step-length", "0.1", "--no-step-log", "true"])
    try:
        libsumo.route.add("car_route", meta["car"]["route"])
        libsumo.vehicle.add("car", "car_route", departLane="1", departSpeed="0")
        ped = meta["pedestrian"]
        libsumo.person.add("ped", ped["start_edge"], ped["start_pos"])
        libsumo.person.appendWalkingStage("ped", ped["walk"], arrivalPos=10.0)
        person_edges, car_edges = [], []
        for _ in range(600):
            libsumo.simulationStep()
            if "ped" in libsumo.person.getIDList():
                edge = libsumo.person.getRoadID("ped")
                if not person_edges or person_edges[-1] != edge:
                    person_edges.append(edge)
            if "car" in libsumo.vehicle.getIDList():
                lane = libsumo.vehicle.getLaneID("car")
                if not car_edges or car_edges[-1] != lane:
                    car_edges.append(lane)
    finally:
        libsumo.close()
    assert meta["crossing"]["edge"] in person_edges
    assert person_edges[0] == "east_1" and person_edges[-1] == "west_2"
    assert (
        person_edges.index(":cw_w1") < person_edges.index(":cw_c0") < person_edges.index(":cw_w0")
    )
    assert car_edges[0] == meta["car"]["lane"] and "east_2_1" in car_edges
