"""Alice's four-way, her T junction and the stop sign on held-out networks (netgenerate, with
parameters no other file uses): every case grounds at places its finder finds, with no
per-network code or metadata; component-av passes there, a fault that fails on the shipped
networks fails there too."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from avtest.campaign.runner import run_campaign
from avtest.sim.network_places import places_by_case

NETWORKS = {
    # all-way stops, no sidewalks (the testers roll up to their lines), 115 m by 125 m
    "allway": [
        "--grid",
        "--grid.x-number=2",
        "--grid.y-number=2",
        "--grid.x-length=115",
        "--grid.y-length=125",
        "--grid.attach-length=70",
        "--default-junction-type",
        "allway_stop",
    ],
    # side roads with stop signs: the middle junctions of a 3 x 2 grid have three arms
    "tee": [
        "--grid",
        "--grid.x-number=3",
        "--grid.y-number=2",
        "--grid.x-length=145",
        "--grid.y-length=115",
        "--default-junction-type",
        "priority_stop",
    ],
}


@pytest.fixture(scope="module")
def nets(tmp_path_factory) -> dict[str, Path]:
    import sumo

    root = tmp_path_factory.mktemp("junctions")
    env = {**os.environ, "SUMO_HOME": sumo.SUMO_HOME}
    out = {}
    for name, options in NETWORKS.items():
        path = root / f"{name}.net.xml"
        tool = Path(sumo.SUMO_HOME) / "bin" / "netgenerate"
        subprocess.run(
            [tool, *options, "-L", "1", "--no-turnarounds", "-o", path],
            check=True,
            capture_output=True,
            env=env,
        )
        out[name] = path
    return out


def _campaign(folder: Path, net: Path, case: str, unit: str, strategy, places, fault):
    text = f"""[campaign]
name = "{case}"
seeds = [1]
network = "{net}"

[tests]
t = {{ case = "{case}", unit = "{unit}" }}

[[run]]
test = "t"
{strategy}place = {places!r}

[[run]]
test = "t"
{strategy}place = {places!r}
faults = ["{fault}"]
""".replace("'", '"')
    path = folder / f"{case}.toml"
    path.write_text(text)
    return path


CASES = [
    # case, network, unit, strategy, fault, places to run (the first n usable)
    ("alice_four_way", "allway", "give_way", "agent", "perception_dropout", 3),
    ("alice_t_junction", "tee", "turn_through_gap", "agent", "sensor_straight_ahead", 2),
]


@pytest.mark.parametrize("case, network, unit, strategy, fault, n", CASES)
def test_the_case_runs_at_places_of_a_held_out_network(
    nets, tmp_path, case, network, unit, strategy, fault, n
):
    usable = [p.id for p in places_by_case(nets[network], case)[case] if p.usable]
    assert len(usable) >= n, usable
    chosen = usable[:n]
    summary = run_campaign(
        _campaign(tmp_path, nets[network], case, unit, f'strategy = "{strategy}"\n', chosen, fault),
        tmp_path / "out",
    )
    runs = summary["runs"]
    assert sorted(r["place"] for r in runs if not r["faults"]) == sorted(chosen)
    assert all(r["verdict"] == "pass" for r in runs if not r["faults"]), [
        (r["place"], r["reason"]) for r in runs if not r["faults"]
    ]
    faulty = [r for r in runs if r["faults"]]
    assert faulty and all(r["verdict"] == "fail" for r in faulty), [
        (r["place"], r["verdict"], r["reason"]) for r in faulty
    ]


def test_the_stop_sign_grounds_at_every_stop_of_a_held_out_network(nets, tmp_path):
    usable = [p.id for p in places_by_case(nets["tee"], "stop_sign")["stop_sign"] if p.usable]
    assert len(usable) == 2  # the two side roads' right turns
    summary = run_campaign(
        _campaign(tmp_path, nets["tee"], "stop_sign", "full_stop", "", "all", "tracker_overshoot"),
        tmp_path / "out",
    )
    fault_free = [r for r in summary["runs"] if not r["faults"]]
    assert sorted(r["place"] for r in fault_free) == sorted(usable)
    assert all(r["verdict"] == "pass" for r in fault_free), [r["reason"] for r in fault_free]


def test_a_four_way_place_needs_an_all_way_stop(nets):
    places = places_by_case(nets["tee"], "alice_four_way")["alice_four_way"]
    assert places and not any(p.usable for p in places)
    assert all(any("not an all-way stop" in q for q in p.problems) for p in places)
