"""Tension objectives as registered strategies, the feasible-set solvers by redundancy, statuses per sample and the
continuation between chunks. Independent references: HiGHS linprog (feasibility of every sample), the objective run
on the feasible samples alone, one long call against chunks."""
import numpy as np
import pytest
from scipy.optimize import linprog

from cdpm_plan.errors import InfeasiblePlanError, InputError
from cdpm_plan.registry import OBJECTIVES
from cdpm_plan.result import PlanOptions
from cdpm_plan.statics.distribution import Status, distribute
from cdpm_plan.statics.feasible import FeasibleSetSolver, Interval, Polygon2, Scipy, Unique, solver_for
from cdpm_plan.statics.objectives import Objective, Smooth, check_tau, resolve
from cdpm_plan.statics.solve import Continuation, solve_statics
from cdpm_plan.statics.wrench import required_wrench

from helpers import bundled_robot
from helpers.distribution import check_balance_and_limits, moving_case, random_case

SHAPES = [(6, 6), (6, 7), (6, 8), (6, 9), (3, 5)]             # r = 0, 1, 2, 3, 2


def lp_feasible(h, rhs, lo, hi):
    return linprog(np.zeros(h.shape[1]), A_eq=h, b_eq=rhs, bounds=list(zip(lo, hi)), method="highs").status == 0


def test_registry_holds_the_built_in_objectives():
    assert OBJECTIVES.names() == ("smooth", "min-norm", "centroid")
    for name, obj in OBJECTIVES.items():
        assert isinstance(obj, Objective) and obj.name == name and obj.summary
    with pytest.raises(InputError) as e:
        OBJECTIVES.get("fastest")
    assert e.value.where == {"key": "objective"}


@pytest.mark.parametrize("name", OBJECTIVES.names())
@pytest.mark.parametrize("dof,n", SHAPES)
def test_every_objective_meets_the_contract(name, dof, n):
    """Balanced, within limits, status OK on feasible samples; EMPTY (no exception) where linprog finds none."""
    n_s = 30 if n - dof <= 2 else 5
    h, off, w, lo, hi = random_case(np.random.default_rng(dof * 10 + n), n_s, dof, n,
                                    spread=0.0 if n == dof else 1.0)
    dist = distribute(h, off, w, lo, hi, OBJECTIVES.get(name), raise_infeasible=False)
    assert dist.ok.all()
    check_balance_and_limits(h, off, w, lo, hi, dist.tx_N)
    w_bad = w.copy()
    bad = [1, 3]
    w_bad[bad] += 1e5 * h[bad, :, 0]                 # cable 0 far beyond its upper limit
    dist = distribute(h, off, w_bad, lo, hi, name, raise_infeasible=False)
    for k in range(n_s):
        expected = lp_feasible(h[k], w_bad[k] - off[k], lo[k], hi[k])
        if OBJECTIVES.get(name).sequential and k > bad[0]:      # not reached, or known to be empty
            assert dist.status[k] == (Status.NOT_REACHED if expected else Status.EMPTY) or \
                dist.status[k] == Status.NOT_REACHED
        else:
            assert (dist.status[k] == Status.OK) == expected, k
    assert dist.status[bad[0]] == Status.EMPTY


@pytest.mark.parametrize("name", ["min-norm", "centroid"])
def test_batched_feasibility_equals_the_objective_on_the_feasible_samples_alone(name):
    h, off, w, lo, hi = random_case(np.random.default_rng(7), 50, 6, 8)
    bad = np.array([0, 11, 12, 40])
    w[bad] -= 1e5 * h[bad, :, 2]                     # cable 2 far below its lower limit
    dist = distribute(h, off, w, lo, hi, name, raise_infeasible=False)
    np.testing.assert_array_equal(np.flatnonzero(~dist.ok), bad)
    good = np.setdiff1d(np.arange(50), bad)
    alone = distribute(h[good], off[good], w[good], lo[good], hi[good], name)
    np.testing.assert_allclose(dist.tx_N[good], alone.tx_N, atol=1e-9)
    with pytest.raises(InfeasiblePlanError, match="sample 0.*cable 2 lower") as e:
        distribute(h, off, w, lo, hi, name)
    assert e.value.where["sample"] == 0 and e.value.where["cables"] == [2]


def test_smooth_stops_at_the_first_empty_set_and_keeps_the_prefix():
    h, off, w, lo, hi = moving_case(80, 6, 8)
    w[50] += 1e5 * h[50, :, 1]
    dist = distribute(h, off, w, lo, hi, "smooth", smooth_gain=0.1, raise_infeasible=False)
    assert dist.first_failure() == 50 and dist.status[50] == Status.EMPTY
    assert np.all(dist.status[51:] == Status.NOT_REACHED) and dist.ok[:50].all()
    prefix = distribute(h[:50], off[:50], w[:50], lo[:50], hi[:50], "smooth", smooth_gain=0.1)
    np.testing.assert_allclose(dist.tx_N[:50], prefix.tx_N, atol=1e-9)


def test_structural_statuses():
    h, off, w, lo, hi = random_case(np.random.default_rng(4), 6, 6, 8)
    h[2, 5] = 0.0                                    # no cable produces this wrench component
    w[2, 5] = 1.0
    lo[4, 3] = hi[4, 3] + 1.0                        # cable 3's limits cannot both hold
    for name in OBJECTIVES.names():
        dist = distribute(h, off, w, lo, hi, name, raise_infeasible=False)
        assert dist.status[2] == Status.SINGULAR and dist.status[4] == Status.LIMITS_CROSSED
        assert "singular" in dist.reason(2) and "cannot both hold" in dist.reason(4)
        if not OBJECTIVES.get(name).sequential:
            assert dist.ok[[0, 1, 3, 5]].all()


