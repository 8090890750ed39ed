"""Workspace outputs, written block by block: workspace.csv (rows appended in grid order), the fields kept in
memory-mapped files on disk (so memory stays bounded whatever the grid size), workspace.vti (VTK image data,
written by pyevtk's VtkFile with the appended arrays streamed from the mapped files) and workspace.json."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .grid import Grid

CSV_HEADER = "x_m,y_m,z_m,feasible,stable,margin_N,kmin_Npm,f1_hz"
# name -> dtype of the per-point fields (VTK point data and the mapped files)
FIELDS = {"feasible": np.uint8, "stable": np.uint8, "margin_N": np.float64, "kmin_Npm": np.float64,
          "f1_hz": np.float64}
CSV_BYTES_PER_ROW = 110          # an upper estimate of one CSV row (9 significant digits)
CHUNK_POINTS = 1 << 20           # points per chunk when streaming a mapped field into the VTI file


def estimated_bytes(grid: Grid) -> int:
    """Disk space the outputs need at most (CSV, VTI, the mapped fields while the run lasts), bytes."""
    per_point = CSV_BYTES_PER_ROW + 2 * sum(np.dtype(t).itemsize for t in FIELDS.values())
    return grid.size * per_point + 10_000_000


def format_rows(points: np.ndarray, fields: dict[str, np.ndarray]) -> str:
    """CSV rows (with the trailing newline) for points (k, 3) and their fields."""
    if points.shape[0] == 0:
        return ""
    cols = [points[:, 0], points[:, 1], points[:, 2], fields["feasible"].astype(np.int64),
            fields["stable"].astype(np.int64), fields["margin_N"], fields["kmin_Npm"], fields["f1_hz"]]
    fmt = "%.9g,%.9g,%.9g,%d,%d,%.9g,%.9g,%.9g"
    return "\n".join(fmt % row for row in zip(*(c.tolist() for c in cols))) + "\n"


class FieldStore:
    """The per-point fields of the whole grid in memory-mapped files under folder (written by block)."""

    def __init__(self, folder: Path, grid: Grid) -> None:
        self.folder = Path(folder)
        self.grid = grid
        self.maps = {name: np.lib.format.open_memmap(self.folder / f"{name}.npy", mode="w+", dtype=dt,
                                                     shape=(max(grid.size, 1),))
                     for name, dt in FIELDS.items()}

    def write(self, start: int, stop: int, fields: dict[str, np.ndarray]) -> None:
        for name, mm in self.maps.items():
            mm[start:stop] = fields[name]

    def flush(self) -> None:
        for mm in self.maps.values():
            mm.flush()

    def close(self) -> None:
        self.flush()
        for name in list(self.maps):
            del self.maps[name]
        for name in FIELDS:
            (self.folder / f"{name}.npy").unlink(missing_ok=True)


def write_vti(path_no_ext: Path, grid: Grid, store: FieldStore) -> Path:
    """workspace.vti: VTK ImageData with the fields as point data (flat index = VTK's x-fastest order)."""
    from pyevtk.evtk import writeBlockSize
    from pyevtk.vtk import VtkFile, VtkImageData

    nx, ny, nz = grid.shape
    end = (nx - 1, ny - 1, nz - 1)
    w = VtkFile(str(path_no_ext), VtkImageData)
    w.openGrid(start=(0, 0, 0), end=end, origin=grid.origin_m, spacing=(grid.step_m,) * 3)
    w.openPiece(start=(0, 0, 0), end=end)
    w.openData("Point", scalars="margin_N")
    for name, dt in FIELDS.items():
        w.addHeader(name, np.dtype(dt).name, grid.size, 1)
    w.closeData("Point")
    w.closePiece()
    w.closeGrid()
    w.openAppendedData()
    stream = w.xml.stream
    for name, dt in FIELDS.items():
        mm = store.maps[name]
        writeBlockSize(stream, grid.size * np.dtype(dt).itemsize)
        for s in range(0, grid.size, CHUNK_POINTS):
            stream.write(np.ascontiguousarray(mm[s:min(grid.size, s + CHUNK_POINTS)]).tobytes())
    w.save()
    return Path(w.getFileName())


def read_vti(path: Path) -> dict:
    """Read back a workspace.vti written here (tests, the report): {'origin', 'spacing', 'extent', fields}."""
    import re

    raw = Path(path).read_bytes()
    head, _, tail = raw.partition(b"<AppendedData")
    text = head.decode("ascii", "replace")
    img = re.search(r'<ImageData WholeExtent="([^"]*)" Origin="([^"]*)" Spacing="([^"]*)"', text)
    extent = [int(v) for v in img.group(1).split()]
    origin = [float(v) for v in img.group(2).split()]
    spacing = [float(v) for v in img.group(3).split()]
    arrays = re.findall(r'<DataArray Name="([^"]*)" NumberOfComponents="1" type="([^"]*)" format="appended" '
                        r'offset="(\d+)"', text)
    data = tail[tail.index(b"_") + 1:]
    vtk_np = {"UInt8": np.uint8, "Float64": np.float64, "Float32": np.float32, "Int32": np.int32,
              "Int64": np.int64}
    out = {"origin": origin, "spacing": spacing, "extent": extent}
    order = "<" if "LittleEndian" in text else ">"
    for name, typ, off in arrays:
        off = int(off)
        size = int(np.frombuffer(data[off:off + 8], dtype=order + "u8")[0])
        out[name] = np.frombuffer(data[off + 8:off + 8 + size], dtype=np.dtype(vtk_np[typ]).newbyteorder(order))
    return out


def write_json(path: Path, summary: dict) -> None:
    path.write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
