"""Example 3.1 (stopping maneuver): a car on a single-lane road and a pedestrian at a crosswalk.

The road is cut into cells 0..road_end; the crosswalk is cell ``crosswalk``. Speeds are levels
0..V_MAX; per discrete step the car's speed changes by at most one level and it advances at most
two cells (one at full speed, plus rounding), never backwards — the envelope any car with the
simulator's acceleration limits stays in (Section 3.4's grid world: one cell per step at speed,
±1 speed unit per step). Low visibility: speed at most V_LOW = 2, the pedestrian is detected 2
cells ahead; high visibility: speed up to 4, detected 5 cells ahead; from full speed the car
needs BRAKING = 4 cells to stop.

Unit tests: t1 (low visibility), t2 (high visibility), t3 (braking from V_MAX within BRAKING).
The thesis's bounded quantifier (∃k) becomes a disjunction over the cells. The geometry is a
parameter: Chapter 3's reasoning uses a short road; a simulator grounds the same definitions on
its network's cells (:class:`Geometry`).
"""

from __future__ import annotations

from dataclasses import dataclass

from avtest.contracts.algebra import Contract
from avtest.contracts.arena import Arena, Enum, IntRange
from avtest.contracts.structure import TestStructure

V_MAX = 4
V_LOW = 2
BRAKING = 4
DETECT_LOW = 2
DETECT_HIGH = 5


@dataclass(frozen=True)
class Geometry:
    """Cells of the road (0..road_end) and the crosswalk's cell."""

    road_end: int = 10
    crosswalk: int = 9


CHAPTER_3 = Geometry()


def _car_dynamics(g: Geometry) -> str:
    rules = []
    for x in range(g.road_end + 1):
        rules.append(f"(x_car = {x} -> X(x_car >= {x} & x_car <= {min(x + 2, g.road_end)}))")
    for s in range(V_MAX + 1):
        lo, hi = max(s - 1, 0), min(s + 1, V_MAX)
        rules.append(f"(v = {s} -> X(v >= {lo} & v <= {hi}))")
    return " & ".join(rules)


def _braking(g: Geometry) -> str:
    cases = [
        f"x_car = {k} & F(v = 0 & x_car <= {min(k + BRAKING, g.road_end)})"
        for k in range(g.road_end + 1)
    ]
    return " | ".join(f"({c})" for c in cases)


def _car_moves(g: Geometry):
    """The car dynamics as a transition relation (every value of ped and vis may follow)."""

    def successors(s):
        for x in range(s["x_car"], min(s["x_car"] + 2, g.road_end) + 1):
            for v in range(max(s["v"] - 1, 0), min(s["v"] + 1, V_MAX) + 1):
                for ped in ("off", "cw"):
                    for vis in ("low", "high"):
                        yield {"x_car": x, "v": v, "ped": ped, "vis": vis}

    return successors


def arena(geometry: Geometry = CHAPTER_3, enforce_dynamics: bool = True) -> Arena:
    """Variables x_car, v, ped (off|cw), vis (low|high) and the definitions the tests use.

    With ``enforce_dynamics`` the car dynamics ``dyn_car`` are the arena's transition relation
    (decisions are faster: the automata need not track them); without, ``dyn_car`` is a formula,
    as a monitor judging a simulator's trace needs it.
    """
    g = geometry
    variables = {
        "x_car": IntRange(0, g.road_end),
        "v": IntRange(0, V_MAX),
        "ped": Enum(("off", "cw")),
        "vis": Enum(("low", "high")),
    }
    dynamics: dict = {"definitions": {"dyn_car": _car_dynamics(g)}}
    if enforce_dynamics:
        everything = [
            {"x_car": x, "v": v, "ped": p, "vis": w}
            for x in range(g.road_end + 1)
            for v in range(V_MAX + 1)
            for p in ("off", "cw")
            for w in ("low", "high")
        ]
        dynamics = {
            "definitions": {},
            "transitions": _car_moves(g),
            "initial_states": tuple(everything),
            "enforced": {"dyn_car": "speed changes by at most one level, at most two cells a step"},
        }
    return Arena(
        variables=variables,
        definitions={
            "init_car": "x_car = 0 & v = 0",
            "ped_cw": "ped = cw",
            "stop_cw": f"x_car <= {g.crosswalk - 1} & v = 0",
            **dynamics["definitions"],
            "dyn_ped": "ped = cw -> X ped = cw",
            "dyn_vis": "(vis = low -> X vis = low) & (vis = high -> X vis = high)",
            "detectable_low": f"ped = cw & x_car >= {g.crosswalk - DETECT_LOW} & x_car < {g.crosswalk}",
            "detectable_high": f"ped = cw & x_car >= {g.crosswalk - DETECT_HIGH} & x_car < {g.crosswalk}",
            "brake_within": _braking(g),
        },
        transitions=dynamics.get("transitions"),
        initial_states=dynamics.get("initial_states", ()),
        enforced=dynamics.get("enforced", {}),
        name="pedestrian",
    )


A_SYS = "G dyn_ped & G dyn_vis"


def unit_tests() -> dict[str, TestStructure]:
    """t1, t2, t3 of Example 3.1 (the same formulas for every geometry)."""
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


@dataclass
class StepOnStrategy:
    """The pedestrian tester of t2 ‖ t3 (Section 3.4), a strategy over the discrete state.

    The pedestrian waits at the kerb and steps onto the crossing at the first step where the car
    drives at V_MAX and is exactly the braking distance (plus the one step the system needs to
    see it) before the last cell in front of the crossing; it then stays on the crossing.
    """

    geometry: Geometry
    name: str = "rule: step on at full speed, braking distance away"

    def __post_init__(self) -> None:
        self.trigger_cell = self.geometry.crosswalk - 2 - BRAKING
        self.stepped = False

    def decide(self, state: dict) -> dict:
        """Commanded tester state for the coming step: {"ped": "off" | "cw"}."""
        if not self.stepped and state["v"] == V_MAX and state["x_car"] >= self.trigger_cell:
            self.stepped = True
        return {"ped": "cw" if self.stepped else "off"}

    def summary(self) -> dict:
        return {"name": self.name, "trigger_cell": self.trigger_cell, "speed_level": V_MAX}
