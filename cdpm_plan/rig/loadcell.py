"""The emulated rig's load cells from the truth simulator: the anchor tensions of the platform's equilibrium for the
winches' actual unstrained lengths.

The winches (and the emulator's axes) live in the commanded-length domain: an axis at L_cmd has paid out the
unstrained length L = L_cmd + length_offset (the robot file's per-cable offset, docs/calibration.md), so the load
cell adds the offsets before it solves. For lengths L (n,) the platform settles where the exact elastic catenaries close and balance its weight
(statics.simulate.simulate_equilibrium); a load cell at the winch reads the anchor tension
T_A = sqrt(Tx^2 + (Tz + w L)^2) (catenary.anchor_tension). A Newton solve of one sample costs ~1 ms per iteration
in numpy on this machine, too slow for every 2 ms tick of the emulator, so the load cell solves only when the lengths
have moved more than ``resolve_m`` from the last solved equilibrium and in between takes the first-order Taylor
expansion T_A(L) = T_A(L0) + S (L - L0) with the exact sensitivity S = dT_A/dL of that equilibrium (implicit
function theorem on the same equations, ``equilibrium_sensitivity``). The expansion's error is second order in
|L - L0| (measured on the prototype at home: 0.01 N for random changes of 1 mm, 0.04 N at 2 mm, 0.25 N at 5 mm,
against a load-cell noise of 0.5 N). To bound the simulator's share of a core when the winches run fast, solves are
also at least ``min_interval_s`` apart unless the lengths moved more than ``max_extrapolate_m``.
"""
from __future__ import annotations

import time

import numpy as np

from ..description.robot import Robot
from ..errors import CableModelError


