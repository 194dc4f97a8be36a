"""component-av's faults: every fault accepted for a case changes that case's run; the others
are refused before anything runs (one error line, exit 2)."""

from __future__ import annotations

import json

import pytest

from avtest.cli import main
from avtest.errors import SpecError
from avtest.sim.component_av import FAULTS_BY_CASE
from avtest.sim.groundings import run_case
from avtest.sim.systems import FAULTS, check_sut_spec, make_sut

from .writers import Recorder

SEED = 1
# a fault that acts only in a corner of its case's scenarios is tried there
CORNERS = {"merge_lift_off": {"cruise": 6.0, "t1_lag": 0.5}}


def _run(case: str, faults: list[str], scenario=None) -> tuple[list[dict], list[str]]:
    writer = Recorder()
    sut = make_sut("component-av", {}, faults)
    result = run_case(case, sut, SEED, writer, scenario=scenario)
    commands = [json.dumps(s["command"], sort_keys=True) for s in writer.steps]
    return result.trace, commands


@pytest.mark.parametrize("case", sorted(FAULTS_BY_CASE))
def test_every_accepted_fault_changes_the_run(case):
    for fault in FAULTS_BY_CASE[case]:
        trace, commands = _run(case, [], CORNERS.get(fault))
        faulty_trace, faulty_commands = _run(case, [fault], CORNERS.get(fault))
        assert (faulty_trace, faulty_commands) != (trace, commands), (case, fault)


def test_a_fault_that_does_not_act_in_the_case_is_refused():
    for case, acting in FAULTS_BY_CASE.items():
        for fault in set(FAULTS) - set(acting):
            with pytest.raises(SpecError, match=f"does not act in case {case}"):
                check_sut_spec("component-av", [fault], case=case)
    with pytest.raises(SpecError, match="faults that do: none"):
        check_sut_spec("component-av", ["tracker_overshoot"], case="route_static")


def test_the_campaign_refuses_it_with_one_line(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text(
        '[tests]\nt = { case = "alice_four_way", unit = "give_way" }\n'
        '[[run]]\ntest = "t"\nfaults = ["tracker_overshoot"]\n'
    )
    code = main(["run", str(path), "--out", str(tmp_path / "out")])
    _, err = capsys.readouterr()
    assert code == 2 and err.count("\n") == 1
    assert err.startswith(f"error: {path}:5: fault 'tracker_overshoot' does not act in case")
    assert not (tmp_path / "out").exists()
