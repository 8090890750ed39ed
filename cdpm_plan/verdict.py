"""A plan's verdict: FEASIBLE, or MARGINAL with the reasons (docs/verdicts.md). An INFEASIBLE plan never gets
here: the planner raises InfeasiblePlanError (exit 3) with its reason and nothing is written.

Reasons for MARGINAL, each naming the cable (where there is one), the sample and the time:
* ``tension_margin``: the smallest distance of a tension (either end) to its limit is below the threshold
  (``PlanOptions.min_margin_N``; default ``MARGIN_FRACTION`` of each cable's tension range);
* ``time_at_limit``: a cable is within ``AT_LIMIT_N`` of a limit for more than ``AT_LIMIT_FRACTION`` of the path;
* ``stiffness``: the smallest translational stiffness eigenvalue at a verified equilibrium is below the
  gravity-pendulum stiffness m g / H of the platform hung the frame's height H (``stiffness_threshold_Npm``);
* ``actuator``: a winch or cable is above ``actuators.NEAR_FRACTION`` of a limit;
* ``frequency``: the platform's lowest natural frequency f1 at a verified equilibrium is below
  ``PlanOptions.min_frequency_hz`` (``cdpm plan --min-frequency``; no threshold by default).

The tension margin is defined once, here (``tension_margins``): the limits hold at both ends of every cable.
"""
from __future__ import annotations

import math

import numpy as np

from .actuators import near_violations, plan_peaks
from .description.robot import Robot
from .errors import InputError

FEASIBLE, MARGINAL, INFEASIBLE = "FEASIBLE", "MARGINAL", "INFEASIBLE"
MARGIN_FRACTION = 0.01      # default threshold: 1 % of each cable's range tension_max - tension_min
AT_LIMIT_N = 0.5            # a tension this close to a limit is "at the limit"
AT_LIMIT_FRACTION = 0.01    # more than 1 % of the path at a limit is a reason
ROUND_OFF_N = 1e-6          # a margin this little below its threshold is round-off (the solver's -1e-14 N at a limit)
MAX_PRINTED = 6             # reasons printed in the terminal summary (all of them are in plan.json)


def fixed(v: float, digits: int = 2) -> str:
    """v with ``digits`` decimals, never a negative zero (-0.001 shows as 0.00)."""
    text = f"{v:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text


def check_min_margin(min_margin_N: float | None) -> None:
    """InputError unless None or a finite number >= 0 (N)."""
    if min_margin_N is not None and not (math.isfinite(min_margin_N) and min_margin_N >= 0.0):
        raise InputError(f"min_margin_N {min_margin_N:g} N must be a finite number >= 0", key="min_margin_N")


def check_min_frequency(min_frequency_hz: float | None) -> None:
    """InputError unless None or a finite number > 0 (Hz)."""
    if min_frequency_hz is not None and not (math.isfinite(min_frequency_hz) and min_frequency_hz > 0.0):
        raise InputError(f"min_frequency_hz {min_frequency_hz:g} Hz must be a finite number > 0",
                         key="min_frequency_hz")


def tension_margins(plan) -> tuple[np.ndarray, np.ndarray]:
    """(to_min, to_max), each (N, n) in N, positive inside the limits: to_min = min(Tplat, Tanchor) - tension_min,
    to_max = tension_max - max(Tplat, Tanchor). The limits hold at both ends of every cable (the lower end of a
    cable anchored below the platform is its anchor end). The one definition used by plan.json's
    ``tension_margin_N``, the verdict and the report."""
    robot = plan.robot
    to_min = np.minimum(plan.tension_platform_N, plan.tension_anchor_N) - robot.tension_min_N
    to_max = robot.tension_max_N - np.maximum(plan.tension_platform_N, plan.tension_anchor_N)
    return to_min, to_max


def frequency_reason(plan, min_frequency_hz: float | None) -> tuple[dict | None, dict | None]:
    """(details, reason) of the lowest natural frequency against min_frequency_hz: details {f1_hz, sample, t_s,
    threshold_hz} (None when no sample has f1), reason a MARGINAL reason when f1 is below the threshold."""
    f1 = getattr(plan, "f1_hz", None)
    if f1 is None or not np.isfinite(f1).any():
        return None, None
    k = int(np.nanargmin(f1))
    t = float(plan.t_s[k])
    details = {"f1_hz": float(f1[k]), "sample": k, "t_s": t, "threshold_hz": min_frequency_hz}
    if min_frequency_hz is None or not f1[k] < min_frequency_hz:
        return details, None
    return details, _reason("frequency", None, k, t, float(f1[k]), float(min_frequency_hz),
                            f"lowest natural frequency f1 {f1[k]:.4g} Hz at t = {t:.6g} s (sample {k}), below "
                            f"{min_frequency_hz:g} Hz (the cables' own mass and vibration not modelled)")


def default_min_margin_N(robot: Robot) -> np.ndarray:
    """The default margin threshold per cable (n,), N: MARGIN_FRACTION of tension_max - tension_min."""
    return MARGIN_FRACTION * (robot.tension_max_N - robot.tension_min_N)


def stiffness_threshold_Npm(robot: Robot) -> float:
    """m g / H, N/m: the lateral stiffness gravity alone gives the platform hung on a pendulum of the frame's
    height H; a cable robot less stiff than that in some direction is close to losing its stability."""
    height = float(robot.frame_max_m[2] - robot.frame_min_m[2])
    return robot.platform.mass_kg * robot.gravity_mps2 / height if height > 0 else 0.0


