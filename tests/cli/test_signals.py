"""Real signals to a running `cdpm plan` while it writes its outputs (parent and the forked plan.mcap writer):
one line on stderr, exit 128 + the signal, no result, no temporary folder, no child left running.

Each run is a fresh process started with the default signal handlers (a background job of a non-interactive
shell would otherwise inherit SIGINT ignored), in its own session, so that a signal can go to the whole process
group as a terminal's Ctrl-C or hang-up does.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from helpers.paths import COGIRO

pytestmark = pytest.mark.slow


def _defaults() -> None:
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, signal.SIG_DFL)


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.fixture(scope="module")
def long_path(tmp_path_factory) -> Path:
    """120,000 samples: more than the forked writer's threshold, and about a second of writing."""
    doc = {"name": "long", "generator": "quintic", "rate": 1000, "start": [0, 0, 1.5, 0, 0, 0],
           "waypoints": [{"pose": [2.0, 1.0, 1.5, 0, 0, 0], "duration": 60.0},
                         {"pose": [-2.0, -1.0, 1.8, 0, 0, 0], "duration": 60.0}]}
    path = tmp_path_factory.mktemp("sig") / "long.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize("sig, to_group", [(signal.SIGINT, True), (signal.SIGTERM, False), (signal.SIGHUP, True),
                                           (signal.SIGTERM, True)])
def test_signal_while_writing_leaves_nothing(tmp_path, long_path, sig, to_group):
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "cdpm_plan", "plan", str(COGIRO), str(long_path), "-o", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_defaults,
                            start_new_session=True)
    children: list[int] = []
    try:
        deadline = time.monotonic() + 120
        # writing has started when the forked writer runs inside the temporary folder
        while time.monotonic() < deadline and proc.poll() is None:
            tmps = list(tmp_path.glob(".o.tmp-*"))
            children = _children(proc.pid)
            if tmps and children and (tmps[0] / "platform.csv").exists():
                break
            time.sleep(0.005)
        assert proc.poll() is None, "the plan finished before the signal could be sent"
        assert children, "no forked writer seen"
        if to_group:
            os.killpg(proc.pid, sig)
        else:
            proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 128 + sig, (proc.returncode, err)
    lines = err.strip().splitlines()
    assert lines == [f"error: interrupted by {signal.Signals(sig).name}"], err
    assert "Traceback" not in err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == []
    end = time.monotonic() + 10
    while any(_alive(c) for c in children) and time.monotonic() < end:
        time.sleep(0.05)
    assert not any(_alive(c) for c in children), "the forked writer outlived its parent"
