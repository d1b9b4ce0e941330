"""Every event against the selected one (``every_event.png``/``.pdf``).

Two panels, one per rearranger definition (top critical-mode particle, top D2min
particle): <r_c(T)> at the reported horizons, <r_c(T_opt)> and <r_v> versus dgamma,
solid for the selected (largest) event of each system (``ranks.csv``) and dashed for
every analysed event (``ranks_all_events.csv``: per system the mean over its events,
then mean and SEM over systems). The numbers drawn are written to
``every_event_<letter>_<definition>.csv`` (rows of the two tables). Double column, the two panels
side by side with one legend below (colour: the metric, line: selected or every event); the
number of events and systems is report.md's caption.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
from matplotlib.lines import Line2D

from jampy.config import settings
from jampy.io.tables import write_csv
from jampy.pipeline.ensemble import ALL_EVENTS_COLUMNS
from jampy.report.figs import style
from jampy.report.figs.ranks import rank_label
from jampy.vocabulary import DEFINITIONS

WIDTH, HEIGHT = style.DOUBLE_COLUMN_IN, 3.0


def caption_values(summary, cfg):
    """The slots of the every-event caption (captions/every_event.rst): the events analysed and how chosen."""
    a = settings(cfg).analysis
    if a.every_event:
        how = ("every non-negligible event with sigma_xy(t) >= 0 (analysis.every_event: true), each with its own "
               "window" + (", stopped after the previous event" if a.window_stops_at_previous_event else ""))
    else:
        how = "the selected event only (analysis.every_event: false; set it true to analyse every event)"
    n_ev = summary["stats"].get("events_analysed", 0)
    return {"counts": f"Events analysed: {n_ev} in {summary['stats']['n_ok']} systems ({how}).",
            "table": "[ranks_all_events.csv](ranks_all_events.csv)"}


def build(summary, cfg, shear_paths, out_dir, cache):
    """The figure as every builder of the registry (jampy.report.figures) draws: :func:`figure`."""
    figure(summary, out_dir)


@style.styled
def figure(summary: dict, out_dir) -> Path:
    """Draw the comparison from :func:`jampy.pipeline.ensemble.summarise`'s result; returns the PNG path."""
    out_dir = Path(out_dir)
    every = summary.get("ranks_all_events", [])
    sel = summary.get("ranks", [])
    metrics = sorted({r["metric"] for r in every}, key=lambda m: (m == "vibrality", m == "c_Topt", m))
    n_ev = summary["stats"].get("events_analysed", 0)
    n_ok = summary["stats"].get("n_ok", 0)
    if n_ev <= n_ok:  # one event per system: the curves are the selected-event ones (analysis.every_event off)
        every = []
    fig, axs = style.subplots(1, 2, WIDTH, HEIGHT, sharey=True)
    colours = {}
    for ax, letter, dname in zip(axs, "ab", DEFINITIONS):
        style.letter(ax, letter)
        drawn = []
        for k, metric in enumerate(metrics):
            col = f"C{k}"
            for rows, ls, mk in ((sel, "-", "o"), (every, "--", "s")):
                rr = [r for r in rows if r["definition"] == dname and r["rearranger"] == 1 and r["metric"] == metric]
                if not rr:
                    continue
                colours[metric] = col
                x = np.array([r["dgamma"] for r in rr], dtype=float)
                m = np.array([r["mean"] for r in rr], dtype=float)
                e = np.nan_to_num(np.array([r["sem"] for r in rr], dtype=float))
                ax.plot(x, m, ls=ls, color=col, marker=mk, ms=2.5, mfc="none" if ls == "--" else col, lw=1.1)
                ax.fill_between(x, m - e, m + e, color=col, alpha=0.12, lw=0)
                if rows is every:
                    drawn += [{**r} for r in rr]
        ax.axhline(0.5, color="k", ls=":", lw=0.8)
        ax.set_title(style.DEF_LABEL[dname])
        ax.set_xlabel(style.LABEL_DGAMMA)
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-2, 2))
        if not every:
            why = ("no analysed event" if not n_ok else
                   "one event per system: set analysis.every_event: true\nto analyse every non-negligible event")
            ax.text(0.5, 0.5, style.wrapped(ax, why), ha="center", va="center", transform=ax.transAxes)
        write_csv(out_dir / f"every_event_{letter}_{dname}.csv", drawn, ALL_EVENTS_COLUMNS)
    axs[0].set_ylabel(style.LABEL_RANK)
    handles = [Line2D([], [], color=c, lw=1.1, label=rank_label(m)) for m, c in colours.items()]
    handles += [Line2D([], [], color="0.3", ls="-", marker="o", ms=2.5, lw=1.1, label="selected event"),
                Line2D([], [], color="0.3", ls="--", marker="s", ms=2.5, mfc="none", lw=1.1, label="every event"),
                Line2D([], [], color="k", ls=":", lw=0.8, label="chance")]
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 7))
    style.save(fig, out_dir, "every_event")
    return out_dir / "every_event.png"
