"""``[search]`` (avtest.campaign.search): its validation (one error line, exit 2, nothing
written), a small real search on the lane change with component-av's merge_lift_off (the
evaluations, their seeds and values, repeatable for a seed), and the fault's corner."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from avtest.campaign.executors import Executor
from avtest.campaign.files import load_campaign
from avtest.campaign.runner import run_campaign
from avtest.campaign.verdict import judge
from avtest.cli import main
from avtest.sim.groundings import run_case
from avtest.sim.systems import make_sut

from ..sim.writers import Recorder

REPO = Path(__file__).resolve().parents[2]
RANGES = {"cruise": (6.0, 7.5), "t1_lag": (0.5, 2.0)}
PARAMETERS = "parameters = { cruise = [6.0, 7.5], t1_lag = [0.5, 2.0] }"

CAMPAIGN = """[campaign]
name = "s"
seeds = [1]

[sut]
{sut}

[tests]
merge_front = {{ case = "lane_change", unit = "merge_front" }}
merge_behind = {{ case = "lane_change", unit = "merge_behind" }}
t2 = {{ case = "pedestrian", unit = "t2" }}
{scenario}
[[run]]
{run}
{more}
[search]
{search}
"""
LANE_CHANGE_RUN = 'compose = ["merge_front", "merge_behind"]\nstrategy = "mcts"'
FAULTY = 'kind = "component-av"\nfaults = ["merge_lift_off"]'


def _campaign(
    path: Path,
    search: str,
    run: str = LANE_CHANGE_RUN,
    sut: str = FAULTY,
    scenario: str = "",
    more: str = "",
) -> Path:
    path.write_text(CAMPAIGN.format(sut=sut, run=run, search=search, scenario=scenario, more=more))
    return path


def _line(path: Path, text: str) -> int:
    """The number of the file's (first) line that starts with ``text``."""
    lines = path.read_text().splitlines()
    return next(n for n, line in enumerate(lines, 1) if line.startswith(text))


# --- validation ------------------------------------------------------------------------------

# (what is wrong, the [search] table, other parts of the file, the line it names, the message)
BAD = [
    (
        "unknown key",
        f'method = "random"\nbudgett = 4\n{PARAMETERS}',
        {},
        "budgett",
        "unknown key 'budgett' in [search]: use batch, budget, method, objective, parameters, seed",
    ),
    (
        "method grid",
        f'method = "grid"\n{PARAMETERS}',
        {},
        "method",
        "[search] method 'grid': use random, cross-entropy, bayes",
    ),
    (
        "budget 0",
        f"budget = 0\n{PARAMETERS}",
        {},
        "budget",
        "[search] budget must be a whole number from 1 to 10000, not 0",
    ),
    (
        "batch over budget",
        f"budget = 4\nbatch = 5\n{PARAMETERS}",
        {},
        "batch",
        "[search] batch must be a whole number from 1 to 4, not 5",
    ),
    (
        "objective speed",
        f'objective = "speed"\n{PARAMETERS}',
        {},
        "objective",
        "[search] objective 'speed': use robustness or difficulty",
    ),
    (
        "parameters missing",
        'method = "random"',
        {},
        "[search]",
        "[search] parameters must be a table of name = [low, high], e.g. { cruise = [6.0, 7.5] }",
    ),
    (
        "parameters not a table",
        "parameters = [6.0, 7.5]",
        {},
        "parameters",
        "[search] parameters must be a table of name = [low, high], e.g. { cruise = [6.0, 7.5] }",
    ),
    (
        "parameters empty",
        "parameters = {}",
        {},
        "parameters",
        "[search] parameters must be a table of name = [low, high], e.g. { cruise = [6.0, 7.5] }",
    ),
    (
        "low >= high",
        "parameters = { cruise = [7.5, 6.0] }",
        {},
        "parameters",
        "[search] parameters cruise: a range [low, high] of numbers with low < high, "
        "not [7.5, 6.0]",
    ),
    (
        "low == high",
        "parameters = { cruise = [7.0, 7.0] }",
        {},
        "parameters",
        "[search] parameters cruise: a range [low, high] of numbers with low < high, "
        "not [7.0, 7.0]",
    ),
    (
        "not a number",
        'parameters = { cruise = [1, "a"] }',
        {},
        "parameters",
        "[search] parameters cruise: a range [low, high] of numbers with low < high, not [1, 'a']",
    ),
    (
        "three numbers",
        "parameters = { cruise = [6.0, 6.5, 7.0] }",
        {},
        "parameters",
        "[search] parameters cruise: a range [low, high] of numbers with low < high, "
        "not [6.0, 6.5, 7.0]",
    ),
    (
        "a parameter not sampled",
        "parameters = { track = [5, 10] }",
        {},
        "parameters",
        "[search] parameters: 'track' is no numeric scenario parameter of case lane_change "
        "(it samples: cruise, sut_offset, t1_lag, t2_lead)",
    ),
    (
        "no such parameter",
        "parameters = { nosuch = [0.0, 1.0] }",
        {},
        "parameters",
        "[search] parameters: 'nosuch' is no numeric scenario parameter of case lane_change "
        "(it samples: cruise, sut_offset, t1_lag, t2_lead)",
    ),
    (
        "low outside the case's range",
        "parameters = { cruise = [5.0, 7.0] }",
        {},
        "parameters",
        "[search] cruise low must be between 6.0 and 7.5, not 5.0",
    ),
    (
        "high outside the case's range",
        "parameters = { t1_lag = [1.0, 2.5] }",
        {},
        "parameters",
        "[search] t1_lag high must be between 0.5 and 2.0, not 2.5",
    ),
    (
        "a parameter fixed in [scenario]",
        PARAMETERS,
        {"scenario": "\n[scenario]\ncruise = 7.0\n"},
        "parameters",
        "[search] parameters: 'cruise' is also fixed by [scenario] or the [[run]]: "
        "search it or fix it",
    ),
    (
        "a parameter fixed by the run",
        PARAMETERS,
        {"run": LANE_CHANGE_RUN + "\nscenario = { t1_lag = 1.0 }"},
        "parameters",
        "[search] parameters: 't1_lag' is also fixed by [scenario] or the [[run]]: "
        "search it or fix it",
    ),
    (
        "two runs",
        PARAMETERS,
        {"more": f"\n[[run]]\n{LANE_CHANGE_RUN}\n"},
        "[search]",
        "a [search] campaign has exactly one [[run]] (the test it varies), not 2",
    ),
    (
        "difficulty of the pedestrian",
        'objective = "difficulty"\nparameters = { ped_gap = [1.0, 4.0] }',
        {"run": 'test = "t2"', "sut": 'kind = "component-av"'},
        "objective",
        "[search] objective 'difficulty': case pedestrian does not measure it in sumo "
        "(cases that do: see avtest.sim.engine.Grounding.difficulty)",
    ),
    (
        "a parameter with choices",
        "parameters = { visibility = [0, 1] }",
        {"run": 'test = "t2"', "sut": 'kind = "component-av"'},
        "parameters",
        "[search] parameters: 'visibility' is no numeric scenario parameter of case pedestrian "
        "(it samples: car_start, ped_gap)",
    ),
]


