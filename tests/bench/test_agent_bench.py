"""`avtest bench agent`: the thesis's experiments beside Tables A.4/A.5, honestly labelled."""

from __future__ import annotations

import json

from avtest.bench import agent as bench


def test_thesis_problems_are_labelled_by_their_sizes(capsys, monkeypatch):
    monkeypatch.setattr(
        bench,
        "PROBLEMS",
        {k: bench.PROBLEMS[k] for k in ("exp-4-9-agent-row", "exp-4-11-agent-cross")},
    )
    code = bench.run_agent_bench(repeats=2, as_json=True)
    out = json.loads(capsys.readouterr().out)
    # the goals on seconds depend on the machine (a loaded one missed Exp. 4.9's 1 s): the exit
    # code says whether they were met; the goal on rounds does not
    assert out["ok"] == all(g["met"] for g in out["goals"]) and code == (0 if out["ok"] else 1)
    assert [g["met"] for g in out["goals"] if "20 rounds" in g["goal"]] == [True]
    row49, row411 = out["rows"]
    # Exp. 4.9 from its original grid: the sizes of Table A.4, flow and cuts of Table A.5
    assert row49["same_problem"] and (row49["T"], row49["G"]) == ([26, 80], [196, 604])
    assert (row49["flow"], row49["cuts"], row49["rounds"], row49["repeats"]) == (1, 3, 1, 2)
    assert row49["opt"] < row49["total"]
    assert row411["same_problem"] and row411["rounds"] == row411["n_excluded"] + 1
    code = bench.run_agent_bench(repeats=1)
    text = capsys.readouterr().out
    assert "(modelled on)" not in text and "(original)" not in text
    assert "196/604 (196/604)" in text and "goal: Exp. 4.9's MILP-AGENT below 1 s: " in text
    assert code == (1 if ": NOT met" in text else 0)


def test_labels_say_whose_problem_a_row_is():
    thesis = {"T": [386, 1153], "G": [210, 831], "graph": 0.5, "opt": 6.0, "controller": 16.1}
    thesis |= {"n_excluded": 0, "flow": 1, "cuts": 13}
    row = {"experiment": "Exp. 4.10", "T": [396, 1565], "G": [142, 521], "graph": 0.08}
    row |= {"opt": 49.7, "controller": 0.03, "total": 50.0, "rounds": 2, "n_excluded": 0}
    row |= {"flow": 1, "cuts": 25, "thesis": thesis, "same_problem": False, "original": True}
    assert bench._table_row(row)[0] == "Exp. 4.10 (original)"
    assert bench._table_row({**row, "original": False})[0] == "Exp. 4.10 (modelled on)"
    assert bench._table_row({**row, "thesis": None})[0] == "Exp. 4.10"
    assert bench._table_row(row)[1] == "396/1565 (386/1153)"


def test_goals_fail_when_rounds_or_time_run_over():
    row = {"problem": "agent-two-visits-branching", "controller": 0.5, "rounds": 21, "total": 61.0}
    goals = dict(bench._goals([row]))
    assert not goals["at most 20 rounds of Algorithm 4.2 on every problem"]
    assert not any(met for g, met in goals.items() if g.startswith("our harder problem"))
    assert goals["controller below 1 s on every problem"]
