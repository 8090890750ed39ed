"""Batches of single cables (``cdpm cable --cases``): read a cases CSV, check its columns, solve every row, write
every row back with its status.

Columnar throughout: pyarrow's CSV reader and writer, the checks vectorized over each column, one vectorized solve
per mode (given L or given Tx). A row that cannot be solved (bad values, no solution) is still written, with its
``status`` and a ``message``; only a file that cannot be read as a table at all is an InputError.

Conventions (docs/conventions.md): span = horizontal distance anchor-attachment (m, >= 0), dz = z_attachment -
z_anchor (m), forces on the platform (Tx >= 0 toward the anchor, Tz up), Tplat/Tanchor the tension magnitudes at the
platform and anchor ends, sag_m the largest vertical distance of the cable below its chord, strain the largest
strain T/EA along the cable (at the end with the larger tension).
"""
from __future__ import annotations

import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .cable import STATUS, get_model
from .conventions import STANDARD_GRAVITY
from .errors import InputError

INPUT_COLUMNS = ("span_m", "dz_m", "rho_kgpm", "E_Pa", "A_m2", "L_m", "Tx_N")
RESULT_COLUMNS = ("Tz_N", "Tplat_N", "Tanchor_N", "sag_m", "strain")
OUTPUT_COLUMNS = INPUT_COLUMNS + RESULT_COLUMNS + ("status", "message")
PULLEY_COLUMNS = ("R_m", "inlet")                  # optional batch columns: a swivel pulley at the anchor
PULLEY_OUTPUTS = ("wrap_rad", "ex_m", "ez_m")      # its wrap and exit point (the anchor at the origin)
# Rows are solved and marked, not refused, beyond this strain: no real cable material stays linear-elastic
# there (steel yields below 1 %, aramid and UHMWPE fibres break at 2 to 4 %); docs/cable-models.md.
ELASTIC_STRAIN_LIMIT = 0.10
INVALID = "invalid_input"
BEYOND_ELASTIC = "beyond_elastic_limit"
MAX_CASES_BYTES = 2 * 2**30           # a cases file of more bytes is refused before it is read

# column -> (allowed, what the message says); E_Pa may be inf (an inextensible cable), the others must be finite
_RULES = {"span_m": (lambda v: v >= 0, "must be >= 0"), "rho_kgpm": (lambda v: v >= 0, "must be >= 0"),
          "E_Pa": (lambda v: v > 0, "must be > 0"), "A_m2": (lambda v: v > 0, "must be > 0"),
          "L_m": (lambda v: v > 0, "must be > 0"), "Tx_N": (lambda v: v > 0, "must be > 0")}


