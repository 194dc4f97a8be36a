"""The MILP seam: a solve's time limit counts from where its caller says (building the model
and handing it to the solver included), and a starting solution reaches HiGHS."""

from __future__ import annotations

import time

import pulp
import pytest

from avtest.synthesis.milp import new_var, resolve_solver, run_solver


def _knapsack() -> tuple[pulp.LpProblem, list]:
    prob = pulp.LpProblem("knapsack", pulp.LpMaximize)
    xs = [new_var(prob, f"x{i}", 0, 1, "Binary") for i in range(8)]
    weights = [3, 4, 5, 6, 7, 8, 9, 10]
    prob += pulp.lpSum((w + 1) * x for w, x in zip(weights, xs))
    prob += pulp.lpSum(w * x for w, x in zip(weights, xs)) <= 20
    return prob, xs


needs_highs = pytest.mark.skipif(resolve_solver("auto") != "highs", reason="HiGHS not installed")


@needs_highs
def test_the_time_limit_counts_from_since_and_the_hand_off(monkeypatch):
    """9 of the 10 s went into building the model and PuLP takes 0.3 s handing it to HiGHS:
    HiGHS gets what is left when it starts, not 10 s, nor the 1 s left before the hand-off."""
    build = pulp.HiGHS.buildSolverModel

    def slow_hand_off(self, lp):
        build(self, lp)
        time.sleep(0.3)

    monkeypatch.setattr(pulp.HiGHS, "buildSolverModel", slow_hand_off)
    prob, _ = _knapsack()
    since = time.perf_counter() - 9.0
    name, (status, *_) = run_solver(prob, "highs", 10.0, 0.0, None, since=since)
    assert name == "highs" and status == "optimal"
    given = prob.solverModel.getOptionValue("time_limit")[1]
    assert 0.5 <= given <= 0.75


@needs_highs
def test_a_spent_limit_still_gives_the_solver_half_a_second():
    prob, _ = _knapsack()
    run_solver(prob, "highs", 1.0, 0.0, None, since=time.perf_counter() - 5.0)
    assert prob.solverModel.getOptionValue("time_limit")[1] == pytest.approx(0.5)


@needs_highs
def test_without_a_limit_highs_runs_unlimited_and_optimal():
    prob, xs = _knapsack()
    name, (status, bound, gap, _) = run_solver(prob, "highs", None, 0.0, None, start={"x0": 1})
    assert status == "optimal"
    chosen = [i for i, x in enumerate(xs) if x.value() > 0.5]
    # brute force over the 256 subsets: the best value within weight 20
    weights = [3, 4, 5, 6, 7, 8, 9, 10]
    best = max(
        sum(weights[i] + 1 for i in range(8) if m >> i & 1)
        for m in range(256)
        if sum(weights[i] for i in range(8) if m >> i & 1) <= 20
    )
    assert sum(weights[i] + 1 for i in chosen) == best
