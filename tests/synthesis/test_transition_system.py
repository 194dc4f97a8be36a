"""TransitionSystem (Defs. 2.3, 4.1, 4.2) and its builders."""

from __future__ import annotations

import networkx as nx
import pytest

from avtest.errors import SpecError
from avtest.synthesis.transition_system import from_grid, from_networkx, from_transitions


def test_grid_states_moves_labels_and_sinks():
    ts = from_grid("..T\nS..", cell_labels={"0,0": ["I1"], "1,2": ["I2"]})
    assert ts.states == ("0,0", "0,1", "0,2", "1,0", "1,1", "1,2")
    assert ts.initial == "1,0"
    assert ts.goals == ("0,2",)
    assert ts.label("0,2") == {"goal"} and ts.label("0,0") == {"I1"}
    # 7 grid neighbours in both directions, minus the 2 moves out of the goal, plus 6 stay moves
    assert ts.size == (6, 14 - 2 + 6)
    assert all((s, s) in ts.transitions for s in ts.states)
    assert ts.successors("0,2") == ("0,2",)
    assert not any(a == b for a, b in ts.harness)
    assert ts.harness == {t for t in ts.transitions if t[0] != t[1]}
    assert ts.is_bidirectional()


def test_grid_letters_walls_and_eight_moves():
    ts = from_grid("Sa#\n..T", {"a": ["I"]}, moves="8")
    assert "0,2" not in ts.states
    assert ts.label("0,1") == {"I"}
    assert ("0,0", "1,1") in ts.transitions  # diagonal
    assert ts.letters() and frozenset({"goal"}) in ts.letters()


@pytest.mark.parametrize(
    "grid, letters, cells, needle",
    [
        ("S.X\n..T", {}, {}, "row 0, column 2"),
        ("..T\n...", {}, {}, "exactly one start"),
        ("S..\n...", {}, {}, "goal cell"),
        ("Sa.\n..T", {}, {}, "letter 'a' has no labels"),
        ("S#.\n..T", {}, {"0,1": ["I"]}, "wall"),
        ("S..\n..T", {}, {"zz": ["I"]}, "not a grid cell"),
    ],
)
def test_grid_errors_name_the_problem(grid, letters, cells, needle):
    with pytest.raises(SpecError, match=needle):
        from_grid(grid, letters, cells)


def test_explicit_and_networkx_builders_agree():
    g = nx.Graph()
    g.add_edges_from([("a", "b"), ("b", "c"), ("a", "d"), ("d", "c")])
    nx.set_node_attributes(g, {"b": ["I"]}, "labels")
    t1 = from_networkx(g, "a", goals=["c"])
    moves = [(u, v) for u, v in g.edges] + [(v, u) for u, v in g.edges]
    t2 = from_transitions("abcd", moves, "a", {"b": ["I"]}, goals=["c"])
    assert t1.transitions == t2.transitions and t1.labels == t2.labels
    assert t1.goals == ("c",) and t1.label("c") == {"goal"}


def test_harness_never_restricts_stay_moves():
    ts = from_grid("S.T")
    with pytest.raises(SpecError, match="stay move"):
        ts.with_harness([("0,0", "0,0")])
    with pytest.raises(SpecError, match="not a move"):
        ts.with_harness([("0,0", "0,2")])
