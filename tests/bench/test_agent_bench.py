"""`avtest bench agent`: the thesis's experiments beside Tables A.4/A.5, honestly labelled."""

from __future__ import annotations

import json

from avtest.bench import agent as bench


def test_thesis_problems_are_labelled_by_their_sizes(capsys, monkeypatch):
    monkeypatch.setattr(
        bench,
        "PROBLEMS",
        {k: bench.PROBLEMS[k] for k in ("exp-4-9-agent-row", "exp-4-10-agent-patrol")},
    )
    assert bench.run_agent_bench(repeats=1, as_json=True) == 0
    out = json.loads(capsys.readouterr().out)
    row49, row410 = out["rows"]
    # Exp. 4.9 from its original grid: the sizes of Table A.4, flow and cuts of Table A.5
    assert row49["same_problem"] and (row49["T"], row49["G"]) == ([26, 80], [196, 604])
    assert (row49["flow"], row49["cuts"], row49["rounds"]) == (1, 3, 1)
    assert row49["opt"] < row49["total"]
    # our Exp. 4.10 is a different grid: not the thesis's problem
    assert row410["same_problem"] is False and row410["G"] != row410["thesis"]["G"]
    assert all(g["met"] for g in out["goals"]) and out["ok"]
    assert bench.run_agent_bench(repeats=1) == 0
    text = capsys.readouterr().out
    assert "Exp. 4.10 (modelled on)" in text and "Exp. 4.9 (modelled on)" not in text
    assert "196/604 (196/604)" in text and "goal: Exp. 4.9's MILP-AGENT below 1 s: met" in text


def test_goals_fail_when_rounds_or_time_run_over():
    row = {"problem": "agent-two-visits-branching", "controller": 0.5, "rounds": 21, "total": 61.0}
    goals = dict(bench._goals([row]))
    assert not goals["at most 20 rounds of Algorithm 4.2 on every problem"]
    assert not any(met for g, met in goals.items() if g.startswith("our harder problem"))
    assert goals["controller below 1 s on every problem"]
