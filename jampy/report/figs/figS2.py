"""Figure S2: <D2min>(t, t+1) versus |dPE(t, t+1)| over every frame pair of every system.

Single column; the number of frame pairs and systems is the caption's (:func:`n_pairs`).
"""

from __future__ import annotations

import numpy as np

from jampy.config import settings
from jampy.report.figs import style

NAME = "figS2"
COLUMNS = ["seed", "frame", "strain", "dpe", "abs_dpe", "d2min_mean", "drop", "significant", "selected_event"]
WIDTH, HEIGHT = style.SINGLE_COLUMN_IN, 3.2


def pairs_data(systems, thr):
    """One row per frame pair (t, t+1) of every system."""
    rows = []
    for s in systems:
        for t in range(len(s.dpe)):
            rows.append({"seed": s.seed, "frame": t, "strain": s.strain[t], "dpe": s.dpe[t],
                         "abs_dpe": abs(s.dpe[t]), "d2min_mean": s.d2min_mean[t], "drop": int(s.dpe[t] < 0),
                         "significant": int(-s.dpe[t] > thr), "selected_event": int(s.ok and t == s.event_frame)})
    return rows


def _drawn(rows):
    """(|dPE|, <D2min>, mask of the pairs drawn on the log-log axes)."""
    x = np.array([r["abs_dpe"] for r in rows], dtype=float)
    y = np.array([r["d2min_mean"] for r in rows], dtype=float)
    return x, y, np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)


def n_pairs(rows):
    """How many frame pairs the panel draws (finite and positive on both axes)."""
    return int(_drawn(rows)[2].sum())


def panel_d2min_vs_dpe(ax, rows, thr):
    x, y, good = _drawn(rows)
    drop = np.array([r["drop"] for r in rows], dtype=bool)
    sel = np.array([r["selected_event"] for r in rows], dtype=bool)
    ax.scatter(x[good & ~drop], y[good & ~drop], s=6, facecolors="none", edgecolors="0.6", lw=0.5,
               label=r"$\Delta$PE > 0 (rise)")
    ax.scatter(x[good & drop], y[good & drop], s=6, color="C0", alpha=0.7, lw=0, label=r"$\Delta$PE < 0 (drop)")
    if (good & sel).any():
        ax.scatter(x[good & sel], y[good & sel], s=40, marker="*", color="C3", label="selected events", zorder=3)
    ax.axvline(thr, color="k", ls="--", lw=0.8, label=f"threshold {thr:.2g} " + r"$\varepsilon$")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.figure.legend(loc="outside lower center", ncol=2)
    return rows


def caption_values(summary, cfg):
    """The slots of figure S2's caption (captions/figS2.rst): the threshold, frame pairs and systems."""
    thr = settings(cfg).analysis.event_threshold
    systems = summary.get("systems", [])
    return {"event_threshold": style.num(thr, 3),
            "counts": f"{n_pairs(pairs_data(systems, float(thr)))} frame pairs of {style.pl(len(systems), 'system')}."}


@style.styled
def build(summary, cfg, shear_paths, out_dir, cache):
    name = NAME
    systems = summary.get("systems", [])
    thr = float(settings(cfg).analysis.event_threshold)
    fig, ax = style.subplots(1, 1, WIDTH, HEIGHT)
    style.letter(ax, "a")
    rows = pairs_data(systems, thr)
    if not rows:
        style.no_data(ax, "no systems")
    else:
        panel_d2min_vs_dpe(ax, rows, thr)
    style.panel_csv(out_dir, name, "a_d2min_vs_dpe", rows, COLUMNS)
    ax.set_xlabel(r"$|\Delta\mathrm{PE}(t,t+1)|$ " + style.UNIT_ENERGY)
    ax.set_ylabel(r"$\langle D^2_{\min}\rangle(t,t+1)$ " + style.UNIT_D2)
    style.save(fig, out_dir, name)
