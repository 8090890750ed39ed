"""Time-optimal motion along a smooth path with toppra, under velocity, acceleration and tension limits.

Path. The platform stops at the start, at the last waypoint, at every dwell, with ``stop_at_waypoints: true``
(the default) at every waypoint, and where the exact path has to stop (``path.geometric_stops``): the waypoints are
cut into pieces between stops. Each piece is the C2 path of ``path.py`` (monotone quintic Hermite pieces through
the waypoints without a tolerance, corner blends within the others'), with s the chord length of the pose steps
scaled by the velocity limits (s_i - s_{i-1} = |(q_i - q_{i-1}) / v_max|, in seconds at full speed).

Constraints at every grid point of s (toppra's canonical linear form a u + b x + c = v, F v <= g, u = s_ddot,
x = s_dot^2):
- velocity |q' s_dot| <= v_max and acceleration |q' s_ddot + q'' s_dot^2| <= a_max per axis;
- tensions (with a robot): the required wrench, inertia included, is A s_ddot + B s_dot^2 + C exactly
  (statics.wrench.path_wrench_coefficients) and must lie in the zonotope of producible wrenches given by
  structure_fn (tension.unit_facets, certify.grid_tension), so that a tension distribution within the box exists.

toppra enforces these only at its grid points. Two measures keep them on the output samples: a margin (limits
and tension box half-widths shrunk by MARGIN on the grid) and a check of every output sample (velocity,
acceleration, and the required wrench recomputed from the sampled pose, velocity and acceleration against the
half-spaces at the sampled pose). A violation is fixed by slowing the piece uniformly by k >= 1: velocities scale
by 1/k, accelerations by 1/k^2, and the dynamic part of the wrench by 1/k^2 (W_k = C + (W - C) / k^2), which is
exact at the same path point and gives k in closed form; then the piece is resampled and checked again.
Each piece's duration is also rounded up to whole sample periods, by the same uniform slow-down.
"""
from __future__ import annotations

import contextlib
import logging
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..conventions import POSE_AXES
from ..description.robot import Robot
from ..description.trajectory import TrajectorySpec
from ..registry import GENERATORS
from ..errors import InfeasiblePlanError, InputError, TrajectoryFileError
from ..statics.wrench import required_wrench
from .checks import where
from .samples import Samples, build_samples, steps
from .path import Path, build_path, chord_knots, geometric_stops, waypoint_tolerances
from .certify import (GridTension, cell_margins, grid_tension, grid_tensions, structure_at, toppra_rows,
                      wrench_deviation)
from .tension import straight_structure, time_scale_needed

MARGIN = 0.005          # relative margin on limits and tension half-widths at toppra's grid points
GRID_STEP = 0.02        # path-parameter step (s at full speed) of toppra's grid
MIN_GRID = 100          # grid points per piece, at least
JERK_WIDEN = 2          # widenings of the jerk-limiting window before slowing a piece down
PIECE_GRID = 8          # grid cells per polynomial piece of the path, at least
MAX_GRID = 40000
MAX_REFINE = 6          # resample-and-check rounds per piece
_TOL = 1e-9
_CHUNK = 2000          # samples per tension check (cache-sized: 2.5x faster than 20000)


@dataclass(frozen=True)
class _Piece:
    first: int            # index in poses (0 = start) of the piece's first pose
    last: int             # index in poses of the piece's last pose (a stop)
    spline: Path          # the geometric path q(s) (path.py)
    knots: np.ndarray     # s of the piece's poses
    grid: np.ndarray      # toppra grid s_i
    sd: np.ndarray        # s_dot at the grid
    t_grid: np.ndarray    # time at the grid points, s
    knot_index: np.ndarray  # grid index of every knot
    tension: GridTension | None  # tension data at the grid (with a structure)


@contextlib.contextmanager
def _quiet_toppra():
    """toppra logs warnings on infeasible instances; cdpm reports them as errors instead."""
    logger = logging.getLogger("toppra")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(level)


