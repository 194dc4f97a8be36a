"""`avtest strategy` and `avtest bench strategy` as a user types them."""

from __future__ import annotations

import json

from avtest.cli import main


def test_strategy_json(capsys):
    code = main(["strategy", "lane_change", "--rollouts", "60", "--seed", "2", "--json"])
    out, _ = capsys.readouterr()
    assert code == 0
    d = json.loads(out)
    assert d["objective_met"] and d["merge_cell"] == d["difficulty"] == 9
    last = d["execution"][-1]
    assert last["system"]["lane"] == 2
    assert last["testers"]["x_t1"] + 1 == last["system"]["x"] == last["testers"]["x_t2"] - 1


def test_strategy_text_and_errors(capsys):
    assert main(["strategy", "lane_change", "--rollouts", "20", "--track", "6"]) == 0
    out, _ = capsys.readouterr()
    assert "merge at cell 5" in out and "S" in out
    code = main(["strategy", "left_turn"])
    _, err = capsys.readouterr()
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1


def test_bench_strategy_table(capsys):
    code = main(["bench", "strategy", "--repeats", "1"])
    out, _ = capsys.readouterr()
    assert code == 0
    rows = [line.split() for line in out.splitlines() if line[:5].strip().isdigit()]
    assert [int(r[0]) for r in rows] == list(range(5, 14))
    assert all(int(float(r[5])) == int(r[6]) for r in rows)  # the hardest merge at every length
