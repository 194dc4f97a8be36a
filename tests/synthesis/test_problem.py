"""Problem files, `avtest synth` and its JSON (DESIGN.md), the thesis examples, --plot."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from avtest.cli import main
from avtest.errors import CampaignError
from avtest.synthesis.problem import load_problem

PROBLEMS = Path(__file__).resolve().parents[2] / "campaigns" / "problems"


def synth(capsys, *argv):
    code = main(["synth", *map(str, argv)])
    out, err = capsys.readouterr()
    return code, out, err


def test_example_4_2_json(capsys):
    code, out, err = synth(capsys, PROBLEMS / "example-4-2-reactive.toml", "--json")
    assert code == 0, err
    data = json.loads(out)
    for key in (
        "status",
        "flow",
        "n_cuts",
        "cuts",
        "static_obstacles",
        "reactive_map",
        "certificate",
        "sizes",
        "model",
        "times",
    ):
        assert key in data
    assert (data["status"], data["flow"], data["n_cuts"]) == ("optimal", 2, 4)
    assert data["certificate"]["bypass_flow"] == 0 and data["certificate"]["system_paths_ok"]
    assert data["sizes"]["B_pi"] == [8, 27] and data["sizes"]["G"] == [20, 56]
    assert set(data["model"]) >= {"binary", "continuous", "constraints"}
    assert set(data["times"]) >= {"graph", "opt", "controller"}
    assert len(data["cuts"]) == 4 and all(set(c) == {"from", "to", "history"} for c in data["cuts"])
    assert sum(len(v) for v in data["reactive_map"].values()) == 4


def test_example_4_1_static_json(capsys):
    code, out, _ = synth(capsys, PROBLEMS / "example-4-1-static.toml", "--json")
    data = json.loads(out)
    assert code == 0
    assert (data["flow"], data["n_cuts"], data["n_static_obstacles"]) == (3, 14, 4)
    assert data["certificate"]["bypass_flow"] == 0
    assert data["sizes"]["T"] == [15, 53] and data["sizes"]["G"] == [27, 96]


@pytest.mark.parametrize("name", ["exp-4-3-triggered-reaction", "mixed-doors"])
def test_other_examples_run_and_certify(capsys, name):
    code, out, err = synth(capsys, PROBLEMS / f"{name}.toml", "--json")
    assert code == 0, err
    data = json.loads(out)
    assert data["certificate"]["holds"] and data["flow"] >= 1


def test_mode_override_and_text_output(capsys):
    code, out, _ = synth(capsys, PROBLEMS / "example-4-2-reactive.toml", "--mode", "static")
    assert code == 0
    assert "static test" in out and "flow 1" in out and "certificate: holds" in out


def test_triggered_reaction_from_its_original_definition(capsys):
    """Exp. 4.3 (trigger_example of the thesis's code): a wall of 4 static obstacles beside p
    leaves only the top row open, so the system passes p; q is its own task."""
    code, out, _ = synth(capsys, PROBLEMS / "exp-4-3-triggered-reaction.toml", "--json")
    data = json.loads(out)
    assert code == 0 and data["status"] == "optimal" and data["certificate"]["holds"]
    assert (data["flow"], data["n_static_obstacles"]) == (1, 4)
    walls = {tuple(sorted(w)) for w in data["walls"]}
    # the wall stands beside p, left or right of it (a tie), from row 1 down to the bottom
    sides = [{(f"{r},{c}", f"{r},{c + 1}") for r in range(1, 5)} for c in (1, 2)]
    assert walls in sides, walls


def test_triggered_reaction_reactive_mode(capsys):
    code, out, _ = synth(
        capsys, PROBLEMS / "exp-4-3-triggered-reaction.toml", "--mode", "reactive", "--json"
    )
    data = json.loads(out)
    assert code == 0 and data["flow"] == 2 and data["certificate"]["holds"]


def test_no_path_is_case_i_one_line_exit_2(capsys):
    code, out, err = synth(capsys, PROBLEMS / "inconsistent-no-path.toml")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("error: ") and "case (i)" in err


def _write(tmp_path, text):
    p = tmp_path / "p.toml"
    p.write_text(text)
    return p


GOOD = '''[problem]
name = "x"
mode = "reactive"

[system]
grid = """
..T
S..
"""
cells = { "0,0" = ["I1"], "1,2" = ["I2"] }
objective = "F goal"

[test]
objective = "F I1 & F I2"
'''


@pytest.mark.parametrize(
    "old, new, line, needle",
    [
        ('mode = "reactive"', 'mode = "sometimes"', 3, "mode 'sometimes'"),
        ('objective = "F goal"', 'objective = "F (goal"', 11, "objective"),
        ("S..", "S.X", 8, "'X'"),
        ("cells = {", "cels = {", 10, "unknown key 'cels'"),
        ("[test]", "[tset]", 13, "unknown section"),
        ('objective = "F I1 & F I2"', 'objective = "F I1 &', 14, "not valid TOML"),
    ],
)
def test_malformed_problem_names_file_and_line(tmp_path, capsys, old, new, line, needle):
    p = _write(tmp_path, GOOD.replace(old, new))
    code, out, err = synth(capsys, p)
    assert code == 2 and out == ""
    assert err.count("\n") == 1
    assert f"{p}:{line}:" in err, err
    assert needle in err


def test_load_problem_errors_are_campaign_errors(tmp_path):
    with pytest.raises(CampaignError, match="no such problem file"):
        load_problem(tmp_path / "missing.toml")
    p = _write(tmp_path, GOOD.replace('objective = "F I1 & F I2"', 'objective = "F I9"'))
    problem = load_problem(p)
    from avtest.synthesis.problem import synthesize_file

    with pytest.raises(CampaignError, match="I9"):
        synthesize_file(p)
    assert problem.name == "x"


def test_static_transitions_need_mixed_mode(tmp_path):
    p = _write(
        tmp_path, GOOD.replace('mode = "reactive"', 'mode = "static"\nstatic = [["1,1", "0,1"]]')
    )
    with pytest.raises(CampaignError, match="mixed"):
        load_problem(p)
    p = _write(
        tmp_path, GOOD.replace('mode = "reactive"', 'mode = "mixed"\nstatic = [["1,1", "0,2"]]')
    )
    with pytest.raises(CampaignError, match="not a move"):
        load_problem(p)


def test_plot_writes_a_png_and_nothing_else(tmp_path, capsys):
    out_png = tmp_path / "fig.png"
    code, _, err = synth(capsys, PROBLEMS / "example-4-2-reactive.toml", "--plot", out_png)
    assert code == 0, err
    assert out_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert os.listdir(tmp_path) == ["fig.png"]


def test_plot_into_missing_directory_is_one_line(tmp_path, capsys):
    code, _, err = synth(
        capsys, PROBLEMS / "example-4-2-reactive.toml", "--plot", tmp_path / "no" / "fig.png"
    )
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1


def test_solver_and_time_limit_options(capsys):
    code, out, _ = synth(
        capsys,
        PROBLEMS / "example-4-2-reactive.toml",
        "--json",
        "--solver",
        "cbc",
        "--time-limit",
        "30",
    )
    data = json.loads(out)
    assert code == 0 and data["solver"] == "cbc" and (data["flow"], data["n_cuts"]) == (2, 4)


def test_sizes_and_limits_are_checked_before_anything_is_built(tmp_path, capsys):
    """A grid above MAX_CELLS and a time limit out of range are one error line, exit 2."""
    from avtest.synthesis.problem import MAX_CELLS

    text = (PROBLEMS / "example-4-1-static.toml").read_text()
    start = text.index('grid = """') + len('grid = """')
    end = text.index('"""', start)
    big = "\n" + "\n".join(["." * 101] * 100) + "\n"
    path = tmp_path / "big.toml"
    path.write_text(text[:start] + big + text[end:])
    code, _, err = synth(capsys, path)
    assert code == 2 and err.count("\n") == 1 and f"at most {MAX_CELLS}" in err
    for limit in ("-5", "0", "1e9", "soon"):
        code, _, err = synth(capsys, PROBLEMS / "example-4-1-static.toml", "--time-limit", limit)
        assert code == 2 and err.startswith("error: argument --time-limit") and err.count("\n") == 1


@pytest.mark.parametrize(
    "name, b_pi, flow, cuts",
    [("exp-4-7-beaver-rescue", [12, 54], 2, 2), ("exp-4-8-motion-primitives", [16, 81], 3, 15)],
)
def test_explicit_transition_systems_give_table_a2(capsys, name, b_pi, flow, cuts):
    """Exp. 4.7 and 4.8 from their original definitions (states and transitions, no grid):
    B_pi of Table A.1, flow and cuts of Table A.2, certified."""
    code, out, err = synth(capsys, PROBLEMS / f"{name}.toml", "--json")
    assert code == 0, err
    data = json.loads(out)
    assert data["certificate"]["holds"] and data["sizes"]["B_pi"] == b_pi
    assert (data["flow"], data["n_cuts"]) == (flow, cuts)


def test_an_explicit_system_is_what_the_file_lists():
    problem = load_problem(PROBLEMS / "exp-4-7-beaver-rescue.toml")
    ts = problem.ts
    assert set(ts.states) == {"init", "d1", "d2", "int_goal", "p1", "p2", "goal"}
    assert ts.initial == "init" and set(ts.goals) == {"goal"}
    assert ("d1", "int_goal") in ts.transitions and ("int_goal", "d1") not in ts.transitions
    assert ts.labels["p1"] == {"door_1"} and ts.labels["int_goal"] == {"beaver"}


@pytest.mark.parametrize(
    "system, message",
    [
        ('states = ["a", "b"]\ntransitions = [["a", "c"]]', "'c' is not one of the states"),
        ('states = ["a", "b"]\ntransitions = [["a"]]', "list of [from, to] state pairs"),
        ('states = ["a", "b"]\ninitial = "z"', "initial 'z' is not one of the states"),
        ('states = ["a", "b"]\nlabels = { q = ["p"] }', "labels: 'q' is not one of the states"),
        ('states = ["a", "b"]\nmoves = "8"', "moves needs a grid"),
        ('grid = "S.T"\nstates = ["a"]', "states describes a transition system without a grid"),
        (
            'states = ["a", "b"]\ntransitions = [["a", "b"]]\ngoals = ["b"]\nobjective2 = 1',
            "unknown key",
        ),
    ],
)
def test_explicit_system_errors_name_file_and_line(tmp_path, system, message):
    path = tmp_path / "p.toml"
    objective = "" if "objective" in system else 'objective = "F goal"\n'
    path.write_text(
        f'[problem]\nmode = "reactive"\n[system]\n{system}\n{objective}[test]\nobjective = "F p"\n'
    )
    with pytest.raises(CampaignError) as e:
        load_problem(path)
    text = e.value.one_line()
    assert message in text and f"{path}:" in text
