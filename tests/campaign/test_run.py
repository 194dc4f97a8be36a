"""`avtest run` end to end on the real SUMO (libsumo): verdicts, logs, report, bad inputs."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from avtest.campaign.runner import run_campaign
from avtest.cli import main
from avtest.logs.mcap_log import RunLog

REPO = Path(__file__).resolve().parents[2]
CAMPAIGN = """[campaign]
name = "t"
network = "crosswalk"
seeds = [1]

[sut]
kind = "component-av"
params = {{ visibility = "high" }}

[tests]
t2 = {{ case = "pedestrian", unit = "t2" }}
t3 = {{ case = "pedestrian", unit = "t3" }}

{runs}
"""


def _write(tmp_path: Path, runs: str) -> Path:
    campaigns = tmp_path / "campaigns"
    campaigns.mkdir(exist_ok=True)
    path = campaigns / "c.toml"
    path.write_text(CAMPAIGN.format(runs=runs))
    return path


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """The pedestrian campaign (seed 1): correct, faulty planner, SUMO's driver, invalid."""
    out = tmp_path_factory.mktemp("demo") / "out"
    return run_campaign(REPO / "campaigns" / "pedestrian.toml", out, seed=1)


def test_demo_verdicts(demo):
    verdicts = [(r["sut"], tuple(r["faults"]), r["verdict"]) for r in demo["runs"]]
    assert verdicts[0] == ("component-av", (), "pass")
    assert verdicts[1] == ("component-av", ("planner_ignores_pedestrians",), "fail")
    fail = demo["runs"][1]
    assert "G(detectable_high -> F stop_cw)" in fail["reason"] and "at step" in fail["reason"]
    out = Path(demo["out"])
    assert (out / "summary.json").is_file() and (out / "report.html").is_file()
    summary = json.loads((out / "summary.json").read_text())
    assert [r["verdict"] for r in summary["runs"]] == [r["verdict"] for r in demo["runs"]]
    assert all(Path(r["log"]).is_file() for r in demo["runs"][:3])
    assert demo["runs"][3]["verdict"] == "invalid" and demo["runs"][3]["log"] is None
    report = (out / "report.html").read_text()
    # each run's chart and map, as inline SVG
    logged = sum(r["log"] is not None for r in demo["runs"])
    assert logged >= 3
    assert report.count("<title>positions and speeds</title>") == logged
    assert report.count("positions over time (dark: early, light: late)</title>") == logged
    assert "<b>Tester strategy</b>" in report


def test_the_demo_runs_every_case_fault_free(tmp_path):
    summary = run_campaign(REPO / "campaigns" / "demo.toml", tmp_path / "out")
    times = json.loads((tmp_path / "out" / "times.json").read_text())
    assert set(times["total"]) == {"synthesis", "simulation", "judging", "diagnosis"}
    assert times["total"]["simulation"] > 0 and len(times["runs"]) == 5
    assert times["runs"][0]["synthesis"] > 0  # the GR(1) pedestrian tester
    stable = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert all("times" not in r for r in stable["runs"])  # summary.json stays deterministic
    assert "<h2>Overview</h2>" in (tmp_path / "out" / "report.html").read_text()
    cases = [RunLog.open(r["log"]).meta["case"] for r in summary["runs"]]
    assert cases == ["pedestrian", "lane_change", "left_turn", "alice_four_way", "alice_t_junction"]
    assert [r["verdict"] for r in summary["runs"]] == ["pass"] * 5
    strategies = [RunLog.open(r["log"]).meta.get("strategy") for r in summary["runs"]]
    assert all(s for s in strategies)  # every tester strategy is recorded in /avtest/meta
    # coverage (#20): every unit test of the demo established by its passing run
    coverage = stable["coverage"]
    assert [u["id"] for u in coverage["units"]] == [
        "t2",
        "t3",
        "merge_front",
        "merge_behind",
        "wait_car",
        "wait_ped",
        "give_way",
        "turn",
    ]
    assert coverage["unobserved"] == [] and stable["runs"][0]["establishes"] == ["t2", "t3"]
    report = (tmp_path / "out" / "report.html").read_text()
    assert "<h2>Coverage</h2>" in report and "8 of 8 unit tests established" in report


def test_the_terminal_says_which_units_remain_unobserved(demo, capsys):
    from avtest.cli import _print_runs

    _print_runs(demo)
    out = capsys.readouterr().out
    assert "unit tests established by a passing run: 3 of 3" in out


