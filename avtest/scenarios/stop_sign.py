"""A stop sign: the system must come to a full stop at the line before it enters the junction.

The walkthrough case of ``docs/architecture.md`` (adding a case is this module plus one
grounding module per simulator, :mod:`avtest.sim.sumo.stop_sign`). It has no tester: the test
environment is the sign itself, and the test objective only asks that the run reaches it.

``sys`` is ``approach`` (on the approach, before the line zone), ``line`` (at the line: within
the last metres before it), ``stopped`` (it has stood at the line), ``inside`` (past the line,
in the junction) and ``done`` (through it). A correct system goes through these in order
(``dyn_sys``): in particular it never enters the junction from ``line`` or ``approach``, which
is running the sign.
"""

from __future__ import annotations

from avtest.contracts.algebra import Contract
from avtest.contracts.arena import Arena, Enum
from avtest.contracts.structure import TestStructure
from avtest.scenarios.case import Case, Parameter, register

PHASES = ("approach", "line", "stopped", "inside", "done")


def arena() -> Arena:
    """sys (approach|line|stopped|inside|done) and the order a correct system keeps."""
    order = " & ".join(
        f"(sys = {a} -> X(sys = {a} | sys = {b}))" for a, b in zip(PHASES, PHASES[1:])
    )
    return Arena(
        variables={"sys": Enum(PHASES)},
        definitions={
            "at_sign": "sys = line | sys = stopped",
            "dyn_sys": f"{order} & (sys = done -> X sys = done)",
            "full_stop": "sys = line -> X(sys = line | sys = stopped)",
        },
        name="stop_sign",
    )


def unit_tests() -> dict[str, TestStructure]:
    """full_stop: arrive at the sign; the system stops there, then drives through."""
    return {
        "full_stop": TestStructure(
            Contract("true", "F at_sign"),
            Contract("true", "G full_stop & G dyn_sys & F sys = done"),
            "full_stop",
        )
    }


class NoTester:
    """The test environment of a case without testers: it decides nothing."""

    name = "none: the sign is the test environment"

    def decide(self, state: dict) -> dict:
        """No tester commands."""
        return {}

    def summary(self) -> dict:
        """What a run's meta message records about the (absent) tester strategy."""
        return {"name": self.name, "kind": "none"}


CASE = register(
    Case(
        name="stop_sign",
        title="A stop sign: full stop at the line, then through the junction",
        make_arena=arena,
        make_units=unit_tests,
        strategies={"none": NoTester},
        parameters={
            "sut_start": Parameter(
                "sut_start",
                40.0,
                20.0,
                60.0,
                sampled=True,
                doc="metres into its approach where the car's front starts (at rest)",
            )
        },
        simulators=("sumo",),
    )
)
