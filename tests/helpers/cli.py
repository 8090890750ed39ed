"""Run ``cdpm`` from tests: in-process (``invoke``) or as a subprocess bounded in time and memory (``run_cdpm``),
and check that a failure is what the CLI promises: one ``error:`` line, the exit status, no traceback, no bare
Python exception name."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from click.testing import CliRunner

from .paths import ROOT

# Exception classes whose name must never reach a user: a CdpmError is the only thing the CLI reports.
BARE_EXCEPTIONS = re.compile(
    r"\b(ValueError|KeyError|RuntimeError|TypeError|IndexError|AttributeError|OverflowError|RecursionError|"
    r"ZeroDivisionError|MemoryError|LinAlgError|UnicodeDecodeError|UnicodeError|ZstdError|struct\.error|"
    r"OSError|FileNotFoundError|IsADirectoryError|PermissionError|AssertionError|KeyboardInterrupt|"
    r"StopIteration|NotImplementedError|ConstructorError|ScannerError|ParserError|ComposerError|YAMLError)\b")


def invoke(*args, input: str | bytes | None = None, catch_exceptions: bool = False):
    """Run ``cdpm ARGS`` in-process (arguments converted with str); an exception that escapes the CLI fails the
    test unless catch_exceptions."""
    from cdpm_plan.cli.main import cli

    return CliRunner().invoke(cli, [str(a) for a in args], input=input, catch_exceptions=catch_exceptions)


def assert_no_traceback(text: str) -> None:
    """Neither a traceback, nor the name of a bare Python exception, nor a leaked warning in ``text``."""
    assert "Traceback" not in text, text
    m = BARE_EXCEPTIONS.search(text)
    assert m is None, f"bare exception name {m.group(0)!r} in: {text}"
    w = re.search(r"\b\w+Warning: ", text)
    assert w is None, f"a warning leaked: {text}"


def one_error(res, *words, code: int = 2) -> str:
    """The single ``error:`` line of a failed result with exit status ``code``, checked to contain every word."""
    assert res.exit_code == code, res.output
    assert_no_traceback(res.output)
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    for w in map(str, words):
        assert w in lines[0], lines[0]
    return lines[0]


def error_where(*args) -> tuple[object, dict]:
    """Run ``cdpm ARGS`` in-process and return (the CdpmError it failed with, its ``where``); for tests that
    assert on structured fields rather than on the message."""
    from cdpm_plan.cli import main as cli_main
    from cdpm_plan.errors import CdpmError

    caught: list[CdpmError] = []
    original = cli_main.fail

    def spy(err, *args, **kwargs):
        caught.append(err)
        original(err, *args, **kwargs)

    cli_main.fail = spy
    try:
        invoke(*args)
    finally:
        cli_main.fail = original
    assert caught, f"cdpm {' '.join(map(str, args))} did not fail with a CdpmError"
    return caught[0], dict(caught[0].where)


@dataclass
class Completed:
    code: int
    stdout: str
    stderr: str
    timed_out: bool

    @property
    def output(self) -> str:
        return self.stdout + self.stderr


def _limit(memory_bytes: int):
    def apply() -> None:
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (memory_bytes, memory_bytes))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    return apply


def run_cdpm(*args, cwd: Path | None = None, timeout_s: float = 60.0, memory_mb: int = 1500,
             stdin: bytes | None = None, env: dict | None = None) -> Completed:
    """Run ``python -m cdpm_plan ARGS`` in a subprocess with an address-space limit of ``memory_mb`` and a wall
    time limit of ``timeout_s`` (the process group is killed on time-out; ``timed_out`` says so)."""
    full_env = {**os.environ, "PYTHONWARNINGS": "default", **(env or {})}
    full_env["PYTHONPATH"] = os.pathsep.join([str(ROOT), full_env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    proc = subprocess.Popen([sys.executable, "-m", "cdpm_plan", *map(str, args)], cwd=cwd or ROOT,
                            stdin=subprocess.PIPE if stdin is not None else subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=full_env,
                            preexec_fn=_limit(memory_mb * 2**20), start_new_session=True)
    try:
        out, err = proc.communicate(stdin, timeout=timeout_s)
        return Completed(proc.returncode, out.decode(errors="replace"), err.decode(errors="replace"), False)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, 9)
        out, err = proc.communicate()
        return Completed(proc.returncode, out.decode(errors="replace"), err.decode(errors="replace"), True)