def generate_toppra(spec: TrajectorySpec, rate_hz: float, robot: Robot | None = None,
                    structure_fn=None) -> Samples:
    """Sample the toppra trajectory of spec at rate_hz (see the module docstring).

    With a robot, the tension limits apply (structure_fn, or straight cables within the robot's tension limits when
    structure_fn is None); without, only the velocity and acceleration limits.
    """
    poses, limits = GENERATORS.get("toppra").validate(spec)
    src = where(spec)
    if structure_fn is not None and robot is None:
        raise InputError(f"{src}: toppra's tension limits need the robot (mass and inertia) besides the structure")
    if robot is not None and structure_fn is None:
        structure_fn = straight_structure(robot)
    n_wp = len(spec.waypoints)
    stops = np.ones(n_wp + 1, dtype=bool)
    if not spec.stop_at_waypoints:
        stops[1:-1] = [w.dwell_s > 0 for w in spec.waypoints[:-1]]
        stops |= geometric_stops(spec, poses, stops, limits["velocity"])
    stop_idx = np.flatnonzero(stops)

    arrival_t = np.empty(n_wp)
    on_grid = np.ones(n_wp, dtype=bool)
    chunks_p, chunks_v, chunks_a = [], [], []
    k0 = 0                                   # sample index of the current piece's start
    arrival_steps = np.empty(n_wp, dtype=np.int64)
    end_steps = np.empty(n_wp, dtype=np.int64)
    pairs = [(int(a), int(b)) for a, b in zip(stop_idx[:-1], stop_idx[1:])]
    grids = [_piece_grid(spec, poses, first, last, limits) for first, last in pairs]
    tensions = _grid_tensions(spec, robot, structure_fn, pairs, grids)
    with _quiet_toppra():
        for (first, last), grid, tension in zip(pairs, grids, tensions):
            piece = _solve_piece(spec, poses, first, last, limits, robot, structure_fn, grid, tension)
            target = _piece_target_duration(spec, piece)
            p, v, a, knot_t = _sample_piece(spec, piece, rate_hz, limits, robot, structure_fn, target)
            n_steps = p.shape[0] - 1
            chunks_p.append(p[:-1])
            chunks_v.append(v[:-1])
            chunks_a.append(a[:-1])
            for j in range(first + 1, last + 1):
                t_arr = k0 / rate_hz + knot_t[j - first]
                arrival_t[j - 1] = t_arr
                arrival_steps[j - 1] = int(np.rint(t_arr * rate_hz))
                on_grid[j - 1] = j == last
                end_steps[j - 1] = arrival_steps[j - 1]
            arrival_steps[last - 1] = k0 + n_steps
            arrival_t[last - 1] = (k0 + n_steps) / rate_hz
            k0 += n_steps
            dwell = steps(spec.waypoints[last - 1].dwell_s, rate_hz)
            if dwell:
                chunks_p.append(np.broadcast_to(poses[last], (dwell, 6)))
                chunks_v.append(np.zeros((dwell, 6)))
                chunks_a.append(np.zeros((dwell, 6)))
            k0 += dwell
            end_steps[last - 1] = k0
    chunks_p.append(poses[-1][None])
    chunks_v.append(np.zeros((1, 6)))
    chunks_a.append(np.zeros((1, 6)))
    pose = np.concatenate(chunks_p)
    vel = np.concatenate(chunks_v)
    acc = np.concatenate(chunks_a)
    return build_samples("toppra", rate_hz, poses[1:], arrival_steps, end_steps, pose, vel, acc,
                         waypoint_times_s=arrival_t, on_grid=on_grid)


def _piece_target_duration(spec: TrajectorySpec, piece: _Piece) -> float | None:
    """The file's duration for a piece (sum over its segments), None when it gives none."""
    durations = [spec.waypoints[j - 1].duration_s for j in range(piece.first + 1, piece.last + 1)]
    if all(d is None for d in durations):
        return None
    if any(d is None for d in durations):
        j = piece.first + 1 + [d is None for d in durations].index(True)
        raise TrajectoryFileError(f"{where(spec)}: waypoints[{j - 1}].duration is missing: toppra needs a duration "
                                  f"on every waypoint between two stops, or on none")
    return float(sum(durations))


@dataclass(frozen=True)
class _Grid:
    q: np.ndarray               # the piece's poses
    knots: np.ndarray
    spline: Path
    grid: np.ndarray            # toppra grid s_i
    knot_index: np.ndarray
    derivs: list                # the path's derivatives at the grid up to its degree (the certificate's bounds)


