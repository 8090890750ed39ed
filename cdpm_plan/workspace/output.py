"""Workspace outputs, written block by block as the results arrive: workspace.csv (rows appended in grid order) and
workspace.vti (VTK image data: pyevtk's VtkFile writes the XML header first, then each block's values are written in
place into the appended arrays), so no output of the whole grid is ever held in memory; workspace.json at the end."""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from .grid import Grid

CSV_HEADER = "x_m,y_m,z_m,feasible,stable,margin_N,kmin_Npm,f1_hz"
# name -> dtype of the per-point fields (VTK point data)
FIELDS = {"feasible": np.uint8, "stable": np.uint8, "margin_N": np.float64, "kmin_Npm": np.float64,
          "f1_hz": np.float64}
CSV_BYTES_PER_ROW = 110          # an upper bound of one CSV row (6 numbers of at most 15 characters at 9 digits)


def estimated_bytes(grid: Grid) -> int:
    """Disk space the outputs need at most (CSV, VTI, JSON and figures), bytes."""
    per_point = CSV_BYTES_PER_ROW + sum(np.dtype(t).itemsize for t in FIELDS.values())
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
    """workspace.vti under construction: the per-point fields of the whole grid live in the file only.

    The header (ImageData with the grid's origin, spacing and extent, one appended DataArray per field) is written
    by pyevtk's VtkFile; each array's place in the appended section is known from the grid's size, so ``write``
    puts a block's values where they belong and ``read`` gives a range back (the figures' slices). ``close``
    writes the closing tags: only a closed file is a VTK file.
    """

    def __init__(self, path_no_ext: Path, grid: Grid) -> None:
        from pyevtk.evtk import writeBlockSize
        from pyevtk.vtk import VtkFile, VtkImageData

        self.grid = grid
        n = grid.size
        end = tuple(int(k) - 1 for k in grid.shape)
        self._vtk = w = VtkFile(str(path_no_ext), VtkImageData)
        w.openGrid(start=(0, 0, 0), end=end, origin=grid.origin_m, spacing=(grid.step_m,) * 3)
        w.openPiece(start=(0, 0, 0), end=end)
        w.openData("Point", scalars="margin_N")
        for name, dt in FIELDS.items():
            w.addHeader(name, np.dtype(dt).name, n, 1)
        w.closeData("Point")
        w.closePiece()
        w.closeGrid()
        w.openAppendedData()
        self._file = w.xml.stream
        pos = self._file.tell()             # just after the '_' that opens the raw appended data
        self._at = {}
        for name, dt in FIELDS.items():     # [size (UInt64)][values] per field, in the header's order
            size = n * np.dtype(dt).itemsize
            writeBlockSize(self._file, size)
            self._at[name] = pos + 8
            pos += 8 + size
            self._file.seek(pos)
        self._end = pos
        self._file.truncate(pos)            # the file at its final size (sparse until the blocks arrive)
        self.path = Path(w.getFileName())
        self._reader = open(self.path, "rb")      # pyevtk's stream is write-only
        self.closed = False

    def write(self, start: int, stop: int, fields: dict[str, np.ndarray]) -> None:
        """Store the fields of the flat indices start .. stop - 1."""
        for name, dt in FIELDS.items():
            values = np.ascontiguousarray(fields[name], dtype=dt)
            assert values.shape == (stop - start,), (name, values.shape, start, stop)
            self._file.seek(self._at[name] + start * values.itemsize)
            self._file.write(values.data)

    def read(self, name: str, start: int, stop: int) -> np.ndarray:
        """The stored values of field name at flat indices start .. stop - 1."""
        dt = np.dtype(FIELDS[name])
        self._file.flush()
        raw = os.pread(self._reader.fileno(), (stop - start) * dt.itemsize, self._at[name] + start * dt.itemsize)
        return np.frombuffer(raw, dtype=dt)

    def close(self) -> Path:
        """Finish workspace.vti (the closing tags after the data); returns its path."""
        if not self.closed:
            self._reader.close()
            self._file.seek(self._end)
            self._vtk.save()
            self.closed = True
        return self.path

    def abandon(self) -> None:
        """Close the file unfinished (a failed run: its folder is removed)."""
        if not self.closed:
            self._reader.close()
            self._file.close()
            self.closed = True


def read_vti(path: Path) -> dict:
    """Read back a workspace.vti written here (the path check, tests): {'origin', 'spacing', 'extent', fields}.
    The fields are read-only views of the mapped file: only the pages a caller touches are read."""
    import re

    with open(path, "rb") as f:
        head = f.read(1 << 16)
    mark = head.find(b"<AppendedData")
    start = head.find(b"_", mark) + 1
    if mark < 0 or start == 0:
        raise ValueError(f"{path}: no appended data in the first 64 KiB")
    text = head[:mark].decode("ascii", "replace")
    img = re.search(r'<ImageData WholeExtent="([^"]*)" Origin="([^"]*)" Spacing="([^"]*)"', text)
    extent = [int(v) for v in img.group(1).split()]
    origin = [float(v) for v in img.group(2).split()]
    spacing = [float(v) for v in img.group(3).split()]
    arrays = re.findall(r'<DataArray Name="([^"]*)" NumberOfComponents="1" type="([^"]*)" format="appended" '
                        r'offset="(\d+)"', text)
    data = np.memmap(path, dtype=np.uint8, mode="r")
    vtk_np = {"UInt8": np.uint8, "Float64": np.float64, "Float32": np.float32, "Int32": np.int32,
              "Int64": np.int64}
    out = {"origin": origin, "spacing": spacing, "extent": extent}
    order = "<" if "LittleEndian" in text else ">"
    for name, typ, off in arrays:
        at = start + int(off)
        size = int(data[at:at + 8].view(order + "u8")[0])
        dt = np.dtype(vtk_np[typ]).newbyteorder(order)
        if at + 8 + size > data.size or size % dt.itemsize:
            raise ValueError(f"{path}: array {name} runs past the end of the file")
        out[name] = np.frombuffer(data, dtype=dt, count=size // dt.itemsize, offset=at + 8)
    return out


def write_json(path: Path, summary: dict) -> None:
    path.write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
