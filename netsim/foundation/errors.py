"""Errors that reach the user as one clear message: bad input (exit code 2) and a run whose own
checks failed (exit code 1); never a traceback."""

from __future__ import annotations

from pathlib import Path


class InputError(Exception):
    """Bad input: names the file, the row or field, and what was expected.

    The CLI prints ``str(err)`` to stderr and exits with code 2; no traceback.
    """

    def __init__(self, message: str, *, file: str | Path | None = None,
                 where: str | None = None) -> None:
        self.file = str(file) if file is not None else None
        self.where = where
        self.detail = message
        parts = [p for p in (self.file, where) if p]
        super().__init__(": ".join(parts + [message]))


class RunCheckError(RuntimeError):
    """A run that failed its own checks: the CLI prints the message, writes no result and exits
    with code 1 (the input was acceptable, the result is not)."""


class EnergyBalanceError(RunCheckError):
    """A ledger that does not close: the run is an error, not a result."""


class ConvergenceError(RunCheckError):
    """A numerical solver that did not converge, with its diagnosis."""


class RunningTimeError(RunCheckError):
    """A running time asked for was missed by more than its tolerance."""