def _piece_grid(spec, poses, first, last, limits) -> _Grid:
    """The geometric path of a piece and toppra's grid on it."""
    q = poses[first:last + 1]
    knots = chord_knots(q, limits["velocity"])
    spline = build_path(q, knots, waypoint_tolerances(spec, first, last))
    n_grid = int(np.clip(np.ceil(knots[-1] / GRID_STEP), MIN_GRID, MAX_GRID))
    # Every piece of the path gets PIECE_GRID cells at least: a short piece bends within a few mm of s, where
    # toppra (which keeps the limits at grid points only) would otherwise miss its curvature.
    b = spline.breaks
    short = np.flatnonzero(np.diff(b) < PIECE_GRID * GRID_STEP)
    sub = b[short, None] + np.diff(b)[short, None] * (np.arange(1, PIECE_GRID) / PIECE_GRID)
    grid = np.unique(np.concatenate([np.linspace(0.0, knots[-1], n_grid + 1), b, sub.ravel()]))
    # The certificate's bounds need every derivative of the path's polynomial on each cell (the grid holds the
    # breaks): up to its degree.
    poly = getattr(spline, "poly", spline)                  # a scipy PPoly (CubicSpline is one)
    derivs = [poly(grid, k) for k in range(poly.c.shape[0])]
    return _Grid(q=q, knots=knots, spline=spline, grid=grid, knot_index=np.searchsorted(grid, knots), derivs=derivs)


def _grid_tensions(spec, robot, structure_fn, pairs, grids) -> list:
    """Every piece's tension data at its grid (certify.grid_tensions: all pieces in one batch), None without a
    structure. A structure error names the first piece where it occurs."""
    if structure_fn is None:
        return [None] * len(grids)
    try:
        return grid_tensions(robot, structure_fn, [g.derivs for g in grids], [g.grid for g in grids])
    except InfeasiblePlanError:
        pass
    out = []
    for (first, last), g in zip(pairs, grids):              # locate the piece (the batch does not say which)
        try:
            out.append(grid_tension(robot, structure_fn, g.derivs, g.grid))
        except InfeasiblePlanError as err:
            raise InfeasiblePlanError(f"{where(spec)}: on the way to waypoints[{last - 1}], {err}") from None
    return out


def _solve_piece(spec, poses, first, last, limits, robot, structure_fn, pg: _Grid | None = None,
                 tension: GridTension | None = None) -> _Piece:
    import toppra as ta  # heavy: imported only here
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    pg = _piece_grid(spec, poses, first, last, limits) if pg is None else pg
    knots, spline, grid, knot_index = pg.knots, pg.spline, pg.grid, pg.knot_index
    path = _toppra_path(ta, spline)
    shrink = 1.0 - MARGIN
    cons = list(_kinematic_constraints(np.asarray(limits["velocity"], float).tobytes(),
                                       np.asarray(limits["acceleration"], float).tobytes(), shrink))
    if structure_fn is not None:
        if tension is None:
            try:
                tension = grid_tension(robot, structure_fn, pg.derivs, grid)
            except InfeasiblePlanError as err:
                raise InfeasiblePlanError(f"{where(spec)}: on the way to waypoints[{last - 1}], {err}") from None
        rows = toppra_rows(tension, pg.derivs[1], pg.derivs[2], limits["velocity"], limits["acceleration"], shrink)
        if rows is not None:
            cons.append(_wrench_constraint(constraint, grid, rows))
    instance = algo.TOPPRA(cons, path, gridpoints=grid, solver_wrapper="seidel")
    sdd, sd, _ = instance.compute_parameterization(0.0, 0.0)
    if sd is None or not np.isfinite(sd).all():
        _raise_infeasible(spec, poses, first, knots, grid, spline, instance)
    sd = np.maximum(np.asarray(sd, dtype=float), 0.0)
    sd[0] = sd[-1] = 0.0
    ds = np.diff(grid)
    mean = sd[:-1] + sd[1:]
    if (mean <= 0).any():
        i = int(np.flatnonzero(mean <= 0)[0])
        _raise_at(spec, poses, first, knots, grid[i], spline, "the platform cannot move there within the limits")
    t_grid = np.concatenate([[0.0], np.cumsum(2.0 * ds / mean)])
    return _Piece(first=first, last=last, spline=spline, knots=knots, grid=grid, sd=sd, t_grid=t_grid,
                  knot_index=knot_index, tension=tension)


