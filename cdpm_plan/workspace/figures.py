"""Slices of a workspace: a horizontal (x-y) and a vertical (x-z) plane of the grid, each with the tension margin
and the feasibility classes, the frame's outline and the anchors."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..description.robot import Robot
from .grid import Grid

_CLASSES = ("infeasible", "feasible, unstable", "feasible and stable")
_COLOURS = ("#d9d9d9", "#ef8a17", "#2e7d32")


def _slice(store, grid: Grid, axis: str, index: int) -> dict[str, np.ndarray]:
    """Fields on the plane z = const (axis 'z', arrays (ny, nx)) or y = const (axis 'y', arrays (nz, nx))."""
    nx, ny, nz = grid.shape
    out = {}
    for name in ("feasible", "stable", "margin_N"):
        if axis == "z":
            out[name] = store.read(name, index * nx * ny, (index + 1) * nx * ny).reshape(ny, nx)
        else:
            rows = [nx * (index + ny * k) for k in range(nz)]
            out[name] = np.stack([store.read(name, r, r + nx) for r in rows])
    return out


def _draw(robot: Robot, grid: Grid, axis: str, index: int, fields: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch, Rectangle

    nx, ny, nz = grid.shape
    o, h = np.asarray(grid.origin_m), grid.step_m
    x = o[0] + h * np.arange(nx)
    v = (o[1] + h * np.arange(ny)) if axis == "z" else (o[2] + h * np.arange(nz))
    vert = "y" if axis == "z" else "z"
    level = o[2] + h * index if axis == "z" else o[1] + h * index
    extent = (x[0] - h / 2, x[-1] + h / 2, v[0] - h / 2, v[-1] + h / 2)
    fmin, fmax = np.asarray(robot.frame_min_m), np.asarray(robot.frame_max_m)
    j = 1 if axis == "z" else 2
    anchors = robot.anchor_world_m
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    margin = np.where(fields["feasible"] > 0, fields["margin_N"], np.nan)
    im = axes[0].imshow(margin, origin="lower", extent=extent, cmap="viridis", aspect="equal",
                        interpolation="nearest")
    fig.colorbar(im, ax=axes[0], label="tension margin (N), feasible points")
    cls = np.where(fields["feasible"] == 0, 0, np.where(fields["stable"] > 0, 2, 1))
    axes[1].imshow(cls, origin="lower", extent=extent, cmap=ListedColormap(_COLOURS), vmin=-0.5, vmax=2.5,
                   aspect="equal", interpolation="nearest")
    axes[1].legend(handles=[Patch(color=c, label=t) for c, t in zip(_COLOURS, _CLASSES)], loc="upper right",
                   fontsize=8, framealpha=0.9)
    for ax, title in zip(axes, ("tension margin", "feasibility")):
        ax.add_patch(Rectangle((fmin[0], fmin[j]), fmax[0] - fmin[0], fmax[j] - fmin[j], fill=False, lw=1.2,
                               ec="black", ls="--"))
        ax.plot(anchors[:, 0], anchors[:, j], "k^", ms=7, label="anchors")
        for name, a in zip(robot.cable_names, anchors):
            ax.annotate(name, (a[0], a[j]), textcoords="offset points", xytext=(3, 3), fontsize=7)
        ax.set_xlabel("x (m)")
        ax.set_ylabel(f"{vert} (m)")
        ax.set_title(f"{title}, {axis} = {level:.3g} m")
        pad = 0.05 * max(fmax[0] - fmin[0], fmax[j] - fmin[j])
        ax.set_xlim(fmin[0] - pad, fmax[0] + pad)
        ax.set_ylim(fmin[j] - pad, fmax[j] + pad)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def slice_figures(robot: Robot, grid: Grid, store, iz: int, iy: int, folder: Path) -> list[str]:
    """Write figures/workspace_xy.png (z layer iz) and workspace_xz.png (y row iy); returns their names."""
    names = []
    for axis, index, name in (("z", iz, "workspace_xy.png"), ("y", iy, "workspace_xz.png")):
        _draw(robot, grid, axis, index, _slice(store, grid, axis, index), Path(folder) / name)
        names.append(f"figures/{name}")
    return names
