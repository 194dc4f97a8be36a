"""Robustness values are checked against hand-computed distances on a logged run: real SUMO
runs of the lane change and the pedestrian case, their logged step messages, and the metres
computed here from the cars' x/y (SUMO's front-bumper centre) and the networks' geometry read
with sumolib, independently of the groundings' lane positions and route offsets."""

from __future__ import annotations

import math
from functools import cache

import pytest
import sumolib

from avtest.sim import networks
from avtest.sim.groundings import run_case
from avtest.sim.sumo.common import load_meta
from avtest.sim.sumo.lane_change import LaneChangeGrounding
from avtest.sim.sumo.pedestrian import PedestrianGrounding
from avtest.sim.sut import Command, Observation
from avtest.sim.systems import make_sut

from .test_lane_change_sumo import CutIn
from .writers import Recorder

CAR_LENGTH = 5.0  # every car of both cases
MIN_GAP = 0.5  # the least gap a merge must leave (SUMO's minGap of the lane change's cars)
ON_LANE = 1e-6  # metres: a car's y is its lane's


def _record(case: str, sut, seed: int, scenario: dict | None = None) -> Recorder:
    writer = Recorder()
    run_case(case, sut, seed, writer, scenario=scenario)
    assert writer.steps, "the run logged no step"
    return writer


def _net(name: str):
    return sumolib.net.readNet(
        str(networks.network_path(name)), withInternal=True, withPedestrianConnections=True
    )


# --- the lane change -------------------------------------------------------------------------


class StaysLeft:
    """Never merges: cruises on its lane through the merge zone."""

    name = "stays-left"

    def act(self, obs: Observation) -> Command:
        return Command(obs.view.cruise, False, lane=obs.view.lane)

    def components(self) -> dict:
        return {}


CORNER = {"cruise": 6.0, "t1_lag": 0.5}  # merge_lift_off's corner: a cut-in
LANE_CHANGE_RUNS = {
    "component-av": (lambda: make_sut("component-av", {}, []), 1, None),
    "component-av at the corner": (lambda: make_sut("component-av", {}, []), 2, CORNER),
    "merge_lift_off": (lambda: make_sut("component-av", {}, ["merge_lift_off"]), 1, CORNER),
    "sumo-default": (lambda: make_sut("sumo-default", {}, []), 2, None),
    "cut-in": (CutIn, 3, None),
}


@cache
def _lane_change(name: str) -> Recorder:
    make, seed, scenario = LANE_CHANGE_RUNS[name]
    return _record("lane_change", make(), seed, scenario)


@cache
def _two_lane_lanes() -> dict[str, float]:
    """Each lane of ``two_lane`` → its y; the lanes checked straight along +x."""
    lanes = {}
    for lane in _net("two_lane").getEdge("road").getLanes():
        shape = lane.getShape()
        ys = {round(y, 9) for _, y in shape}
        assert len(ys) == 1, f"{lane.getID()} is not straight along x: {shape}"
        assert shape[0][0] < shape[-1][0], f"{lane.getID()} does not run towards +x"
        lanes[lane.getID()] = shape[0][1]
    assert len(set(lanes.values())) == len(lanes) == 2
    return lanes


def _lane_by_y(y: float, lanes: dict[str, float]) -> str:
    found = [name for name, ly in lanes.items() if abs(y - ly) <= ON_LANE]
    if len(found) != 1:
        raise AssertionError(f"a car at y = {y} is on no straight lane of {lanes}")
    return found[0]


def _gap(front: float, other_front: float) -> float:
    """The bumper gap between two cars on a lane, negative by the overlap: the distance between
    the intervals [front - length, front] (the larger of the two one-sided gaps)."""
    return max(
        (other_front - CAR_LENGTH) - front,  # the other car ahead
        (front - CAR_LENGTH) - other_front,  # the other car behind
    )