@lru_cache(maxsize=8)
def _kinematic_constraints(v_bytes: bytes, a_bytes: bytes, shrink: float) -> tuple:
    """toppra's velocity and acceleration constraints (shared by every piece: they hold no per-path state, and
    building them formats the limits into strings, ~1 ms each)."""
    import toppra.constraint as constraint

    v, a = np.frombuffer(v_bytes), np.frombuffer(a_bytes)
    return (constraint.JointVelocityConstraint(np.column_stack([-v, v]) * shrink),
            constraint.JointAccelerationConstraint(np.column_stack([-a, a]) * shrink,
                                                   discretization_scheme=constraint.DiscretizationType.Interpolation))


def _toppra_path(ta, path: Path):
    """path as toppra's geometric path (its PPoly and two derivatives, evaluated directly)."""

    class PolyPath(ta.interpolator.AbstractGeometricPath):
        def __init__(self) -> None:
            self._q = (path.poly, path.poly.derivative(1), path.poly.derivative(2))

        def __call__(self, path_positions, order=0):
            return self._q[order](path_positions)

        @property
        def dof(self):
            return 6

        @property
        def path_interval(self):
            return np.array([path.knots[0], path.knots[-1]])

    return PolyPath()


def _wrench_constraint(constraint, grid: np.ndarray, rows: tuple[np.ndarray, np.ndarray, np.ndarray]):
    """toppra constraint a u + b x + c <= 0 per grid point (rows (N + 1, K), certify.toppra_rows): the required
    wrench lies in the shrunk zonotope of producible wrenches."""
    a, b, c = rows

    class WrenchConstraint(constraint.LinearConstraint):
        def __init__(self) -> None:
            super().__init__()
            self.identical = True
            self.set_discretization_type(constraint.DiscretizationType.Collocation)
            self._format_string = "    Cable tension limits (zonotope of producible wrenches)\n"

        def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
            if gridpoints.shape != grid.shape or not np.array_equal(gridpoints, grid):
                raise ValueError("the tension rows were computed on another grid")
            k = a.shape[1]
            return a, b, c, np.eye(k), np.zeros(k), None, None

    return WrenchConstraint()


def _sample_piece(spec, piece: _Piece, rate_hz: float, limits, robot, structure_fn, target: float | None):
    """Samples of one piece on the rate grid, checked and slowed until every sample keeps the limits.

    Returns pose, vel, acc (n_steps + 1, 6) and the time of every knot of the piece from its start (s).
    With jerk limits, the time law is toppra's smoothed (jerk_time_law.py).
    """
    if "jerk" in limits:
        return _sample_piece_jerk(spec, piece, rate_hz, limits, robot, structure_fn, target)
    T = float(piece.t_grid[-1])
    k = _check_target(spec, piece, target, T)
    for _ in range(MAX_REFINE):
        n_steps = steps(k * T, rate_hz)
        k = n_steps / (rate_hz * T)
        p, v, a, cell, s_path = _evaluate(piece, np.arange(n_steps + 1) / (rate_hz * k))
        v /= k
        a /= k * k
        need = _needed_slowdown(spec, piece, p, v, a, limits, robot, structure_fn, rate_hz, k, cell, s_path)
        if need <= 1.0 + _TOL:
            return p, v, a, piece.t_grid[piece.knot_index] * k
        k *= need * (1.0 + 1e-3)    # a little more: resampled, the peaks between samples move
    raise InfeasiblePlanError(f"{where(spec)}: toppra's motion to waypoints[{piece.last - 1}] keeps exceeding the "
                              f"limits between grid points after {MAX_REFINE} slow-downs")


def _check_target(spec, piece: _Piece, target: float | None, T: float) -> float:
    """The uniform slow-down making the piece last the file's duration (1 without one); exit 2 if too short."""
    if target is None:
        return 1.0
    if target < T * (1.0 - 1e-9):
        names = (f"waypoints[{piece.last - 1}].duration" if piece.last - piece.first == 1 else
                 f"the durations of waypoints[{piece.first}..{piece.last - 1}]")
        raise TrajectoryFileError(f"{where(spec)}: {names} = {target:g} s is too short: the time-optimal motion "
                                  f"within the limits needs {T:.6g} s")
    return target / T


