"""The auxiliary game graph G_aux of Section 3.6 (Fig. 3.5), for n progress propositions.

A combined objective ◇p_1 ∧ … ∧ ◇p_n ∧ ◇g needs memory of which p_k have been seen. G_aux holds
2^n copies of the game graph, one per subset S ⊆ {1, …, n} of propositions seen so far (a bit
mask here): an edge (v, u) of G from copy S goes to copy S ∪ {k : v ⊨ p_k}, so a copy changes
when a state satisfying p_k is left (for two propositions these are the edges E_connect of the
thesis). The goal states are I_g = {(v, full copy) : v ⊨ g}: the paths of G_aux into I_g are the
paths of G that visit every p_k (in any order, each strictly before the goal state) and then g.
For each goal i the partial order P^i layers the states by their distance to i; the initial state
(v_0, ∅) outside every P^i means no order of visits reaches the goal, and the test is rejected
(Lemma 3.4).

:class:`AuxiliaryGraph` is the construction on an explicit graph; :func:`auxiliary_game` lifts a
:class:`~avtest.synthesis.game.TurnGame` (the copy index rides with the system state and is
updated by the system's move from the round's state), whose winning set is then the filter W.
"""

from __future__ import annotations

import random
from collections import deque
from collections.abc import Callable, Hashable, Iterable, Sequence
from dataclasses import dataclass, field

from avtest.errors import Infeasible, SpecError
from avtest.synthesis.game import Execution, TurnGame

__all__ = ["AuxiliaryGraph", "advance", "auxiliary_game", "lift_policy", "project", "seen"]

Vertex = tuple[Hashable, int]  # (vertex of G, bit mask of the propositions seen)


def _mask(props: Sequence[Callable[..., bool]], *args) -> int:
    return sum(1 << k for k, p in enumerate(props) if p(*args))


def _advance(
    props: Sequence[Callable[..., bool]], after: Sequence[int | None] | None, seen_: int, *args
) -> int:
    """The propositions seen once this state is left: those seen before and those holding here;
    with ``after``, p_k counts only once p_after[k] is seen (before, or here: F(p & F q) lets q
    hold where p does), so a chain F(p_1 & F(p_2 & …)) is visited in its order."""
    if after is None:
        return seen_ | _mask(props, *args)
    for k, p in enumerate(props):
        before = after[k]
        if (before is None or seen_ >> before & 1) and p(*args):
            seen_ |= 1 << k
    return seen_


@dataclass
class AuxiliaryGraph:
    """G_aux = (V_aux, E_aux) over a graph given by its vertices and successor function."""

    vertices: Sequence[Hashable]
    successors: Callable[[Hashable], Iterable[Hashable]]
    props: Sequence[Callable[[Hashable], bool]]
    goal: Callable[[Hashable], bool]
    _edges: dict[Vertex, list[Vertex]] = field(default=None, init=False, repr=False)
    _preds: dict[Vertex, list[Vertex]] = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if not self.props:
            raise SpecError("the auxiliary game graph needs at least one progress proposition")
        self.full = (1 << len(self.props)) - 1
        self._edges, self._preds = {}, {v: [] for v in self.aux_vertices()}
        for v in self.vertices:
            seen_here = _mask(self.props, v)
            succ = list(dict.fromkeys(self.successors(v)))
            for copy in self.copies():
                out = [(u, copy | seen_here) for u in succ]
                self._edges[(v, copy)] = out
                for w in out:
                    self._preds[w].append((v, copy))

    def copies(self) -> range:
        """The copy indices: bit masks of the propositions seen so far (2^n copies)."""
        return range(self.full + 1)

    def aux_vertices(self) -> list[Vertex]:
        """V_aux: every vertex of G in every copy."""
        return [(v, c) for c in self.copies() for v in self.vertices]

    def edges(self, vertex: Vertex) -> list[Vertex]:
        """The successors of an auxiliary vertex (E_aux)."""
        return self._edges[vertex]

    def goals(self) -> list[Vertex]:
        """I_g: the vertices of the full copy that satisfy g."""
        return [(v, self.full) for v in self.vertices if self.goal(v)]

    def partial_order(self, goals: Iterable[Vertex]) -> list[set[Vertex]]:
        """The layers V_0, V_1, … of the backward reachable set of the given goal vertices (the
        partial order P^i for one goal, the union of them for several)."""
        layers = [set(goals)]
        seen_all = set(layers[0])
        while True:
            nxt = {u for w in layers[-1] for u in self._preds[w] if u not in seen_all}
            if not nxt:
                return layers
            seen_all |= nxt
            layers.append(nxt)

    def in_some_partial_order(self, vertex: Vertex) -> bool:
        """Whether the vertex is in ⋃_i P^i (a path of G_aux leads from it to I_g)."""
        goals = set(self.goals())
        todo, seen_v = deque([vertex]), {vertex}
        while todo:
            w = todo.popleft()
            if w in goals:
                return True
            for u in self._edges[w]:
                if u not in seen_v:
                    seen_v.add(u)
                    todo.append(u)
        return False

    def check_feasible(self, initial: Hashable) -> None:
        """Lemma 3.4: Infeasible when (v_0, ∅) is in no partial order P^i."""
        if not self.in_some_partial_order((initial, 0)):
            raise Infeasible(
                "no order of visits to the progress propositions reaches the goal from the "
                "initial state (Lemma 3.4: it is in no partial order of the auxiliary game graph)"
            )


