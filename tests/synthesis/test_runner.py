"""Theorem 4.9 end to end: correct systems against π_test on the thesis's examples."""

from __future__ import annotations

import pytest

from avtest.errors import SynthesisError
from avtest.synthesis.flow import solve_flow
from avtest.synthesis.product import build_product_graphs
from avtest.synthesis.runner import run_test
from avtest.synthesis.strategy import Strategy, strategy_from_result
from avtest.synthesis.transition_system import from_grid

EXAMPLES = {
    "example-4.2": (
        "..T\nS..",
        {},
        {"0,0": ["I1"], "1,2": ["I2"]},
        "F goal",
        "F I1 & F I2",
        "reactive",
    ),
    "example-4.1": ("T.a.T\n.....\na.S.a", {"a": ["I"]}, {}, "F goal", "F I", "static"),
    "exp-4.3": (
        ".p..\nS..T\n.q..",
        {"p": ["p"], "q": ["q"]},
        {},
        "F goal & G(p -> F q)",
        "F p",
        "reactive",
    ),
    "exp-4.4": (
        "a...b\n.#.#.\nT.S.c",
        {"a": ["I1"], "b": ["I2"], "c": ["I3"]},
        {},
        "F goal",
        "F I1 & F I2 & F I3",
        "static",
    ),
}


def _solve(name):
    grid, letters, cells, phi_sys, phi_test, mode = EXAMPLES[name]
    pg = build_product_graphs(from_grid(grid, letters, cells), phi_sys, phi_test)
    return pg, solve_flow(pg, mode)


@pytest.mark.parametrize("name", sorted(EXAMPLES))
@pytest.mark.parametrize("realization", ["instantaneous", "accumulative"])
def test_correct_systems_always_observe_the_test_and_reach_the_goal(name, realization):
    pg, res = _solve(name)
    strategy = strategy_from_result(pg, res, realization)
    for system in ("random", "shortest", "adversarial"):
        for seed in range(8):
            run = run_test(pg, strategy, system, seed=seed)
            assert not run.stuck, (system, run.trace)
            assert run.goal_reached and run.system_objective_met, (system, run.trace)
            assert run.test_objective_observed, (system, run.trace)
            # the system never took a restricted move
            for a, b, obs in zip(run.trace, run.trace[1:], run.obstacles):
                assert (a, b) not in obs


def test_without_the_test_the_adversary_skips_the_objective():
    pg, res = _solve("example-4.2")
    free = Strategy(pg.b_pi, {}, frozenset(), dict(pg.ts.labels))
    run = run_test(pg, free, "adversarial", seed=0)
    assert run.goal_reached and not run.test_objective_observed


def test_reactive_obstacles_change_with_the_history():
    pg, res = _solve("example-4.2")
    strategy = strategy_from_result(pg, res)
    seen = set()
    for seed in range(10):
        run = run_test(pg, strategy, "random", seed=seed)
        seen |= {tuple(o) for o in run.obstacles}
    assert len(seen) >= 2  # the restrictions differ between history variables


def test_accumulative_restrictions_only_at_visited_states():
    pg, res = _solve("example-4.2")
    strategy = strategy_from_result(pg, res, "accumulative")
    run = run_test(pg, strategy, "shortest", seed=0)
    for k, obs in enumerate(run.obstacles):
        q = run.histories[k]
        since = [s for s, h in zip(run.trace[: k + 1], run.histories[: k + 1]) if h == q]
        assert all(a in since for a, _ in obs)
        assert set(obs) <= set(res.reactive_map.get(q, ()))


def test_unknown_system_strategy_is_an_error():
    pg, res = _solve("example-4.2")
    with pytest.raises(SynthesisError, match="unknown system strategy"):
        run_test(pg, strategy_from_result(pg, res), "reckless")