def test_solvers_are_chosen_by_redundancy():
    assert [type(solver_for(r)) for r in range(5)] == [Unique, Interval, Polygon2, Scipy, Scipy]
    assert all(isinstance(solver_for(r), FeasibleSetSolver) for r in range(5))


def test_smooth_tau_is_checked_once_for_every_entry_point():
    assert check_tau(np.inf) == np.inf and Smooth(2.0).tau_s == 2.0
    for bad in (0.0, -1.0, np.nan, "x"):
        with pytest.raises(InputError) as e:
            check_tau(bad)
        assert e.value.where == {"key": "smooth_tau_s"}
        with pytest.raises(InputError):
            Smooth(bad)
        with pytest.raises(InputError):
            resolve("min-norm", bad)                 # an invalid option is invalid whichever objective it is for
        with pytest.raises(InputError):
            PlanOptions(objective="centroid", smooth_tau_s=bad).tension_objective()
    assert resolve("smooth", 3.0) == Smooth(3.0) and resolve("min-norm", 3.0) is OBJECTIVES.get("min-norm")
    with pytest.raises(InputError) as e:
        PlanOptions(objective="fastest").tension_objective()
    assert e.value.where == {"key": "objective"}


def test_cli_objective_choices_come_from_the_registry():
    from cdpm_plan.cli.plan import plan

    opt = next(p for p in plan.params if p.name == "objective")
    assert tuple(opt.type.choices) == OBJECTIVES.names()


@pytest.fixture(scope="module")
def cogiro():
    return bundled_robot("cogiro_sim")


def rectangle(n):
    corners = np.array([[5, -3.5], [5, 3.5], [-5, 3.5], [-5, -3.5], [5, -3.5]])
    s = np.linspace(0, 4, n, endpoint=False)
    seg = s.astype(int)
    xy = corners[seg] + (s - seg)[:, None] * (corners[seg + 1] - corners[seg])
    return np.column_stack([xy, np.full(n, 1.5), np.zeros((n, 3))])


@pytest.mark.parametrize("model", ["paper", "exact"])
def test_continuation_reproduces_one_long_call(cogiro, model):
    poses = rectangle(240)
    t_s = np.cumsum(np.random.default_rng(3).uniform(0.005, 0.05, 240))
    wr = required_wrench(cogiro, poses)
    whole = solve_statics(cogiro, poses, wr, model, t_s=t_s, smooth_tau_s=0.3)
    parts, cont = [], None
    for a, b in ((0, 90), (90, 91), (91, 240)):
        res = solve_statics(cogiro, poses[a:b], wr[a:b], model, t_s=t_s[a:b], smooth_tau_s=0.3, continuation=cont)
        parts.append(res.tx_N)
        cont = res.continuation
        assert cont.sample == b and cont.t_s == t_s[b - 1]
        np.testing.assert_array_equal(cont.tx_N, res.tx_N[-1])
    # affine model: exactly one call; exact catenary: a chunk starts from the polished solution, one call from the
    # tangent structure's (they differ by the polish, ~1e-4 N)
    tol = 1e-8 if model == "paper" else 1e-3
    np.testing.assert_allclose(np.vstack(parts), whole.tx_N, atol=tol)
    fresh = solve_statics(cogiro, poses[90:], wr[90:], model, t_s=t_s[90:], smooth_tau_s=0.3)
    assert np.abs(fresh.tx_N[0] - whole.tx_N[90]).max() > 1.0           # without it: a different series
    # the separate keyword arguments are the same continuation
    thin = solve_statics(cogiro, poses[90:], wr[90:], model, t_s=t_s[90:], smooth_tau_s=0.3,
                         tx_start_N=parts[0][-1], t_start_s=t_s[89])
    same = solve_statics(cogiro, poses[90:], wr[90:], model, t_s=t_s[90:], smooth_tau_s=0.3,
                         continuation=Continuation(tx_N=parts[0][-1], t_s=t_s[89], sample=90))
    np.testing.assert_array_equal(thin.tx_N, same.tx_N)
    np.testing.assert_allclose(thin.tx_N, whole.tx_N[90:], atol=tol)


def test_infeasible_sample_carries_structured_where_fields(cogiro):
    poses = rectangle(10)
    wr = required_wrench(cogiro, poses)
    wr[6, 2] *= 40.0                                     # 2 t payload on one sample
    t_s = np.arange(10) * 0.5
    with pytest.raises(InfeasiblePlanError) as e:
        solve_statics(cogiro, poses, wr, "exact", t_s=t_s)
    where = e.value.where
    assert where["sample"] == 6 and where["t_s"] == 3.0 and where["pose"] == pytest.approx(list(poses[6]))
    assert where["cables"] and set(where["cables"]) <= set(cogiro.cable_names)
    # a later chunk names the sample of the whole path
    with pytest.raises(InfeasiblePlanError) as e:
        solve_statics(cogiro, poses[4:], wr[4:], "exact", t_s=t_s[4:],
                      continuation=Continuation(tx_N=None, t_s=1.5, sample=4))
    assert e.value.where["sample"] == 6 and "(sample 6)" in str(e.value)
