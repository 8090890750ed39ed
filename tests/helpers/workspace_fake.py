"""For the workspace pipeline's tests: an analytic stand-in for the per-point physics (so that grids of 10^5-10^6
points run in a second and every output value is known in advance), the point-mass robot it is used with, and
workspace.vti read back by VTK's own XML reader (the one ParaView uses)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

FRAME = {"min": [-2.0, -1.5, 0.0], "max": [2.0, 1.5, 3.0]}


def robot_document() -> dict:
    """A point mass on 4 cables in a 4 x 3 x 3 m frame (the pipeline's tests never evaluate its physics)."""
    return {
        "name": "fake4", "gravity": 9.81, "frame": FRAME,
        "platform": {"type": "point", "mass": 20.0},
        "cable": {"linear_density": 0.1, "youngs_modulus": 2.0e9, "area": 2.0e-6, "tension_min": 5.0,
                  "tension_max": 400.0},
        "cables": [{"name": f"c{i + 1}", "anchor": a, "attachment": [0.0, 0.0, 0.0]}
                   for i, a in enumerate([[2.0, 1.5, 3.0], [-2.0, 1.5, 3.0], [-2.0, -1.5, 3.0], [2.0, -1.5, 3.0]])],
    }


def fields_at(points: np.ndarray) -> dict[str, np.ndarray]:
    """The stand-in's fields at points (k, 3): feasible inside an ellipsoid, margin its scaled level, and values
    that differ from point to point (so that a misplaced block shows)."""
    x, y, z = points.T
    margin = 100.0 * (1.0 - (x / 1.8) ** 2 - (y / 1.3) ** 2 - ((z - 1.5) / 1.3) ** 2)
    feasible = margin >= 0.0
    stable = feasible & (x + y < 1.5)
    return {"feasible": feasible.astype(np.uint8), "stable": stable.astype(np.uint8), "margin_N": margin,
            "kmin_Npm": np.where(feasible, 1000.0 + 10.0 * z + x, 0.0),
            "f1_hz": np.where(stable, 1.0 + 0.1 * x * x + 0.01 * y, 0.0),
            "resolved": np.ones(points.shape[0], dtype=np.uint8), "gap_N": np.zeros(points.shape[0])}


def evaluate_block(robot, model_name, grid, orientations, start, stop):
    """Drop-in for workspace.run.evaluate_block."""
    return fields_at(grid.points(start, stop))


class Interrupt:
    """Drop-in for workspace.run.evaluate_block that raises KeyboardInterrupt (a Ctrl-C) at block number `at`."""

    def __init__(self, at: int) -> None:
        self.at, self.calls = at, 0

    def __call__(self, *args):
        self.calls += 1
        if self.calls > self.at:
            raise KeyboardInterrupt
        return evaluate_block(*args)


def read_vti_with_vtk(path: Path) -> dict:
    """workspace.vti through vtkXMLImageDataReader: {'origin', 'spacing', 'extent', field name: array}."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonCore import vtkOutputWindow
    from vtkmodules.vtkIOXML import vtkXMLImageDataReader

    reader = vtkXMLImageDataReader()
    assert reader.CanReadFile(str(path)), path
    vtkOutputWindow.GetInstance().SetDisplayMode(0)      # errors are checked below, not printed
    reader.SetFileName(str(path))
    reader.Update()
    assert reader.GetErrorCode() == 0, reader.GetErrorCode()
    img = reader.GetOutput()
    pd = img.GetPointData()
    out = {"origin": list(img.GetOrigin()), "spacing": list(img.GetSpacing()), "extent": list(img.GetExtent()),
           "n_points": img.GetNumberOfPoints(), "scalars": pd.GetScalars().GetName() if pd.GetScalars() else None}
    for k in range(pd.GetNumberOfArrays()):
        arr = pd.GetArray(k)
        out[arr.GetName()] = vtk_to_numpy(arr).copy()
    return out
