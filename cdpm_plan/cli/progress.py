"""A progress bar on stderr, shown only on a terminal (nothing in a pipe or a test runner)."""
from __future__ import annotations

import sys
import time


class Progress:
    """Callable progress(stage, fraction) that redraws one stderr line at most 10 times a second."""

    def __init__(self, enabled: bool | None = None, width: int = 30) -> None:
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.width = width
        self._last = 0.0
        self._stage = ""

    def __call__(self, stage: str, fraction: float) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if stage == self._stage and fraction < 1.0 and now - self._last < 0.1:
            return
        self._stage, self._last = stage, now
        f = min(max(fraction, 0.0), 1.0)
        filled = int(round(f * self.width))
        sys.stderr.write(f"\r{stage:<22} [{'#' * filled}{'.' * (self.width - filled)}] {100 * f:5.1f} %")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self._stage:
            sys.stderr.write("\r" + " " * (self.width + 34) + "\r")
            sys.stderr.flush()
