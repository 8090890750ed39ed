"""The output writers of a plan folder, registered in `cdpm_plan.registry.WRITERS`.

A writer has a `name`, `always` (written on every plan: plan.mcap and plan.json, which `execute` and `report` read)
and `write(plan, folder, progress)`; the others are the table formats `cdpm plan --format` chooses between.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ..registry import WRITERS

Progress = Callable[[float], None]


@dataclass(frozen=True)
class TableWriter:
    """platform.<suffix> and cable_<name>.<suffix>, one table per file."""

    name: str
    description: str
    always: bool = False

    def write(self, plan, folder: Path, progress: Progress | None = None) -> list[Path]:
        from .tables import write_tables

        return write_tables(plan, folder, self.name, progress)


@dataclass(frozen=True)
class McapWriter:
    """plan.mcap: samples, scene, input files and provenance (what `cdpm execute` streams)."""

    name: str = "mcap"
    description: str = "plan.mcap (protobuf samples, Foxglove scene, attachments)"
    always: bool = True

    def write(self, plan, folder: Path, progress: Progress | None = None, *, robot_yaml: bytes = b"",
              trajectory_yaml: bytes = b"", scene_colour: str = "cable") -> list[Path]:
        from .mcap_log import write_plan_mcap

        path = Path(folder) / "plan.mcap"
        write_plan_mcap(plan, path, robot_yaml, trajectory_yaml, progress=progress, scene_colour=scene_colour)
        return [path]


@dataclass(frozen=True)
class SummaryWriter:
    """plan.json: the summary and provenance."""

    name: str = "json"
    description: str = "plan.json (summary, provenance, column units)"
    always: bool = True

    def write(self, plan, folder: Path, progress: Progress | None = None, *, summary: dict | None = None
              ) -> list[Path]:
        from .summary import write_summary

        path = Path(folder) / "plan.json"
        write_summary(plan, path, summary)
        return [path]


WRITERS.register(TableWriter("csv", "CSV tables (text, one header line; the default)"))
WRITERS.register(TableWriter("parquet", "Parquet tables (columnar, zstd; pandas/pyarrow/DuckDB read them)"))
WRITERS.register(McapWriter())
WRITERS.register(SummaryWriter())


def table_formats() -> tuple[str, ...]:
    """The names `--format` chooses from."""
    return tuple(name for name, w in WRITERS.items() if not w.always)
