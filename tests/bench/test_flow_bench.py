"""`avtest bench flow` says which figures hit the time limit, times what the user waits for,
and certifies every answer."""

from __future__ import annotations

import json

from avtest.bench.flow import run_flow_bench


def test_proven_answers_are_certified_and_counted(capsys):
    assert run_flow_bench(sizes=(5,), instances=1, time_limit=10, as_json=True) == 0
    out = json.loads(capsys.readouterr().out)
    assert "model building" in out["seconds"] and "modelled on" in out["thesis"]
    for row in out["rows"]:
        for mode in ("reactive", "static"):
            m = row[mode]
            answered = m["instances"] - m["capped_no_answer"] - m["infeasible"]
            assert m["certified"] == answered  # every answer passes the graph search
            counted = m["optimal"] + m["optimal_late"] + m["capped_with_answer"]
            assert counted + m["capped_no_answer"] + m["infeasible"] == m["instances"]
            assert 0 <= m["capped_flow_proven"] <= m["capped_with_answer"]
    # 5×5 reachability with one proposition is proven within the limit
    first = out["rows"][0]
    assert first["size"] == 5 and first["reactive"]["optimal"] == 1


def test_a_time_limit_hit_is_marked_and_counted_apart(capsys):
    assert run_flow_bench(sizes=(5,), instances=1, time_limit=0.001) == 0
    out, err = capsys.readouterr()
    table = out.split("MILP-REACTIVE")[1]
    assert ">=" in table  # a capped time is not printed as a solve time
    assert "capped" in table and "no answer" in table
    assert "modelled on, not the same instances" in out
    # progress without a terminal: plain lines on stderr, the last one whatever the pace
    assert "flow bench: 6/6 done" in err


def test_progress_lines_without_a_terminal(capsys):
    from avtest.progress import progress_bar

    with progress_bar("work", 3, lines=True) as advance:
        for _ in range(3):
            advance()
    assert capsys.readouterr().err.splitlines()[-1].startswith("work: 3/3 done")


def test_what_a_capped_answer_proves_follows_from_its_bound():
    """The flow is proven when the bound leaves no room for one more unit of flow; the cuts
    then have a floor in whole cuts; an optimal answer proves both."""
    from types import SimpleNamespace

    from avtest.bench.flow import proven_terms

    w = 1 / 101  # 100 edges
    capped = SimpleNamespace(
        status="feasible", flow=3, n_cuts=17, bound=3 - 15.3 * w, extra={"weight": w}
    )
    assert proven_terms(capped) == (True, 16)  # 3 − 16 w is the best objective the bound allows
    unproven = SimpleNamespace(
        status="feasible", flow=1, n_cuts=56, bound=2.98, extra={"weight": w}
    )
    assert proven_terms(unproven) == (False, None)
    optimal = SimpleNamespace(
        status="optimal", flow=2, n_cuts=9, bound=2 - 9 * w, extra={"weight": w}
    )
    assert proven_terms(optimal) == (True, 9)
    no_bound = SimpleNamespace(status="feasible", flow=2, n_cuts=9, bound=None, extra={"weight": w})
    assert proven_terms(no_bound) == (False, None)