def _sample_piece_jerk(spec, piece: _Piece, rate_hz: float, limits, robot, structure_fn, target: float | None):
    """_sample_piece with jerk limits: toppra's time law smoothed by a moving average (jerk_time_law.py), every
    sample checked (velocity, acceleration, jerk, their finite differences, tensions exactly), slowed uniformly."""
    from .jerk_time_law import SmoothedLaw, initial_width, jerk_slowdown, motion

    width = initial_width(piece.spline, piece.grid, piece.sd, limits["jerk"], limits["acceleration"])
    k = 1.0
    widen = JERK_WIDEN
    for _ in range(MAX_REFINE + JERK_WIDEN):
        law = SmoothedLaw(piece.grid, piece.sd, piece.t_grid, width)
        T = law.duration_s
        if target is not None:
            k = _check_target(spec, piece, target, T)
        n_steps = steps(k * T, rate_hz)
        k = n_steps / (rate_hz * T)
        p, v, a, j = motion(piece.spline, law, np.arange(n_steps + 1) / rate_hz, k)
        v[[0, -1]] = 0.0
        a[[0, -1]] = 0.0
        # Kinematics first: the exact tension check of every sample is the expensive part, done once they pass.
        need = _needed_slowdown(spec, piece, p, v, a, limits, robot, None, rate_hz, k)
        need_j = jerk_slowdown(a, j, limits["jerk"], rate_hz)
        if max(need, need_j) <= 1.0 + _TOL and structure_fn is not None:
            need = _needed_slowdown(spec, piece, p, v, a, limits, robot, structure_fn, rate_hz, k)
        if max(need, need_j) <= 1.0 + _TOL:
            return p, v, a, law.times_at(piece.knots, np.arange(n_steps + 1) / (rate_hz * k)) * k
        if need <= 1.0 + _TOL and widen and target is None:
            # Only the jerk: a wider window (jerk ~ 1 / width where the acceleration changes) costs its width
            # once, a slow-down (jerk / k^3) costs (k - 1) of the whole piece.
            width *= min(need_j ** 3, 4.0) * (1.0 + 1e-3)
            widen -= 1
            continue
        k *= max(need, need_j) * (1.0 + 1e-3)
    raise InfeasiblePlanError(f"{where(spec)}: toppra's jerk-limited motion to waypoints[{piece.last - 1}] keeps "
                              f"exceeding the limits after {MAX_REFINE} slow-downs")


def _evaluate(piece: _Piece, tau: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pose and its first two time derivatives at toppra times tau, with constant s_ddot between grid points,
    each sample's cell (grid interval index) and path parameter s."""
    grid, sd, tg = piece.grid, piece.sd, piece.t_grid
    ds = np.diff(grid)
    sdd = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)          # consistent with the grid's s_dot
    i = np.clip(np.searchsorted(tg, tau, side="right") - 1, 0, len(ds) - 1)
    dt = tau - tg[i]
    s = np.minimum(grid[i] + dt * (sd[i] + 0.5 * sdd[i] * dt), grid[i + 1])
    s[-1] = grid[-1]
    sdot = np.maximum(sd[i] + sdd[i] * dt, 0.0)
    sdot[[0, -1]] = 0.0
    q = piece.spline(s)
    q1 = piece.spline(s, 1)
    q2 = piece.spline(s, 2)
    vel = q1 * sdot[:, None]
    acc = q2 * (sdot * sdot)[:, None] + q1 * sdd[i][:, None]
    return q, vel, acc, i, s


