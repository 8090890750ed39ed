"""Issue 16 item 19: messages that named neither file nor key now name them: the sample cap (file and rate key or
--rate), a verification whose start has no catenary (file, the plan's sample, its time and the cable, not a flat
index of a batch), an unusable plan for execute and report (file and samples / rate_hz)."""
from __future__ import annotations

import numpy as np
import pytest
import yaml

from helpers import HOP, PROTO
from helpers.cli import invoke, one_error


@pytest.fixture
def fast_path(tmp_path):
    doc = {"name": "x", "generator": "quintic", "rate": 1e12, "start": [0, 0, 1.5, 0, 0, 0],
           "waypoints": [{"pose": [0.01, 0, 1.5, 0, 0, 0], "duration": 2}]}
    path = tmp_path / "fast.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_the_sample_cap_names_the_file_and_the_rate_key(fast_path, tmp_path):
    line = one_error(invoke("plan", PROTO, fast_path, "-o", tmp_path / "o"), str(fast_path), "rate = 1e+12 Hz",
                     "2e+12 samples", "50,000,000", code=2)
    assert "rate_hz" not in line
    one_error(invoke("plan", PROTO, HOP, "-o", tmp_path / "o", "--rate", "1e11"), str(HOP), "--rate = 1e+11 Hz",
              "more than the 50,000,000", code=2)
    assert not (tmp_path / "o").exists()


def test_a_verification_start_without_catenary_names_file_sample_time_and_cable(tmp_path, monkeypatch):
    """The catenary at the verification's start is made to fail (status no_convergence) for every 160th cable
    sample from flat index 333 of the first batch (row 41, cable 6 of 8): the line names the trajectory file, the
    plan's sample and time, and the cable by name; exit 3; nothing written."""
    from cdpm_plan.cable import catenary
    from cdpm_plan.plan import verification_indices

    real = catenary.forces_status

    def failing(*args, **kw):
        tx, tz, status = real(*args, **kw)
        status = status.copy()
        status.flat[333::160] = 10          # NO_CONVERGENCE
        return tx, tz, status

    monkeypatch.setattr(catenary, "forces_status", failing)
    out = tmp_path / "o"
    res = invoke("plan", PROTO, HOP, "-o", out)
    doc = yaml.safe_load(HOP.read_text())
    rate = doc["rate"]
    line = one_error(res, str(HOP), "cable c6", "the Newton iteration did not converge", code=3)
    k = int(line.split("(sample ")[1].split(")")[0])
    t = float(line.split("t = ")[1].split(" s")[0])
    assert t == pytest.approx(k / rate, abs=5e-6)
    assert "index" not in line
    assert not out.exists()
    # the sample is the 42nd verified one (row 41 of the first batch), counted in the whole plan
    from cdpm_plan.description import load_robot, load_trajectory
    from cdpm_plan.trajectory import generate

    samples = generate(load_trajectory(HOP), load_robot(PROTO))
    idx = verification_indices(samples.n_samples, None, samples.waypoint_index)
    assert k == int(idx[41])


def test_unusable_plans_name_the_file_and_key(tmp_path):
    import dataclasses

    from cdpm_plan.io.mcap_log import read_plan_mcap, write_plan_mcap

    out = tmp_path / "o"
    assert invoke("plan", PROTO, HOP, "-o", out, "--rate", "20").exit_code == 0
    plan = read_plan_mcap(out / "plan.mcap")
    n = plan.n_samples
    cases = {"zero": (dataclasses.replace(plan, **{f.name: getattr(plan, f.name)[:0] for f in dataclasses.fields(plan)
                                                   if getattr(getattr(plan, f.name), "shape", ())[:1] == (n,)}),
                      "samples = 0"),
             "nan_rate": (dataclasses.replace(plan, options=dataclasses.replace(plan.options, rate_hz=np.nan)),
                          "rate_hz = nan")}
    for name, (bad, words) in cases.items():
        d = tmp_path / name
        d.mkdir()
        write_plan_mcap(bad, d / "plan.mcap", PROTO.read_bytes(), HOP.read_bytes())
        one_error(invoke("execute", d / "plan.mcap", "--virtual-time", "-o", d / "log.mcap"), str(d / "plan.mcap"),
                  words, code=2)
        assert not (d / "log.mcap").exists()
        one_error(invoke("report", d), str(d / "plan.mcap"), code=2)
        assert not (d / "report.html").exists()
