"""`cdpm cable` through click's CliRunner on the real group: outputs against the library's independent checks
(the end point of the printed state closes on the requested geometry), exit codes 0/2/3, no tracebacks."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from click.testing import CliRunner

from cdpm_plan.cable import catenary
from cdpm_plan.cli.main import cli

BASE = ["cable", "--span", "3", "--dz", "-2", "--rho", "0.067", "--E", "2e9", "--area", "2e-6"]
W, EA = 0.067 * 9.81, 2e9 * 2e-6


def run(args):
    result = CliRunner().invoke(cli, args)
    assert "Traceback" not in result.output
    return result


def test_single_tx_json_closes_geometry():
    r = run(BASE + ["--tx", "200", "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.output)
    assert out["status"] == "ok" and out["model"] == "exact"
    span, dz = catenary.end_position(out["Tx_N"], out["Tz_N"], out["L_m"], W, EA)
    np.testing.assert_allclose([span, dz], [3.0, -2.0], atol=1e-9)
    np.testing.assert_allclose(out["Tplat_N"], np.hypot(200.0, out["Tz_N"]), rtol=1e-12)
    np.testing.assert_allclose(out["Tanchor_N"], np.hypot(200.0, out["Tz_N"] + W * out["L_m"]), rtol=1e-12)
    assert 0 < out["sag_m"] < 0.01


def test_single_length_text_and_models():
    r = run(BASE + ["--length", "3.6"])
    assert r.exit_code == 0, r.output
    table = dict(line.split(None, 1) for line in r.output.strip().splitlines())
    tx, tz = float(table["Tx_N"]), float(table["Tz_N"])
    np.testing.assert_allclose(catenary.end_position(tx, tz, 3.6, W, EA), [3.0, -2.0], atol=1e-9)
    for model in ("paper", "parabolic", "straight"):
        r = run(BASE + ["--tx", "200", "--model", model, "--json"])
        assert r.exit_code == 0 and json.loads(r.output)["model"] == model


@pytest.mark.parametrize("args, code, text", [
    (["--tx", "nan"], 2, "--tx = nan is not a finite number"),
    (["--tx", "200", "--rho", "-1"], 2, "--rho = -1 must be >= 0"),
    (["--tx", "0"], 2, "--tx = 0 must be > 0"),
    (["--tx", "200", "--length", "3"], 2, "exactly one of --length and --tx"),
    ([], 2, "exactly one of --length and --tx"),
    (["--tx", "200", "--model", "irvine"], 2, "irvine"),
])
def test_single_bad_input_exit_2(args, code, text):
    r = run(BASE + args)
    assert r.exit_code == code, r.output
    assert text in r.output


def test_single_unreachable_exit_3():
    r = run(["cable", "--span", "3", "--dz", "-4", "--rho", "0.09", "--E", "inf", "--area", "4e-6",
             "--length", "4.9"])
    assert r.exit_code == 3
    assert "cannot reach its chord" in r.output


def _write(path, rows, header="span_m,dz_m,rho_kgpm,E_Pa,A_m2,L_m,Tx_N"):
    path.write_text(header + "\n" + "\n".join(rows) + "\n")


def _read(path):
    with path.open() as fh:
        return list(csv.DictReader(fh))


def test_batch_mixed_rows_exit_3_and_order(tmp_path):
    cases, out = tmp_path / "cases.csv", tmp_path / "out.csv"
    _write(cases, ["3,-2,0.067,2e9,2e-6,,200",
                   "3,-2,0.067,2e9,2e-6,3.6,",
                   "3,-4,0.09,inf,4e-6,4.9,",      # inextensible, shorter than its chord
                   "0,-3,0.09,3.5e9,4e-6,,50"])    # vertical: Tx is 0, not a free variable
    r = run(["cable", "--cases", str(cases), "-o", str(out)])
    assert r.exit_code == 3, r.output
    rows = _read(out)
    assert [row["status"] for row in rows] == ["ok", "ok", "unreachable", "vertical"]
    for row in rows[:2]:
        tx, tz, length = float(row["Tx_N"]), float(row["Tz_N"]), float(row["L_m"])
        np.testing.assert_allclose(catenary.end_position(tx, tz, length, W, EA), [3.0, -2.0], atol=1e-9)
    assert rows[0]["Tx_N"] == "200" and rows[1]["L_m"] == "3.6"  # inputs echoed as given
    assert rows[2]["Tx_N"] == "" and rows[2]["Tz_N"] == "" and rows[2]["L_m"] == "4.9"


def test_batch_all_ok_vectorized(tmp_path):
    rng = np.random.default_rng(3)
    n = 2000
    span, dz, tx = rng.uniform(0.5, 10, n), rng.uniform(-8, 8, n), rng.uniform(10, 2000, n)
    cases, out = tmp_path / "cases.csv", tmp_path / "out.csv"
    _write(cases, [f"{a},{b},0.09,3.5e9,4e-6,,{c}" for a, b, c in zip(span, dz, tx)])
    r = run(["cable", "--cases", str(cases), "-o", str(out), "--model", "exact"])
    assert r.exit_code == 0, r.output
    rows = _read(out)
    assert len(rows) == n and all(row["status"] in ("ok", "beyond_elastic_limit") for row in rows)
    got = np.array([[float(row[k]) for k in ("Tx_N", "Tz_N", "L_m", "Tplat_N", "Tanchor_N", "strain")]
                    for row in rows])
    s, z = catenary.end_position(got[:, 0], got[:, 1], got[:, 2], 0.09 * 9.81, 3.5e9 * 4e-6)
    np.testing.assert_allclose(s, span, atol=1e-9)
    np.testing.assert_allclose(z, dz, atol=1e-9)
    # strain: the larger end tension over EA; rows beyond 10 % are solved but marked
    np.testing.assert_allclose(got[:, 5], np.maximum(got[:, 3], got[:, 4]) / (3.5e9 * 4e-6), rtol=1e-9)
    marked = np.array([row["status"] == "beyond_elastic_limit" for row in rows])
    assert marked.any() and not marked.all()
    np.testing.assert_array_equal(marked, got[:, 5] > 0.1)


@pytest.mark.parametrize("rows, line, text", [
    (["3,-2,0.067,2e9,2e-6,3.6,200"], 2, "give exactly one of L_m and Tx_N"),
    (["3,-2,0.067,2e9,2e-6,,"], 2, "give exactly one of L_m and Tx_N"),
    (["3,-2,abc,2e9,2e-6,,200"], 2, "rho_kgpm = 'abc' is not a number"),
    (["3,-2,0.067,2e9,2e-6,,200", "3,-2,0.067,-2e9,2e-6,,200"], 3, "E_Pa = -2e+09 must be > 0"),
    (["nan,-2,0.067,2e9,2e-6,,200"], 2, "span_m = nan is not a finite number"),
    (["3,-2,0.067,2e9,2e-6,,200", "", "3,-2,0.067,2e9,2e-6,,0"], 4, "Tx_N = 0 must be > 0"),
])
def test_batch_bad_rows_are_written_with_their_message(tmp_path, rows, line, text):
    """A bad row does not stop the batch: every row is written, the bad ones with status invalid_input and a
    message; the exit status is 3 and the one error line names the file and the first bad row's line."""
    cases, out = tmp_path / "cases.csv", tmp_path / "out.csv"
    _write(cases, rows)
    r = run(["cable", "--cases", str(cases), "-o", str(out)])
    assert r.exit_code == 3, r.output
    err = [ln for ln in r.output.splitlines() if ln.startswith("error: ")]
    assert len(err) == 1 and f"{cases}:" in err[0] and f"line {line}: invalid_input: {text}" in err[0], r.output
    got = _read(out)
    assert len(got) == len([r for r in rows if r])
    bad = [g for g in got if g["status"] == "invalid_input"]
    assert len(bad) == 1 and bad[0]["message"].startswith(text) and bad[0]["Tz_N"] == ""
    assert all(g["status"] == "ok" and g["message"] == "" for g in got if g is not bad[0])


