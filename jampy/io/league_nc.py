"""``league.nc``: the league-table scores of one system, one layout for writing and reading.

Written by the rule ``league_system`` (:func:`jampy.pipeline.league.evaluate_system`), read by
the rule ``league`` (:func:`jampy.pipeline.league.league_table`). :data:`VARIABLES` lists the
variables of a system with a selected event (``status == "ok"``); a skipped system's file has
only the global attributes (``status``, ``reason``, ``seed``, the hashes of its analysis and the
identities of its sources). :func:`write` and :func:`read` both work from that table.
"""

from __future__ import annotations

from pathlib import Path

import netCDF4
import numpy as np

from jampy.vocabulary import METRICS

#: name -> (netCDF type, dimensions, units, description); present when ``status == "ok"``
VARIABLES = {
    "dgamma": ("f8", ("dgamma",), "1", "gamma_r - gamma_p"),
    "snapshot_frame": ("i8", ("dgamma",), "1", "frame of the window snapshot"),
    "scores": ("f8", ("predictor", "metric", "dgamma"), "1", "jampy.pipeline.scores metrics"),
    "scored": ("i1", ("dgamma", "atom"), "1",
               "1 for the particles scored at the snapshot (the non-rattlers, those with a vibrality)"),
    "mu": ("f8", ("mu",), "d", "radii of the structure functions"),
    "features_event": ("f4", ("atom", "feature"), "1",
                       "radial structure functions G_X(i; mu) at the event frame t, species-major"),
    "species": ("i1", ("atom",), "1", "0 small, 1 large"),
    "positive": ("i1", ("atom",), "1", "rearranging set of the ROC metrics"),
    "rattler_event": ("i1", ("atom",), "1", "rattler at frame t"),
    "d2min_event": ("f8", ("atom",), "d^2", "D2min over the event"),
}
#: label variables (strings along their dimension), not returned by :func:`read`
LABELS = ("predictor", "metric")


def write(path, attrs: dict, data: dict | None, predictors=()) -> Path:
    """Write ``league.nc`` atomically (a ``.nc.part`` file renamed at the end).

    Parameters
    ----------
    path : path-like
    attrs : dict
        Global attributes (``status``, ``reason``, ``seed``, hashes, source identities, ``cost_s``).
    data : dict or None
        Every :data:`VARIABLES` entry (``dgamma`` under the key ``snapshot_dgamma``) and ``n_atoms``;
        None for a skipped system (attributes only).
    predictors : sequence of str
        Names along the predictor dimension of ``scores``.
    """
    path = Path(path)
    tmp = path.with_suffix(".nc.part")
    with netCDF4.Dataset(tmp, "w", format="NETCDF4") as nc:
        nc.Conventions = "CF-1.8"
        nc.title = f"jampy league-table scores (seed {attrs.get('seed', '?')})"
        for k, v in attrs.items():
            setattr(nc, k, v)
        if data is not None:
            _write_data(nc, data, tuple(predictors))
    tmp.replace(path)
    return path


def _write_data(nc, data: dict, predictors: tuple) -> None:
    nc.predictors = " ".join(predictors)
    nc.metrics = " ".join(METRICS)
    sizes = {"predictor": len(predictors), "metric": len(METRICS), "dgamma": len(data["snapshot_frame"]),
             "atom": data["n_atoms"], "mu": len(data["mu"]), "feature": data["features_event"].shape[1]}
    for dim, n in sizes.items():
        nc.createDimension(dim, n)
    for name, labels in (("predictor", predictors), ("metric", METRICS)):
        v = nc.createVariable(name, str, (name,))
        for i, lab in enumerate(labels):
            v[i] = lab
    for name, (dt, dims, units, desc) in VARIABLES.items():
        v = nc.createVariable(name, dt, dims, zlib=True, complevel=1)
        v.units, v.long_name = units, desc
        v[:] = np.asarray(data["snapshot_dgamma" if name == "dgamma" else name])


def read(path) -> dict:
    """``league.nc`` as one dict: the global attributes and the :data:`VARIABLES` arrays (float NaN-filled).

    Raises ``ValueError`` (one line, with the remedy) for a file that cannot be read.
    """
    try:
        return _read(path)
    except (OSError, RuntimeError, KeyError, IndexError) as exc:
        raise ValueError(f"{path}: cannot be read ({' '.join(str(exc).split())}); it may be truncated: delete it "
                         "and rerun the rule league_system") from None


def _read(path) -> dict:
    with netCDF4.Dataset(path) as nc:
        out = {k: getattr(nc, k) for k in nc.ncattrs()}
        if out.get("status") == "ok" and "scored" not in nc.variables:
            raise KeyError("no variable 'scored' (written by jampy before the league could be built from records)")
        for k in nc.variables:
            if k in LABELS:
                continue
            v = nc[k]
            out[k] = np.ma.filled(v[:], np.nan) if v.dtype.kind == "f" else np.asarray(v[:])
    return out
