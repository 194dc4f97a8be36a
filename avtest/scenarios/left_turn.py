"""Example 3.4 (unprotected left turn): wait for the oncoming car, wait for the pedestrian.

The system approaches the intersection, waits at the stop line, turns, and is done. The tester
car is far, in the conflict zone, or gone; the tester pedestrian is away, crossing, or gone. The
testers start moving once the system has reached the stop line, and both eventually pass
(A_sys). A correct system yields until both have cleared its path and eventually completes the
turn (G_sys). On every such execution the system waits for the car and waits for the
pedestrian, so the two unit objectives hold on the same executions: composing them triggers the
temporal-constraint refinement of Proposition 3.3, which asks to see each wait on its own.

The game of Section 3.6 (``left_turn_game``) plays this on the auxiliary game graph of Fig. 3.5
with the two progress propositions of the refined objective, wait for the car alone and wait for
the pedestrian alone; its goal is the completed turn in the copy where both have been seen. A
tester stays in the system's path for at most ``conflict_rounds`` rounds, so the testers cannot
block forever. The difficulty (Def. 3.18) is the number of rounds the system waits.
"""

from __future__ import annotations

import random
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

from avtest.contracts.algebra import Contract
from avtest.contracts.arena import Arena, Enum
from avtest.contracts.structure import TestStructure
from avtest.errors import Infeasible, SpecError
from avtest.logic.monitor import evaluate
from avtest.scenarios.case import (
    Case,
    GameSearch,
    Parameter,
    eventual_goals,
    register,
    state_prop,
)
from avtest.synthesis.auxiliary import auxiliary_game, lift_policy, project, seen
from avtest.synthesis.game import TurnGame
from avtest.synthesis.mcts import MCTSStrategy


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


# --- the game of Section 3.6 (Example 3.4, continued) -------------------------------------------

#: The refined objective of Proposition 3.3: each wait seen on its own (Eq. 3.12).
WAIT_CAR_ONLY = "wait_car & !wait_ped"
WAIT_PED_ONLY = "!wait_car & wait_ped"
OBJECTIVE = f"F({WAIT_CAR_ONLY}) & F({WAIT_PED_ONLY}) & F(sys = done)"

SYSTEM_STATES = ("approach", "wait", "turn", "done")


def labels(s: str, t: tuple) -> dict[str, str]:
    """The arena valuation of a game state: sys, car and ped (for the monitors)."""
    return {"sys": s, "car": t[0], "ped": t[2]}


@dataclass(frozen=True)
class Cell:
    """Where a simulator reads a tester's discrete state: the range ``lo <= x < hi`` of its
    coordinate along its path (None: unbounded) and the ``target`` where its speed profile takes
    it and it stands (both groundings of the left turn)."""

    state: str
    k: int
    lo: float | None
    hi: float | None
    target: float

    def holds(self, x: float) -> bool:
        """The coordinate ``x`` is in this cell's range."""
        return (self.lo is None or x >= self.lo) and (self.hi is None or x < self.hi)

    def to_json(self) -> dict:
        return {
            "state": self.state,
            "k": self.k,
            "lo": self.lo,
            "hi": self.hi,
            "target": self.target,
        }


def blocked(t: tuple) -> bool:
    """A tester is in the system's path: the car in the conflict zone or the pedestrian crossing."""
    return t[0] == "conflict" or t[2] == "crossing"


@cache
def _props(objective: str | None = None) -> tuple:
    """The progress propositions of the auxiliary game over game states: the φ of the test
    objective's ``F φ`` conjuncts (default: the refined composition of Prop. 3.3, p_1 = wait for
    the car alone, p_2 = wait for the pedestrian alone)."""
    a = arena()
    texts = (WAIT_CAR_ONLY, WAIT_PED_ONLY) if objective is None else None
    formulas = (
        [a.expand(t) for t in texts]
        if texts is not None
        else eventual_goals(objective, a, "left-turn")
    )
    return tuple(state_prop(formula, labels) for formula in formulas)


def progress_mask(s: str, t: tuple, objective: str | None = None) -> int:
    """The progress propositions (default: p_1 car alone, p_2 pedestrian alone) holding at a
    state of the base game, as the bits the auxiliary game's copy index adds (Fig. 3.5)."""
    return sum(1 << i for i, prop in enumerate(_props(objective)) if prop(s, t))


def _agent_moves(mode: str, k: int, idle: str, busy: str, rounds: int) -> list[tuple[str, int]]:
    if mode == idle:
        return [(idle, 0), (busy, 1)]
    if mode == busy:
        return ([(busy, k + 1)] if k < rounds else []) + [("gone", 0)]
    return [("gone", 0)]


