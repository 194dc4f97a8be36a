"""Executors (issue #9): local processes and Dask give the summary of the sequential run, and a
campaign survives a Dask worker killed in the middle of it."""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path

import pytest

from avtest.campaign.executors import Executor
from avtest.campaign.runner import run_campaign
from avtest.errors import CampaignError

REPO = Path(__file__).resolve().parents[2]

CAMPAIGN = """
[campaign]
name = "executors"
seeds = [1, 2, 3]

[sut]
kind = "component-av"
params = { visibility = "high" }

[tests]
t2 = { case = "pedestrian", unit = "t2" }
t3 = { case = "pedestrian", unit = "t3" }

[[run]]
compose = ["t2", "t3"]

[[run]]
compose = ["t2", "t3"]
faults = ["planner_ignores_pedestrians"]
"""


@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("exec")
    (root / "campaigns").mkdir()
    path = root / "campaigns" / "executors.toml"
    path.write_text(CAMPAIGN)
    return path


def _verdicts(summary: dict) -> list[tuple]:
    return [
        (r["test"], r["seed"], r["sut"], tuple(r["faults"]), r["verdict"], r["reason"])
        for r in summary["runs"]
    ]


@pytest.fixture(scope="module")
def sequential(campaign, tmp_path_factory):
    return run_campaign(campaign, tmp_path_factory.mktemp("seq") / "out")


def test_process_pool_gives_the_sequential_summary(campaign, sequential, tmp_path):
    pooled = run_campaign(campaign, tmp_path / "out", executor=Executor(workers=2))
    assert _verdicts(pooled) == _verdicts(sequential)
    assert [r["verdict"] for r in pooled["runs"]] == ["pass"] * 3 + ["fail"] * 3
    a = Path(sequential["runs"][0]["log"]).read_bytes()
    assert Path(pooled["runs"][0]["log"]).read_bytes() == a  # same seed, same log bytes
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert len(summary["runs"]) == 6


def test_dask_local_cluster_gives_the_sequential_summary(campaign, sequential, tmp_path):
    pytest.importorskip("dask.distributed")
    result = run_campaign(campaign, tmp_path / "out", executor=Executor(dask_local=2))
    assert _verdicts(result) == _verdicts(sequential)


def test_a_killed_dask_worker_does_not_lose_runs(campaign, sequential, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    client = distributed.Client(cluster)
    try:
        pids = client.run(os.getpid)
        out = tmp_path / "out"
        partial = out.with_name("out.partial")
        killed: list[int] = []

        def kill_one_when_running() -> None:
            deadline = time.time() + 60
            while time.time() < deadline:
                if partial.is_dir() and any((partial / "runs").glob("*.mcap")):
                    pid = sorted(pids.values())[0]
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)
                    return
                time.sleep(0.05)

        killer = threading.Thread(target=kill_one_when_running)
        killer.start()
        result = run_campaign(campaign, out, executor=Executor(scheduler=cluster.scheduler_address))
        killer.join()
        assert killed, "no worker was killed: the campaign finished before any log appeared"
        assert len(result["runs"]) == 6  # every run accounted for
        got = _verdicts(result)
        want = _verdicts(sequential)
        for g, w in zip(got, want):
            assert g == w or g[4] == "error" and "worker failed twice" in g[5]
        assert sum(g == w for g, w in zip(got, want)) >= 5
    finally:
        client.close()
        cluster.close()


def test_bad_executor_options():
    with pytest.raises(CampaignError, match="between 1 and 256"):
        Executor(workers=0)
    with pytest.raises(CampaignError, match="between 1 and 256"):
        Executor(dask_local=100_000)
    with pytest.raises(CampaignError, match="not both"):
        Executor(scheduler="tcp://127.0.0.1:1", dask_local=2)
    with pytest.raises(CampaignError, match="not both"):
        Executor(workers=2, dask_local=2)


def test_unreachable_scheduler_is_one_line_error(campaign, tmp_path, capsys):
    pytest.importorskip("dask.distributed")
    from avtest.cli import main

    out = tmp_path / "out"
    code = main(["run", str(campaign), "--out", str(out), "--scheduler", "tcp://127.0.0.1:9"])
    _, err = capsys.readouterr()
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1
    assert "Dask scheduler" in err
    assert not out.exists() and not out.with_name("out.partial").exists()
