"""``reproduction/seed<K>.nc``: the compact, committed record of one system (netCDF4).

A record outlives the machine that computed it: the ensemble report is rebuilt from
records alone (``jampy report --analysis reproduction/seed*.nc``), and the workflow
skips a seed whose analysed record exists. Two stages:

- ``record_stage = "simulation"``: the system's shear series (strain, sigma_xy, PE,
  pressure, FIRE iterations, converged) and the event plan made from it (the selected
  event, the non-negligible events), the packing's properties, the cost;
- ``record_stage = "analysis"``: everything of ``analysis.nc`` (the same variable
  names and attributes, so :func:`jampy.pipeline.ensemble.load_system` reads a record
  as it reads ``analysis.nc``) except that the per-particle arrays of every window
  snapshot (:data:`THINNED`) keep only the event snapshot (dgamma = 0; NaN elsewhere),
  and those are float32; plus the event frame's positions, box and
  diameters (for the snapshot figures) and the shear series.

Global attributes of both stages: ``format_version`` (:data:`FORMAT`, :mod:`jampy.io.formats`; a record without
one is version 0, upgraded on reading by :func:`_upgrade_v0_to_v1`), ``record_stage``, ``seed``, ``n_atoms``, ``run_name``,
``config`` (the job configuration, JSON), ``config_hash`` (simulation keys, as in
``shear.nc``), ``analysis_hash`` (the analysis section), ``jampy_version``,
``lammps_version``, ``source_shear`` / ``source_analysis`` (file name, size and SHA-256
of the inputs), and the packing and cost attributes of :data:`PACKING` and :data:`COST`.
Units: lj (d, eps, tau), as every jampy file.
"""

from __future__ import annotations

import hashlib
import math
import os
import shutil
from pathlib import Path

import netCDF4
import numpy as np

from jampy.io import analysis_nc, formats, identity
from jampy.physics import predictors

PROGRAM = "jampy record"

#: per-snapshot per-particle arrays (leading dimension dgamma): only the event snapshot is kept
THINNED = ("c_report", *(p.variable for p in predictors.spectral()))

#: stored as float32: the thinned arrays (every other variable keeps its analysis.nc type, so that the
#: report built from records equals the one built from analysis.nc)
FLOAT32 = THINNED

#: per-frame shear series copied from shear.nc (name -> units)
SHEAR_SERIES = {"strain": "1", "shear_stress": "eps/d^2", "potential_energy": "eps", "pressure": "eps/d^2",
                "fire_iterations": "1", "converged": "1"}

#: packing attributes (name -> meaning, units)
PACKING = {
    "phi": ("area fraction of the jammed packing (frame 0 of the shear)", "1"),
    "box_area": ("area lx ly of the box (frame 0 of the shear; the AQS tilt keeps it)", "d^2"),
    "pressure_0": ("virial pressure at gamma = 0", "eps/d^2"),
    "shear_stress_0": ("sigma_xy at gamma = 0", "eps/d^2"),
    "contact_number": ("mean contact number of the non-rattlers at gamma = 0", "1"),
    "rattler_fraction": ("fraction of rattlers (< 3 contacts, removed iteratively) at gamma = 0", "1"),
    "shear_modulus": ("G = d sigma_xy / d gamma, least squares over the first shear_modulus_steps AQS steps",
                      "eps/d^2"),
    "compression_steps": ("compression steps to p > p_target", "1"),
    "compression_fire_iterations": ("FIRE iterations of the whole compression", "1"),
    "compression_affine_starts": ("compression steps started from the affine start because their extrapolated "
                                  "start stopped LAMMPS' energy evaluation, e.g. two disks closer than the pair "
                                  "table's inner distance (compression.extrapolate; -1: not recorded)", "1"),
    "shear_fire_iterations": ("FIRE iterations of the whole shear", "1"),
}

#: CPU and wall seconds per stage, from the Snakemake benchmark files (NaN where not available) plus the killed
#: runs of a resumed compression or shear (:func:`jampy.pipeline.record.with_earlier_runs`)
COST = ("cpu_s_prepare", "cpu_s_jam", "cpu_s_shear", "cpu_s_analyse", "wall_s_prepare", "wall_s_jam",
        "wall_s_shear", "wall_s_analyse")