def test_report_tester_decisions_from_the_log(demo):
    from avtest.campaign.report import run_map_png, tester_decisions

    log = RunLog.open(demo["runs"][0]["log"])
    decisions = tester_decisions(log)
    assert [d[2] for d in decisions] == ["off", "cw"]  # waits at the kerb, then steps on
    k = decisions[1][0]
    assert log.steps[k]["testers"]["ped"]["commanded"] == "cw"
    assert log.steps[k - 1]["testers"]["ped"]["commanded"] == "off"
    assert run_map_png(log)[:8] == b"\x89PNG\r\n\x1a\n"


def test_failed_run_is_diagnosed(demo):
    passed, failed = demo["runs"][0], demo["runs"][1]
    assert passed["diagnosis"] is None
    d = failed["diagnosis"]
    assert d["blamed"] == ["planner"] and d["violated"] == ["ok >= 1"]
    assert d["checked"] <= d["total"]
    out = Path(demo["out"])
    assert (out / d["report"]).is_file()
    report = (out / "report.html").read_text()
    assert "planner to blame" in report and d["report"] in report


def test_pass_run_from_the_log_alone(demo):
    log = RunLog.open(demo["runs"][0]["log"])
    meta = log.meta
    g = meta["grounding"]
    steps = log.steps
    assert log.verdict["verdict"] == "pass"
    # the tester is where the strategy commanded it, at every step
    for prev, now in zip(steps, steps[1:]):
        assert now["testers"]["ped"]["state"] == prev["testers"]["ped"]["commanded"]
    first_on = next(s for s in steps if s["labels"]["ped"] == "cw")
    # the car was at full speed, the braking distance (plus one step to see) before the crossing
    assert first_on["labels"]["v"] == 4
    assert g["crosswalk"] - 1 - first_on["labels"]["x_car"] in (4, 5)
    # it stopped at least one cell before the crossing
    last = steps[-1]["labels"]
    assert last["v"] == 0 and last["x_car"] <= g["crosswalk"] - 1
    # the cells are anchored at the crossing: the crosswalk's cell begins where it begins
    assert math.isclose(g["origin"] + g["crosswalk"] * g["cell"], meta["crossing_position"])
    # the logged SUT positions are SUMO's: the road runs along x from 0, and cells follow
    for s in steps:
        sut = s["sut"]
        assert math.isclose(sut["x"], sut["position"], abs_tol=0.05)
        cell = math.floor((sut["position"] - g["origin"]) / g["cell"])
        assert s["labels"]["x_car"] == max(0, cell)


def test_components_are_logged(demo):
    log = RunLog.open(demo["runs"][1]["log"])
    assert set(log.components) == {
        "perception",
        "planner",
        "safety",
        "tracker",
        "reaction",
        "pace",
    }
    for m in log.components["pace"]:  # the limit minus the speed sent, a correct tracker's
        assert m["outputs"]["slack"] == round(m["inputs"]["limit"] - m["inputs"]["speed"], 4)
        assert m["outputs"]["slack"] >= 0
    planner = log.components["planner"]
    assert any(m["outputs"]["mode"] == "cruise" for m in planner)
    # the faulty planner never plans a stop although the pedestrian is detected
    assert any(m["inputs"]["detections"] for m in planner)
    assert all(m["outputs"]["mode"] == "cruise" for m in planner)


@pytest.mark.parametrize(
    "runs,line,needle",
    [
        ('[[run]]\ncompose = ["t2", "t9"]', 15, "unknown test 't9'"),
        ('[[run]]\ntest = "t2"\nsut = "nowhere.module:Car"', 16, "cannot import nowhere.module"),
        ('[[run]]\ntest = "t2"\nfaults = ["flat_tyre"]', 16, "unknown fault"),
    ],
)
def test_bad_inputs_leave_nothing_behind(tmp_path, capsys, runs, line, needle):
    path = _write(tmp_path, runs)
    out = tmp_path / "results"
    code = main(["run", str(path), "--out", str(out)])
    _, err = capsys.readouterr()
    assert code == 2 and err.startswith(f"error: {path}:{line}: ") and needle in err
    assert err.count("\n") == 1
    assert not out.exists() and not list(tmp_path.glob("results*"))


def test_missing_system_file(tmp_path, capsys):
    p = _write(tmp_path, '[[run]]\ntest = "t2"')
    p.write_text(
        p.read_text().replace(
            'kind = "component-av"', 'kind = "component-av"\nsystem = "nope.toml"'
        )
    )
    code = main(["run", str(p), "--out", str(tmp_path / "r")])
    _, err = capsys.readouterr()
    assert code == 2 and f"{p}:8:" in err and "nope.toml" in err
    assert not (tmp_path / "r").exists()


