"""`avtest strategy` and `avtest bench strategy` as a user types them."""

from __future__ import annotations

import dataclasses
import functools
import json

import pytest

from avtest.cli import main
from avtest.commands.strategy import find_strategy
from avtest.errors import SpecError
from avtest.scenarios import case
from avtest.scenarios.case import _REGISTRY as case_registry
from avtest.scenarios.left_turn import left_turn_game


def test_strategy_json(capsys):
    code = main(["strategy", "lane_change", "--rollouts", "60", "--seed", "2", "--json"])
    out, _ = capsys.readouterr()
    assert code == 0
    d = json.loads(out)
    assert d["objective_met"] and d["merge_cell"] == d["difficulty"] == 9
    last = d["execution"][-1]
    assert last["system"]["lane"] == 2
    assert last["testers"]["x_t1"] + 1 == last["system"]["x"] == last["testers"]["x_t2"] - 1
    assert d["rh_winning_states"] <= d["winning_states"]
    assert set(d["times"]) == {"winning_set", "receding_horizon", "search"}


def test_strategy_text_and_errors(capsys):
    assert main(["strategy", "lane_change", "--rollouts", "20", "--track", "6"]) == 0
    out, _ = capsys.readouterr()
    assert "merge at cell 5" in out and "S" in out
    code = main(["strategy", "roundabout"])
    _, err = capsys.readouterr()
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1


def test_strategy_left_turn_json(capsys):
    code = main(["strategy", "left_turn", "--rollouts", "60", "--seed", "3", "--json"])
    out, _ = capsys.readouterr()
    assert code == 0
    d = json.loads(out)
    car, ped = d["waits"]["car_only"], d["waits"]["ped_only"]
    assert d["objective_met"] and car and ped and not set(car) & set(ped)
    assert d["difficulty"] == 6 == len(car) + len(ped)
    for k in car:
        assert d["execution"][k] == {
            "system": "wait",
            "car": "conflict",
            "ped": "away",
            "seen": d["execution"][k]["seen"],
        }
    for k in ped:
        assert d["execution"][k]["ped"] == "crossing" and d["execution"][k]["car"] != "conflict"
    assert d["execution"][-1]["system"] == "done"
    assert d["execution"][-1]["seen"] == ["wait_car_only", "wait_ped_only"]


def test_strategy_left_turn_text(capsys):
    assert main(["strategy", "left_turn", "--rollouts", "30"]) == 0
    out, _ = capsys.readouterr()
    assert "waits for the car alone" in out and "waits for the pedestrian alone" in out


def test_strategy_left_turn_infeasible(capsys, monkeypatch):
    """Lemma 3.4: testers that react a round late cannot force the objective."""
    late = functools.partial(left_turn_game, reaction_delay=1)
    left_turn = case("left_turn")
    search = dataclasses.replace(
        left_turn.search, make_game=lambda conflict_rounds: late(conflict_rounds=conflict_rounds)
    )
    monkeypatch.setitem(case_registry, "left_turn", dataclasses.replace(left_turn, search=search))
    code = main(["strategy", "left_turn"])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert err.startswith("error: ") and "Lemma 3.4" in err and err.count("\n") == 1


def test_strategy_plot_and_filter(tmp_path):
    png = tmp_path / "turn.png"
    d = find_strategy("left_turn", 20, 1, plot=png, winning_filter="receding_horizon")
    assert d["filter"] == "receding_horizon" and d["objective_met"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert list(tmp_path.iterdir()) == [png]  # no temporary file left behind
    find_strategy("lane_change", 10, 0, track=6, plot=tmp_path / "lane.png")
    assert (tmp_path / "lane.png").stat().st_size > 0
    with pytest.raises(SpecError, match="does not exist"):
        find_strategy("left_turn", 5, plot=tmp_path / "missing" / "x.png")
    with pytest.raises(SpecError, match="unknown filter"):
        find_strategy("left_turn", 5, winning_filter="approximate")


def test_bench_strategy_table(capsys):
    code = main(["bench", "strategy", "--repeats", "1"])
    out, _ = capsys.readouterr()
    assert code == 0
    rows = [line.split() for line in out.splitlines() if line[:5].strip().isdigit()]
    assert [int(r[0]) for r in rows] == list(range(5, 14))
    assert all(int(float(r[6])) == int(r[7]) for r in rows)  # the hardest merge at every length
    turns = [line.split() for line in out.splitlines() if line.startswith("left_turn K=")]
    assert [r[1] for r in turns] == ["K=2", "K=3", "K=4"]
    assert all(float(r[-2]) <= int(r[-1]) for r in turns)
