"""The exceptions trajsim raises; the CLI catches `TrajsimError` and nothing else."""

from __future__ import annotations

from enum import IntEnum


class ExitCode(IntEnum):
    """What every `trajsim` verb returns to the shell; the only place these numbers are written."""

    OK = 0
    """It ran (a diverged planner is a result)."""
    FAILED = 1
    """A scenario expectation or a benchmark gate failed."""
    BAD_INPUT = 2
    """Bad input: one line on stderr, no traceback."""
    INTERRUPTED = 130
    """Interrupted (Ctrl-C, 128 + SIGINT); finished results are still written."""


class TrajsimError(Exception):
    """Root of every error trajsim reports to a user."""


class ScenarioError(TrajsimError):
    """A scenario file is malformed: names the file and the offending field."""

    def __init__(self, path: str, field: str | None, message: str) -> None:
        self.path = str(path)
        self.field = field
        self.message = message
        where = f"{self.path}: {field}" if field else self.path
        super().__init__(f"{where}: {message}")


class PlannerError(TrajsimError, ValueError):
    """A planner cannot be built or cannot produce a trajectory for its task: `trajsim.plan`'s
    error for every bad input. A `ValueError` too, as its planners' own refusals were before
    `plan` named them all this way, so that `except ValueError` still catches them."""


def one_line(text: str) -> str:
    """`text` with control characters escaped, so that an error message stays on one line.

    Keys and values come from the user's file: a key such as "a\\nb" would otherwise
    split the CLI's single error line in two.
    """
    return "".join(c if c.isprintable() else ascii(c)[1:-1] for c in text)
