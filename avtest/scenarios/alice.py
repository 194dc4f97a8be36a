"""Alice's two intersections (Section 5.4): the all-way stop and the left turn at a T junction.

The DARPA Urban Challenge failures of Caltech's Alice that Section 5.4 diagnoses, as test
structures (Def. 3.3) over small discrete arenas, with tester strategies synthesized on their
game graphs (Defs. 3.14, 3.15) with the winning filter of :mod:`avtest.synthesis.game` (the
testers' winning set, computed with the GR(1) solver).

``four_way`` (Case 1, Fig. 5.11): the system ``sys`` approaches an all-way stop (``approach``),
reaches its stop line (``line``), has come to a full stop there (``stopped``), is in the
intersection (``inside``) and through it (``done``). Two tester cars ``a`` and ``b`` are already
waiting at their stop lines (``wait``) when it arrives; they cross in arrival order (``cross``,
``gone``): a first, then b. Objective: the system arrives while both wait. System: stop, give
way to every car that arrived before it (no entry while one of them has not gone), then cross.

``t_junction`` (Case 2, Fig. 5.13): the system turns left from the side road across the through
road's traffic. ``sys`` is approach, ``near`` (the last metres before the line), ``line``,
``inside`` (the junction), ``done``; ``v`` is 0 when it stands, 1 when it moves; ``traffic`` is
``none`` (no released tester before or in the junction), ``coming`` (a released tester
approaching) or ``conflict`` (a tester in the junction). Objective: the system waits at the line
for a tester in the junction, and the testers then leave a gap. System: enter only through a
gap, never stop inside the junction, complete the turn.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache

from avtest.contracts.algebra import Contract
from avtest.contracts.arena import Arena, Enum, IntRange
from avtest.contracts.structure import TestStructure
from avtest.scenarios.case import Case, Parameter, register
from avtest.synthesis.game import TurnGame

__all__ = [
    "four_way",
    "t_junction",
    "four_way_arena",
    "t_junction_arena",
    "four_way_units",
    "t_junction_units",
    "four_way_game",
    "t_junction_game",
    "FourWayStrategy",
    "GapStrategy",
]

# --- Case 1: the all-way stop ----------------------------------------------------------------

PHASES_4 = ("approach", "line", "stopped", "inside", "done")
TESTER = ("wait", "cross", "gone")


def four_way_arena() -> Arena:
    """sys (approach|line|stopped|inside|done), a and b (wait|cross|gone)."""

    def dyn(x: str) -> str:
        return (
            f"({x} = wait -> X({x} = wait | {x} = cross))"
            f" & ({x} = cross -> X({x} = cross | {x} = gone)) & ({x} = gone -> X {x} = gone)"
        )

    return Arena(
        variables={"sys": Enum(PHASES_4), "a": Enum(TESTER), "b": Enum(TESTER)},
        definitions={
            "init": "sys = approach & a = wait & b = wait",
            "dyn_sys": "(sys = approach -> X(sys = approach | sys = line))"
            " & (sys = line -> X(sys = line | sys = stopped))"
            " & (sys = stopped -> X(sys = stopped | sys = inside))"
            " & (sys = inside -> X(sys = inside | sys = done)) & (sys = done -> X sys = done)",
            "dyn_a": dyn("a"),
            "dyn_b": dyn("b"),
            # the testers cross in their arrival order (a arrived first) ...
            "order": "b = cross -> a = gone",
            # ... and never start while the system is in the intersection
            "no_cut_a": "(a = wait & X a = cross) -> sys != inside",
            "no_cut_b": "(b = wait & X b = cross) -> sys != inside",
            "waiting_cars": "sys = stopped & a = wait & b = wait",
            # a car that arrived before the system has not gone yet: it has priority
            "priority": "a != gone | b != gone",
            "give_way": "sys = inside -> a = gone & b = gone",
        },
        name="alice_four_way",
    )


A_SYS_4 = "G dyn_a & G dyn_b & G order & G no_cut_a & G no_cut_b & F a = gone & F b = gone"
G_SYS_4 = "G dyn_sys & G give_way & F sys = done"


def four_way_units() -> dict[str, TestStructure]:
    """give_way: cars wait at their stop lines when the system has stopped; it gives way, then
    crosses."""
    return {
        "give_way": TestStructure(
            Contract("true", "init & F waiting_cars"),
            Contract(A_SYS_4, G_SYS_4),
            "give_way",
        )
    }


def _blocked(t: tuple) -> bool:
    """A tester with priority has not gone."""
    return t[0] != "gone" or t[1] != "gone"


def _tester_steps(x: str, may_start: bool) -> list[str]:
    if x == "wait":
        return ["wait", "cross"] if may_start else ["wait"]
    if x == "cross":
        return ["cross", "gone"]
    return ["gone"]


def four_way_game() -> TurnGame:
    """The all-way stop's game graph (Defs. 3.14, 3.15); goal: the system is through.

    System states are the phases; a correct system (its contract) approaches, stops at the line,
    enters only once no car with priority is left, and crosses. Tester states (a, b): they wait
    until the system has stopped (the test objective: it arrives while they wait), then each may
    start (a first, b once a has gone) or keep waiting, but never while the system is in the
    intersection; crossing ends when the car has left. The system is assumed to make progress
    unless a car with priority holds it at the line (justice: done, or stopped while a car with
    priority is left), so testers that wait forever lose.
    """
    testers = [(a, b) for a in TESTER for b in TESTER]

    def system_moves(s, t):
        return {
            "approach": ["approach", "line"],
            "line": ["line", "stopped"],
            "stopped": ["stopped"] if _blocked(t) else ["stopped", "inside"],
            "inside": ["inside", "done"],
            "done": ["done"],
        }[s]

    def tester_moves(s, t):
        if s in ("approach", "line"):
            return [t]  # they wait for the system to stop
        start = s != "inside"
        a, b = t
        return [
            (a2, b2)
            for a2 in _tester_steps(a, start)
            for b2 in _tester_steps(b, start and a == "gone")
        ]

    return TurnGame(
        list(PHASES_4),
        testers,
        ("approach", ("wait", "wait")),
        system_moves,
        tester_moves,
        goal=lambda s, t: s == "done",
        progress=lambda s, t: s == "done" or (s == "stopped" and _blocked(t)),
    )


@cache
def _four_way_solved() -> tuple[TurnGame, object]:
    game = four_way_game()
    game.check_feasible()
    return game, game.goal_distances()


@dataclass
class FourWayStrategy:
    """The testers of ``give_way``, synthesized: in the observed discrete state, each waiting
    tester is sent off iff the winning move nearest to the goal (game distance) starts it.

    ``decide`` returns the commands {"a": "wait"|"go", "b": ...} for the coming discrete step
    (a crossing tester keeps going). Outside the winning set (a system that left its contract)
    and after the goal, the testers finish in arrival order, never starting while the system is
    in the intersection (``source`` = "fallback").
    """

    name: str = "agent: winning filter of the all-way-stop game (GR(1) winning set)"
    source: str = field(default="", init=False)

    def decide(self, state: dict) -> dict:
        game, dist = _four_way_solved()
        s, t = state["sys"], (state["a"], state["b"])
        options = [] if game.goal(s, t) else game.tester_options(s, t)
        if options:
            best = min(options, key=lambda o: (dist[game.index((s, o))], options.index(o)))
            self.source = "game"
        else:
            best = (
                _tester_steps(t[0], s != "inside")[-1],
                _tester_steps(t[1], s != "inside" and t[0] == "gone")[-1],
            )
            self.source = "fallback"
        return {x: "wait" if new == "wait" else "go" for x, new in zip(("a", "b"), best)}

    def summary(self) -> dict:
        game, dist = _four_way_solved()
        return {
            "name": self.name,
            "provenance": "agent",
            "method": "TurnGame.tester_options (avtest/synthesis/game.py) + shortest goal distance",
            "game_states": len(game.system_states) * len(game.tester_states),
            "winning_states": int(game.winning_region().sum()),
            "initial_winning": game.winning(game.initial),
            "arrival_order": ["a", "b"],
        }


# --- Case 2: the left turn at the T junction --------------------------------------------------

PHASES_T = ("approach", "near", "line", "inside", "done")
TRAFFIC = ("none", "coming", "conflict")
N_TESTERS = 2  # the tester that makes the system wait, and the one behind the gap


def t_junction_arena() -> Arena:
    """sys (approach|near|line|inside|done), v (0 stands, 1 moves), traffic (none|coming|conflict)."""
    return Arena(
        variables={"sys": Enum(PHASES_T), "v": IntRange(0, 1), "traffic": Enum(TRAFFIC)},
        definitions={
            "init": "sys = approach & traffic = none",
            "dyn_sys": "(sys = approach -> X(sys = approach | sys = near))"
            " & (sys = near -> X(sys = near | sys = line))"
            " & (sys = line -> X(sys = line | sys = inside))"
            " & (sys = inside -> X(sys = inside | sys = done)) & (sys = done -> X sys = done)",
            "dyn_traffic": "(traffic = none -> X(traffic = none | traffic = coming))"
            " & (traffic = coming -> X(traffic = coming | traffic = conflict))"
            " & (traffic = conflict -> X(traffic = conflict | traffic = none))",
            # the testers never send a car towards the system while it is in the junction
            "hold_gap": "(sys = inside & traffic = none) -> X traffic = none",
            "waited": "sys = line & v = 0 & traffic = conflict",
            "gap_left": "sys = line & traffic = none",
            "through_gap": "(sys = line & X sys = inside) -> traffic = none",
            "no_stop_inside": "sys = inside -> v = 1",
        },
        name="alice_t_junction",
    )


A_SYS_T = "G dyn_traffic & G hold_gap & G F traffic = none"
G_SYS_T = "G dyn_sys & G through_gap & G no_stop_inside & F sys = done"


def t_junction_units() -> dict[str, TestStructure]:
    """turn_through_gap: the system waits for a tester in the junction, then the testers leave
    a gap; it turns through the gap without stopping in the junction and completes the turn."""
    return {
        "turn_through_gap": TestStructure(
            Contract("true", "init & F(waited & F gap_left)"),
            Contract(A_SYS_T, G_SYS_T),
            "turn_through_gap",
        )
    }


#: the game's system states: the arena's phases, with the line split by the system's memory
#: (arriving, standing, leaving after it stood): a correct system stands at the line first
SYS_T = ("approach", "near", "arriving", "standing", "leaving", "inside", "done")


def game_phase(sys: str, v: int, stood: bool) -> str:
    """The game's system state of an arena valuation (``stood``: it has stood at the line)."""
    if sys != "line":
        return sys
    if v == 0:
        return "standing"
    return "leaving" if stood else "arriving"


