"""MCAP run logs: round trip, determinism, no partial files, bad files, `avtest log show`."""

from __future__ import annotations

import json
import re

import pytest

from avtest.cli import main
from avtest.errors import LogError
from avtest.logs import schemas
from avtest.logs.mcap_log import RunLog, RunLogWriter

META = {
    "campaign": "pedestrian",
    "test": "t23",
    "seed": 3,
    "versions": {"avtest": "0.1.0", "sumo": "1.28.0"},
    "strategy": {"source": "rule", "cells": 12},
}
VERDICT = {
    "verdict": "fail",
    "monitors": {"G(ped_near -> F stop)": {"value": False, "step": 4}},
    "reasons": ["guarantee G(ped_near -> F stop) violated at step 4"],
}


def steps(n: int = 6, dt: float = 0.5) -> list[dict]:
    return [
        {
            "k": k,
            "time": k * dt,
            "sut": {"cell": k, "speed": 4, "x": 8.0 * k},
            "testers": {"ped": {"cell": "sidewalk" if k < 3 else "crosswalk"}},
            "labels": ["high", "ped_cw"] if k >= 3 else ["high"],
            "history": 0,
            "obstacles": [],
            "note": "extra fields are allowed",
        }
        for k in range(n)
    ]


def components(step: dict) -> dict[str, dict]:
    k, t = step["k"], step["time"]
    return {
        "perception": {"k": k, "time": t, "inputs": {"range": 5}, "outputs": {"ped": k >= 3}},
        "planner": {"k": k, "time": t, "inputs": {"ped": k >= 3}, "outputs": {"speed": 4}},
    }


def write(path, n: int = 6) -> None:
    with RunLogWriter(path) as log:
        log.meta(META)
        for s in steps(n):
            log.step(s)
            for name, data in components(s).items():
                log.component(name, data)
        log.verdict(VERDICT)


def test_round_trip(tmp_path):
    path = tmp_path / "run.mcap"
    write(path)
    log = RunLog.open(path)
    assert log.meta == META
    assert log.steps == steps()
    assert log.components == {
        name: [components(s)[name] for s in steps()] for name in ("perception", "planner")
    }
    assert log.verdict == VERDICT
    assert log.topics() == {
        "/avtest/meta": 1,
        "/avtest/step": 6,
        "/avtest/component/perception": 6,
        "/avtest/component/planner": 6,
        "/avtest/verdict": 1,
    }
    assert log.messages("/avtest/step") == steps()
    assert log.messages("component/planner") == log.components["planner"]
    assert log.log_times("meta") == [0]
    assert log.log_times("step") == [k * 500_000_000 for k in range(6)]
    assert log.log_times("verdict") == [2_500_000_001]
    summary = log.summary()
    assert {k: summary[k] for k in ("campaign", "test", "seed", "steps", "duration")} == {
        "campaign": "pedestrian",
        "test": "t23",
        "seed": 3,
        "steps": 6,
        "duration": 2.5,
    }
    assert summary["verdict"] == "fail" and summary["topics"] == log.topics()


def test_file_is_valid_mcap_with_json_schemas(tmp_path):
    from mcap.reader import NonSeekingReader

    path = tmp_path / "run.mcap"
    write(path)
    with open(path, "rb") as f:
        seen = {}
        for schema, channel, _ in NonSeekingReader(f, validate_crcs=True).iter_messages():
            assert channel.message_encoding == "json"
            assert schema.encoding == "jsonschema"
            seen[channel.topic] = json.loads(schema.data)
    assert seen["/avtest/step"] == schemas.STEP
    assert seen["/avtest/component/planner"] == schemas.COMPONENT
    assert set(schemas.STEP["required"]) == {"k", "time"}
    assert schemas.STEP["additionalProperties"] is True


def test_same_messages_give_identical_bytes(tmp_path):
    write(tmp_path / "a.mcap")
    write(tmp_path / "b.mcap")
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()
    # key order does not matter: messages are canonical JSON
    with RunLogWriter(tmp_path / "c.mcap") as log:
        log.meta(dict(reversed(list(META.items()))))
        for s in steps():
            log.step(dict(reversed(list(s.items()))))
            for name, data in components(s).items():
                log.component(name, data)
        log.verdict(VERDICT)
    assert (tmp_path / "c.mcap").read_bytes() == (tmp_path / "a.mcap").read_bytes()


