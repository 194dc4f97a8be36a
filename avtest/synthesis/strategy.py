"""Test strategies from optimal cuts: π_test (4.18) and its realizations (Sec. 4.6).

A :class:`Strategy` holds the reactive map C(q) (4.17) and the static obstacles Obs (4.19).
Tester drivers call :meth:`Strategy.start` once per test and then :meth:`TestRun.observe` with
each system state; :meth:`TestRun.active` returns the restrictions in force (transitions the
system may not take now). ``instantaneous``: all of C(q) for the current history q;
``accumulative``: the restrictions of the states visited since q was entered (reset when q
changes). Static obstacles are always active.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from avtest.errors import SynthesisError
from avtest.logic.automata import Automaton

REALIZATIONS = ("instantaneous", "accumulative")


@dataclass
class Strategy:
    """π_test: the reactive map C(q), the static obstacles, and B_π to track the history."""

    b_pi: Automaton
    reactive_map: Mapping[int, frozenset[tuple[str, str]]]
    static_obstacles: frozenset[tuple[str, str]]
    labels: Mapping[str, frozenset[str]]
    realization: str = "instantaneous"

    def __post_init__(self) -> None:
        if self.realization not in REALIZATIONS:
            raise SynthesisError(
                f"unknown realization {self.realization!r}: use instantaneous or accumulative"
            )

    def history(self, run: Sequence[str]) -> int:
        """The history variable q after the run s0 … sk (the B_π state, Def. 4.6)."""
        q = self.b_pi.initial
        for s in run:
            q = self.b_pi.step(q, self.labels.get(s, frozenset()))
        return q

    def restrictions(self, s: str, q: int) -> frozenset[tuple[str, str]]:
        """π_test (4.18): the moves out of s restricted at history q."""
        return frozenset(t for t in self.reactive_map.get(q, ()) if t[0] == s)

    def start(self) -> TestRun:
        """A fresh test execution."""
        return TestRun(self)

    def active(self, run: Sequence[str]) -> frozenset[tuple[str, str]]:
        """Active obstacles Obs(σ_k) after the run so far (Sec. 4.6)."""
        t = self.start()
        for s in run:
            t.observe(s)
        return t.active()

    def to_json(self, names: Sequence[str] | None = None) -> dict:
        """C(q) per history variable and the static obstacles as lists of [s, s']."""

        def key(q: int) -> str:
            return names[q] if names is not None else str(q)

        return {
            "reactive_map": {
                key(q): [list(t) for t in sorted(v)] for q, v in self.reactive_map.items()
            },
            "static_obstacles": [list(t) for t in sorted(self.static_obstacles)],
            "realization": self.realization,
        }


@dataclass
class TestRun:
    """One test execution: feed it the system's states, ask for the active restrictions."""

    strategy: Strategy
    q: int | None = None
    state: str | None = None
    obstacles: set[tuple[str, str]] = field(default_factory=set)

    def observe(self, s: str) -> None:
        """The system is now in state s: advance the history and update the obstacles."""
        st = self.strategy
        prev = self.q
        q0 = st.b_pi.initial if prev is None else prev
        q = st.b_pi.step(q0, st.labels.get(s, frozenset()))
        self.q, self.state = q, s
        if st.realization == "instantaneous":
            self.obstacles = set(st.reactive_map.get(q, ()))
        else:
            if prev is None or q != prev:
                self.obstacles = set()
            self.obstacles |= st.restrictions(s, q)

    def active(self) -> frozenset[tuple[str, str]]:
        """Restricted transitions now: the reactive obstacles and the static ones."""
        return frozenset(self.obstacles) | self.strategy.static_obstacles


def strategy_from_result(pg, result, realization: str = "instantaneous") -> Strategy:
    """π_test from a :class:`~avtest.synthesis.flow.FlowResult` (Algorithm 4.1, line 16).

    Static obstacles (4.19) leave C(q); the rest of C(q) are reactive restrictions.
    """
    static = frozenset(result.static_obstacles)
    rmap = {q: frozenset(t for t in ts if t not in static) for q, ts in result.reactive_map.items()}
    rmap = {q: v for q, v in rmap.items() if v}
    return Strategy(pg.b_pi, rmap, static, dict(pg.ts.labels), realization)
