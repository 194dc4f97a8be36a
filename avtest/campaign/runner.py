"""``avtest run`` and ``avtest quick``: validate a campaign, run every test, judge it, write the
results.

Everything is checked before anything runs (tests, compositions, networks, systems under test,
strategies: :mod:`avtest.campaign.plan`). Each run executes the same way whatever the simulator
(SUMO, or highway-env for ``quick``) and wherever it runs (this process, local processes, a Dask
cluster: :mod:`avtest.campaign.executors`). Results go to ``results/<campaign>/<timestamp>/``
(or ``--out``), written under a temporary name and renamed when complete: ``summary.json``,
``report.html``, ``runs/*.mcap``. An invalid composition is reported with its reason and
skipped; a simulator error inside one run marks that run ``error`` and the campaign goes on.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import socket
import sys
import time
from pathlib import Path

from avtest import __version__
from avtest.campaign.cover import campaign_coverage
from avtest.campaign.execute import CampaignRef, run_record
from avtest.campaign.executors import Executor, run_all
from avtest.campaign.files import MAX_SEED, SEED_STRIDE, CampaignFile, load_campaign
from avtest.campaign.plan import HIGHWAY, campaign_simulator, plan_campaign
from avtest.campaign.processes import CampaignInterrupted, interruptible
from avtest.campaign.report import write_report
from avtest.campaign.search import check_search, run_search
from avtest.errors import AvtestError, CampaignError
from avtest.progress import progress_bar

__all__ = ["run_campaign", "run_quick", "results_folder", "finish_results", "phase_times"]


def run_campaign(
    path: str | Path,
    out: str | Path | None = None,
    seed: int | None = None,
    executor: Executor | None = None,
    simulator: str | None = None,
    policy: str | None = None,
    render: str | Path | None = None,
) -> dict:
    """Run a campaign file; returns the summary (also written to the results folder).

    ``executor``: where the runs execute (default: one after the other in this process);
    ``simulator``: sumo, or highway-env (the default for ``quick = true``); ``policy``: the
    highway-env system under test (``package.module:callable``; default the built-in rule);
    ``render``: an animated GIF of the first run (highway-env).
    """
    executor = executor or Executor()
    cf = load_campaign(path)
    simulator = campaign_simulator(cf, simulator)
    policy_name = _policy_name(policy) if simulator == HIGHWAY else None
    notes: list[str] = []
    search = cf.settings.get("search")
    _check_seed(seed, search)
    # a search varies its one run's scenario; --seed then is the search's own seed
    planned = plan_campaign(cf, None if search else seed, simulator, policy_name or "rule", notes)
    template = check_search(cf, planned) if search else None
    if render is not None:
        first = next((pr for pr in planned if pr.invalid is None), None)
        if first is not None:
            first.render = str(render)
    total = search["budget"] if search else len(planned)
    executor = _capped(executor, min(total, search["batch"]) if search else total)
    final, partial = results_folder(cf, out)
    extra = {"simulator": simulator, **({"notes": notes} if simulator == HIGHWAY else {})}
    try:
        with interruptible():
            try:
                with progress_bar("searching" if search else "running", total) as advance:
                    if template is not None:
                        runs, extra["search"] = run_search(
                            cf, template, executor, partial, advance, seed
                        )
                    else:
                        runs = run_all(
                            executor, CampaignRef(cf.name, cf.path), planned, partial, advance
                        )
            except CampaignInterrupted as e:
                if template is not None:
                    planned = getattr(e, "planned", [])
                    if hasattr(e, "search"):
                        extra["search"] = e.search
                runs = _interrupted_runs(planned, e, partial)
                e.summary = finish_results(
                    cf, runs, partial, final, {**extra, "interrupted": e.name}
                )
                raise
            for note in notes:
                print(f"note: {note}", file=sys.stderr)
            summary = finish_results(cf, runs, partial, final, extra)
    except CampaignInterrupted:
        raise
    except BaseException:
        shutil.rmtree(partial, ignore_errors=True)
        raise
    return summary


def _check_seed(seed: int | None, search: dict | None) -> None:
    """--seed: a SUMO seed (0 … 2^31 − 1), or a search's own seed (its runs' SUMO seeds are
    1000·seed + run: 0 … (2^31 − 1 − budget) // 1000)."""
    if seed is None:
        return
    high = MAX_SEED if search is None else (MAX_SEED - search["budget"]) // SEED_STRIDE
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= high:
        what = "a search's seed" if search is not None else "a seed"
        raise CampaignError(f"--seed must be {what} from 0 to {high}, not {seed!r}")


def _capped(executor: Executor, runs: int) -> Executor:
    """No more local processes than runs; a note when more than the CPUs are asked for."""
    if executor.kind != "pool":
        return executor
    cpus = os.cpu_count() or 1
    if executor.workers > cpus:
        print(
            f"note: --workers {executor.workers} is more than this machine's {cpus} CPUs: "
            "runs will compete for them",
            file=sys.stderr,
        )
    if executor.workers > max(runs, 1):
        return dataclasses.replace(executor, workers=max(runs, 1))
    return executor


def _interrupted_runs(planned: list, e: CampaignInterrupted, partial: Path) -> list[dict]:
    """Every run's record after an interrupt: the finished ones as they are, the others
    ``interrupted``; files the unfinished runs left in ``runs/`` are removed."""
    runs = [
        e.results.get(n)
        or run_record(
            pr, "interrupted", f"the campaign was stopped ({e.name}) before this run finished"
        )
        for n, pr in enumerate(planned)
    ]
    unfinished = {
        f"{n if pr.number is None else pr.number:03d}_"
        for n, pr in enumerate(planned)
        if n not in e.results
    }
    for path in (partial / "runs").iterdir():
        if path.name.startswith(".") or path.name[: path.name.find("_") + 1] in unfinished:
            path.unlink(missing_ok=True)
    return runs