def solve_cases(model_name: str, span_m, dz_m, w_Npm, ea_N, length_m, tx_N,
                gravity_mps2: float = STANDARD_GRAVITY, radius_m=None, sign=None) -> dict[str, np.ndarray]:
    """Solve cables given either L (where length_m is finite) or Tx (where tx_N is finite), 1-D arrays.

    Returns arrays L_m, Tx_N, Tz_N, Tplat_N, Tanchor_N, sag_m, strain (NaN where unsolved) and status (int8 codes).
    The model (a registered name) is taken at gravity_mps2 (m/s^2), as the planner takes it at the robot's g.
    radius_m, sign (1-D, optional): a swivel pulley at the anchor (radius 0: none; sign +1 inlet below, -1 above);
    then also wrap_rad, ex_m, ez_m (the exit point, anchor at the origin), L counts from the anchor and Tanchor is
    the tension at the exit point.
    """
    if radius_m is not None and np.any(np.asarray(radius_m, float) > 0):
        from .cli._cable_pulley import solve_pulley_cases

        out = solve_pulley_cases(model_name, span_m, dz_m, w_Npm, ea_N, length_m, tx_N, gravity_mps2, radius_m,
                                 sign)
        out["strain"] = _strain(out["Tplat_N"], out["Tanchor_N"], np.asarray(ea_N, dtype=float))
        return out
    model = get_model(model_name).with_gravity(gravity_mps2)
    span, dz, w, ea, length, tx = (np.asarray(v, dtype=float) for v in (span_m, dz_m, w_Npm, ea_N, length_m, tx_N))
    n = span.size
    out_l, out_tx, out_tz = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    status = np.zeros(n, dtype=np.int8)
    by_length = np.isfinite(length)
    if by_length.any():
        i = np.flatnonzero(by_length)
        t, z, s = model.tx_from_length(length[i], span[i], dz[i], w[i], ea[i])
        out_l[i], out_tx[i], out_tz[i], status[i] = length[i], t, z, s
    if (~by_length).any():
        i = np.flatnonzero(~by_length)
        state, s = model.tz_and_length_status(tx[i], span[i], dz[i], w[i], ea[i])
        out_l[i], out_tx[i], out_tz[i], status[i] = state.length_m, tx[i], state.tz_N, s
    ok = status == 0
    sag = np.full(n, np.nan)
    if ok.any():
        sag[ok] = model.sag_m(out_tx[ok], out_tz[ok], out_l[ok], span[ok], dz[ok], w[ok], ea[ok])
    bad = ~ok
    for a in (out_l, out_tx, out_tz):
        a[bad] = np.nan
    out_l[bad & by_length] = length[bad & by_length]
    out_tx[bad & ~by_length] = tx[bad & ~by_length]
    t_plat, t_anchor = np.hypot(out_tx, out_tz), np.hypot(out_tx, out_tz + w * out_l)
    return {"L_m": out_l, "Tx_N": out_tx, "Tz_N": out_tz, "Tplat_N": t_plat, "Tanchor_N": t_anchor, "sag_m": sag,
            "strain": _strain(t_plat, t_anchor, ea), "status": status}