def test_a_steps_components_at_once_are_the_messages_one_by_one(tmp_path):
    write(tmp_path / "one_by_one.mcap")
    with RunLogWriter(tmp_path / "at_once.mcap") as log:
        log.meta(META)
        for s in steps():
            log.step(s)
            ios = {
                name: {key: v for key, v in data.items() if key not in ("k", "time")}
                for name, data in components(s).items()
            }
            log.components(s["k"], s["time"], ios)
        log.verdict(VERDICT)
    assert (tmp_path / "at_once.mcap").read_bytes() == (tmp_path / "one_by_one.mcap").read_bytes()
    for bad, message in [((-1, 0.0), "non-negative int"), ((0, -2.0), "non-negative seconds")]:
        with pytest.raises(LogError, match=message):
            with RunLogWriter(tmp_path / "bad.mcap") as log:
                log.meta(META)
                log.components(*bad, {"planner": {"inputs": {}}})
    with pytest.raises(LogError, match="before /avtest/meta"):
        with RunLogWriter(tmp_path / "bad.mcap") as log:
            log.components(0, 0.0, {"planner": {"inputs": {}}})
    with pytest.raises(LogError, match="component name"):
        with RunLogWriter(tmp_path / "bad.mcap") as log:
            log.meta(META)
            log.components(0, 0.0, {"a/b": {"inputs": {}}})
    assert not (tmp_path / "bad.mcap").exists()


BAD_STEPS = [
    (-1, 0.0, "non-negative int"),
    (True, 0.0, "non-negative int"),
    (1.0, 0.0, "non-negative int"),
    ("1", 0.0, "non-negative int"),
    (0, -2.0, "non-negative seconds"),
    (0, -0.0001, "non-negative seconds"),
    (0, float("nan"), "non-negative seconds"),
    (0, float("inf"), "non-negative seconds"),
    (0, True, "non-negative seconds"),
    (0, "1.0", "non-negative seconds"),
]


@pytest.mark.parametrize("k, t, message", BAD_STEPS)
@pytest.mark.parametrize("kind", ["step", "component", "components", "scene"])
def test_a_bad_step_or_time_is_refused_by_every_message_of_a_step(tmp_path, kind, k, t, message):
    from avtest.logs.foxglove import Actor

    path = tmp_path / "bad.mcap"
    with pytest.raises(LogError, match=message):
        with RunLogWriter(path) as log:
            log.meta(META)
            if kind == "step":
                log.step({"k": k, "time": t})
            elif kind == "component":
                log.component("planner", {"k": k, "time": t})
            elif kind == "components":
                log.components(k, t, {"planner": {"inputs": {}}})
            else:
                log.scene(k, t, [Actor("sut", "sut", 0.0, 0.0, 0.0)], {"x": 1})
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("k, t", [(0, 0), (3, 2), (2**40, 1e6), (1, 0.25)])
def test_an_int_time_and_a_big_step_are_accepted(tmp_path, k, t):
    from avtest.logs.foxglove import Actor

    with RunLogWriter(tmp_path / "ok.mcap") as log:
        log.meta(META)
        log.step({"k": k, "time": t})
        log.components(k, t, {"planner": {"inputs": {}}})
        log.scene(k, t, [Actor("sut", "sut", 0.0, 0.0, 0.0)], {"x": 1})
        log.verdict(VERDICT)
    times = RunLog.open(tmp_path / "ok.mcap").log_times("scene")
    assert times == [int(round(t * 1e9))]


def test_crash_inside_the_context_manager_leaves_no_file(tmp_path):
    path = tmp_path / "run.mcap"
    with pytest.raises(RuntimeError, match="simulator crashed"):
        with RunLogWriter(path) as log:
            log.meta(META)
            log.step(steps()[0])
            assert list(tmp_path.iterdir()) != []  # the temporary file, not the log
            assert not path.exists()
            raise RuntimeError("simulator crashed")
    assert list(tmp_path.iterdir()) == []


def test_abort_and_dropped_writer_leave_no_file(tmp_path):
    log = RunLogWriter(tmp_path / "run.mcap")
    log.meta(META)
    log.abort()
    log.abort()
    assert list(tmp_path.iterdir()) == []
    log = RunLogWriter(tmp_path / "run.mcap")
    del log
    assert list(tmp_path.iterdir()) == []