def _hand_robustness(meta: dict, steps: list[dict]) -> tuple[float, int] | None:
    lanes = _two_lane_lanes()
    target = meta["grounding"]["lanes"]["target"]
    assert target in lanes
    values: list[tuple[float, int]] = []
    merged = False
    for s in steps:
        sut = s["sut"]
        lane = _lane_by_y(sut["y"], lanes)
        tester_lanes = {n: _lane_by_y(t["y"], lanes) for n, t in s["testers"].items()}
        assert set(tester_lanes.values()) == {target}  # the testers never leave it
        if lane != target:
            continue
        gaps = [_gap(sut["x"], t["x"]) for n, t in s["testers"].items()]
        values.append((min(gaps) - (0.0 if merged else MIN_GAP), s["k"]))
        merged = True
    return min(values) if values else None


@pytest.mark.parametrize("name", list(LANE_CHANGE_RUNS))
def test_lane_change_robustness_is_the_least_bumper_gap(name):
    writer = _lane_change(name)
    meta, steps = writer.data, writer.steps
    assert meta["grounding"]["car_length"] == CAR_LENGTH
    assert meta["grounding"]["min_gap"] == MIN_GAP
    want = _hand_robustness(meta, steps)
    got = LaneChangeGrounding.robustness(meta, steps)
    assert want is not None and got is not None, (want, got)
    assert got["value"] == pytest.approx(want[0], abs=1e-3)
    assert got["step"] == want[1]
    assert "0.5 m" in got["guarantee"]


def test_the_runs_cover_safe_merges_and_cut_ins():
    values = {
        name: LaneChangeGrounding.robustness(_lane_change(name).data, _lane_change(name).steps)[
            "value"
        ]
        for name in LANE_CHANGE_RUNS
    }
    assert values["component-av"] > 0 and values["sumo-default"] > 0
    assert values["merge_lift_off"] < 0 and values["cut-in"] < 0  # overlapping footprints
    # the fault-free system at the corner leaves more than the fault there
    assert values["component-av at the corner"] > values["merge_lift_off"]


@pytest.mark.parametrize("name", list(LANE_CHANGE_RUNS))
def test_lane_change_difficulty_is_the_merge_cell(name):
    writer = _lane_change(name)
    meta, steps = writer.data, writer.steps
    g = meta["grounding"]
    lanes = _two_lane_lanes()
    merged = [s for s in steps if _lane_by_y(s["sut"]["y"], lanes) == g["lanes"]["target"]]
    # the cell of the system's front at its first step on the target lane, from x
    x = merged[0]["sut"]["x"]
    cell = min(max(math.floor((x - g["origin"]) / g["cell"]), -1), g["track"] + 1)
    assert LaneChangeGrounding.difficulty(meta, steps) == float(cell)
    assert steps[-1]["game"]["merge_cell"] == cell


def test_a_system_that_never_merges_has_no_robustness():
    writer = _record("lane_change", StaysLeft(), 1)
    lanes = _two_lane_lanes()
    target = writer.data["grounding"]["lanes"]["target"]
    assert all(_lane_by_y(s["sut"]["y"], lanes) != target for s in writer.steps)
    assert writer.steps[-1]["sut"]["x"] > writer.data["grounding"]["origin"]  # through the zone
    assert _hand_robustness(writer.data, writer.steps) is None
    assert LaneChangeGrounding.robustness(writer.data, writer.steps) is None
    # merge_cell (Def. 3.18) counts a run without a merge as cell 0
    assert writer.steps[-1]["game"]["merge_cell"] == 0
    assert LaneChangeGrounding.difficulty(writer.data, writer.steps) == 0.0


def test_no_steps_no_measure():
    assert LaneChangeGrounding.robustness({}, []) is None
    assert LaneChangeGrounding.difficulty({}, []) is None
    assert PedestrianGrounding.robustness({"crossing_position": 78.0}, []) is None
    assert PedestrianGrounding.difficulty({}, []) is None


# --- the pedestrian --------------------------------------------------------------------------

