"""The contract every registered trajectory generator keeps (GENERATORS): a new generator is checked as soon as it is
registered.

Time runs forward on the sample grid, the samples start at the start pose, hold every waypoint at its arrival and
end at the last one; every limit the generator declares it respects holds on the samples (and, independently, on
finite differences of them); a limit it needs and is not given is an InputError naming ``limits.X``, both from the
loader and from a spec built in code.
"""
from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from cdpm_plan.description.load import trajectory_from_document
from cdpm_plan.description.trajectory import Limits, TrajectorySpec, Waypoint
from cdpm_plan.errors import InputError, TrajectoryFileError
from cdpm_plan.registry import GENERATORS
from cdpm_plan.trajectory import generate

NAMES = GENERATORS.names()
LIMITS = Limits(velocity=(0.5, 0.4, 0.3, 0.5, 0.5, 0.6), acceleration=(2.0, 1.5, 1.0, 2.0, 2.0, 3.0),
                jerk=(20.0, 15.0, 10.0, 20.0, 20.0, 30.0))
REL = 1e-9


def _spec(name: str, limits: Limits = LIMITS) -> TrajectorySpec:
    return TrajectorySpec(name="contract", generator=name, rate_hz=200.0, start=(0.0, 0.0, 1.0, 0.0, 0.0, 0.0),
                          waypoints=(Waypoint(pose=(0.5, 0.2, 1.3, 0.0, 0.0, 0.1), dwell_s=0.2),
                                     Waypoint(pose=(-0.3, 0.1, 1.0, 0.05, 0.0, 0.0))),
                          limits=limits, source="contract.yaml")


@pytest.mark.parametrize("name", NAMES)
def test_contract_declarations(name):
    gen = GENERATORS.get(name)
    assert gen.name == name
    kinds = {"velocity", "acceleration", "jerk"}
    assert set(gen.needs) <= set(gen.respects) <= kinds


@pytest.mark.parametrize("name", NAMES)
def test_contract_samples_follow_time_waypoints_and_declared_limits(name):
    spec = _spec(name)
    s = generate(spec)
    gen = GENERATORS.get(name)
    poses = spec.poses()
    dt = 1.0 / spec.rate_hz
    assert s.generator == name and s.n_samples > 2
    assert s.t_s[0] == 0.0 and np.all(np.diff(s.t_s) > 0)
    np.testing.assert_allclose(np.diff(s.t_s), dt, rtol=1e-9)
    for a in (s.pose, s.vel, s.acc):
        assert a.shape == (s.n_samples, 6) and np.isfinite(a).all()
    assert np.array_equal(s.pose[0], poses[0]) and np.array_equal(s.pose[-1], poses[-1])
    assert np.all(np.diff(s.waypoint_index) > 0) and np.all(np.diff(s.waypoint_times_s) > 0)
    np.testing.assert_array_equal(s.pose[s.waypoint_index], poses[1:])     # the spec stops at its waypoints
    np.testing.assert_allclose(s.vel[[0, -1]], 0.0, atol=1e-9)
    for kind in gen.respects:
        lim = np.asarray(getattr(spec.limits, kind))
        if kind == "velocity":
            assert (np.abs(s.vel) <= lim * (1 + REL) + 1e-12).all()
            assert (np.abs(np.diff(s.pose, axis=0)) <= lim * dt * (1 + REL) + 1e-12).all()
        elif kind == "acceleration":
            assert (np.abs(s.acc) <= lim * (1 + REL) + 1e-12).all()
            assert (np.abs(np.diff(s.vel, axis=0)) <= lim * dt * (1 + 1e-6) + 1e-12).all()
        else:
            assert (np.abs(np.diff(s.acc, axis=0)) <= lim * dt * (1 + 1e-6) + 1e-12).all()


@pytest.mark.parametrize("name", NAMES)
def test_contract_missing_needed_limit_names_it(name):
    gen = GENERATORS.get(name)
    for kind in gen.needs:
        spec = _spec(name, dataclasses.replace(LIMITS, **{kind: None}))
        with pytest.raises(InputError, match=rf"limits\.{kind} is missing") as err:
            generate(spec)
        assert err.value.where.get("key") == f"limits.{kind}"
        # the loader applies the same rule and lists it with the file's other problems
        doc = {"name": "c", "generator": name, "rate": 100, "start": [0, 0, 1, 0, 0, 0],
               "limits": {k: list(v) for k, v in dataclasses.asdict(LIMITS).items() if k != kind},
               "waypoints": [{"pose": [0.1, 0, 1, 0, 0, 0], "duration": 2.0}]}
        with pytest.raises(TrajectoryFileError, match=rf"limits\.{kind} is missing: generator '{name}' needs"):
            trajectory_from_document(doc, "c.yaml")


def test_unknown_generator_is_input_error_naming_the_key():
    with pytest.raises(InputError, match="generator = 'spline' is not one of " + ", ".join(NAMES)) as err:
        generate(_spec("spline"))
    assert err.value.where.get("key") == "generator"


def test_registering_generators_imports_no_heavy_library():
    code = ("import sys\nfrom cdpm_plan.registry import GENERATORS\nGENERATORS.names()\n"
            "print([m for m in ('toppra', 'ruckig', 'scipy', 'matplotlib') if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip() == "[]"