def _strain(t_plat: np.ndarray, t_anchor: np.ndarray, ea: np.ndarray) -> np.ndarray:
    """The largest strain along a cable: its larger end tension over EA (0 for an inextensible cable)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.isinf(ea), 0.0, np.maximum(t_plat, t_anchor) / ea)


def check_values(cols: dict[str, np.ndarray], labels: dict[str, str] | None = None) -> dict[int, str]:
    """Vectorized checks of the input columns (NaN in L_m or Tx_N means "not given"): {row: message} for the
    invalid rows, naming the first column at fault as ``labels`` spells it (the rules are evaluated on whole
    columns; only the rows that fail one are visited)."""
    labels = labels or {}
    n = len(cols["span_m"])
    rules: list[tuple[np.ndarray, object]] = []          # (bad mask, message of row k), in the order reported
    for name in INPUT_COLUMNS:
        v = cols[name]
        label = labels.get(name, name)
        optional = name in ("L_m", "Tx_N")
        given = ~np.isnan(v) if optional else np.ones(n, bool)
        bad_number = np.zeros(n, bool) if optional else np.isnan(v)
        if name != "E_Pa":
            bad_number |= np.isinf(v)
        rules.append((given & bad_number, lambda k, v=v, label=label: f"{label} = {v[k]} is not a finite number"))
        allowed, what = _RULES.get(name, (None, ""))
        if allowed is not None:
            with np.errstate(invalid="ignore"):
                ok = allowed(v)
            rules.append((given & ~ok & ~bad_number,
                          lambda k, v=v, label=label, what=what: f"{label} = {v[k]:g} {what}"))
    l_name, t_name = labels.get("L_m", "L_m"), labels.get("Tx_N", "Tx_N")
    rules.append((np.isnan(cols["L_m"]) == np.isnan(cols["Tx_N"]),
                  lambda k: f"give exactly one of {l_name} and {t_name} (the other empty)"))
    any_bad = np.logical_or.reduce([m for m, _ in rules])
    out: dict[int, str] = {}
    for k in np.flatnonzero(any_bad).tolist():
        out[k] = next(text(k) for m, text in rules if m[k])
    return out


@dataclass
class BatchResult:
    """What a batch did: rows, solved rows, rows marked beyond the elastic limit, and the first failed row
    (index, line in the cases file, status token, message) if any."""

    rows: int
    solved: int
    beyond_elastic: int
    failed: int
    first_failure: tuple[int, int, str, str] | None


def _pa():
    import pyarrow as pa
    import pyarrow.csv as pacsv

    return pa, pacsv


def _data_line_numbers(raw_path: Path, n_rows: int) -> np.ndarray:
    """1-based line of each data row (blank lines are skipped by the reader); only called to name a failure."""
    with open(raw_path, "rb") as fh:
        lines = fh.read().split(b"\n")
    filled = np.flatnonzero([bool(ln.strip()) for ln in lines]) + 1
    out = filled[1:n_rows + 1]          # the first filled line is the header
    return out if out.size == n_rows else np.arange(2, n_rows + 2)


def read_cases(path: Path) -> tuple[dict[str, np.ndarray], dict[int, str], dict[str, object], list]:
    """Read a cases CSV into float columns (NaN where L_m or Tx_N is empty), {row: message} for the rows with
    a cell that is not a number, the numeric columns' text as written (pyarrow string arrays) and those of them
    with a cell that is not a number.
    InputError (file and line) for a file that is not such a table."""
    from .description.load import check_regular_file

    pa, pacsv = _pa()
    check_regular_file(path, MAX_CASES_BYTES, "cases file")
    where = {"file": str(path)}
    parse = pacsv.ParseOptions(newlines_in_values=False)
    try:
        header = pacsv.open_csv(path, read_options=pacsv.ReadOptions(block_size=1 << 16)).schema.names
    except pa.ArrowInvalid as err:
        text = str(err)
        if "Empty CSV file" in text:
            raise InputError(f"{path}: empty file, expected the header {','.join(INPUT_COLUMNS)}", **where) from err
        raise _table_error(path, text) from err
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(f"{path}: cannot read: {err}", **where) from err
    names = [h.strip() for h in header]
    pulleys = [c for c in PULLEY_COLUMNS if c in names]
    if sorted(names) != sorted(INPUT_COLUMNS + tuple(pulleys)) or len(pulleys) == 1:
        missing = [c for c in INPUT_COLUMNS + (PULLEY_COLUMNS if pulleys else ()) if c not in names]
        extra = [c for c in names if c not in INPUT_COLUMNS + PULLEY_COLUMNS]
        raise InputError(f"{path}:1: header must be {','.join(INPUT_COLUMNS)} (and optionally "
                         f"{','.join(PULLEY_COLUMNS)}) (missing: {', '.join(missing) or '-'};"
                         f" unknown: {', '.join(extra) or '-'})", **where, line=1)
    read = pacsv.ReadOptions(block_size=1 << 24, column_names=names, skip_rows=1)
    # every cell read as text once: the numbers are parsed by one vectorized cast per column, and the input
    # columns are written back as given (no float formatting of what the user wrote)
    as_text = pacsv.ConvertOptions(column_types={c: pa.string() for c in names}, strings_can_be_null=False)
    try:
        table = pacsv.read_csv(path, read_options=read, parse_options=parse, convert_options=as_text)
    except pa.ArrowInvalid as err:
        raise _table_error(path, str(err)) from err
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(f"{path}: cannot read: {err}", **where) from err
    msg: dict[int, str] = {}
    cols: dict[str, np.ndarray] = {}
    text: dict[str, object] = {}
    free_text: list = []        # the columns with a cell that is not a number (it may need quotes in CSV)
    for c in INPUT_COLUMNS + (("R_m",) if pulleys else ()):
        cols[c], text[c], numbers_only = _parse_numbers(c, table.column(c), msg)
        if not numbers_only:
            free_text.append(text[c])
    if pulleys:
        cols["inlet"] = np.asarray(pa.compute.utf8_trim_whitespace(table.column("inlet")).to_pylist(), dtype=object)
    return cols, msg, text, free_text


def _parse_numbers(name: str, column, msg: dict[int, str]) -> tuple[np.ndarray, object, bool]:
    """Float values (NaN where empty), the text of one column (stripped if some cell is not a number as written)
    and whether every cell is a number or empty; adds {row: message} for the cells that are not numbers (and for
    empty cells of a column that must be given)."""
    import pyarrow as pa
    import pyarrow.compute as pc

    empty = pc.equal(column, "")
    try:
        values = pc.cast(pc.if_else(empty, pa.scalar(None, pa.string()), column), pa.float64())
        plain = True
    except pa.ArrowInvalid:          # some cell is not a number as written: strip, then look cell by cell
        plain = False
        column = pc.utf8_trim_whitespace(column)
        empty = pc.equal(column, "")
        cells = column.to_pylist()
        out = np.full(len(cells), np.nan)
        for k, cell in enumerate(cells):
            if cell == "":
                continue
            try:
                out[k] = float(cell)
            except ValueError:
                msg.setdefault(k, f"{name} = {cell!r} is not a number")
    else:
        out = _floats(values)
    if name not in ("L_m", "Tx_N", "R_m"):
        if pc.any(empty).as_py():
            for k in np.flatnonzero(empty.to_numpy(zero_copy_only=False)).tolist():
                msg.setdefault(k, f"{name} is empty")
    return out, column, plain


def _floats(col) -> np.ndarray:
    return col.to_numpy(zero_copy_only=False).astype(float, copy=False)


def _arrow_message(text: str) -> str:
    return text.splitlines()[0].removeprefix("CSV parse error: ") if text else "unreadable"


def _table_error(path: Path, text: str) -> InputError:
    import re

    m = re.search(r"Expected (\d+) columns, got (\d+)", text)
    if m:
        line = _first_line_with_fields(path, int(m.group(2)))
        at = f":{line}" if line else ""
        return InputError(f"{path}{at}: expected {m.group(1)} fields, found {m.group(2)}", file=str(path),
                          **({"line": line} if line else {}))
    if "invalid UTF8" in text or "UTF-8" in text or "UTF8" in text:
        return InputError(f"{path}: cannot read: not UTF-8 text", file=str(path))
    return InputError(f"{path}: cannot read as CSV: {_arrow_message(text)}", file=str(path))


def _first_line_with_fields(path: Path, n_fields: int) -> int | None:
    """The first line of ``path`` with ``n_fields`` comma-separated fields (to name a malformed row)."""
    with open(path, "rb") as fh:
        for k, line in enumerate(fh, start=1):
            if line.strip() and line.count(b",") + 1 == n_fields:
                return k
    return None


def run_batch(cases: Path, output: Path | None, model: str = "exact",
              gravity_mps2: float = STANDARD_GRAVITY) -> BatchResult:
    """Solve every row of ``cases`` and write every row to ``output`` (atomically; None: standard output) with
    the columns OUTPUT_COLUMNS. Returns the counts; never raises for a row, only for a file that is not a table."""
    pa, _ = _pa()
    cols, msg, given_text, free_text = read_cases(cases)
    n = len(cols["span_m"])
    for k, text in check_values(cols).items():
        msg.setdefault(k, text)
    pulleys = "R_m" in cols
    radius = sign = None
    if pulleys:
        radius, sign, problems = _pulley_columns(cols["R_m"], cols["inlet"])
        for k, text in problems.items():
            msg.setdefault(k, text)
    tokens = [STATUS.get(c, ("failed", ""))[0] for c in range(max(STATUS) + 1)] + [INVALID, BEYOND_ELASTIC]
    texts = [STATUS.get(c, ("", "no solution"))[1] for c in range(max(STATUS) + 1)]
    invalid_code, beyond_code = len(tokens) - 2, len(tokens) - 1
    code = np.full(n, invalid_code, dtype=np.int8)
    valid = np.ones(n, bool)
    valid[list(msg)] = False
    res = {k: np.full(n, np.nan) for k in ("L_m", "Tx_N") + RESULT_COLUMNS + PULLEY_OUTPUTS}
    if valid.any():
        i = np.flatnonzero(valid)
        w = cols["rho_kgpm"][i] * gravity_mps2
        ea = cols["E_Pa"][i] * cols["A_m2"][i]
        got = solve_cases(model, cols["span_m"][i], cols["dz_m"][i], w, ea, cols["L_m"][i], cols["Tx_N"][i],
                          gravity_mps2, None if radius is None else radius[i], None if sign is None else sign[i])
        solved = got["status"] == 0
        for k in res:
            if k in got:
                res[k][i] = np.where(solved, got[k], np.nan)
            elif k in PULLEY_OUTPUTS:          # no row of this batch has a pulley
                res[k][i] = np.where(solved, 0.0, np.nan)
        code[i] = np.where(solved & (got["strain"] > ELASTIC_STRAIN_LIMIT), beyond_code, got["status"])
    # the input columns as the user wrote them; the solved L_m or Tx_N where it was not given; the results as
    # numbers (empty where not known); never a negative zero
    arrays, names = [], []
    for c in INPUT_COLUMNS + RESULT_COLUMNS + (("R_m", "inlet") + PULLEY_OUTPUTS if pulleys else ()):
        if c == "inlet":
            arrays.append(pa.array(cols["inlet"].astype(str)))
        elif c in given_text:
            arrays.append(_echo(given_text[c], cols[c], res.get(c) if c in ("L_m", "Tx_N") else None))
        else:
            v = res[c] + 0.0
            arrays.append(pa.array(v, mask=~np.isfinite(v)))
        names.append(c)
    arrays.append(pa.DictionaryArray.from_arrays(pa.array(code), pa.array(tokens)).cast(pa.string()))
    arrays.append(_messages(code, [None] + texts[1:] + [None, None], beyond_code, res["strain"], msg))
    quote = _needs_quotes(free_text + ([arrays[names.index("inlet")]] if pulleys else []),
                          list(msg.values()) + [t for t in texts if t])
    _write_table(pa.Table.from_arrays(arrays, names=names + ["status", "message"]), output, quote)
    counts = np.bincount(code, minlength=len(tokens))
    failed = n - int(counts[0]) - int(counts[beyond_code])
    first = None
    if failed:
        k = int(np.flatnonzero((code != 0) & (code != beyond_code))[0])
        first = (k, int(_data_line_numbers(cases, n)[k]), tokens[code[k]], msg.get(k) or texts[code[k]])
    return BatchResult(rows=n, solved=n - failed, beyond_elastic=int(counts[beyond_code]), failed=failed,
                       first_failure=first)


def _echo(text, values: np.ndarray, solved: np.ndarray | None):
    """One input column for the output: the text as given ("0" for a negative zero); where the value is not
    given (NaN) and ``solved`` is, the solved number."""
    import pyarrow as pa
    import pyarrow.compute as pc

    negative_zero = (values == 0) & np.signbit(values)
    if negative_zero.any():
        text = pc.if_else(pa.array(negative_zero), "0", text)
    if solved is None:
        return text
    missing = np.isnan(values)
    if not missing.any():
        return text
    filled = pc.cast(pa.array(solved + 0.0, mask=~np.isfinite(solved)), pa.string())
    return pc.if_else(pa.array(missing), filled, text)


def _messages(code: np.ndarray, by_code: list, beyond_code: int, strain: np.ndarray, msg: dict[int, str]):
    """The message column: the solver's text by status code, the strain (3 significant digits) of the rows
    beyond the elastic limit, the check's message of each invalid row; empty for a solved row."""
    import pyarrow as pa
    import pyarrow.compute as pc

    out = pa.DictionaryArray.from_arrays(pa.array(code), pa.array(by_code, type=pa.string())).cast(pa.string())
    beyond = code == beyond_code
    if beyond.any():
        rounded = pc.cast(pa.array(_three_digits(strain[beyond])), pa.string())
        text = pc.binary_join_element_wise("strain ", rounded, f" beyond the linear-elastic model's limit of "
                                           f"{ELASTIC_STRAIN_LIMIT:g}", "")
        out = pc.replace_with_mask(out, pa.array(beyond), text)
    if msg:
        given = np.full(len(code), None, dtype=object)
        given[np.fromiter(msg.keys(), dtype=np.int64, count=len(msg))] = list(msg.values())
        out = pc.coalesce(pa.array(given, type=pa.string()), out)
    return pc.if_else(pc.is_null(out), "", out)