def left_turn_base_game(conflict_rounds: int = 3, reaction_delay: int = 0) -> TurnGame:
    """The left-turn game graph G (Defs. 3.14, 3.15), goal: the system has completed its turn.

    System states approach, wait (at the stop line), turn, done: it approaches, stops at the line
    (or keeps approaching), waits while a tester is in its path and, once clear, waits or turns;
    the turn takes one round. Tester state (car, k_car, ped, k_ped, r): the car is far, in the
    conflict zone (k_car rounds so far, at most ``conflict_rounds``) or gone; the pedestrian away,
    crossing (k_ped rounds) or gone; r counts the rounds the system has waited before the testers
    may move (the testers hold while the system approaches, then for ``reaction_delay`` rounds).
    The testers must never enter the system's path while it turns (``avoid``). The system's
    progress (its justice assumption) is that it completes the turn. "Clear" here means no tester
    in the path, which allows more than the arena's ``yield`` (both gone): a system that turns
    while the car is still far is correct here too, and the testers must cope with it.
    """
    if conflict_rounds < 1 or reaction_delay < 0:
        raise SpecError("conflict_rounds must be at least 1 and reaction_delay at least 0")
    k_max = conflict_rounds
    cars = [("far", 0), ("gone", 0)] + [("conflict", k) for k in range(1, k_max + 1)]
    peds = [("away", 0), ("gone", 0)] + [("crossing", k) for k in range(1, k_max + 1)]
    testers = [
        (c, kc, p, kp, r) for c, kc in cars for p, kp in peds for r in range(reaction_delay + 1)
    ]

    def system_moves(s, t):
        if s == "approach":
            return ["approach", "wait"]
        if s == "wait":
            return ["wait"] if blocked(t) else ["wait", "turn"]
        return ["done"]

    def tester_moves(s, t):
        car, kc, ped, kp, r = t
        if s == "approach":
            return [t]  # hold: car far, pedestrian away
        if r < reaction_delay:
            return [(car, kc, ped, kp, r + 1)]
        return [
            (c, k1, p, k2, r)
            for c, k1 in _agent_moves(car, kc, "far", "conflict", k_max)
            for p, k2 in _agent_moves(ped, kp, "away", "crossing", k_max)
        ]

    return TurnGame(
        list(SYSTEM_STATES),
        testers,
        ("approach", ("far", 0, "away", 0, 0)),
        system_moves,
        tester_moves,
        goal=lambda s, t: s == "done",
        avoid=lambda s, t: s == "turn" and blocked(t),
        progress=lambda s, t: s == "done",
    )


def left_turn_game(
    conflict_rounds: int = 3, reaction_delay: int = 0, objective: str | None = None
) -> TurnGame:
    """The auxiliary game graph G_aux (Sec. 3.6, Fig. 3.5) of the left turn for a test objective
    (its F φ conjuncts are the progress propositions). Default: the temporal constraint of
    Proposition 3.3, goal = the turn is done after the system waited for the car alone and for
    the pedestrian alone (two progress propositions, four copies)."""
    return auxiliary_game(left_turn_base_game(conflict_rounds, reaction_delay), _props(objective))


def random_base_system(s: str, t: tuple, rng: random.Random) -> str:
    """A correct system: stops or keeps approaching at random, waits while blocked, once clear
    waits or turns at random (so it never turns into a tester and eventually turns)."""
    if s == "approach":
        return rng.choice(["approach", "wait"])
    if s == "wait":
        return "wait" if blocked(t) else rng.choice(["wait", "turn"])
    return "done"


def random_system(s: tuple, t: tuple, rng: random.Random, objective: str | None = None) -> tuple:
    """:func:`random_base_system` on the states of the auxiliary game (the copy index follows)."""
    return lift_policy(random_base_system, _props(objective))(s, t, rng)


def waiting_rounds(execution) -> int:
    """Difficulty (Def. 3.18): rounds the system spends at the stop line with a tester in its
    path (at most 2 × conflict_rounds: the car and then the pedestrian, each for the longest)."""
    return sum(1 for s, t in project(execution) if s == "wait" and blocked(t))


def wait_steps(execution) -> dict[str, list[int]]:
    """The rounds at which the system waits for the car alone and for the pedestrian alone."""
    car, ped = _props()
    steps = list(enumerate(project(execution)))
    return {
        "car_only": [k for k, (s, t) in steps if car(s, t)],
        "ped_only": [k for k, (s, t) in steps if ped(s, t)],
    }