@pytest.mark.parametrize(
    "search, parts, key, message", [b[1:] for b in BAD], ids=[b[0] for b in BAD]
)
def test_a_bad_search_is_one_error_line(tmp_path, capsys, search, parts, key, message):
    path = _campaign(tmp_path / "c.toml", search, **parts)
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out)])
    stdout, err = capsys.readouterr()
    assert code == 2, err
    assert err == f"error: {path}:{_line(path, key)}: {message}\n"
    assert stdout == ""
    assert not out.exists() and not out.with_name("out.partial").exists()


def test_a_bad_search_leaves_an_empty_out_folder_empty(tmp_path, capsys):
    path = _campaign(tmp_path / "c.toml", "parameters = { cruise = [5.0, 7.0] }")
    out = tmp_path / "out"
    out.mkdir()
    assert main(["run", str(path), "--out", str(out)]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert list(out.iterdir()) == [] and not out.with_name("out.partial").exists()


def test_a_negative_search_seed_is_one_error_line(tmp_path, capsys):
    path = _campaign(tmp_path / "c.toml", f'method = "random"\nbudget = 1\nbatch = 1\n{PARAMETERS}')
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out), "--seed", "-1"])
    assert code == 2 and capsys.readouterr().err.startswith("error: ")
    assert not out.exists()


def test_a_search_seed_beyond_sumo_seeds_is_one_error_line(tmp_path, capsys):
    path = _campaign(tmp_path / "c.toml", f'method = "random"\nbudget = 1\nbatch = 1\n{PARAMETERS}')
    bound = (2**31 - 1 - 1) // 1000
    file_seed = _campaign(
        tmp_path / "f.toml", f'method = "random"\nbudget = 1\nseed = {bound + 1}\n{PARAMETERS}'
    )
    assert main(["run", str(file_seed), "--out", str(tmp_path / "f")]) == 2  # the file's: refused
    capsys.readouterr()
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out), "--seed", str(bound + 1)])
    assert code == 2 and capsys.readouterr().err.startswith("error: ")
    assert not out.exists()


# --- a small real search ---------------------------------------------------------------------

BUDGET, BATCH = 4, 2