def _three_digits(v: np.ndarray) -> np.ndarray:
    """``v`` (finite, > 0) rounded to 3 significant digits, as the double nearest that decimal (so that the
    shortest repr prints it: an integer divided or multiplied by an exact power of ten)."""
    exp = 2 - np.floor(np.log10(v)).astype(int)
    out = np.empty_like(v)
    pos = exp >= 0
    scale = 10.0 ** np.abs(exp)
    out[pos] = np.round(v[pos] * scale[pos]) / scale[pos]
    out[~pos] = np.round(v[~pos] / scale[~pos]) * scale[~pos]
    return out


def _pulley_columns(r: np.ndarray, inlet: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict[int, str]]:
    """(radius, sign, {row: message}) of the optional pulley columns: an empty R_m is no pulley; R_m > 0 and
    finite; inlet below (+1, the default), above (-1), or empty."""
    problems: dict[int, str] = {}
    given = ~np.isnan(r)
    bad_r = given & ~(np.isfinite(r) & (r > 0))
    for k in np.flatnonzero(bad_r).tolist():
        problems[k] = f"R_m = {r[k]:g} must be a positive finite number"
    known = np.isin(inlet, ["", "below", "above"])
    for k in np.flatnonzero(~known).tolist():
        problems.setdefault(k, f"inlet = {inlet[k]!r} is not one of below, above")
    for k in np.flatnonzero(~given & (inlet != "")).tolist():
        problems.setdefault(k, f"inlet = {inlet[k]!r} without R_m")
    radius = np.where(given & ~bad_r, r, 0.0)
    sign = np.where(inlet == "above", -1.0, 1.0)
    return radius, sign, problems


