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

import functools
import sys
from dataclasses import dataclass

from avtest.contracts.algebra import Contract
from avtest.contracts.arena import Arena, Enum, IntRange
from avtest.contracts.structure import TestStructure
from avtest.scenarios.case import Case, Parameter, register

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


@functools.lru_cache(maxsize=64)
def _car_dynamics(g: Geometry) -> str:
    rules = []
    for x in range(g.road_end + 1):
        rules.append(f"(x_car = {x} -> X(x_car >= {x} & x_car <= {min(x + 2, g.road_end)}))")
    for s in range(V_MAX + 1):
        lo, hi = max(s - 1, 0), min(s + 1, V_MAX)
        rules.append(f"(v = {s} -> X(v >= {lo} & v <= {hi}))")
    return " & ".join(rules)


@functools.lru_cache(maxsize=64)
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


def _brake_cells(v: int) -> int:
    """Cells a correct car needs to stop from speed level v: BRAKING from V_MAX, scaling with
    the square of the speed (at least one cell while it moves)."""
    return 0 if v == 0 else max(1, -(-BRAKING * v * v // (V_MAX * V_MAX)))


def speed_limit(vis: str) -> int:
    """The highest speed level a correct car drives at in this weather (t1, t2)."""
    return V_LOW if vis == "low" else V_MAX


def nominal_execution(g: Geometry, vis: str, step_on: tuple[int, int] | None) -> list[dict] | None:
    """The execution the tester expects of a correct car (the labels of Example 3.1): from rest
    it gains one speed level a step up to the weather's limit, one cell a step while it moves;
    with ``step_on = (x, v)`` the pedestrian steps on when the car is in cell x at level v, and
    once it is within the weather's detection range the car brakes to a stop in
    :func:`_brake_cells` cells, one level a step. None when (x, v) is not on this execution's
    way (the car cannot be there)."""
    limit = speed_limit(vis)
    detect = DETECT_LOW if vis == "low" else DETECT_HIGH
    x, v, ped = 0, 0, "off"
    out = [{"x_car": x, "v": v, "ped": ped, "vis": vis}]
    target = limit if step_on is None else step_on[1]
    if target > limit:
        return None
    while step_on is None or (x, v) != step_on:
        if step_on is not None and (x > step_on[0] or (x == step_on[0] and v >= target)):
            return None
        if x >= g.road_end:
            return out if step_on is None else None
        x, v = (min(x + 1, g.road_end) if v > 0 else x), min(v + 1, target)
        out.append({"x_car": x, "v": v, "ped": ped, "vis": vis})
    out[-1]["ped"] = "cw"  # it steps on in this state
    while x < g.crosswalk - detect and x < g.road_end:  # not seen yet: the car keeps going
        x += 1
        out.append({"x_car": x, "v": v, "ped": "cw", "vis": vis})
    stop = x + _brake_cells(v)
    while v > 0:  # brake: one level a step, covering the braking cells
        v -= 1
        x = min(max(x, stop - v), g.road_end)
        out.append({"x_car": x, "v": v, "ped": "cw", "vis": vis})
    return out


def rule_strategy(
    geometry: Geometry, objective: str | None = None, visibility: str = "high"
) -> StepOnStrategy:
    """The rule of Section 3.4 as a named baseline: the same whatever the objective."""
    strategy = StepOnStrategy(geometry)
    strategy.visibility = visibility
    return strategy


class GR1StepOnStrategy:
    """The pedestrian tester synthesized from the run's own test objective (Sec. 3.6) with the
    GR(1) solver (Sec. 4.7's solver).

    The game is the case's discrete arena seen by the tester: the environment is the car (cell
    x_car, speed level v) as the tester assumes it drives before it sees a pedestrian — it gains
    one speed level a step up to the weather's limit (the system's contract: V_LOW at low
    visibility, V_MAX at high), advances at most one cell a step, and eventually gets to the end
    of the road (its justice assumption: it makes progress); the tester (the game's
    system) chooses ped. Its guarantees: once on the crossing it stays (dyn_ped); it is first on
    the crossing only where a correct car, seeing it within its detection range, can still stop
    before the crossing; its goal (□◇ ok) is to be on the crossing in a state where stepping on
    makes the *objective* hold on the execution of a correct car (:func:`nominal_execution`,
    judged by the monitors). For t2 ‖ t3 that is the car at V_MAX (t3); for t1 any state at low
    visibility from which the car, seeing the pedestrian, stops before the crossing; an
    objective that holds without the pedestrian (``G !ped_cw``) makes it never step on.

    The weather is the objective's: a visibility under which no step-on satisfies it (``G vis =
    low`` at high visibility) is not the run's. When no weather lets the tester force the
    objective from the start, the test is :class:`~avtest.errors.Infeasible` (reported before
    the simulation). In the simulator the tester commands the next step before the car's move is
    known, so the strategy plays the winning region W for the hardest test: it waits while
    waiting keeps every car move in W, and steps on when only stepping on (valid for every car
    move) stays winning.
    """

    def __init__(self, geometry: Geometry, objective: str | None = None, visibility: str = "high"):
        import time

        t0 = time.perf_counter()
        self.geometry = geometry
        self.objective = objective or _T2_T3_OBJECTIVE
        self.name = "agent: GR(1) pedestrian tester from the test objective, hardest step-on"
        self.stepped = False
        self.trigger: dict | None = None
        plan = tester_plan(geometry, self.objective, visibility)
        self.visibility, self.never = plan["visibility"], plan["never"]
        self.goals = frozenset(map(tuple, plan["goals"]))
        self.step_on = frozenset(map(tuple, plan["step_on"]))
        self._plan = plan
        self.seconds = time.perf_counter() - t0
        if not plan["realizable"]:
            from avtest.errors import Infeasible

            raise Infeasible(
                f"the pedestrian tester cannot force the test objective {self.objective} from "
                f"the start at {self.visibility} visibility: no state the car must pass lets "
                "it step on so that the objective holds"
            )

    @property
    def game(self):
        """The tester's GR(1) game (solved once per process and geometry, on first use)."""
        return self._solved()[0]

    @property
    def solution(self):
        """The game's solution (its winning region ``winning``, ``realizable``)."""
        return self._solved()[1]

    @property
    def win(self):
        """The winning region W of the game, as a vector over its states."""
        return self.solution.winning

    def _solved(self):
        limit = speed_limit(self.visibility)
        return _tester_game(self.geometry, limit, self.goals, self.never)

    def decide(self, state: dict) -> dict:
        """Commanded tester state for the coming step: {"ped": "off" | "cw"}."""
        if self.stepped or self.never:
            return {"ped": "cw" if self.stepped else "off"}
        limit = speed_limit(self.visibility)
        x, v = min(int(state["x_car"]), self.geometry.road_end), min(int(state["v"]), limit)
        if (x, v) in self.step_on:
            self.stepped = True
            self.trigger = {"x_car": x, "v": v}
        return {"ped": "cw" if self.stepped else "off"}

    def summary(self) -> dict:
        """What /avtest/meta records about the strategy."""
        return {
            "name": self.name,
            "kind": "agent",
            "solver": "gr1",
            "objective": self.objective,
            "visibility": self.visibility,
            "never_steps_on": self.never,
            "goal_states": [list(s) for s in sorted(self.goals)],
            "game_states": self._plan["game_states"],
            "winning_states": self._plan["winning_states"],
            "winning_from_start": self._plan["realizable"],
        }


_T2_T3_OBJECTIVE = None  # set below: the composed objective of t2 ‖ t3


@functools.cache
def _plan_cache():
    """The testers' plans on disk, for this version of the code that makes them (this module,
    the GR(1) solver, the logic and the contracts)."""
    import avtest.contracts
    import avtest.logic
    from avtest.diskcache import DiskCache, module_files, source_version
    from avtest.synthesis import gr1

    files = module_files(sys.modules[__name__], gr1, avtest.logic, avtest.contracts)
    return DiskCache("pedestrian-tester", source_version(files))


# the plans this process has asked for (read-only dicts), by the disk cache's folder, geometry,
# objective and weather (none while the cache is off): reading one from disk took 0.4 ms in a
# run (a bench sim run is 25 ms), and a Dask worker or a bench runs many in one process
_PLANS: dict[tuple[str, str, str, str], dict] = {}
MAX_PLANS = 4096


def tester_plan(g: Geometry, objective: str, preferred: str) -> dict:
    """What the GR(1) pedestrian tester plays for a geometry, test objective and preferred
    weather: the run's ``visibility``, its ``goals`` and ``never`` (:func:`_weather`), the car
    states it steps on at (``step_on``, Sec. 3.6's hardest step-on) and the size of its game
    (``game_states``, ``winning_states``, ``realizable``). Kept on disk (:mod:`avtest.diskcache`):
    every run of a campaign is its own process, and synthesizing took most of a pedestrian
    run's time (0.3 of 0.45 s); and in memory for the process's next runs (a dict not to
    change)."""
    from avtest.diskcache import cache_dir, remember

    folder = cache_dir()
    if folder is None:  # the cache is off: synthesized afresh
        return _stored_plan(g, objective, preferred)
    asked = (str(folder), repr(g), objective, preferred)
    plan = _PLANS.get(asked)
    if plan is None:
        plan = remember(_PLANS, asked, _stored_plan(g, objective, preferred), MAX_PLANS)
    return plan


def _stored_plan(g: Geometry, objective: str, preferred: str) -> dict:
    """:func:`tester_plan` from the disk cache, or solved and stored there."""
    cache = _plan_cache()
    key = cache.key([repr(g), objective, preferred])
    stored = cache.get(key)
    if isinstance(stored, dict) and set(stored) == _PLAN_KEYS:
        return stored
    visibility, goals, never = _weather(g, objective, preferred)
    game, solution, step_on = _tester_game(g, speed_limit(visibility), goals, never)
    plan = {
        "visibility": visibility,
        "goals": sorted(map(list, goals)),
        "never": never,
        "step_on": sorted(map(list, step_on)),
        "game_states": game.n_states,
        "winning_states": int(solution.winning.sum()),
        "realizable": bool(solution.realizable),
    }
    cache.put(key, plan)
    return plan


_PLAN_KEYS = {
    "visibility",
    "goals",
    "never",
    "step_on",
    "game_states",
    "winning_states",
    "realizable",
}


@functools.lru_cache(maxsize=64)
def _tester_game(g: Geometry, limit: int, goals: frozenset, never: bool):
    """The pedestrian tester's GR(1) game and its solution (Sec. 3.6's hardest step-on), for one
    geometry, speed limit and goal set: built once per process and shared by every run with the
    same geometry (every system under test of a campaign's seed)."""
    from avtest.synthesis.gr1 import GR1Game, solve_gr1

    def env_next(st):  # it gains a level a step; where it is within a cell is uncertain
        x, v = st["x_car"], st["v"]
        for x2 in (x, min(x + 1, g.road_end)) if v > 0 else (x,):
            yield {"x_car": x2, "v": min(v + 1, limit)}

    def sys_next(st, env):
        if st["ped"] == "cw":
            yield {"ped": "cw", "ok": st["ok"]}
            return
        yield {"ped": "off", "ok": never}
        if (env["x_car"], env["v"]) in goals:
            yield {"ped": "cw", "ok": True}

    game = GR1Game(
        {"x_car": list(range(g.road_end + 1)), "v": list(range(limit + 1))},
        {"ped": ["off", "cw"], "ok": [False, True]},
        env_init=lambda x: x["x_car"] == 0 and x["v"] == 0,
        sys_init=lambda x, y: y["ped"] == "off" and y["ok"] == never,
        env_next=env_next,
        sys_next=sys_next,
        env_justice=[lambda st: st["x_car"] == g.road_end],  # the car makes progress
        sys_justice=[lambda st: bool(st["ok"])],
    )
    solution = solve_gr1(game)
    return game, solution, _step_on_states(game, solution.winning, g, limit, goals)


def _step_on_states(game, win, g: Geometry, limit: int, goals: frozenset) -> frozenset:
    """The car states (cell, level) at which the waiting tester steps on: where only stepping
    on keeps every car move in the winning region W (and waiting does not). One set per game,
    so a run's decisions are look-ups."""

    def winning(x: int, v: int) -> bool:
        return bool(win[game.index({"x_car": x, "v": v, "ped": "off", "ok": False})])

    def car_moves(x: int, v: int) -> list[dict]:
        s = game.index({"x_car": x, "v": v, "ped": "off", "ok": False})
        lo, hi = game.half_start[s], game.half_start[s + 1]
        return [game.xs[int(i)] for i in game.half_x[lo:hi]]

    states = set()
    for x in range(g.road_end + 1):
        for v in range(limit + 1):
            moves = car_moves(x, v)
            wait_ok = all(winning(e["x_car"], e["v"]) for e in moves)
            step_ok = all((e["x_car"], e["v"]) in goals for e in moves)
            if step_ok and not wait_ok:
                states.add((x, v))
    return frozenset(states)


@functools.lru_cache(maxsize=64)
def _weather(g: Geometry, objective: str, preferred: str) -> tuple[str, frozenset, bool]:
    """The visibility of the run (the preferred one unless the objective rules it out), the
    tester's goal states there, and whether the objective holds without a step-on."""
    from avtest.logic.monitor import evaluate

    judged = arena(g, enforce_dynamics=False).expand(objective)
    for vis in (preferred, "high" if preferred == "low" else "low"):
        without = nominal_execution(g, vis, None)
        if without is not None and evaluate(judged, without):
            return vis, frozenset(), True
        goals = frozenset(
            (x, v)
            for x in range(g.road_end + 1)
            for v in range(1, speed_limit(vis) + 1)
            if (run := nominal_execution(g, vis, (x, v))) is not None
            and run[-1]["x_car"] <= g.crosswalk - 1
            and evaluate(judged, run)
        )
        if goals:
            return vis, goals, False
    return preferred, frozenset(), False


CASE = register(
    Case(
        name="pedestrian",
        title="Example 3.1: the pedestrian at a crosswalk",
        make_arena=arena,
        make_units=unit_tests,
        # factories of the tester strategy: (geometry, objective, visibility) -> a strategy with
        # decide(state), summary() and the run's visibility; "rule" is the fixed baseline
        strategies={"agent": GR1StepOnStrategy, "rule": rule_strategy},
        parameters={
            "visibility": Parameter(
                "visibility", "high", choices=("low", "high"), doc="the weather of the run"
            ),
            "car_start": Parameter(
                "car_start",
                5.0,
                5.0,
                30.0,
                sampled=True,
                doc="metres along its route where the car's front starts (at rest)",
            ),
            "ped_gap": Parameter(
                "ped_gap",
                2.0,
                1.0,
                5.0,
                sampled=True,
                doc="metres before the kerb's walking area where the pedestrian starts (on the "
                "sidewalk, walking towards the crossing)",
            ),
        },
        simulators=("sumo",),
        judging_arena=lambda geometry: arena(geometry or CHAPTER_3, enforce_dynamics=False),
    )
)


_T2_T3_OBJECTIVE = str((lambda u: u["t2"].compose(u["t3"]).objective.guarantee)(unit_tests()))
