"""No traceback and no bare Python exception reach a user (issue 11 item 5): the bad-input tests of every command
run again in a child pytest that records every in-process `cdpm` run (helpers/record_outputs.py); each failed run
must have ended by the CLI's own exit (SystemExit, never an escaped exception), and its output must hold neither
"Traceback" nor the name of a bare exception class. The hostile-input suite checks the same on real processes."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from helpers import ROOT
from helpers.cli import BARE_EXCEPTIONS

pytestmark = pytest.mark.slow

BAD_INPUT_TESTS = ["tests/cli/test_bad_inputs.py", "tests/description/test_validation.py",
                   "tests/cable/test_cli_cable.py", "tests/cli/test_errors_where.py"]


def test_bad_input_outputs_hold_no_traceback_and_no_bare_exception(tmp_path):
    record = tmp_path / "runs.jsonl"
    env = {**os.environ, "CDPM_RECORD_OUTPUTS": str(record)}
    res = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p",
                          "helpers.record_outputs", "-m", "not slow", *BAD_INPUT_TESTS],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stdout[-3000:]
    runs = [json.loads(line) for line in record.read_text().splitlines()]
    failed = [r for r in runs if r["exit_code"] != 0]
    assert len(failed) >= 40, len(failed)               # the bad-input cases did run
    for r in failed:
        what = f"cdpm {' '.join(r['args'])}: exit {r['exit_code']}: {r['output'][-500:]}"
        assert r["exception"] in (None, "SystemExit"), what
        assert "Traceback" not in r["output"], what
        assert BARE_EXCEPTIONS.search(r["output"]) is None, what
        assert r["exit_code"] in (2, 3, 4), what
