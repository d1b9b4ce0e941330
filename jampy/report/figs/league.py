"""The league table's figure (``league.png``/``.pdf``) and page (``league.md``).

The figure is a grid of small multiples: one row per predictor, in the order of the league table
(league.csv, league.md), and one column per score versus dgamma = gamma_r - gamma_p (mean over
systems, band = SEM over systems): (a) the normalised rank of the top D2min particle, (b) that of
the top critical-mode particle, (c) the ROC-AUC for the top D2min particles. Every panel of a
column shares its axes and carries, dashed red, the column's leading predictor (:func:`leaders`: the
highest window mean of the table, among the predictors not chosen in sample), whose own row is
drawn in red; chance (0.5) is dotted. Double column wide. The page gives the table: each score
averaged over the window per system, then mean +- SEM over systems, with the ensemble size.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
from matplotlib.lines import Line2D

from jampy.physics import predictors as pr
from jampy.report.figs import style

PANELS = (("rank_top1_d2min", r"rank, top $D^2_{\min}$ particle"),
          ("rank_top1_critical_mode", "rank, top critical-mode particle"),
          ("auc", r"ROC-AUC, top $D^2_{\min}$ particles"))
#: table columns of league.md (metric, header)
MD_METRICS = (("rank_top1_d2min", "r top-1 D2min"), ("rank_topk_d2min", "r top-k D2min"),
              ("rank_top1_critical_mode", "r top-1 crit."), ("rank_topk_critical_mode", "r top-k crit."),
              ("auc", "ROC-AUC"), ("precision", "precision"))
#: predictors chosen on the systems they are scored on (optimistic): never a column's reference
IN_SAMPLE = ("c_Tbest_insample", "c_Topt")
COLOR_ROW = "#222222"
COLOR_LEADER = "#b2182b"
REFERENCE_STYLE = {"color": COLOR_LEADER, "ls": "--", "lw": 0.8, "alpha": 0.7}
#: height of one predictor's row [in], and the most the figure may be tall [in]
ROW_IN, MAX_HEIGHT_IN = 0.5, 9.0


def _label(name: str) -> str:
    """The predictor's name in the figure (mathtext)."""
    if name.startswith("c_T") and name[3:].isdigit():
        return f"$c_i(T={name[3:]})$"
    return {"c_Tbest_heldout": r"$c_i(T^*)$, $T^*$ held out", "c_Tbest_insample": r"$c_i(T^*)$, in sample",
            "c_Topt": r"$c_i(T_{\mathrm{opt}})$ (ranks only)"}.get(name, name.replace("_", " "))


def plain_label(name: str) -> str:
    """The predictor's name in league.md: plain text, no TeX."""
    if name.startswith("c_T") and name[3:].isdigit():
        return f"c_i(T = {name[3:]})"
    return {"c_Tbest_heldout": "c_i(T*), T* held out", "c_Tbest_insample": "c_i(T*), in sample",
            "c_Topt": "c_i(T_opt) (ranks only)"}.get(name, name.replace("_", " "))


def leaders(res: dict) -> dict:
    """metric -> the predictor with the highest window mean in the table (league.csv), not chosen in sample."""
    out = {}
    for metric, _ in PANELS:
        rows = [r for r in res["table"] if r["metric"] == metric and r["predictor"] not in IN_SAMPLE
                and np.isfinite(r["window_mean"])]
        if rows:
            out[metric] = max(rows, key=lambda r: r["window_mean"])["predictor"]
    return out


def _curve(res, name, metric):
    rows = [r for r in res["curves"] if r["predictor"] == name and r["metric"] == metric]
    x = np.array([r["dgamma"] for r in rows], dtype=float)
    m = np.array([r["mean"] for r in rows], dtype=float)
    e = np.array([r["sem"] for r in rows], dtype=float)
    return x, m, e


