"""The AQS shear trajectory ``shear.nc``: the AMBER NetCDF trajectory convention, for every reader.

The file is the classic 64-bit-offset netCDF format with the AMBER convention's names and
units, so that MDAnalysis (``mda.Universe(topology, "shear.nc")``), ASE
(``ase.io.read("shear.nc", ":", format="netcdftrajectory")``), OVITO and plain netCDF4 open
it. Layout (dimensions ``frame`` (unlimited), ``atom``, ``spatial`` = 3, ``cell_spatial`` = 3,
``cell_angular`` = 3, ``label`` = 5):

- ``coordinates(frame, atom, spatial)`` float64, Cartesian, z = 0. **Units:** lengths are in
  units of the small diameter d; the AMBER convention requires the unit names ``angstrom``
  and ``picosecond``, which are therefore the ``units`` attributes (1 d written as 1 Angstrom;
  the attribute ``jampy_units`` says so);
- ``cell_lengths(frame, cell_spatial)``, ``cell_angles(frame, cell_angular)``: the AMBER
  cell a = (lx, 0, 0), b = (xy, ly, 0), c = (0, 0, lz). The system is 2D: c is a dummy
  thickness lz = max(lx, |b|), longer than any neighbour cutoff inside the plane, so 3D
  readers (ASE neighbour lists, OVITO coordination) find no image along z;
- ``cell_origin(frame, cell_spatial)``: (xlo, ylo, zlo) of the LAMMPS box;
- exact box per frame ``box_lx``, ``box_ly``, ``box_xy`` (d);
- per atom ``atom_id`` (LAMMPS id; not ``id``, which ASE would take for a per-frame index),
  ``atom_types`` (1 small, 2 large), ``diameter`` and ``radius`` (d; OVITO's Radius);
- per frame ``time`` (= frame index, named picosecond by the convention), ``strain``,
  ``shear_stress`` (sigma_xy, eps/d^2), ``potential_energy`` (total, eps), ``pressure``
  (eps/d^2), ``fire_iterations``, ``rms_force`` (per dof, eps/d), ``energy_change`` (per
  particle, eps), ``converged`` (1/0); each variable has ``units`` and ``long_name``;
- global attributes: Conventions, ConventionVersion, program, programVersion, title, seed,
  config (YAML) and config_hash (:func:`jampy.config.simulation_hash`), ``format_version``
  (:data:`FORMAT`, :mod:`jampy.io.formats`), ``compression_unconverged_steps``, ``cpu_model``.

``minima.nc`` (:mod:`jampy.pipeline.certify`) is a copy of ``shear.nc`` with the certified frames and the
certificate variables: the same format and version.
"""

from __future__ import annotations

from pathlib import Path

import netCDF4
import numpy as np

from jampy.geometry.box import Box
from jampy.io import benchmark, formats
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

#: the one unit vocabulary of jampy's files: d (small diameter), eps (energy), tau (time), 1
LONG_NAMES = {
    "strain": "simple shear strain gamma = tilt / ly",
    "shear_stress": "shear stress sigma_xy = -P_xy (virial)",
    "potential_energy": "total potential energy",
    "pressure": "virial pressure",
    "fire_iterations": "FIRE iterations of the minimisation",
    "rms_force": "final rms force per degree of freedom",
    "energy_change": "energy change per particle between the two FIRE tests",
    "converged": "1 if the state met both FIRE criteria",
    "box_lx": "box length x (exact)",
    "box_ly": "box length y (exact)",
    "box_xy": "box tilt xy (exact)",
}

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


#: the comment that starts the line of a step started from the affine start after its extrapolated start
#: failed; the same as :data:`jampy.simulate.checkpoint.AFFINE_TAG`, which writes it (io and simulate are one
#: layer and do not import each other; tests/test_extrapolated_start.py reads the written line back)
AFFINE_TAG = "# affine_start"


def affine_starts(path) -> list[int]:
    """The steps (compression) or frames (shear) of a per-step record that started from the affine start
    because their extrapolated start failed (its :data:`AFFINE_TAG` lines); empty for most runs."""
    with Path(path).open() as fh:
        return sorted({int(line.split()[2]) for line in fh if line.startswith(AFFINE_TAG)})


def cell_lengths_angles(box: Box, lz: float | None = None):
    """AMBER cell lengths and angles (degrees) of a 2D LAMMPS box.

    ``lz`` (default max(lx, |b|)) is the dummy thickness of the 2D system, longer than any
    in-plane cutoff, so that 3D readers see no periodic image along z.
    """
    b = np.hypot(box.xy, box.ly)
    gamma = np.degrees(np.arccos(box.xy / b))
    return np.array([box.lx, b, max(box.lx, b) if lz is None else lz]), np.array([90.0, 90.0, gamma])