def _needed_slowdown(spec, piece, p, v, a, limits, robot, structure_fn, rate_hz, k, cell=None,
                     s_path=None) -> float:
    """Smallest uniform slow-down making every sample keep the limits (1 when they already do).

    Velocity and acceleration: every sample. Tensions: the cells certify.cell_margins certifies (from the
    samples' exact wrench and a bound on the zonotope between grid points) need nothing more; the samples of the
    other cells are checked exactly (their own zonotope)."""
    need = max(1.0, float((np.abs(v) / limits["velocity"]).max()),
               float(np.sqrt((np.abs(a) / limits["acceleration"]).max())))
    # Between samples too: the mean velocity and acceleration over each sample period (finite differences of the
    # samples) keep the limits; a short, sharply curved piece can otherwise peak between two samples.
    dt = 1.0 / rate_hz
    if p.shape[0] > 1:
        need = max(need, float((np.abs(np.diff(p, axis=0)) / (limits["velocity"] * dt)).max()),
                   float(np.sqrt((np.abs(np.diff(v, axis=0)) / (limits["acceleration"] * dt)).max())))
    if structure_fn is None:
        return need
    todo = np.ones(p.shape[0], dtype=bool)
    gt = piece.tension
    if gt is not None and gt.cells is not None and cell is not None and s_path is not None:
        x = piece.sd ** 2 / (k * k)
        u = np.diff(x) / (2.0 * np.diff(piece.grid))
        w = required_wrench(robot, p, v, a, dynamic=True)[:, :robot.dof]
        margin = cell_margins(gt, u, x[:-1], x[1:], wrench_deviation(gt, u, x[:-1], x[1:], cell, s_path, w))
        tol = 1e-9 * (1.0 + float(gt.bound.max()))
        todo = margin[cell] <= tol
    idx = np.flatnonzero(todo)
    return max(need, _exact_tension_need(spec, piece, p, v, a, robot, structure_fn, rate_hz, idx))


def _exact_tension_need(spec, piece, p, v, a, robot, structure_fn, rate_hz, idx: np.ndarray) -> float:
    """Slow-down the samples idx need for their required wrench to be producible (exact, per sample)."""
    dof = robot.dof
    need = 1.0
    for lo_k in range(0, idx.size, _CHUNK):     # chunks bound the memory of the facet arrays
        sl = idx[lo_k:lo_k + _CHUNK]
        try:
            H, offset, lo, hi = structure_at(structure_fn, p[sl], dof)
        except InfeasiblePlanError as err:
            raise InfeasiblePlanError(f"{where(spec)}: on the way to waypoints[{piece.last - 1}], {err}") from None
        w = required_wrench(robot, p[sl], v[sl], a[sl], dynamic=True)[:, :dof]
        c = required_wrench(robot, p[sl])[:, :dof]
        k2, bad = time_scale_needed(H, offset, lo, hi, c, w - c)
        if bad.any():
            n = int(sl[np.flatnonzero(bad)[0]])
            raise InfeasiblePlanError(
                f"{where(spec)}: the tension limits cannot hold the platform at rest on the way to "
                f"waypoints[{piece.last - 1}], {n / rate_hz:.3f} s into that motion, pose "
                f"[{', '.join(f'{x:.4g}' for x in p[n])}]")
        need = max(need, float(np.sqrt(k2.max())))
    return need


def _raise_infeasible(spec, poses, first, knots, grid, spline, instance) -> None:
    """Locate where toppra failed and raise InfeasiblePlanError."""
    X = instance.compute_feasible_sets()
    bad = np.flatnonzero(~np.isfinite(X).all(axis=1) | (X[:, 1] < X[:, 0] - 1e-9))
    if bad.size:
        _raise_at(spec, poses, first, knots, grid[bad[0]], spline,
                  "the limits cannot hold the platform there even at rest")
    K = instance.compute_controllable_sets(0.0, 0.0)
    bad = np.flatnonzero(~np.isfinite(K).all(axis=1))
    s = grid[bad[-1]] if bad.size else grid[0]
    _raise_at(spec, poses, first, knots, s, spline, "no motion along the path there keeps the limits")


def _raise_at(spec, poses, first, knots, s, spline, why: str) -> None:
    seg = int(np.clip(np.searchsorted(knots, s, side="right") - 1, 0, len(knots) - 2))
    frac = (s - knots[seg]) / (knots[seg + 1] - knots[seg])
    frm = "the start" if first + seg == 0 else f"waypoints[{first + seg - 1}]"
    pose = spline(s)
    raise InfeasiblePlanError(
        f"{where(spec)}: toppra finds no feasible time law {frac:.0%} of the way from {frm} to "
        f"waypoints[{first + seg}], pose [{', '.join(f'{x:.4g}' for x in pose)}] ({', '.join(POSE_AXES)}): {why}")
