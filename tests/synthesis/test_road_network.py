"""The route system of a SUMO network (avtest/synthesis/road_network.py) and its synthesized tests."""

from __future__ import annotations

import dataclasses

import pytest

from avtest.errors import SpecError, SynthesisError
from avtest.sim import networks
from avtest.sim.networks import route_overlay
from avtest.synthesis.road_network import (
    LONG_EDGE,
    edge_tester,
    quick_exits,
    read_route_network,
    route_system,
    shortest_route,
    synthesize,
)

NET = networks.network_path("grid").resolve()


@pytest.fixture(scope="module")
def ts():
    return route_system(read_route_network(NET), "start", "goal")


def test_states_are_vehicle_edges_and_transitions_connections(ts):
    net = read_route_network(NET)
    assert len(ts.states) == 50  # 48 grid edges + start + goal; the park spur is not a state
    assert "park_east" in net.edges and "park_east" not in ts.states
    assert not any(s.startswith(":") for s in ts.states)
    assert ts.initial == "start" and ts.goals == ("goal",)
    assert ts.successors("goal") == ("goal",)  # the goal edge is a sink
    assert ("start", "n00_n01") in ts.transitions and ("start", "n00_n10") in ts.transitions
    assert ("n00_n01", "n01_n00") not in ts.transitions  # no U-turns (netconvert option)
    assert ts.label("n11_n12") == {"school_zone"} and ts.label("n22_n32") == {"work_zone"}
    assert ts.label("goal") == {"goal"}


def test_harness_is_the_connections_into_closable_edges(ts):
    net = read_route_network(NET)
    assert net.closable == {"n00_n01", "n10_n20", "n11_n01", "n11_n21", "n23_n33", "n31_n32"}
    assert ts.harness and all(t in net.closable for _, t in ts.harness)
    assert len(ts.harness) == 14
    everything = route_system(net, "start", "goal", harness=None)
    assert everything.harness == ts.harness


def test_unknown_start_is_a_spec_error():
    with pytest.raises(SpecError, match="start edge 'nowhere'"):
        route_system(read_route_network(NET), "nowhere", "goal")


def test_tester_places_are_its_loop_and_moves_its_connections(ts):
    net = read_route_network(NET)
    agent = edge_tester(ts, net)
    loop = ("park_east", "park_ne", "park_out", "park_se")
    assert agent.park == loop and agent.start == ("park_east",)
    assert set(agent.places) == {*loop, "n23_n33"}  # the system's edge the loop crosses
    assert agent.moves == {
        ("park_east", "n23_n33"),
        ("n23_n33", "park_out"),
        ("park_out", "park_se"),
        ("park_se", "park_ne"),
        ("park_ne", "park_east"),
    }
    assert all(m in net.connections for m in agent.moves)  # drivable: moves are connections
    assert all(net.lengths[p] < 40.0 for p in loop)  # one park edge per system move


def test_the_tester_never_leaves_a_long_edge_the_turn_after_entering_it():
    """n23_n33 (65.6 m) takes the driving tester two system moves to cross: the synthesized
    strategy holds it at least that long on every play, and the check finds a strategy that
    would not (synthesis refuses such a strategy)."""
    rs = synthesize(NET, "start", "goal", "agent")
    net = read_route_network(NET)
    assert net.lengths["n23_n33"] >= LONG_EDGE > max(net.lengths[p] for p in net.park)
    assert rs.summary["agent"]["quick_exits"] == 0
    assert quick_exits(rs.agent, net.lengths) == []

    class Hasty:  # the same strategy, but off n23_n33 as soon as it is there
        def initial(self, x):
            return rs.agent.strategy.initial(x)

        def move(self, st, x, mem):
            if st["tester"] == "n23_n33":
                return {"tester": "park_out", "held": 0}, mem
            try:
                return rs.agent.strategy.move(st, x, mem)
            except SynthesisError:  # off its plays: it stays where it is
                return {"tester": st["tester"], "held": st["held"]}, mem

    hasty = dataclasses.replace(rs.agent, strategy=Hasty())
    assert ("n23_n33", "park_out") in quick_exits(hasty, net.lengths)


@pytest.mark.parametrize("mode", ["static", "reactive", "agent"])
def test_each_strategy_is_certified(mode):
    rs = synthesize(NET, "start", "goal", mode)
    assert rs.certificate["holds"], rs.certificate["problems"]
    assert rs.summary["flow"] >= 1
    assert rs.summary["sizes"]["G"][0] == len(rs.pg.G.nodes)
    if mode == "static":
        assert rs.summary["reactive_map"] == {} and len(rs.summary["static_obstacles"]) == 8
    elif mode == "reactive":
        assert rs.summary["static_obstacles"] == [] and len(rs.summary["reactive_map"]) == 2
    else:
        # the tester realizes the cuts into n23_n33; the rest are road works (static area)
        assert rs.summary["reactive_map"] == {
            "q2": [["n13_n23", "n23_n33"], ["n22_n23", "n23_n33"]]
        }
        assert rs.summary["agent"]["excluded_cut_sets"] == 0


def test_reactive_restrictions_follow_the_history():
    rs = synthesize(NET, "start", "goal", "reactive")
    st = rs.strategy
    before = st.active(["start"])
    assert ("start", "n00_n01") in before  # before the school zone: keep the car west
    after = st.active(["start", "n00_n10", "n10_n11", "n11_n12"])
    assert ("start", "n00_n01") not in after and ("n22_n23", "n23_n33") in after
    done = st.active(["start", "n00_n10", "n10_n11", "n11_n12", "n12_n22", "n22_n32"])
    assert done == frozenset()  # both zones seen: no restriction left


def test_shortest_route_respects_closures(ts):
    path = shortest_route(ts, "start", "goal", frozenset())
    assert path[0] == "start" and path[-1] == "goal" and len(path) == 8
    closed = {("start", "n00_n01"), ("start", "n00_n10")}
    assert shortest_route(ts, "start", "goal", closed) is None
    detour = shortest_route(ts, "start", "goal", {("start", "n00_n01")})
    assert detour[1] == "n00_n10"


def test_route_overlay_reads_path_and_closures():
    steps = [
        {"sut": {"edge": "a"}, "closures": [["a", "b"]]},
        {"sut": {"edge": "a"}, "closures": []},
        {"sut": {"edge": "c"}, "closures": [["c", "d"]]},
    ]
    assert route_overlay(steps) == (["a", "c"], [("a", "b"), ("c", "d")])
