"""Interrupts, crashes and one writer per results folder (issue #17): Ctrl-C and SIGTERM stop a
campaign within seconds, keep its finished runs and leave no process behind; a segfaulting
system under test loses only its own run with every executor; a stale lock is taken over."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from avtest.campaign.executors import Executor
from avtest.campaign.runner import run_campaign
from avtest.logs.mcap_log import RunLog

CAMPAIGN = """
[campaign]
name = "interrupts"
seeds = [1, 2, 3, 4, 5, 6, 7, 8]

[sut]
kind = "component-av"
params = { visibility = "high" }

[tests]
t2 = { case = "pedestrian", unit = "t2" }
t3 = { case = "pedestrian", unit = "t3" }

[[run]]
compose = ["t2", "t3"]
"""


def _campaign(tmp_path: Path, text: str = CAMPAIGN) -> Path:
    root = tmp_path / "c"
    (root / "campaigns").mkdir(parents=True)
    path = root / "campaigns" / "interrupts.toml"
    path.write_text(text)
    return path


def _finished_logs(partial: Path) -> list[Path]:
    runs = partial / "runs"
    return [p for p in runs.glob("*.mcap") if not p.name.startswith(".")] if runs.is_dir() else []


def _lines(stream):
    for raw in stream:
        yield raw.decode(errors="replace")


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.parametrize(
    "how, code",
    [("SIGINT to the group", 130), ("SIGTERM", 143)],
    ids=["ctrl-c", "sigterm"],
)
def test_an_interrupt_keeps_finished_runs_and_leaves_no_process(tmp_path, how, code):
    path = _campaign(tmp_path)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "avtest", "run", str(path), "--out", str(out), "--workers", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,  # its own process group, as a shell job would be
    )
    partial = out.with_name("out.partial")
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(_lines(proc.stderr))))
    reader.start()
    deadline = time.monotonic() + 120
    while not any(": pass" in x for x in lines) and time.monotonic() < deadline:
        time.sleep(0.05)  # a run's line: its record is on its way to the campaign
    assert _finished_logs(partial), "no run finished within 120 s"
    time.sleep(0.5)
    if how == "SIGTERM":
        proc.send_signal(signal.SIGTERM)
    else:  # Ctrl-C on a terminal: every process of the foreground group gets SIGINT
        os.killpg(proc.pid, signal.SIGINT)
    sent = time.monotonic()
    proc.wait(timeout=30)
    assert time.monotonic() - sent < 10, "the campaign took more than 10 s to stop"
    reader.join(10)
    assert proc.returncode == code, "".join(lines)
    assert "interrupted" in lines[-1]
    deadline = time.monotonic() + 5
    while _group_alive(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _group_alive(proc.pid), "a process of the campaign outlived it"
    summary = json.loads((out / "summary.json").read_text())
    verdicts = [r["verdict"] for r in summary["runs"]]
    assert len(verdicts) == 8 and "interrupted" in verdicts
    assert summary["interrupted"] == ("SIGTERM" if how == "SIGTERM" else "SIGINT")
    assert summary["counts"]["interrupted"] == verdicts.count("interrupted")
    finished = [r for r in summary["runs"] if r["verdict"] != "interrupted"]
    assert finished and all(r["verdict"] == "pass" for r in finished)
    for r in finished:  # readable, complete logs
        assert RunLog.open(out / r["log"]).verdict["verdict"] == "pass"
    for r in summary["runs"]:
        if r["verdict"] == "interrupted":
            assert r["log"] is None and "stopped" in r["reason"]
    logs = sorted(p.name for p in (out / "runs").iterdir() if p.suffix == ".mcap")
    assert logs == sorted(Path(r["log"]).name for r in finished)  # nothing half-written
    assert not partial.exists() and not (out / ".lock").exists()


@pytest.mark.parametrize("workers", [1, 2])
def test_a_segfaulting_sut_loses_only_its_own_run(tmp_path, workers):
    """A system under test that kills its process (SIGSEGV) is that run's error, with the
    default executor (one run at a time) and with two workers; the other runs keep their
    verdicts."""
    text = CAMPAIGN.replace("seeds = [1, 2, 3, 4, 5, 6, 7, 8]", "seeds = [1]") + (
        '\n[[run]]\ncompose = ["t2", "t3"]\nfaults = ["planner_ignores_pedestrians"]\n'
        '\n[[run]]\ncompose = ["t2", "t3"]\nsut = "tests.campaign.crashing_sut:HardCrasher"\n'
        '\n[[run]]\ncompose = ["t2", "t3"]\n'
    )
    summary = run_campaign(_campaign(tmp_path, text), tmp_path / "out", executor=Executor(workers))
    assert [r["verdict"] for r in summary["runs"]] == ["pass", "fail", "error", "pass"]
    assert "SIGSEGV" in summary["runs"][2]["reason"]
    assert summary["runs"][2]["log"] is None


def test_a_stale_lock_is_taken_over_with_a_note(tmp_path, capsys):
    path = _campaign(tmp_path, CAMPAIGN.replace("[1, 2, 3, 4, 5, 6, 7, 8]", "[1]"))
    out = tmp_path / "out"
    partial = out.with_name("out.partial")
    (partial / "runs").mkdir(parents=True)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()  # a pid that no longer runs
    (partial / ".lock").write_text(json.dumps({"pid": dead.pid, "host": os.uname().nodename}))
    (partial / "runs" / "000_old.mcap").write_text("left by the dead run")
    summary = run_campaign(path, out)
    _, err = capsys.readouterr()
    assert f"taking over {partial}" in err and f"pid {dead.pid}" in err
    assert [r["verdict"] for r in summary["runs"]] == ["pass"]
    assert not (out / "runs" / "000_old.mcap").exists() and not partial.exists()


def test_a_second_writer_is_refused_and_the_first_is_intact(tmp_path, capsys):
    """Two concurrent runs into one results folder: the second is refused with one line while
    the first runs; the first finishes with all its runs."""
    from avtest.cli import main

    path = _campaign(tmp_path, CAMPAIGN.replace("[1, 2, 3, 4, 5, 6, 7, 8]", "[1, 2, 3]"))
    out = tmp_path / "out"
    first = subprocess.Popen(
        [sys.executable, "-m", "avtest", "run", str(path), "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    lock = out.with_name("out.partial") / ".lock"
    deadline = time.monotonic() + 60
    while not lock.exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    assert lock.exists() and first.poll() is None
    code = main(["run", str(path), "--out", str(out)])
    _, err = capsys.readouterr()
    assert code == 2 and err.count("\n") == 1 and "another avtest run is writing" in err
    assert first.wait(timeout=300) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert [r["verdict"] for r in summary["runs"]] == ["pass"] * 3


SECOND_SIGNAL = """
import sys, time
from avtest.campaign.processes import CampaignInterrupted, interruptible
with interruptible():
    try:
        print("ready", flush=True)
        time.sleep(60)
    except CampaignInterrupted:
        print("first", flush=True)
        time.sleep(60)  # writing the results, say: a second signal must not wait for this
