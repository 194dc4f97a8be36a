"""``[search]``: scenario parameters chosen adaptively from the runs so far, to hunt for failures.

A search campaign has one ``[[run]]`` (the test, its system under test and strategy) and a
``[search]`` table::

    [search]
    method = "cross-entropy"     # random | cross-entropy | bayes (avtest.campaign.samplers)
    budget = 20                  # runs in all
    batch = 4                    # runs chosen together (run in parallel with --workers)
    seed = 1                     # the search's own randomness (--seed overrides it)
    objective = "robustness"     # robustness (minimised) | difficulty (maximised)
    parameters = { cruise = [6.0, 7.5], t1_lag = [0.5, 2.0] }

Each round the sampler proposes ``batch`` points of the parameter box; each becomes a run of
the test with those scenario parameters fixed (the case's other parameters drawn for the run's
seed), executed by the campaign's executor like any run. The objective of a run is its
**robustness** (:meth:`avtest.sim.engine.Grounding.robustness`: how close the system came to
violating a guarantee, in metres from the logged geometry; lower is closer) or its
**difficulty** (Def. 3.18; higher is harder); the sampler learns from it, and every failing
run is kept. Run i of search seed s has SUMO seed 1000·s + i, so a search is repeatable.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from avtest.campaign.execute import CampaignRef
from avtest.campaign.executors import Executor, run_all
from avtest.campaign.files import SEED_STRIDE, CampaignFile
from avtest.campaign.plan import PlannedRun
from avtest.campaign.processes import CampaignInterrupted
from avtest.campaign.report import failures_found
from avtest.campaign.samplers import SAMPLERS
from avtest.errors import CampaignError, SpecError
from avtest.scenarios import case as library_case
from avtest.sim.engine import Grounding
from avtest.sim.groundings import grounding_class

__all__ = ["OBJECTIVES", "SEED_STRIDE", "check_search", "run_search", "search_lines"]

OBJECTIVES = ("robustness", "difficulty")
HARDEST = 5  # runs listed as the hardest


def check_search(cf: CampaignFile, planned: list[PlannedRun]) -> PlannedRun:
    """The run a search varies (the campaign's one ``[[run]]``, first seed), its parameters
    checked against its case: each a parameter the case samples, the range inside the case's,
    the objective one the case's grounding measures. CampaignError (file, line) otherwise."""
    search = cf.settings["search"]
    line = cf.line("search")
    if len(cf.runs) != 1:
        raise CampaignError(
            f"a [search] campaign has exactly one [[run]] (the test it varies), not {len(cf.runs)}",
            cf.path,
            line,
        )
    template = planned[0]
    if template.invalid is not None:
        raise CampaignError(f"the searched test is invalid: {template.invalid}", cf.path, line)
    c = library_case(template.case)
    for name, (low, high) in search["parameters"].items():
        where = cf.line("search", "parameters") or line
        p = c.parameters.get(name)
        if p is None or not p.sampled or p.choices:
            have = ", ".join(n for n, q in c.parameters.items() if q.sampled and not q.choices)
            raise CampaignError(
                f"[search] parameters: {name!r} is no numeric scenario parameter of case "
                f"{c.name} (it samples: {have or 'none'})",
                cf.path,
                where,
            )
        try:
            for end, value in (("low", low), ("high", high)):
                p.check(
                    int(value) if isinstance(p.default, int) else value, f"[search] {name} {end}"
                )
        except SpecError as e:
            raise CampaignError(e.one_line(), cf.path, where) from None
        if name in template.scenario:
            raise CampaignError(
                f"[search] parameters: {name!r} is also fixed by [scenario] or the [[run]]: "
                "search it or fix it",
                cf.path,
                where,
            )
    cls = grounding_class(template.case, template.simulator)
    objective = search["objective"]
    if getattr(cls, objective).__func__ is getattr(Grounding, objective).__func__:
        raise CampaignError(
            f"[search] objective {objective!r}: case {c.name} does not measure it in "
            f"{template.simulator} (cases that do: see avtest.sim.engine.Grounding.{objective})",
            cf.path,
            cf.line("search", "objective") or line,
        )
    return template


def _value(record: dict, objective: str) -> float | None:
    """The run's objective for the sampler (lower: closer to a failure)."""
    if objective == "robustness":
        r = record.get("robustness")
        return None if r is None else float(r["value"])
    d = record.get("difficulty")
    return None if d is None else -float(d)


def run_search(
    cf: CampaignFile,
    template: PlannedRun,
    executor: Executor,
    folder: Path,
    advance: Callable[[], None],
    seed: int | None = None,
) -> tuple[list[dict], dict]:
    """Every run of the search, in order, and the search's summary (``evaluations`` with
    their parameters, values and verdicts, ``failures``, ``hardest``). An interrupt is raised
    again with ``planned`` (every run started), ``results`` (the finished ones, by place) and
    ``search`` (the summary of the rounds finished)."""
    search = cf.settings["search"]
    seed = search["seed"] if seed is None else seed
    names = list(search["parameters"])
    low = np.array([search["parameters"][n][0] for n in names], dtype=float)
    high = np.array([search["parameters"][n][1] for n in names], dtype=float)
    integer = [isinstance(library_case(template.case).parameters[n].default, int) for n in names]
    sampler = SAMPLERS[search["method"]](len(names), seed)
    ref = CampaignRef(cf.name, cf.path)
    planned: list[PlannedRun] = []
    runs: list[dict] = []
    evaluations: list[dict[str, Any]] = []
    budget, batch = search["budget"], search["batch"]
    robust = search["objective"] == "robustness"
    round_no = 0
    while len(planned) < budget:
        round_no += 1
        points = sampler.propose(min(batch, budget - len(planned)))
        params = [_scaled(p, low, high, integer, names) for p in points]
        points = [_unit(q, low, high, names) for q in params]  # as run (rounded)
        this_round = [
            dataclasses.replace(
                template,
                seed=SEED_STRIDE * seed + len(planned) + i + 1,
                scenario={**template.scenario, **q},
                number=len(planned) + i,
            )
            for i, q in enumerate(params)
        ]
        planned += this_round
        try:
            records = run_all(executor, ref, this_round, folder, advance)
        except CampaignInterrupted as e:
            done = dict(enumerate(runs))
            done.update({len(runs) + n: r for n, r in e.results.items()})
            e.results, e.planned = done, planned  # every run started, the finished by place
            e.search = _summary(search, seed, evaluations)
            raise
        runs += records
        values = [_value(r, search["objective"]) for r in records]
        for q, r, v in zip(params, records, values, strict=True):
            evaluations.append(
                {
                    "n": len(evaluations) + 1,
                    "round": round_no,
                    "params": q,
                    "seed": r["seed"],
                    "verdict": r["verdict"],
                    "value": None if v is None else round(v if robust else -v, 6),
                }
            )
        sampler.observe(points, values)
    return runs, _summary(search, seed, evaluations)


def _scaled(u: np.ndarray, low, high, integer: list[bool], names: list[str]) -> dict:
    values = low + np.asarray(u) * (high - low)
    return {
        n: int(round(v)) if is_int else round(float(v), 4)
        for n, v, is_int in zip(names, values, integer, strict=True)
    }


def _unit(params: dict, low, high, names: list[str]) -> np.ndarray:
    return (np.array([params[n] for n in names], dtype=float) - low) / (high - low)


def _summary(search: dict, seed: int, evaluations: list[dict]) -> dict:
    measured = [e for e in evaluations if e["value"] is not None]
    if search["objective"] == "robustness":
        hardest = sorted(measured, key=lambda e: (e["value"], e["n"]))
    else:
        hardest = sorted(measured, key=lambda e: (-e["value"], e["n"]))
    failures = [e["n"] for e in evaluations if e["verdict"] == "fail"]
    return {
        "method": search["method"],
        "budget": search["budget"],
        "batch": search["batch"],
        "seed": seed,
        "objective": search["objective"],
        "parameters": {n: list(r) for n, r in search["parameters"].items()},
        "evaluations": evaluations,
        "failures": failures,
        "first_failure": failures[0] if failures else None,
        "hardest": [e["n"] for e in hardest[:HARDEST]],
    }


def search_lines(search: dict) -> list[str]:
    """What the terminal says of a search: what it found, and its hardest run."""
    ev = {e["n"]: e for e in search["evaluations"]}
    lines = [f"search ({search['method']}, {len(ev)} runs): {failures_found(search)}"]
    if search["hardest"]:
        e = ev[search["hardest"][0]]
        params = ", ".join(f"{k} = {v}" for k, v in e["params"].items())
        lines.append(f"  hardest: {search['objective']} {e['value']} at {params} ({e['verdict']})")
    return lines