def trace(execution) -> list[dict[str, str]]:
    """The arena valuations along an execution (what the monitors judge)."""
    return [labels(s, t) for s, t in project(execution)]


# --- the case ------------------------------------------------------------------------------------

CONFLICT_ROUNDS = 3  # rounds a tester may stay in the system's path (the groundings' default)


def tester_strategy(
    seed: int,
    rollouts: int = 200,
    conflict_rounds: int = CONFLICT_ROUNDS,
    objective: str | None = None,
) -> tuple[TurnGame, MCTSStrategy]:
    """The game and the testers' strategy (Sec. 3.6): Monte Carlo search over the exact winning
    set of :func:`left_turn_game` for the run's test objective (default: the refined
    composition), as ``avtest strategy left_turn`` builds it (every simulator)."""
    game = left_turn_game(conflict_rounds=conflict_rounds, objective=objective)
    game.solve()

    def system(s: tuple, t: tuple, rng: random.Random) -> tuple:
        return random_system(s, t, rng, objective)

    strategy = MCTSStrategy(
        game, system, waiting_rounds, rollouts=rollouts, seed=seed, winning_filter=game
    )
    return game, strategy


def forcing_strategy(
    factory: Callable, seed: int, rollouts: int, rounds: int | None, objective: str | None
) -> tuple[TurnGame, MCTSStrategy]:
    """The game and strategy of ``factory`` for the objective; Infeasible when the game cannot
    play the objective or no tester strategy forces it from the start (Lemma 3.4)."""
    options = {} if rounds is None else {"conflict_rounds": rounds}
    try:
        game, strategy = factory(seed, rollouts, objective=objective, **options)
    except SpecError as e:
        raise Infeasible(e.one_line()) from None
    if not game.winning(game.initial):
        raise Infeasible(
            f"no tester strategy forces {objective} from the start (the system approaching, "
            "the car far, the pedestrian away)"
        )
    return game, strategy


def game_record(
    source: str, system: tuple, testers: tuple, options: list | None, unrealized: list
) -> dict:
    """A step message's ``game`` entry (every simulator): where the testers' decision came
    from, the game state, the options of the winning set (None between rounds), the moves not
    realized."""
    return {
        "decision": source,
        "system": list(system),
        "testers": list(testers),
        "options": options,
        "unrealized": unrealized,
    }


def strategy_summary(
    game: TurnGame, mcts: MCTSStrategy, seed: int, conflict_rounds: int = CONFLICT_ROUNDS
) -> dict:
    """What a run's meta message records about the testers' strategy (every simulator)."""
    return {
        "name": "mcts",
        "summary": "Monte Carlo search (Algorithm 3.1) over the exact winning set of the "
        "auxiliary game graph left_turn_game (Fig. 3.5; Prop. 3.3's two progress propositions), "
        "system model random_system, difficulty waiting_rounds (Def. 3.18)",
        "game": "left_turn_game",
        "filter": "exact",
        "conflict_rounds": conflict_rounds,
        "rollouts": mcts.rollouts,
        "seed": seed,
        "states": int(game.graph().n_states),
        "winning_states": int(game.winning_region().sum()),
        "objective": OBJECTIVE,
    }


def realized_state(commanded: tuple, car: str, ped: str) -> tuple:
    """The game's tester state from the testers' states read back from a simulator
    (``unknown``: between cells, the commanded state is kept): a round counter of 1 for a state
    not yet commanded, the commanded counter where the state is the commanded one."""
    car_c, kc, ped_c, kp, r = commanded

    def counter(state: str, was: str, k: int) -> int:
        if state == was:
            return k
        return 1 if state in ("conflict", "crossing") else 0

    c = car if car != "unknown" else car_c
    p = ped if ped != "unknown" else ped_c
    return (c, counter(c, car_c, kc), p, counter(p, ped_c, kp), r)


def read_back(
    t: tuple, commanded: dict[str, Cell], labels: dict, k: int
) -> tuple[tuple, list[dict], list[str]]:
    """At a round's start: the game's tester state from the states read back (the strategy's
    own where every commanded move was realized), the moves not realized and their run
    events."""
    unrealized = [
        {"tester": name, "commanded": cell.to_json(), "read": labels[name]}
        for name, cell in commanded.items()
        if labels[name] != cell.state
    ]
    events = [
        f"step {k}: the {u['tester']} tester was not yet {u['commanded']['state']} "
        f"(read back {u['read']})"
        for u in unrealized
    ]
    if unrealized:
        t = realized_state(t, labels["car"], labels["ped"])
    return t, unrealized, events


