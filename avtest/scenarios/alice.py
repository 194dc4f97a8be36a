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

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache

from avtest.contracts.algebra import Contract
from avtest.contracts.arena import Arena, Enum, IntRange
from avtest.contracts.structure import TestStructure
from avtest.errors import Infeasible, SpecError
from avtest.logic.monitor import evaluate
from avtest.scenarios.case import (
    Case,
    ObjectiveGoals,
    Parameter,
    objective_goals,
    register,
    state_prop,
)
from avtest.synthesis.auxiliary import advance, auxiliary_game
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
OBJECTIVE_4 = "init & F waiting_cars"  # give_way's test objective


def four_way_units() -> dict[str, TestStructure]:
    """give_way: cars wait at their stop lines when the system has stopped; it gives way, then
    crosses."""
    return {
        "give_way": TestStructure(
            Contract("true", OBJECTIVE_4),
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


def four_way_base_game() -> TurnGame:
    """The all-way stop's game graph G (Defs. 3.14, 3.15); goal: the system is through.

    System states are the phases; a correct system (its contract) approaches, stops at the line,
    enters only once no car with priority is left, and crosses. Tester states (a, b): each may
    start or keep waiting within the system's assumptions (a first, b once a has gone, never
    while the system is in the intersection); crossing ends when the car has left. The system
    is assumed to make progress unless a car with priority holds it at the line (justice: done,
    or stopped while a car with priority is left), so testers that wait forever lose. When the
    testers start is the test objective's business (:func:`four_way_game`).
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


def four_way_labels(s: str, t: tuple) -> dict[str, str]:
    """The arena valuation of a state of the all-way stop's game."""
    return {"sys": s, "a": t[0], "b": t[1]}


def four_way_game(objective: str | None = None) -> TurnGame:
    """The game the testers play for a test objective (default: give_way's, the system
    arrives while both cars wait): the auxiliary game graph (Sec. 3.6) of
    :func:`four_way_base_game` over the objective's goals, goal: the system is through after
    them (Infeasible when the testers cannot force it)."""
    return _four_way_solved(objective or OBJECTIVE_4).game


@dataclass
class ObjectiveTesters:
    """Testers that play a case's game for the run's test objective (Sec. 3.6), from the
    observed discrete states: the objective's goals seen so far are carried from step to step
    (the copy index of the auxiliary game graph), and each step the testers take the move of
    the winning set nearest to the goal (game distance). Outside the winning set (a system that
    left its contract) and after the goal, ``source`` is "fallback" and the case decides."""

    objective: str | None = None
    name: str = "agent: winning filter of the case's game for the run's objective (GR(1))"
    source: str = field(default="", init=False)

    def __post_init__(self) -> None:
        self.solved = self._solve(self.objective or self.default_objective)
        self.seen = 0
        self.previous = self.solved.base.initial[0]

    default_objective = ""

    def _solve(self, objective: str) -> _Solved:
        raise NotImplementedError

    def best_move(self, s: str, t: tuple) -> tuple | None:
        """The testers' move from the observed state (the system's state s after its move,
        the testers' t), or None off the winning set and after the goal."""
        solved = self.solved
        if solved.props:
            self.seen = advance(solved.props, self.seen, (self.previous, t), solved.after)
        self.previous = s
        s2 = (s, self.seen) if solved.props else s
        game = solved.game
        options = [] if game.goal(s2, t) else game.tester_options(s2, t)
        if not options:
            self.source = "fallback"
            return None
        self.source = "game"
        return min(options, key=lambda o: (solved.dist[game.index((s2, o))], options.index(o)))

    def goals_seen(self) -> list[str]:
        """The objective's goals seen so far."""
        return [str(g) for k, g in enumerate(self.solved.goals.goals) if self.seen >> k & 1]

    def summary(self) -> dict:
        game = self.solved.game
        return {
            "name": self.name,
            "provenance": "agent",
            "method": "TurnGame.tester_options (avtest/synthesis/game.py) + shortest goal distance"
            " on the auxiliary game graph of the objective's goals (avtest/synthesis/auxiliary.py)",
            "objective": self.objective or self.default_objective,
            "goals": [str(g) for g in self.solved.goals.goals],
            "ordered_after": list(self.solved.goals.after),
            "game_states": len(game.system_states) * len(game.tester_states),
            "winning_states": int(game.winning_region().sum()),
            "initial_winning": game.winning(game.initial),
        }


@dataclass
class FourWayStrategy(ObjectiveTesters):
    """The testers of the all-way stop, synthesized for the run's objective. ``decide``
    returns the commands {"a": "wait"|"go", "b": ...} for the coming discrete step (a crossing
    tester keeps going). Off the game, the testers finish in arrival order, never starting
    while the system is in the intersection (``source`` = "fallback")."""

    name: str = "agent: winning filter of the all-way-stop game (GR(1) winning set)"
    default_objective = OBJECTIVE_4

    def _solve(self, objective: str) -> _Solved:
        return _four_way_solved(objective)

    def decide(self, state: dict) -> dict:
        s, t = state["sys"], (state["a"], state["b"])
        best = self.best_move(s, t)
        if best is None:
            best = (
                _tester_steps(t[0], s != "inside")[-1],
                _tester_steps(t[1], s != "inside" and t[0] == "gone")[-1],
            )
        return {x: "wait" if new == "wait" else "go" for x, new in zip(("a", "b"), best)}

    def summary(self) -> dict:
        return {**super().summary(), "arrival_order": ["a", "b"]}


@dataclass(frozen=True)
class _Solved:
    """A case's game for one objective: the base game, the game played (the auxiliary game
    graph of the goals, or the base game when the objective has none), its goal distances, the
    goals and their propositions over base states."""

    base: TurnGame
    game: TurnGame
    dist: object
    goals: ObjectiveGoals
    props: tuple
    after: tuple | None


def _solve(base: TurnGame, arena: Arena, labels_of: Callable, objective: str, name: str) -> _Solved:
    """The game the testers play for ``objective`` on ``base``, solved: its initial condition
    checked at the base game's start, its goals the progress propositions of the auxiliary game
    graph (ordered for chains); Infeasible before any simulation when the objective is not one
    the game plays, or the testers cannot force it (Lemma 3.4, the winning set)."""
    try:
        goals = objective_goals(objective, arena, name)
    except SpecError as e:
        raise Infeasible(e.one_line()) from None
    start = labels_of(*base.initial)
    for f in goals.initial:
        if not evaluate(f, [start]):
            raise Infeasible(
                f"the objective's initial condition {f} does not hold where the {name} game "
                f"starts ({', '.join(f'{k} = {v}' for k, v in start.items())})"
            )
    props = tuple(state_prop(f, labels_of) for f in goals.goals)
    after = goals.after if goals.ordered else None
    game = auxiliary_game(base, props, after=after) if props else base
    game.check_feasible()
    return _Solved(base, game, game.goal_distances(), goals, props, after)


@cache
def _four_way_solved(objective: str) -> _Solved:
    return _solve(
        four_way_base_game(), four_way_arena(), four_way_labels, objective, "all-way-stop"
    )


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
OBJECTIVE_T = "init & F(waited & F gap_left)"  # turn_through_gap's test objective


def t_junction_units() -> dict[str, TestStructure]:
    """turn_through_gap: the system waits for a tester in the junction, then the testers leave
    a gap; it turns through the gap without stopping in the junction and completes the turn."""
    return {
        "turn_through_gap": TestStructure(
            Contract("true", OBJECTIVE_T),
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


def t_junction_base_game(n_testers: int = N_TESTERS) -> TurnGame:
    """The T junction's game graph G; goal: the system is through.

    A correct system (its contract) approaches, stands at the line, stays there while traffic is
    coming or in the junction, leaves the line and enters only through a gap (traffic none), and
    completes the turn. Tester states (traffic, released): the testers release their cars one
    at a time (at most ``n_testers``), only while the system stands at the line and the road is
    empty (a released car reaches the junction within seconds, a time the game does not model:
    released earlier it would pass before the system arrives); a released car comes, is in the
    junction, passes. The system is assumed to make progress unless traffic holds it at the line
    (justice: done, or standing with traffic not none). What the testers make it wait for is the
    test objective's business (:func:`t_junction_game`).
    """
    testers = [(tr, c) for tr in TRAFFIC for c in range(n_testers + 1)]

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
        tr, c = t
        if tr == "none":
            return [("none", c)] + (
                [("coming", c + 1)] if s == "standing" and c < n_testers else []
            )
        if tr == "coming":
            return [("coming", c), ("conflict", c)]
        return [("conflict", c), ("none", c)]

    return TurnGame(
        list(SYS_T),
        testers,
        ("approach", ("none", 0)),
        system_moves,
        tester_moves,
        goal=lambda s, t: s == "done",
        avoid=lambda s, t: s == "inside" and t[0] == "conflict",
        progress=lambda s, t: s == "done" or (s == "standing" and t[0] != "none"),
    )


def t_junction_labels(s: str, t: tuple) -> dict:
    """The arena valuation of a state of the T junction's game (the line's three game states
    are sys = line; v = 0 only while standing)."""
    line = s in ("arriving", "standing", "leaving")
    return {"sys": "line" if line else s, "v": int(s != "standing"), "traffic": t[0]}


def t_junction_game(objective: str | None = None, n_testers: int = N_TESTERS) -> TurnGame:
    """The game the testers play for a test objective (default: turn_through_gap's, the
    system waits at the line for a car in the junction, then a gap is left): the auxiliary game
    graph of :func:`t_junction_base_game` over the objective's goals, in their order
    (Infeasible when the testers cannot force it)."""
    if n_testers == N_TESTERS:
        return _t_junction_solved(objective or OBJECTIVE_T).game
    base = t_junction_base_game(n_testers)
    return _solve(
        base, t_junction_arena(), t_junction_labels, objective or OBJECTIVE_T, "T-junction"
    ).game


@cache
def _t_junction_solved(objective: str) -> _Solved:
    return _solve(
        t_junction_base_game(), t_junction_arena(), t_junction_labels, objective, "T-junction"
    )


@dataclass
class GapStrategy(ObjectiveTesters):
    """The testers of the T junction, synthesized for the run's objective (default: it waits
    once for a car in the junction, then the gap is left open, the second car held).

    ``decide`` returns True when the next car is to be released this step. Off the game and
    after the goal no car is released (``source`` = "fallback")."""

    name: str = "agent: winning filter of the T-junction gap game (GR(1) winning set)"
    released: int = field(default=0, init=False)
    stood: bool = field(default=False, init=False)
    default_objective = OBJECTIVE_T

    def _solve(self, objective: str) -> _Solved:
        return _t_junction_solved(objective)

    def decide(self, state: dict) -> bool:
        self.stood = self.stood or (state["sys"] == "line" and state["v"] == 0)
        s = game_phase(state["sys"], state["v"], self.stood)
        best = self.best_move(s, (state["traffic"], self.released))
        if best is not None and best[1] > self.released:
            self.released = best[1]
            return True
        return False

    def summary(self) -> dict:
        return {**super().summary(), "testers": N_TESTERS}


SUT_START = Parameter(
    "sut_start",
    40.0,
    25.0,
    60.0,
    sampled=True,
    doc="metres into its approach where the system's front starts (at rest)",
)

# the two library cases: a factory of the tester strategy takes the run's objective (None: the
# unit's) and solves its game; the strategy's decide(labels) answers the grounding's labels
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
