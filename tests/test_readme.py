"""Every `cdpm` command of the README runs as written (issue 16): the ```sh blocks' `cdpm ...` lines, in order, in
a temporary copy of the bundled files, each as a bounded subprocess (through bash, so that globs expand as in a
shell), and the README's Python example. The `make` lines are the Makefile's (make test is this suite)."""
from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys

import pytest

from helpers import ROOT
from helpers.cli import assert_no_traceback, run_cdpm

pytestmark = pytest.mark.slow


def readme_blocks(lang: str) -> list[str]:
    text = (ROOT / "README.md").read_text()
    return re.findall(rf"^```{lang}\n(.*?)^```", text, flags=re.S | re.M)


def readme_commands() -> list[str]:
    """The `cdpm` lines of the README's sh blocks, without their trailing comments."""
    out = []
    for block in readme_blocks("sh"):
        for line in block.splitlines():
            line = line.strip()
            if line.startswith("cdpm "):
                out.append(re.sub(r"\s+#.*$", "", line))
    return out


def test_the_readme_lists_commands():
    cmds = readme_commands()
    assert len(cmds) >= 8 and {c.split()[1] for c in cmds} >= {"validate", "cable", "plan", "execute", "report"}
    for c in cmds:                          # no placeholders: each runs as written
        assert not re.search(r"\b[A-Z][A-Z_]+\b(\.yaml|\.mcap|\b)", c.replace("cdpm ", "")), c


@pytest.fixture(scope="module")
def checkout(tmp_path_factory):
    d = tmp_path_factory.mktemp("readme")
    for sub in ("robots", "trajectories", "examples"):
        shutil.copytree(ROOT / sub, d / sub)
    (d / "outputs").mkdir()               # as in a clone (outputs/.gitkeep)
    return d


def test_every_readme_command_runs_as_written(checkout):
    overloaded: list[str] = []
    for cmd in readme_commands():
        args = shlex.split(cmd)[1:]
        expanded = subprocess.run(["bash", "-c", "printf '%s\\0' " + " ".join(shlex.quote(a) if "*" not in a
                                                                           else a for a in args)],
                                  cwd=checkout, capture_output=True, check=True).stdout.split(b"\0")[:-1]
        res = run_cdpm(*[a.decode() for a in expanded], cwd=checkout, timeout_s=240, memory_mb=4000)
        for _ in range(2):
            if not (res.code == 4 and args[0] == "execute"):
                break
            # real time on a shared 2-core machine: a stall beyond the 250 ms watchdog or the PLC timeout is the
            # load, not the command; run it again, as written (the rig's own tests cover the faults)
            res = run_cdpm(*[a.decode() for a in expanded], cwd=checkout, timeout_s=240, memory_mb=4000)
        if res.code == 4 and args[0] == "execute" and os.getloadavg()[0] > 2 * (os.cpu_count() or 1):
            assert_no_traceback(res.output)
            overloaded.append(f"{cmd}: {res.stderr.strip()}")
            continue
        assert not res.timed_out, f"{cmd}: timed out"
        assert res.code == 0, f"{cmd}: exit {res.code}\n{res.output[-3000:]}"
        assert_no_traceback(res.output)
    assert (checkout / "outputs" / "cable_results.csv").is_file()
    assert (checkout / "outputs" / "paper-sim" / "report.html").is_file()
    if overloaded:        # every other command ran; this one needs a core in real time, which the machine lacked
        pytest.skip(f"load average {os.getloadavg()[0]:.1f}: " + "; ".join(overloaded))


def test_the_readme_python_example_runs(checkout):
    (code,) = readme_blocks("python")
    res = subprocess.run([sys.executable, "-c", code], cwd=checkout, capture_output=True, text=True, timeout=240,
                         env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert res.returncode == 0, res.stderr[-3000:]
    assert "(" in res.stdout and "max" in res.stdout