def clear_out(t: tuple, sys: str) -> tuple:
    """The testers' move off the game graph (a system move the game does not have): a tester in
    the path leaves; one not yet in it waits while the system is not done, then passes (so both
    are eventually gone, as A_sys assumes)."""
    car, kc, ped, kp, r = t
    if car == "conflict":
        car, kc = "gone", 0
    elif car == "far" and sys == "done" and ped != "crossing":
        car, kc = "conflict", 1
    if ped == "crossing":
        ped, kp = "gone", 0
    elif ped == "away" and sys == "done" and car != "conflict":
        ped, kp = "crossing", 1
    return (car, kc, ped, kp, r)


def describe_execution(game: TurnGame, execution: list, params: dict) -> dict:
    """An execution of the auxiliary game as JSON: the waits and every round's states."""
    labels = trace(execution)
    names = ("wait_car_only", "wait_ped_only")
    return {
        "conflict_rounds": params["conflict_rounds"],
        "objective": OBJECTIVE,
        "objective_met": evaluate(arena().expand(OBJECTIVE), labels),
        "waits": wait_steps(execution),
        "execution": [
            {
                "system": v["sys"],
                "car": v["car"],
                "ped": v["ped"],
                "seen": [n for k, n in enumerate(names) if mask >> k & 1],
            }
            for v, mask in zip(labels, seen(execution))
        ],
    }


def render_execution(d: dict) -> list[str]:
    """The states round by round, the waits for the car alone and the pedestrian alone marked."""
    car, ped = set(d["waits"]["car_only"]), set(d["waits"]["ped_only"])
    lines = [
        f"waits for the car alone at rounds {sorted(car)}, for the pedestrian alone at "
        f"{sorted(ped)}"
    ]
    for k, step in enumerate(d["execution"]):
        note = " <- waits for the car alone" if k in car else ""
        note = " <- waits for the pedestrian alone" if k in ped else note
        lines.append(
            f"  {k:>2}  system {step['system']:<8}  car {step['car']:<8}  ped {step['ped']:<8}"
            f"{note}".rstrip()
        )
    return lines


def plot_execution(ax, d: dict) -> None:
    """As Fig. 3.4: the three actors' states over the rounds, the waits shaded."""
    ex = d["execution"]
    rows = [
        ("system", ["approach", "wait", "turn", "done"], "#cf222e"),
        ("car", ["far", "conflict", "gone"], "#0969da"),
        ("ped", ["away", "crossing", "gone"], "#1a7f37"),
    ]
    rounds = range(len(ex))
    base = 0
    ticks, names = [], []
    for key, values, color in rows:
        ys = [base + values.index(e[key]) for e in ex]
        ax.step(rounds, ys, where="post", color=color, label=key)
        ticks += [base + i for i in range(len(values))]
        names += [f"{key}: {v}" for v in values]
        base += len(values) + 1
    for k in d["waits"]["car_only"]:
        ax.axvspan(k - 0.4, k + 0.4, color="#0969da", alpha=0.15)
    for k in d["waits"]["ped_only"]:
        ax.axvspan(k - 0.4, k + 0.4, color="#1a7f37", alpha=0.15)
    ax.set_yticks(ticks, names, fontsize=7)
    ax.set_xlabel("round (shaded: waits for the car alone / the pedestrian alone)")
    ax.set_title(f"left turn: {d['difficulty']} rounds waiting", fontsize=10)


CASE = register(
    Case(
        name="left_turn",
        title="Example 3.4: unprotected left turn, the oncoming car and the pedestrian",
        make_arena=arena,
        make_units=unit_tests,
        strategies={"mcts": tester_strategy},
        parameters={
            "conflict_rounds": Parameter(
                "conflict_rounds", CONFLICT_ROUNDS, 1, 8, doc="rounds a tester may block"
            ),
            "rollouts": Parameter("rollouts", 200, 1, 100_000, doc="rollouts per decision"),
            "sut_start": Parameter(
                "sut_start",
                30.0,
                20.0,
                45.0,
                sampled=True,
                doc="metres before the stop line where the system's front starts",
            ),
        },
        simulators=("sumo", "highway-env"),
        search=GameSearch(
            make_game=lambda conflict_rounds: left_turn_game(conflict_rounds=conflict_rounds),
            system_model=random_system,
            difficulty=waiting_rounds,
            describe=describe_execution,
            render=render_execution,
            plot=plot_execution,
            parameters=("conflict_rounds",),
        ),
    )
)
