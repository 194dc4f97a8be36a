"""The stop-sign case, added as docs/architecture.md says a case is added: one scenario module
(avtest/scenarios/stop_sign.py) and one grounding module (avtest/sim/sumo/stop_sign.py), listed
once each; run in the real SUMO through the one engine."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from avtest.campaign.verdict import judge
from avtest.scenarios import case
from avtest.sim.groundings import grounding_class, run_case
from avtest.sim.sut import Command, Observation
from avtest.sim.systems import make_sut
from avtest.sim.views import ConflictView

from .writers import Recorder

PACKAGE = Path(__file__).resolve().parents[2] / "avtest"


class RunsTheSign:
    """A car that keeps 8 m/s whatever: it drives through the stop sign."""

    name = "runs-the-sign"

    def act(self, obs: Observation) -> Command:
        assert isinstance(obs.view, ConflictView) and obs.view.stop_line is not None
        return Command(8.0)

    def components(self) -> dict:
        return {}


def _judge(sut, seed: int = 1) -> tuple[dict, list[dict]]:
    writer = Recorder()
    result = run_case("stop_sign", sut, seed, writer)
    return judge(case("stop_sign").units["full_stop"], result.arena, result.trace), writer.steps


@pytest.mark.parametrize("kind", ["component-av", "sumo-default"])
def test_a_correct_car_stops_at_the_sign_and_passes(kind):
    verdict, steps = _judge(make_sut(kind, {}, []))
    assert verdict["verdict"] == "pass", verdict["reason"]
    phases = [s["labels"]["sys"] for s in steps]
    assert phases.index("stopped") < phases.index("inside") < phases.index("done")
    first_inside = phases.index("inside")
    # it stood still at the line before it entered: a speed sample, or SUMO's halting time
    # (SUMO's own driver stops at a stop sign for a moment, between two samples)
    first_stopped = phases.index("stopped")
    before, at = steps[first_stopped - 1]["sut"], steps[first_stopped]["sut"]
    assert at["speed"] < 0.05 or at["halted"] > before["halted"]
    assert all(s["sut"]["to_line"] >= 0 for s in steps[:first_inside])


def test_a_car_that_runs_the_sign_fails_at_the_step_it_does():
    verdict, steps = _judge(RunsTheSign())
    assert verdict["verdict"] == "fail"
    failed = [m for m in verdict["monitors"] if m["role"] == "guarantee" and not m["holds"]]
    assert failed[0]["formula"] == "G full_stop"
    k = failed[0]["step"]
    assert steps[k]["labels"]["sys"] == "line" and steps[k + 1]["labels"]["sys"] == "inside"
    assert steps[k + 1]["sut"]["speed"] > 5.0


def test_the_case_is_one_scenario_module_and_one_grounding_module():
    assert case("stop_sign").simulators == ("sumo",)
    assert grounding_class("stop_sign", "sumo").network == "t_junction"
    mentions = sorted(
        str(p.relative_to(PACKAGE))
        for p in PACKAGE.rglob("*.py")
        if re.search(r"\bstop_sign\b", p.read_text())
    )
    # the two modules, the two lists of modules that load them, and component-av's own
    # declaration of the faults that act at a stop sign (optional: without it none would)
    assert mentions == [
        "scenarios/case.py",
        "scenarios/stop_sign.py",
        "sim/component_av.py",
        "sim/groundings.py",
        "sim/sumo/stop_sign.py",
    ]