"""


def test_a_second_signal_exits_at_once():
    proc = subprocess.Popen(
        [sys.executable, "-c", SECOND_SIGNAL], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    assert proc.stdout.readline() == b"ready\n"
    proc.send_signal(signal.SIGINT)
    assert proc.stdout.readline() == b"first\n"
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=10) == 130 and time.monotonic() - sent < 5
    assert b"SIGINT again" in proc.stderr.read()


def test_exit_status_gates_ci_and_strict_counts_inconclusive(tmp_path, capsys):
    """0 when nothing failed or broke (an invalid test is reported), 1 with --strict; 1 when a
    run failed; the failed run's lines name the violated guarantee and fit 100 columns."""
    from avtest.cli import main

    text = CAMPAIGN.replace("[1, 2, 3, 4, 5, 6, 7, 8]", "[1]") + (
        '\n[tests.never]\narena = "pedestrian"\n'
        'objective = { guarantee = "F ped_cw & G !ped_cw" }\n'
        'system = { assume = "G dyn_ped", guarantee = "G(detectable_high -> F stop_cw)" }\n'
        '\n[[run]]\ntest = "never"\n'
    )
    path = _campaign(tmp_path, text)
    assert main(["run", str(path), "--out", str(tmp_path / "a")]) == 0
    out, _ = capsys.readouterr()
    verdicts = [
        r["verdict"] for r in json.loads((tmp_path / "a" / "summary.json").read_text())["runs"]
    ]
    assert verdicts[0] == "pass" and verdicts[1] in ("invalid", "inconclusive"), verdicts
    assert main(["run", str(path), "--out", str(tmp_path / "b"), "--strict"]) == 1
    failing = path.with_name("failing.toml")
    failing.write_text(
        text.replace(
            'compose = ["t2", "t3"]\n',
            'compose = ["t2", "t3"]\nfaults = ["planner_ignores_pedestrians"]\n',
            1,
        )
    )
    capsys.readouterr()
    assert main(["run", str(failing), "--out", str(tmp_path / "f")]) == 1
    out, _ = capsys.readouterr()
    lines = [x for x in out.splitlines() if not x.startswith("results: ")]  # a path
    assert all(len(line) <= 100 for line in lines), out
    assert "violated its guarantee" in out and "blamed" not in out.splitlines()[0]


def test_a_run_process_whose_campaign_closed_its_pipe_ends_without_a_traceback():
    """A run that finishes after an interrupted campaign closed its end has nobody to tell: its
    process ends quietly (a BrokenPipeError traceback came after the campaign's last line)."""
    import multiprocessing

    from avtest.campaign.processes import _tell

    receive, send = multiprocessing.Pipe(duplex=False)
    receive.close()
    _tell(send, ("ok", {"verdict": "pass"}))  # raised BrokenPipeError before
    send.close()
    receive, send = multiprocessing.Pipe(duplex=False)
    _tell(send, ("ok", {"verdict": "pass"}))
    assert receive.recv() == ("ok", {"verdict": "pass"})
