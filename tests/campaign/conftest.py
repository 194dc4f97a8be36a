"""Shared by the campaign tests: a real pedestrian run's log."""

from __future__ import annotations

from pathlib import Path

from avtest.logs.mcap_log import RunLog, RunLogWriter, TaggedWriter
from avtest.sim.groundings import run_case
from avtest.sim.systems import make_sut


def pedestrian_run_log(path: Path, seed: int) -> RunLog:
    """A component-av pedestrian run of ``seed`` in SUMO, logged to ``path`` and read back."""
    writer = RunLogWriter(path)
    run_case(
        "pedestrian",
        make_sut("component-av", {}, []),
        seed,
        TaggedWriter(writer, campaign="c", test="t"),
    )
    writer.verdict({"verdict": "pass"})
    writer.close()
    return RunLog.open(path)