@pytest.mark.parametrize("rows, header, text", [
    (["3,-2,0.067,2e9,2e-6,,200"], "span_m,dz_m,rho,E_Pa,A_m2,L_m,Tx_N", ":1: header must be"),
    (["3,-2,0.067,2e9,2e-6,,200"], "span_m,dz_m,rho,E_Pa,A_m2,L_m,Tx_N", "missing: rho_kgpm"),
    (["3,-2,0.067,2e9,,200"], None, ":2: expected 7 fields, found 6"),
])
def test_batch_not_a_table_exit_2(tmp_path, rows, header, text):
    cases, out = tmp_path / "cases.csv", tmp_path / "out.csv"
    _write(cases, rows, header or "span_m,dz_m,rho_kgpm,E_Pa,A_m2,L_m,Tx_N")
    r = run(["cable", "--cases", str(cases), "-o", str(out)])
    assert r.exit_code == 2, r.output
    assert text in r.output
    assert not out.exists() and list(tmp_path.iterdir()) == [cases]


def test_batch_to_stdout(tmp_path):
    """No -o (or -o -): the results CSV on standard output, the summary on standard error."""
    cases = tmp_path / "cases.csv"
    _write(cases, ["3,-2,0.067,2e9,2e-6,,200", "3,-2,0.067,2e9,2e-6,3.6,"])
    for extra in ([], ["-o", "-"]):
        r = CliRunner().invoke(cli, ["cable", "--cases", str(cases), *extra])
        assert r.exit_code == 0, r.output
        rows = list(csv.DictReader(r.stdout.splitlines()))
        assert [row["status"] for row in rows] == ["ok", "ok"] and rows[1]["L_m"] == "3.6"
        assert "stdout: 2 rows, 2 solved" in r.stderr