def t_junction_game(n_testers: int = N_TESTERS) -> TurnGame:
    """The T junction's game graph; goal: the system is through after it waited for a tester.

    A correct system (its contract) approaches, stands at the line, stays there while traffic is
    coming or in the junction, leaves the line and enters only through a gap (traffic none), and
    completes the turn. Tester states (traffic, released, waited): the testers release their
    cars one at a time (at most ``n_testers``), only while the system stands at the line and the
    road is empty; a released car comes, is in the junction, passes. ``waited`` records that
    the system stood at the line with a car in the junction (the objective's first part). The
    system is assumed to make progress unless traffic holds it at the line (justice: done, or
    standing with traffic not none), so testers that never release lose.
    """
    testers = [(tr, c, w) for tr in TRAFFIC for c in range(n_testers + 1) for w in (False, True)]

    def system_moves(s, t):
        clear = t[0] == "none"
        return {
            "approach": ["approach", "near"],
            "near": ["near", "arriving", "standing"],
            "arriving": ["arriving", "standing"],
            "standing": ["standing", "leaving", "inside"] if clear else ["standing"],
            "leaving": ["leaving", "inside"] if clear else ["leaving"],
            "inside": ["inside", "done"],
            "done": ["done"],
        }[s]

    def tester_moves(s, t):
        tr, c, w = t
        if tr == "none":
            nxt = [("none", c)]
            if s == "standing" and c < n_testers:
                nxt.append(("coming", c + 1))
        elif tr == "coming":
            nxt = [("coming", c), ("conflict", c)]
        else:
            nxt = [("conflict", c), ("none", c)]
        return [(tr2, c2, w or (s == "standing" and tr2 == "conflict")) for tr2, c2 in nxt]

    return TurnGame(
        list(SYS_T),
        testers,
        ("approach", ("none", 0, False)),
        system_moves,
        tester_moves,
        goal=lambda s, t: s == "done" and t[2],
        avoid=lambda s, t: s == "inside" and t[0] == "conflict",
        progress=lambda s, t: s == "done" or (s == "standing" and t[0] != "none"),
    )


