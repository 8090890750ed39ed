"""The one exception hierarchy of cdpm; the CLI maps ``exit_code`` to the process status.

Every error carries a one-line ``message`` (what is wrong, naming parameters such as ``rate_hz``, never CLI flags)
and a structured ``where``: keywords drawn from ``WHERE_KEYS`` (file, key path, line and column, sample, time,
pose, cables, PLC, ...). ``cdpm_plan/cli/main.py`` is the one place that formats both into the ``error:`` line.
An error made of several problems (``ValidationError``) holds one ``Problem`` per line, each with its own where.
"""
from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field
from os import PathLike
from typing import Any, Iterator

# The structured location of an error, in the order the CLI prints them.
WHERE_KEYS = ("file", "line", "column", "key", "sample", "t_s", "pose", "cables", "cable", "plc", "state",
              "run_id")


def _clean_where(where: dict[str, Any]) -> dict[str, Any]:
    """where with ``path`` (the older spelling) as ``file`` and path-like values as strings."""
    out = dict(where)
    if "path" in out:
        out.setdefault("file", out.pop("path"))
    if isinstance(out.get("file"), PathLike):
        out["file"] = str(out["file"])
    return out


@dataclass(frozen=True)
class Problem:
    """One problem of an input: a one-line message and where it is (see ``WHERE_KEYS``)."""

    message: str
    where: dict[str, Any] = field(default_factory=dict)

    def __str__(self) -> str:
        return self.message


class CdpmError(Exception):
    """Root of every error cdpm raises on purpose."""

    exit_code = 1

    def __init__(self, message: str, **where: Any) -> None:
        super().__init__(message)
        self.message = message
        self.where = _clean_where(where)
        self.details: list[Problem] = [Problem(line, self.where) for line in (message.splitlines() or [message])]

    @property
    def problems(self) -> list[str]:
        """The message's lines (one per problem)."""
        return [p.message for p in self.details]

    def __str__(self) -> str:
        return self.message

    def add_where(self, **where: Any) -> "CdpmError":
        """Fill in where keys this error (and each of its problems) does not have yet; returns self."""
        extra = _clean_where(where)
        for k, v in extra.items():
            self.where.setdefault(k, v)
        self.details = [Problem(p.message, {**extra, **p.where}) for p in self.details]
        return self


@contextmanager
def located(**where: Any) -> Iterator[None]:
    """Within the block, a CdpmError without some of these where keys gets them (``with located(file=path):``)."""
    try:
        yield
    except CdpmError as err:
        raise err.add_where(**where)


class InputError(CdpmError):
    """Invalid input: a file, a key, a value or an option (exit status 2)."""

    exit_code = 2


class RobotFileError(InputError):
    """A robot description file is invalid."""


class TrajectoryFileError(InputError):
    """A trajectory file is invalid."""


class ValidationError(InputError):
    """Problems found in input files, one line each (``problems``), each with its own where (``details``);
    the error's own ``where`` is that of the first problem."""

    def __init__(self, problems: list[str | Problem]) -> None:
        details = [p if isinstance(p, Problem) else Problem(str(p)) for p in problems]
        super().__init__("\n".join(p.message for p in details), **(details[0].where if details else {}))
        self.details = [Problem(p.message, _clean_where(p.where)) for p in details]


class CableModelError(InputError):
    """A cable problem with no solution or bad parameters (names cable and sample)."""


class InfeasiblePlanError(CdpmError):
    """No feasible tensions or no admissible time law (exit status 3)."""

    exit_code = 3


class RigError(CdpmError):
    """A rig fault, a lost PLC or an aborted execution (exit status 4)."""

    exit_code = 4