def _search_file(folder: Path, method: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    search = f'method = "{method}"\nbudget = {BUDGET}\nbatch = {BATCH}\nseed = 1\n{PARAMETERS}'
    return _campaign(folder / f"{method}.toml", search)


def _searches(base: Path) -> dict[str, dict]:
    """Summaries (summary.json) of: bayes seed 1, twice; bayes --seed 2 (the CLI); random seed 1."""
    executor = Executor(workers=BATCH)
    out: dict[str, dict] = {}
    for name, method in (("bayes", "bayes"), ("bayes again", "bayes"), ("random", "random")):
        path = _search_file(base / name.replace(" ", "_"), method)
        run_campaign(path, path.parent / "out", executor=executor)
        out[name] = json.loads((path.parent / "out" / "summary.json").read_text())
    path = _search_file(base / "seed2", "bayes")
    code = main(
        ["run", str(path), "--out", str(path.parent / "out"), "--seed", "2", "--workers", "2"]
    )
    assert code in (0, 1)  # 1: a run failed (the search hunts for failures)
    out["bayes seed 2"] = json.loads((path.parent / "out" / "summary.json").read_text())
    return out


def _check_evaluations(summary: dict, method: str, seed: int) -> None:
    """Every run an evaluation: its parameters in the ranges, seed 1000·s + i, its verdict and
    the run record's robustness; failures and the hardest runs from them."""
    search, runs = summary["search"], summary["runs"]
    assert search["method"] == method and search["seed"] == seed
    assert (search["budget"], search["batch"], search["objective"]) == (BUDGET, BATCH, "robustness")
    assert search["parameters"] == {n: list(r) for n, r in RANGES.items()}
    evaluations = search["evaluations"]
    assert len(evaluations) == len(runs) == BUDGET
    assert [e["n"] for e in evaluations] == [1, 2, 3, 4]
    assert [e["round"] for e in evaluations] == [1, 1, 2, 2]
    for i, (e, run) in enumerate(zip(evaluations, runs, strict=True), 1):
        assert e["seed"] == run["seed"] == 1000 * seed + i
        assert set(e["params"]) == set(RANGES)
        for p, (low, high) in RANGES.items():
            assert low <= e["params"][p] <= high
            assert run["scenario"][p] == e["params"][p]  # the run has the point's parameters
        assert e["verdict"] == run["verdict"] and run["verdict"] in ("pass", "fail")
        assert "robustness" in run, run
        assert e["value"] == round(run["robustness"]["value"], 6)
        assert run["faults"] == ["merge_lift_off"] and run["test"] == "merge_front ‖ merge_behind"
    failures = [e["n"] for e in evaluations if e["verdict"] == "fail"]
    assert search["failures"] == failures
    assert search["first_failure"] == (failures[0] if failures else None)
    by_value = sorted(evaluations, key=lambda e: (e["value"], e["n"]))
    assert search["hardest"] == [e["n"] for e in by_value]


def test_a_small_search_end_to_end(tmp_path):
    # one test (not a module fixture shared by several): pytest-xdist would run the ~25 s of
    # searches once per worker
    searches = _searches(tmp_path)
    for name, method, seed in (
        ("bayes", "bayes", 1),
        ("random", "random", 1),
        ("bayes seed 2", "bayes", 2),
    ):
        _check_evaluations(searches[name], method, seed)

    # the same seed: the same search, run for run
    assert searches["bayes"]["search"] == searches["bayes again"]["search"]
    first = [(r["scenario"], r["verdict"], r["robustness"]) for r in searches["bayes"]["runs"]]
    again = [
        (r["scenario"], r["verdict"], r["robustness"]) for r in searches["bayes again"]["runs"]
    ]
    assert first == again

    # --seed 2: other points
    one = [e["params"] for e in searches["bayes"]["search"]["evaluations"]]
    two = [e["params"] for e in searches["bayes seed 2"]["search"]["evaluations"]]
    assert all(p not in one for p in two)
    random = [e["params"] for e in searches["random"]["search"]["evaluations"]]
    # bayes starts, like random sampling, with uniform points of the search's seed, then adapts
    assert random[:BATCH] == one[:BATCH] and random[BATCH:] != one[BATCH:]


# --- the fault's corner ----------------------------------------------------------------------

CORNER = {"cruise": 6.0, "t1_lag": 0.5}  # a slow merge zone, tester 1 close behind
AWAY = {"cruise": 7.0, "t1_lag": 1.5}


def _structure():
    return load_campaign(REPO / "campaigns" / "lane_change.toml").tests["merge_between"].structure


def _lane_change(faults: list[str], scenario: dict) -> tuple:
    writer = Recorder()
    run = run_case(
        "lane_change", make_sut("component-av", {}, faults), 1, writer, scenario=scenario
    )
    commands = [s["command"] for s in writer.steps]
    return run, commands


def test_merge_lift_off_fails_in_its_corner():
    run, _ = _lane_change(["merge_lift_off"], CORNER)
    assert any(labels["blame"] == "sys" for labels in run.trace)
    result = judge(_structure(), run.arena, run.trace)
    assert result["verdict"] == "fail", result["reason"]
    assert "dyn_sys" in result["reason"]
    fault_free, _ = _lane_change([], CORNER)
    assert all(labels["blame"] != "sys" for labels in fault_free.trace)
    assert judge(_structure(), fault_free.arena, fault_free.trace)["verdict"] == "pass"


def test_merge_lift_off_does_nothing_away_from_its_corner():
    faulty, faulty_commands = _lane_change(["merge_lift_off"], AWAY)
    fault_free, commands = _lane_change([], AWAY)
    assert faulty.trace == fault_free.trace and faulty_commands == commands
    assert judge(_structure(), faulty.arena, faulty.trace)["verdict"] == "pass"
