"""Figure 3 and figures S4-S7: rank of the rearranger by c_i(T) at T = 50 and T = 10 and by vibrality.

Four panels: (a) T = 50 and (b) T = 10 for the top critical-mode particle, (c) T = 50 and (d) T = 10
for the top D2min particle; each with <r_c(T)> (one hue per horizon), <r_v> and chance 0.5.
Figures S4..S7 are the same for the rearrangers 2..5; a rearranger the analysis lacks gives a text
panel (the figure is still written, with empty CSVs). Double column, 2 x 2; each panel carries a
short label (definition, horizon), what the figure shows and for how many systems is its caption's.
"""

from __future__ import annotations

from jampy.pipeline.ensemble import RANKS_COLUMNS
from jampy.report.figs import ranks, select, style
from jampy.vocabulary import DEFINITIONS


def panel_slugs(t2):
    """(letter, slug, T or None, definition) of the four panels: rows by definition, columns by horizon."""
    out = []
    letters = iter("abcd")
    for dname in DEFINITIONS:
        for q in range(2):
            T = t2[q] if q < len(t2) else None
            out.append((next(letters), (f"T{T}_" if T is not None else "") + dname, T, dname))
    return out


def _empty_csvs(summary, cfg):
    t2 = select.fig2_T(select.t_report(summary, cfg))
    return [(f"{lt}_{slug}", RANKS_COLUMNS) for lt, slug, _, _ in panel_slugs(t2)]


def _metrics(summary, cfg):
    """The rank metrics the figure draws: c_i(T) at its two horizons, and vibrality."""
    return [f"c_T{T}" for _, _, T, _ in panel_slugs(select.fig2_T(select.t_report(summary, cfg))) if T is not None] \
        + ["vibrality"]


def _draw(axs, summary, cfg, out_dir, name, rearranger):
    t_rep = select.t_report(summary, cfg)
    for ax, (lt, slug, T, dname) in zip(axs.flat, panel_slugs(select.fig2_T(t_rep))):
        style.letter(ax, lt)
        if T is None:
            style.no_data(ax, "no second reported horizon")
            style.panel_csv(out_dir, name, f"{lt}_{slug}", [], RANKS_COLUMNS)
            continue
        data = ranks.curves(summary, dname, rearranger, [f"c_T{T}", "vibrality"], t_rep)
        rows = ranks.panel_rank(ax, data, f"{style.DEF_LABEL[dname]}, $T = {T}$")
        style.panel_csv(out_dir, name, f"{lt}_{slug}", rows, RANKS_COLUMNS)


def figure(name, rearranger):
    """(build, caption values) of figure ``name``: figure 3 for ``rearranger`` (registry: jampy.report.figures)."""

    def caption_values(summary, cfg):
        return {"horizons": select.horizons_text(summary, cfg),
                "systems": ranks.systems_text(summary, cfg, rearranger, _metrics(summary, cfg))}

    return ranks.rank_figure(name, rearranger, _draw, _empty_csvs, "figure 3"), caption_values
