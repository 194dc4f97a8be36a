"""Example 3.4 (unprotected left turn): wait for the oncoming car, wait for the pedestrian.

The system approaches the intersection, waits at the stop line, turns, and is done. The tester
car is far, in the conflict zone, or gone; the tester pedestrian is away, crossing, or gone. The
testers start moving once the system has reached the stop line, and both eventually pass
(A_sys). A correct system yields until both have cleared its path and eventually completes the
turn (G_sys). On every such execution the system waits for the car and waits for the
pedestrian, so the two unit objectives hold on the same executions: composing them triggers the
temporal-constraint refinement of Proposition 3.3, which asks to see each wait on its own.
"""

from __future__ import annotations

from avtest.contracts.algebra import Contract
from avtest.contracts.arena import Arena, Enum
from avtest.contracts.structure import TestStructure


def arena() -> Arena:
    """sys (approach|wait|turn|done), car (far|conflict|gone), ped (away|crossing|gone)."""
    return Arena(
        variables={
            "sys": Enum(("approach", "wait", "turn", "done")),
            "car": Enum(("far", "conflict", "gone")),
            "ped": Enum(("away", "crossing", "gone")),
        },
        definitions={
            "wait_car": "sys = wait & car = conflict",
            "wait_ped": "sys = wait & ped = crossing",
            "dyn_sys": "(sys = approach -> X(sys = approach | sys = wait))"
            " & (sys = wait -> X(sys = wait | sys = turn))"
            " & (sys = turn -> X(sys = turn | sys = done)) & (sys = done -> X sys = done)",
            "dyn_car": "(car = far -> X(car = far | car = conflict))"
            " & (car = conflict -> X(car = conflict | car = gone)) & (car = gone -> X car = gone)",
            "dyn_ped": "(ped = away -> X(ped = away | ped = crossing))"
            " & (ped = crossing -> X(ped = crossing | ped = gone)) & (ped = gone -> X ped = gone)",
            "hold": "sys = approach -> car = far & ped = away",
            "yield": "sys = turn | sys = done -> car = gone & ped = gone",
            "init": "sys = approach & car = far & ped = away",
        },
        name="left_turn",
    )


A_SYS = "init & G dyn_car & G dyn_ped & G hold & F car = gone & F ped = gone"
G_SYS = "G dyn_sys & G yield & F sys = done"


def unit_tests() -> dict[str, TestStructure]:
    """wait_car and wait_ped: the two unit tests of Example 3.4."""
    system = Contract(A_SYS, G_SYS)
    return {
        "wait_car": TestStructure(Contract("true", "F wait_car"), system, "wait_car"),
        "wait_ped": TestStructure(Contract("true", "F wait_ped"), system, "wait_ped"),
    }
