"""Finite transition systems of the system under test and the test harness (Defs. 2.3, 4.1, 4.2).

A :class:`TransitionSystem` has named states, transitions (pairs of states; the action of Def. 2.3
is identified with the transition it takes), labels, one initial state and a test harness H: the
transitions a test environment may restrict. Every state has a stay move (s, s); goal states are
sinks (their only transition is the stay move); stay moves are never in the harness.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace

from avtest.errors import SpecError

Transition = tuple[str, str]

GOAL = "goal"


@dataclass(frozen=True)
class TransitionSystem:
    """A finite transition system T with a single initial state and a test harness (Defs. 4.1, 4.2).

    ``transitions`` always contains the stay move (s, s) of every state. ``harness`` is the set of
    transitions the test may restrict (never a stay move). ``grid`` keeps the cell layout of
    grid-built systems (rows of text) for plotting; states of a grid are named ``"r,c"``.
    ``positions`` maps a state to the place it occupies (a grid cell; default: the state itself),
    which is what a test agent blocks (Sec. 4.7). ``values`` gives states integer variables (row,
    column, fuel, distance …) that objectives may compare (``f = 0``, ``d < f``).
    ``goal_states``: the goals, when not every sink is one (a state out of fuel is a sink too).
    """

    states: tuple[str, ...]
    transitions: frozenset[Transition]
    labels: Mapping[str, frozenset[str]]
    initial: str
    harness: frozenset[Transition]
    grid: tuple[str, ...] | None = None
    positions: Mapping[str, str] | None = None
    values: Mapping[str, Mapping[str, int]] | None = None
    goal_states: frozenset[str] | None = None
    _succ: dict[str, tuple[str, ...]] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        index = set(self.states)
        if len(index) != len(self.states):
            raise SpecError("transition system: state names must be unique")
        if self.initial not in index:
            raise SpecError(f"transition system: initial state {self.initial!r} is not a state")
        for s, t in self.transitions:
            if s not in index or t not in index:
                raise SpecError(
                    f"transition system: transition ({s!r}, {t!r}) uses an unknown state"
                )
        for s in self.states:
            if (s, s) not in self.transitions:
                raise SpecError(f"transition system: state {s!r} has no stay move (Def. 4.1)")
        bad = [tr for tr in self.harness if tr not in self.transitions or tr[0] == tr[1]]
        if bad:
            s, t = sorted(bad)[0]
            raise SpecError(
                f"test harness: ({s!r}, {t!r}) is not a move of the system or is a stay move "
                "(Def. 4.2: stay moves cannot be restricted)"
            )
        succ: dict[str, list[str]] = {s: [] for s in self.states}
        for s, t in sorted(self.transitions):
            succ[s].append(t)
        self._succ.update({s: tuple(v) for s, v in succ.items()})

    # --- queries ------------------------------------------------------------------------------

    def successors(self, s: str) -> tuple[str, ...]:
        """States reachable from s in one move (the stay move included), sorted."""
        return self._succ[s]

    def label(self, s: str) -> frozenset[str]:
        """Propositions true in state s (L(s), Def. 2.3)."""
        return self.labels.get(s, frozenset())

    def letter(self, s: str) -> frozenset[str] | dict[str, int | bool]:
        """What automata and monitors read in state s: its label, with its integer variables."""
        if not self.values:
            return self.label(s)
        return {**{p: True for p in self.label(s)}, **self.values[s]}

    def position(self, s: str) -> str:
        """The place state s occupies (what a test agent standing there blocks)."""
        return self.positions[s] if self.positions else s

    @property
    def variables(self) -> frozenset[str]:
        """Names of the integer state variables objectives may compare."""
        if not self.values:
            return frozenset()
        return frozenset(k for v in self.values.values() for k in v)

    @property
    def goals(self) -> tuple[str, ...]:
        """Goal states: terminal (the stay move is their only transition, Def. 4.1)."""
        if self.goal_states is not None:
            return tuple(s for s in self.states if s in self.goal_states)
        return tuple(s for s in self.states if self._succ[s] == (s,))

    @property
    def propositions(self) -> frozenset[str]:
        """All propositions that label some state."""
        out: set[str] = set()
        for v in self.labels.values():
            out |= v
        return frozenset(out)

    def letters(self) -> list:
        """The distinct letters that occur (the alphabet the automata are built over)."""
        seen: dict = {}
        for s in self.states:
            letter = self.letter(s)
            key = letter if isinstance(letter, frozenset) else tuple(sorted(letter.items()))
            seen.setdefault(key, letter)
        return list(seen.values())

    @property
    def size(self) -> tuple[int, int]:
        """[states, transitions] with the stay moves counted."""
        return len(self.states), len(self.transitions)

    def is_bidirectional(self) -> bool:
        """Every move into a non-terminal state can be undone (assumption of Sec. 4.2)."""
        goals = set(self.goals)
        return all(t in goals or (t, s) in self.transitions for s, t in self.transitions)

    def with_harness(self, harness: Iterable[Transition]) -> TransitionSystem:
        """The same system with another test harness."""
        return replace(self, harness=frozenset(harness), _succ={})


def _finish(
    states: list[str],
    moves: Iterable[Transition],
    labels: Mapping[str, Iterable[str]],
    initial: str,
    goals: Iterable[str],
    harness: Iterable[Transition] | None,
    grid: tuple[str, ...] | None = None,
) -> TransitionSystem:
    goals = set(goals)
    unknown = goals - set(states)
    if unknown:
        raise SpecError(f"transition system: goal state {sorted(unknown)[0]!r} is not a state")
    trans = {(s, t) for s, t in moves if s not in goals}
    trans |= {(s, s) for s in states}
    lab = {s: frozenset(labels.get(s, ())) for s in states}
    for g in goals:
        lab[g] = lab[g] | {GOAL}
    if harness is None:
        harness = {(s, t) for s, t in trans if s != t}
    else:
        harness = {tuple(h) for h in harness}
    return TransitionSystem(tuple(states), frozenset(trans), lab, initial, frozenset(harness), grid)


def from_transitions(
    states: Iterable[str],
    transitions: Iterable[Transition],
    initial: str,
    labels: Mapping[str, Iterable[str]] | None = None,
    goals: Iterable[str] = (),
    harness: Iterable[Transition] | None = None,
) -> TransitionSystem:
    """T from explicit states and transitions (Def. 2.3).

    Stay moves are added; the outgoing moves of ``goals`` are removed (they become sinks and carry
    the proposition ``goal``); ``harness`` defaults to every move that is not a stay move.
    """
    states = [str(s) for s in states]
    trans = [(str(s), str(t)) for s, t in transitions]
    return _finish(states, trans, labels or {}, str(initial), [str(g) for g in goals], harness)


def from_networkx(
    graph,
    initial,
    labels: str | Mapping = "labels",
    goals: Iterable = (),
    harness: Iterable[Transition] | None = None,
) -> TransitionSystem:
    """T from a networkx (Di)Graph: nodes are states (named by ``str``), edges are moves.

    An undirected graph gives moves in both directions. ``labels`` is a node-attribute name
    holding an iterable of propositions, or a mapping node → propositions.
    """
    directed = graph.is_directed()
    states = [str(n) for n in graph.nodes]
    moves = []
    for u, v in graph.edges():
        moves.append((str(u), str(v)))
        if not directed:
            moves.append((str(v), str(u)))
    if isinstance(labels, str):
        lab = {str(n): tuple(d.get(labels, ())) for n, d in graph.nodes(data=True)}
    else:
        lab = {str(n): tuple(v) for n, v in labels.items()}
    return _finish(states, moves, lab, str(initial), [str(g) for g in goals], harness)


GRID_FREE = ".STabcdefghijklmnopqrstuvwxyz"


def cell(r: int, c: int) -> str:
    """The state name of grid cell (r, c)."""
    return f"{r},{c}"


def parse_cell(name: str) -> tuple[int, int]:
    """(row, column) of a grid state name ``"r,c"``; SpecError otherwise."""
    try:
        r, c = name.split(",")
        return int(r), int(c)
    except ValueError:
        raise SpecError(f'{name!r} is not a grid cell (write "row,column", e.g. "0,2")') from None


def from_grid(
    text: str,
    letter_labels: Mapping[str, Iterable[str]] | None = None,
    cell_labels: Mapping[str, Iterable[str]] | None = None,
    moves: str = "4",
    harness: Iterable[Transition] | None = None,
) -> TransitionSystem:
    """T from grid text (DESIGN.md problem file): ``.`` free, ``#`` wall, ``S`` start, ``T`` goal.

    Letters a-z are free cells labelled by ``letter_labels``; ``cell_labels`` maps ``"r,c"`` to
    propositions. ``T`` cells are sinks carrying ``goal``. ``moves``: ``"4"`` (N-E-S-W) or ``"8"``.
    Raises SpecError (with the row and column) for anything else.
    """
    rows = [line.strip() for line in text.strip("\n").splitlines()]
    rows = [r for r in rows if r]
    if not rows:
        raise SpecError("grid: empty")
    if moves not in ("4", "8"):
        raise SpecError(f'grid: moves must be "4" or "8", not {moves!r}')
    letter_labels = {k: tuple(v) for k, v in (letter_labels or {}).items()}
    for k in letter_labels:
        if len(k) != 1 or not ("a" <= k <= "z"):
            raise SpecError(f"grid labels: {k!r} is not a letter a-z")
    free: dict[tuple[int, int], str] = {}
    starts, goals = [], []
    labels: dict[str, set[str]] = {}
    for r, row in enumerate(rows):
        for c, ch in enumerate(row):
            if ch == "#":
                continue
            if ch not in GRID_FREE:
                raise SpecError(
                    f"grid: row {r}, column {c}: {ch!r} is not one of . # S T or a letter a-z"
                )
            name = cell(r, c)
            free[(r, c)] = name
            if ch == "S":
                starts.append(name)
            elif ch == "T":
                goals.append(name)
            elif ch.islower():
                if ch not in letter_labels:
                    raise SpecError(f"grid: row {r}, column {c}: letter {ch!r} has no labels entry")
                labels.setdefault(name, set()).update(letter_labels[ch])
    if len(starts) != 1:
        raise SpecError(f"grid: needs exactly one start cell 'S', found {len(starts)}")
    if not goals:
        raise SpecError("grid: needs at least one goal cell 'T'")
    for name, props in (cell_labels or {}).items():
        rc = parse_cell(name)
        if rc not in free:
            raise SpecError(f"grid labels: cell {name!r} is a wall or outside the grid")
        labels.setdefault(name, set()).update(props)
    steps = [(-1, 0), (0, 1), (1, 0), (0, -1)]
    if moves == "8":
        steps += [(-1, -1), (-1, 1), (1, -1), (1, 1)]
    trans = []
    for (r, c), name in free.items():
        for dr, dc in steps:
            other = free.get((r + dr, c + dc))
            if other is not None:
                trans.append((name, other))
    states = [free[k] for k in sorted(free)]
    return _finish(states, trans, labels, starts[0], goals, harness, tuple(rows))


def grid_values(ts: TransitionSystem) -> dict[str, dict[str, int]]:
    """Integer variables of grid states: row ``r``/``y``, column ``c``/``x``, and ``d``, the
    Manhattan distance |(x, y) − x_goal| to the nearest goal cell (Exp. 4.10)."""
    goals = [parse_cell(ts.position(g)) for g in ts.goals]
    out: dict[str, dict[str, int]] = {}
    for s in ts.states:
        r, c = parse_cell(ts.position(s))
        d = min((abs(r - gr) + abs(c - gc) for gr, gc in goals), default=0)
        out[s] = {"r": r, "c": c, "x": c, "y": r, "d": d}
        if ts.values and s in ts.values:
            out[s] = {**out[s], **ts.values[s]}
    return out


def with_values(ts: TransitionSystem, values: Mapping[str, Mapping[str, int]]) -> TransitionSystem:
    """The same system with integer state variables that objectives may compare."""
    return replace(ts, values={s: dict(v) for s, v in values.items()}, _succ={})


def fuel_state(name: str, fuel: int) -> str:
    """The state name of grid cell ``name`` with ``fuel`` units left: ``"r,c,f"``."""
    return f"{name},{fuel}"


def with_fuel(
    grid_ts: TransitionSystem,
    capacity: int,
    refuel: Iterable[str],
    start_fuel: int | None = None,
    harness: Iterable[Transition] | None = None,
) -> TransitionSystem:
    """A grid system with a fuel level (Exp. 4.10): states ``"r,c,f"``, f = 0 … capacity.

    Every move to another cell uses one unit; entering a refuel cell fills the tank; staying uses
    nothing; with f = 0 only the stay move is left (a sink that is not a goal). Goal cells stay
    goals at every fuel level. ``harness`` (moves between cells) defaults to all of them; a cell
    move is restricted at every fuel level at once. The variable ``f`` is the fuel level.
    """
    if capacity < 1:
        raise SpecError(f"fuel: capacity must be at least 1, not {capacity}")
    start_fuel = capacity if start_fuel is None else start_fuel
    if not 0 <= start_fuel <= capacity:
        raise SpecError(f"fuel: start level {start_fuel} is outside 0 … {capacity}")
    refuel = set(refuel)
    unknown = refuel - set(grid_ts.states)
    if unknown:
        raise SpecError(f"fuel: refuel cell {sorted(unknown)[0]!r} is a wall or outside the grid")
    cell_goals = set(grid_ts.goals)
    cell_harness = set(grid_ts.harness if harness is None else harness)
    states, trans, labels, values, positions = [], [], {}, {}, {}
    goals, h = set(), set()
    for s in grid_ts.states:
        for f in range(capacity + 1):
            name = fuel_state(s, f)
            states.append(name)
            labels[name] = grid_ts.label(s)
            values[name] = {"f": f}
            positions[name] = s
            if s in cell_goals:
                goals.add(name)
                continue
            if f == 0:
                continue
            for t in grid_ts.successors(s):
                if t == s:
                    continue
                nxt = fuel_state(t, capacity if t in refuel else f - 1)
                trans.append((name, nxt))
                if (s, t) in cell_harness:
                    h.add((name, nxt))
    trans += [(x, x) for x in states]
    ts = TransitionSystem(
        tuple(states),
        frozenset(trans),
        {k: frozenset(v) for k, v in labels.items()},
        fuel_state(grid_ts.initial, start_fuel),
        frozenset(h),
        grid_ts.grid,
        positions=positions,
        values=values,
        goal_states=frozenset(goals),
    )
    return with_values(ts, grid_values(ts))
