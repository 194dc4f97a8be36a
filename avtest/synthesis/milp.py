"""The MILP solver seam of test synthesis: PuLP solver objects (HiGHS with a starting solution,
CBC, Gurobi), one solve with its status and dual bound, and variables attached to a problem.
Shared by the flow MILPs (:mod:`avtest.synthesis.flow`), the visit-label MILP
(:mod:`avtest.synthesis.visit_labels`) and the campaign cover (:mod:`avtest.campaign.cover`)."""

from __future__ import annotations

import contextlib
import functools
import math
import os
import sys
from collections.abc import Mapping

from avtest.errors import SynthesisError

SOLVERS = ("auto", "highs", "cbc", "gurobi")


@contextlib.contextmanager
def quiet_stdout():
    """Silence the solver's native banner on file descriptor 1 (it would corrupt --json output)."""
    sys.stdout.flush()
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        yield
        return
    saved = os.dup(fd)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


def make_solver(
    name: str,
    time_limit: float | None,
    gap_abs: float,
    threads: int | None,
    start: Mapping[str, float] | None = None,
    deadline: float | None = None,
):
    """The PuLP solver object; ``start``: values of variables by name, handed to HiGHS as a
    (partial) starting solution it completes or drops; ``deadline``: the
    ``time.perf_counter()`` HiGHS stops at, its time limit set when it starts (after PuLP has
    handed it the model, which takes seconds on large models)."""
    import pulp

    name = resolve_solver(name)
    available = _available()
    if name == "highs":
        if "HiGHS" not in available:
            raise SynthesisError("solver highs is not available (pip install highspy)")
        kw = {"threads": threads} if threads else {}
        cls = _highs_with_start() if start or deadline is not None else pulp.HiGHS
        solver_obj = cls(
            msg=False, timeLimit=time_limit, gapRel=0.0, gapAbs=gap_abs, random_seed=0, **kw
        )
        solver_obj.start = dict(start or {})
        solver_obj.deadline = deadline
        return "highs", solver_obj
    if name == "cbc":
        if "PULP_CBC_CMD" not in available:
            raise SynthesisError("solver cbc is not available (PuLP's bundled CBC is missing)")
        return "cbc", pulp.PULP_CBC_CMD(
            msg=False, timeLimit=time_limit, gapRel=0.0, gapAbs=gap_abs, threads=threads
        )
    for cls in ("GUROBI", "GUROBI_CMD"):
        if cls in available:
            solver_cls = getattr(pulp, cls)
            return "gurobi", solver_cls(msg=False, timeLimit=time_limit, gapRel=0.0, gapAbs=gap_abs)
    raise SynthesisError("solver gurobi is not installed (gurobipy or gurobi_cl not found)")


@functools.cache
def _available() -> frozenset[str]:
    import pulp

    return frozenset(pulp.listSolvers(onlyAvailable=True))


def resolve_solver(name: str) -> str:
    """The solver a name stands for: ``auto`` is HiGHS where it is installed, else CBC."""
    if name not in SOLVERS:
        raise SynthesisError(f"unknown solver {name!r}: use {', '.join(SOLVERS)}")
    if name == "auto":
        return "highs" if "HiGHS" in _available() else "cbc"
    return name


@functools.cache
def _highs_with_start():
    """PuLP's HiGHS interface, handing HiGHS a starting solution (``start``, by variable name)
    before it runs: PuLP's own ``warmStart`` is for the command-line HiGHS only; and its time
    limit from ``deadline`` (a ``time.perf_counter()``) as it starts."""
    import time

    import numpy as np
    import pulp

    class HiGHSWithStart(pulp.HiGHS):
        start: dict[str, float] = {}
        deadline: float | None = None

        def callSolver(self, lp):
            if self.deadline is not None:
                left = max(self.deadline - time.perf_counter(), 0.5)
                lp.solverModel.setOptionValue("time_limit", float(left))
            index = {v.name: v.index for v in lp.variables()}
            named = sorted((index[n], x) for n, x in self.start.items() if n in index)
            if named:
                cols = np.array([i for i, _ in named], dtype=np.int32)
                vals = np.array([x for _, x in named], dtype=np.float64)
                # a start HiGHS cannot complete to a feasible solution it ignores
                lp.solverModel.setSolution(len(named), cols, vals)
            lp.solverModel.run()

    return HiGHSWithStart