def test_strain_beyond_the_elastic_limit_is_marked():
    """--length 5 on a 10.77 m chord: solved (Tx from Hooke's law at 115 % strain) but marked."""
    r = run(["cable", "--span", "10", "--dz", "-4", "--rho", "0.067", "--E", "2e9", "--area", "2e-6",
             "--length", "5", "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.output)
    assert out["status"] == "beyond_elastic_limit"
    assert out["strain"] == pytest.approx(max(out["Tplat_N"], out["Tanchor_N"]) / (2e9 * 2e-6), rel=1e-12)
    assert out["strain"] > 1.0
    ok = json.loads(run(BASE + ["--tx", "200", "--json"]).output)
    assert ok["status"] == "ok" and 0 < ok["strain"] < 0.1


def test_batch_usage_errors(tmp_path):
    cases = tmp_path / "cases.csv"
    _write(cases, ["3,-2,0.067,2e9,2e-6,,200"])
    assert run(["cable", "--cases", str(cases), "-o", str(tmp_path / "o.csv"), "--tx", "3"]).exit_code == 2
    assert run(["cable", "--cases", str(tmp_path / "missing.csv"), "-o", str(tmp_path / "o.csv")]).exit_code == 2


def test_batch_echoes_inputs_as_written_and_quotes_only_when_needed(tmp_path):
    """Input cells come back as the user wrote them (no float re-formatting; a negative zero as 0); the results
    are numbers; the CSV carries quotes only when some cell needs them (a message with a comma)."""
    cases, out = tmp_path / "cases.csv", tmp_path / "out.csv"
    _write(cases, ["3.000,-0.0,0.067,2e9,2E-6,,200", "3,-2,0.067,2e9,2e-6,+3.6,"])
    assert run(["cable", "--cases", str(cases), "-o", str(out)]).exit_code == 0
    text = out.read_text()
    assert '"' not in text.split("\n", 1)[1]          # (pyarrow quotes the header's names)
    rows = _read(out)
    assert [(r["span_m"], r["dz_m"], r["E_Pa"], r["A_m2"]) for r in rows] == [("3.000", "0", "2e9", "2E-6"),
                                                                             ("3", "-2", "2e9", "2e-6")]
    assert rows[1]["L_m"] == "+3.6" and 0 < float(rows[0]["L_m"]) < 3.0 and float(rows[1]["Tx_N"]) > 0
    _write(cases, ["3,-2,0.067,2e9,2e-6,,200", '3,-2,"1,5",2e9,2e-6,,200'])
    assert run(["cable", "--cases", str(cases), "-o", str(out)]).exit_code == 3
    rows = _read(out)
    assert rows[1]["rho_kgpm"] == "1,5" and rows[1]["message"] == "rho_kgpm = '1,5' is not a number"
    assert rows[0]["status"] == "ok" and float(rows[0]["Tz_N"]) > 0
