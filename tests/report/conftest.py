"""Plan folders written once per test session with the real writers (write_plan_outputs)."""
from __future__ import annotations

import pytest

from cdpm_plan.io.write import write_plan_outputs
from helpers.report_synthetic import make_plan


@pytest.fixture(scope="session")
def static_plan():
    return make_plan(rate_hz=20.0)


@pytest.fixture(scope="session")
def static_dir(tmp_path_factory, static_plan):
    out = tmp_path_factory.mktemp("plans") / "static"
    write_plan_outputs(static_plan, out)
    return out


@pytest.fixture(scope="session")
def sim_dirs(tmp_path_factory):
    """Two plans of the paper's simulation path: `paper` model at 20 Hz and `exact` at 10 Hz."""
    base = tmp_path_factory.mktemp("sim")
    a = make_plan("cogiro_sim.yaml", "paper_sim.yaml", model="paper", err_scale_mm=5.0, rate_hz=20.0)
    b = make_plan("cogiro_sim.yaml", "paper_sim.yaml", model="exact", err_scale_mm=1e-4, rate_hz=10.0)
    write_plan_outputs(a, base / "paper")
    write_plan_outputs(b, base / "exact")
    return base / "paper", base / "exact", a, b
