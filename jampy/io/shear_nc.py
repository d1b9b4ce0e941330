"""The AQS shear trajectory as a netCDF4 file in the AMBER convention.

``shear.nc`` opens in ASE (``ase.io.netcdftrajectory.NetCDFTrajectory``), in
OVITO and with plain netCDF4. Layout (dimensions ``frame`` (unlimited),
``atom``, ``spatial`` = 3, ``cell_spatial`` = 3, ``cell_angular`` = 3):

- ``coordinates(frame, atom, spatial)`` float64, Cartesian, z = 0 (length);
- ``cell_lengths(frame, cell_spatial)``, ``cell_angles(frame, cell_angular)``:
  the AMBER cell (a = (lx, 0, 0), b = (xy, ly, 0), c = (0, 0, lz)), degrees;
- ``cell_origin(frame, cell_spatial)``: (xlo, ylo, zlo) of the LAMMPS box;
- exact box per frame ``box_lx``, ``box_ly``, ``box_xy`` (length);
- per atom ``atom_id`` (LAMMPS id; not ``id``, which ASE would take for a per-frame index), ``atom_types`` (1 small, 2 large), ``diameter``;
- per frame ``time`` (= frame index), ``strain``, ``shear_stress``
  (sigma_xy, eps/d^2), ``potential_energy`` (total, eps), ``pressure``
  (eps/d^2), ``fire_iterations``, ``rms_force`` (per dof, eps/d),
  ``energy_change`` (per particle, eps), ``converged`` (1/0);
- global attributes: Conventions, program, versions, seed, config (YAML) and
  config_hash (:func:`jampy.config.simulation_hash`).
"""

from __future__ import annotations

from pathlib import Path

import netCDF4
import numpy as np

from jampy.geometry.box import Box
from jampy.io.dump import iter_frames

RECORD_COLUMNS = (
    "frame",
    "strain",
    "shear_stress",
    "potential_energy",
    "pressure",
    "fire_iterations",
    "rms_force",
    "energy_change",
    "converged",
    "box_lx",
    "box_ly",
    "box_xy",
)

_UNITS = {
    "strain": "1",
    "shear_stress": "eps/d^2",
    "potential_energy": "eps",
    "pressure": "eps/d^2",
    "fire_iterations": "1",
    "rms_force": "eps/d",
    "energy_change": "eps",
    "converged": "1",
    "box_lx": "d",
    "box_ly": "d",
    "box_xy": "d",
}


def read_record(path) -> dict:
    """Per-step record written by the LAMMPS scripts, as a dict of arrays."""
    path = Path(path)
    with path.open() as fh:
        header = fh.readline().lstrip("#").split()
    data = np.loadtxt(path, comments="#", ndmin=2)
    if data.shape[1] != len(header):
        raise ValueError(f"{path}: {data.shape[1]} columns but header names {len(header)}")
    return {name: data[:, k] for k, name in enumerate(header)}


def cell_lengths_angles(box: Box, lz: float = 1.0):
    """AMBER cell lengths and angles (degrees) of a 2D LAMMPS box."""
    b = np.hypot(box.xy, box.ly)
    gamma = np.degrees(np.arccos(box.xy / b))
    return np.array([box.lx, b, lz]), np.array([90.0, 90.0, gamma])