def equilibrium_sensitivity(robot: Robot, poses: np.ndarray, tx_N: np.ndarray, tz_N: np.ndarray,
                            length_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Derivatives of an equilibrium with respect to the unstrained lengths, batched over N samples.

    Inputs: equilibrium poses (N, 6) m/rad, forces on the platform tx_N, tz_N (N, n) N, lengths (N, n) m.
    Returns dp_dL (N, dof, n) (m or rad per m), dtx_dL and dtz_dL (N, n, n) (N/m; [k, j, i] = d f_j / d L_i) and
    dTa_dL (N, n, n) the anchor tensions' (N/m). From closure J df + e_L dL - G dp = 0 and balance B df + Wp dp = 0:
    (sum B J^-1 G + Wp) dp = sum_i B_i J_i^-1 e_Li dL_i, df = J^-1 (G dp - e_L dL).
    """
    from ..cable import catenary
    from ..statics.simulate import residual_and_jacobian

    poses = np.atleast_2d(np.asarray(poses, float))
    tx = np.atleast_2d(np.asarray(tx_N, float))
    tz = np.atleast_2d(np.asarray(tz_N, float))
    length = np.atleast_2d(np.asarray(length_m, float))
    dof, n = robot.dof, robot.n_cables
    w = robot.weight_per_length_Npm[None, :]
    _, _, jac, g_mat, b_mat, wp = residual_and_jacobian(robot, poses, tx, tz, length)
    if robot.has_pulleys:     # closures in (Tx, Tz, Lf): L enters only the length row, c3 = wrap + Lf - L
        e_l = np.zeros(tx.shape + (3,))
        e_l[..., 2] = -1.0
    else:
        _, e_l = catenary.end_position_jacobian(tx, tz, length, w, robot.stiffness_N[None, :])   # (N, n, 2)
    kinv = np.linalg.inv(jac)                                                  # (N, n, 2, 2)
    g = g_mat[..., :dof]                                                       # (N, n, 2, dof)
    b = b_mat[:, :dof]                                                         # (N, dof, n, 2)
    red = np.einsum("kdna,knab,knbp->kdp", b, kinv, g) + wp[:, :dof, :dof]
    ke = np.einsum("knab,knb->kna", kinv, e_l)                                 # J^-1 e_L per cable (N, n, 2)
    rhs = np.einsum("kdna,kna->kdn", b, ke)                                    # column i: B_i J_i^-1 e_Li
    dp = np.linalg.solve(red, rhs)                                             # (N, dof, n)
    df = np.einsum("kjab,kjbp,kpi->kjai", kinv, g, dp)                         # (N, n_j, 2, n_i)
    eye = np.eye(n)[None]
    dtx = df[:, :, 0, :] - ke[:, :, 0][:, :, None] * eye
    dtz = df[:, :, 1, :] - ke[:, :, 1][:, :, None] * eye
    if robot.has_pulleys:     # the tension at the exit point: Tz_E = Tz + w Lf
        from ..cable.pulley import hanging_length

        lf = hanging_length(tx, tz, length, w, robot.stiffness_N[None, :], robot.pulley_radius_m[None, :],
                            robot.pulley_sign[None, :])
        dlf = df[:, :, 2, :] - ke[:, :, 2][:, :, None] * eye
        tza = tz + w * lf
        ta = np.hypot(tx, tza)
        dta = (tx[..., None] * dtx + tza[..., None] * (dtz + w[..., None] * dlf)) / ta[..., None]
        return dp, dtx, dtz, dta
    tza = tz + w * length
    ta = np.hypot(tx, tza)
    dta = (tx[..., None] * dtx + tza[..., None] * (dtz + w[..., None] * eye)) / ta[..., None]
    return dp, dtx, dtz, dta


class TruthLoadCell:
    """Load cells reading the truth simulator's anchor tensions for the actual lengths, plus seeded noise.

    ``plan_pose`` (N, 6) and ``plan_length_m`` (N, n) are the plan's; the first call starts the Newton solve from
    the plan pose of the sample whose lengths are nearest to the actual ones, later solves from the previous
    equilibrium moved along its sensitivity. A call takes the axes' actual lengths (n,) m in the commanded domain
    (what the winches were told and the encoders measure; ``robot.length_offset_m`` is added to get the unstrained
    lengths, those of ``plan_length_m``) and returns the anchor tensions (n,) N. ``resolve_m``: length change that triggers a new solve, but not sooner than
    ``min_interval_s`` after the last one unless the change exceeds ``max_extrapolate_m`` (see the module docstring). Raises CableModelError if no equilibrium is found (the emulated rig then stops, a rig fault).
    """

    def __init__(self, robot: Robot, plan_pose: np.ndarray, plan_length_m: np.ndarray, *, noise_N: float = 0.5,
                 seed: int = 0, resolve_m: float = 2e-3, min_interval_s: float = 0.005,
                 max_extrapolate_m: float = 5e-3, max_iterations: int = 40) -> None:
        from .emulator import PlannedLoadCell

        self._robot = robot
        self._pose = np.asarray(plan_pose, float)
        self._finder = PlannedLoadCell(plan_length_m, np.zeros_like(np.asarray(plan_length_m, float)), noise_N=0.0)
        self._noise = float(noise_N)
        self._rng = np.random.default_rng(seed)
        self._resolve_m = float(resolve_m)
        self._min_interval_s = float(min_interval_s)
        self._max_extrapolate_m = max(float(max_extrapolate_m), self._resolve_m)
        self._solved_t = -np.inf
        self._max_iterations = int(max_iterations)
        self._w = robot.weight_per_length_Npm
        self._offset = np.array(robot.length_offset_m, float)     # unstrained = commanded + offset
        self._eq: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None   # pose, tx, tz, L (1, .)
        self._dp = self._dtx = self._dtz = self._dta = None
        self._ta = None
        self.solves = 0          # Newton solves so far (for benchmarks and tests)
        self.calls = 0

    def _solve(self, length: np.ndarray) -> None:
        from ..statics.simulate import simulate_equilibrium

        starts = []
        if self._eq is not None:
            pose, tx, tz, l0 = self._eq
            dl = length - l0[0]
            starts.append((pose + np.pad(self._dp[0] @ dl, (0, 6 - self._robot.dof))[None],
                           tx + (self._dtx[0] @ dl)[None], tz + (self._dtz[0] @ dl)[None]))
        k = self._finder.nearest(length)
        starts.append((self._pose[k:k + 1], None, None))
        res = None
        for pose0, tx0, tz0 in starts:
            if tx0 is not None and np.any(tx0 <= 0):
                continue
            res = simulate_equilibrium(self._robot, length[None], pose0, tx0, tz0, max_iterations=self._max_iterations)
            if res.converged[0]:
                break
        if res is None or not res.converged[0]:
            raise CableModelError(f"truth load cell: no equilibrium for unstrained lengths "
                                  f"{np.round(length, 6).tolist()} m "
                                  f"(started from the plan pose of sample {k})")
        self._eq = (res.poses, res.tx_N, res.tz_N, length[None].copy())
        self._dp, self._dtx, self._dtz, self._dta = equilibrium_sensitivity(self._robot, res.poses, res.tx_N,
                                                                            res.tz_N, length[None])
        self._ta = self._anchor(res.tx_N[0], res.tz_N[0], length)
        self.solves += 1
        self._solved_t = time.monotonic()

    def _anchor(self, tx: np.ndarray, tz: np.ndarray, length: np.ndarray) -> np.ndarray:
        from ..cable import catenary

        if self._robot.has_pulleys:    # at the pulley's exit point (the same along the wrap, at the winch)
            from ..cable.pulley import hanging_length

            r = self._robot
            length = hanging_length(tx, tz, length, self._w, r.stiffness_N, r.pulley_radius_m, r.pulley_sign)
        return catenary.anchor_tension(tx, tz, length, self._w)

    def exact(self, length_m: np.ndarray) -> np.ndarray:
        """Noise-free anchor tensions (n,) N for the axes' commanded-domain lengths (n,) m (the expansion about the
        last solve)."""
        length = np.asarray(length_m, float) + self._offset
        if self._eq is None:
            self._solve(length)
        else:
            moved = float(np.max(np.abs(length - self._eq[3][0])))
            if moved > self._max_extrapolate_m or (moved > self._resolve_m and
                                                   time.monotonic() - self._solved_t >= self._min_interval_s):
                self._solve(length)
        return self._ta + self._dta[0] @ (length - self._eq[3][0])

    def __call__(self, length_m: np.ndarray) -> np.ndarray:
        self.calls += 1
        t = self.exact(length_m)
        return t + self._noise * self._rng.standard_normal(t.shape[0])
