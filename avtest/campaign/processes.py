"""Each run of a campaign in its own process, and a campaign that stops cleanly when
interrupted.

**Processes.** A run executes in a process forked from a fork server (a fresh interpreter that
has imported avtest, libsumo and the groundings once): a system under test that crashes its
process (a segfault, ``os._exit``) loses only its own run, which is recorded ``error`` with the
signal or exit code, and the next run gets a new process. The fork server never runs a
simulation or a solver, so a forked child starts from a clean state (a child forked from a
process that has used HiGHS's threads may hang in HiGHS). Each child works in the campaign's
folder and environment, ignores Ctrl-C (the campaign handles it) and is killed if the campaign's
processes die (Linux: ``PR_SET_PDEATHSIG``).

**Interrupts.** :func:`interruptible` turns the first SIGINT (Ctrl-C) or SIGTERM into
:class:`CampaignInterrupted`: the campaign stops scheduling, kills its running processes and
writes the finished runs; a second signal kills every child and exits at once (128 + signal).
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from multiprocessing.connection import wait
from pathlib import Path

from avtest.campaign.execute import CampaignRef, execute_run, run_record
from avtest.errors import AvtestError, SpecError
from avtest.sim.groundings import MODULES

__all__ = ["CampaignInterrupted", "interruptible", "run_in_processes", "kill_children"]

# imported once by the fork server, so that a run's process starts with them loaded (the SUMO
# groundings; highway-env's load on first use, as in any process). No plotting library: a run's
# process draws nothing (the report draws its figures as SVG), and Pacti loads only when a
# system file's compositions are not on disk yet (avtest.diagnostics.graph.compositions).
PRELOAD = (
    "avtest.campaign.execute",
    "avtest.sim.groundings",
    *MODULES["sumo"],
    "avtest.diagnostics.log_diagnosis",
    "libsumo",
)

_PR_SET_PDEATHSIG = 1
_LIVE: set = set()  # the run processes alive now (killed on a second interrupt)


class CampaignInterrupted(BaseException):
    """SIGINT or SIGTERM during a campaign; ``results``: the finished runs by index."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum
        self.results: dict[int, dict] = {}

    @property
    def name(self) -> str:
        """SIGINT or SIGTERM."""
        return signal.Signals(self.signum).name

    @property
    def exit_code(self) -> int:
        """The shell's convention: 128 + the signal (130 for Ctrl-C)."""
        return 128 + self.signum


def kill_children() -> None:
    """Kill every run process still alive (an interrupt, a usage error, the end)."""
    for process in list(_LIVE):
        with contextlib.suppress(Exception):
            process.kill()
    for process in list(_LIVE):
        with contextlib.suppress(Exception):
            process.join(5)
        _LIVE.discard(process)


@contextlib.contextmanager
def interruptible() -> Iterator[None]:
    """SIGINT and SIGTERM raise :class:`CampaignInterrupted` once; a second one kills every
    run process and exits at once. The previous handlers come back on exit."""
    signals = (signal.SIGINT, signal.SIGTERM)
    if multiprocessing.current_process().name != "MainProcess":
        yield  # only the campaign's main process handles the signals
        return
    try:
        previous = {s: signal.getsignal(s) for s in signals}
    except ValueError:  # not the main thread: signals cannot be handled here
        yield
        return

    def second(signum, frame) -> None:
        kill_children()
        print(f"\nerror: {signal.Signals(signum).name} again: stopped at once", file=sys.stderr)
        os._exit(128 + signum)

    def first(signum, frame) -> None:
        for s in signals:
            signal.signal(s, second)
        raise CampaignInterrupted(signum)

    for s in signals:
        signal.signal(s, first)
    try:
        yield
    finally:
        for s in signals:
            signal.signal(s, previous[s])


