"""Independent references for the cable tests: Irvine's end point in 50-digit decimal arithmetic, and the cable's
equilibrium ODE integrated with scipy."""
from __future__ import annotations

from decimal import Decimal, getcontext

import numpy as np
from scipy.integrate import solve_ivp

G = 9.81
# the paper's two cable sets (Table 1): (rho kg/m, E Pa, A m^2)
EXPERIMENT = (0.09, 3.5e9, 4e-6)
SIMULATION = (0.067, 2e9, 2e-6)


def _asinh(x: Decimal) -> Decimal:
    # asinh(x) = sign(x) ln(|x| + sqrt(x^2 + 1)): no cancellation for either sign
    a = abs(x)
    r = (a + (a * a + 1).sqrt()).ln()
    return r if x >= 0 else -r


def irvine_decimal(tx: float, tz: float, length: float, w: float, ea: float, digits: int = 50):
    """Irvine's end point (ERRATA 1) in the project's convention, evaluated in the original (cancelling) form with
    ``digits`` significant digits: (span, dz) as floats. ea may be inf."""
    getcontext().prec = digits
    tx_d, tz_d, l_d, w_d = (Decimal(repr(float(v))) for v in (tx, tz, length, w))
    inv = Decimal(0) if np.isinf(ea) else 1 / Decimal(repr(float(ea)))
    tza = tz_d + w_d * l_d
    span = tx_d * l_d * inv
    dz = -(tz_d * l_d + w_d * l_d * l_d / 2) * inv
    if w_d == 0:
        t = (tx_d * tx_d + tz_d * tz_d).sqrt()
        span += l_d * tx_d / t
        dz -= l_d * tz_d / t
    else:
        span += tx_d / w_d * (_asinh(tza / tx_d) - _asinh(tz_d / tx_d))
        ta = (tx_d * tx_d + tza * tza).sqrt()
        tb = (tx_d * tx_d + tz_d * tz_d).sqrt()
        dz -= (ta - tb) / w_d
    return float(span), float(dz)


def integrate_cable(tx: float, tz: float, length: float, w: float, ea: float, s_eval=None):
    """Integrate the elastic cable's equilibrium from B (s = 0) to A (s = L): with V(s) = tz + w s the vertical force
    carried at unstrained distance s from B and T = |(tx, V)|, dh/ds = (1 + T/EA) tx/T, dz/ds = (1 + T/EA) V/T.
    Returns (h, z) at s_eval (default: s = L only), origin at B, h toward A."""
    inv = 0.0 if np.isinf(ea) else 1.0 / ea

    def rhs(s, y):
        v = tz + w * s
        t = np.hypot(tx, v)
        k = 1.0 + t * inv
        return [k * tx / t, k * v / t]

    s_eval = np.array([length]) if s_eval is None else np.asarray(s_eval)
    sol = solve_ivp(rhs, (0.0, length), [0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-13, t_eval=s_eval)
    assert sol.success
    return sol.y[0], sol.y[1]
