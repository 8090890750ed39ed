"""Per-sample tables: platform and cable_<name> (columns named with their units), as CSV or Parquet.

Headers, column order, resolution and which columns a table has all come from cdpm_plan.schema. Values are
written at their stored resolution (the plan given is `schema.quantize`d by the caller) with pyarrow's columnar
writers: a NaN (a value not computed, such as err_mm on samples not verified) is an empty CSV field (a null in
Parquet), -0 is written 0, and every number is the shortest text that reads back as the same double.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import InputError
from ..result import Plan
from ..schema import TIME, Field, table_fields

CSV_BLOCK = 65_536   # rows written at a time (the progress bar moves; memory stays bounded)


def _present(plan: Plan, f: Field, cable_index: int | None) -> bool:
    if f.name is not None and getattr(plan, f.name) is None:
        return False
    return not (f.winch_only and plan.robot.cables[cable_index].winch is None)


def table_columns(plan: Plan, table: str, cable_index: int | None = None) -> list[tuple[str, np.ndarray]]:
    """(column name, values) of one table, in schema order: the columns this plan has."""
    out = []
    for f in table_fields(table):
        if not _present(plan, f, cable_index):
            continue
        values = f.derive(plan) if f.name is None else getattr(plan, f.name)
        if f.table == "cable" and f is not TIME:
            values = values[:, cable_index]
        values = np.asarray(values).reshape(plan.n_samples, f.width)
        out += [(c, values[:, k]) for k, c in enumerate(f.columns)]
    return out


def table_names(plan: Plan) -> list[tuple[str, str, int | None]]:
    """(file stem, table, cable index) of every table: platform, then cable_<name> in cable order."""
    return [("platform", "platform", None)] + [(f"cable_{c.name}", "cable", i) for i, c in enumerate(plan.robot.cables)]


def _arrow_table(columns: list[tuple[str, np.ndarray]], rows: slice):
    import pyarrow as pa

    arrays = []
    for _, v in columns:
        v = v[rows]
        if v.dtype.kind == "f":
            bad = ~np.isfinite(v)
            arrays.append(pa.array(v, mask=bad) if bad.any() else pa.array(v))
        else:
            arrays.append(pa.array(v))
    return pa.Table.from_arrays(arrays, names=[c for c, _ in columns])


def write_csv(path: Path, columns: list[tuple[str, np.ndarray]], progress: Callable[[int], None] | None = None
              ) -> None:
    """One CSV table: a header line, then rows (pyarrow's writer, in blocks of CSV_BLOCK rows)."""
    import pyarrow.csv as pcsv

    n = columns[0][1].shape[0]
    options = pcsv.WriteOptions(include_header=False, quoting_style="none")
    with open(path, "wb") as fp:
        fp.write((",".join(c for c, _ in columns) + "\n").encode())
        for start in range(0, n, CSV_BLOCK):
            rows = slice(start, min(n, start + CSV_BLOCK))
            pcsv.write_csv(_arrow_table(columns, rows), fp, options)
            if progress is not None:
                progress(rows.stop - rows.start)


def write_parquet(path: Path, columns: list[tuple[str, np.ndarray]], progress: Callable[[int], None] | None = None
                  ) -> None:
    """One Parquet table (zstd level 1, no dictionary encoding: the values are nearly all distinct, and trying
    a dictionary per column made writing 6x slower)."""
    import pyarrow.parquet as pq

    n = columns[0][1].shape[0]
    table = _arrow_table(columns, slice(0, n))
    with pq.ParquetWriter(path, table.schema, compression="zstd", compression_level=1, use_dictionary=False) as w:
        for start in range(0, n, CSV_BLOCK):
            w.write_table(table.slice(start, CSV_BLOCK))
            if progress is not None:
                progress(min(CSV_BLOCK, n - start))
        if n == 0:
            w.write_table(table)


WRITE = {"csv": write_csv, "parquet": write_parquet}


def write_tables(plan: Plan, folder: Path, fmt: str = "csv",
                 progress: Callable[[float], None] | None = None) -> list[Path]:
    """Every table of the plan into folder as <stem>.<fmt>; returns the paths. progress(fraction of rows)."""
    tables = table_names(plan)
    total = max(1, plan.n_samples * len(tables))
    done = [0]

    def tick(rows: int) -> None:
        done[0] += rows
        if progress is not None:
            progress(done[0] / total)

    paths = []
    for stem, table, i in tables:
        p = Path(folder) / f"{stem}.{fmt}"
        WRITE[fmt](p, table_columns(plan, table, i), tick)
        paths.append(p)
    return paths


def write_platform_table(plan: Plan, path: Path) -> None:
    """platform.csv (see docs/outputs.md)."""
    write_csv(Path(path), table_columns(plan, "platform"))


def write_cable_tables(plan: Plan, folder: Path) -> list[Path]:
    """cable_<name>.csv for every cable; returns the paths written."""
    paths = []
    for stem, table, i in table_names(plan)[1:]:
        paths.append(Path(folder) / f"{stem}.csv")
        write_csv(paths[-1], table_columns(plan, table, i))
    return paths


def read_table(path: Path, required: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """Read one table back (CSV or, by its suffix, Parquet): column name -> array (empty fields become NaN;
    integer columns of the schema stay int64).

    InputError naming the file (and the row and column pyarrow names) when a `required` column is missing or the
    table is malformed: not text, a value that is not a number, a row of another width.
    """
    import pyarrow as pa

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file", file=str(path))
    try:
        if path.suffix == ".parquet":
            import pyarrow.parquet as pq

            table = pq.read_table(path)
        else:
            table = _read_csv(path)
    except (pa.ArrowException, OSError, ValueError) as err:
        detail = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise InputError(f"{path}: unreadable table ({detail})", file=str(path)) from err
    names = list(table.column_names)
    missing = [w for w in required if w not in names]
    if missing:
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}", file=str(path), column=missing[0])
    out = {}
    for name in names:
        col = table.column(name)
        try:
            if pa.types.is_integer(col.type) and col.null_count == 0:
                out[name] = col.to_numpy().astype(np.int64)
            else:
                out[name] = col.cast(pa.float64()).to_numpy(zero_copy_only=False).astype(float)
        except (pa.ArrowException, ValueError) as err:
            raise InputError(f"{path}: column {name} is not numeric ({err})", file=str(path), column=name) from err
    return out


def _integer_columns() -> set[str]:
    return {c for t in ("platform", "cable") for f in table_fields(t) if f.dtype == "i8" for c in f.columns}


def _read_csv(path: Path):
    import pyarrow as pa
    import pyarrow.csv as pcsv

    with open(path, "rb") as fp:
        first = fp.readline()
    try:
        header = first.decode("utf-8").strip().split(",")
    except UnicodeDecodeError as err:
        raise InputError(f"{path}: line 1: not UTF-8 text", file=str(path), line=1) from err
    ints = _integer_columns()
    types = {c: (pa.int64() if c in ints else pa.float64()) for c in header if c}
    return pcsv.read_csv(path, read_options=pcsv.ReadOptions(use_threads=True),
                         convert_options=pcsv.ConvertOptions(column_types=types, strings_can_be_null=True))


def find_tables(folder: Path, robot) -> list[Path] | None:
    """The table files of a plan folder (CSV, else Parquet), platform first; None when some are missing."""
    stems = ["platform"] + [f"cable_{c.name}" for c in robot.cables]
    for fmt in ("csv", "parquet"):
        paths = [Path(folder) / f"{s}.{fmt}" for s in stems]
        if all(p.is_file() for p in paths):
            return paths
    return None


def read_plan_tables(folder: Path, head) -> Plan | None:
    """The Plan of a plan folder from its tables (head: the PlanHeader of its plan.mcap); None when a table is
    missing. Every column of the schema that the tables hold is read; what they do not hold is derived or filled
    (`Field.fill` for cables without a winch). InputError naming the file for a malformed table."""
    from .fields import check_shapes, plan_from_fields

    robot = head.robot
    paths = find_tables(folder, robot)
    if paths is None:
        return None
    fields = [f for f in table_fields("platform") if f.name is not None]
    plat = read_table(paths[0], tuple(c for f in fields if not f.optional for c in f.columns))
    n_s = plat["t_s"].shape[0]
    if n_s == 0:
        raise InputError(f"{paths[0]}: no samples (a header without rows)", file=str(paths[0]), line=2)
    _check_finite(paths[0], plat, fields)
    arrays: dict[str, np.ndarray | None] = {}
    for f in fields:
        if all(c in plat for c in f.columns):
            v = np.column_stack([plat[c] for c in f.columns])
            arrays[f.name] = v[:, 0] if f.width == 1 else v
        elif not f.optional:
            raise InputError(f"{paths[0]}: missing column(s) {', '.join(f.columns)}", file=str(paths[0]))
    cable_fields = [f for f in table_fields("cable") if f.name is not None and f is not TIME
                    and (f.derive is None or f.in_mcap)]   # what plan.mcap stores, the tables store too
    n = robot.n_cables
    tables = []
    for cable, path in zip(robot.cables, paths[1:]):
        wanted = [c for f in cable_fields if not f.optional and not (f.winch_only and cable.winch is None)
                  for c in f.columns]
        cols = read_table(path, ("t_s", *wanted))
        _check_finite(path, cols, [f for f in cable_fields if not (f.winch_only and cable.winch is None)])
        if cols["t_s"].shape != plat["t_s"].shape or not np.array_equal(cols["t_s"], plat["t_s"]):
            raise InputError(f"{path}: its time base differs from {paths[0].name}'s", file=str(path), column="t_s")
        tables.append(cols)
    for f in cable_fields:
        values = np.full(f.shape(n_s, n), f.fill, dtype=np.int64 if f.dtype == "i8" else float)
        found = False
        for i, (cable, cols) in enumerate(zip(robot.cables, tables)):
            if (f.winch_only and cable.winch is None) or not all(c in cols for c in f.columns):
                continue
            v = np.column_stack([cols[c] for c in f.columns])
            values[:, i] = (v[:, 0] if f.width == 1 else v).astype(values.dtype)
            found = True
        arrays[f.name] = values if found or not f.optional else None
    arrays = {k: v for k, v in arrays.items() if v is not None}
    check_shapes(paths[0], arrays, n_s, n)
    return plan_from_fields(head, arrays)


def _check_finite(path: Path, cols: dict[str, np.ndarray], fields) -> None:
    """InputError naming the line and column of the first empty or non-finite value of a column that must have
    one at every sample (the schema's fields that are not nullable)."""
    for f in fields:
        if f.nullable:
            continue
        for c in f.columns:
            if c in cols:
                bad = np.flatnonzero(~np.isfinite(cols[c]))
                if bad.size:
                    line = int(bad[0]) + 2
                    raise InputError(f"{path}: line {line}: {c} is empty or not finite"
                                     + (f" ({bad.size} rows)" if bad.size > 1 else ""),
                                     file=str(path), line=line, column=c)
