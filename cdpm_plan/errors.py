"""The one exception hierarchy of cdpm; the CLI maps ``exit_code`` to the process status.

Every message is one line and says where: file, key path, sample, time or cable.
"""
from __future__ import annotations


class CdpmError(Exception):
    """Root of every error cdpm raises on purpose."""

    exit_code = 1

    def __init__(self, message: str, **where: object) -> None:
        super().__init__(message)
        self.message = message
        self.where = where
        self.problems = message.splitlines() or [message]

    def __str__(self) -> str:
        return self.message


class InputError(CdpmError):
    """Invalid input: a file, a key, a value or an option (exit status 2)."""

    exit_code = 2


class RobotFileError(InputError):
    """A robot description file is invalid."""


class TrajectoryFileError(InputError):
    """A trajectory file is invalid."""


class ValidationError(InputError):
    """Problems found in an input file; ``problems`` holds one line each."""

    def __init__(self, problems: list[str]) -> None:
        super().__init__("\n".join(problems))


class CableModelError(InputError):
    """A cable problem with no solution or bad parameters (names cable and sample)."""


class InfeasiblePlanError(CdpmError):
    """No feasible tensions or no admissible time law (exit status 3)."""

    exit_code = 3


class RigError(CdpmError):
    """A rig fault, a lost PLC or an aborted execution (exit status 4)."""

    exit_code = 4
