"""Shared fixtures: the checkout's root and the bundled robots. Helpers live in ``tests/helpers/``."""
from __future__ import annotations

from pathlib import Path

import pytest

from helpers import ROOT, bundled_robot


@pytest.fixture
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def cogiro():
    """The paper's CoGiRo-like simulation robot (robots/cogiro_sim.yaml)."""
    return bundled_robot("cogiro_sim")


@pytest.fixture(scope="session")
def prototype():
    """The paper's 8-cable prototype (robots/paper_prototype.yaml)."""
    return bundled_robot("paper_prototype")


# CI runs the property-based tests on hypothesis's fixed example sequence, so that a red CI always means a change
# broke something; local runs keep exploring new random examples (and save any failure for replay).
def _hypothesis_profiles() -> None:
    import os

    from hypothesis import settings

    settings.register_profile("ci", derandomize=True, print_blob=True)
    if os.environ.get("CI"):
        settings.load_profile("ci")


_hypothesis_profiles()
