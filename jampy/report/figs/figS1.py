"""Figure S1: every system's stress-strain curve with its events; the initial shear-stress distribution.

Double column, two panels; the number of systems, the offset and the count of negative initial
stresses are the caption's (:func:`caption_facts`) and the CSVs'.
"""

from __future__ import annotations

import numpy as np
from matplotlib.ticker import MaxNLocator

from jampy.config import settings
from jampy.report.figs import style

NAME = "figS1"
CURVE_COLUMNS = ["seed", "status", "offset", "frame", "strain", "shear_stress", "event"]
HIST_COLUMNS = ["bin_lo", "bin_hi", "count_analysed", "count_skipped"]
WIDTH, HEIGHT = style.DOUBLE_COLUMN_IN, 3.0
#: legend of panel (b): systems whose ``ok`` is true, and the others
LABELS = ("analysed", "skipped")


def curves_data(systems, thr):
    """Per system (seed order): strain, sigma_xy, offset, the qualifying events and the selected one."""
    if not systems:
        return {"scale": 1.0, "systems": []}
    scale = float(np.nanmedian([np.nanmedian(np.abs(s.shear_stress)) for s in systems])) or 1.0
    out = []
    for k, s in enumerate(sorted(systems, key=lambda s: s.seed)):
        evs = np.flatnonzero((-s.dpe > thr) & (s.shear_stress[:-1] >= 0))
        out.append({"seed": s.seed, "status": s.status, "ok": s.ok, "offset": 4 * scale * k,
                    "strain": np.asarray(s.strain, dtype=float), "shear_stress": np.asarray(s.shear_stress, dtype=float),
                    "events": evs, "selected": int(s.event_frame) if s.event_frame >= 0 else -1})
    return {"scale": scale, "systems": out}


def panel_curves(ax, d, thr):
    rows = []
    for k, c in enumerate(d["systems"]):
        off, col = c["offset"], (f"C{k % 10}" if c["ok"] else "0.6")
        g, sx = c["strain"], c["shear_stress"]
        ax.plot(g, sx + off, color=col, lw=0.8)
        ax.axhline(off, color=col, lw=0.3, ls=":")
        ax.plot(g[c["events"]], sx[c["events"]] + off, "o", ms=3, color=col, mfc="none")
        if c["selected"] >= 0:
            t = c["selected"]
            ax.plot(g[t], sx[t] + off, "*", ms=9, color=col, mec="k", mew=0.5)
        marks = {int(t): "event" for t in c["events"]}
        if c["selected"] >= 0:
            marks[c["selected"]] = "selected"
        rows += [{"seed": c["seed"], "status": c["status"], "offset": off, "frame": f, "strain": float(g[f]),
                  "shear_stress": float(sx[f]), "event": marks.get(f, "")} for f in range(len(g))]
    _seed_labels(ax, d["systems"])
    ax.plot([], [], "o", color="k", mfc="none", ms=3, label=f"PE drop > {thr:.2g} at $\\sigma_{{xy}}\\geq 0$")
    ax.plot([], [], "*", color="k", ms=8, label="selected event")
    ax.legend(loc="upper left")
    style.sci_x(ax)
    return rows


#: the vertical space of one seed label at the right of panel (a), in units of its font size (no two overlap)
LABEL_GAP_EM = 1.15
#: the figure's height per system beyond :data:`HEIGHT` (inches): 24 curves get 3.8 in, not 3
ROW_IN = 0.16


def spread(y, gap: float) -> np.ndarray:
    """Positions as close to ``y`` as one pass allows with neighbours at least ``gap`` apart, in the order of
    ``y``: pushed up from the lowest, then the whole set shifted back by its mean displacement."""
    y = np.asarray(y, dtype=float)
    order = np.argsort(y, kind="stable")
    z = y[order].copy()
    for i in range(1, len(z)):
        z[i] = max(z[i], z[i - 1] + gap)
    z -= np.mean(z - y[order])
    out = np.empty_like(z)
    out[order] = z
    return out


def _seed_labels(ax, systems):
    """Each curve's seed at its right end, spread so that no two labels overlap (a thin line to the curve's end
    where a label moved)."""
    if not systems:
        return
    ends = np.array([c["shear_stress"][-1] + c["offset"] for c in systems])
    ax.relim()
    ax.autoscale_view()
    lo, hi = ax.get_ylim()
    height_pt = ax.get_window_extent().transformed(ax.figure.dpi_scale_trans.inverted()).height * 72
    gap = LABEL_GAP_EM * style.MIN_FONT_PT / height_pt * (hi - lo)
    ys = spread(ends, gap)
    ax.set_ylim(min(lo, ys.min() - gap / 2), max(hi, ys.max() + gap / 2))
    for c, y0, y in zip(systems, ends, ys):
        g = c["strain"][-1]
        ax.annotate(f"{c['seed']}", (g, y0), xytext=(g, y), textcoords=("data", "data"), va="center",
                    fontsize=style.MIN_FONT_PT, annotation_clip=False,
                    arrowprops={"arrowstyle": "-", "lw": 0.3, "color": "0.5", "shrinkA": 0, "shrinkB": 0})


