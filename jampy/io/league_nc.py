"""``league.nc``: the league-table scores of one system, one layout for writing and reading.

Written by the rule ``league_system`` (:func:`jampy.pipeline.league.evaluate_system`), read by
the rule ``league`` (:func:`jampy.pipeline.league.league_table`). :data:`VARIABLES` lists the
variables of a system with a selected event (``status == "ok"``); a skipped system's file has
only the global attributes (``status``, ``reason``, ``seed``, the hashes of its analysis and the
identities of its sources). :func:`write` and :func:`read` both work from that table.

The file also keeps the window snapshots' coordinates (:data:`WINDOW_VARIABLES`), so that the
ensemble stage evaluates the learned softness on them without the system's ``shear.nc``: the
league table is rebuilt from committed records and league files alone. They are stored as
fractional coordinates in 32-bit fixed point, differenced along the window (:func:`encode_positions`;
1.4 MB per N = 2500 system of 201 snapshots with zlib): exact to ``(lx + |xy|) / 2**33`` in x and
``ly / 2**33`` in y (7e-9 at N = 2500), and decoded by :func:`decode_positions`. A file may lack
them (:func:`needs_shear`); ``jampy league-window`` adds them from the system's ``shear.nc``.
"""

from __future__ import annotations

from pathlib import Path

import netCDF4
import numpy as np

from jampy.io import formats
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
#: the window snapshots' coordinates (:func:`encode_positions`); a file may lack them (:func:`needs_shear`)
WINDOW_VARIABLES = {
    "diameter": ("f8", ("atom",), "d", "particle diameter"),
    "window_lx": ("f8", ("dgamma",), "d", "box edge length along x at the window snapshot"),
    "window_ly": ("f8", ("dgamma",), "d", "box edge length along y at the window snapshot"),
    "window_xy": ("f8", ("dgamma",), "d", "box tilt factor xy at the window snapshot"),
    "window_position_code": ("i4", ("dgamma", "atom", "spatial"), "1",
                             "fractional coordinates s = H^-1 r as unsigned 32-bit fixed point u = round(s 2^32) mod "
                             "2^32, differenced along dgamma (the first snapshot's u itself); decode: u = cumsum mod "
                             "2^32 as uint32, s = u / 2^32, x = s_x lx + s_y xy, y = s_y ly"),
}
#: fixed-point scale of the fractional coordinates in ``window_position_code``
POSITION_SCALE = 2**32
#: label variables (strings along their dimension), not returned by :func:`read`
LABELS = ("predictor", "metric")


def _upgrade_v0_to_v1(c: formats.Content) -> None:
    """Format version 0 -> 1: the layout is the same (version 1 adds only ``format_version``); a version-0 file
    without the window coordinates keeps lacking them (:func:`needs_shear`: they come from the shear, not from the
    file), and one without ``scored`` is refused by :func:`read`."""


#: the format of league.nc and of the committed ``seed<K>.league.nc`` (:mod:`jampy.io.formats`)
FORMAT = formats.register("league", 1, {0: _upgrade_v0_to_v1})


def encode_positions(positions, boxes) -> np.ndarray:
    """Window snapshots' positions -> ``window_position_code`` (int32; positions exact to ``(lx + |xy|) / 2**33``).

    Parameters
    ----------
    positions : (S, N, 2) array
        Positions (length) of S snapshots, in any periodic image.
    boxes : sequence of :class:`jampy.geometry.box.Box`
        The S snapshots' boxes.

    Returns
    -------
    (S, N, 2) int32 ndarray
        Fractional coordinates wrapped into [0, 1) as unsigned 32-bit fixed point, differenced along the
        snapshots modulo 2**32 (stored as int32): consecutive AQS snapshots move by little in fractional
        coordinates (the affine part moves the box, not them), so the differences are small integers
        that zlib compresses, and a particle crossing the boundary is still a small difference.
    """
    x = np.asarray(positions, dtype=float)
    if x.ndim != 3 or x.shape[2] != 2 or len(boxes) != len(x):
        raise ValueError(f"positions of shape {x.shape} and {len(boxes)} boxes: want (S, N, 2) and S boxes")
    if not np.isfinite(x).all():
        raise ValueError("non-finite positions cannot be encoded")
    s = np.stack([b.to_fractional(p) for p, b in zip(x, boxes)])
    u = (np.rint((s - np.floor(s)) * POSITION_SCALE).astype(np.int64) % POSITION_SCALE).astype(np.uint32)
    d = np.diff(u, axis=0, prepend=np.zeros((1, *u.shape[1:]), np.uint32))  # uint32: modulo 2**32
    return d.view(np.int32)