@cache
def _t_junction_solved() -> tuple[TurnGame, object]:
    game = t_junction_game()
    game.check_feasible()
    return game, game.goal_distances()


@dataclass
class GapStrategy:
    """The testers of ``turn_through_gap``, synthesized: in the observed discrete state (and the
    testers' own memory: cars released, waited seen), the next car is released iff the winning
    move nearest to the goal releases it. It releases the first car once the system stands at
    the line and, once the system has waited for it, leaves the gap open (holding the second).

    ``decide`` returns True when the next car is to be released this step. Outside the winning
    set and after the goal no car is released (``source`` = "fallback").
    """

    name: str = "agent: winning filter of the T-junction gap game (GR(1) winning set)"
    released: int = 0
    waited: bool = False
    stood: bool = False
    source: str = field(default="", init=False)

    def decide(self, state: dict) -> bool:
        game, dist = _t_junction_solved()
        self.stood = self.stood or (state["sys"] == "line" and state["v"] == 0)
        s = game_phase(state["sys"], state["v"], self.stood)
        self.waited = self.waited or (s == "standing" and state["traffic"] == "conflict")
        t = (state["traffic"], self.released, self.waited)
        options = [] if game.goal(s, t) else game.tester_options(s, t)
        if not options:
            self.source = "fallback"
            return False
        self.source = "game"
        best = min(options, key=lambda o: (dist[game.index((s, o))], options.index(o)))
        if best[1] > self.released:
            self.released = best[1]
            return True
        return False

    def summary(self) -> dict:
        game, _ = _t_junction_solved()
        return {
            "name": self.name,
            "provenance": "agent",
            "method": "TurnGame.tester_options (avtest/synthesis/game.py) + shortest goal distance",
            "game_states": len(game.system_states) * len(game.tester_states),
            "winning_states": int(game.winning_region().sum()),
            "initial_winning": game.winning(game.initial),
            "testers": N_TESTERS,
        }


SUT_START = Parameter(
    "sut_start",
    40.0,
    25.0,
    60.0,
    sampled=True,
    doc="metres into its approach where the system's front starts (at rest)",
)

# the two library cases: factories of the tester strategy take no discrete model (the games
# are fixed); the strategy's decide(labels) answers the grounding's labels of each step
four_way = register(
    Case(
        name="alice_four_way",
        title="Section 5.4, Case 1: Alice at the all-way stop",
        make_arena=four_way_arena,
        make_units=four_way_units,
        strategies={"agent": FourWayStrategy},
        parameters={"sut_start": SUT_START},
        simulators=("sumo",),
    )
)
t_junction = register(
    Case(
        name="alice_t_junction",
        title="Section 5.4, Case 2: Alice's left turn at the T junction",
        make_arena=t_junction_arena,
        make_units=t_junction_units,
        strategies={"agent": GapStrategy},
        parameters={"sut_start": SUT_START},
        simulators=("sumo",),
    )
)
