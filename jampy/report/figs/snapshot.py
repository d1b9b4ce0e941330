"""Snapshots: disks at true size in the periodic sheared (Lees-Edwards) cell, coloured by a per-particle value."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import colors as mcolors
from matplotlib.collections import EllipseCollection
from matplotlib.patches import Polygon

from jampy.report.figs import style

SNAPSHOT_COLUMNS = ["seed", "frame", "particle", "x", "y", "diameter", "rattler"]


def read_frame(shear_paths, seed, frame):
    """(positions, box, diameters) of one frame, or an explanatory string."""
    from jampy.io.shear_nc import ShearTrajectory

    path = shear_paths.get(int(seed)) if shear_paths else None
    if path is None or not Path(path).exists():
        return f"shear.nc of seed {seed} not available"
    from jampy.io import record

    if record.is_record(path):  # a committed record keeps the event frame only
        r = record.read(path)
        if r["event_state"] is None or int(r["attrs"].get("event_frame", -1)) != frame:
            return f"{Path(path).name} of seed {seed} keeps the event frame only, not frame {frame}"
        from jampy.geometry.box import Box

        pos, box, diam = r["event_state"]
        return pos, Box(*box), diam
    try:
        with ShearTrajectory(path) as tr:
            if not 0 <= frame < tr.n_frames:
                return f"frame {frame} not in {path}"
            pos, box = tr.frame(frame)
            return pos, box, tr.diameters
    except (OSError, KeyError, IndexError, ValueError) as exc:
        return f"cannot read {Path(path).name} of seed {seed}: {exc}"


def periodic_copies(pos, diam, box):
    """Disk centres wrapped into the cell plus the images that the cell edges cut.

    Returns (index into the particles, Cartesian centres) of every drawn disk.
    The cell is spanned by a = (lx, 0) and b = (xy, ly) from the origin.
    """
    s = box.to_fractional(box.wrap(pos))  # fractional coordinates in the primary cell
    r = 0.5 * float(np.max(diam)) * 1.01
    wa = box.area / np.hypot(box.xy, box.ly)  # distance between the two b-edges
    ma, mb = r / wa, r / box.ly
    idx, frac = [], []
    for i in (-1, 0, 1):
        for j in (-1, 0, 1):
            t = s + np.array([i, j], dtype=float)
            m = (t[:, 0] > -ma) & (t[:, 0] < 1 + ma) & (t[:, 1] > -mb) & (t[:, 1] < 1 + mb)
            if i == 0 and j == 0:
                m[:] = True
            idx.append(np.flatnonzero(m))
            frac.append(t[m])
    idx = np.concatenate(idx)
    return idx, box.to_cartesian(np.concatenate(frac))


def snapshot_data(system, values, shear_paths, quantity, cache=None):
    """Plain data of one snapshot panel at the system's event frame t, or a string saying why there is none.

    Returns a dict: seed, frame, positions, box, diameters, values (rattlers NaN), rattler, quantity.
    """
    if system is None:
        return style.NO_EVENT
    t = int(system.event_frame)
    key = (system.seed, t)
    if cache is not None and key in cache:
        fr = cache[key]
    else:
        fr = read_frame(shear_paths, system.seed, t)
        if cache is not None:
            cache[key] = fr
    if isinstance(fr, str):
        return fr
    if len(fr[0]) != len(values):
        return f"shear.nc of seed {system.seed} has {len(fr[0])} particles, analysis.nc {len(values)}"
    rat = np.asarray(system.data.get("rattler_event", np.zeros(len(values))), dtype=bool)
    v = np.where(rat, np.nan, np.asarray(values, dtype=float))
    return {"seed": system.seed, "frame": t, "positions": fr[0], "box": fr[1], "diameters": fr[2], "values": v,
            "rattler": rat, "quantity": quantity}


def panel_snapshot(ax, data, *, label, title="", cmap=style.CMAP_SEQ, log=False, highlight=()):
    """Draw a snapshot (``data`` from :func:`snapshot_data`, or a message); returns the CSV rows drawn.

    Highlighted disks get a black ring with a white core, visible on light and dark disks.
    """
    columns_q = data["quantity"] if isinstance(data, dict) else None
    if not isinstance(data, dict):
        style.no_data(ax, data)
        if title:
            ax.set_title(title)
        return []
    pos, box, diam, values = data["positions"], data["box"], data["diameters"], data["values"]
    idx, xy = periodic_copies(pos, diam, box)
    verts = np.array([[0.0, 0.0], [box.lx, 0.0], [box.lx + box.xy, box.ly], [box.xy, box.ly]])
    cell = Polygon(verts, closed=True, fill=False, edgecolor="k", lw=0.8, transform=ax.transData, zorder=3)
    ax.add_patch(cell)
    cm = plt.get_cmap(cmap).with_extremes(bad="0.8")
    fin = values[np.isfinite(values) & ((values > 0) if log else True)]
    if log and len(fin):
        norm = mcolors.LogNorm(vmin=fin.min(), vmax=max(fin.max(), fin.min() * (1 + 1e-12)))
    else:
        lo, hi = (fin.min(), fin.max()) if len(fin) else (0.0, 1.0)
        norm = mcolors.Normalize(vmin=lo, vmax=hi if hi > lo else lo + 1.0)
    v = values[idx]
    if log:
        v = np.where(v > 0, v, np.nan)
    coll = EllipseCollection(diam[idx], diam[idx], np.zeros(len(idx)), units="xy", offsets=xy,
                             offset_transform=ax.transData, cmap=cm, norm=norm, edgecolors="0.4",
                             linewidths=0.2)
    coll.set_array(np.ma.masked_invalid(v))
    ax.add_collection(coll)
    coll.set_clip_path(cell)
    hl = np.isin(idx, np.asarray(highlight, dtype=int))
    if hl.any():
        for color, lw in (("k", 2.4), ("white", 1.0)):
            ring = EllipseCollection(diam[idx[hl]], diam[idx[hl]], np.zeros(hl.sum()), units="xy", offsets=xy[hl],
                                     offset_transform=ax.transData, facecolors="none", edgecolors=color,
                                     linewidths=lw, zorder=2)
            ax.add_collection(ring)
            ring.set_clip_path(cell)
    pad = 0.02 * box.ly
    ax.set_xlim(min(0.0, box.xy) - pad, box.lx + max(0.0, box.xy) + pad)
    ax.set_ylim(-pad, box.ly + pad)
    ax.set_aspect("equal")
    ax.set_xlabel(r"$x$ [$d$]")
    ax.set_ylabel(r"$y$ [$d$]")
    if title:
        ax.set_title(title)
    style.colorbar(ax, coll, label, log=log)
    wrapped = box.wrap(pos)
    rat = data["rattler"]
    return [{"seed": data["seed"], "frame": data["frame"], "particle": i, "x": wrapped[i, 0], "y": wrapped[i, 1],
             "diameter": diam[i], "rattler": int(rat[i]), columns_q: values[i]} for i in range(len(pos))]


def snapshot(ax, panel_letter, out_dir, name, slug, data, quantity, **kw):
    """Letter, draw and write ``NAME_<letter>_<slug>.csv`` for one snapshot panel."""
    style.letter(ax, panel_letter)
    rows = panel_snapshot(ax, data, **kw)
    style.panel_csv(out_dir, name, f"{panel_letter}_{slug}", rows, [*SNAPSHOT_COLUMNS, quantity])
    return rows