def test_misuse_is_a_log_error_and_leaves_no_file(tmp_path):
    path = tmp_path / "run.mcap"
    with pytest.raises(LogError, match="before /avtest/meta"):
        with RunLogWriter(path) as log:
            log.step({"k": 0, "time": 0.0})
    with pytest.raises(LogError, match="no 'time'"):
        with RunLogWriter(path) as log:
            log.meta(META)
            log.step({"k": 0})
    with pytest.raises(LogError, match="before the previous message"):
        with RunLogWriter(path) as log:
            log.meta(META)
            log.step({"k": 0, "time": 1.0})
            log.step({"k": 1, "time": 0.5})
    with pytest.raises(LogError, match="not JSON"):
        with RunLogWriter(path) as log:
            log.meta(META)
            log.step({"k": 0, "time": 0.0, "x": float("nan")})
    with pytest.raises(LogError, match="after /avtest/verdict"):
        with RunLogWriter(path) as log:
            log.meta(META)
            log.verdict({"verdict": "pass"})
            log.step({"k": 0, "time": 0.0})
    with pytest.raises(LogError, match="not one of"):
        with RunLogWriter(path) as log:
            log.meta(META)
            log.verdict({"verdict": "ok"})
    with pytest.raises(LogError, match="component name"):
        with RunLogWriter(path) as log:
            log.meta(META)
            log.component("a/b", {"k": 0, "time": 0.0})
    with pytest.raises(LogError, match="does not exist"):
        RunLogWriter(tmp_path / "missing" / "run.mcap")
    assert list(tmp_path.iterdir()) == []


def test_a_run_without_verdict_is_readable(tmp_path):
    path = tmp_path / "run.mcap"
    with RunLogWriter(path) as log:
        log.meta(META)
        log.step({"k": 0, "time": 0.0})
    log = RunLog.open(path)
    assert log.verdict is None and log.summary()["verdict"] is None


def test_a_single_reason_is_summarised(tmp_path):
    path = tmp_path / "run.mcap"
    with RunLogWriter(path) as log:
        log.meta(META)
        log.verdict({"verdict": "error", "reason": "SUMO: no route", "monitors": []})
    assert RunLog.open(path).summary()["reasons"] == ["SUMO: no route"]


def test_reading_bad_files_is_a_log_error(tmp_path):
    with pytest.raises(LogError, match="no such file"):
        RunLog.open(tmp_path / "missing.mcap")
    with pytest.raises(LogError, match="is a directory"):
        RunLog.open(tmp_path)
    text = tmp_path / "notes.mcap"
    text.write_text("not an mcap file at all\n")
    with pytest.raises(LogError, match="not an MCAP file"):
        RunLog.open(text)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(LogError, match="not an MCAP file"):
        RunLog.open(empty)
    good = tmp_path / "good.mcap"
    write(good)
    truncated = tmp_path / "truncated.mcap"
    truncated.write_bytes(good.read_bytes()[:-100])
    with pytest.raises(LogError, match="not a readable MCAP file"):
        RunLog.open(truncated)


def test_an_mcap_file_that_is_not_an_avtest_log(tmp_path):
    from mcap.writer import Writer

    path = tmp_path / "other.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        ch = w.register_channel("/camera", "json", 0)
        w.add_message(ch, log_time=1, publish_time=1, data=b'{"frame": 1}')
        w.finish()
    with pytest.raises(LogError, match="not an avtest run log"):
        RunLog.open(path)


def test_cli_log_show(tmp_path, capsys):
    path = tmp_path / "run.mcap"
    write(path)
    assert main(["log", "show", str(path)]) == 0
    out = capsys.readouterr().out
    assert "campaign  pedestrian" in out and "verdict   fail" in out
    assert re.search(r"/avtest/component/planner +6\n", out)

    assert main(["log", "show", str(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["steps"] == 6 and summary["seed"] == 3 and summary["verdict"] == "fail"

    assert main(["log", "show", str(path), "--topic", "/avtest/step"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [json.loads(line) for line in lines] == steps()

    assert main(["log", "show", str(path), "--topic", "component/perception", "--json"]) == 0
    dumped = json.loads(capsys.readouterr().out)
    assert dumped["topic"] == "/avtest/component/perception" and len(dumped["messages"]) == 6


@pytest.mark.parametrize(
    "args, message",
    [
        (["missing.mcap"], "no such file"),
        (["bad.mcap"], "not a readable MCAP file"),
        (["run.mcap", "--topic", "nope"], "no topic 'nope'"),
    ],
)
def test_cli_log_show_errors(tmp_path, capsys, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.mcap").write_bytes(b"\x89MCAP0\r\ngarbage")
    write(tmp_path / "run.mcap")
    assert main(["log", "show", *args]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("error: ") and message in captured.err
    assert captured.err.count("\n") == 1