PEDESTRIAN_RUNS = {
    "component-av": ([], 1),
    "component-av seed 2": ([], 2),
    "planner_ignores_pedestrians": (["planner_ignores_pedestrians"], 1),
    "perception_dropout": (["perception_dropout"], 2),
}


@cache
def _crossing() -> dict:
    """The crossing of ``crosswalk`` from the network: its rectangle, the car's lane's y."""
    meta = load_meta(networks.network_path("crosswalk").parent)
    net = _net("crosswalk")
    lane = net.getLane(meta["crossing"]["lane"])
    assert lane.getEdge().getID() == meta["crossing"]["edge"]
    assert lane.getEdge().getFunction() == "crossing"
    (x0, y0), (x1, y1) = lane.getShape()  # its centre line, kerb to kerb
    assert x0 == x1, "the crossing is not straight across the road (along y)"
    half = lane.getWidth() / 2
    # the car's route: straight along +x at one y, over the junction too
    car_lanes = [net.getLane(n) for n in meta["car"]["lanes"]]
    internal = [c.getViaLaneID() for c in car_lanes[0].getOutgoing() if c.getViaLaneID()]
    ys = set()
    for lane in car_lanes + [net.getLane(v) for v in internal]:
        shape = lane.getShape()
        ys |= {round(y, 9) for _, y in shape}
        assert shape[0][0] < shape[-1][0], f"{lane.getID()} does not run towards +x"
    assert len(ys) == 1, f"the car's route is not straight along x: y in {ys}"
    return {
        "near": x0 - half,  # the edge the eastbound car reaches first
        "x": (x0 - half, x0 + half),
        "y": (min(y0, y1), max(y0, y1)),
        "car_y": ys.pop(),
    }


@cache
def _pedestrian(name: str) -> Recorder:
    faults, seed = PEDESTRIAN_RUNS[name]
    return _record("pedestrian", make_sut("component-av", {}, faults), seed)


def _on_crossing(ped: dict, crossing: dict) -> bool:
    (xa, xb), (ya, yb) = crossing["x"], crossing["y"]
    return "x" in ped and xa <= ped["x"] <= xb and ya <= ped["y"] <= yb


@pytest.mark.parametrize("name", list(PEDESTRIAN_RUNS))
def test_pedestrian_robustness_is_the_least_distance_to_the_crossing(name):
    writer = _pedestrian(name)
    crossing = _crossing()
    on = []
    for s in writer.steps:
        car, ped = s["sut"], s["testers"]["ped"]
        assert abs(car["y"] - crossing["car_y"]) <= ON_LANE, f"step {s['k']}: the car left its lane"
        inside = _on_crossing(ped, crossing)
        assert inside == (ped["state"] == "cw"), f"step {s['k']}: {ped}"  # the label agrees
        if inside:
            on.append((crossing["near"] - car["x"], s["k"]))
    assert on, "the pedestrian never stepped onto the crossing"
    want, _ = min(on)
    got = PedestrianGrounding.robustness(writer.data, writer.steps)
    # the crossing is exact in the network (its centre line x = 80, 4 m wide: the near edge at
    # 78.0, SUMO's outline too) and the road straight from x = 0, so the car's x and its route
    # offset (what the grounding measures) agree to rounding (~1e-9 here); 0.05 m would still
    # cover netconvert's 0.01 m rounding of shapes and a crossing edge drawn from the outline
    assert got["value"] == pytest.approx(want, abs=0.05)
    by_step = {step: d for d, step in on}
    assert got["step"] in by_step and by_step[got["step"]] == pytest.approx(want, abs=1e-6)
    assert "crossing" in got["guarantee"]


def test_the_pedestrian_runs_cover_stops_and_violations():
    values = {
        name: PedestrianGrounding.robustness(_pedestrian(name).data, _pedestrian(name).steps)
        for name in PEDESTRIAN_RUNS
    }
    assert values["component-av"]["value"] > 0 and values["component-av seed 2"]["value"] > 0
    assert values["planner_ignores_pedestrians"]["value"] < 0  # its front over the crossing
    assert values["perception_dropout"]["value"] < 0