def _needs_quotes(columns: list, messages: list[str]) -> bool:
    """Whether a cell of the text ``columns`` (pyarrow) or one of ``messages`` holds a comma, quote or line break
    (then the CSV needs quotes; the echoed numbers, status tokens and most messages do not)."""
    import pyarrow.compute as pc

    special = (",", '"', "\r", "\n")
    return any(pc.any(pc.match_substring_regex(col, r'[,"\r\n]')).as_py() for col in columns) or \
        any(ch in m for m in messages for ch in special)


def _write_csv(table, fh, quote: bool) -> None:
    """``table`` as CSV to the binary file ``fh`` (one thread: formatting the floats in row slices on two threads
    cost 0.7 s more CPU per 10^6 rows on the shared machine and gained no wall time there; docs/performance.md)."""
    _, pacsv = _pa()
    pacsv.write_csv(table, fh, write_options=pacsv.WriteOptions(
        include_header=True, quoting_style="needed" if quote else "none", batch_size=1 << 16))


def _write_table(table, output: Path | None, quote: bool = True) -> None:
    """CSV of ``table`` to ``output`` (written to a temporary file beside it, then renamed) or to stdout; quoted
    text only when ``quote`` (some text cell needs it)."""
    if output is None:
        _write_csv(table, sys.stdout.buffer, quote)
        sys.stdout.buffer.flush()
        return
    output = Path(output)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{output.name}.tmp-", dir=output.parent or ".")
    except OSError as err:
        raise InputError(f"{output}: cannot write: {err.strerror or err}", file=str(output)) from err
    try:
        with os.fdopen(fd, "wb") as fh:
            _write_csv(table, fh, quote)
        os.replace(tmp, output)
    except OSError as err:
        raise InputError(f"{output}: cannot write: {err.strerror or err}", file=str(output)) from err
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
