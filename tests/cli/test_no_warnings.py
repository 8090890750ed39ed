"""Issue 16 item 26: no warning reaches stderr from the main commands. Each runs as a real `cdpm` process with
RuntimeWarning turned into an error (numpy's overflow/invalid warnings would end the run with a traceback) and every
other warning shown (PYTHONWARNINGS=default), and its stderr must not mention a warning."""
from __future__ import annotations

import pytest

from helpers import COGIRO, HOP, PROTO, ROOT
from helpers.cli import assert_no_traceback, run_cdpm

pytestmark = pytest.mark.slow

WARNINGS_AS_ERRORS = {"PYTHONWARNINGS": "error::RuntimeWarning,default", "OPENBLAS_NUM_THREADS": "1"}


def clean(*args, cwd, code: int = 0, memory_mb: int = 4000):
    res = run_cdpm(*args, cwd=cwd, timeout_s=300, memory_mb=memory_mb, env=WARNINGS_AS_ERRORS)
    assert not res.timed_out, f"{args}: timed out"
    assert_no_traceback(res.output)
    assert res.code == code, f"{args}: exit {res.code}\n{res.output[-3000:]}"
    assert "Warning" not in res.stderr and "warn" not in res.stderr.lower(), f"{args}:\n{res.stderr[-3000:]}"
    return res


def test_the_main_commands_print_no_warning(tmp_path):
    clean("validate", PROTO, HOP, cwd=tmp_path)
    clean("cable", "--span", "3", "--dz", "-2", "--rho", "0.09", "--E", "3.5e9", "--area", "4e-6", "--tx", "200",
          cwd=tmp_path)
    clean("cable", "--cases", ROOT / "examples" / "cable_cases.csv", "-o", tmp_path / "r.csv", cwd=tmp_path)
    out = tmp_path / "hop"
    clean("plan", PROTO, HOP, "-o", out, cwd=tmp_path)
    clean("report", out, cwd=tmp_path)
    clean("execute", out / "plan.mcap", "--virtual-time", "--watchdog-ms", "800", "--buffer-s", "0.5",
          cwd=tmp_path)
    clean("report", out, cwd=tmp_path)                     # now with the execution section
    sim = tmp_path / "sim"
    clean("plan", COGIRO, ROOT / "trajectories" / "paper_sim.yaml", "-o", sim, "--rate", "20", "--dynamic",
          cwd=tmp_path)
    clean("report", sim, cwd=tmp_path)


@pytest.mark.parametrize("workers", ["1", "2"])
def test_workspace_on_a_small_grid_prints_no_warning(tmp_path, workers):
    """In this process (1) and on a local Dask cluster of 2 processes (its HTTP server on a free loopback port:
    no 'port 8787 is already in use' when another cluster runs on the machine)."""
    import socket

    holder = socket.socket()
    try:
        holder.bind(("127.0.0.1", 8787))              # as if another engineer's cluster held the default port
        holder.listen()
    except OSError:
        pass                                          # already held by someone: the same condition
    try:
        out = tmp_path / "ws"
        clean("workspace", COGIRO, "--step", "0.5", "--region=-3,3,-3,3,0.5,4", "--workers", workers, "-o", out,
              cwd=tmp_path)
        clean("report", out, cwd=tmp_path)
    finally:
        holder.close()


def test_calibrate_prints_no_warning(tmp_path):
    from cdpm_plan.calibrate import synthetic as S
    from cdpm_plan.calibrate import write_measurements
    from cdpm_plan.description import load_robot

    nominal = load_robot(PROTO)
    truth = S.true_values(nominal, S.Perturbation(anchor_m=0.01, offset_m=0.01, density_factor=1.05,
                                                  modulus_factor=0.9), seed=1)
    poses, labels = S.rig_poses(nominal, 12, seed=2, angle_rad=0.1)
    meas, _ = S.measure(nominal, truth, poses, sigma_pos_m=5e-5, sigma_rot_rad=1e-4, sigma_force_N=1.0,
                        labels=labels, seed=3)
    data = tmp_path / "measurements.csv"
    write_measurements(data, nominal, meas)
    clean("calibrate", PROTO, data, "-o", tmp_path / "cal.yaml", "--holdout", "4", "--report", tmp_path / "rep",
          cwd=tmp_path)
