"""Rank curves <r>(dgamma) of figures 3, 4 and S4-S11: data from ranks.csv rows, one panel drawer.

The legend names the curves only; how many systems stand behind them (ranks.csv's n_systems) is the
caption's (:func:`n_systems_text`).
"""

from __future__ import annotations

import numpy as np

from jampy.config import settings
from jampy.report.figs import select, style

#: the height of the 2 x 2 rank figures (double column)
HEIGHT = 4.6

#: how each metric is drawn: the vibrality last, dashed with open squares on top, so r_c never hides it
VIB_STYLE = {"color": style.COLOR_VIB, "ls": "--", "marker": "s", "ms": 5.0, "mfc": "none", "alpha": 0.12,
             "zorder": 4, "lw": 1.4, "marker_phase": 0.5}


def metric_style(metric, t_rep):
    if metric == "vibrality":
        return dict(VIB_STYLE)
    if metric == "c_Topt":
        return {"color": style.COLOR_TOPT, "ls": "-", "marker": "o", "ms": 3.5, "alpha": 0.22, "zorder": 2}
    T = int(metric.removeprefix("c_T"))
    q = t_rep.index(T) if T in t_rep else len(t_rep)
    return {"color": style.COLOR_T[q % len(style.COLOR_T)], "ls": "-", "marker": "o", "ms": 3.5, "alpha": 0.22,
            "zorder": 2}


def rank_label(metric):
    if metric == "vibrality":
        return r"$\langle r_v\rangle$"
    if metric == "c_Topt":
        return r"$\langle r_c(T_{\mathrm{opt}})\rangle$"
    return rf"$\langle r_c(T={int(metric.removeprefix('c_T'))})\rangle$"


def curves(summary, definition, rearranger, metrics, t_rep):
    """Plain data of one rank panel: per metric its ranks.csv rows (sorted by dgamma), arrays and style."""
    out = []
    for metric in metrics:
        rows = sorted(select.table_rows(summary, "ranks", definition=definition, rearranger=rearranger,
                                        metric=metric), key=lambda r: r["dgamma"])
        if not rows:
            continue
        x, m, e = select.curve(rows)
        out.append({"metric": metric, "label": rank_label(metric), "rows": rows,
                    "x": x, "mean": m, "sem": e, "style": metric_style(metric, t_rep)})
    return out


def panel_rank(ax, data, title, legend=True):
    """Mean normalised rank +- SEM versus dgamma, chance 0.5 in the legend; returns the ranks.csv rows drawn."""
    drawn = []
    for c in sorted(data, key=lambda c: c["style"]["zorder"]):
        st = c["style"]
        style.band(ax, c["x"], c["mean"], c["sem"], c["label"], st["color"], ls=st["ls"], marker=st["marker"],
                   ms=st["ms"], mfc=st.get("mfc"), alpha=st["alpha"], zorder=st["zorder"], lw=st.get("lw", 1.3),
                   marker_phase=st.get("marker_phase", 0.0))
        drawn.extend(c["rows"])
    if not drawn:
        style.no_data(ax)
    else:
        ax.axhline(0.5, color="0.5", lw=0.8, ls=":", label="chance (0.5)", zorder=1)
        if legend:
            ax.legend(loc="best")
    ax.set_ylim(-0.02, 1.02)  # every rank panel: the same y range
    style.sci_x(ax)
    ax.set_xlabel(style.LABEL_DGAMMA)
    ax.set_ylabel(style.LABEL_RANK)
    ax.set_title(title)
    return drawn


def n_systems_text(summary, rearranger, metrics=None):
    """'n = 3' (or 'n = 2..3') systems behind the rank curves of a rearranger ('' without curves)."""
    rows = select.table_rows(summary, "ranks", rearranger=rearranger)
    if metrics is not None:
        rows = [r for r in rows if r["metric"] in metrics]
    return style.n_label(rows)


def missing_rearranger(summary, rearranger):
    """Why rearranger r has no curves ('' when it has)."""
    n_r = select.n_rearrangers(summary)
    if n_r == 0:
        return style.NO_EVENT
    if rearranger > n_r:
        return (f"the analysis has {style.pl(n_r, 'rearranger')} per definition (analysis.n_rearrangers = {n_r}):"
                f"\nno {style.ordinal(rearranger)} rearranger")
    return ""


def is_finite_rows(rows):
    return bool(rows) and bool(np.isfinite([float(r["mean"]) for r in rows]).any())


def systems_text(summary, cfg, rearranger, metrics):
    """The caption's sentence on the systems behind rearranger r's curves of ``metrics`` (the rank metrics
    the figure draws: " Systems per point: n = 3."), or why its figure is a text panel (the analysis has
    fewer rearrangers); "" without curves."""
    n_r = settings(cfg).analysis.n_rearrangers
    if rearranger > n_r:
        return (f" The analysis has {n_r} rearrangers per definition (analysis.n_rearrangers), so this figure is a "
                "text panel saying so.")
    n = n_systems_text(summary, rearranger, metrics)
    return f" Systems per point: {n}." if n else ""


def rank_figure(name, rearranger, draw, empty_csvs, what):
    """The builder of a 2 x 2 rank figure (figures 3, 4 and their later rearrangers S4-S11).

    Parameters
    ----------
    name : str
        The figure's name (its files ``name.png``, ``name_<panel>.csv``).
    rearranger : int
        Which rearranger of each definition it shows (1 = the top one).
    draw : callable
        ``draw(axs, summary, cfg, out_dir, name, rearranger)`` draws the four panels and writes their CSVs.
    empty_csvs : callable
        ``empty_csvs(summary, cfg)`` -> ``[(panel, columns), ...]``: the CSVs of the text figure written when
        the analysis lacks the rearranger.
    what : str
        What the figure is, for the builder's docstring ("figure 3").

    Returns
    -------
    callable
        ``build(summary, cfg, shear_paths, out_dir, cache)``, as every figure builder; its attributes
        ``what`` and ``rearranger`` say which figure of the family it draws.
    """

    @style.styled
    def build(summary, cfg, shear_paths, out_dir, cache):
        why = missing_rearranger(summary, rearranger) if rearranger > 1 else ""
        if why:
            style.text_figure(out_dir, name, why, empty_csvs(summary, cfg))
            return
        fig, axs = style.subplots(2, 2, style.DOUBLE_COLUMN_IN, HEIGHT)
        draw(axs, summary, cfg, out_dir, name, rearranger)
        style.outer_labels(axs)
        style.save(fig, out_dir, name)

    build.__name__ = f"build_{name}"
    build.__doc__ = f"Figure {name}: {what} for rearranger {rearranger}."
    build.what, build.rearranger = what, rearranger
    return build
