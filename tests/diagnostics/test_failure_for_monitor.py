"""Which instant the diagnosis examines for a monitor's failing step
(:func:`avtest.diagnostics.diagnose.failure_for_monitor`), on Alice's four-way system file with
hand-made step values: the monitor's step, the onset of an unbroken violation through it, the
cause before a state formula's failure, the first violation after an obligation's."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pytest

from avtest.diagnostics.diagnose import Assignment, diagnose, failure_for_monitor
from avtest.diagnostics.graph import build_graph
from avtest.diagnostics.system_file import load_system

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def graph():
    return build_graph(load_system(REPO / "campaigns" / "systems" / "alice_four_way.toml"))


def _step(k: int, n_t: int, n_p: int, turn: int) -> Assignment:
    """Alice's four-way stop at one step: the tracker drives (v) exactly when the planner
    lets it (turn); safe = 1 - n_T - v."""
    v = turn
    values = {
        "perception": {"n_T": n_t, "n_P": n_p},
        "planner": {"n_P": n_p, "turn": turn},
        "tracker": {"turn": turn, "v": v},
        "safety": {"n_T": n_t, "v": v, "safe": 1 - n_t - v},
    }
    components = {c: {x: Fraction(y) for x, y in vs.items()} for c, vs in values.items()}
    system = {x: y for vs in components.values() for x, y in vs.items()}
    return Assignment(components, system, step=k)


# perception misses the car with priority at step 3, the planner commits there and keeps
# going while perception sees it again from step 4 on (step 6: the monitor's failure)
STEPS = [_step(0, 1, 1, 0), _step(1, 1, 1, 0), _step(2, 1, 1, 0)]
STEPS += [_step(3, 1, 0, 1)] + [_step(k, 1, 1, 1) for k in (4, 5, 6, 7)]


def test_an_unbroken_violation_is_diagnosed_at_its_onset(graph):
    a, why = failure_for_monitor(graph, STEPS, 6, "step")
    assert a.step == 3 and why.startswith("3 steps before the monitor's") and "onset" in why
    assert diagnose(graph, a).blamed == ["perception"]
    # at the monitor's step itself the instantaneous contracts blame the planner, which
    # follows from the onset (it keeps going)
    assert diagnose(graph, STEPS[6]).blamed == ["planner"]


def test_a_violation_that_starts_at_the_monitors_step_is_diagnosed_there(graph):
    a, why = failure_for_monitor(graph, STEPS, 3, "step")
    assert (a.step, why) == (3, "the monitor's step")


def test_a_state_formula_looks_before_an_obligation_after(graph):
    clean = [_step(k, 0, 0, 0) for k in range(8)]
    steps = [*clean[:2], _step(2, 1, 0, 1), *clean[3:5], _step(5, 1, 0, 1), *clean[6:]]
    a, why = failure_for_monitor(graph, steps, 4, "step")
    assert a.step == 2 and why.startswith("2 steps before the monitor's")
    a, why = failure_for_monitor(graph, steps, 4, "suffix")
    assert a.step == 5 and why.startswith("1 step after the monitor's")
    # nothing on the side the formula rests on: the nearest on the other
    a, why = failure_for_monitor(graph, steps, 6, "suffix")
    assert a.step == 5 and "nearest" in why
    a, why = failure_for_monitor(graph, clean, 4, "step")
    assert a.step == 4 and "no step violates" in why
