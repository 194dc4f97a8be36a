"""Example 3.2 (aircraft formation): two aircraft swap positions clockwise or counterclockwise.

Each aircraft a_i is at left or right in the formation, or passing over the top or under the bottom
while swapping. A clockwise swap moves the aircraft at left over the top to right and the one at right
under the bottom to left; counterclockwise the other way round. The tester sends swap directives;
an aircraft that receives one executes it (G_i^swap, Eq. 3.5).

Case I splits aircraft a1 and its objective off φ_cw; Case II splits the clockwise objective off
φ_cw ∧ φ_ccw; Case III splits only the system. The thesis's C1_sys uses the dynamics of both
aircraft; here it guarantees a1's own dynamics (``dyn_a1``), which is what Eq. 3.7 moves into the
assumptions.
"""

from __future__ import annotations

from avtest.contracts.algebra import Contract
from avtest.contracts.arena import Arena, Boolean, Enum
from avtest.contracts.structure import TestStructure
from avtest.scenarios.case import Case, register

POSITIONS = ("left", "right", "top", "bottom")


def _swap(i: str) -> str:
    x = f"x_{i}"
    return (
        f"G(cw_{i} & {x} = left -> F {x} = right) & G(cw_{i} & {x} = right -> F {x} = left)"
        f" & G(ccw_{i} & {x} = left -> F {x} = right) & G(ccw_{i} & {x} = right -> F {x} = left)"
        f" & G(cw_{i} -> G(({x} = left -> X {x} != bottom) & ({x} = right -> X {x} != top)))"
        f" & G(ccw_{i} -> G(({x} = left -> X {x} != top) & ({x} = right -> X {x} != bottom)))"
    )


def _dyn(i: str) -> str:
    x = f"x_{i}"
    return (
        f"G({x} = top -> X({x} = top | {x} = left | {x} = right))"
        f" & G({x} = bottom -> X({x} = bottom | {x} = left | {x} = right))"
        f" & G({x} = left -> X({x} = left | {x} = top | {x} = bottom))"
        f" & G({x} = right -> X({x} = right | {x} = top | {x} = bottom))"
    )


def arena() -> Arena:
    """Positions of a1 and a2 and the four swap directives."""
    variables = {"x_a1": Enum(POSITIONS), "x_a2": Enum(POSITIONS)}
    for i in ("a1", "a2"):
        variables[f"cw_{i}"] = Boolean()
        variables[f"ccw_{i}"] = Boolean()
    return Arena(
        variables=variables,
        definitions={
            "swap_a1": _swap("a1"),
            "swap_a2": _swap("a2"),
            "dyn_a1": _dyn("a1"),
            "dyn_a2": _dyn("a2"),
            "safe": "G x_a1 != x_a2",
            "dir_safe": "G !(cw_a1 & ccw_a2) & G !(ccw_a1 & cw_a2)",
            "dir_limit": "G !(cw_a1 & ccw_a1) & G !(cw_a2 & ccw_a2)",
            "init": "x_a1 = left & x_a2 = right",
        },
        name="aircraft",
    )


PHI_CW = "F cw_a1 & F cw_a2"
PHI_CCW = "F ccw_a1 & F ccw_a2"
A_SYS = "dir_limit & dir_safe"


def unit_tests() -> dict[str, TestStructure]:
    """The structures of Cases I–III: full tests and the unit tests that are split off."""
    system = Contract(A_SYS, "safe & swap_a1 & swap_a2 & dyn_a1 & dyn_a2")
    return {
        # Case I: the clockwise swap; a1 and its directive are already certified
        "swap_cw": TestStructure(Contract("true", PHI_CW), system, "swap_cw"),
        "a1_cw": TestStructure(
            Contract("true", "F cw_a1"), Contract(A_SYS, "swap_a1 & dyn_a1"), "a1_cw"
        ),
        # Case II: both swaps; the clockwise one was demonstrated already
        "swap_both": TestStructure(Contract("true", f"{PHI_CW} & {PHI_CCW}"), system, "swap_both"),
        "cw_done": TestStructure(Contract("true", PHI_CW), system, "cw_done"),
        # Case III: split off aircraft a1 only
        "a1": TestStructure(Contract("true", "true"), Contract(A_SYS, "swap_a1 & dyn_a1"), "a1"),
    }


CASE = register(
    Case(
        name="aircraft",
        title="Example 3.2: two aircraft swap positions (test structures only)",
        make_arena=arena,
        make_units=unit_tests,
    )
)
