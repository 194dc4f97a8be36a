"""Diagnosing a file: a run log's component topics or a values file, against a system file
(Chapter 5), with an optional HTML report. What ``avtest diagnose`` and a campaign's failed runs
call."""

from __future__ import annotations

from pathlib import Path

from avtest.diagnostics.diagnose import (
    assignment_from_values,
    assignments_from_log,
    diagnose,
    diagnosis_json,
    failure_for_monitor,
    first_failure,
)
from avtest.diagnostics.graph import build_graph
from avtest.diagnostics.report import write_report
from avtest.diagnostics.system_file import load_system
from avtest.errors import LogError, SpecError
from avtest.logs.mcap_log import RunLog

__all__ = ["diagnose_file"]


def diagnose_file(
    system: str | Path,
    run: str | Path | None = None,
    values: str | Path | None = None,
    step: int | None = None,
    report: str | Path | None = None,
    monitor: tuple[int, str] | None = None,
    log: RunLog | None = None,
) -> dict:
    """Diagnose a run log (its component topics) or a values file against a system file (Alg.
    5.1, 5.2); with ``report``, write the HTML report there. The JSON of the diagnosis.

    The instant examined: ``step``; else, with ``monitor`` (the step a monitor reported and
    what its failure rests on, ``step`` or ``suffix``), :func:`failure_for_monitor`; else the
    first step whose values violate a system-level guarantee. ``examined`` says which.
    ``log``: the run log at ``run``, already read (a campaign reads it once per run)."""
    spec = load_system(system)
    if (run is None) == (values is None):
        raise SpecError("give either a run log (RUN.mcap) or --values FILE, not both or neither")
    if values is not None and step is not None:
        raise SpecError("--step applies to a run log, not to --values")
    if values is not None:
        dg = build_graph(spec)
        assignment = assignment_from_values(spec, values)
        source = str(values)
    else:
        log = RunLog.open(run) if log is None else log
        steps = assignments_from_log(spec, log)
        dg = build_graph(spec)
        source = str(run)
        if step is not None:
            found = [a for a in steps if a.step == step]
            if not found:
                have = f"{steps[0].step}..{steps[-1].step}" if steps else "none"
                raise LogError(f"{run}: no step {step} in the component topics (steps {have})")
            assignment = found[0]
            examined = "the step asked for"
        elif monitor is not None:
            assignment, examined = failure_for_monitor(dg, steps, *monitor)
            if assignment is None:
                raise LogError(f"{run}: no step {monitor[0]} in the component topics")
        else:
            first = first_failure(dg, steps)
            assignment = first if first is not None else (steps[-1] if steps else None)
            examined = "the first violating step" if first is not None else "the last step"
            if assignment is None:
                raise LogError(f"{run}: the component topics have no step in common")
    d = diagnose(dg, assignment)
    out = diagnosis_json(dg, d, source)
    if run is not None:
        out["examined"] = examined
        if monitor is not None:
            out["monitor_step"] = monitor[0]
    if report is not None:
        write_report(dg, d, out, report)
        out["report"] = str(report)
    return out
