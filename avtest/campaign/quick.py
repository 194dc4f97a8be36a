"""``avtest quick``: a campaign's tests in highway-env, seconds per check.

The same test structures ([tests], [[run]] compositions and splits through the contract algebra),
the same tester strategies (Monte Carlo search over the exact winning set, Section 3.6), the same
verdicts (:func:`avtest.campaign.verdict.judge`), MCAP logs and report as ``avtest run`` — but
simulated in highway-env (:mod:`avtest.sim.highway`) with a policy ``obs -> action`` as the system
under test: the built-in rule-based one, or ``--policy package.module:callable``.

What a SUMO campaign says that quick mode cannot honour is noted, not an error: the ``[sut]`` and
``[[run]]`` system keys (``kind``, ``sut``, ``faults``, ``params``, ``system``: SUMO systems under
test and their faults) are ignored, since the policy is the system; runs that differ only in
them are run once; a strategy other than ``mcts`` runs as ``mcts`` (the only strategy of the
highway-env cases). The notes are printed, kept in ``summary.json`` (``notes``) and shown in the
report. A case without a highway-env grounding is an error naming the file and line.
"""

from __future__ import annotations

import re
import shutil
import sys
from pathlib import Path

from avtest.campaign.files import CampaignFile, load_campaign
from avtest.campaign.runner import (
    PlannedRun,
    _base,
    _structure,
    _Tagged,
    finish_results,
    results_folder,
    run_record,
)
from avtest.campaign.verdict import judge
from avtest.errors import AvtestError, CampaignError
from avtest.logs.mcap_log import RunLogWriter
from avtest.progress import progress_bar
from avtest.sim.highway import HIGHWAY_CASES, PolicyError, load_policy, run_highway, write_gif

__all__ = ["plan_quick", "run_quick"]

_SUT_KEYS = ("sut", "faults")


def plan_quick(
    cf: CampaignFile, policy: str, seed: int | None = None
) -> tuple[list[PlannedRun], list[str]]:
    """Every highway-env run the campaign asks for, and the notes on what quick mode ignored."""
    if not cf.runs:
        raise CampaignError("the campaign has no [[run]] entries: nothing to run", cf.path)
    seeds = [seed] if seed is not None else list(cf.settings.get("seeds", [1]))
    notes: list[str] = []
    ignored = sorted(k for k in ("kind", "faults", "params", "system") if k in cf.sut)
    if ignored:
        notes.append(
            f"[sut] {', '.join(ignored)} ignored: in highway-env the system under test is the "
            f"policy {policy!r}"
        )
    if "network" in cf.settings:
        notes.append(
            f"[campaign] network {cf.settings['network']!r} ignored: highway-env builds each "
            "case's own road"
        )
    planned: list[PlannedRun] = []
    seen: set[tuple] = set()
    for spec in cf.runs:
        s = spec.spec
        where = f"[[run]] {spec.index + 1}" + (f" (line {spec.line})" if spec.line else "")
        structure, name, case, invalid = _structure(cf, s)
        hw = HIGHWAY_CASES.get(case)
        if hw is None:
            raise CampaignError(
                f"case {case} cannot run in highway-env (available: {', '.join(HIGHWAY_CASES)})",
                cf.path,
                spec.line,
            )
        keys = [k for k in _SUT_KEYS if k in s]
        if keys:
            notes.append(f"{where}: {', '.join(keys)} ignored (the policy is the system)")
        strategy = s.get("strategy", hw.strategies[0])
        if strategy not in hw.strategies:
            notes.append(
                f"{where}: strategy {strategy!r} has no highway-env grounding for {case}; "
                f"runs with {hw.strategies[0]!r}"
            )
            strategy = hw.strategies[0]
        run_seeds = s.get("seeds", seeds) if seed is None else seeds
        if invalid is not None:
            run_seeds = run_seeds[:1]
        dropped: list[int] = []
        for sd in run_seeds:
            key = (name, case, strategy, sd)
            if key in seen:
                dropped.append(sd)
                continue
            seen.add(key)
            planned.append(
                PlannedRun(spec.index, name, structure, case, sd, policy, [], {}, strategy, invalid)
            )
        if dropped:
            notes.append(
                f"{where}: not run again, the same test and strategy already run with seeds "
                f"{', '.join(map(str, dropped))}"
            )
    return planned, notes


def run_quick(
    path: str | Path,
    out: str | Path | None = None,
    seed: int | None = None,
    policy: str | None = None,
    render: str | Path | None = None,
) -> dict:
    """Run a campaign's tests in highway-env; returns the summary (also in the results folder).

    ``render``: write an animated GIF of the first run there. A policy that does not import or
    returns an action outside the action space is a PolicyError (one line, exit 2)."""
    name, _ = load_policy(policy)  # fails before anything runs
    cf = load_campaign(path)
    planned, notes = plan_quick(cf, name, seed)
    final, partial = results_folder(cf, out)
    runs: list[dict] = []
    try:
        with progress_bar("running", len(planned)) as advance:
            for n, pr in enumerate(planned):
                want = render is not None and not any(r.get("log") for r in runs)
                runs.append(_execute_quick(cf, pr, n, partial, policy, render if want else None))
                advance()
        for note in notes:
            print(f"note: {note}", file=sys.stderr)
        summary = finish_results(
            cf, runs, partial, final, {"simulator": "highway-env", "notes": notes}
        )
    except BaseException:
        shutil.rmtree(partial, ignore_errors=True)
        raise
    return summary


def _execute_quick(
    cf: CampaignFile,
    pr: PlannedRun,
    n: int,
    folder: Path,
    policy: str | None,
    render: str | Path | None,
) -> dict:
    base = _base(pr)
    if pr.invalid is not None:
        return run_record(pr, "invalid", pr.invalid)
    safe = re.sub(r"[^A-Za-z0-9]+", "_", pr.test).strip("_")
    log_name = f"runs/{n:03d}_{safe}_seed{pr.seed}.mcap"
    writer = RunLogWriter(folder / log_name)
    tagged = _Tagged(writer, cf.name, base)
    animation = None
    try:
        trace, frames, events = run_highway(
            pr.case, policy, pr.seed, tagged, render=render is not None
        )
        result = judge(pr.structure, HIGHWAY_CASES[pr.case].arena(), trace)
        if events:
            result["reason"] += " (" + "; ".join(events) + ")"
        if render is not None:
            animation = str(write_gif(frames, render))
    except PolicyError:
        writer.abort()
        raise
    except Exception as e:  # a highway-env or policy crash inside one run: the campaign goes on
        reason = e.one_line() if isinstance(e, AvtestError) else f"{type(e).__name__}: {e}"
        result = {"verdict": "error", "reason": reason, "monitors": [], "steps": 0}
    try:
        if not tagged.meta_written:
            tagged.meta({"case": pr.case, "simulator": "highway-env"})
        writer.verdict(result)
        writer.close()
        log = log_name
    except Exception:
        writer.abort()
        log = None
    print(f"{pr.test} seed {pr.seed} [{pr.sut}, highway-env]: {result['verdict']}", file=sys.stderr)
    out = {
        **base,
        "verdict": result["verdict"],
        "reason": result["reason"],
        "log": log,
        "monitors": result["monitors"],
        "steps": result["steps"],
        "diagnosis": None,
    }
    if animation is not None:
        out["animation"] = animation
    return out