def initial_stress_data(systems):
    rows = [{"seed": s.seed, "status": s.status, "initial_shear_stress": float(s.shear_stress[0])} for s in systems]
    v = np.array([r["initial_shear_stress"] for r in rows])
    okm = np.array([s.ok for s in systems], dtype=bool)
    bins = style.hist_bins(v)
    return {"rows": rows, "bins": bins, "count_analysed": np.histogram(v[okm], bins)[0],
            "count_skipped": np.histogram(v[~okm], bins)[0], "n_negative": int((v < 0).sum()), "n": len(v)}


def panel_initial_stress(ax, d, labels=LABELS):
    bins, c_ok, c_sk = d["bins"], d["count_analysed"], d["count_skipped"]
    ax.stairs(c_ok + c_sk, bins, fill=True, color="0.75", label=f"{labels[1]} ({int(c_sk.sum())})")
    ax.stairs(c_ok, bins, fill=True, color="C0", label=f"{labels[0]} ({int(c_ok.sum())})")
    ax.axvline(0, color="k", lw=0.8, ls="--")
    ax.legend(loc="upper left")
    return [{"bin_lo": bins[k], "bin_hi": bins[k + 1], "count_analysed": int(c_ok[k]),
             "count_skipped": int(c_sk[k])} for k in range(len(c_ok))]


def caption_facts(summary, cfg):
    """What the caption says about the data: systems, the offset between curves, negative initial stresses."""
    systems = summary.get("systems", [])
    if not systems:
        return {"n": 0, "offset": np.nan, "n_negative": 0}
    d = curves_data(systems, settings(cfg).analysis.event_threshold)
    return {"n": len(systems), "offset": 4 * d["scale"], "n_negative": initial_stress_data(systems)["n_negative"]}


def caption_values(summary, cfg):
    """The slots of figure S1's caption (captions/figS1.rst): systems, offset between curves, negative starts."""
    f = caption_facts(summary, cfg)
    return {"counts": f" {style.pl(f['n'], 'system')}, curves offset by {style.num(f['offset'], 2)} eps/d^2; "
                      f"{f['n_negative']} of {f['n']} start with sigma_xy < 0." if f["n"] else " No systems."}


@style.styled
def build(summary, cfg, shear_paths, out_dir, cache):
    draw(summary.get("systems", []), settings(cfg).analysis.event_threshold, out_dir)


@style.styled
def draw(systems, thr, out_dir, name=NAME, labels=LABELS):
    """Both panels of ``systems`` (anything with seed, status, ok, strain, shear_stress, dpe, event_frame) to
    ``out_dir/name.<format>`` and its CSVs; ``labels`` name the ok and the other systems in panel (b)."""
    fig, (ax, bx) = style.subplots(1, 2, WIDTH, max(HEIGHT, ROW_IN * len(systems)), width_ratios=[1.6, 1])
    style.letter(ax, "a")
    style.letter(bx, "b")
    if not systems:
        style.no_data(ax, "no systems")
        style.panel_csv(out_dir, name, "a_stress_strain", [], CURVE_COLUMNS)
    else:
        style.panel_csv(out_dir, name, "a_stress_strain", panel_curves(ax, curves_data(systems, thr), thr),
                        CURVE_COLUMNS)
    ax.set_xlabel(r"strain $\gamma$ [1]")
    ax.set_ylabel(r"$\sigma_{xy}$ + offset " + style.UNIT_STRESS)
    if not systems:
        style.no_data(bx, "no systems")
        style.panel_csv(out_dir, name, "b_initial_stress", [], ["seed", "status", "initial_shear_stress"])
        style.panel_csv(out_dir, name, "b_histogram", [], HIST_COLUMNS)
    else:
        d = initial_stress_data(systems)
        style.panel_csv(out_dir, name, "b_initial_stress", d["rows"], ["seed", "status", "initial_shear_stress"])
        style.panel_csv(out_dir, name, "b_histogram", panel_initial_stress(bx, d, labels), HIST_COLUMNS)
    bx.set_xlabel(r"$\sigma_{xy}(\gamma=0)$ " + style.UNIT_STRESS)
    bx.set_ylabel("number of systems [1]")
    bx.yaxis.set_major_locator(MaxNLocator(integer=True))
    style.save(fig, out_dir, name)
