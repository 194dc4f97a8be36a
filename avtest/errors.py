"""The error types every layer raises.

Every error a user can cause is an :class:`AvtestError`. The command line prints such an error as
one line ``error: …`` and exits with code 2; anything else escaping is a bug in avtest.
"""

from __future__ import annotations

from pathlib import Path


class AvtestError(Exception):
    """Base of every error a user can cause (bad input, impossible request)."""

    def one_line(self) -> str:
        """The message on a single line, as the CLI prints it after ``error:``."""
        return " ".join(str(self).split())


class SpecError(AvtestError):
    """A formula or specification is malformed or outside what avtest supports."""


class CampaignError(AvtestError):
    """A campaign file is invalid; names the file and, where known, the line."""

    def __init__(self, message: str, file: str | Path | None = None, line: int | None = None):
        self.file = None if file is None else str(file)
        self.line = line
        where = ""
        if self.file is not None:
            where = self.file if line is None else f"{self.file}:{line}"
            where += ": "
        super().__init__(where + message)


class SynthesisError(AvtestError):
    """Test synthesis could not produce a test environment."""


class Infeasible(SynthesisError):
    """No test environment exists for the request (the optimisation problem is infeasible)."""


class Inconsistent(SynthesisError):
    """The specifications contradict each other, so no test can be built from them."""


class SimulationError(AvtestError):
    """The simulator could not be started or a run could not be executed."""


class LogError(AvtestError):
    """A run log is missing, unreadable or not an avtest log."""


class TraceError(AvtestError):
    """A trace given to a monitor is malformed (wrong shape, missing variable values)."""
