"""A real Dask cluster on 127.0.0.1 (a scheduler and two worker processes) computes the same workspace, byte for
byte, as this process alone and as the default local cluster."""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from cdpm_plan.cli.main import cli
from cdpm_plan.workspace.output import read_vti

ROOT = Path(__file__).resolve().parents[2]
COGIRO = str(ROOT / "robots" / "cogiro_sim.yaml")
ARGS = ["--step", "0.9", "--region", "-6,6,-4,4,0.5,5", "--block-points", "150"]
DASK = str(Path(sys.executable).with_name("dask"))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    deadline = time.monotonic() + 20
    for p in procs:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=10)


@pytest.mark.slow
def test_remote_cluster_gives_exactly_the_local_result(tmp_path):
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    common = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, cwd=str(tmp_path))
    procs = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], **common)]
    try:
        for i in range(2):
            procs.append(subprocess.Popen([DASK, "worker", address, "--nworkers", "1", "--nthreads", "1",
                                           "--host", "127.0.0.1", "--no-dashboard", "--name", f"w{i}"], **common))
        with Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
        runner = CliRunner()
        remote = runner.invoke(cli, ["workspace", COGIRO, *ARGS, "--scheduler", address, "-o",
                                     str(tmp_path / "remote")], catch_exceptions=False)
        assert remote.exit_code == 0, remote.output
    finally:
        _stop(procs)
    assert all(p.poll() is not None for p in procs)
    local = CliRunner().invoke(cli, ["workspace", COGIRO, *ARGS, "--workers", "1", "-o", str(tmp_path / "local")],
                               catch_exceptions=False)
    assert local.exit_code == 0, local.output
    a = (tmp_path / "remote" / "workspace.csv").read_bytes()
    assert a == (tmp_path / "local" / "workspace.csv").read_bytes()
    # the binary fields, bit for bit (every block runs single-threaded, wherever it runs)
    va, vb = read_vti(tmp_path / "remote" / "workspace.vti"), read_vti(tmp_path / "local" / "workspace.vti")
    for name in ("feasible", "stable", "margin_N", "kmin_Npm", "f1_hz"):
        assert va[name].tobytes() == vb[name].tobytes(), name
    assert (tmp_path / "remote" / "workspace.vti").read_bytes() == (tmp_path / "local" / "workspace.vti").read_bytes()
    assert len(a.splitlines()) > 500


@pytest.mark.slow
def test_default_local_cluster_gives_the_same_result(tmp_path):
    runner = CliRunner()
    for name, extra in (("cluster", ["--workers", "2"]), ("alone", ["--workers", "1"])):
        res = runner.invoke(cli, ["workspace", COGIRO, *ARGS, *extra, "-o", str(tmp_path / name)],
                            catch_exceptions=False)
        assert res.exit_code == 0, res.output
    for name in ("workspace.csv", "workspace.vti"):
        assert (tmp_path / "cluster" / name).read_bytes() == (tmp_path / "alone" / name).read_bytes()


def test_unreachable_scheduler_is_one_line(tmp_path):
    port = _free_port()
    res = CliRunner().invoke(cli, ["workspace", COGIRO, *ARGS, "--scheduler", f"tcp://127.0.0.1:{port}", "-o",
                                   str(tmp_path / "x")], catch_exceptions=False)
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and "scheduler" in lines[0], res.output
