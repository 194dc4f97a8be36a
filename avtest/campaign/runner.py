"""``avtest run``: validate a campaign, run every test in SUMO, judge it, write the results.

Everything is checked before anything runs (tests, compositions, network, system under test,
strategies). Results go to ``results/<campaign>/<timestamp>/`` (or ``--out``), written under a
temporary name and renamed when complete: ``summary.json``, ``report.html``, ``runs/*.mcap``.
An invalid composition is reported with its reason and skipped; a SUMO error inside one run
marks that run ``error`` and the campaign goes on.
"""

from __future__ import annotations

import json
import re
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from avtest import __version__
from avtest.campaign.executors import CampaignRef, Executor, run_all
from avtest.campaign.files import CampaignFile, load_campaign
from avtest.campaign.report import render_run_figures, write_report
from avtest.campaign.verdict import judge
from avtest.contracts.structure import TestStructure, temporal_constraint_refinement
from avtest.errors import AvtestError, CampaignError
from avtest.logs.mcap_log import RunLogWriter
from avtest.progress import progress_bar
from avtest.sim.cases import SUMO_CASES
from avtest.sim.sut import check_sut_spec, make_sut

__all__ = ["plan_campaign", "run_campaign", "PlannedRun"]


@dataclass
class PlannedRun:
    """One run of the campaign: a test structure, a seed, a system under test."""

    index: int
    test: str
    structure: TestStructure | None
    case: str
    seed: int
    sut: str
    faults: list[str]
    params: dict[str, Any]
    strategy: str
    invalid: str | None = None
    system_file: Path | None = None  # components to diagnose a failure with (Chapter 5)


def _network_dir(cf: CampaignFile, name: str) -> Path:
    from avtest.sim.networks import networks_dir

    beside = cf.path.resolve().parent.parent / "networks" / name
    if (beside / f"{name}.net.xml").is_file():
        return beside
    return networks_dir() / name


def plan_campaign(cf: CampaignFile, seed: int | None = None) -> list[PlannedRun]:
    """Every run the campaign asks for, checked; CampaignError (file, line) on a bad input."""
    seeds = [seed] if seed is not None else list(cf.settings.get("seeds", [1]))
    sut_kind = cf.sut.get("kind", "component-av")
    params = dict(cf.sut.get("params", {}))
    if not cf.runs:
        raise CampaignError("the campaign has no [[run]] entries: nothing to run", cf.path)
    network = cf.settings.get("network")  # optional: each case has its own network
    if network is not None:
        net_dir = _network_dir(cf, network)
        if not (net_dir / f"{network}.net.xml").is_file():
            raise CampaignError(
                f"network {network!r} not found (looked in {net_dir.parent})",
                cf.path,
                cf.line("campaign", "network"),
            )
    try:
        check_sut_spec(sut_kind, list(cf.sut.get("faults", [])))
    except AvtestError as e:
        raise CampaignError(e.one_line(), cf.path, cf.line("sut")) from None
    system_file = _system_file(cf)
    planned: list[PlannedRun] = []
    for spec in cf.runs:
        s = spec.spec
        kind = s.get("sut", sut_kind)
        faults = list(s.get("faults", cf.sut.get("faults", [])))
        try:
            check_sut_spec(kind, faults)
        except AvtestError as e:
            key = "sut" if "sut" in s and not str(e).startswith("unknown fault") else "faults"
            raise CampaignError(e.one_line(), cf.path, cf.line("run", spec.index, key)) from None
        structure, name, case, invalid = _structure(cf, s)
        sumo_case = SUMO_CASES.get(case)
        if sumo_case is None:
            raise CampaignError(
                f"case {case} cannot run in SUMO yet (available: {', '.join(SUMO_CASES)})",
                cf.path,
                spec.line,
            )
        if network is not None and network != sumo_case.network:
            raise CampaignError(
                f"case {case} runs on network {sumo_case.network}, not {network}",
                cf.path,
                spec.line,
            )
        case_net = _network_dir(cf, sumo_case.network)
        if not (case_net / f"{sumo_case.network}.net.xml").is_file():
            raise CampaignError(
                f"network {sumo_case.network!r} of case {case} not found "
                f"(looked in {case_net.parent})",
                cf.path,
                spec.line,
            )
        strategy = s.get("strategy", sumo_case.strategies[0])
        if strategy not in sumo_case.strategies:
            raise CampaignError(
                f"strategy {strategy!r} is not available for {case} yet "
                f"(available: {', '.join(sumo_case.strategies)})",
                cf.path,
                spec.line,
            )
        run_seeds = s.get("seeds", seeds) if seed is None else seeds
        if invalid is not None:
            run_seeds = run_seeds[:1]  # an invalid test is reported once, and not run
        for sd in run_seeds:
            planned.append(
                PlannedRun(
                    spec.index,
                    name,
                    structure,
                    case,
                    sd,
                    kind,
                    faults,
                    params,
                    strategy,
                    invalid,
                    system_file if kind == sut_kind else None,
                )
            )
    return planned


