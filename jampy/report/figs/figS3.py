"""Figure S3: Spearman correlation of critical-mode participation and D2min, selected and all events.

(a) Distribution over the analysed systems at their selected event; (b) the same (as a fraction)
against every non-negligible event of every system, when the analysis stores the per-event
``event_spearman`` series (aligned with ``event_frames``; NaN where not computed). Without it the
panel says "all-events Spearman not in this analysis". Double column, two panels; the counts and
means behind them are the caption's (:func:`caption_facts`) and the CSVs'.
"""

from __future__ import annotations

import warnings

import numpy as np
from matplotlib.ticker import MaxNLocator

from jampy.config import settings
from jampy.pipeline.ensemble import mean_sem
from jampy.report.figs import select, style

NAME = "figS3"
ABSENT = "all-events Spearman not in this analysis"
HIST_COLUMNS = ["bin_lo", "bin_hi", "count"]
EVENT_COLUMNS = ["seed", "frame", "strain", "spearman", "selected"]
COMPARE_COLUMNS = ["bin_lo", "bin_hi", "count_selected", "fraction_selected", "count_all", "fraction_all"]
COMPARE_BINS = np.linspace(-1.0, 1.0, 21)
WIDTH, HEIGHT = style.DOUBLE_COLUMN_IN, 2.8


# --- data -------------------------------------------------------------------


def selected_rows(summary):
    return [{"seed": s.seed, "spearman": s.event.spearman} for s in select.ok_systems(summary)]


def all_event_rows(summary):
    """One row per stored event of every system (None when no system carries ``event_spearman``).

    A system carries it when the series is aligned with a non-empty ``event_frames`` (an analysis
    file without it loads as an empty array, or the attribute is missing altogether).
    """
    rows, found = [], False
    for s in summary.get("systems", []):
        rho = select.system_series(s, "event_spearman")
        frames = np.asarray(s.event_frames, dtype=int)
        if rho is None or len(rho) != len(frames) or not len(frames):
            continue  # absent, or not aligned with event_frames: not used
        found = True
        for f, r in zip(frames, rho):
            rows.append({"seed": s.seed, "frame": int(f), "strain": float(s.strain[f]) if 0 <= f < len(s.strain)
                         else np.nan, "spearman": float(r), "selected": int(s.ok and int(f) == int(s.event_frame))})
    return rows if found else None


# --- panels -----------------------------------------------------------------


def panel_selected(ax, rows):
    rho = np.array([r["spearman"] for r in rows], dtype=float)
    rho = rho[np.isfinite(rho)]
    if not len(rho):
        style.no_data(ax)
        return []
    bins = style.hist_bins(rho, -1.0, 1.0)
    cnt, _ = np.histogram(rho, bins)
    ax.stairs(cnt, bins, fill=True, color="C2", alpha=0.7, label=f"selected events ({len(rho)})")
    with warnings.catch_warnings():  # one system: no SEM
        warnings.simplefilter("ignore", RuntimeWarning)
        m, _, n = mean_sem(rho)
    ax.axvline(float(m), color="k", ls="--", lw=0.8, label=f"mean {float(m):.3f} (n = {int(n)})")
    ax.legend(loc="upper left")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    return [{"bin_lo": bins[k], "bin_hi": bins[k + 1], "count": int(cnt[k])} for k in range(len(cnt))]


def panel_compare(ax, sel_rows, ev_rows):
    """Fractions per bin of the selected events and of all events; returns the rows drawn."""
    if ev_rows is None:
        style.no_data(ax, ABSENT)
        return []
    a = np.array([r["spearman"] for r in sel_rows], dtype=float)
    a = a[np.isfinite(a)]
    b = np.array([r["spearman"] for r in ev_rows], dtype=float)
    b = b[np.isfinite(b)]
    if not len(b):
        style.no_data(ax, "all-events Spearman: no finite value")
        return []
    bins = COMPARE_BINS
    ca, cb = np.histogram(a, bins)[0], np.histogram(b, bins)[0]
    fa = ca / max(1, len(a))
    fb = cb / len(b)
    ax.stairs(fb, bins, fill=True, color="0.7", label=f"all events ({len(b)})")
    ax.stairs(fa, bins, color="C2", lw=1.8, label=f"selected events ({len(a)})")
    ax.axvline(float(np.mean(b)), color="0.3", ls=":", lw=1.0, label=f"mean of all {np.mean(b):.3f}")
    if len(a):
        ax.axvline(float(np.mean(a)), color="C2", ls="--", lw=1.0, label=f"mean of selected {np.mean(a):.3f}")
    ax.legend(loc="upper left")
    ax.set_ylabel("fraction of events [1]")
    return [{"bin_lo": bins[k], "bin_hi": bins[k + 1], "count_selected": int(ca[k]), "fraction_selected": fa[k],
             "count_all": int(cb[k]), "fraction_all": fb[k]} for k in range(len(ca))]


# --- figure -----------------------------------------------------------------


def caption_facts(summary):
    """The counts behind panel (b): events with a finite all-events Spearman and the systems they are in
    (None when the analysis has no per-event series)."""
    ev = all_event_rows(summary)
    if ev is None:
        return None
    fin = [r for r in ev if np.isfinite(r["spearman"])]
    return {"n_events": len(fin), "n_systems": len({r["seed"] for r in fin})}


def caption_values(summary, cfg):
    """The slots of figure S3's caption (captions/figS3.rst): the top fraction, the counts of panel (b)."""
    f = caption_facts(summary)
    counts = (f" Panel (b): {f['n_events']} events with a finite Spearman correlation in "
              f"{style.pl(f['n_systems'], 'system')}, against the selected events of "
              f"{len(select.ok_systems(summary))}." if f else "")
    return {"top_percent": f"{100 * settings(cfg).analysis.spearman_top_fraction:g}", "counts": counts}


@style.styled
def build(summary, cfg, shear_paths, out_dir, cache):
    name = NAME
    fig, (ax, bx) = style.subplots(1, 2, WIDTH, HEIGHT)
    style.letter(ax, "a")
    style.letter(bx, "b")
    sel = selected_rows(summary)
    style.panel_csv(out_dir, name, "a_spearman", sel, ["seed", "spearman"])
    style.panel_csv(out_dir, name, "a_histogram", panel_selected(ax, sel), HIST_COLUMNS)
    ax.set_ylabel("number of systems [1]")
    ev = all_event_rows(summary)
    style.panel_csv(out_dir, name, "b_event_spearman", ev or [], EVENT_COLUMNS)
    style.panel_csv(out_dir, name, "b_histogram", panel_compare(bx, sel, ev), COMPARE_COLUMNS)
    for a in (ax, bx):
        a.set_xlabel(r"Spearman $\rho$ [1]")
        a.set_xlim(-1.05, 1.05)
    style.save(fig, out_dir, name)
