"""Executing one planned run: build its system under test and grounding, run the engine into
an MCAP log, judge the trace, draw the run's figures, diagnose a failure. The same for every
simulator and every executor (a worker process or a Dask task runs exactly this)."""

from __future__ import annotations

import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from avtest import __version__
from avtest.campaign.plan import HIGHWAY, PlannedRun
from avtest.campaign.verdict import judge
from avtest.errors import AvtestError, Infeasible, LogError
from avtest.logs.mcap_log import RunLog, RunLogWriter, TaggedWriter
from avtest.sim.engine import RunSetup, run_grounding
from avtest.sim.groundings import grounding_class
from avtest.sim.sut import SystemUnderTest
from avtest.sim.systems import make_sut

__all__ = ["CampaignRef", "execute_run", "run_record", "RunTagger"]


@dataclass(frozen=True)
class CampaignRef:
    """What a run needs of its campaign file: the name and where it is (picklable)."""

    name: str
    path: Path


def run_base(pr: PlannedRun) -> dict:
    """The summary keys every run has, whatever happened to it."""
    return {
        "run": pr.index,
        "test": pr.test,
        "seed": pr.seed,
        "sut": pr.sut,
        "faults": pr.faults,
        "strategy": pr.strategy,
        **({"place": pr.place.id} if pr.place is not None else {}),
        "objective": None if pr.structure is None else pr.structure.objective.to_json(),
        "system": None if pr.structure is None else pr.structure.system.to_json(),
    }


def run_record(pr: PlannedRun, verdict: str, reason: str) -> dict:
    """A run's summary entry when it produced no log (an invalid test, a lost worker)."""
    return {
        **run_base(pr),
        "verdict": verdict,
        "reason": reason,
        "log": None,
        "monitors": [],
        "steps": 0,
        "diagnosis": None,
    }


class RunTagger(TaggedWriter):
    """The log writer, with the campaign, test and run data added to the meta message."""

    def __init__(self, writer: RunLogWriter, campaign: str, run: dict):
        super().__init__(writer)
        self.campaign, self.run = campaign, run
        self.meta_written = False

    def meta(self, data: dict) -> None:
        self.meta_written = True
        self.writer.meta(
            {
                "campaign": self.campaign,
                "test": self.run["test"],
                "seed": self.run["seed"],
                "versions": {"avtest": __version__, **data.pop("versions", {})},
                **data,
                "sut": self.run["sut"],
                "faults": self.run["faults"],
                "objective": self.run["objective"],
                "system": self.run["system"],
            }
        )


def build_sut(pr: PlannedRun, base: Path) -> SystemUnderTest:
    """The run's system under test: a SUMO system (a user's ``file.py:Class`` relative to
    ``base``, the campaign file's folder), or a highway-env policy adapted to the interface."""
    if pr.simulator == HIGHWAY:
        from avtest.sim.highway.policy import PolicySUT

        return PolicySUT.load(pr.sut)
    return make_sut(pr.sut, pr.params, pr.faults, base)


def _simulate(pr: PlannedRun, base: Path, writer: RunTagger, times: dict) -> dict:
    """Run and judge; the result (verdict, reason, monitors, steps)."""
    t0 = time.perf_counter()
    sut = build_sut(pr, base)
    setup = RunSetup(
        sut,
        pr.seed,
        pr.strategy,
        str(pr.params.get("visibility", "high")),
        pr.network,
        {"render": True} if pr.render else {},
        pr.scenario,
        pr.structure,
        pr.place,
    )
    result = run_grounding(grounding_class(pr.case, pr.simulator)(setup), writer)
    t1 = time.perf_counter()
    # the strategy's offline synthesis as the grounding reports it; the rest (online search
    # included) is simulation
    times["synthesis"] = float(result.synthesis_seconds)
    times["simulation"] = max(0.0, t1 - t0 - times["synthesis"])
    verdict = judge(pr.structure, result.arena, result.trace)
    verdict["scenario"] = result.scenario
    times["judging"] = time.perf_counter() - t1
    if result.events:
        verdict["reason"] += " (" + "; ".join(result.events) + ")"
    if pr.render:
        from avtest.sim.highway.policy import write_gif

        verdict["animation"] = str(write_gif(result.frames, pr.render))
    return verdict


