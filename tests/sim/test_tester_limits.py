"""No tester moves faster or accelerates harder than its declared limits, in any case (issue
#16): every SUMO grounding with testers declares them in the meta message
(``grounding.tester_limits``: max_speed, and max_accel / max_decel for vehicles), and its logs,
read back here, keep them, with no jump between two steps longer than max_speed · dt."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from avtest.logs.mcap_log import RunLog, RunLogWriter
from avtest.sim.groundings import grounded_cases, grounding_class, run_case
from avtest.sim.systems import make_sut

from .writers import campaign_log

TOL = 1e-6
SUTS = ("component-av", "sumo-default")


# cases without tester actors: a stop sign; road closures only (the static and reactive routes)
NO_TESTERS = {"stop_sign", "route_static", "route_reactive"}


def _with_testers() -> list[str]:
    """The SUMO cases whose runs have tester vehicles or pedestrians (all of them drive)."""
    return [c for c in grounded_cases("sumo") if c not in NO_TESTERS]


@pytest.mark.parametrize("name", sorted(NO_TESTERS))
def test_cases_without_testers_log_none(tmp_path, name):
    log = _log(tmp_path / "run.mcap", name, "component-av", 1)
    assert log.steps and not any(s.get("testers") for s in log.steps)


def _log(path: Path, name: str, sut: str, seed: int) -> RunLog:
    with RunLogWriter(path) as writer:
        run_case(name, make_sut(sut, {"visibility": "high"}, []), seed, campaign_log(writer))
    return RunLog.open(path)


def check_limits(log: RunLog) -> int:
    """Assert every tester of every step within its declared limits; the moves checked."""
    g = log.meta["grounding"]
    limits = g["tester_limits"]
    dt = g.get("round", g["dt"])  # the lane change's discrete step is a 2 s round
    checked = 0
    for before, now in zip(log.steps, log.steps[1:]):
        assert set(now["testers"]) <= set(limits), (now["k"], set(now["testers"]))
        for name, t in now["testers"].items():
            lim, prev = limits[name], before["testers"].get(name, {})
            if "speed" not in t or "speed" not in prev:
                continue  # it has left the network
            where = (log.meta["case"], now["k"], name)
            assert -TOL <= t["speed"] <= lim["max_speed"] + TOL, where
            if "max_accel" in lim:  # a vehicle: its speed changes within its limits
                dv = t["speed"] - prev["speed"]
                assert -lim["max_decel"] * dt - TOL <= dv <= lim["max_accel"] * dt + TOL, where
                jump = math.dist((t["x"], t["y"]), (prev["x"], prev["y"]))
            elif t.get("lane", t.get("edge")) == prev.get("lane", prev.get("edge")):
                jump = abs(t["lane_pos"] - prev["lane_pos"])  # a pedestrian, along its way
            else:
                continue  # SUMO's pedestrian x/y jump on walking areas: no distance to check
            assert jump <= lim["max_speed"] * dt + 0.01, (where, jump)
            checked += 1
    return checked


@pytest.mark.parametrize("sut", SUTS)
@pytest.mark.parametrize("name", _with_testers())
def test_every_tester_keeps_its_declared_limits(tmp_path, name, sut):
    if grounding_class(name, "sumo").network is None:
        pytest.skip(f"{name} has no shipped network")
    log = _log(tmp_path / "run.mcap", name, sut, 1)
    assert check_limits(log) > 10, "too few tester moves were checked"