def _system_file(cf: CampaignFile) -> Path | None:
    """The [sut] system file (components for diagnostics), checked; None if not given."""
    name = cf.sut.get("system")
    if name is None:
        return None
    from avtest.diagnostics.system_file import load_system

    path = Path(name)
    if not path.is_absolute():
        beside = cf.path.resolve().parent / path
        path = beside if beside.exists() else path
    if not path.is_file():
        raise CampaignError(f"system file {name!r} not found", cf.path, cf.line("sut", "system"))
    load_system(path)  # its own errors name its file and line
    return path


def _structure(cf: CampaignFile, s: dict) -> tuple[TestStructure, str, str, str | None]:
    if "test" in s:
        lt = cf.test(s["test"])
        structure, name = lt.structure, s["test"]
        arena = lt.arena
    elif "compose" in s:
        parts = [cf.test(i) for i in s["compose"]]
        arena = parts[0].arena
        structure = parts[0].structure
        for p in parts[1:]:
            structure = structure.compose(p.structure)
        structure, _ = temporal_constraint_refinement(
            structure, [p.structure for p in parts], arena
        )
        name = " ‖ ".join(s["compose"])
    else:
        whole, unit = (cf.test(i) for i in s["split"])
        arena = whole.arena
        structure = whole.structure.refined_split(unit.structure, s.get("kind", "both"))
        name = f"{s['split'][0]} / {s['split'][1]}"
    validity = structure.check(arena)
    invalid = None if validity.valid else "; ".join(validity.reasons)
    return structure, name, arena.name, invalid


def _bar(total: int):
    return progress_bar("running", total)


def run_campaign(
    path: str | Path,
    out: str | Path | None = None,
    seed: int | None = None,
    executor: Executor | None = None,
) -> dict:
    """Run a campaign file; returns the summary (also written to the results folder).

    ``executor``: where the runs execute (default: one after the other in this process).
    """
    executor = executor or Executor()
    cf = load_campaign(path)
    if cf.settings.get("quick", False):  # quick = true: the same tests in highway-env
        from avtest.campaign.quick import run_quick

        return run_quick(path, out, seed)
    planned = plan_campaign(cf, seed)
    final, partial = results_folder(cf, out)
    runs: list[dict] = []
    try:
        with _bar(len(planned)) as advance:
            runs = run_all(
                executor,
                CampaignRef(cf.name, cf.path),
                planned,
                partial,
                advance,
                lambda n: _execute(cf, planned[n], n, partial),
            )
        summary = finish_results(cf, runs, partial, final)
    except BaseException:
        shutil.rmtree(partial, ignore_errors=True)
        raise
    return summary


def results_folder(cf: CampaignFile, out: str | Path | None) -> tuple[Path, Path]:
    """The results folder (``--out`` or results/<campaign>/<timestamp>/, which must be empty) and
    its ``.partial`` working copy, created with ``runs/``; the caller removes the copy on error."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    final = Path(out) if out is not None else Path("results") / cf.name / stamp
    if final.exists() and any(final.iterdir()):
        raise CampaignError(f"the output folder {final} exists and is not empty", cf.path)
    partial = final.with_name(final.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    (partial / "runs").mkdir(parents=True)
    return final, partial


PHASES = ("synthesis", "simulation", "judging", "diagnosis")


def phase_times(runs: list[dict]) -> dict:
    """Seconds per phase (strategy synthesis, simulation, judging, diagnosis), per run and total."""
    per_run = [
        {"run": n, "test": r["test"], "seed": r["seed"], **r.get("times", {})}
        for n, r in enumerate(runs)
    ]
    total = {p: sum(r.get("times", {}).get(p, 0.0) for r in runs) for p in PHASES}
    return {"total": total, "runs": per_run}


def finish_results(
    cf: CampaignFile, runs: list[dict], partial: Path, final: Path, extra: dict | None = None
) -> dict:
    """summary.json and report.html into the working copy, renamed to the results folder; the
    summary returned has ``out`` and absolute log paths. ``extra``: more summary keys."""
    summary = {
        "campaign": cf.name,
        "file": str(cf.path),
        "avtest": __version__,
        **(extra or {}),
        "runs": runs,
        "counts": {
            v: sum(r["verdict"] == v for r in runs)
            for v in ("pass", "fail", "inconclusive", "error", "invalid")
        },
    }
    # summary.json is the same for the same campaign and seeds (whatever the executor); the
    # wall times of each run's phases go to times.json beside it
    stable = {**summary, "runs": [{k: v for k, v in r.items() if k != "times"} for r in runs]}
    (partial / "summary.json").write_text(json.dumps(stable, indent=2, ensure_ascii=False))
    (partial / "times.json").write_text(json.dumps(phase_times(runs), indent=2))
    write_report(summary, partial)
    if final.exists():
        final.rmdir()
    final.parent.mkdir(parents=True, exist_ok=True)
    partial.rename(final)
    summary["out"] = str(final)
    for r in runs:
        if r["log"]:
            r["log"] = str(final / r["log"])
    return summary


def _base(pr: PlannedRun) -> dict:
    return {
        "run": pr.index,
        "test": pr.test,
        "seed": pr.seed,
        "sut": pr.sut,
        "faults": pr.faults,
        "strategy": pr.strategy,
        "objective": None if pr.structure is None else pr.structure.objective.to_json(),
        "system": None if pr.structure is None else pr.structure.system.to_json(),
    }


def run_record(pr: PlannedRun, verdict: str, reason: str) -> dict:
    """A run's summary entry when it produced no log (an invalid test, a lost worker)."""
    return {
        **_base(pr),
        "verdict": verdict,
        "reason": reason,
        "log": None,
        "monitors": [],
        "steps": 0,
        "diagnosis": None,
    }