#: attributes a record of format version 0 may lack, with the value that stands for them: not recorded
#: (``compression_affine_starts`` -1, ``cpu_model`` ""), FIRE minima (the only kind before certified ones)
ATTRIBUTE_DEFAULTS = {"compression_affine_starts": -1, "cpu_model": "", "minima": "fire"}


def _upgrade_v0_to_v1(c: formats.Content) -> None:
    """Format version 0 -> 1 of a record: :data:`ATTRIBUTE_DEFAULTS` where it lacks them; ``box_area`` where it
    lacks it, ``pi/4 sum d^2 / phi`` with the record configuration's diameters in equal numbers (jampy's packings:
    half of the ``n_atoms`` particles of each diameter, ``lammps_inputs/create.lmp``; N is even, jampy.config);
    ``compression_unconverged_steps`` 0 (a simulation record; an analysed one has the analysis part's,
    :func:`_upgrade_analysis_part`)."""
    for k, v in ATTRIBUTE_DEFAULTS.items():
        c.default(k, v)
    c.default("compression_unconverged_steps", 0)
    if "box_area" not in c.attrs:
        import json

        from jampy import config as jconfig

        identity.require(c.path, c.attrs, ("n_atoms", "phi", "config"))
        d1, d2 = jconfig.settings(jconfig.with_implicit(json.loads(c.attrs["config"]))).system.diameters
        c.attrs["box_area"] = float(np.pi / 4 * int(c.attrs["n_atoms"]) / 2 * (d1**2 + d2**2) / float(c.attrs["phi"]))


def _upgrade_analysis_part(c: formats.Content) -> None:
    """The analysis part of an analysed record, upgraded by the analysis format's chain from its own version
    (:data:`jampy.io.analysis_nc.RECORD_ATTRIBUTE`; 0 where the record has none)."""
    if c.attrs.get("record_stage") == "analysis":
        formats.upgrade(analysis_nc.FORMAT, c, attribute=analysis_nc.RECORD_ATTRIBUTE)


#: the format of a record, both stages (:mod:`jampy.io.formats`); an analysed record's analysis part has its own
#: version, :data:`jampy.io.analysis_nc.RECORD_ATTRIBUTE`
FORMAT = formats.register("record", 1, {0: _upgrade_v0_to_v1}, then=_upgrade_analysis_part)


class RecordError(ValueError):
    """A record that cannot be used or written; the message names the file."""


def file_identity(path) -> str:
    """``name size sha256`` of a file: what a record was made from."""
    path = Path(path)
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 22), b""):
            h.update(block)
    return f"{path.name} {path.stat().st_size} {h.hexdigest()}"


def _put(nc, name, dims, values, units="1", long_name="", dtype=None):
    values = np.asarray(values)
    if dtype is None:
        dtype = values.dtype if values.dtype.kind in "iuf" else str
    v = nc.createVariable(name, dtype, dims, zlib=dtype is not str, complevel=4, shuffle=True)
    v.units, v.long_name = units, long_name
    if dtype is str:
        for i, s in enumerate(values):
            v[i] = str(s)
    else:
        v[:] = values
    return v


def _set_attributes(nc, attrs: dict) -> None:
    """Global attributes of an open dataset (booleans as 0/1: netCDF has no boolean attribute)."""
    for k, v in attrs.items():
        setattr(nc, k, int(v) if isinstance(v, (bool, np.bool_)) else v)


