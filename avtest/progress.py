"""A progress bar on stderr for long work (synthesis loops, campaign runs, benchmarks).

Shared by every layer, like :mod:`avtest.errors`; it imports nothing from avtest.
"""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

__all__ = ["late_lines", "progress_bar"]


LINE_EVERY = 10.0  # seconds between plain progress lines
LATE_AFTER = 2.0  # seconds of work before per-step progress lines appear


def late_lines(after: float = LATE_AFTER):
    """A printer of progress lines on stderr that stays silent for quick work: lines are held
    until ``after`` seconds have passed since it was made, then printed (the held ones first)
    as they come. A problem solved in a second prints nothing; a long loop shows every step."""
    start = time.monotonic()
    held: list[str] = []

    def say(line: str) -> None:
        held.append(line)
        if time.monotonic() - start >= after:
            for text in held:
                print(text, file=sys.stderr, flush=True)
            held.clear()

    return say


@contextmanager
def progress_bar(description: str, total: int | None, lines: bool = False):
    """A progress bar on stderr; yields advance(n=1). Without a terminal the bar is hidden, and
    ``lines`` prints a plain line instead (``description: done/total, elapsed``), at most one
    per ``LINE_EVERY`` seconds and one at the end, for long work run from scripts or CI."""
    console = Console(file=sys.stderr)
    if lines and not console.is_terminal:
        start = time.monotonic()
        state = {"done": 0, "said": start}

        def say() -> None:
            of = f"/{total}" if total is not None else ""
            elapsed = time.monotonic() - start
            print(f"{description}: {state['done']}{of} done, {elapsed:.0f} s", file=sys.stderr)

        def advance(n: int = 1) -> None:
            state["done"] += n
            now = time.monotonic()
            if now - state["said"] >= LINE_EVERY or state["done"] == total:
                state["said"] = now
                say()

        yield advance
        return
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
        transient=True,
        disable=not console.is_terminal,
    ) as bar:
        task = bar.add_task(description, total=total)
        yield lambda n=1: bar.advance(task, n)
