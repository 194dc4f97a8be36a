"""Example 3.3 (lane change): the system merges from the top lane between two tester cars.

Two lanes of LENGTH cells (x = 0 … LENGTH-1; lane y = 1 top, y = 2 bottom). The system starts at
x = 0 in the top lane and may stay, move forward, or merge diagonally into the bottom lane; the
testers start at cells 0 and 1 of the bottom lane and move 0 or +1 per step without overtaking.
These dynamics are the arena's transition relation (``dyn_sys``, ``dyn_test`` and ``init`` hold on
every behaviour). Unit tests (Table 3.3): merge in front of tester 1, merge behind tester 2.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from avtest.contracts.algebra import Contract
from avtest.contracts.arena import Arena, Boolean, Enum, IntRange
from avtest.contracts.structure import TestStructure
from avtest.errors import Infeasible, SpecError
from avtest.logic.ltl import Formula
from avtest.logic.monitor import evaluate
from avtest.scenarios.case import (
    Case,
    GameSearch,
    Parameter,
    eventual_goals,
    register,
)
from avtest.synthesis.game import TurnGame
from avtest.synthesis.mcts import MCTSStrategy

LENGTH = 10


def _successors(s: Mapping[str, int]) -> Iterator[dict[str, int]]:
    last = LENGTH - 1
    x, y = s["x_sys"], s["y_sys"]
    moves = {(x, y), (min(x + 1, last), y)}
    if y == 1 and x < last:
        moves.add((x + 1, 2))
    for xs, ys in sorted(moves):
        for d1 in (0, 1):
            for d2 in (0, 1):
                t1, t2 = min(s["x_t1"] + d1, last), min(s["x_t2"] + d2, last)
                if t1 < t2:
                    yield {"x_sys": xs, "y_sys": ys, "x_t1": t1, "x_t2": t2}


def _next_to(tester: str, offset: int) -> str:
    cells = [
        f"(x_{tester} = {i} & x_sys = {i + offset})"
        for i in range(LENGTH)
        if 0 <= i + offset < LENGTH
    ]
    return "y_sys = 2 & (" + " | ".join(cells) + ")"


def arena() -> Arena:
    """The 2 × LENGTH road with the system and two testers."""
    return Arena(
        variables={
            "x_sys": IntRange(0, LENGTH - 1),
            "y_sys": IntRange(1, 2),
            "x_t1": IntRange(0, LENGTH - 1),
            "x_t2": IntRange(0, LENGTH - 1),
        },
        definitions={
            "in_front_of_t1": _next_to("t1", +1),
            "behind_t2": _next_to("t2", -1),
            "safe_sys": "G !(y_sys = 2 & (x_sys = x_t1 | x_sys = x_t2))",
            "merged": "y_sys = 2",
        },
        transitions=_successors,
        initial_states=({"x_sys": 0, "y_sys": 1, "x_t1": 0, "x_t2": 1},),
        enforced={
            "dyn_sys": "stay, forward, or merge diagonally into the bottom lane",
            "dyn_test": "each tester stays or moves one cell forward, without overtaking",
            "init": "system at x = 0 in the top lane, testers at cells 0 and 1 of the bottom lane",
        },
        name="lane_change",
    )


def unit_tests() -> dict[str, TestStructure]:
    """merge_front (φ_test,1) and merge_behind (φ_test,2) with the system contract (3.8)."""
    system = Contract("dyn_test & safe_sys", "dyn_sys & safe_sys & F merged")
    return {
        "merge_front": TestStructure(Contract("true", "F in_front_of_t1"), system, "merge_front"),
        "merge_behind": TestStructure(Contract("true", "F behind_t2"), system, "merge_behind"),
    }


# --- the game of Section 3.6 (Example 3.3, continued) -------------------------------------------


def lane_change_game(
    track: int = 10, system_start: int = -1, goal: Callable[[tuple, tuple], bool] | None = None
) -> TurnGame:
    """The lane-change game graph (Defs. 3.14, 3.15): testers start at cells 0 and 1 of the lower
    lane, the system at ``system_start`` of the top lane; cells run to ``track``.

    Turns alternate, the system first. The system merges diagonally when that cell is free,
    otherwise moves forward or stays; once in the lower lane the test is over. The testers move
    0 or +1 each without overtaking or running into the system. The objective: the system merges
    between them (one cell in front of tester 1 and one behind tester 2). The testers must never
    leave the system stuck at the end of the top lane, nor let it merge anywhere else.

    The system starts one cell behind tester 1: level with it (``system_start = 0``), a system
    that moves forward every turn keeps tester 1 from ever getting ahead, and the objective cannot
    be forced (Lemma 3.4 then rejects the test).

    ``goal``: the merge states the test objective asks for (:func:`objective_goal`); default
    Eq. (3.9)'s, between the testers.
    """
    systems = [(x, y) for x in range(system_start, track + 1) for y in (1, 2)]
    testers = [(a, b) for a in range(track + 1) for b in range(track + 1) if a < b]

    def system_moves(s, t):
        x, y = s
        if y == 2 or x == track:
            return [s]
        if x + 1 not in t:
            return [(x + 1, 2)]  # merges as soon as the diagonal cell is free
        return [(x, 1), (x + 1, 1)]

    def tester_moves(s, t):
        occupied = s[0] if s[1] == 2 else None
        out = []
        for d1 in (0, 1):
            for d2 in (0, 1):
                a, b = min(t[0] + d1, track), min(t[1] + d2, track)
                if a < b and occupied not in (a, b):
                    out.append((a, b))
        return out

    def between(s, t):
        return s[1] == 2 and s[0] == t[0] + 1 == t[1] - 1

    goal = goal or between

    def avoid(s, t):
        return (s[1] == 1 and s[0] == track) or (s[1] == 2 and not goal(s, t))

    return TurnGame(
        systems,
        testers,
        ((system_start, 1), (0, 1)),
        system_moves,
        tester_moves,
        goal,
        avoid,
        progress=lambda s, t: s[1] == 2,
    )


def objective_goal(objective: Formula | str, track: int = 10) -> Callable[[tuple, tuple], bool]:
    """The game's goal for a run's test objective (Sec. 3.6: the tester's game is the case's
    discrete model with the objective's automaton): the merge states where every φ of the
    objective's ``F φ`` conjuncts holds (``F in_front_of_t1`` alone: the system merges in front
    of tester 1, wherever tester 2 is; Eq. 3.9's composition: between them). A SpecError if the
    objective is not a conjunction of ``F φ`` over the cells (the game has no other goals)."""
    wanted = eventual_goals(objective, trace_arena(track), "lane-change merge")
    judged: dict[tuple, bool] = {}  # the game asks about the same states again and again

    def goal(s: tuple, t: tuple) -> bool:
        if s[1] != 2:
            return False
        answer = judged.get((s, t))
        if answer is None:
            state = {"x_sys": s[0], "y_sys": s[1], "x_t1": t[0], "x_t2": t[1], "blame": "none"}
            answer = judged[(s, t)] = all(evaluate(f, [state]) for f in wanted)
        return answer

    return goal


@functools.lru_cache(maxsize=8)
def objective_game(track: int, objective: str | None = None) -> TurnGame:
    """The testers' game for a run's test objective (None: Eq. 3.9's, between the testers),
    solved; Infeasible if the game cannot play it or no tester strategy forces it from the
    start (Lemma 3.4). Both simulators' groundings play it."""
    try:
        goal = None if objective is None else objective_goal(objective, track)
    except SpecError as e:
        raise Infeasible(e.one_line()) from None
    game = lane_change_game(track, goal=goal)
    game.solve()
    if not game.winning(game.initial):
        raise Infeasible(
            f"no tester strategy forces {objective} from the start (the system in cell -1 of "
            "the top lane, the testers in cells 0 and 1)"
        )
    return game


def random_system(s, t, rng):
    """The system of Example 3.3: merges when free, otherwise moves forward or stays at random."""
    x, y = s
    if y == 2:
        return s
    if x + 1 not in t:
        return (x + 1, 2)
    return rng.choice([(x, 1), (x + 1, 1)])


def merge_cell(execution) -> int:
    """Difficulty (Def. 3.18): the x-cell where the system merged (0 if it did not)."""
    for s, _ in execution:
        if s[1] == 2:
            return s[0]
    return 0


# --- the arena that judges a simulator's trace (the game's coordinates) --------------------------


def _moves(var: str, lo: int, hi: int, last: int) -> str:
    """``var`` stays or moves one cell forward (not beyond ``last``) every step."""
    parts = []
    for i in range(lo, hi + 1):
        nxt = f"{var} = {i}" if i >= last else f"({var} = {i} | {var} = {i + 1})"
        parts.append(f"({var} = {i} -> X {nxt})")
    return " & ".join(parts)


def _beside(tester: str, offset: int, lo: int, hi: int) -> str:
    cells = [
        f"(x_{tester} = {i} & x_sys = {i + offset})"
        for i in range(lo, hi + 1)
        if lo <= i + offset <= hi
    ]
    return "y_sys = 2 & (" + " | ".join(cells) + ")"


def trace_arena(track: int = 10) -> Arena:
    """The lane change's arena for judging a simulator's trace (the grounding of Sec. 3.6).

    Cells are those of :func:`lane_change_game`: the system starts at x = -1 of the top lane,
    the testers at 0 and 1 of the bottom lane, the top lane's merge zone ends at ``track``
    (``track + 1``: beyond it). The dynamics are formulas here, not the transition relation
    (a monitor of a simulated trace must check them), and ``blame`` records, for a state where
    the system shares a bottom-lane cell with a tester, who entered the other's cell: the
    system (``sys``: it merged or drove into an occupied cell) or a tester (``test``). The
    system's contract in the game (Def. 3.15) only merges into a free cell, so a collision
    the system causes violates ``dyn_sys``; one a tester causes violates ``safe_sys``, which
    is also the system's assumption.
    """
    hi = track + 1
    cells = IntRange(-1, hi)
    top, bottom = [], []
    for i in range(-1, hi + 1):
        if i < track:
            top.append(
                f"(y_sys = 1 & x_sys = {i} -> X (y_sys = 1 & (x_sys = {i} | x_sys = {i + 1}) | "
                f"y_sys = 2 & x_sys = {i + 1}))"
            )
        else:
            top.append(f"(y_sys = 1 & x_sys = {i} -> X (y_sys = 1 & x_sys = {i}))")
        nxt = f"x_sys = {i}" if i >= hi else f"(x_sys = {i} | x_sys = {i + 1})"
        bottom.append(f"(y_sys = 2 & x_sys = {i} -> X (y_sys = 2 & {nxt}))")
    shared = "y_sys = 2 & (x_sys = x_t1 | x_sys = x_t2)"
    testers = " & ".join(["x_t1 < x_t2", _moves("x_t1", 0, hi, hi), _moves("x_t2", 0, hi, hi)])
    return Arena(
        variables={**_cell_variables(cells), "blame": Enum(("none", "sys", "test"))},
        definitions={
            "in_front_of_t1": _beside("t1", +1, -1, hi),
            "behind_t2": _beside("t2", -1, -1, hi),
            "safe_sys": f"G !({shared} & blame = test)",
            "merged": "y_sys = 2",
            "dyn_sys": f"G ({' & '.join(top + bottom)} & !({shared} & blame = sys))",
            "dyn_test": f"G ({testers})",
            "init": "x_sys = -1 & y_sys = 1 & x_t1 = 0 & x_t2 = 1",
        },
        name="lane_change",
    )


def _cell_variables(cells: IntRange) -> dict:
    """The game's cells and lanes, in both of the lane change's arenas."""
    return {"x_sys": cells, "y_sys": IntRange(1, 2), "x_t1": cells, "x_t2": cells}


@dataclass(frozen=True)
class GeometricTrack:
    """The model of a grounding that reads the lane change's labels from the cars' geometry
    (SUMO): the track of the testers' game; its trace is judged by :func:`geometric_arena`."""

    track: int = 10


def geometric_arena(track: int = 10) -> Arena:
    """The lane change's arena for a trace whose labels are read from the simulator's geometry
    (docs/propositions.md): the cells (``x_*``) stay in the trace for the testers' strategy and
    the log, the verdict reads only the geometric labels.

    ``follower`` / ``leader``: the tester directly behind / ahead of the system on its lane
    (bumper gaps; ``none`` in the top lane); ``blame``: who caused a collision (overlapping
    footprints or SUMO's collision report, or a merge that leaves less than the minimum gap):
    ``sys`` when the system merged into the tester or ran into it from behind, ``test`` when a
    tester ran into the system; ``fast``: the system drove faster than the merge zone's speed
    (one cell per step); ``testers_ok``: both testers on the target lane in order, within their
    declared speed and acceleration limits. So ``dyn_sys`` (the game's moves: forward at most at
    the zone's pace, one merge into the target lane, never into a tester) and ``safe_sys`` (no
    tester runs into the system) are judged on geometry, not on shared 14 m cells.
    """
    hi = track + 1
    cells = IntRange(-1, hi)
    testers = Enum(("none", "t1", "t2"))
    return Arena(
        variables={
            **_cell_variables(cells),
            "follower": testers,
            "leader": testers,
            "blame": Enum(("none", "sys", "test")),
            "fast": Boolean(),
            "testers_ok": Boolean(),
        },
        definitions={
            "in_front_of_t1": "y_sys = 2 & follower = t1",
            "behind_t2": "y_sys = 2 & leader = t2",
            "safe_sys": "G !(blame = test)",
            "merged": "y_sys = 2",
            "dyn_sys": "G (!fast & !(blame = sys) & (y_sys = 2 -> X y_sys = 2))",
            "dyn_test": "G testers_ok",
            "init": "x_sys = -1 & y_sys = 1 & x_t1 = 0 & x_t2 = 1",
        },
        name="lane_change",
    )


def _judging_arena(model: Any) -> Arena:
    """The arena for a grounding's model: geometric labels, or the game's cells (an int)."""
    if isinstance(model, GeometricTrack):
        return geometric_arena(model.track)
    return trace_arena(model if model is not None else 10)


# --- the case ------------------------------------------------------------------------------------


def tester_strategy(game: TurnGame, seed: int, rollouts: int = 200) -> MCTSStrategy:
    """The testers' strategy of Sec. 3.6: Monte Carlo search (Algorithm 3.1) over the moves that
    keep ``game`` (solved) in the testers' exact winning set, rollouts against
    :func:`random_system`, difficulty :func:`merge_cell` (Def. 3.18)."""
    return MCTSStrategy(
        game, random_system, merge_cell, rollouts=rollouts, seed=seed, winning_filter=game
    )


def strategy_summary(game: TurnGame, rollouts: int, seed: int, track: int) -> dict:
    """What a run's meta message records about the testers' strategy (every simulator)."""
    return {
        "name": "mcts",
        "summary": "Monte Carlo search (Algorithm 3.1) over the exact winning set of "
        "lane_change_game, system model random_system, difficulty merge_cell (Def. 3.18)",
        "provenance": "avtest.scenarios.lane_change.lane_change_game + "
        "avtest.synthesis.mcts.MCTSStrategy",
        "game": f"lane_change_game({track})",
        "filter": "exact",
        "rollouts": rollouts,
        "seed": seed,
        "states": int(game.graph().n_states),
        "winning_states": int(game.winning_region().sum()),
    }


def describe_execution(game: TurnGame, execution: list, params: dict) -> dict:
    """An execution of the game as JSON: the merge and every round's cells."""
    return {
        "track": params["track"],
        "objective_met": bool(game.goal(*execution[-1])),
        "merge_cell": merge_cell(execution),
        "execution": [
            {"system": {"x": s[0], "lane": s[1]}, "testers": {"x_t1": t[0], "x_t2": t[1]}}
            for s, t in execution
        ],
    }


def render_execution(d: dict) -> list[str]:
    """The two lanes round by round (S: the system, 1 and 2: the testers)."""
    lines = [f"track {d['track']}; merge at cell {d['merge_cell']}"]
    lo = min([step["system"]["x"] for step in d["execution"]] + [0])
    for k, step in enumerate(d["execution"]):
        top = ["."] * (d["track"] - lo + 1)
        bottom = ["."] * (d["track"] - lo + 1)
        x, lane = step["system"]["x"], step["system"]["lane"]
        (top if lane == 1 else bottom)[x - lo] = "S"
        bottom[step["testers"]["x_t1"] - lo] = "1"
        bottom[step["testers"]["x_t2"] - lo] = "2"
        lines.append(f"  {k:>2}  {''.join(top)}")
        lines.append(f"      {''.join(bottom)}")
    return lines


def plot_execution(ax, d: dict) -> None:
    """As Fig. 3.6: the x-cell of the system and of both testers over the rounds, the merge."""
    from matplotlib.ticker import MaxNLocator

    ex = d["execution"]
    rounds = range(len(ex))
    ax.plot(rounds, [e["testers"]["x_t1"] for e in ex], "s-", color="#0969da", label="tester 1")
    ax.plot(rounds, [e["testers"]["x_t2"] for e in ex], "s-", color="#54aeff", label="tester 2")
    ax.plot(rounds, [e["system"]["x"] for e in ex], "o-", color="#cf222e", label="system")
    merged = [k for k, e in enumerate(ex) if e["system"]["lane"] == 2]
    if merged:
        k = merged[0]
        ax.annotate("merge", (k, ex[k]["system"]["x"]), textcoords="offset points", xytext=(6, -12))
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("round")
    ax.set_ylabel("x cell")
    ax.legend(fontsize=8)
    ax.set_title(f"lane change, track {d['track']}: merge at cell {d['merge_cell']}", fontsize=10)


CASE = register(
    Case(
        name="lane_change",
        title="Example 3.3: merge between two tester cars",
        make_arena=arena,
        make_units=unit_tests,
        strategies={"mcts": tester_strategy},
        parameters={
            "track": Parameter("track", 10, 3, 40, doc="the merge zone's last cell"),
            "rollouts": Parameter("rollouts", 200, 1, 100_000, doc="rollouts per decision"),
            # the scenario (SUMO): each seed draws these (docs/propositions.md)
            "cruise": Parameter(
                "cruise",
                7.0,
                6.0,
                7.5,
                sampled=True,
                doc="m/s: the merge zone's speed, one cell per step (a cell is 2 s of it)",
            ),
            "sut_offset": Parameter(
                "sut_offset",
                3.5,
                2.5,
                5.0,
                sampled=True,
                doc="metres into its cell of the system's front at the start (cell -1)",
            ),
            "t1_lag": Parameter(
                "t1_lag",
                1.0,
                0.5,
                2.0,
                sampled=True,
                doc="metres tester 1's front cruises behind the system's start offset in its cell",
            ),
            "t2_lead": Parameter(
                "t2_lead",
                0.25,
                0.0,
                0.5,
                sampled=True,
                doc="metres tester 2's front cruises ahead of the system's start offset in its cell",
            ),
        },
        simulators=("sumo", "highway-env"),
        search=GameSearch(
            make_game=lambda track: lane_change_game(track),
            system_model=random_system,
            difficulty=merge_cell,
            describe=describe_execution,
            render=render_execution,
            plot=plot_execution,
            parameters=("track",),
        ),
        judging_arena=_judging_arena,
    )
)