def _context():
    """Processes forked from a fork server (spawned where there is none, e.g. Windows)."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(list(PRELOAD))
        return context
    return multiprocessing.get_context("spawn")


def _die_with_parent() -> None:
    """Linux: this process is killed when the one that started it dies."""
    if not sys.platform.startswith("linux"):
        return
    with contextlib.suppress(Exception):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)


def _child(send, task: tuple, cwd: str, environ: dict) -> None:
    """A run's own process: its record, or the user's error, sent back to the campaign."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the campaign handles Ctrl-C
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if hasattr(signal, "pthread_sigmask"):  # a process spawned while _start held them back
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    _die_with_parent()
    os.chdir(cwd)
    os.environ.clear()
    os.environ.update(environ)
    campaign, planned_run, n, folder = task
    try:
        _tell(send, ("ok", execute_run(campaign, planned_run, n, folder)))
    except AvtestError as e:  # a misbehaving policy: the campaign stops, as a usage error
        _tell(send, ("usage", e.one_line()))
    except BaseException as e:  # broke outside the run's own error handling
        _tell(send, ("broken", reason_of(e)))
    finally:
        send.close()


def _tell(send, message: tuple) -> None:
    """Send a run's outcome to the campaign; nothing when the campaign has closed its end (it
    was interrupted and kept only its finished runs: nobody is listening, and a traceback on
    the shared stderr would come after the campaign's last line)."""
    with contextlib.suppress(BrokenPipeError):
        send.send(message)


def reason_of(e: BaseException) -> str:
    """An exception as one short line: its type and the first line of its message."""
    text = str(e).strip().splitlines()
    return f"{type(e).__name__}: {text[0]}" if text else type(e).__name__


def _died(process) -> str:
    code = process.exitcode
    if code is not None and code < 0:
        try:
            return f"its process was killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"its process was killed by signal {-code}"
    return f"its process exited with code {code} before the run finished"


def run_in_processes(
    workers: int,
    campaign: CampaignRef,
    planned: list,
    folder: Path,
    advance: Callable[[], None],
    results: dict[int, dict],
) -> None:
    """Every planned run in its own process, ``workers`` at a time, its record put in
    ``results`` (by index) as it finishes. A run whose process dies is ``error`` with what
    killed it; a user's error (a misbehaving policy) stops the campaign as a SpecError. On any
    exit (an interrupt too) every process still running is killed."""
    context = _context()
    if context.get_start_method() == "forkserver":  # started now, with no signal held back
        from multiprocessing import forkserver

        forkserver.ensure_running()
    pending = list(range(len(planned)))[::-1]
    running: dict[int, tuple] = {}
    where = (os.getcwd(), dict(os.environ))
    try:
        while pending or running:
            while pending and len(running) < workers:
                n = pending.pop()
                running[n] = _start(context, (campaign, planned[n], n, str(folder)), where)
            ready = wait(
                [c for _, c in running.values()] + [p.sentinel for p, _ in running.values()]
            )
            for n, (process, receive) in list(running.items()):
                if receive in ready or process.sentinel in ready:
                    del running[n]
                    results[n] = _collect(process, receive, planned[n])
                    advance()
    finally:
        kill_children()
        for _, receive in running.values():
            receive.close()


def _start(context, task: tuple, where: tuple) -> tuple:
    """A run's process, started and known to :func:`kill_children` before an interrupt can
    stop the campaign (SIGINT and SIGTERM wait until then: one that came while the fork
    server forked the process would otherwise leave it running, unknown)."""
    receive, send = context.Pipe(duplex=False)
    process = context.Process(target=_child, args=(send, task, *where), daemon=True)
    blocked = {signal.SIGINT, signal.SIGTERM}
    masked = threading.current_thread() is threading.main_thread() and hasattr(
        signal, "pthread_sigmask"
    )
    if masked:
        signal.pthread_sigmask(signal.SIG_BLOCK, blocked)
    try:
        process.start()
        _LIVE.add(process)
    finally:
        if masked:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, blocked)
    send.close()
    return process, receive


def _collect(process, receive, planned_run) -> dict:
    """The record of a finished run's process (``error`` if it died without one)."""
    try:
        kind, value = receive.recv() if receive.poll() else ("died", None)
    except EOFError:  # the process ended without a word
        kind, value = "died", None
    process.join()
    _LIVE.discard(process)
    if kind == "died":
        value = _died(process)
    receive.close()
    if kind == "usage":
        raise SpecError(value)
    if kind == "ok":
        return value
    return run_record(planned_run, "error", f"the run broke: {value}")
