"""A pytest plugin (``-p helpers.record_outputs``) that records every in-process ``cdpm`` run of a test session:
with CDPM_RECORD_OUTPUTS=FILE, each ``CliRunner.invoke`` appends one JSON line (arguments, exit status, output,
the exception that ended it) to FILE. tests/cli/test_no_tracebacks.py runs the bad-input tests under it."""
from __future__ import annotations

import json
import os

from click.testing import CliRunner

_PATH = os.environ.get("CDPM_RECORD_OUTPUTS")

if _PATH:
    _original = CliRunner.invoke

    def _recording(self, cli, args=None, *a, **kw):
        result = _original(self, cli, args, *a, **kw)
        exc = result.exception
        record = {"args": [str(x) for x in (args or [])], "exit_code": result.exit_code,
                  "output": result.output, "exception": None if exc is None else type(exc).__name__}
        with open(_PATH, "a") as fh:
            fh.write(json.dumps(record) + "\n")
        return result

    CliRunner.invoke = _recording
