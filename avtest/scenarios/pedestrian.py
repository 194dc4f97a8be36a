"""Example 3.1 (stopping maneuver): a car on a single-lane road and a pedestrian at a crosswalk.

Cells 0..ROAD_END along the road, the crosswalk at cell CROSSWALK. The car moves one cell per
step while its speed v is positive and changes v by at most one per step (so from V_MAX = 4 it
needs exactly BRAKING = 4 cells to stop). Low visibility: speed at most V_LOW = 2, the pedestrian
is detected 2 cells ahead; high visibility: speed up to 4, detected 5 cells ahead.

Unit tests: t1 (low visibility), t2 (high visibility), t3 (braking from V_MAX within BRAKING).
The thesis's bounded quantifier (∃k) becomes a disjunction over the cells.
"""

from __future__ import annotations

from avtest.contracts.algebra import Contract
from avtest.contracts.arena import Arena, Enum, IntRange
from avtest.contracts.structure import TestStructure

ROAD_END = 10
CROSSWALK = 9
V_MAX = 4
V_LOW = 2
BRAKING = 4
DETECT_LOW = 2
DETECT_HIGH = 5


def _car_dynamics() -> str:
    rules = []
    for x in range(ROAD_END + 1):
        ahead = min(x + 1, ROAD_END)
        rules.append(f"(x_car = {x} & v > 0 -> X x_car = {ahead})")
        rules.append(f"(x_car = {x} & v = 0 -> X x_car = {x})")
    for s in range(V_MAX + 1):
        lo, hi = max(s - 1, 0), min(s + 1, V_MAX)
        rules.append(f"(v = {s} -> X(v >= {lo} & v <= {hi}))")
    return " & ".join(rules)


def _braking() -> str:
    cases = [
        f"x_car = {k} & F(v = 0 & x_car <= {min(k + BRAKING, ROAD_END)})"
        for k in range(ROAD_END + 1)
    ]
    return " | ".join(f"({c})" for c in cases)


def arena() -> Arena:
    """Variables x_car, v, ped (off|cw), vis (low|high) and the definitions the tests use."""
    return Arena(
        variables={
            "x_car": IntRange(0, ROAD_END),
            "v": IntRange(0, V_MAX),
            "ped": Enum(("off", "cw")),
            "vis": Enum(("low", "high")),
        },
        definitions={
            "init_car": "x_car = 0 & v = 0",
            "ped_cw": "ped = cw",
            "stop_cw": f"x_car <= {CROSSWALK - 1} & v = 0",
            "dyn_car": _car_dynamics(),
            "dyn_ped": "ped = cw -> X ped = cw",
            "dyn_vis": "(vis = low -> X vis = low) & (vis = high -> X vis = high)",
            "detectable_low": f"ped = cw & x_car >= {CROSSWALK - DETECT_LOW} & x_car < {CROSSWALK}",
            "detectable_high": f"ped = cw & x_car >= {CROSSWALK - DETECT_HIGH} & x_car < {CROSSWALK}",
            "brake_within": _braking(),
        },
        name="pedestrian",
    )


A_SYS = "G dyn_ped & G dyn_vis"


def unit_tests() -> dict[str, TestStructure]:
    """t1, t2, t3 of Example 3.1."""
    reaction = "F ped_cw & G(ped_cw -> F stop_cw)"
    return {
        "t1": TestStructure(
            Contract("true", f"init_car & G vis = low & {reaction}"),
            Contract(
                A_SYS,
                f"G dyn_car & G(vis = low -> v <= {V_LOW}) & G(detectable_low -> F stop_cw)",
            ),
            "t1",
        ),
        "t2": TestStructure(
            Contract("true", f"init_car & G vis = high & {reaction}"),
            Contract(
                A_SYS,
                f"G dyn_car & G(vis = high -> v <= {V_MAX}) & G(detectable_high -> F stop_cw)",
            ),
            "t2",
        ),
        "t3": TestStructure(
            Contract("true", f"F(v = {V_MAX} & brake_within)"),
            Contract(A_SYS, "G dyn_car"),
            "t3",
        ),
    }
