"""Headless Chromium (Debian's `chromium` package) for the report's screenshot test: found on PATH, run bounded in
time, every process it started killed afterwards."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
from pathlib import Path

INSTALL_HINT = ("headless Chromium not found: install it to run the browser screenshot test "
                "(Debian/Ubuntu: `apt-get install -y chromium`; `.ci/run` does this on CI)")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--hide-scrollbars",
         "--mute-audio", "--disable-extensions")


def find_chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def run_chromium(exe: str, profile: Path, args: list[str], timeout_s: float = 90.0) -> subprocess.CompletedProcess:
    """Run Chromium headless in its own session with a fresh profile; its whole process group is killed when it
    returns or times out (subprocess.TimeoutExpired is raised after the kill)."""
    cmd = [exe, *FLAGS, f"--user-data-dir={profile}", *args]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
                            env={**os.environ, "HOME": str(profile)})
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        _kill_group(proc.pid)
        proc.communicate()
        raise
    finally:
        _kill_group(proc.pid)       # renderer/zygote children that outlive the browser process
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def _kill_group(pgid: int) -> None:
    try:
        os.killpg(pgid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
