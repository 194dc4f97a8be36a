"""Where a campaign's runs execute: in this process, a local process pool, or a Dask cluster.

Every run is one task: the planned run (its test structure, seed, system under test) is sent to
a worker, which executes it into the shared results folder
(:func:`avtest.campaign.execute.execute_run`). Results are gathered as
they finish and put back in campaign order, so the same campaign and seeds give the same summary
whatever the executor. A task that dies with its worker (a killed process, a lost Dask worker)
or raises outside the run's own error handling is retried once, then recorded as ``error``.
SUMO (libsumo) is one simulation per process, so parallel runs need processes, never threads.
"""

from __future__ import annotations

import multiprocessing
import re
import uuid
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path

from avtest.campaign.execute import CampaignRef, execute_run, run_record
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


def _lost(n: int, planned_run, reason: str) -> dict:
    return run_record(planned_run, "error", f"the run's worker failed twice: {reason}")


def run_all(
    executor: Executor,
    campaign: CampaignRef,
    planned: list,
    folder: Path,
    advance: Callable[[], None],
    run: Callable[[CampaignRef, object, int, Path], dict] = execute_run,
) -> list[dict]:
    """Every planned run's result, in campaign order; in this process each is ``run(campaign,
    planned_run, n, folder)``."""
    if executor.kind == "local":
        out = []
        for n in range(len(planned)):
            out.append(run(campaign, planned[n], n, folder))
            advance()
        return out
    if executor.kind == "pool":
        return _run_pool(executor.workers, campaign, planned, folder, advance)
    return _run_dask(executor, campaign, planned, folder, advance)


def _run_pool(workers, campaign, planned, folder, advance) -> list[dict]:
    results: dict[int, dict] = {}
    attempts = dict.fromkeys(range(len(planned)), 0)
    pending = list(range(len(planned)))
    # fork: the workers start with the modules loaded; safe because this process never runs a
    # simulation while a pool exists (the runs happen in the workers)
    context = multiprocessing.get_context("fork")
    while pending:
        size = min(workers, len(pending))  # never more processes than runs
        with ProcessPoolExecutor(max_workers=size, mp_context=context) as pool:
            futures = {
                pool.submit(execute_run, campaign, planned[n], n, str(folder)): n for n in pending
            }
            pending = []
            for fut in as_completed(futures):
                n = futures[fut]
                try:
                    results[n] = fut.result()
                    advance()
                except AvtestError:  # the user's error (a misbehaving policy): stop, as locally
                    for other in futures:
                        other.cancel()
                    raise
                except Exception as e:  # the worker died or the task broke outside the run
                    attempts[n] += 1
                    if attempts[n] >= 2:
                        results[n] = _lost(n, planned[n], _reason(e))
                        advance()
                    else:
                        pending.append(n)
                    if isinstance(e, BrokenProcessPool):
                        continue  # every unfinished future of this pool fails the same way
    return [results[n] for n in range(len(planned))]


def _reason(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    return f"{type(e).__name__}: {text[0]}" if text else type(e).__name__


def _run_dask(executor, campaign, planned, folder, advance) -> list[dict]:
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
            return _gather_dask(client, dask_completed, campaign, planned, folder, advance)
    finally:
        if cluster is not None:
            cluster.close()


def _gather_dask(client, dask_completed, campaign, planned, folder, advance) -> list[dict]:
    results: dict[int, dict] = {}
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
            results[n] = _lost(n, planned[n], _reason(e))
        advance()
    return [results[n] for n in range(len(planned))]
