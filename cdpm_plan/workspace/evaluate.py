"""Per grid point: the most robust balanced tension distribution, its tension margin, stability and stiffness.

For a platform at pose p under its weight, with the cables' exact sag-aware relations Tz_i(Tx_i) (the model), the
tension margin is

    margin_N(p) = max over t_x balanced at p of  min over cables i and ends e in {platform, anchor} of
                  min(T_e,i(t_x,i) - tension_min_i, tension_max_i - T_e,i(t_x,i))

(docs/workspace.md). It is solved by sequential linear programming: at the current t_x* every cable's Tz is
replaced by its tangent line (the structure H t_x + offset = w, exact at t_x*) and each end's tension by its tangent
T_e + g_e (Tx - Tx*), g_e = dT_e/dTx; the LP  max m  s.t.  H t_x = w - offset,  g_e (Tx - Tx*) + T_e - tmin >= m,
tmax - T_e - g_e (Tx - Tx*) >= m  is solved in the null-space coordinates (``lp.max_last``) and its solution
becomes the next t_x*. At a fixed point the tangents are exact, so the balance and the margin are exact there
(Newton's method on the LP's active set). The reported margin is the exact one of the final, exactly balanced
t_x. The first tangent is the elastic first-order relation (no model call).

Only the taut branch counts: every end's tension increasing in Tx (dT_e/dTx > 0), the planner's branch. A point
stops at convergence, at a stall (STALL iterations without a rise of its margin), off the taut branch after
TAUT_BY iterations, or at MAX_ITERATIONS; one that has not converged reports the best exactly balanced taut
distribution it met, with its optimality gap. With swivel pulleys the upper end is the exit point on the wheel
(``cable.pulley``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..description.robot import Robot
from ..statics.geometry import CableGeometry, cable_geometry
from ..statics.structure import TX_FLOOR_N, first_order_tangent, structure_matrix
from ..statics.wrench import required_wrench
from .lp import max_last, max_last_scipy

WRENCH_TOL = 1e-7        # N and N m: the planner's exact-equilibrium tolerance
MARGIN_TOL_N = 1e-6      # at convergence the LP on the final tangents cannot raise the margin by more (N)
FEASIBLE_TOL_N = 1e-6    # a point is feasible when margin_N >= -FEASIBLE_TOL_N (the planner's limit tolerance)
MERIT_N_PER_N = 10.0     # weight of the wrench residual (N, N m) against the margin (N) in the merit
RADIUS_MIN_N = 1e-9      # a trust region this small cannot move t_x any more
DAMP_MIN = 2.0 ** -20    # a restoring step this short that still fails: the point is given up (unresolved)
STALL = 8                # iterations without a rise of the margin that end a balanced point (gap recorded)
TAUT_BY = 12             # iterations after which an accepted distribution off the taut branch ends the point
MAX_ITERATIONS = 60      # the last accepts any exact balance and records its gap
_TRACE = None            # a list to record (it, points, residual, gap, margin, radius, taut) per iteration (tests)
HUGE = 1e150            # LP data clipped here (their products stay finite)
SANE_FACTOR = 100.0      # LP data beyond this many times the largest tension_max: the point is given up
STRIDE = 16             # cold LP solves on every STRIDE-th point of a block; the others start from them
COMPILED = True         # the per-point kernels (kernel.py, numba); False: the batched NumPy path (tests compare)
FUSED = True            # with COMPILED: the whole SLP per point in one kernel; False: the batched loop over kernels


@dataclass(frozen=True)
class PointResult:
    """Arrays over N grid points (one orientation, or the worst over several).

    margin_N   tension margin (N), exact where ``resolved``; -max(tension_max) where no taut balanced
               distribution was found (see docs/workspace.md)
    feasible   margin_N >= -1e-6 N at every orientation
    stable     the equilibrium of the most robust tensions is a strict energy minimum (every orientation; False
               where not feasible)
    kmin_Npm   smallest eigenvalue of the translational block of K (N/m), 0 where not resolved or not feasible
    f1_hz      lowest natural frequency (Hz), 0 where not resolved, not feasible or unstable
    resolved   a taut, exactly balanced distribution was found (the margin is exact)
    gap_N      the linearized LP's claim above the margin at the final tangents (N; <= 1e-6 N, up to 1e-4 N on
               flat optima; see most_robust)
    tx_N, tz_N, length_m  (N, n) the most robust distribution of the last orientation (NaN where not resolved)
    """

    margin_N: np.ndarray
    feasible: np.ndarray
    stable: np.ndarray
    kmin_Npm: np.ndarray
    f1_hz: np.ndarray
    resolved: np.ndarray
    gap_N: np.ndarray
    tx_N: np.ndarray
    tz_N: np.ndarray
    length_m: np.ndarray


def _subset(geo: CableGeometry, idx: np.ndarray) -> CableGeometry:
    return CableGeometry(**{f: getattr(geo, f)[idx] for f in geo.__dataclass_fields__})


def _clip(v: np.ndarray) -> np.ndarray:
    return np.clip(v, -HUGE, HUGE)


def _end_tensions(tx, tz, slope, tza, dtza):
    """Tensions and their Tx-derivatives at both ends along each cable's relation: (T (2, N, n), g (2, N, n)).
    tza, dtza: the vertical force at the upper end (the anchor, or a pulley's exit point) and its Tx-derivative."""
    tb = np.hypot(tx, tz)
    ta = np.hypot(tx, tza)
    # a cable in deep sag (Tz ~ 1e164 N, dTz/dTx ~ 1e153 while the iteration passes through it) would overflow
    # the products: their factors are clipped to HUGE (no effect on any physical value)
    gb = (tx + _clip(tz) * _clip(slope)) / np.where(tb > 0, tb, 1.0)
    ga = (tx + _clip(tza) * _clip(dtza)) / np.where(ta > 0, ta, 1.0)
    return np.stack([tb, ta]), np.stack([gb, ga])


def _model_at(robot: Robot, model, geo: CableGeometry, tx: np.ndarray):
    """The model's relation at tx (N, n): (tz, dTz/dTx, L, upper-end vertical force, its Tx-derivative) and
    whether every cable of a point was evaluated (N,). Over its pulley where a cable has one
    (``cable.pulley``: the exit point solved with the cable; L from the anchor, the upper end at the exit)."""
    w, ea = robot.weight_per_length_Npm[None, :], robot.stiffness_N[None, :]
    if COMPILED and not robot.has_pulleys and _default_catenary(model):
        return _catenary_compiled(model, tx, geo, robot)
    if robot.has_pulleys:
        from ..cable import pulley

        ps, status = pulley.tz_and_length_status(model, tx, geo.span_m, geo.dz_m, w, ea,
                                                 robot.pulley_radius_m[None, :], robot.pulley_sign[None, :],
                                                 robot.gravity_mps2)
        st = ps.state
        tza, dtza = np.asarray(ps.tz_exit_N, float), np.asarray(ps.dtz_exit_dtx, float)
    else:
        st, status = model.tz_and_length_status(tx, geo.span_m, geo.dz_m, w, ea)
        tza = dtza = None
    tz, slope = np.asarray(st.tz_N, float), np.asarray(st.dtz_dtx, float)
    length, dlength = np.asarray(st.length_m, float), np.asarray(st.dlength_dtx, float)
    if tza is None:
        tza, dtza = tz + w * length, slope + w * dlength
    return tz, slope, length, tza, dtza, np.all(status == 0, axis=1)


def _default_catenary(model) -> bool:
    """The exact catenary with its default tolerances: what ``kernel.catenary_batch`` computes."""
    from ..cable.catenary import TOLERANCES, CatenaryModel

    return type(model) is CatenaryModel and model.tolerances == TOLERANCES


def _catenary_compiled(model, tx: np.ndarray, geo: CableGeometry, robot: Robot):
    """``_model_at`` for the exact catenary by the compiled kernel; the elements it cannot settle in closed form
    (its status 2) are computed by the NumPy model."""
    from .kernel import catenary_batch

    w, ea = robot.weight_per_length_Npm, robot.stiffness_N
    inv = 1.0 / ea
    tx = np.ascontiguousarray(tx, dtype=float)
    shape = tx.shape
    tz, length, slope, dlength = (np.empty(shape) for _ in range(4))
    status = np.empty(shape, dtype=np.int8)
    catenary_batch(tx, np.ascontiguousarray(geo.span_m), np.ascontiguousarray(geo.dz_m), w, inv,
                   bool(np.any(inv > 0)), tz, length, slope, dlength, status)
    redo = np.nonzero(status == 2)
    if redo[0].size:
        col = redo[1]
        st, stat = model.tz_and_length_status(tx[redo], geo.span_m[redo], geo.dz_m[redo], w[col], ea[col])
        tz[redo], length[redo], slope[redo], dlength[redo] = st.tz_N, st.length_m, st.dtz_dtx, st.dlength_dtx
        status[redo] = np.where(stat == 0, 0, 1)
    tza, dtza = tz + w * length, slope + w * dlength
    return tz, slope, length, tza, dtza, np.all(status == 0, axis=1)


def _margin_rows(t0, basis, tx_c, tens, grad, tmin, tmax):
    """A (N, 4n, r + 1), b (N, 4n) of the linearized margin LP in x = (lam, m); rows: lower and upper limit at the
    platform end of every cable, then at the anchor end."""
    n_s, n, r = basis.shape
    a = np.empty((n_s, 4, n, r + 1))
    b = np.empty((n_s, 4, n))
    # a cable in deep sag (Tz up to 1e164 N while the iteration passes through it) has gradients and offsets that
    # would overflow their product: both are clipped to 1e150, so such a row reads 1e300 instead of inf
    dt0 = _clip(t0 - tx_c)
    for e in range(2):
        g = _clip(grad[e])
        gn = g[..., None] * basis
        a[:, 2 * e, :, :r] = -gn
        a[:, 2 * e + 1, :, :r] = gn
        b[:, 2 * e] = tens[e] - tmin + g * dt0
        b[:, 2 * e + 1] = tmax - tens[e] - g * dt0
    a[..., r] = 1.0
    return a.reshape(n_s, 4 * n, r + 1), b.reshape(n_s, 4 * n)


def _exact_margin(tens, tmin, tmax):
    return np.minimum(tens - tmin, tmax - tens).min(axis=(0, 2))


def _solve_lp(a, b, lam0, ok, guess, scale_N):
    if guess is None and a.shape[0] > 4 * STRIDE:
        # neighbouring grid points (consecutive indices) share their active sets: solve every STRIDE-th from
        # scratch and start the others from its vertex
        pick = np.arange(0, a.shape[0], STRIDE)
        _, act, _ = max_last(a[pick], b[pick], lam0[pick], compiled=COMPILED)
        guess = act[np.arange(a.shape[0]) // STRIDE]
    x, active, lp_ok = max_last(a, b, lam0, guess=guess, compiled=COMPILED)
    # the rare degenerate LPs go to HiGHS, unless their data are far outside any limit (a cable in deep sag with
    # tensions of 1e5 N and more: such a point is given up, it is far outside the workspace)
    sane = np.abs(b).max(axis=1) <= SANE_FACTOR * scale_N
    for i in np.flatnonzero(~lp_ok & ok & sane):
        xi, lp_ok[i] = max_last_scipy(a[i], b[i])
        if lp_ok[i]:
            x[i] = xi
    return x, active, lp_ok


def balance_basis(h: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-norm solution t0 (N, n) of H t = rhs and an orthonormal basis (N, n, r) of H's null space, from a
    batched QR factorization of H^T (N, n, dof); ok (N,) False where H is rank-deficient (to 1e-10)."""
    q, rr = np.linalg.qr(np.swapaxes(h, 1, 2), mode="complete")             # H^T = Q [R; 0]
    dof = h.shape[1]
    r_top = rr[:, :dof, :]
    diag = np.abs(np.diagonal(r_top, axis1=1, axis2=2))
    ok = np.all(np.isfinite(diag), axis=1) & (diag.min(axis=1) > 1e-10 * np.maximum(diag.max(axis=1), 1e-300))
    safe = np.where(ok[:, None, None], np.swapaxes(r_top, 1, 2), np.eye(dof)[None])
    z = np.linalg.solve(safe, rhs[..., None])                              # R^T z = rhs
    t0 = (q[:, :, :dof] @ z)[..., 0]
    return t0, q[:, :, dof:], ok


def _tangent_data(geo, tx, tz, slope, length, tza, dtza, w_req, tmin, tmax, dof) -> dict:
    """Everything about the tangent at t_x: the margin LP's rows, the balanced set's basis, and the exact
    residual and margin at t_x (exact when (tz, slope, length, tza, dtza) come from the model at t_x)."""
    if COMPILED:
        return _tangent_compiled(geo, tx, tz, slope, length, tza, dtza, w_req, tmin, tmax, dof)
    h, offset = structure_matrix(geo, slope, tz - slope * tx, dof)
    rhs = w_req - offset
    tens, grad = _end_tensions(tx, tz, slope, tza, dtza)
    t0, basis, ok = balance_basis(h, rhs)
    a, b = _margin_rows(t0, basis, tx, tens, grad, tmin, tmax)
    lam0 = (np.swapaxes(basis, 1, 2) @ (tx - t0)[..., None])[..., 0]
    res = np.abs((h @ tx[..., None])[..., 0] - rhs).max(axis=1)
    return {"tx": tx, "tz": tz, "length": length, "t0": t0, "basis": basis, "a": a, "b": b, "lam0": lam0,
            "res": res, "m": _exact_margin(tens, tmin, tmax), "ok": ok,
            "taut": np.all(grad > 0.0, axis=(0, 2))}


def _tangent_compiled(geo, tx, tz, slope, length, tza, dtza, w_req, tmin, tmax, dof) -> dict:
    """``_tangent_data`` by the compiled kernel (``kernel.tangent_batch``: the same quantities point by point)."""
    from .kernel import tangent_batch

    n_s, n = tx.shape
    r = n - dof
    c = np.ascontiguousarray
    out = {"t0": np.empty((n_s, n)), "basis": np.empty((n_s, n, r)), "a": np.empty((n_s, 4 * n, r + 1)),
           "b": np.empty((n_s, 4 * n)), "lam0": np.empty((n_s, r)), "res": np.empty(n_s), "m": np.empty(n_s),
           "ok": np.empty(n_s, dtype=bool), "taut": np.empty(n_s, dtype=bool)}
    tx, tz, slope, length = (c(v, dtype=float) for v in (tx, tz, slope, length))
    tza, dtza = (c(np.broadcast_to(v, tx.shape), dtype=float) for v in (tza, dtza))
    tangent_batch(c(geo.horizontal), c(geo.arm_world_m), tx, tz, slope, length, tza, dtza, c(w_req, dtype=float),
                  c(np.broadcast_to(tmin, (1, n))[0], dtype=float), c(np.broadcast_to(tmax, (1, n))[0], dtype=float),
                  out["t0"], out["basis"], out["a"], out["b"], out["lam0"], out["res"], out["m"], out["ok"],
                  out["taut"])
    return {"tx": tx, "tz": tz, "length": length, **out}


def _take(d: dict, idx: np.ndarray) -> dict:
    return {k: v[idx] for k, v in d.items()}


def _put(d: dict, mask: np.ndarray, new: dict) -> None:
    for k, v in new.items():
        d[k][mask] = v[mask]


def most_robust(robot: Robot, model, poses: np.ndarray, geo: CableGeometry | None = None
                ) -> tuple[np.ndarray, np.ndarray, dict, np.ndarray]:
    """The max-margin balanced distribution at poses (N, 6) under the platform's weight (``_most_robust_batched``
    below; for the exact catenary without pulleys the same iteration point by point in compiled code,
    ``kernel.most_robust_batch``, unless COMPILED is False or an iteration trace is asked for). geo: the poses'
    cable geometry when the caller has it."""
    if COMPILED and FUSED and _TRACE is None and not robot.has_pulleys and _default_catenary(model):
        return _most_robust_compiled(robot, model, poses, geo)
    return _most_robust_batched(robot, model, poses)


def _most_robust_compiled(robot: Robot, model, poses: np.ndarray, geo: CableGeometry | None = None
                          ) -> tuple[np.ndarray, np.ndarray, dict, np.ndarray]:
    """``most_robust`` by ``kernel.most_robust_batch``; the points whose LP the kernel cannot take (a degenerate
    one with more than 3 unknowns) go the batched way."""
    from .kernel import most_robust_batch

    poses = np.atleast_2d(np.asarray(poses, float))
    n_s, n, dof = poses.shape[0], robot.n_cables, robot.dof
    geo = cable_geometry(robot, poses) if geo is None else geo
    w_req = np.ascontiguousarray(required_wrench(robot, poses)[:, :dof])
    scale = float(np.max(robot.tension_max_N))
    params = (WRENCH_TOL, MARGIN_TOL_N, MERIT_N_PER_N, RADIUS_MIN_N, DAMP_MIN, STALL, TAUT_BY, MAX_ITERATIONS,
              TX_FLOOR_N, SANE_FACTOR, -scale, scale)
    margin, gap = np.empty(n_s), np.empty(n_s)
    resolved, fallback = np.empty(n_s, dtype=bool), np.empty(n_s, dtype=bool)
    iters = np.empty(n_s, dtype=np.int64)
    state = {k: np.empty((n_s, n)) for k in ("tx_N", "tz_N", "length_m")}
    inv = 1.0 / robot.stiffness_N
    c = np.ascontiguousarray
    most_robust_batch(c(geo.horizontal), c(geo.arm_world_m), c(geo.span_m), c(geo.dz_m), c(geo.chord_m),
                      c(geo.elevation_rad), w_req, robot.weight_per_length_Npm, robot.stiffness_N, inv,
                      robot.tension_min_N, robot.tension_max_N, bool(np.any(inv > 0)), params, margin, resolved,
                      gap, state["tx_N"], state["tz_N"], state["length_m"], fallback, iters)
    if fallback.any():
        k = np.flatnonzero(fallback)
        m_k, r_k, s_k, g_k = _most_robust_batched(robot, model, poses[k])
        margin[k], resolved[k], gap[k] = m_k, r_k, g_k
        for v in state:
            state[v][k] = s_k[v]
    return margin, resolved, state, gap


def _most_robust_batched(robot: Robot, model, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict,
                                                                            np.ndarray]:
    """The max-margin balanced distribution at poses (N, 6) under the platform's weight, all points in lock-step.

    Sequential linear programming with a trust region: each iterate t_x* gives the LP on its tangents; the LP's
    solution is the next candidate; a candidate is accepted when it does not lower the merit
    phi = margin - MERIT_N_PER_N * |wrench residual| (exact model values) or halves the residual; else the trust
    region (a box around the accepted point in null-space coordinates) shrinks, the next candidate restores the
    accepted point's balance (t_x projected on its tangent's balanced set) and the LP is then solved inside the
    box. Most points never
    reject a step (Newton's quadratic convergence); flat optima, where the LP alternates between distant vertices
    of nearly equal margin, are settled by the trust region.

    Returns margin (N,) (NaN where unresolved), resolved (N,), the state {tx_N, tz_N, length_m} (N, n) and the
    optimality gap (N,): the LP's value on the final tangents minus the margin (<= MARGIN_TOL_N, except where
    the trust region shrank to nothing first: then the gap is recorded as it is).
    """
    poses = np.atleast_2d(np.asarray(poses, float))
    n_s, n, dof = poses.shape[0], robot.n_cables, robot.dof
    geo_all = cable_geometry(robot, poses)
    w_all = required_wrench(robot, poses)[:, :dof]
    w = robot.weight_per_length_Npm[None, :]
    tmin, tmax = robot.tension_min_N[None, :], robot.tension_max_N[None, :]
    floor = -float(np.max(robot.tension_max_N))
    scale = float(np.max(robot.tension_max_N))
    margin = np.full(n_s, np.nan)
    gap = np.zeros(n_s)
    state = {k: np.full((n_s, n), np.nan) for k in ("tx_N", "tz_N", "length_m")}
    resolved = np.zeros(n_s, dtype=bool)
    best_m, best_gap = np.full(n_s, -np.inf), np.zeros(n_s)
    best = {k: np.full((n_s, n), np.nan) for k in state}
    # a cable at (or nearly at) its anchor's vertical has no Tz(Tx) relation: such points are not resolved
    run = np.flatnonzero(np.all(geo_all.span_m > 1e-9, axis=1) & np.all(geo_all.chord_m > 1e-9, axis=1))
    if run.size == 0:
        return margin, resolved, state, gap
    geo = _subset(geo_all, run)
    first = first_order_tangent(geo, robot, elastic=True)
    tx_c = np.sqrt(robot.tension_min_N * robot.tension_max_N)[None, :] * np.cos(geo.elevation_rad)
    tz1, len1 = first.slope * tx_c + first.intercept_N, first.length_m + first.dlength_dtx * tx_c
    acc = _tangent_data(geo, tx_c, tz1, first.slope, len1, tz1 + w * len1, first.slope + w * first.dlength_dtx,
                        w_all[run], tmin, tmax, dof)
    phi = np.full(run.size, -np.inf)
    radius = np.full(run.size, np.inf)
    step = np.zeros(run.size)
    damp = np.ones(run.size)                 # length of the next restoring step (1: the full Newton step)
    restore = np.zeros(run.size, dtype=bool)
    m_ref = np.full(run.size, -np.inf)       # the accepted margin at its last rise, and iterations since
    since = np.zeros(run.size, dtype=np.int64)
    active = None
    for it in range(MAX_ITERATIONS):
        keep = np.ones(run.size, dtype=bool)
        if it:
            *rel, evaluated = _model_at(robot, model, geo, tx_c)
            cand = _tangent_data(geo, tx_c, *rel, w_all[run], tmin, tmax, dof)
            good = evaluated & cand["ok"] & np.isfinite(cand["m"]) & np.isfinite(cand["res"])
            phi_c = cand["m"] - MERIT_N_PER_N * cand["res"]
            # accepted: no loss of merit, or half the residual, or for a restoring step (below) of length damp a
            # sufficient decrease of the residual (Armijo: a short enough step along Newton's direction gives one)
            accept = good & ((phi_c >= phi - 1e-12 * (1.0 + np.abs(phi))) | (cand["res"] <= 0.5 * acc["res"])
                             | (restore & (cand["res"] <= (1.0 - 0.5 * damp) * acc["res"])))
            _put(acc, accept, cand)
            phi = np.where(accept, phi_c, phi)
            radius = np.where(accept, 2.0 * radius, 0.25 * step)    # grow after a success, shrink after a failure
            # a rejected restoring step is halved next time (the full one again could only repeat itself)
            damp = np.where(accept, 1.0, np.where(restore, 0.5 * damp, 1.0))
            restore = ~accept & (acc["res"] > WRENCH_TOL)     # a balanced point needs no restoring step
            keep = np.isfinite(phi)                  # the first exact point of a cable the model cannot take
        else:
            restore = np.zeros(run.size, dtype=bool)
        x, active, solved = _solve_lp(acc["a"], acc["b"], acc["lam0"], acc["ok"], active, scale)
        keep &= solved                                                # LP on the accepted tangents
        if it:
            g = x[:, -1] - acc["m"]
            # a distribution counts only with every tension on the taut side of its minimum over Tx (dT/dTx > 0 at
            # both ends, the planner's branch, statics/structure.py): the other branch is a cable hundreds of metres
            # long hanging far below the platform (Tx < 1 N), which the iteration near the walls can reach
            balanced = (acc["res"] <= WRENCH_TOL) & acc["taut"]
            # a stall: STALL iterations without the accepted margin rising by MARGIN_TOL_N (a flat optimum whose
            # trust region only oscillates) ends a balanced point as the iteration bound would, gap recorded
            rose = acc["m"] > m_ref + MARGIN_TOL_N
            m_ref = np.where(rose, acc["m"], m_ref)
            since = np.where(rose, 0, since + 1)
            done = keep & balanced & ((g <= MARGIN_TOL_N) | (radius <= RADIUS_MIN_N) | (since >= STALL)
                                      | (it == MAX_ITERATIONS - 1))
            if _TRACE is not None:
                _TRACE.append((it, run.copy(), acc["res"].copy(), g.copy(), acc["m"].copy(), radius.copy(),
                               acc["taut"].copy()))
            # the best exactly balanced distribution seen: the answer of a point that stops without converging
            better = keep & balanced & (acc["m"] > best_m[run])
            if better.any():
                k = run[better]
                best_m[k], best_gap[k] = acc["m"][better], np.maximum(g[better], 0.0)
                best["tx_N"][k], best["tz_N"][k], best["length_m"][k] = (acc[v][better] for v in
                                                                         ("tx", "tz", "length"))
            if done.any():
                k = run[done]
                margin[k] = acc["m"][done]
                resolved[k] = True
                gap[k] = np.maximum(g[done], 0.0)
                state["tx_N"][k], state["tz_N"][k], state["length_m"][k] = (acc[v][done] for v in
                                                                            ("tx", "tz", "length"))
            # still off the taut branch after TAUT_BY iterations: such a point crawls toward a distribution that
            # cannot count (cables hundreds of metres long at Tx ~ 1 N) until the bound; it is given up now
            keep &= ~done & (radius > RADIUS_MIN_N) & (damp >= DAMP_MIN) & (acc["taut"] | (it < TAUT_BY))
        boxed = np.flatnonzero(np.isfinite(radius) & keep)
        if boxed.size:
            ab, bb = _box_rows(acc["lam0"][boxed], radius[boxed])
            x[boxed], _, solved_b = _solve_lp(np.concatenate([acc["a"][boxed], ab], axis=1),
                                              np.concatenate([acc["b"][boxed], bb], axis=1), acc["lam0"][boxed],
                                              acc["ok"][boxed], None, scale)
            keep[boxed] &= solved_b
        lam = x[:, :-1]
        step = np.abs(lam - acc["lam0"]).max(axis=1)
        # after a rejected step, first restore the balance at the accepted point (a Newton step on the wrench alone)
        lam = np.where(restore[:, None], acc["lam0"], lam)
        step = np.where(restore, radius / 0.25, step)
        tx_new = acc["t0"] + (acc["basis"] @ lam[..., None])[..., 0]
        tx_new = np.where(restore[:, None], acc["tx"] + damp[:, None] * (tx_new - acc["tx"]), tx_new)
        # the catenary needs Tx > 0: a point whose optimum slackens a cable is not resolved (far infeasible), nor
        # one whose margin is below -max(tension_max) (reported as that floor)
        keep &= (acc["ok"] & np.all(np.isfinite(tx_new), axis=1) & np.all(tx_new > TX_FLOOR_N, axis=1)
                 & (x[:, -1] > floor))
        if not keep.any():
            break
        idx = np.flatnonzero(keep)
        run, geo, acc = run[idx], _subset(geo, idx), _take(acc, idx)
        tx_c, active, phi, radius, step = tx_new[idx], active[idx], phi[idx], radius[idx], step[idx]
        damp, restore, m_ref, since = damp[idx], restore[idx], m_ref[idx], since[idx]
    late = ~resolved & np.isfinite(best_m)
    if late.any():
        margin[late], gap[late], resolved[late] = best_m[late], best_gap[late], True
        for v in state:
            state[v][late] = best[v][late]
    return margin, resolved, state, gap


def _box_rows(lam_c: np.ndarray, radius: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows of |lam - lam_c|_inf <= radius (the trust region; no m): a (N, 2r, r + 1), b (N, 2r)."""
    n_s, r = lam_c.shape
    a = np.zeros((n_s, 2 * r, r + 1))
    a[:, :r, :r] = np.eye(r)
    a[:, r:, :r] = -np.eye(r)
    return a, np.concatenate([lam_c + radius[:, None], radius[:, None] - lam_c], axis=1)


def _stiffness_compiled(robot: Robot, poses: np.ndarray, tx: np.ndarray, tz: np.ndarray, length: np.ndarray,
                        geo: CableGeometry | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """K (N, dof, dof), stable, kmin_Npm, f1_hz at equilibria of ONE orientation (poses (N, 6) sharing their
    angles) by ``kernel.stiffness_batch``: ``simulate.energy_hessian`` and ``stiffness.modal`` point by point."""
    from ..conventions import rotation_matrix
    from ..statics.geometry import skew
    from ..statics.stiffness import mass_matrix
    from ..statics.wrench import euler_rate_matrix
    from .kernel import stiffness_batch

    dof = robot.dof
    ang = poses[:1, 3:6]
    e_mat = euler_rate_matrix(ang)[0]
    t_mat = np.eye(dof)
    if dof == 6:
        t_mat[3:, 3:] = e_mat.T
    weight_term = np.zeros((3, 3))
    if robot.platform.type == "rigid":
        r_c = rotation_matrix(ang)[0] @ robot.com_platform_m
        weight = np.array([0.0, 0.0, robot.platform.mass_kg * robot.gravity_mps2])
        weight_term = skew(weight) @ np.cross(e_mat.T, r_c[None, :]).T
    linv = np.linalg.inv(np.linalg.cholesky(mass_matrix(robot, ang))[0])
    geo = cable_geometry(robot, poses) if geo is None else geo
    n_s = poses.shape[0]
    k_o, kmin, f1 = np.empty((n_s, dof, dof)), np.empty(n_s), np.empty(n_s)
    stable = np.empty(n_s, dtype=bool)
    c = np.ascontiguousarray
    stiffness_batch(c(geo.horizontal), c(geo.arm_world_m), c(geo.span_m), c(tx, dtype=float), c(tz, dtype=float),
                    c(length, dtype=float), robot.weight_per_length_Npm, 1.0 / robot.stiffness_N, c(e_mat), t_mat,
                    c(weight_term), c(linv), k_o, kmin, f1, stable)
    return k_o, stable, kmin, f1


def evaluate_points(robot: Robot, model, positions_m: np.ndarray, orientations_rad: np.ndarray) -> PointResult:
    """Evaluate grid points (N, 3) at every orientation (n_o, 3): a point counts only if every orientation
    holds. Stiffness and frequencies at the most robust tensions (``statics.stiffness``)."""
    from ..statics.simulate import energy_hessian
    from ..statics.stiffness import modal

    pos = np.atleast_2d(np.asarray(positions_m, float))
    n_s = pos.shape[0]
    floor = -float(np.max(robot.tension_max_N))
    margin = np.full(n_s, np.inf)
    stable = np.ones(n_s, dtype=bool)
    resolved = np.ones(n_s, dtype=bool)
    kmin = np.full(n_s, np.inf)
    f1 = np.full(n_s, np.inf)
    gap = np.zeros(n_s)
    state = None
    for ang in np.atleast_2d(np.asarray(orientations_rad, float)):
        poses = np.zeros((n_s, 6))
        poses[:, :3] = pos
        poses[:, 3:] = ang if robot.dof == 6 else 0.0
        geo = cable_geometry(robot, poses)
        m, res, state, g = most_robust(robot, model, poses, geo)
        gap = np.maximum(gap, np.where(res, g, 0.0))
        margin = np.minimum(margin, np.where(res, m, floor))
        resolved &= res
        st = np.zeros(n_s, dtype=bool)
        km = np.zeros(n_s)
        fr = np.zeros(n_s)
        # K and the modes only where the point can hold (feasible): elsewhere they describe no usable state
        k = np.flatnonzero(res & (m >= -FEASIBLE_TOL_N))
        if k.size and COMPILED and not robot.has_pulleys:
            stab, kmn, f1k = _stiffness_compiled(robot, poses[k], state["tx_N"][k], state["tz_N"][k],
                                                 state["length_m"][k], _subset(geo, k))[1:]
            st[k], km[k], fr[k] = stab, kmn, np.where(stab, f1k, 0.0)
        elif k.size:
            hess = energy_hessian(robot, poses[k], state["tx_N"][k], state["tz_N"][k], state["length_m"][k])
            mod = modal(robot, poses[k], hess)
            st[k], km[k], fr[k] = mod.stable, mod.kmin_Npm, np.where(mod.stable, mod.f1_hz, 0.0)
        stable &= st
        kmin = np.minimum(kmin, km)
        f1 = np.minimum(f1, fr)
    margin = np.maximum(margin, floor)
    return PointResult(margin_N=margin, feasible=margin >= -FEASIBLE_TOL_N, stable=stable & resolved,
                       kmin_Npm=kmin, f1_hz=f1, resolved=resolved, gap_N=gap, tx_N=state["tx_N"], tz_N=state["tz_N"],
                       length_m=state["length_m"])
