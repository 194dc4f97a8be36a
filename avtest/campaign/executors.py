"""Where a campaign's runs execute: local processes (one at a time by default, or N at once)
or a Dask cluster.

Every run is one task: the planned run (its test structure, seed, system under test) is
executed into the shared results folder (:func:`avtest.campaign.execute.execute_run`). Locally
each run has its own process (:mod:`avtest.campaign.processes`), even with one worker, so a
system under test that crashes it (a segfault, ``os._exit``) loses only its own run, recorded
``error`` with what killed it, and an interrupt stops every running process. On Dask a task
lost with its worker is retried once, then recorded ``error``. Results are put back in campaign
order, so the same campaign and seeds give the same summary whatever the executor. SUMO
(libsumo) is one simulation per process, so parallel runs need processes, never threads.
"""

from __future__ import annotations

import re
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from avtest.campaign.execute import CampaignRef, execute_run, run_record
from avtest.campaign.processes import CampaignInterrupted, reason_of, run_in_processes
from avtest.errors import AvtestError, CampaignError

__all__ = ["Executor", "run_all", "MAX_WORKERS"]

MAX_WORKERS = 256  # local processes or Dask workers one campaign may start
_ADDRESS = re.compile(r"((tcp|tls|ws|wss|inproc|ucx)://)?[A-Za-z0-9_.\-\[\]:]+:\d+")


@dataclass(frozen=True)
class Executor:
    """``workers`` local processes (1: this process), or Dask: a scheduler address or a local
    cluster of ``dask_local`` workers."""

    workers: int = 1
    scheduler: str | None = None
    dask_local: int | None = None

    def __post_init__(self) -> None:
        if not 1 <= self.workers <= MAX_WORKERS:
            raise CampaignError(
                f"--workers must be between 1 and {MAX_WORKERS}, not {self.workers}"
            )
        if self.dask_local is not None and not 1 <= self.dask_local <= MAX_WORKERS:
            raise CampaignError(
                f"--dask-local must be between 1 and {MAX_WORKERS}, not {self.dask_local}"
            )
        if self.scheduler is not None and not _ADDRESS.fullmatch(self.scheduler):
            raise CampaignError(
                f"--scheduler {self.scheduler!r} is not a scheduler address such as tcp://host:8786"
            )
        if self.scheduler is not None and self.dask_local is not None:
            raise CampaignError("give --scheduler or --dask-local, not both")
        if self.workers > 1 and (self.scheduler is not None or self.dask_local is not None):
            raise CampaignError(
                "--workers is for local processes; with Dask the cluster's workers run the "
                "runs (give --workers or --dask-local/--scheduler, not both)"
            )

    @property
    def kind(self) -> str:
        """local, pool or dask."""
        if self.scheduler is not None or self.dask_local is not None:
            return "dask"
        return "pool" if self.workers > 1 else "local"

    def describe(self) -> dict:
        """What the summary records about where the runs executed."""
        out: dict = {"kind": self.kind}
        if self.kind == "pool":
            out["workers"] = self.workers
        if self.scheduler is not None:
            out["scheduler"] = self.scheduler
        if self.dask_local is not None:
            out["workers"] = self.dask_local
        return out


def _lost(planned_run, reason: str) -> dict:
    return run_record(planned_run, "error", f"the run's worker failed twice: {reason}")


def run_all(
    executor: Executor,
    campaign: CampaignRef,
    planned: list,
    folder: Path,
    advance: Callable[[], None],
) -> list[dict]:
    """Every planned run's result, in campaign order. On an interrupt
    (:class:`~avtest.campaign.processes.CampaignInterrupted`, raised again) the finished runs
    are in the exception's ``results`` and nothing of the campaign is still running."""
    results: dict[int, dict] = {}
    try:
        if executor.kind == "dask":
            _run_dask(executor, campaign, planned, folder, advance, results)
        else:
            run_in_processes(executor.workers, campaign, planned, folder, advance, results)
    except CampaignInterrupted as e:
        e.results = results
        raise
    return [results[n] for n in range(len(planned))]


def _run_dask(executor, campaign, planned, folder, advance, results: dict) -> None:
    try:
        from dask.distributed import Client, LocalCluster
        from dask.distributed import as_completed as dask_completed
    except ImportError:
        raise CampaignError(
            "Dask is not installed: pip install 'dask[distributed]' (or use --workers N)"
        ) from None
    cluster = None
    try:
        if executor.dask_local is not None:
            cluster = LocalCluster(
                n_workers=min(executor.dask_local, max(len(planned), 1)),
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
            )
            client = Client(cluster)
        else:
            try:
                client = Client(executor.scheduler, timeout="10s")
            except OSError as e:
                raise CampaignError(
                    f"cannot reach the Dask scheduler at {executor.scheduler}: {e}"
                ) from None
        with client:
            _gather_dask(client, dask_completed, campaign, planned, folder, advance, results)
    finally:
        if cluster is not None:
            cluster.close()


def _gather_dask(client, dask_completed, campaign, planned, folder, advance, results) -> None:
    futures = {}
    tag = f"avtest-run-{uuid.uuid4().hex[:8]}"  # several campaigns may share a scheduler
    for n in range(len(planned)):
        fut = client.submit(
            execute_run,
            campaign,
            planned[n],
            n,
            str(folder),
            pure=False,
            retries=1,
            key=f"{tag}-{n}",
        )
        futures[fut] = n
    for fut in dask_completed(list(futures)):
        n = futures[fut]
        try:
            results[n] = fut.result()
        except AvtestError:  # the user's error (a misbehaving policy): stop, as locally
            raise
        except Exception as e:  # lost with its worker (KilledWorker) or failed twice
            results[n] = _lost(planned[n], reason_of(e))
        advance()