@style.styled
def figure(res: dict, cfg: dict, out_dir) -> Path:
    """Draw ``league.png`` and ``league.pdf`` from :func:`jampy.pipeline.league.league_table`'s result."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = res["predictors"]
    if not res["curves"] or not names:
        fig, ax = style.subplots(1, 1, style.SINGLE_COLUMN_IN, 1.4)
        style.no_data(ax)
        style.save(fig, out_dir, "league")
        return out_dir / "league.png"
    lead = leaders(res)
    row_in = min(ROW_IN, (MAX_HEIGHT_IN - 1.2) / len(names))
    fig, axs = style.subplots(len(names), len(PANELS), style.DOUBLE_COLUMN_IN, 1.2 + row_in * len(names),
                              sharex=True, sharey=True, squeeze=False)
    for j, (metric, title) in enumerate(PANELS):
        ref = _curve(res, lead[metric], metric) if metric in lead else None
        for i, name in enumerate(names):
            ax = axs[i, j]
            ax.axhline(0.5, color="k", ls=":", lw=0.6, zorder=1)
            x, m, e = _curve(res, name, metric)
            if not np.isfinite(m).any():
                ax.text(0.5, 0.5, "n/a", ha="center", va="center", transform=ax.transAxes, color="0.4")
            else:
                color = COLOR_LEADER if name == lead.get(metric) else COLOR_ROW
                if ref is not None and name != lead.get(metric):
                    ax.plot(ref[0], ref[1], zorder=2, **REFERENCE_STYLE)
                ax.fill_between(x, m - np.nan_to_num(e), m + np.nan_to_num(e), color=color, alpha=0.2, lw=0,
                                zorder=3)
                ax.plot(x, m, color=color, lw=1.0, zorder=4)
            if j == 0:
                ax.set_ylabel(_label(name), rotation=0, ha="right", va="center")
        axs[0, j].set_title(title)
        style.letter(axs[0, j], "abc"[j])
        axs[-1, j].set_xlabel(style.LABEL_DGAMMA)
        axs[-1, j].ticklabel_format(axis="x", style="sci", scilimits=(-2, 2))
    axs[0, 0].set_ylim(-0.06, 1.08)
    axs[0, 0].set_yticks([0.0, 0.5, 1.0], ["0", "0.5", "1"])
    handles = [Line2D([], [], color=COLOR_ROW, lw=1.0, label="predictor of the row (band: SEM)"),
               Line2D([], [], color=COLOR_LEADER, lw=1.0, label="leading predictor of the column"),
               Line2D([], [], label="the same, in every row", **REFERENCE_STYLE),
               Line2D([], [], color="k", ls=":", lw=0.6, label="chance")]
    fig.legend(handles=handles, loc="outside upper center", ncol=4)
    style.save(fig, out_dir, "league")
    return out_dir / "league.png"


def _fmt(m, e):
    if not np.isfinite(m):
        return "n/a"
    return f"{m:.3f} ± {e:.3f}" if np.isfinite(e) else f"{m:.3f}"


def markdown(res: dict, cfg: dict, out_dir) -> Path:
    """Write ``league.md``: the table, the ensemble, the SEM rule and what each predictor is."""
    lg = cfg["analysis"]["league"]
    out_dir = Path(out_dir)
    tab = {(r["predictor"], r["metric"]): r for r in res["table"]}
    L = ["# League table of rearrangement predictors", "",
         f"{res['n_systems']} systems with a selected event; every predictor scored on the same window "
         "snapshots and particles (non-rattlers). Each entry: the score averaged over a system's window, then "
         "mean ± SEM over systems (SEM = std(ddof=1)/sqrt(n); a single value where n = 1). "
         f"Chance: 0.5 for ranks and ROC-AUC, {lg['top_fraction']:g} for precision (top "
         f"{100 * lg['top_fraction']:g} % by D2min are the rearranging set; k = analysis.n_rearrangers). "
         f"{res['softness']}.", "",
         "| predictor | " + " | ".join(h for _, h in MD_METRICS) + " |",
         "| --- |" + " --- |" * len(MD_METRICS)]
    for name in res["predictors"]:
        cells = []
        for met, _ in MD_METRICS:
            r = tab.get((name, met))
            cells.append(_fmt(r["window_mean"], r["window_sem"]) if r else "n/a")
        L.append(f"| {plain_label(name)} | " + " | ".join(cells) + " |")
    lead = leaders(res)
    if lead:
        L += ["", "Leading predictor (highest window mean, among those not chosen in sample: c_Tbest_insample and "
              "c_Topt are optimistic): " + "; ".join(f"{head}: {plain_label(lead[met])}" for met, head in MD_METRICS
                                                    if met in lead) + "."]
    L += ["", "Local energy, pressure and contact number differ between the two species by construction (a "
          "large disk has more contacts and more virial); they are ranked over both species together, as "
          "c_i and vibrality are. Free area is standardised within each species.", ""]
    L += ["", "Predictors (orientation fixed in advance: higher = predicted to rearrange, or the sign flipped):", ""]
    L += [f"- `{p.name}` ({'+' if p.orientation > 0 else '-'}): {p.description}" for p in pr.REGISTRY]
    by_T = res.get("by_T", [])
    if by_T:
        L += ["", "c_i(T) at every horizon ([league_by_T.csv](league_by_T.csv)): the T with the highest window-mean "
              "score over all systems (in sample):", ""]
        for met, head in MD_METRICS:
            rr = [r for r in by_T if r["metric"] == met and np.isfinite(r["window_mean"])]
            if rr:
                b = max(rr, key=lambda r: r["window_mean"])
                L.append(f"- {head}: T = {b['T']}, {_fmt(b['window_mean'], b['window_sem'])}")
        L += [""]
    L += ["- `c_T<T>`: average controllability at a reported horizon; `c_Tbest_heldout`: at the T chosen per "
          "metric and dgamma on the other seed-parity half; `c_Tbest_insample`: chosen on all systems "
          "(optimistic); `c_Topt`: at the per-system, per-snapshot optimum (ranks only, optimistic).", "",
          "Numbers: league.csv (table), league_curves.csv (per dgamma).", "",
          "![league](league.png)", "",
          f"Figure: one row per predictor, in the order of the table, and one column per score versus the strain "
          f"dgamma = gamma_r - gamma_p before the event: (a) rank of the top D2min particle, (b) rank of the top "
          f"critical-mode particle, (c) ROC-AUC for the top D2min particles; mean over the {res['n_systems']} "
          "systems, band = SEM over systems, chance 0.5 dotted. The leading predictor of each column (above) is "
          "red in its own row and dashed red in every other row, for reference. PDF: [league.pdf](league.pdf)."]
    path = out_dir / "league.md"
    from jampy.io.paths import write_text
    from jampy.report.html import write_html

    write_text(path, "\n".join(L) + "\n")
    write_html(path, "League table of rearrangement predictors")  # league.html, in snakemake --report
    return path