def write_shear_netcdf(path, dump_path, record_path, diameters, attrs=None) -> int:
    """Convert the shear dump + record to ``shear.nc``; returns the frame count."""
    rec = read_record(record_path)
    nrec = len(rec["frame"])
    path = Path(path)
    tmp = path.with_suffix(".nc.part")
    with netCDF4.Dataset(tmp, "w", format="NETCDF4") as nc:
        nc.Conventions = "AMBER"
        nc.ConventionVersion = "1.0"
        nc.program = "jampy"
        from jampy import __version__

        nc.programVersion = __version__
        for k, v in (attrs or {}).items():
            setattr(nc, k, v)
        nc.createDimension("frame", None)
        nc.createDimension("spatial", 3)
        nc.createDimension("cell_spatial", 3)
        nc.createDimension("cell_angular", 3)
        nc.createDimension("label", 5)
        v = nc.createVariable("spatial", "S1", ("spatial",))
        v[:] = np.array(list("xyz"), dtype="S1")
        v = nc.createVariable("cell_spatial", "S1", ("cell_spatial",))
        v[:] = np.array(list("abc"), dtype="S1")
        v = nc.createVariable("cell_angular", "S1", ("cell_angular", "label"))
        v[:] = netCDF4.stringtochar(np.array(["alpha", "beta", "gamma"], dtype="S5"))
        nframes = 0
        for k, fr in enumerate(iter_frames(dump_path)):
            if k == 0:
                n = len(fr.ids)
                nc.createDimension("atom", n)
                coords = nc.createVariable("coordinates", "f8", ("frame", "atom", "spatial"), zlib=True, complevel=1)
                coords.units = "d"
                cl = nc.createVariable("cell_lengths", "f8", ("frame", "cell_spatial"))
                cl.units = "d"
                ca = nc.createVariable("cell_angles", "f8", ("frame", "cell_angular"))
                ca.units = "degree"
                co = nc.createVariable("cell_origin", "f8", ("frame", "cell_spatial"))
                co.units = "d"
                t = nc.createVariable("time", "f8", ("frame",))
                t.units = "frame"
                ids = nc.createVariable("atom_id", "i8", ("atom",))
                ids[:] = fr.ids
                ty = nc.createVariable("atom_types", "i4", ("atom",))
                ty[:] = fr.types
                dm = nc.createVariable("diameter", "f8", ("atom",))
                dm.units = "d"
                dm[:] = np.asarray(diameters, dtype=float)[fr.types - 1]
                box_vars = {}
                for name in RECORD_COLUMNS[1:]:
                    dtype = "i8" if name in ("fire_iterations", "converged") else "f8"
                    var = nc.createVariable(name, dtype, ("frame",))
                    var.units = _UNITS[name]
                    box_vars[name] = var
                ids0 = fr.ids
            elif not np.array_equal(fr.ids, ids0):
                raise ValueError(f"{dump_path}: frame {k} has different atom ids than frame 0")
            xyz = np.zeros((len(fr.ids), 3))
            xyz[:, :2] = fr.positions
            coords[k] = xyz
            lengths, angles = cell_lengths_angles(fr.box)
            cl[k] = lengths
            ca[k] = angles
            co[k] = [fr.origin[0], fr.origin[1], -0.5]
            t[k] = k
            nframes += 1
        if nframes != nrec:
            raise ValueError(f"{dump_path} holds {nframes} frames but {record_path} {nrec} records")
        for name, var in box_vars.items():
            var[:] = rec[name]
    tmp.replace(path)
    return nframes


class TrajectoryError(ValueError):
    """A trajectory file that cannot be used: the message names the file and, where it applies,
    the frame and the atom."""


class ShearTrajectory:
    """Read access to ``shear.nc``: frames as (positions (n,2), Box)."""

    def __init__(self, path):
        self.path = Path(path)
        if not self.path.exists():
            raise TrajectoryError(f"{self.path}: no such file")
        try:
            self._nc = netCDF4.Dataset(self.path, "r")
        except OSError as exc:
            raise TrajectoryError(f"{self.path}: not a readable netCDF file ({exc}); "
                                  "delete it and rerun the shear rule to rewrite it") from None
        try:
            self.n_frames = len(self._nc.dimensions["frame"])
            self.diameters = np.asarray(self._nc["diameter"][:], dtype=float)
            self.types = np.asarray(self._nc["atom_types"][:])
            for name in ("coordinates", "box_lx", "box_ly", "box_xy"):
                self._nc[name]
        except (KeyError, IndexError, RuntimeError) as exc:
            self._nc.close()
            raise TrajectoryError(f"{self.path}: not a jampy shear.nc (missing {exc})") from None
        bad = np.flatnonzero(~np.isfinite(self.diameters) | (self.diameters <= 0))
        if len(bad):
            self._nc.close()
            raise TrajectoryError(f"{self.path}: atom {bad[0]} has diameter {self.diameters[bad[0]]}")

    def __len__(self):
        return self.n_frames

    @property
    def variables(self) -> list[str]:
        """Names of the variables in the file."""
        return list(self._nc.variables)

    def series(self, name) -> np.ndarray:
        return np.asarray(self._nc[name][:])

    def _read(self, what, k):
        try:
            return what()
        except (RuntimeError, OSError, IndexError) as exc:
            raise TrajectoryError(f"{self.path}: frame {k} cannot be read ({exc})") from None

    def box(self, k) -> Box:
        nc = self._nc
        lx, ly, xy = self._read(lambda: (float(nc["box_lx"][k]), float(nc["box_ly"][k]), float(nc["box_xy"][k])), k)
        if not (np.isfinite([lx, ly, xy]).all() and lx > 0 and ly > 0):
            raise TrajectoryError(f"{self.path}: frame {k} has an invalid box lx {lx}, ly {ly}, xy {xy}")
        return Box(lx, ly, xy)

    def positions(self, k) -> np.ndarray:
        x = np.ma.filled(self._read(lambda: self._nc["coordinates"][k, :, :2], k), np.nan).astype(float)
        bad = np.flatnonzero(~np.isfinite(x).all(axis=1))
        if len(bad):
            raise TrajectoryError(f"{self.path}: frame {k}, atom {bad[0]} (id {bad[0] + 1}): non-finite "
                                  f"coordinates {x[bad[0]].tolist()} ({len(bad)} atoms in this frame)")
        return x

    def frame(self, k):
        return self.positions(k), self.box(k)

    def attrs(self) -> dict:
        return {a: self._nc.getncattr(a) for a in self._nc.ncattrs()}

    def close(self):
        self._nc.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
