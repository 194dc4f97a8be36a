"""The verdict of a run (avtest.campaign.verdict.judge) on hand-made traces of the left turn's
arena: which monitor fails at which step, and what its failure rests on (the step itself for a
state formula under G, the step and what follows for an obligation)."""

from __future__ import annotations

from avtest.campaign.verdict import judge
from avtest.contracts.algebra import Contract
from avtest.contracts.structure import TestStructure
from avtest.scenarios import left_turn as lt


def _trace(states: list[tuple[str, str, str]]) -> list[dict]:
    return [{"sys": s, "car": c, "ped": p} for s, c, p in states]


STRUCTURE = TestStructure(
    Contract("true", "F wait_car"),
    Contract("init", "G yield & G(sys = wait -> F sys = done)"),
    "t",
)


def test_a_state_formula_fails_at_its_step_and_an_obligation_on_its_suffix():
    trace = _trace(
        [
            ("approach", "far", "away"),
            ("wait", "conflict", "away"),
            ("wait", "conflict", "away"),
            ("turn", "conflict", "away"),  # turns while the car is in its path
            ("turn", "gone", "gone"),
        ]
    )
    result = judge(STRUCTURE, lt.arena(), trace)
    assert result["verdict"] == "fail"
    failed = {m["formula"]: m for m in result["monitors"] if not m["holds"]}
    assert failed["G yield"]["step"] == 3 and failed["G yield"]["rests_on"] == "step"
    obligation = failed["G(sys = wait -> F(sys = done))"]
    assert obligation["step"] == 1 and obligation["rests_on"] == "suffix"
    assert all("rests_on" not in m for m in result["monitors"] if m["holds"])
    assert result["reason"].startswith("the system violated its guarantee G yield at step 3")
