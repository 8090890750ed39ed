"""Measurement files: read back what was written; every bad file is one line naming the file, line and column,
and `cdpm calibrate` exits 2 on it."""
from __future__ import annotations

import numpy as np
import pytest

from cdpm_plan.calibrate import read_measurements, write_measurements
from cdpm_plan.errors import InputError

from helpers import PROTO
from helpers.cli import invoke, one_error


@pytest.fixture(scope="module")
def good(tmp_path_factory, proto, rig):
    _, meas, _, _ = rig
    path = tmp_path_factory.mktemp("meas") / "meas.csv"
    write_measurements(path, proto, meas)
    return path, meas


def test_round_trip(proto, good):
    path, meas = good
    back = read_measurements(path, proto)
    assert back.labels == meas.labels
    np.testing.assert_allclose(back.position_m, meas.position_m, rtol=0, atol=1e-9)
    np.testing.assert_allclose(back.angle_rad, meas.angle_rad, rtol=0, atol=1e-9)
    np.testing.assert_allclose(back.length_cmd_m, meas.length_cmd_m, rtol=0, atol=1e-9)
    np.testing.assert_allclose(back.tension_N, meas.tension_N, rtol=0, atol=1e-4)
    assert back.lines[0] == 2 and len(back.sha256) == 64


def _edit(text: str, line: int, column: str, value: str) -> str:
    rows = [r.split(",") for r in text.splitlines()]
    j = rows[0].index(column)
    rows[line - 1][j] = value
    return "\n".join(",".join(r) for r in rows) + "\n"


def _drop(text: str, column: str) -> str:
    rows = [r.split(",") for r in text.splitlines()]
    j = rows[0].index(column)
    return "\n".join(",".join(r[:j] + r[j + 1:]) for r in rows) + "\n"


CASES = [
    ("unknown column", lambda t: t.replace("T_c3_N", "T_c9_N", 1), 1, "T_c9_N", "unknown column 'T_c9_N'"),
    ("missing column", lambda t: _drop(t, "Lcmd_c5_m"), 1, "Lcmd_c5_m", "missing column 'Lcmd_c5_m'"),
    ("missing angle", lambda t: _drop(t, "beta_rad"), 1, "beta_rad", "missing column 'beta_rad'"),
    ("not finite", lambda t: _edit(t, 5, "y_m", "nan"), 5, "y_m", "nan is not finite"),
    ("infinite", lambda t: _edit(t, 7, "T_c2_N", "inf"), 7, "T_c2_N", "inf is not finite"),
    ("not a number", lambda t: _edit(t, 3, "Lcmd_c1_m", "3.1m"), 3, "Lcmd_c1_m", "'3.1m' is not a number"),
    ("empty cell", lambda t: _edit(t, 4, "z_m", ""), 4, "z_m", "'' is not a number"),
    ("negative length", lambda t: _edit(t, 6, "Lcmd_c8_m", "-1"), 6, "Lcmd_c8_m", "must be positive"),
    ("duplicate label", lambda t: _edit(t, 9, "pose", "P1"), 9, "pose", "label 'P1' is used twice"),
]


@pytest.mark.parametrize("name, change, line, column, words", CASES, ids=[c[0] for c in CASES])
def test_bad_measurement_files(tmp_path, proto, good, name, change, line, column, words):
    path, _ = good
    bad = tmp_path / "bad.csv"
    bad.write_text(change(path.read_text()))
    with pytest.raises(InputError) as info:
        read_measurements(bad, proto)
    assert info.value.where == {"file": str(bad), "line": line, "column": column}
    res = invoke("calibrate", PROTO, bad, "-o", tmp_path / "out.yaml")
    one_error(res, str(bad), f"line {line}", column, words)
    assert not (tmp_path / "out.yaml").exists()


def test_short_row_empty_file_and_too_few_rows(tmp_path, proto, good):
    path, _ = good
    text = path.read_text().splitlines()
    short = tmp_path / "short.csv"
    short.write_text("\n".join(text[:3] + [text[3].rsplit(",", 1)[0]]) + "\n")
    one_error(invoke("calibrate", PROTO, short, "-o", tmp_path / "o.yaml"), str(short), "line 4", "fields")
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    one_error(invoke("calibrate", PROTO, empty, "-o", tmp_path / "o.yaml"), str(empty), "line 1", "no header")
    header_only = tmp_path / "header.csv"
    header_only.write_text(text[0] + "\n")
    one_error(invoke("calibrate", PROTO, header_only, "-o", tmp_path / "o.yaml"), "no measurement rows")
    few = tmp_path / "few.csv"
    few.write_text("\n".join(text[:3]) + "\n")
    one_error(invoke("calibrate", PROTO, few, "-o", tmp_path / "o.yaml"), str(few), "line 3",
              "2 rows for the fit", "34 parameters")
    # fewer parameters need fewer rows
    res = invoke("calibrate", PROTO, few, "-o", tmp_path / "o.yaml", "--fit", "density,modulus")
    assert res.exit_code == 0, res.output
    res = invoke("calibrate", PROTO, path, "-o", tmp_path / "o2.yaml", "--fit", "anchors,weight")
    assert res.exit_code == 2 and "'anchors,weight'" in res.output     # click's usage error
    one_error(invoke("calibrate", PROTO, path, "-o", tmp_path / "o.yaml"), "exists", "--force")