def auxiliary_game(
    game: TurnGame,
    props: Sequence[Callable[[Hashable, Hashable], bool]],
    goal: Callable[[Hashable, Hashable], bool] | None = None,
    after: Sequence[int | None] | None = None,
) -> TurnGame:
    """G_aux as a turn game (Fig. 3.5): system states (s, S), S the propositions seen at the
    rounds before; the system's move from round state (s, t) adds those holding there. The goal:
    S is every proposition and ``goal`` holds (default: the game's goal). ``after[k]``: p_k
    counts only once that proposition is seen (ordered visits, an objective's F(p & F q); None:
    any order, as Sec. 3.6)."""
    if not props:
        raise SpecError("the auxiliary game graph needs at least one progress proposition")
    if after is not None and (
        len(after) != len(props)
        or any(a is not None and not 0 <= a < k for k, a in enumerate(after))
    ):
        raise SpecError("after[k] must name an earlier progress proposition (or None)")
    full = (1 << len(props)) - 1
    g = goal or game.goal
    systems = [(s, c) for c in range(full + 1) for s in game.system_states]

    def system_moves(s, t):
        copy = _advance(props, after, s[1], s[0], t)
        return [(s2, copy) for s2 in game.system_moves(s[0], t)]

    def tester_moves(s, t):
        return game.tester_moves(s[0], t)

    def aux_goal(s, t):
        return s[1] == full and bool(g(s[0], t))

    progress = game.progress
    return TurnGame(
        systems,
        game.tester_states,
        ((game.initial[0], 0), game.initial[1]),
        system_moves,
        tester_moves,
        aux_goal,
        lambda s, t: game.avoid(s[0], t),
        progress=None if progress is None else (lambda s, t: progress(s[0], t)),
    )


def lift_policy(
    policy: Callable[[Hashable, Hashable, random.Random], Hashable],
    props: Sequence[Callable[[Hashable, Hashable], bool]],
    after: Sequence[int | None] | None = None,
) -> Callable[[Hashable, Hashable, random.Random], Hashable]:
    """A system policy of the game as one of its auxiliary game (the copy index follows)."""

    def lifted(s, t, rng):
        return (policy(s[0], t, rng), _advance(props, after, s[1], s[0], t))

    return lifted


def advance(
    props: Sequence[Callable[[Hashable, Hashable], bool]],
    seen_: int,
    state: tuple[Hashable, Hashable],
    after: Sequence[int | None] | None = None,
) -> int:
    """The copy index after the round state ``state`` (s, t) of the game: what a strategy that
    plays G_aux from observed states of G carries from round to round."""
    return _advance(props, after, seen_, *state)


def project(execution: Execution) -> Execution:
    """An execution of the auxiliary game as one of the game (the copy index dropped)."""
    return [(s[0], t) for s, t in execution]


def seen(execution: Execution) -> list[int]:
    """The copy index (propositions seen before each round's state) along an aux execution."""
    return [s[1] for s, _ in execution]