def decode_positions(code, lx, ly, xy) -> np.ndarray:
    """``window_position_code`` and the snapshots' boxes -> (S, N, 2) positions in the primary cell (length)."""
    u = np.cumsum(np.asarray(code, dtype=np.int32).view(np.uint32), axis=0, dtype=np.uint32)
    s = u / float(POSITION_SCALE)
    lx, ly, xy = (np.asarray(v, dtype=float)[:, None] for v in (lx, ly, xy))
    return np.stack([s[..., 0] * lx + s[..., 1] * xy, s[..., 1] * ly], axis=-1)


def window_frames(league: dict):
    """(diameters, [(positions, Box), ...] per window snapshot) from a :func:`read` dict that keeps them."""
    from jampy.geometry.box import Box

    x = decode_positions(league["window_position_code"], league["window_lx"], league["window_ly"],
                         league["window_xy"])
    boxes = [Box(float(a), float(b), float(c)) for a, b, c in zip(league["window_lx"], league["window_ly"],
                                                                  league["window_xy"])]
    return np.asarray(league["diameter"], dtype=float), list(zip(x, boxes))


def keeps_window(league: dict) -> bool:
    """True if a :func:`read` dict has the window snapshots' coordinates."""
    return all(k in league for k in WINDOW_VARIABLES)


def needs_shear(path) -> bool:
    """True if the league file at ``path`` exists, has a selected event and no window coordinates: its
    softness needs the system's ``shear.nc``. Reads the header only."""
    path = Path(path)
    if not path.exists():
        return False
    try:
        with netCDF4.Dataset(path) as nc:
            return getattr(nc, "status", "") == "ok" and not all(k in nc.variables for k in WINDOW_VARIABLES)
    except OSError:
        return False  # unreadable: read() says so, with the remedy


def write(path, attrs: dict, data: dict | None, predictors=()) -> Path:
    """Write ``league.nc`` atomically (a ``.nc.part`` file renamed at the end).

    Parameters
    ----------
    path : path-like
    attrs : dict
        Global attributes (``status``, ``reason``, ``seed``, hashes, source identities, ``cost_s``).
    data : dict or None
        Every :data:`VARIABLES` entry (``dgamma`` under the key ``snapshot_dgamma``) and ``n_atoms``;
        optionally ``window_positions`` ((S, N, 2), length), ``window_boxes`` (S Boxes) and ``diameter``,
        written as :data:`WINDOW_VARIABLES`. None for a skipped system (attributes only).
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
        nc.format_version = FORMAT.current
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
    if "window_positions" in data:
        boxes = data["window_boxes"]
        nc.createDimension("spatial", 2)
        values = {"diameter": data["diameter"], "window_lx": [b.lx for b in boxes],
                  "window_ly": [b.ly for b in boxes], "window_xy": [b.xy for b in boxes],
                  "window_position_code": encode_positions(data["window_positions"], boxes)}
        for name, (dt, dims, units, desc) in WINDOW_VARIABLES.items():
            # no fill value: any int32 is a valid code (read with auto-masking off)
            v = nc.createVariable(name, dt, dims, zlib=True, complevel=4, shuffle=True, fill_value=False)
            v.units, v.long_name = units, desc
            v[:] = np.asarray(values[name])


def read(path) -> dict:
    """``league.nc`` as one dict: the global attributes and the :data:`VARIABLES` arrays (float NaN-filled).

    Raises ``ValueError`` (one line, with the remedy) for a file that cannot be read.
    """
    try:
        out = _read(path)
    except (OSError, RuntimeError, KeyError, IndexError) as exc:
        raise ValueError(f"{path}: cannot be read ({' '.join(str(exc).split())}); it may be truncated: delete it "
                         "and rerun the rule league_system") from None
    from jampy.io import identity

    identity.require(path, out, ("seed", "config_hash", "analysis_hash", "status", "reason"))
    identity.integer(path, out, "seed", 1)
    identity.text(path, out, "status", identity.STATUSES)
    return out


def _read(path) -> dict:
    with netCDF4.Dataset(path) as nc:
        out = formats.upgrade(FORMAT, formats.netcdf_content(nc, path)).attrs
        if out.get("status") == "ok" and "scored" not in nc.variables:
            raise KeyError("no variable 'scored' (written by jampy before the league could be built from records)")
        for k in nc.variables:
            if k in LABELS:
                continue
            v = nc[k]
            if v.dtype.kind != "f":
                v.set_auto_mask(False)  # integers have no missing values (a code may equal the default fill)
            out[k] = np.ma.filled(v[:], np.nan) if v.dtype.kind == "f" else np.asarray(v[:])
    return out