def _record_notes(record_path) -> dict:
    """shear.nc attributes from the comment lines of a shear record: the killed runs of a resumed job
    (``shear_earlier_*``) and the frames whose extrapolated start failed (``shear_affine_starts``)."""
    notes = {f"shear_earlier_{k}": v for k, v in (benchmark.earlier_runs(record_path) or {}).items()}
    affine = affine_starts(record_path)
    if affine:
        notes["shear_affine_starts"] = " ".join(str(k) for k in affine)
    return notes


def write_shear_netcdf(path, dump_path, record_path, diameters, attrs=None) -> int:
    """Convert the shear dump + record to ``shear.nc``; returns the frame count."""
    rec = read_record(record_path)
    nrec = len(rec["frame"])
    path = Path(path)
    tmp = path.with_suffix(".nc.part")
    with netCDF4.Dataset(tmp, "w", format="NETCDF3_64BIT_OFFSET") as nc:
        nc.Conventions = "AMBER"
        nc.ConventionVersion = "1.0"
        nc.program, nc.format_version = "jampy", FORMAT.current
        from jampy import __version__

        nc.programVersion = __version__
        nc.title = "jampy AQS shear trajectory (2D, lengths in small diameters d)"
        nc.application = "jampy"
        nc.jampy_units = ("lengths in d (small diameter), written as 'angstrom' as the AMBER convention requires; "
                          "time is the frame index, written as 'picosecond'; energies in eps")
        # every attribute of the format version: one a caller does not know (no compression record) at its default
        for k, v in {**ATTRIBUTE_DEFAULTS, **(attrs or {}), **_record_notes(record_path)}.items():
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

        def mk(name, dtype, dims, units, long_name):
            var = nc.createVariable(name, dtype, dims)
            var.units = units
            var.long_name = long_name
            return var

        nframes = 0
        for k, fr in enumerate(iter_frames(dump_path)):
            if k == 0:
                n = len(fr.ids)
                nc.createDimension("atom", n)
                coords = mk("coordinates", "f8", ("frame", "atom", "spatial"), "angstrom",
                            "Cartesian positions, z = 0 (lengths in d)")
                cl = mk("cell_lengths", "f8", ("frame", "cell_spatial"), "angstrom",
                        "cell lengths a, b, c (c: dummy thickness of the 2D system)")
                ca = mk("cell_angles", "f8", ("frame", "cell_angular"), "degree", "cell angles alpha, beta, gamma")
                co = mk("cell_origin", "f8", ("frame", "cell_spatial"), "angstrom", "origin (xlo, ylo, zlo) of the box")
                t = mk("time", "f8", ("frame",), "picosecond", "frame index (AMBER unit name)")
                ids = mk("atom_id", "i4", ("atom",), "1", "LAMMPS atom id")
                ids[:] = fr.ids
                ty = mk("atom_types", "i4", ("atom",), "1", "particle type (1 small, 2 large)")
                ty[:] = fr.types
                dm = mk("diameter", "f8", ("atom",), "d", "disk diameter")
                dm[:] = np.asarray(diameters, dtype=float)[fr.types - 1]
                rd = mk("radius", "f8", ("atom",), "d", "disk radius (OVITO's Radius)")
                rd[:] = 0.5 * np.asarray(diameters, dtype=float)[fr.types - 1]
                box_vars = {}
                for name in RECORD_COLUMNS[1:]:
                    dtype = "i4" if name in ("fire_iterations", "converged") else "f8"
                    box_vars[name] = mk(name, dtype, ("frame",), _UNITS[name], LONG_NAMES[name])
                ids0 = fr.ids
            elif not np.array_equal(fr.ids, ids0):
                raise ValueError(f"{dump_path}: frame {k} has different atom ids than frame 0")
            xyz = np.zeros((len(fr.ids), 3))
            xyz[:, :2] = fr.positions
            coords[k] = xyz
            lengths, angles = cell_lengths_angles(fr.box)
            cl[k] = lengths
            ca[k] = angles
            co[k] = [fr.origin[0], fr.origin[1], -0.5 * lengths[2]]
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


#: the per-frame series every reader uses, finite at every frame (:meth:`ShearTrajectory.series`)
FINITE_SERIES = ("strain", "shear_stress", "potential_energy", "pressure")