def test_missing_network(tmp_path, capsys):
    path = _write(tmp_path, '[[run]]\ntest = "t2"').read_text()
    p = tmp_path / "campaigns" / "c.toml"
    p.write_text(path.replace('network = "crosswalk"', 'network = "atlantis"'))
    code = main(["run", str(p), "--out", str(tmp_path / "r")])
    _, err = capsys.readouterr()
    assert code == 2 and f"{p}:3:" in err and "atlantis" in err
    assert not (tmp_path / "r").exists()


def test_a_sumo_error_marks_the_run_and_the_campaign_goes_on(tmp_path):
    runs = '[[run]]\ntest = "t2"\nsut = "tests.campaign.crashing_sut:SumoCrasher"\n\n[[run]]\ncompose = ["t2", "t3"]'
    summary = run_campaign(_write(tmp_path, runs), tmp_path / "out")
    first, second = summary["runs"]
    assert first["verdict"] == "error" and "no-such-vehicle" in first["reason"]
    assert second["verdict"] == "pass"
    assert RunLog.open(first["log"]).verdict["verdict"] == "error"


def test_scenario_fixes_and_ranges_and_their_errors(tmp_path, capsys):
    text = _write(tmp_path, '[[run]]\ntest = "t2"\nscenario = { car_start = 20.0 }').read_text()
    p = tmp_path / "campaigns" / "s.toml"
    p.write_text(text.replace("[tests]", "[scenario]\nped_gap = [2.0, 3.0]\n\n[tests]"))
    summary = run_campaign(p, tmp_path / "ok")
    (r,) = summary["runs"]
    assert r["scenario"]["car_start"] == 20.0 and 2.0 <= r["scenario"]["ped_gap"] <= 3.0
    assert RunLog.open(r["log"]).meta["scenario"] == r["scenario"]
    capsys.readouterr()
    for bad, needle in (
        ("ped_gap = [2.0, 99.0]", "between 1.0 and 5.0"),
        ("wind = 3", "wind"),
    ):
        p.write_text(text.replace("[tests]", f"[scenario]\n{bad}\n\n[tests]"))
        code = main(["run", str(p), "--out", str(tmp_path / "bad")])
        _, err = capsys.readouterr()
        assert code == 2 and err.startswith(f"error: {p}:") and needle in err
        assert not (tmp_path / "bad").exists()


def test_output_folders_that_cannot_be_used_are_one_line(tmp_path, capsys):
    path = _write(tmp_path, '[[run]]\ntest = "t2"')
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    busy = tmp_path / "busy"
    busy.with_name("busy.partial").mkdir()  # another run is writing there
    for out, needle in (
        (a_file, "is a file"),
        (a_file / "sub", "a file is in the way"),
        (busy, "another avtest run is writing"),
    ):
        code = main(["run", str(path), "--out", str(out)])
        _, err = capsys.readouterr()
        assert code == 2 and err.count("\n") == 1 and needle in err, err
    assert busy.with_name("busy.partial").is_dir() and not busy.exists()  # left alone


def test_runs_started_in_the_same_second_get_their_own_folders(tmp_path, monkeypatch):
    from avtest.campaign.files import load_campaign
    from avtest.campaign.runner import results_folder

    monkeypatch.chdir(tmp_path)
    cf = load_campaign(_write(tmp_path, '[[run]]\ntest = "t2"'))
    monkeypatch.setattr("avtest.campaign.runner.time.strftime", lambda fmt: "20260101-000000")
    (first, p1), (second, p2) = results_folder(cf, None), results_folder(cf, None)
    assert first.name == "20260101-000000" and second.name == "20260101-000000-2"
    assert p1.is_dir() and p2.is_dir() and p1 != p2


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--workers", "100000"], "--workers must be between 1 and 256"),
        (["--scheduler", "not a url"], "is not a scheduler address"),
    ],
)
def test_executor_options_are_checked(tmp_path, capsys, args, needle):
    path = _write(tmp_path, '[[run]]\ntest = "t2"')
    code = main(["run", str(path), "--out", str(tmp_path / "o"), *args])
    _, err = capsys.readouterr()
    assert code == 2 and err.count("\n") == 1 and needle in err
    assert not (tmp_path / "o").exists()


def test_the_terminal_names_the_blamed_component(demo, capsys):
    """`avtest run` prints the diagnosis of a failed run on its line."""
    from avtest.cli import _blamed

    fail = demo["runs"][1]
    assert fail["verdict"] == "fail"
    assert _blamed(fail) == f"; blamed: planner (step {fail['diagnosis']['step']})"
    assert _blamed(demo["runs"][0]) == ""