def _time_weights(t_s: np.ndarray) -> np.ndarray:
    """Each sample's share of the path's duration (sums to 1; equal shares for a single sample)."""
    n = t_s.shape[0]
    if n < 2 or t_s[-1] <= t_s[0]:
        return np.full(n, 1.0 / max(n, 1))
    edges = np.concatenate([t_s[:1], 0.5 * (t_s[1:] + t_s[:-1]), t_s[-1:]])
    return np.diff(edges) / (t_s[-1] - t_s[0])


def assess(plan, min_margin_N: float | None = None, min_frequency_hz: float | None = None) -> dict:
    """The verdict of a Plan with its reasons and the figures they rest on (JSON-ready, no NaN).

    ``min_margin_N``: threshold on the smallest tension margin, N, the same for every cable (default
    ``plan.options.min_margin_N``, else ``default_min_margin_N``). ``min_frequency_hz``: threshold on the lowest
    natural frequency, Hz (default ``plan.options.min_frequency_hz``; None: not a reason).
    """
    robot, t = plan.robot, plan.t_s
    names = robot.cable_names
    if min_margin_N is None:
        min_margin_N = getattr(plan.options, "min_margin_N", None)
    if min_frequency_hz is None:
        min_frequency_hz = getattr(plan.options, "min_frequency_hz", None)
    check_min_margin(min_margin_N)
    check_min_frequency(min_frequency_hz)
    threshold = default_min_margin_N(robot) if min_margin_N is None else np.full(robot.n_cables, min_margin_N)
    reasons: list[dict] = []
    details: dict = {"min_margin_N": {c: float(v) for c, v in zip(names, threshold)},
                     "at_limit_N": AT_LIMIT_N, "at_limit_fraction": AT_LIMIT_FRACTION}
    if plan.n_samples:
        low, high = tension_margins(plan)
        margin = np.minimum(low, high)
        k, i = np.unravel_index(int(np.argmin(margin)), margin.shape)
        side = "min" if low[k, i] <= high[k, i] else "max"
        value = float(margin[k, i])
        details["smallest_margin"] = {"value_N": value, "cable": names[i], "sample": int(k), "t_s": float(t[k]),
                                      "limit": side}
        per_cable = margin.min(axis=0)
        for j in np.flatnonzero(per_cable < threshold - ROUND_OFF_N):
            kj = int(np.argmin(margin[:, j]))
            reasons.append(_reason("tension_margin", names[j], kj, float(t[kj]), float(per_cable[j]),
                                   float(threshold[j]),
                                   f"cable {names[j]}: tension margin {fixed(float(per_cable[j]))} N to its "
                                   f"{'min' if low[kj, j] <= high[kj, j] else 'max'} at t = {t[kj]:.6g} s "
                                   f"(sample {kj}), below {fixed(float(threshold[j]))} N"))
        near = margin <= AT_LIMIT_N
        fraction = _time_weights(t) @ near
        details["time_at_limit"] = {c: float(f) for c, f in zip(names, fraction)}
        for j in np.flatnonzero(fraction > AT_LIMIT_FRACTION):
            kj = int(np.argmax(near[:, j]))
            reasons.append(_reason("time_at_limit", names[j], kj, float(t[kj]), float(fraction[j]),
                                   AT_LIMIT_FRACTION,
                                   f"cable {names[j]}: within {AT_LIMIT_N:g} N of a tension limit for "
                                   f"{100 * fraction[j]:.1f} % of the path (from t = {t[kj]:.6g} s)"))
    kmin = getattr(plan, "kmin_Npm", None)
    if kmin is not None and np.isfinite(kmin).any():
        k = int(np.nanargmin(kmin))
        limit = stiffness_threshold_Npm(robot)
        details["stiffness"] = {"kmin_Npm": float(kmin[k]), "sample": k, "t_s": float(t[k]),
                                "threshold_Npm": limit}
        if kmin[k] < limit:
            reasons.append(_reason("stiffness", None, k, float(t[k]), float(kmin[k]), limit,
                                   f"smallest stiffness eigenvalue {kmin[k]:.4g} N/m at t = {t[k]:.6g} s "
                                   f"(sample {k}), below m g / H = {limit:.4g} N/m"))
    f_details, f_reason = frequency_reason(plan, min_frequency_hz)
    details["frequency"] = f_details
    if f_reason is not None:
        reasons.append(f_reason)
    peaks = plan_peaks(plan)
    details["actuators"] = [p.as_dict() for p in peaks]
    for p in near_violations(peaks):
        reasons.append(_reason("actuator", p.cable, p.sample, p.t_s, p.value, p.limit, p.describe()) | {
            "check": p.check})
    return {"verdict": MARGINAL if reasons else FEASIBLE, "reasons": reasons, "verdict_details": details}


def _reason(kind: str, cable: str | None, sample: int, t_s: float, value: float, limit: float,
            message: str) -> dict:
    return {"kind": kind, "cable": cable, "sample": sample, "t_s": t_s, "value": value, "limit": limit,
            "message": message}


def summary_lines(s: dict) -> list[str]:
    """The verdict for the terminal: the verdict, the smallest margin with its cable and time, the reasons."""
    if "verdict" not in s:
        return []
    lines = [f"verdict: {s['verdict']}" + (f" ({len(s['reasons'])} reasons)" if s["reasons"] else "")]
    m = s["verdict_details"].get("smallest_margin")
    if m is not None:
        lines.append(f"smallest tension margin: {fixed(m['value_N'])} N to {m['limit']}, cable {m['cable']}, "
                     f"t = {m['t_s']:.6g} s")
    lines += [f"  - {r['message']}" for r in s["reasons"][:MAX_PRINTED]]
    if len(s["reasons"]) > MAX_PRINTED:
        lines.append(f"  ... and {len(s['reasons']) - MAX_PRINTED} more (plan.json: reasons)")
    return lines