#: global attributes a shear.nc of format version 0 may lack, with the value that stands for them (never its
#: identity, ``seed`` and ``config_hash``: :func:`jampy.io.identity.check_shear`): no unconverged compression step
#: recorded, the machine not recorded
ATTRIBUTE_DEFAULTS = {"compression_unconverged_steps": 0, "cpu_model": ""}


def _upgrade_v0_to_v1(c: formats.Content) -> None:
    """Format version 0 -> 1: :data:`ATTRIBUTE_DEFAULTS` where the file lacks them, and a ``converged`` variable
    of ones (every frame converged, the layout's meaning) where it has none."""
    for k, v in ATTRIBUTE_DEFAULTS.items():
        c.default(k, v)
    if not c.has("converged") and "frame" in c.dims:
        c.add("converged", np.ones(c.dims["frame"], np.int32), "i4", ("frame",), "1", LONG_NAMES["converged"])


#: the format of shear.nc and minima.nc (:mod:`jampy.io.formats`)
FORMAT = formats.register("shear", 1, {0: _upgrade_v0_to_v1})


def attribute(attrs: dict, name: str, path="shear.nc"):
    """Global attribute ``name`` of ``attrs`` (:meth:`ShearTrajectory.attrs`, upgraded to the current format);
    one it lacks raises :class:`jampy.io.identity.IdentityError` naming file and attribute."""
    from jampy.io.identity import require

    require(path, attrs, (name,))
    return attrs[name]


def _whole(path) -> bool:
    """Whether a classic-format netCDF file holds every byte its header declares (netCDF4 reads the missing
    part of a truncated file as zeros; scipy's reader, which maps the file, refuses it)."""
    import warnings

    from scipy.io import netcdf_file

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            f = netcdf_file(path, "r", mmap=True)
            f.close()
    except (ValueError, TypeError, OSError, IndexError):
        return False
    return True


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
            self._content = formats.upgrade(FORMAT, formats.netcdf_content(self._nc, self.path))
        except formats.FormatError as exc:
            self._nc.close()
            raise TrajectoryError(str(exc)) from None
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
        if self._nc.data_model.startswith("NETCDF3") and not _whole(self.path):
            self._nc.close()
            raise TrajectoryError(f"{self.path}: truncated (shorter than the {self.n_frames} frames its header "
                                  "declares: a copy or a write that did not finish); delete it and rerun the shear "
                                  "rule, or copy it again")

    def __len__(self):
        return self.n_frames

    @property
    def variables(self) -> list[str]:
        """Names of the variables of the (upgraded) file."""
        return list(self._nc.variables) + [k for k in self._content.added if k not in self._nc.variables]

    def series(self, name) -> np.ndarray:
        """The per-frame variable ``name`` as an array; one of :data:`FINITE_SERIES` with a NaN or an infinity
        raises :class:`TrajectoryError` naming the variable and the frame."""
        if name in self._content.added:
            return np.asarray(self._content.added[name].values)
        values = np.ma.filled(self._nc[name][:], np.nan) if self._nc[name].dtype.kind == "f" else self._nc[name][:]
        values = np.asarray(values)
        if name in FINITE_SERIES:
            from jampy.io.identity import IdentityError, check_finite

            try:
                check_finite(self.path, name, values, index="frame")
            except IdentityError as exc:
                raise TrajectoryError(str(exc).replace("delete it and rerun the rule that writes it",
                                                       "delete it and rerun the shear rule")) from None
        return values

    @property
    def certified(self) -> bool:
        """Whether the file is a certified trajectory (``minima.nc``: it has the per-frame ``certificate``)."""
        return "certificate" in self.variables

    def series_or_missing(self, name) -> np.ndarray:
        """The per-frame variable ``name``; for a file without it, what stands for it: every frame
        converged (``converged``, ones) or NaN (any other)."""
        if name in self.variables:
            return self.series(name)
        return np.full(self.n_frames, np.nan)

    def converged(self) -> np.ndarray:
        """Per frame, True if it met both FIRE criteria (a file of format version 0 without the ``converged``
        variable: every frame, :func:`_upgrade_v0_to_v1`)."""
        return self.series("converged").astype(bool)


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
        """The global attributes, upgraded to the current format (:func:`_upgrade_v0_to_v1`)."""
        return dict(self._content.attrs)

    def identity(self) -> dict:
        """:meth:`attrs`, after checking that they hold the file's identity (:func:`jampy.io.identity.check_shear`)."""
        from jampy.io.identity import check_shear

        at = self.attrs()
        check_shear(self.path, at)
        return at

    def close(self):
        self._nc.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
