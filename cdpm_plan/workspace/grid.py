"""The workspace grid: a regular lattice of platform positions in a box, visited in blocks of flat indices.

The lattice is centred in the box (the box's extent need not be a multiple of the step).

Point (ix, iy, iz) is at origin + step * (ix, iy, iz); its flat index is ix + nx (iy + ny iz) (x fastest: the order
of VTK image data and of the CSV rows). A block is a range of flat indices, so blocks are independent and any
scheduler gives the same rows.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..description.robot import Robot
from ..errors import InputError

DEFAULT_POINTS = 100_000
MAX_POINTS = 1 << 40            # flat indices stay exact in int64 and float64 far beyond this


def _axis_count(lo: float, hi: float, step: float) -> int:
    return int(np.floor((hi - lo) / step + 1e-9)) + 1


def _size(lo: np.ndarray, hi: np.ndarray, step: float) -> int:
    return int(np.prod([_axis_count(lo[k], hi[k], step) for k in range(3)], dtype=object))


def _default_step(lo: np.ndarray, hi: np.ndarray, target: int) -> float:
    """The step (3 significant digits) whose grid over [lo, hi] has the number of points nearest target (in
    ratio). The first guess (volume / target)^(1/d) misses where an axis holds only a few points (a thin region:
    its count floor(extent / step) + 1 is far from extent / step); a few rescalings by the count's ratio fix it."""
    ext = hi - lo
    span = ext[ext > 0]
    if not span.size:
        return 1.0
    step = float((np.prod(span) / target) ** (1.0 / span.size))
    best, best_err = step, np.inf
    for _ in range(12):
        cand = float(f"{step:.3g}")
        size = _size(lo, hi, cand)
        err = abs(np.log(size / target))
        if err < best_err:
            best, best_err = cand, err
        if err < 0.01:
            break
        step *= (size / target) ** (1.0 / span.size)
    return best


@dataclass(frozen=True)
class Grid:
    """origin_m (3,) the first point, step_m the spacing (m), shape (nx, ny, nz)."""

    origin_m: tuple[float, float, float]
    step_m: float
    shape: tuple[int, int, int]

    @property
    def size(self) -> int:
        nx, ny, nz = self.shape
        return nx * ny * nz

    @property
    def cell_volume_m3(self) -> float:
        return self.step_m ** 3

    def points(self, start: int, stop: int) -> np.ndarray:
        """Positions (stop - start, 3) of the flat indices start .. stop - 1 (m)."""
        nx, ny, _ = self.shape
        i = np.arange(start, stop, dtype=np.int64)
        ix, rest = i % nx, i // nx
        iy, iz = rest % ny, rest // ny
        return np.asarray(self.origin_m)[None, :] + self.step_m * np.stack([ix, iy, iz], axis=1).astype(float)

    def blocks(self, block_points: int) -> list[tuple[int, int]]:
        """Flat index ranges [start, stop) of at most block_points points each."""
        return [(s, min(self.size, s + block_points)) for s in range(0, self.size, block_points)]

    def to_dict(self) -> dict:
        hi = np.asarray(self.origin_m) + self.step_m * (np.asarray(self.shape) - 1)
        return {"origin_m": list(self.origin_m), "step_m": self.step_m, "shape": list(self.shape),
                "points": self.size, "max_m": hi.tolist()}

    @classmethod
    def for_robot(cls, robot: Robot, step_m: float | None = None, region: tuple[float, ...] | None = None,
                  target_points: int = DEFAULT_POINTS) -> "Grid":
        """The grid over region (xmin, xmax, ymin, ymax, zmin, zmax; default the robot's frame) with spacing
        step_m (default: about target_points points). Raises InputError for a non-positive step, a region
        outside the frame or an empty one."""
        lo_f, hi_f = np.asarray(robot.frame_min_m, float), np.asarray(robot.frame_max_m, float)
        if region is None:
            lo, hi = lo_f, hi_f
        else:
            r = np.asarray(region, float)
            if r.shape != (6,) or not np.all(np.isfinite(r)):
                raise InputError("region must be 6 finite numbers xmin,xmax,ymin,ymax,zmin,zmax (m)", key="region")
            lo, hi = r[0::2], r[1::2]
            if np.any(hi < lo):
                axis = "xyz"[int(np.argmax(hi < lo))]
                raise InputError(f"region: {axis}max < {axis}min", key="region")
            tol = 1e-9 * (1.0 + np.abs(hi_f - lo_f))
            if np.any(lo < lo_f - tol) or np.any(hi > hi_f + tol):
                axis = int(np.argmax((lo < lo_f - tol) | (hi > hi_f + tol)))
                raise InputError(f"region {'xyz'[axis]} [{lo[axis]:g}, {hi[axis]:g}] m is outside the frame "
                                 f"[{lo_f[axis]:g}, {hi_f[axis]:g}] m of robot '{robot.name}'", key="region")
        ext = hi - lo
        if step_m is None:
            step_m = _default_step(lo, hi, target_points)
        if not (np.isfinite(step_m) and step_m > 0):
            raise InputError(f"step {step_m:g} m must be positive and finite", key="step")
        counts = [_axis_count(lo[k], hi[k], step_m) for k in range(3)]
        size = int(np.prod(np.asarray(counts, dtype=object)))
        if size > MAX_POINTS:
            raise InputError(f"step {step_m:g} m gives {size:.3g} grid points (at most {MAX_POINTS:.3g})",
                             key="step")
        # centred in the region (a symmetric robot gets a symmetric grid)
        origin = lo + 0.5 * (ext - step_m * (np.asarray(counts) - 1))
        return cls(origin_m=tuple(float(v) for v in origin), step_m=float(step_m), shape=tuple(counts))
