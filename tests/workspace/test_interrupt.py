"""A real signal to a running `cdpm workspace` on its default local Dask cluster (worker processes): one line on
stderr, exit 128 + the signal, no result, no temporary folder, no worker process left running."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers.paths import COGIRO

pytestmark = pytest.mark.slow


def _defaults() -> None:
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, signal.SIG_DFL)


def _descendants(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        for task in Path(f"/proc/{p}/task").glob("*"):
            try:
                kids = [int(c) for c in (task / "children").read_text().split()]
            except OSError:
                continue
            out += kids
            todo += kids
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.parametrize("sig, to_group", [(signal.SIGINT, True), (signal.SIGTERM, False), (signal.SIGHUP, True),
                                           (signal.SIGTERM, True)])
def test_signal_during_a_local_cluster_run_leaves_nothing(tmp_path, sig, to_group):
    out = tmp_path / "o"
    # about 10^5 points over cogiro's frame on 2 workers: far longer than the time to the first written block
    proc = subprocess.Popen([sys.executable, "-m", "cdpm_plan", "workspace", str(COGIRO), "--workers", "2",
                             "--block-points", "256", "-o", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_defaults,
                            start_new_session=True, env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 180
        # running when the first blocks are in the temporary folder's CSV (the header is 49 bytes)
        while time.monotonic() < deadline and proc.poll() is None:
            tmps = list(tmp_path.glob(".o.tmp-*"))
            if tmps and (tmps[0] / "workspace.csv").exists() and (tmps[0] / "workspace.csv").stat().st_size > 1000:
                workers = _descendants(proc.pid)
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the workspace finished before the signal could be sent"
        assert len(workers) >= 2, workers
        if to_group:
            os.killpg(proc.pid, sig)
        else:
            proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 128 + sig, (proc.returncode, err)
    assert err.strip().splitlines() == [f"error: interrupted by {signal.Signals(sig).name}"], err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == []
    end = time.monotonic() + 30
    while any(_alive(w) for w in workers) and time.monotonic() < end:
        time.sleep(0.05)
    assert not any(_alive(w) for w in workers), "a worker process outlived the command"