def write(path, *, attrs: dict, shear: dict, event_frame_state=None, analysis_path=None,
          certificates: dict | None = None) -> Path:
    """Write a record atomically (``.part`` renamed at the end).

    Parameters
    ----------
    attrs : dict
        Global attributes (provenance, :data:`PACKING`, :data:`COST`, the event plan of a
        simulation record).
    shear : dict
        :data:`SHEAR_SERIES` arrays (per frame).
    event_frame_state : tuple, optional
        (positions (N, 2), (lx, ly, xy), diameters (N,)) at the event frame t (analysis stage).
    analysis_path : path-like, optional
        ``analysis.nc`` whose every variable and attribute is copied (analysis stage).
    certificates : dict, optional
        The per-frame certificates of a certified trajectory (``minima.nc``,
        :data:`jampy.pipeline.certify.CERTIFICATE_VARIABLES`: name -> (array, units, long name)), kept under
        their own names.
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".part")
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with netCDF4.Dataset(tmp, "w", format="NETCDF4") as nc:
            if analysis_path is not None:
                _copy_analysis(nc, analysis_path)
            nc.program = PROGRAM
            nc.Conventions = "CF-1.8"
            nc.title = f"jampy record (seed {attrs.get('seed', '?')}, stage {attrs.get('record_stage', '?')})"
            _set_attributes(nc, attrs)
            if analysis_path is not None:  # the copied analysis.nc's version is the version of its part
                setattr(nc, analysis_nc.RECORD_ATTRIBUTE, getattr(nc, formats.ATTRIBUTE, 0))
            nc.format_version = FORMAT.current
            nf = len(shear["strain"])
            if "frame" not in nc.dimensions:
                nc.createDimension("frame", nf)
            elif len(nc.dimensions["frame"]) != nf:
                raise RecordError(f"{analysis_path}: {len(nc.dimensions['frame'])} frames, the shear series {nf}")
            for name, units in SHEAR_SERIES.items():
                out = f"shear_{name}"
                _put(nc, out, ("frame",), shear[name], units, f"{name} of every AQS frame (shear.nc)")
            for name, (values, units, long_name) in (certificates or {}).items():
                _put(nc, name, ("frame",), values, units, long_name)
            if event_frame_state is not None:
                pos, box, diam = event_frame_state
                if "atom" not in nc.dimensions:
                    nc.createDimension("atom", len(diam))
                nc.createDimension("xy", 2)
                nc.createDimension("box_param", 3)
                _put(nc, "event_positions", ("atom", "xy"), np.asarray(pos, float), "d",
                     "positions at the event frame t (Cartesian, LAMMPS atom order)")
                _put(nc, "event_box", ("box_param",), np.asarray(box, float), "d", "lx, ly, xy of the event frame t")
                _put(nc, "diameter", ("atom",), np.asarray(diam, float), "d", "particle diameters")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def _copy_analysis(nc, analysis_path) -> None:
    """Every dimension, variable and attribute of ``analysis.nc`` into ``nc``, thinned (:data:`THINNED`)."""
    try:
        src = netCDF4.Dataset(analysis_path)
    except OSError as exc:
        raise RecordError(f"{analysis_path}: not a readable netCDF file ({exc}); delete it and rerun the "
                          "analysis (rule analyse_system)") from None
    with src:
        for k in src.ncattrs():
            setattr(nc, k, src.getncattr(k))
        for name, dim in src.dimensions.items():
            nc.createDimension(name, len(dim))
        keep = None
        if "snapshot_frame" in src.variables:
            sf = np.asarray(src["snapshot_frame"][:])
            t = int(src.getncattr("event_frame"))
            keep = int(np.flatnonzero(sf == t)[0]) if (sf == t).any() else 0
        for name, v in src.variables.items():
            data = v[:]
            if v.dtype is str:
                _put(nc, name, v.dimensions, np.asarray(data, dtype=object), getattr(v, "units", "1"),
                     getattr(v, "long_name", ""), dtype=str)
                continue
            data = np.ma.filled(data, np.nan) if v.dtype.kind == "f" else np.asarray(data)
            dtype = "f4" if name in FLOAT32 else v.dtype
            if name in THINNED and keep is not None:
                thin = np.full(data.shape, np.nan)
                thin[keep] = data[keep]
                data = thin
            out = _put(nc, name, v.dimensions, data, getattr(v, "units", "1"), getattr(v, "long_name", ""),
                       dtype=dtype)
            if name in THINNED:
                out.comment = "record: only the event snapshot (dgamma = 0) is kept, NaN elsewhere"


def read(path) -> dict:
    """``{"attrs": ..., "shear": {name: array}, "event_state": (pos, box, diam) or None, "n_snapshots": int,
    "lowest_omega2": (frames, k) array or None, "omega2_max_event": float}`` of a record; ``n_snapshots``: the
    analysis window's snapshots (dimension ``dgamma``; 0 in a simulation record); ``lowest_omega2``: the k lowest
    non-translation eigenvalues of every frame (analysis records; None otherwise); ``omega2_max_event``: the
    largest eigenvalue at the selected event frame, ``||D||_2`` there (NaN without one)."""
    path = Path(path)
    try:
        with netCDF4.Dataset(path) as nc:
            if getattr(nc, "program", None) != PROGRAM:
                raise RecordError(f"{path}: not a jampy record (program {getattr(nc, 'program', 'unknown')!r})")
            try:
                c = formats.upgrade(FORMAT, formats.netcdf_content(nc, path))
            except ValueError as exc:
                raise RecordError(str(exc)) from None
            attrs = c.attrs
            shear = {k: np.asarray(nc[f"shear_{k}"][:]) for k in SHEAR_SERIES}
            try:
                identity.check_record(path, attrs, len(shear["strain"]))
                identity.require(path, attrs, (*PACKING, *COST, *ATTRIBUTE_DEFAULTS, "first_event_strain",
                                               "n_unconverged_frames", "compression_unconverged_steps"))
                for k in ("strain", "shear_stress", "potential_energy", "pressure"):
                    identity.check_finite(path, f"shear_{k}", np.ma.filled(nc[f"shear_{k}"][:], np.nan))
            except identity.IdentityError as exc:
                raise RecordError(str(exc)) from None
            state = None
            if "event_positions" in nc.variables:
                state = (np.asarray(nc["event_positions"][:], float), tuple(float(x) for x in nc["event_box"][:]),
                         np.asarray(nc["diameter"][:], float))
            n_snapshots = len(nc.dimensions["dgamma"]) if "dgamma" in nc.dimensions else 0
            low = np.ma.filled(nc["lowest_omega2"][:], np.nan).astype(float) if "lowest_omega2" in nc.variables else None
            w2 = np.ma.filled(nc["omega2_event"][:], np.nan) if "omega2_event" in nc.variables else np.array([])
            norm = float(np.nanmax(w2)) if np.isfinite(w2).any() else math.nan
    except OSError as exc:
        raise RecordError(f"{path}: not a readable netCDF file ({exc})") from None
    return {"attrs": attrs, "shear": shear, "event_state": state, "n_snapshots": n_snapshots,
            "lowest_omega2": low, "omega2_max_event": norm}


def add_attributes(path, attrs: dict, entries: dict | None = None) -> Path:
    """Set global attributes of an existing record, atomically (a copy is changed, then renamed over it): an
    upgrade that adds what a later jampy computes (e.g. :data:`jampy.io.analysis_nc.FLOW_ATTRS`) and changes
    nothing else in the file; ``entries`` (``{variable: (index, value)}``) also sets single entries of variables
    the record has (a name it lacks is left out)."""
    path = Path(path)
    if not is_record(path):
        raise RecordError(f"{path}: not a jampy record")
    tmp = path.with_name(path.name + ".part")
    try:
        shutil.copyfile(path, tmp)
        with netCDF4.Dataset(tmp, "a") as nc:
            _set_attributes(nc, attrs)
            for name, (index, value) in (entries or {}).items():
                if name in nc.variables:
                    nc[name][index] = value
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def selected_event_entries(path, values: dict) -> dict:
    """``{variable: (index, value)}`` for :func:`add_attributes`: each of ``values``' per-event variables (dimension
    ``all_event``) at the selected event's index (``all_event_selected``); the variables the record lacks left out."""
    with netCDF4.Dataset(path) as nc:
        have = [k for k in values if k in nc.variables]
        if not have:
            return {}
        sel = int(np.flatnonzero(np.asarray(nc["all_event_selected"][:]))[0])
    return {k: (sel, values[k]) for k in have}


def holds_ranks(path) -> bool:
    """True if the record ``path`` holds the rank curves of an analysed event (variable ``rank_c``)."""
    with netCDF4.Dataset(path) as nc:
        return "rank_c" in nc.variables


def is_record(path) -> bool:
    """True if ``path`` is a jampy record (by its ``program`` attribute)."""
    try:
        with netCDF4.Dataset(path) as nc:
            return getattr(nc, "program", "") == PROGRAM
    except OSError:
        return False
