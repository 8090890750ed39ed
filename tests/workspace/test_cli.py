"""`cdpm workspace` end to end: the outputs agree with each other, bad options give one line and exit 2."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from cdpm_plan.cli.main import cli
from cdpm_plan.workspace.output import read_vti

ROOT = Path(__file__).resolve().parents[2]
COGIRO = str(ROOT / "robots" / "cogiro_sim.yaml")
COLUMNS = ["x_m", "y_m", "z_m", "feasible", "stable", "margin_N", "kmin_Npm", "f1_hz"]


def invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def one_error(res, *words: str) -> str:
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


def read_csv(path: Path) -> dict[str, np.ndarray]:
    header = path.read_text().splitlines()[0].split(",")
    assert header == COLUMNS
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, j] for j, name in enumerate(header)}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ws") / "out"
    res = invoke("workspace", COGIRO, "--step", "1.0", "--region", "-7,7,-5,5,0.5,5.5", "--workers", "1",
                 "-o", out)
    assert res.exit_code == 0, res.output
    assert "not modelled" in res.output
    return out


def test_outputs_agree(run_dir):
    csv = read_csv(run_dir / "workspace.csv")
    summary = json.loads((run_dir / "workspace.json").read_text())
    grid = summary["grid"]
    n = int(np.prod(grid["shape"]))
    assert grid["points"] == n == csv["x_m"].size
    for v in csv.values():
        assert np.all(np.isfinite(v))
    # x fastest, then y, then z, on the stated lattice
    nx, ny, nz = grid["shape"]
    ix = np.rint((csv["x_m"] - grid["origin_m"][0]) / grid["step_m"]).astype(int)
    iz = np.rint((csv["z_m"] - grid["origin_m"][2]) / grid["step_m"]).astype(int)
    assert np.array_equal(ix, np.tile(np.arange(nx), ny * nz))
    assert np.array_equal(iz, np.repeat(np.arange(nz), nx * ny))
    feas, stab = csv["feasible"].astype(bool), csv["stable"].astype(bool)
    assert np.array_equal(feas, csv["margin_N"] >= -1e-6)
    assert not np.any(stab & ~feas)
    c = summary["counts"]
    assert c["feasible"] == feas.sum() and c["feasible_stable"] == (feas & stab).sum() and c["points"] == n
    assert 0 < c["feasible_stable"] < n
    assert summary["feasible_volume_m3"] == pytest.approx(c["feasible_stable"] * grid["step_m"] ** 3)
    assert np.all(csv["f1_hz"][stab] > 0) and np.all(csv["kmin_Npm"][stab] > 0)
    assert summary["margin_N_max"]["value"] == pytest.approx(csv["margin_N"][feas & stab].max(), rel=1e-8)
    assert summary["margin_optimality_gap_N_max"] < 1e-3
    for name in summary["figures"]:
        assert (run_dir / name).stat().st_size > 10_000
    # the VTK image holds the same fields on the same lattice
    vti = read_vti(run_dir / "workspace.vti")
    assert vti["origin"] == pytest.approx(grid["origin_m"]) and vti["spacing"] == pytest.approx([grid["step_m"]] * 3)
    assert vti["extent"] == [0, nx - 1, 0, ny - 1, 0, nz - 1]
    for name in ("feasible", "stable"):
        assert np.array_equal(vti[name], csv[name].astype(np.uint8))
    for name in ("margin_N", "kmin_Npm", "f1_hz"):
        np.testing.assert_allclose(vti[name], csv[name], rtol=1e-8, atol=1e-12)


def test_vti_is_well_formed_xml(run_dir):
    import xml.etree.ElementTree as ET

    raw = (run_dir / "workspace.vti").read_bytes()
    head, _, _ = raw.partition(b"<AppendedData")
    root = ET.fromstring(head + b"</VTKFile>")
    assert root.attrib["type"] == "ImageData"
    names = [e.attrib["Name"] for e in root.iter("DataArray")]
    assert names == ["feasible", "stable", "margin_N", "kmin_Npm", "f1_hz"]


def test_report_renders_a_workspace(run_dir):
    res = invoke("report", run_dir)
    assert res.exit_code == 0, res.output
    page = (run_dir / "report.html").read_text()
    assert "workspace" in page.lower() and "data:image/png;base64" in page
    assert "not modelled" in page


@pytest.mark.parametrize("args,words", [
    (["--step", "-0.5"], ["step", "positive"]),
    (["--step", "0"], ["step", "positive"]),
    (["--region", "-9,7,-5,5,0,5"], ["region", "outside the frame"]),
    (["--region", "1,2,3"], ["--region", "6"]),
    (["--region", "2,1,-5,5,0,5"], ["region", "xmax < xmin"]),
    (["--orientation", "0,0"], ["--orientation", "3"]),
    (["--step", "0.002"], ["GB", "free"]),
    (["--model", "nonsense"], ["nonsense"]),
    (["--workers", "0"], ["workers"]),
])
def test_bad_options(tmp_path, args, words):
    one_error(invoke("workspace", COGIRO, *args, "-o", tmp_path / "out"), *words)
    assert not (tmp_path / "out").exists()


def test_point_mass_orientation_is_refused(tmp_path):
    import yaml

    doc = yaml.safe_load((ROOT / "robots" / "cogiro_sim.yaml").read_text())
    doc["platform"] = {"type": "point", "mass": 50.0}
    for c in doc["cables"]:
        c["attachment"] = [0.0, 0.0, 0.0]
    (tmp_path / "p.yaml").write_text(yaml.safe_dump(doc))
    one_error(invoke("workspace", tmp_path / "p.yaml", "--orientation", "0.1,0,0", "-o", tmp_path / "out"),
              "point-mass", "orientation")