def run_solver(prob, solver: str, time_limit, gap_abs: float, threads, start=None, since=None):
    """Solve prob once: (the solver's name, :func:`solver_status`). ``since``: the
    ``time.perf_counter()`` the time limit counts from (building the model included; without
    it, from now); handing the model to HiGHS counts too."""
    import time

    import pulp

    deadline = None
    if time_limit is not None:
        now = time.perf_counter()
        deadline = (now if since is None else since) + time_limit
        time_limit = max(deadline - now, 0.5)
    name, solver_obj = make_solver(solver, time_limit, gap_abs, threads, start, deadline)
    try:
        with quiet_stdout():
            prob.solve(solver_obj)
    except pulp.PulpSolverError as e:
        raise SynthesisError(f"solver {name} failed: {e}") from None
    return name, solver_status(prob, name)


def new_var(prob, name: str, low: float, up: float, cat: str = "Continuous"):
    """A PuLP variable attached to prob (PuLP ≥ 3.3 API, older constructor otherwise)."""
    import pulp

    if hasattr(prob, "add_variable"):
        return prob.add_variable(name, lowBound=low, upBound=up, cat=cat)
    return pulp.LpVariable(name, lowBound=low, upBound=up, cat=cat)


def solver_status(prob, solver_name: str) -> tuple[str, float | None, float | None, str]:
    """(status, dual bound, relative gap, raw solver status)."""
    import pulp

    if solver_name == "highs" and getattr(prob, "solverModel", None) is not None:
        import highspy

        h = prob.solverModel
        ms = h.getModelStatus()
        raw = h.modelStatusToString(ms)
        info = h.getInfo()
        # PuLP hands HiGHS the minimization of −objective: flip the dual bound back
        bound = -info.mip_dual_bound if math.isfinite(info.mip_dual_bound) else None
        gap = info.mip_gap if math.isfinite(info.mip_gap) else None
        if ms == highspy.HighsModelStatus.kOptimal:
            return "optimal", bound, gap, raw
        if ms in (highspy.HighsModelStatus.kInfeasible,):
            return "infeasible", None, None, raw
        if info.primal_solution_status == 2:  # kSolutionStatusFeasible
            return "feasible", bound, gap, raw
        return "none", bound, None, raw  # no answer yet, but the bound holds
    raw = pulp.LpStatus[prob.status]
    sol = getattr(prob, "sol_status", None)
    if prob.status == pulp.LpStatusInfeasible:
        return "infeasible", None, None, raw
    if sol == pulp.LpSolutionOptimal or (prob.status == pulp.LpStatusOptimal and sol is None):
        return "optimal", None, 0.0, raw
    if sol == pulp.LpSolutionIntegerFeasible:
        return "feasible", None, None, raw
    if prob.status == pulp.LpStatusOptimal:
        return "optimal", None, 0.0, raw
    return "none", None, None, raw


def add_unit_flow(prob, name: str, edges, ks, sources, sinks, value, bounds) -> dict:
    """A flow of ``value`` on unit-capacity edges ``ks`` (ids into ``edges``) out of the
    ``sources`` together into the ``sinks`` (no flow into a source or out of a sink, (2.4)),
    each edge's flow at most every term of ``bounds(k)`` (a number or a variable expression);
    the flow variables into each sink."""
    import pulp

    sources, sinks = set(sources), set(sinks)
    net: dict[int, list] = {}
    into: dict[int, list] = {}
    for k in ks:
        u, v = edges[k]
        if v in sources or u in sinks or u == v:
            continue
        y = new_var(prob, f"{name}{k}", 0, 1)
        for term in bounds(k):
            if isinstance(term, (int, float)):
                if term <= 0:
                    y.upBound = 0
                continue
            prob += y <= term
        net.setdefault(u, []).append(y)
        net.setdefault(v, []).append(-y)
        if v in sinks:
            into.setdefault(v, []).append(y)
    prob += pulp.lpSum(y for s in sources for y in net.get(s, ())) == value
    for node, terms in net.items():
        if node not in sources and node not in sinks:
            prob += pulp.lpSum(terms) == 0
    prob += pulp.lpSum(y for ys in into.values() for y in ys) == value
    return into
