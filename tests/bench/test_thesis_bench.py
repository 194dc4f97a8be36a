"""`avtest bench thesis`: each experiment's row beside Tables A.1–A.6, and what counts as met."""

from __future__ import annotations

import json

from avtest.bench import thesis as bench


def _experiment(stem: str) -> bench.Experiment:
    return next(e for e in bench.EXPERIMENTS if e.stem == stem)


def test_every_experiment_of_section_4_9_has_a_row():
    labels = [e.label.split(" (")[0].split(",")[0] for e in bench.EXPERIMENTS]
    experiments = [x for x in dict.fromkeys(labels) if x.startswith("Exp.")]
    assert [f"Exp. 4.{i}" for i in range(1, 12)] == experiments
    assert "Example 4.2" in labels  # Table A.1's row beside Exp. 4.2 (= Example 4.1)
    for e in bench.EXPERIMENTS:  # a shipped problem file for every stem named
        assert not e.stem or (bench.problems_dir() / f"{e.stem}.toml").is_file(), e.stem


def test_example_4_2_row_has_table_a1_a2_figures_beside_ours():
    row = bench.bench_experiment(_experiment("example-4-2-reactive"), time_limit=60)
    assert row["answer"] and row["certified"] and row["status"] == "optimal"
    # the thesis's own numbers (Tables A.1, A.2): sizes, flow and cuts agree exactly
    assert (row["B_pi"], row["T"], row["G"]) == ([8, 27], [6, 17], [20, 56])
    assert (row["flow"], row["cuts"]) == (2, 4) == (row["thesis"]["flow"], row["thesis"]["cuts"])
    assert row["flow_as_thesis"] and row["n_excluded"] is None
    cells = bench._table_row(row)
    assert cells[4] == "20/56 (20/56)" and cells[8] == "2 (2)" and cells[9] == "4 (4)"
    assert cells[12].endswith("(25/120/419)")


def test_a_flow_other_than_the_thesis_needs_a_reason():
    shipped = _experiment("example-4-2-reactive")
    other = bench.Experiment("Example 4.2 (flow 3?)", shipped.stem, flow=3)
    row = bench.bench_experiment(other, time_limit=60)
    assert row["flow"] == 2 and not row["flow_as_thesis"] and not row["flow_differs_because"]
    assert bench._problems([row]) == ["Example 4.2 (flow 3?): flow 2, thesis 3"]
    explained = bench.Experiment(other.label, shipped.stem, flow=3, flow_differs_because="why")
    row = bench.bench_experiment(explained, time_limit=60)
    assert row["flow_differs_because"] == "why" and bench._problems([row]) == []
    # Exp. 4.6 is the one shipped difference, and says why: walls, not cuts per fuel level
    assert "fuel level" in _experiment("exp-4-6-mars-exploration").flow_differs_because
    assert [e.stem for e in bench.EXPERIMENTS if e.flow_differs_because] == [
        "exp-4-6-mars-exploration"
    ]


def test_rows_without_an_answer_are_said_and_fail_the_bench(capsys, monkeypatch):
    missing = bench.Experiment("Exp. 9.9 (none)", "", flow=1, note="not translated")
    unsolved = bench.Experiment("Exp. 9.8 (no file)", "no-such-problem")
    monkeypatch.setattr(
        bench, "EXPERIMENTS", (missing, unsolved, _experiment("exp-4-7-beaver-rescue"))
    )
    assert bench.run_thesis_bench(time_limit=30, as_json=True) == 1
    out = json.loads(capsys.readouterr().out)
    assert [r["status"] for r in out["rows"]][:2] == [
        "no problem file",
        "missing no-such-problem.toml",
    ]
    assert out["rows"][2]["flow"] == 2 and out["rows"][2]["cuts"] == 2  # Table A.2
    assert not out["ok"] and len(out["problems"]) == 2
    assert bench.run_thesis_bench(time_limit=30) == 1
    text = capsys.readouterr().out
    assert "NOT met: Exp. 9.9 (none): no problem file" in text and "not translated" in text
    assert "15/36 (15/39)" in text  # the goal's stay moves are not counted


def test_mars_from_its_original_definition_has_table_a1_b_pi():
    """Exp. 4.6's labels with precedence (definitions in order) give Table A.1's B_pi exactly;
    T differs only by the convention the row's note states (refuel stations at every fuel
    level: 2 × 10 states, and stay moves)."""
    from avtest.synthesis.problem import load_problem
    from avtest.synthesis.product import build_product_graphs

    problem = load_problem(bench.problems_dir() / "exp-4-6-mars-exploration.toml")
    sizes = build_product_graphs(problem.ts, problem.phi_sys, problem.phi_test).sizes()
    assert sizes["B_pi"] == [36, 354] == list(_experiment("exp-4-6-mars-exploration").B_pi)
    assert sizes["T"][0] == 376 + 2 * 10


def test_a_proof_that_no_test_exists_is_a_row_with_its_reason():
    """Exp. 4.6 with walls both ways: no static test, proven; the row says so, has the sizes of
    Table A.1 beside the thesis's, and counts as met because the row states why the flow
    differs."""
    row = bench.bench_experiment(_experiment("exp-4-6-mars-exploration"), time_limit=120)
    assert row["answer"] and row["proven_none"] and row["status"] == "no test (proven)"
    assert row["flow"] == 0 and not row["flow_as_thesis"] and row["flow_differs_because"]
    assert "no static test exists (proven)" in row["reason"]
    assert row["B_pi"] == [36, 354] and bench._problems([row]) == []
    assert bench._table_row(row)[8] == "0 (2)"
