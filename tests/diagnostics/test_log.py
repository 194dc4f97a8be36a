"""Diagnosing an MCAP run log: component topics, the first failing step, --step, --report."""

import json

import pytest

from avtest.cli import main
from avtest.diagnostics.log_diagnosis import diagnose_file
from avtest.errors import LogError
from avtest.logs.mcap_log import RunLogWriter
from tests.diagnostics.conftest import SYSTEMS

ALICE = str(SYSTEMS / "alice_four_way.toml")
WIRING = {
    "perception": (["n_T"], ["n_P"]),
    "planner": (["n_P"], ["turn"]),
    "tracker": (["turn"], ["v"]),
    "safety": (["n_T", "v"], ["safe"]),
}


def write_log(path, steps, skip=()):
    with RunLogWriter(path) as w:
        w.meta({"campaign": "t", "test": "alice", "seed": 1})
        for k, vals in enumerate(steps):
            w.step({"k": k, "time": 0.5 * k})
            for name, (ins, outs) in WIRING.items():
                if name in skip:
                    continue
                w.component(
                    name,
                    {
                        "k": k,
                        "time": 0.5 * k,
                        "inputs": {v: vals[v] for v in ins},
                        "outputs": {v: vals[v] for v in outs},
                    },
                )
        w.verdict({"verdict": "fail"})
    return path


OK = dict(n_T=1, n_P=1, turn=0, v=0, safe=0)
DROPOUT = dict(n_T=1, n_P=0, turn=1, v=1, safe=-1)


def test_first_failing_step_is_diagnosed(tmp_path):
    log = write_log(tmp_path / "run.mcap", [OK, OK, DROPOUT, DROPOUT])
    out = diagnose_file(ALICE, run=log)
    assert out["step"] == 2 and out["violated"] == ["safe >= 0"]
    assert out["blamed"] == ["perception"] and out["checked"] <= out["total"] == 12
    assert len(out["map"]) == 4
    out = diagnose_file(ALICE, run=log, step=1)
    assert out["status"] == "no-failure" and out["blamed"] == []


def test_missing_topics_are_named(tmp_path, capsys):
    log = write_log(tmp_path / "run.mcap", [OK], skip=("tracker", "safety"))
    with pytest.raises(LogError) as e:
        diagnose_file(ALICE, run=log)
    assert "/avtest/component/tracker, /avtest/component/safety" in str(e.value)
    code = main(["diagnose", str(log), "--system", ALICE])
    _, err = capsys.readouterr()
    assert code == 2 and err.startswith("error: ") and "/avtest/component/tracker" in err
    assert err.count("\n") == 1


def test_unknown_step(tmp_path):
    log = write_log(tmp_path / "run.mcap", [OK])
    with pytest.raises(LogError, match="no step 7"):
        diagnose_file(ALICE, run=log, step=7)


def test_report_and_json(tmp_path, capsys):
    log = write_log(tmp_path / "run.mcap", [OK, DROPOUT])
    report = tmp_path / "out.html"
    code = main(["diagnose", str(log), "--system", ALICE, "--json", "--report", str(report)])
    out, err = capsys.readouterr()
    assert code == 0 and err == ""
    data = json.loads(out)  # nothing but JSON on stdout (no solver banner)
    assert {"violated", "map", "blamed", "checked", "total"} <= set(data)
    page = report.read_text()
    assert "<svg" in page and "perception" in page and "L = 6 of K = 12" in page
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.html", "run.mcap"]


def test_report_into_missing_folder_leaves_nothing(tmp_path, capsys):
    log = write_log(tmp_path / "run.mcap", [DROPOUT])
    code = main(
        ["diagnose", str(log), "--system", ALICE, "--report", str(tmp_path / "no" / "r.html")]
    )
    _, err = capsys.readouterr()
    assert code == 2 and "does not exist" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap"]


def test_run_and_values_are_exclusive(tmp_path, capsys):
    code = main(["diagnose", "--system", ALICE])
    _, err = capsys.readouterr()
    assert code == 2 and "either a run log" in err


def test_report_is_deterministic(tmp_path):
    log = write_log(tmp_path / "run.mcap", [DROPOUT])
    a, b = tmp_path / "a.html", tmp_path / "b.html"
    diagnose_file(ALICE, run=log, report=a)
    diagnose_file(ALICE, run=log, report=b)
    assert a.read_bytes() == b.read_bytes()