def execute_run(campaign: CampaignRef, pr: PlannedRun, n: int, folder: str | Path) -> dict:
    """Execute one planned run into ``folder``: its summary entry (a worker's task). A run that
    breaks inside the simulator or the SUT is ``error``; the campaign goes on."""
    from avtest.sim.highway.policy import PolicyError

    folder = Path(folder)
    if pr.invalid is not None:
        return run_record(pr, "invalid", pr.invalid)
    base = run_base(pr)
    safe = re.sub(r"[^A-Za-z0-9]+", "_", pr.test).strip("_")
    number = n if pr.number is None else pr.number
    log_name = f"runs/{number:03d}_{safe}_seed{pr.seed}.mcap"
    writer = RunLogWriter(folder / log_name)
    tagged = RunTagger(writer, campaign.name, base)
    times = {"synthesis": 0.0, "simulation": 0.0, "judging": 0.0, "diagnosis": 0.0}
    try:
        result = _simulate(pr, Path(campaign.path).resolve().parent, tagged, times)
    except PolicyError:  # the user's policy misbehaves: a usage error, not a run's
        writer.abort()
        raise
    except Infeasible as e:  # the tester cannot force this test: a defect of the test
        reason = f"no tester strategy forces the test: {e.one_line()}"
        result = {"verdict": "invalid", "reason": reason, "monitors": [], "steps": 0}
    except Exception as e:  # a simulator or SUT error inside one run: the campaign goes on
        reason = e.one_line() if isinstance(e, AvtestError) else f"{type(e).__name__}: {e}"
        result = {"verdict": "error", "reason": reason, "monitors": [], "steps": 0}
    log = _close(writer, tagged, pr, result, log_name)
    measures: dict[str, Any] = {}
    run_log = None
    if log is not None:
        try:  # read back for the measures (the report draws its figures itself, quickly)
            run_log = RunLog.open(folder / log)
        except LogError:
            run_log = None
        if run_log is not None:
            measures = run_measures(pr, run_log)
    diagnosis = None
    if result["verdict"] == "fail" and pr.system_file is not None and log is not None:
        t2 = time.perf_counter()
        diagnosis = _diagnose(pr.system_file, folder, log, _monitor_step(result), run_log)
        times["diagnosis"] = time.perf_counter() - t2
    where = "" if pr.simulator == "sumo" else f", {pr.simulator}"
    faults = " " + ",".join(pr.faults) if pr.faults else ""
    at = f" at {pr.place.id}" if pr.place is not None else ""
    print(
        f"{pr.test}{at} seed {pr.seed} [{pr.sut}{faults}{where}]: {result['verdict']}",
        file=sys.stderr,
    )
    out = {
        **base,
        "verdict": result["verdict"],
        "reason": result["reason"],
        "log": log,
        "monitors": result["monitors"],
        "steps": result["steps"],
        "diagnosis": diagnosis,
        "times": times,
    }
    if result.get("scenario"):
        out["scenario"] = result["scenario"]
    out.update(measures)
    if "animation" in result:
        out["animation"] = result["animation"]
    return out


def run_measures(pr: PlannedRun, log: RunLog) -> dict[str, Any]:
    """The run's ``robustness`` (how close the system came to violating a guarantee, from the
    logged geometry) and ``difficulty`` (Def. 3.18), where its case's grounding measures them
    (:meth:`avtest.sim.engine.Grounding.robustness`)."""
    cls = grounding_class(pr.case, pr.simulator)
    try:
        robustness = cls.robustness(log.meta, log.steps) if log.steps else None
        difficulty = cls.difficulty(log.meta, log.steps) if log.steps else None
    except (AvtestError, KeyError, TypeError, ValueError):  # a log its grounding did not write
        return {}
    out: dict[str, Any] = {}
    if robustness is not None:
        out["robustness"] = robustness
    if difficulty is not None:
        out["difficulty"] = difficulty
    return out


def _close(writer: RunLogWriter, tagged: RunTagger, pr: PlannedRun, result: dict, name: str):
    """Finish the log (meta if the run died before it, the verdict); its name, or None."""
    try:
        if not tagged.meta_written:
            tagged.meta({"case": pr.case, "simulator": pr.simulator})
        writer.verdict({k: v for k, v in result.items() if k not in ("animation", "scenario")})
        writer.close()
        return name
    except Exception:
        writer.abort()
        return None


def _monitor_step(result: dict) -> tuple[int, str] | None:
    """The step where the reported (first violated) guarantee's monitor failed, and what that
    failure rests on (the step, or the step and what follows it)."""
    failed = [m for m in result["monitors"] if m["role"] == "guarantee" and not m["holds"]]
    return (failed[0]["step"], failed[0].get("rests_on", "suffix")) if failed else None


def _diagnose(
    system: Path,
    folder: Path,
    log: str,
    monitor: tuple[int, str] | None,
    run_log: RunLog | None = None,
) -> dict[str, Any]:
    """Chapter 5 on a failed run: which component is to blame (its report beside the log).

    The diagnosis examines the step the monitor reported when the components' values violate a
    guarantee of the system file there (Alg. 5.2's input). The monitor judged the run's own
    guarantee, which may be temporal (``G(p -> F q)`` fails where p holds, on what follows)
    while the system file's measures are instantaneous, and a component's fault may show
    before its effect: then it examines the nearest violating step on the side the failure
    rests on (:func:`avtest.diagnostics.diagnose.failure_for_monitor`), and ``examined`` says
    which and why. ``run_log``: the log, already read."""
    from avtest.diagnostics.log_diagnosis import diagnose_file

    report = Path(log).with_suffix(".diagnosis.html").name
    try:
        d = diagnose_file(
            system,
            run=folder / log,
            report=folder / "runs" / report,
            monitor=monitor,
            log=run_log,
        )
    except AvtestError as e:  # paths relative to the results folder (this one is temporary)
        return {"error": e.one_line().replace(f"{folder}/", "")}
    keys = ("step", "monitor_step", "examined", "violated", "blamed", "checked", "total")
    return {"system": str(system), **{k: d.get(k) for k in keys}, "report": f"runs/{report}"}
