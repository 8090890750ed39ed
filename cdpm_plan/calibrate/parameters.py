"""The rig's calibratable parameters and the vector the fit moves.

Physical parameters per cable i: the anchor A_i (world frame, m), the length offset o_i (m, the rig's true
unstrained length is L_cmd + o_i), the linear density rho_i (kg/m) and the axial stiffness EA_i (N). Density and
EA are shared by all cables unless ``per_cable``: a shared parameter is one column that moves every cable's value.

The fit works in dimensionless coordinates theta = (value - nominal) / scale, with the scales of a plausible
deviation of a rig from its drawing (SCALES): an anchor or an offset 10 mm, a density or an EA 10 % of nominal.
A unit of theta is thus comparable across parameters, which makes the Jacobian's singular values meaningful.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..description.robot import Robot
from ..errors import InputError

GROUPS = ("anchors", "offsets", "density", "modulus")
SCALES = {"anchors": 0.01, "offsets": 0.01, "density": 0.1, "modulus": 0.1}   # m, m, relative, relative
# column of each per-cable parameter kind in the sensitivity arrays (anchor x, y, z, offset, density, EA)
KIND_COLUMN = {"anchor_x": 0, "anchor_y": 1, "anchor_z": 2, "length_offset": 3, "linear_density": 4, "EA": 5}
N_KINDS = 6


@dataclass(frozen=True)
class RigValues:
    """Physical values of every calibratable parameter: anchor_m (n, 3), offset_m, rho_kgpm, ea_N (n,)."""

    anchor_m: np.ndarray
    offset_m: np.ndarray
    rho_kgpm: np.ndarray
    ea_N: np.ndarray

    @classmethod
    def of(cls, robot: Robot) -> "RigValues":
        return cls(anchor_m=np.array(robot.anchor_world_m), offset_m=np.array(robot.length_offset_m),
                   rho_kgpm=np.array([c.linear_density_kgpm for c in robot.cables]),
                   ea_N=np.array(robot.stiffness_N))

    def robot(self, base: Robot) -> Robot:
        """``base`` with these values (EA enters as Young's modulus over the file's cross-section)."""
        cables = tuple(replace(c, anchor_m=tuple(float(v) for v in self.anchor_m[i]),
                               length_offset_m=float(self.offset_m[i]),
                               linear_density_kgpm=float(self.rho_kgpm[i]),
                               youngs_modulus_Pa=float(self.ea_N[i] / c.area_m2))
                       for i, c in enumerate(base.cables))
        return replace(base, cables=cables)


@dataclass(frozen=True)
class Parameter:
    """One fitted coordinate: its name (``c1.anchor_x``, ``linear_density``), group, the cables it moves, its
    physical kind (a KIND_COLUMN key), nominal value and scale (physical units per unit of theta)."""

    name: str
    group: str
    kind: str
    cables: tuple[int, ...]
    nominal: float
    scale: float
    unit: str


class ParameterSet:
    """The parameters chosen for a fit, mapping theta (k,) to RigValues and per-cable sensitivities to columns."""

    def __init__(self, robot: Robot, groups: tuple[str, ...], per_cable: bool = False) -> None:
        for g in groups:
            if g not in GROUPS:
                raise InputError(f"fit: unknown parameter group '{g}' (known: {', '.join(GROUPS)})", key="fit")
        self.robot = robot
        self.nominal = RigValues.of(robot)
        names = robot.cable_names
        n = robot.n_cables
        params: list[Parameter] = []
        if "anchors" in groups:
            for i in range(n):
                for a, ax in enumerate("xyz"):
                    params.append(Parameter(f"{names[i]}.anchor_{ax}", "anchors", f"anchor_{ax}", (i,),
                                            self.nominal.anchor_m[i, a], SCALES["anchors"], "m"))
        if "offsets" in groups:
            for i in range(n):
                params.append(Parameter(f"{names[i]}.length_offset", "offsets", "length_offset", (i,),
                                        self.nominal.offset_m[i], SCALES["offsets"], "m"))
        for group, kind, values, unit in (("density", "linear_density", self.nominal.rho_kgpm, "kg/m"),
                                          ("modulus", "EA", self.nominal.ea_N, "N")):
            if group not in groups:
                continue
            if per_cable:
                for i in range(n):
                    params.append(Parameter(f"{names[i]}.{kind}", group, kind, (i,), values[i],
                                            SCALES[group] * values[i], unit))
            else:
                ref = float(np.mean(values))
                if not np.allclose(values, ref, rtol=1e-12, atol=0.0):
                    raise InputError(f"{robot.source or robot.name}: the cables have different {kind} values; "
                                     f"fit them per cable (per_cable)", key=kind)
                params.append(Parameter(kind, group, kind, tuple(range(n)), ref, SCALES[group] * ref, unit))
        if "density" in groups and np.any(self.nominal.rho_kgpm <= 0):
            raise InputError(f"{robot.source or robot.name}: a massless cable's density cannot be fitted "
                             f"(linear_density = 0)", key="linear_density")
        self.params = tuple(params)
        self.groups = tuple(groups)
        self.per_cable = per_cable
        # selection matrix: per-cable sensitivity (..., n, N_KINDS) flattened -> parameter columns, times scale
        m = np.zeros((n * N_KINDS, len(params)))
        for j, p in enumerate(params):
            for i in p.cables:
                m[i * N_KINDS + KIND_COLUMN[p.kind], j] = p.scale
        self._columns = m

    def __len__(self) -> int:
        return len(self.params)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    def values(self, theta: np.ndarray, free: np.ndarray | None = None) -> RigValues:
        """Physical values for theta (k,); parameters outside ``free`` (bool mask, default all) stay nominal."""
        theta = np.asarray(theta, float)
        if free is not None:
            theta = np.where(free, theta, 0.0)
        anchor = self.nominal.anchor_m.copy()
        offset = self.nominal.offset_m.copy()
        rho = self.nominal.rho_kgpm.copy()
        ea = self.nominal.ea_N.copy()
        for t, p in zip(theta, self.params):
            for i in p.cables:
                if p.kind.startswith("anchor_"):
                    anchor[i, "xyz".index(p.kind[-1])] = p.nominal + t * p.scale
                elif p.kind == "length_offset":
                    offset[i] = p.nominal + t * p.scale
                elif p.kind == "linear_density":
                    rho[i] = self.nominal.rho_kgpm[i] * (1.0 + t * p.scale / p.nominal)
                else:
                    ea[i] = self.nominal.ea_N[i] * (1.0 + t * p.scale / p.nominal)
        return RigValues(anchor, offset, rho, ea)

    def physical(self, theta: np.ndarray) -> np.ndarray:
        """Each parameter's physical value (k,) for theta (shared density/EA: the cables' common value)."""
        return np.array([p.nominal + t * p.scale for t, p in zip(np.asarray(theta, float), self.params)])

    def theta_of(self, values: RigValues) -> np.ndarray:
        """theta (k,) of physical values (the first cable's value for a shared parameter)."""
        out = np.empty(len(self.params))
        for j, p in enumerate(self.params):
            i = p.cables[0]
            if p.kind.startswith("anchor_"):
                v = values.anchor_m[i, "xyz".index(p.kind[-1])]
            elif p.kind == "length_offset":
                v = values.offset_m[i]
            elif p.kind == "linear_density":
                v = values.rho_kgpm[i]
            else:
                v = values.ea_N[i]
            out[j] = (v - p.nominal) / p.scale
        return out

    def columns(self, per_cable_sensitivity: np.ndarray) -> np.ndarray:
        """Sensitivities (..., n, N_KINDS) with respect to the physical per-cable values -> (..., k) with respect
        to theta (shared parameters sum their cables' columns; every column times its scale)."""
        s = per_cable_sensitivity
        return s.reshape(s.shape[:-2] + (-1,)) @ self._columns
