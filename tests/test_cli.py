"""The avtest command as a user types it: output, --json, and one-line errors with exit 2."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from avtest.cli import main

REPO = Path(__file__).resolve().parents[1]


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_automaton_json(capsys):
    code, out, err = run(capsys, "automaton", "F a & F b", "--json")
    assert code == 0 and err == ""
    data = json.loads(out)
    assert (data["n_states"], data["n_edges"]) == (4, 9)
    assert set(data) >= {"n_states", "n_edges", "initial", "accepting", "transitions"}


def test_automaton_text_and_dot(capsys):
    code, out, _ = run(capsys, "automaton", "F(beaver & F goal)")
    assert code == 0
    assert "states:    3" in out and "edges:     6" in out and "F goal | F(beaver & F goal)" in out
    code, out, _ = run(capsys, "automaton", "G(p -> F q)", "--dot")
    assert code == 0 and out.startswith("digraph") and "doublecircle" in out


def test_syntax_error_is_one_line_naming_the_column(capsys):
    code, out, err = run(capsys, "automaton", "F (a")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("error: ") and "column 5" in err


def test_outside_fragment_is_one_line_naming_the_fragment(capsys):
    from avtest.logic.automata import spot_available

    if spot_available():
        pytest.skip("Spot is installed and translates F G a")
    code, out, err = run(capsys, "automaton", "F G a")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("error: ")
    assert "co-safety" in err and "safety" in err and "G(p -> F q)" in err


def test_usage_errors_are_one_line(capsys):
    for argv in (
        ["automaton"],
        ["nonsense"],
        ["check", "F a"],
        ["automaton", "a", "--json", "--dot"],
    ):
        code, out, err = run(capsys, *argv)
        assert code == 2, argv
        assert err.count("\n") == 1 and err.startswith("error: "), (argv, err)


def test_check_true_false_and_progress(tmp_path, capsys):
    trace = tmp_path / "trace.json"
    trace.write_text(json.dumps([[], ["beaver"], [], ["goal"]]))
    code, out, _ = run(capsys, "check", "F(beaver & F goal)", "--trace", str(trace))
    assert (code, out) == (0, "true\n")
    code, out, _ = run(capsys, "check", "F(goal & F beaver)", "--trace", str(trace))
    assert (code, out) == (0, "false\n")
    code, out, _ = run(capsys, "check", "F(beaver & F goal)", "--trace", str(trace), "--json")
    data = json.loads(out)
    assert data["value"] is True and data["progress"] == [False, False, False, True]


def test_check_lasso_and_valuations(tmp_path, capsys):
    trace = tmp_path / "lasso.json"
    trace.write_text(json.dumps({"prefix": [{"x": 0}], "loop": [{"x": 3}, {"x": 1}]}))
    code, out, _ = run(capsys, "check", "G F(x >= 3) & G F(x <= 1)", "--trace", str(trace))
    assert (code, out) == (0, "true\n")


@pytest.mark.parametrize(
    "content,needle",
    [
        (None, "no such file"),
        ("[[], ", "not valid JSON"),
        ('"abc"', "JSON list"),
        ("[]", "empty"),
        ('[{"x": [1]}]', "step 0"),
    ],
)
def test_check_trace_errors(tmp_path, capsys, content, needle):
    trace = tmp_path / "t.json"
    if content is not None:
        trace.write_text(content)
    code, out, err = run(capsys, "check", "F a", "--trace", str(trace))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("error: ") and needle in err


def test_check_missing_variable(tmp_path, capsys):
    trace = tmp_path / "t.json"
    trace.write_text(json.dumps([{"y": 1}]))
    code, _, err = run(capsys, "check", "F(x <= 3)", "--trace", str(trace))
    assert code == 2 and "x <= 3" in err


def test_bench_logic_prints_a_table(capsys):
    code, out, _ = run(capsys, "bench", "logic", "--repeats", "1", "--max-props", "2")
    assert code == 0
    lines = out.splitlines()
    assert any(line.startswith("visit (4.1)") and " 4 " in line and " 9 " in line for line in lines)
    assert "target: F p1 & G(p2 -> F q2) & G(p3 -> F q3)" in out


def test_console_script_and_module_entry_point(tmp_path):
    exe = shutil.which("avtest")
    cmd = [exe] if exe else [sys.executable, "-m", "avtest.cli"]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    done = subprocess.run(cmd + ["automaton", "F (a"], capture_output=True, text=True, env=env)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.startswith("error: ") and done.stderr.count("\n") == 1
    done = subprocess.run(
        cmd + ["automaton", "G !a", "--json"], capture_output=True, text=True, env=env
    )
    assert done.returncode == 0 and json.loads(done.stdout)["n_edges"] == 3


def test_inputs_that_used_to_raise_tracebacks_are_one_line(tmp_path, capsys):
    deep = "G(" * 3000 + "a" + ")" * 3000
    trace = tmp_path / "t.json"
    trace.write_text("[[]]")
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    for argv, needle in (
        (["check", deep, "--trace", str(trace)], "nested too deeply"),
        (["bench", "flow", "--sizes", "0"], "grid sizes must be between 3 and 60"),
        (["strategy", "lane_change", "--track", "0"], "track must be between 3 and 40"),
        (
            ["strategy", "lane_change", "--rollouts", "5", "--plot", str(a_file / "x.png")],
            "--plot",
        ),  # fmt: skip
    ):
        code = main(argv)
        out, err = capsys.readouterr()
        assert code == 2 and err.startswith("error: ") and err.count("\n") == 1, (argv, err)
        assert needle in err, (argv, err)


def test_bench_options_are_checked_per_suite(capsys):
    """An option of another suite, or out of range, is one error line, exit 2, before any work."""
    for argv, needle in (
        (
            ["bench", "logic", "--sizes", "10"],
            "bench logic takes no --sizes (an option of bench flow)",
        ),
        (["bench", "campaign", "--sizes", "5"], "bench campaign takes no --sizes"),
        (["bench", "agent", "--seed", "3"], "bench agent takes no --seed"),
        (["bench", "thesis", "--repeats", "2"], "bench thesis takes no --repeats"),
        (["bench", "logic", "--repeats", "0"], "must be between 1 and 100"),
        (["bench", "flow", "--modes", "static,foo"], "modes are static, reactive or mixed"),
        (["bench", "flow", "--solver", "x"], "invalid choice"),
    ):
        code = main(argv)
        out, err = capsys.readouterr()
        assert code == 2 and not out and err.startswith("error: "), (argv, err)
        assert err.count("\n") == 1 and needle in err, (argv, err)