def _execute(cf: CampaignFile, pr: PlannedRun, n: int, folder: Path) -> dict:
    base = _base(pr)
    if pr.invalid is not None:
        return {**base, "verdict": "invalid", "reason": pr.invalid, "log": None}
    safe = re.sub(r"[^A-Za-z0-9]+", "_", pr.test).strip("_")
    log_name = f"runs/{n:03d}_{safe}_seed{pr.seed}.mcap"
    sumo_case = SUMO_CASES[pr.case]
    net_dir = _network_dir(cf, sumo_case.network)
    writer = RunLogWriter(folder / log_name)
    tagged = _Tagged(writer, cf.name, base)
    times = {"synthesis": 0.0, "simulation": 0.0, "judging": 0.0, "diagnosis": 0.0}
    t0 = time.perf_counter()
    try:
        sut = make_sut(pr.sut, pr.params, pr.faults)
        visibility = str(pr.params.get("visibility", "high"))
        trace, geometry = sumo_case.run(
            net_dir, sut, pr.seed, tagged, visibility, strategy=pr.strategy
        )
        t1 = time.perf_counter()
        # the strategy's offline synthesis, when its run function reports it (writer.timing);
        # the rest (online search included) is simulation
        times["synthesis"] = float(tagged.timings.get("synthesis", 0.0))
        times["simulation"] = max(0.0, t1 - t0 - times["synthesis"])
        result = judge(pr.structure, sumo_case.arena(geometry), trace)
        times["judging"] = time.perf_counter() - t1
    except Exception as e:  # a SUMO or SUT error inside one run: the campaign goes on
        reason = e.one_line() if isinstance(e, AvtestError) else f"{type(e).__name__}: {e}"
        result = {"verdict": "error", "reason": reason, "monitors": [], "steps": 0}
    try:
        if not tagged.meta_written:
            tagged.meta({"case": pr.case})
        writer.verdict(result)
    except Exception:
        pass
    try:
        writer.close()
        log = log_name
    except Exception:
        writer.abort()
        log = None
    if log is not None:
        render_run_figures(folder / log)
    diagnosis = None
    if result["verdict"] == "fail" and pr.system_file is not None and log is not None:
        t2 = time.perf_counter()
        diagnosis = _diagnose(pr.system_file, folder, log)
        times["diagnosis"] = time.perf_counter() - t2
    print_line = f"{pr.test} seed {pr.seed} [{pr.sut}{' ' + ','.join(pr.faults) if pr.faults else ''}]: {result['verdict']}"
    print(print_line, file=sys.stderr)
    return {
        **base,
        "verdict": result["verdict"],
        "reason": result["reason"],
        "log": log,
        "monitors": result["monitors"],
        "steps": result["steps"],
        "diagnosis": diagnosis,
        "times": times,
    }


def _diagnose(system: Path, folder: Path, log: str) -> dict:
    """Chapter 5 on a failed run: which component is to blame (its report beside the log)."""
    from avtest.diagnostics.diagnose import run_diagnose

    report = Path(log).with_suffix(".diagnosis.html").name
    try:
        d = run_diagnose(system, run=folder / log, report=folder / "runs" / report)
    except AvtestError as e:
        return {"error": e.one_line()}
    return {
        "system": str(system),
        "step": d.get("step"),
        "violated": d.get("violated"),
        "blamed": d.get("blamed"),
        "checked": d.get("checked"),
        "total": d.get("total"),
        "report": f"runs/{report}",
    }


class _Tagged:
    """The log writer, with the campaign, test and run data added to the meta message."""

    def __init__(self, writer: RunLogWriter, campaign: str, run: dict):
        self.writer, self.campaign, self.run = writer, campaign, run
        self.meta_written = False
        self.timings: dict[str, float] = {}

    def timing(self, phase: str, seconds: float) -> None:
        """A run function reports the wall time of a phase (kept out of the log)."""
        self.timings[phase] = self.timings.get(phase, 0.0) + seconds

    def meta(self, data: dict) -> None:
        self.meta_written = True
        self.writer.meta(
            {
                "campaign": self.campaign,
                "test": self.run["test"],
                "seed": self.run["seed"],
                "versions": {"avtest": __version__},
                **data,
                "sut": self.run["sut"],
                "faults": self.run["faults"],
                "objective": self.run["objective"],
                "system": self.run["system"],
            }
        )

    def step(self, data: dict) -> None:
        self.writer.step(data)

    def component(self, name: str, data: dict) -> None:
        self.writer.component(name, data)