def run_quick(
    path: str | Path,
    out: str | Path | None = None,
    seed: int | None = None,
    policy: str | None = None,
    render: str | Path | None = None,
    executor: Executor | None = None,
) -> dict:
    """``avtest quick``: the campaign in highway-env (the short form of ``run_campaign``)."""
    return run_campaign(path, out, seed, executor, HIGHWAY, policy, render)


def _policy_name(policy: str | None) -> str:
    """The policy's name, after checking that it imports (a PolicyError before anything runs)."""
    from avtest.sim.highway.policy import load_policy

    return load_policy(policy)[0]


def results_folder(cf: CampaignFile, out: str | Path | None) -> tuple[Path, Path]:
    """The results folder (``--out``, which must be empty, or a new
    results/<campaign>/<timestamp>[-N]/) and its ``.partial`` working copy, created with
    ``runs/`` and owned by this run alone (a second run into the same folder is refused, never
    clobbered); the caller removes the copy on error."""
    if out is not None:
        final = Path(out)
        if final.exists() and not final.is_dir():
            raise CampaignError(f"the output folder {final} is a file", cf.path)
        if final.is_dir() and any(final.iterdir()):
            raise CampaignError(f"the output folder {final} exists and is not empty", cf.path)
        return final, _claim(cf, final)
    base = Path("results") / cf.name / time.strftime("%Y%m%d-%H%M%S")
    for n in range(1, 1000):  # runs started in the same second get -2, -3, …
        final = base if n == 1 else base.with_name(f"{base.name}-{n}")
        if not final.exists():
            try:
                return final, _claim(cf, final)
            except _Taken:
                continue
    raise CampaignError(f"no free results folder next to {base}", cf.path)


class _Taken(CampaignError):
    """Another run is writing into that folder."""


LOCK = ".lock"  # in the working copy: the pid and host of the avtest run that owns it


def _claim(cf: CampaignFile, final: Path) -> Path:
    """Create the working copy ``<final>.partial/runs`` (exclusively: it must not exist, or be
    left by a run that died, which is then taken over with a note) with its lock file."""
    partial = final.with_name(final.name + ".partial")
    try:
        partial.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        reason = "a file is in the way" if isinstance(e, FileExistsError) else e.strerror
        raise CampaignError(f"cannot create the output folder {final}: {reason}", cf.path) from None
    for _ in range(2):
        try:
            partial.mkdir()
            break
        except FileExistsError:
            owner = _owner(partial)
            if owner is None:
                raise _Taken(
                    f"another avtest run is writing {final} (its lock: {partial / LOCK})",
                    cf.path,
                ) from None
            print(
                f"note: taking over {partial}, left by avtest run {owner} that is no longer "
                "running",
                file=sys.stderr,
            )
            shutil.rmtree(partial, ignore_errors=True)
        except OSError as e:
            raise CampaignError(
                f"cannot create the output folder {final}: {e.strerror}", cf.path
            ) from None
    else:
        raise _Taken(f"another avtest run is writing {final}", cf.path)
    lock = {"pid": os.getpid(), "host": socket.gethostname()}
    (partial / LOCK).write_text(json.dumps(lock))
    (partial / "runs").mkdir()
    return partial


def _owner(partial: Path) -> str | None:
    """``pid N`` when ``partial`` was left by an avtest run of this host that has died (a
    stale lock), else None (alive, elsewhere, or being created right now)."""
    try:
        lock = json.loads((partial / LOCK).read_text())
        pid, host = int(lock["pid"]), str(lock["host"])
    except (OSError, ValueError, KeyError, TypeError):
        return None if time.time() - _mtime(partial) < 60 else "(no lock)"
    if host != socket.gethostname():
        return None
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return f"pid {pid}"
    except PermissionError:  # alive, another user's
        return None
    return None


def _mtime(path: Path) -> float:
    try:
        return path.stat().st_mtime
    except OSError:
        return time.time()


#: Every verdict a run can have (``interrupted``: the campaign was stopped before it finished).
VERDICTS = ("pass", "fail", "inconclusive", "error", "invalid", "interrupted")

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
    try:  # which unit tests the passing runs established (adds each run's "establishes")
        coverage = campaign_coverage(cf, runs)
    except AvtestError as e:  # pragma: no cover - the tests were checked when planning
        coverage = {"units": [], "unobserved": [], "notes": [f"not computed: {e.one_line()}"]}
    summary = {
        "campaign": cf.name,
        "file": str(cf.path),
        "avtest": __version__,
        **(extra or {}),
        "runs": runs,
        "counts": {v: sum(r["verdict"] == v for r in runs) for v in VERDICTS},
        "coverage": coverage,
    }
    # summary.json is the same for the same campaign and seeds (whatever the executor); the
    # wall times of each run's phases go to times.json beside it
    stable = {**summary, "runs": [{k: v for k, v in r.items() if k != "times"} for r in runs]}
    (partial / "summary.json").write_text(json.dumps(stable, indent=2, ensure_ascii=False))
    (partial / "times.json").write_text(json.dumps(phase_times(runs), indent=2))
    write_report(summary, partial)
    (partial / LOCK).unlink(missing_ok=True)
    try:
        if final.exists():
            final.rmdir()  # an empty --out folder (a non-empty one was refused at the start)
        final.parent.mkdir(parents=True, exist_ok=True)
        partial.rename(final)
    except OSError as e:
        raise CampaignError(
            f"cannot move the results to {final} ({e.strerror}): something else wrote there "
            "during the run",
            cf.path,
        ) from None
    summary["out"] = str(final)
    for r in runs:
        if r["log"]:
            r["log"] = str(final / r["log"])
    return summary
