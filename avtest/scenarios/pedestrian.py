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


class GR1StepOnStrategy:
    """The pedestrian tester of t2 ‖ t3 synthesized with the GR(1) solver (Sec. 4.7's solver).

    The game is the case's discrete arena seen by the tester: the environment is the car (cell
    x_car, speed level v) as the tester assumes it drives before it sees a pedestrian — it keeps
    or raises its speed level and advances at most one cell a step (one cell per step is full
    speed on the grounding's cells); the tester (the game's system) chooses ped. Its guarantees:
    once on the crossing it stays (dyn_ped); it is first on the crossing only in a state where a
    correct car, seeing it then, can still stop before the crossing within BRAKING cells (t2, t3):
    x_car ≤ crosswalk − 1 − BRAKING; its goal (□◇ ok) is to be on the crossing with the car at
    V_MAX (t3's objective). In the simulator the tester commands the next step before the car's
    move is known, so the strategy plays the winning region W for the hardest test: it waits while
    waiting keeps every car move in W, and steps on when only stepping on (valid for every car
    move) stays winning.
    """

    def __init__(self, geometry: Geometry):
        import time

        from avtest.synthesis.gr1 import GR1Game, solve_gr1

        t0 = time.perf_counter()
        g = geometry
        self.geometry = g
        self.last_safe_cell = g.crosswalk - 1 - BRAKING  # the car's cell when it first sees it
        self.name = "agent: GR(1) pedestrian tester, hardest winning step-on"

        def env_next(st):
            x, v = st["x_car"], st["v"]
            for v2 in range(v, min(v + 1, V_MAX) + 1):
                for x2 in (x, min(x + 1, g.road_end)) if v > 0 else (x,):
                    yield {"x_car": x2, "v": v2}

        def sys_next(st, env):
            if st["ped"] == "cw":
                yield {"ped": "cw", "ok": st["ok"]}
                return
            yield {"ped": "off", "ok": False}
            if env["x_car"] <= self.last_safe_cell:
                yield {"ped": "cw", "ok": env["v"] == V_MAX}

        self.game = GR1Game(
            {"x_car": list(range(g.road_end + 1)), "v": list(range(V_MAX + 1))},
            {"ped": ["off", "cw"], "ok": [False, True]},
            env_init=lambda x: x["x_car"] == 0 and x["v"] == 0,
            sys_init=lambda x, y: y["ped"] == "off" and not y["ok"],
            env_next=env_next,
            sys_next=sys_next,
            sys_justice=[lambda st: bool(st["ok"])],
        )
        self.solution = solve_gr1(self.game)
        self.win = self.solution.winning
        self.seconds = time.perf_counter() - t0
        self.stepped = False
        self.trigger: dict | None = None

    def _winning(self, x: int, v: int, ped: str, ok: bool) -> bool:
        return bool(self.win[self.game.index({"x_car": x, "v": v, "ped": ped, "ok": ok})])

    def decide(self, state: dict) -> dict:
        """Commanded tester state for the coming step: {"ped": "off" | "cw"}."""
        if self.stepped:
            return {"ped": "cw"}
        x, v = min(int(state["x_car"]), self.geometry.road_end), min(int(state["v"]), V_MAX)
        waiting = {"x_car": x, "v": v, "ped": "off", "ok": False}
        wait_ok = all(
            self._winning(e["x_car"], e["v"], "off", False) for e in self._env_moves(waiting)
        )
        moves = self._env_moves(waiting)
        step_ok = all(e["x_car"] <= self.last_safe_cell and e["v"] == V_MAX for e in moves)
        if step_ok and not wait_ok:
            self.stepped = True
            self.trigger = {"x_car": x, "v": v}
        return {"ped": "cw" if self.stepped else "off"}

    def _env_moves(self, st: dict) -> list[dict]:
        s = self.game.index(st)
        lo, hi = self.game.half_start[s], self.game.half_start[s + 1]
        return [self.game.xs[int(i)] for i in self.game.half_x[lo:hi]]

    def summary(self) -> dict:
        """What /avtest/meta records about the strategy."""
        return {
            "name": self.name,
            "kind": "agent",
            "solver": "gr1",
            "game_states": self.game.n_states,
            "winning_states": int(self.win.sum()),
            "winning_from_start": bool(self.solution.realizable),
            "last_safe_cell": self.last_safe_cell,
            "speed_level": V_MAX,
        }


CASE = register(
    Case(
        name="pedestrian",
        title="Example 3.1: the pedestrian at a crosswalk",
        make_arena=arena,
        make_units=unit_tests,
        # factories of the tester strategy: (geometry: Geometry) -> strategy with decide(state)
        strategies={"agent": GR1StepOnStrategy, "rule": StepOnStrategy},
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
            "ped_start": Parameter(
                "ped_start",
                76.0,
                73.0,
                77.0,
                sampled=True,
                doc="metres along the sidewalk where the pedestrian starts towards the kerb",
            ),
        },
        simulators=("sumo",),
        judging_arena=lambda geometry: arena(geometry or CHAPTER_3, enforce_dynamics=False),
    )
)
