"""Where a campaign's runs execute: local processes (one after the other, or N at once) or a
Dask cluster.

Every run is one task: the planned run (its test structure, seed, system under test) is
executed into the shared results folder (:func:`avtest.campaign.execute.execute_run`). With
``--workers N`` each run has its own forked process, so a system under test that crashes it (a
segfault, ``os._exit``) loses only its own run, recorded ``error`` with what killed it, and an
interrupt stops every running process. (One run at a time runs in this process: a forked child
of a process that has used HiGHS's threads may hang in HiGHS, so the default executor does not
fork.) On Dask a task lost with its worker is retried once, then recorded
``error``. Results are put back in campaign order, so the same campaign and seeds give the same
summary whatever the executor. SUMO (libsumo) is one simulation per process, so parallel runs
need processes, never threads.
"""

from __future__ import annotations

import multiprocessing
import re
import signal
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import wait
from pathlib import Path

from avtest.campaign.execute import CampaignRef, execute_run, run_record
from avtest.errors import AvtestError, CampaignError, SpecError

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


def _child(send, campaign: CampaignRef, planned_run, n: int, folder: str) -> None:
    """A run's own process: its record, or the user's error, sent back to the campaign."""
    try:
        send.send(("ok", execute_run(campaign, planned_run, n, folder)))
    except AvtestError as e:  # a misbehaving policy: the campaign stops, as a usage error
        send.send(("usage", e.one_line()))
    except BaseException as e:  # broke outside the run's own error handling
        send.send(("broken", _reason(e)))
    finally:
        send.close()


def _died(process) -> str:
    code = process.exitcode
    if code is not None and code < 0:
        try:
            return f"its process was killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"its process was killed by signal {-code}"
    return f"its process exited with code {code} before the run finished"


def _run_pool(workers, campaign, planned, folder, advance) -> list[dict]:
    """Each run in its own forked process, ``workers`` at a time: a system under test that
    crashes its process (a segfault, ``os._exit``) loses only its own run, which is recorded
    ``error`` with the signal; on an interrupt every running process is stopped."""
    # fork: the processes start with the modules loaded; safe because this process never runs
    # a simulation itself while they run
    context = multiprocessing.get_context("fork")
    results: dict[int, dict] = {}
    pending = list(range(len(planned)))[::-1]
    running: dict[int, tuple] = {}
    try:
        while pending or running:
            while pending and len(running) < workers:
                n = pending.pop()
                receive, send = context.Pipe(duplex=False)
                process = context.Process(
                    target=_child, args=(send, campaign, planned[n], n, str(folder)), daemon=True
                )
                process.start()
                send.close()
                running[n] = (process, receive)
            ready = wait(
                [c for _, c in running.values()] + [p.sentinel for p, _ in running.values()]
            )
            for n, (process, receive) in list(running.items()):
                if receive not in ready and process.sentinel not in ready:
                    continue
                try:
                    kind, value = receive.recv() if receive.poll() else ("died", None)
                except EOFError:  # the process ended without a word
                    kind, value = "died", None
                process.join()
                if kind == "died":
                    value = _died(process)
                receive.close()
                del running[n]
                if kind == "usage":
                    raise SpecError(value)
                if kind == "ok":
                    results[n] = value
                else:
                    results[n] = run_record(planned[n], "error", f"the run broke: {value}")
                advance()
    finally:
        for process, receive in running.values():  # an interrupt or a usage error: stop them
            process.kill()
            process.join()
            receive.close()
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
