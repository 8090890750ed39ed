"""`cdpm cable --pulley-radius R --inlet below|above` and the batch columns R_m, inlet: the printed state against
the library's independent check (the free catenary from the printed exit point closes on the attachment, the
wheel's tangent there is the catenary's), exit codes 0/2/3, no tracebacks."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from helpers.cli import invoke, one_error

from cdpm_plan.cable import catenary

BASE = ["cable", "--span", "3", "--dz", "-2", "--rho", "0.067", "--E", "2e9", "--area", "2e-6"]
W, EA = 0.067 * 9.81, 2e9 * 2e-6


@pytest.mark.parametrize("inlet,sign", [("below", 1.0), ("above", -1.0)])
def test_single_pulley_closes_from_its_exit_point(inlet, sign):
    r = invoke(*BASE, "--tx", "200", "--pulley-radius", "0.05", "--inlet", inlet, "--json")
    assert r.exit_code == 0, r.output
    out = json.loads(r.output)
    assert out["R_m"] == 0.05 and out["inlet"] == inlet
    ex, ez, wrap = out["ex_m"], out["ez_m"], out["wrap_rad"]
    # E on the wheel (centre (R, 0)), and L = stretched wrap + free catenary from E
    np.testing.assert_allclose(np.hypot(ex - 0.05, ez), 0.05, rtol=1e-12)
    t_e = out["Tanchor_N"]
    free = out["L_m"] - 0.05 * wrap / (1 + t_e / EA)
    span, dz = catenary.end_position(200.0, out["Tz_N"], free, W, EA)
    np.testing.assert_allclose([span, dz], [3.0 - ex, -2.0 - ez], atol=1e-9)
    np.testing.assert_allclose(t_e, np.hypot(200.0, out["Tz_N"] + W * free), rtol=1e-12)
    # the departure angle below the horizontal gives the wrap: pi/2 + delta (below), pi/2 - delta (above)
    delta = np.arctan2(out["Tz_N"] + W * free, 200.0)
    np.testing.assert_allclose(wrap, np.pi / 2 + sign * delta, atol=1e-12)
    # by length: the same state back
    back = json.loads(invoke(*BASE, "--length", repr(out["L_m"]), "--pulley-radius", "0.05", "--inlet", inlet,
                             "--json").output)
    np.testing.assert_allclose(back["Tx_N"], 200.0, rtol=1e-9)


def test_pulley_bad_input_and_infeasible_exit_codes():
    one_error(invoke(*BASE, "--tx", "200", "--pulley-radius", "0"), "--pulley-radius", code=2)
    one_error(invoke(*BASE, "--tx", "200", "--pulley-radius", "nan"), "--pulley-radius", code=2)
    one_error(invoke(*BASE, "--tx", "200", "--inlet", "above"), "--inlet needs --pulley-radius", code=2)
    r = invoke(*BASE, "--tx", "200", "--pulley-radius", "0.05", "--inlet", "left")
    assert r.exit_code == 2 and "'left' is not one of 'below', 'above'" in r.output
    r = invoke("cable", "--span", "0.05", "--dz", "-2", "--rho", "0.067", "--E", "2e9", "--area", "2e-6", "--tx",
               "100", "--pulley-radius", "0.05")
    one_error(r, "exit point would lie beyond the attachment", code=3)


def test_batch_with_pulley_columns(tmp_path):
    cases = tmp_path / "cases.csv"
    cases.write_text("span_m,dz_m,rho_kgpm,E_Pa,A_m2,L_m,Tx_N,R_m,inlet\n"
                     "3,-2,0.067,2e9,2e-6,,200,0.05,below\n"
                     "3,-2,0.067,2e9,2e-6,,200,,\n"
                     "3,-2,0.067,2e9,2e-6,,200,0.05,above\n")
    out = tmp_path / "out.csv"
    r = invoke("cable", "--cases", cases, "-o", out)
    assert r.exit_code == 0, r.output
    rows = list(csv.DictReader(out.open()))
    assert [row["status"] for row in rows] == ["ok"] * 3
    single = json.loads(invoke(*BASE, "--tx", "200", "--pulley-radius", "0.05", "--json").output)
    assert float(rows[0]["L_m"]) == pytest.approx(single["L_m"], rel=1e-11)
    assert float(rows[0]["wrap_rad"]) == pytest.approx(single["wrap_rad"], rel=1e-11)
    plain = json.loads(invoke(*BASE, "--tx", "200", "--json").output)
    assert float(rows[1]["L_m"]) == pytest.approx(plain["L_m"], rel=1e-11)
    assert float(rows[1]["wrap_rad"]) == 0.0
    assert float(rows[2]["ez_m"]) < 0 < float(rows[0]["ez_m"])
    bad = tmp_path / "bad.csv"
    bad.write_text("span_m,dz_m,rho_kgpm,E_Pa,A_m2,L_m,Tx_N,R_m,inlet\n3,-2,0.067,2e9,2e-6,,200,-0.05,below\n")
    # a bad row is written with its status and message; the exit status says a row failed (issue 16 item 5)
    r = invoke("cable", "--cases", bad, "-o", out)
    assert r.exit_code == 3 and "Traceback" not in r.output
    assert "bad.csv: 1 of 1 cases failed (first: line 2: invalid_input: R_m = -0.05 must be a positive" in r.output
    assert [row["status"] for row in csv.DictReader(out.open())] == ["invalid_input"]
    half = tmp_path / "half.csv"
    half.write_text("span_m,dz_m,rho_kgpm,E_Pa,A_m2,L_m,Tx_N,R_m\n3,-2,0.067,2e9,2e-6,,200,0.05\n")
    one_error(invoke("cable", "--cases", half, "-o", out), "missing: inlet", code=2)
