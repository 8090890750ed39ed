"""Shared fixtures: bundled file paths."""
from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def root() -> Path:
    return ROOT


# CI runs the property-based tests on hypothesis's fixed example sequence, so that a red CI always means a change
# broke something; local runs keep exploring new random examples (and save any failure for replay).
def _hypothesis_profiles() -> None:
    import os

    from hypothesis import settings

    settings.register_profile("ci", derandomize=True, print_blob=True)
    if os.environ.get("CI"):
        settings.load_profile("ci")


_hypothesis_profiles()
