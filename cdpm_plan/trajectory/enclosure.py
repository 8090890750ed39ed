"""Rigorous enclosures of a function and its first two derivatives along a path cell (docs/trajectories.md).

Three layers, each vectorized over numpy arrays (one element per cell and cable):

- ``Interval``: [lo, hi] arithmetic. Every operation returns a superset of the exact range (up to floating
  rounding, which the certificate's relative allowance covers); NaN marks an operation outside its domain (a
  divisor interval containing 0, sqrt of a negative interval...), and a NaN enclosure is no bound.
- ``Jet``: f on a cell as three Intervals, the ranges of f, f' and f'' over the cell (' = d/ds). The rules are
  the pointwise chain and product rules, (f g)'' = f'' g + 2 f' g' + f g'', phi(f)'' = phi''(f) f'^2 + phi'(f) f'',
  each factor replaced by its range: the result contains the range of the exact derivative.
- ``Dual``: a value and its partial derivatives with respect to a few unknowns (for the implicit-function
  theorem), whose components are Jets: the partials' ranges and derivatives along the cell.

Univariate functions are ``Fn`` objects holding enclosures of their derivatives of every order needed (a Dual of
Jets needs phi up to phi''').
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

_NAN = float("nan")


class Interval:
    """[lo, hi] per element (arrays of one shape); NaN in either end: no enclosure."""

    __slots__ = ("lo", "hi")
    __array_ufunc__ = None          # numpy defers to the reflected operators

    def __init__(self, lo, hi=None) -> None:
        self.lo = np.asarray(lo, dtype=float)
        self.hi = self.lo if hi is None else np.asarray(hi, dtype=float)

    @staticmethod
    def sym(r) -> "Interval":
        """[-r, r]."""
        r = np.asarray(r, dtype=float)
        return Interval(-r, r)

    def mag(self) -> np.ndarray:
        """max |x| over the interval (NaN stays NaN)."""
        return np.maximum(np.abs(self.lo), np.abs(self.hi))

    def mig(self) -> np.ndarray:
        """min |x| over the interval."""
        return np.where((self.lo <= 0) & (self.hi >= 0), 0.0, np.minimum(np.abs(self.lo), np.abs(self.hi)))

    def __add__(self, o):
        if isinstance(o, (Jet, Dual)):
            return NotImplemented
        if isinstance(o, Interval):
            return Interval(self.lo + o.lo, self.hi + o.hi)
        return Interval(self.lo + o, self.hi + o)

    __radd__ = __add__

    def __neg__(self):
        return Interval(-self.hi, -self.lo)

    def __sub__(self, o):
        if isinstance(o, (Jet, Dual)):
            return NotImplemented
        if isinstance(o, Interval):
            return Interval(self.lo - o.hi, self.hi - o.lo)
        return Interval(self.lo - o, self.hi - o)

    def __rsub__(self, o):
        return Interval(o - self.hi, o - self.lo)

    def __mul__(self, o):
        if isinstance(o, (Jet, Dual)):
            return NotImplemented
        if not isinstance(o, Interval):
            o = np.asarray(o, dtype=float)
            with np.errstate(invalid="ignore"):
                a, b = self.lo * o, self.hi * o
            return Interval(np.minimum(a, b), np.maximum(a, b))
        with np.errstate(invalid="ignore"):       # 0 * inf: no bound (NaN)
            p = (self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi)
            return Interval(np.minimum(np.minimum(p[0], p[1]), np.minimum(p[2], p[3])),
                            np.maximum(np.maximum(p[0], p[1]), np.maximum(p[2], p[3])))

    __rmul__ = __mul__

    def recip(self) -> "Interval":
        bad = ~((self.lo > 0) | (self.hi < 0))
        with np.errstate(divide="ignore", invalid="ignore"):
            return Interval(np.where(bad, _NAN, 1.0 / self.hi), np.where(bad, _NAN, 1.0 / self.lo))

    def __truediv__(self, o):
        if isinstance(o, (Jet, Dual)):
            return NotImplemented
        if isinstance(o, Interval):
            return self * o.recip()
        return self * (1.0 / np.asarray(o, dtype=float))

    def __rtruediv__(self, o):
        return self.recip() * o

    def sqr(self) -> "Interval":
        lo2, hi2 = self.lo * self.lo, self.hi * self.hi
        return Interval(np.where((self.lo <= 0) & (self.hi >= 0), 0.0, np.minimum(lo2, hi2)), np.maximum(lo2, hi2))

    def hull(self, o: "Interval") -> "Interval":
        return Interval(np.minimum(self.lo, o.lo), np.maximum(self.hi, o.hi))

    def valid(self) -> np.ndarray:
        return np.isfinite(self.lo) & np.isfinite(self.hi) & (self.lo <= self.hi)


def monotone(f: Callable[[np.ndarray], np.ndarray], increasing: bool = True, domain_lo: float = -math.inf,
             open_lo: bool = False) -> Callable[[Interval], Interval]:
    """Enclosure of a monotone f on its domain (x > domain_lo if open_lo, else >=): the values at the ends."""
    def enc(x: Interval) -> Interval:
        bad = (x.lo <= domain_lo) if open_lo else (x.lo < domain_lo)
        with np.errstate(all="ignore"):
            a, b = f(np.where(bad, 1.0, x.lo)), f(np.where(bad, 1.0, x.hi))
        lo, hi = (a, b) if increasing else (b, a)
        return Interval(np.where(bad, _NAN, lo), np.where(bad, _NAN, hi))
    return enc


@dataclass(frozen=True)
class Fn:
    """A univariate function by enclosures of its derivatives: derivs[k](X) contains phi^(k)(X)."""

    name: str
    derivs: tuple

    def order(self, k: int) -> Callable[[Interval], Interval]:
        if k >= len(self.derivs):
            raise ValueError(f"{self.name}: no enclosure of derivative {k}")
        return self.derivs[k]


def _cosh_enc(x: Interval) -> Interval:
    with np.errstate(over="ignore"):
        a, b = np.cosh(x.lo), np.cosh(x.hi)
    return Interval(np.where((x.lo <= 0) & (x.hi >= 0), 1.0, np.minimum(a, b)), np.maximum(a, b))


_sinh_enc = monotone(np.sinh)

SINH = Fn("sinh", (_sinh_enc, _cosh_enc, _sinh_enc, _cosh_enc))
COSH = Fn("cosh", (_cosh_enc, _sinh_enc, _cosh_enc, _sinh_enc))

_SINHC_MAX = 3.0          # sinhc's series below: 40 terms, remainder < 1e-40 for 0 <= x <= 3
_SINHC_TERMS = 40


def _sinhc_deriv(k: int) -> Callable[[np.ndarray], np.ndarray]:
    """d^k/dx^k sinh(x)/x = sum_{2n >= k} x^(2n - k) / ((2n + 1) (2n - k)!): positive coefficients, so every
    derivative increases on x >= 0 (the enclosures are the values at the interval's ends)."""
    ns = [n for n in range(_SINHC_TERMS) if 2 * n >= k]
    coef = [1.0 / ((2 * n + 1) * math.factorial(2 * n - k)) for n in ns]
    powers = [2 * n - k for n in ns]

    def f(x: np.ndarray) -> np.ndarray:
        x2 = x * x
        out = np.zeros_like(x)
        for c, p in zip(coef[::-1], powers[::-1]):      # Horner in x^2, the odd derivatives carry one x
            out = out * x2 + c
        return out * x if k % 2 else out
    return f


def _sinhc_enc(k: int):
    g = _sinhc_deriv(k)

    def enc(x: Interval) -> Interval:
        bad = ~((x.lo >= 0) & (x.hi <= _SINHC_MAX))
        lo, hi = g(np.where(bad, 0.0, x.lo)), g(np.where(bad, 0.0, x.hi))
        return Interval(np.where(bad, _NAN, lo), np.where(bad, _NAN, hi))
    return enc


SINHC = Fn("sinhc", tuple(_sinhc_enc(k) for k in range(5)))       # sinh(x)/x on 0 <= x <= 3


def _power(p: float):
    """Enclosures of d^k/dx^k x^p on x > 0, k = 0..3 (each a monotone power times a constant)."""
    out = []
    c, e = 1.0, p
    for _ in range(4):
        coef, expo = c, e
        if coef == 0.0:
            out.append(lambda x: Interval(np.zeros_like(x.lo)))
        else:
            inc = (coef > 0) == (expo > 0) if expo != 0 else True
            out.append(monotone(lambda v, coef=coef, expo=expo: coef * v ** expo, inc, 0.0, open_lo=True))
        c, e = c * e, e - 1.0
    return tuple(out)


SQRT = Fn("sqrt", _power(0.5))
RECIP = Fn("recip", _power(-1.0))       # x > 0 only (callers divide by positive quantities)


def _apply(fn: Fn, x, shift: int = 0):
    """phi^(shift)(x) for x an Interval, a Jet or a Dual."""
    if isinstance(x, (Jet, Dual)):
        return x.apply(fn, shift)
    if isinstance(x, Interval):
        return fn.order(shift)(x)
    return fn.order(shift)(Interval(x)).lo


class Jet:
    """Ranges of f, f', f'' over a cell (Intervals); d2 None: a first-order Jet (f'' not tracked, cheaper)."""

    __slots__ = ("f", "d1", "d2")
    __array_ufunc__ = None

    def __init__(self, f: Interval, d1: Interval | None = None, d2: Interval | None = None, order: int = 2) -> None:
        self.f = f
        self.d1 = Interval(np.zeros_like(f.lo)) if d1 is None else d1
        self.d2 = None if order < 2 else (Interval(np.zeros_like(f.lo)) if d2 is None else d2)

    def first_order(self) -> "Jet":
        return Jet(self.f, self.d1, order=1)

    def __add__(self, o):
        if isinstance(o, Jet):
            d2 = None if self.d2 is None or o.d2 is None else self.d2 + o.d2
            return Jet(self.f + o.f, self.d1 + o.d1, d2, order=1 if d2 is None else 2)
        if isinstance(o, Dual):
            return NotImplemented
        return Jet(self.f + o, self.d1, self.d2, order=1 if self.d2 is None else 2)

    __radd__ = __add__

    def __neg__(self):
        return Jet(-self.f, -self.d1, None if self.d2 is None else -self.d2, order=1 if self.d2 is None else 2)

    def __sub__(self, o):
        if isinstance(o, Dual):
            return NotImplemented
        return self + (-o)

    def __rsub__(self, o):
        return (-self) + o

    def __mul__(self, o):
        if isinstance(o, Jet):
            if self.d2 is None or o.d2 is None:
                return Jet(self.f * o.f, self.d1 * o.f + self.f * o.d1, order=1)
            return Jet(self.f * o.f, self.d1 * o.f + self.f * o.d1,
                       self.d2 * o.f + 2.0 * (self.d1 * o.d1) + self.f * o.d2)
        if isinstance(o, Dual):
            return NotImplemented
        return Jet(self.f * o, self.d1 * o, None if self.d2 is None else self.d2 * o,
                   order=1 if self.d2 is None else 2)

    __rmul__ = __mul__

    def sqr(self) -> "Jet":
        if self.d2 is None:
            return Jet(self.f.sqr(), 2.0 * (self.f * self.d1), order=1)
        return Jet(self.f.sqr(), 2.0 * (self.f * self.d1), 2.0 * (self.d1.sqr() + self.f * self.d2))

    def apply(self, fn: Fn, shift: int = 0) -> "Jet":
        p1 = fn.order(shift + 1)(self.f)
        if self.d2 is None:
            return Jet(fn.order(shift)(self.f), p1 * self.d1, order=1)
        return Jet(fn.order(shift)(self.f), p1 * self.d1, fn.order(shift + 2)(self.f) * self.d1.sqr() + p1 * self.d2)

    def recip(self) -> "Jet":
        return self.apply(RECIP) if np.all(self.f.lo > 0) else _signed_recip(self)

    def __truediv__(self, o):
        if isinstance(o, Dual):
            return NotImplemented
        if isinstance(o, Jet):
            return self * o.recip()
        return self * (1.0 / np.asarray(o, dtype=float))

    def __rtruediv__(self, o):
        return self.recip() * o


def project(x, order: int):
    """x as an Interval (order 0: its range), a first-order Jet (1) or itself (2); arrays and floats as they are."""
    if not isinstance(x, Jet) or order == 2:
        return x
    return x.f if order == 0 else x.first_order()


def _signed_recip(x: Jet) -> Jet:
    """1/x for x of either (fixed) sign: -1/(-x) where x < 0; NaN where the range contains 0."""
    neg = x.f.hi < 0
    s = np.where(neg, -1.0, 1.0)
    r = (x * s).apply(RECIP)
    return r * s


class Dual:
    """A value and its partial derivatives with respect to k unknowns (components: Jets)."""

    __slots__ = ("v", "g")
    __array_ufunc__ = None

    def __init__(self, v, g: tuple) -> None:
        self.v, self.g = v, tuple(g)

    def _lift(self, o) -> "Dual":
        if isinstance(o, Dual):
            return o
        return Dual(o, (0.0,) * len(self.g))

    def __add__(self, o):
        o = self._lift(o)
        return Dual(self.v + o.v, tuple(a + b for a, b in zip(self.g, o.g)))

    __radd__ = __add__

    def __neg__(self):
        return Dual(-self.v, tuple(-a for a in self.g))

    def __sub__(self, o):
        return self + (-self._lift(o))

    def __rsub__(self, o):
        return (-self) + o

    def __mul__(self, o):
        o = self._lift(o)
        return Dual(self.v * o.v, tuple(_mul(a, o.v) + _mul(self.v, b) for a, b in zip(self.g, o.g)))

    __rmul__ = __mul__

    def sqr(self) -> "Dual":
        two = self.v * 2.0
        return Dual(sqr(self.v), tuple(_mul(two, a) for a in self.g))

    def apply(self, fn: Fn, shift: int = 0) -> "Dual":
        d = _apply(fn, self.v, shift + 1)
        return Dual(_apply(fn, self.v, shift), tuple(_mul(d, a) for a in self.g))

    def recip(self) -> "Dual":
        r = _recip(self.v)
        m = -(r * r)
        return Dual(r, tuple(_mul(m, a) for a in self.g))

    def __truediv__(self, o):
        return self * self._lift(o).recip()

    def __rtruediv__(self, o):
        return self.recip() * o


def _mul(a, b):
    """a * b where either may be the float 0 of an unknown that does not enter (skips the work)."""
    if isinstance(a, float) and a == 0.0 or isinstance(b, float) and b == 0.0:
        return 0.0
    return a * b


def _recip(x):
    return x.recip() if isinstance(x, (Jet, Dual, Interval)) else 1.0 / x


def sinh(x):
    return _apply(SINH, x)


def cosh(x):
    return _apply(COSH, x)


def sinhc(x):
    return _apply(SINHC, x)


def sqrt(x):
    return _apply(SQRT, x)


def sqr(x):
    return x.sqr() if isinstance(x, (Jet, Dual, Interval)) else x * x
