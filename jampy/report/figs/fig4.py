"""Figure 4 and figures S8-S11: rank at the optimal horizon T_opt, vibrality rank, and <T_opt>.

(a, b) <r_c(T_opt)> and <r_v> versus dgamma for the top critical-mode and the top D2min particle
(r_v dashed with open squares, drawn on top); (c, d) <T_opt> of the configured tie rule
(analysis.t_opt_ties) for each definition, with the search range 1..T_max drawn (dashed lines,
both inside the y range). A dgamma where <T_opt> equals 1 or T_max, or where at least
:data:`LIMIT_SHARE` of the systems' T_opt sit at one of them, is flagged (the search range cuts the
estimate there). Figures S8..S11 are the same for the rearrangers 2..5. Double column, 2 x 2; the
panels are labelled by definition only, the tie rule and the ensemble are the caption's.
"""

from __future__ import annotations

import numpy as np

from jampy.config import settings
from jampy.pipeline.ensemble import RANKS_COLUMNS, TOPT_COLUMNS
from jampy.report.figs import ranks, select, style
from jampy.vocabulary import DEFINITIONS, TIE_RULES

#: the rank metrics of panels (a, b)
RANK_METRICS = ["c_Topt", "vibrality"]
#: a share of per-system T_opt at 1 or at T_max from which a dgamma is flagged
LIMIT_SHARE = 0.5
LIMIT_COLUMNS = ["definition", "rearranger", "dgamma", "mean", "n_systems", "n_values", "n_at_1", "n_at_T_max",
                 "share_at_1", "share_at_T_max", "limit"]


# --- data -------------------------------------------------------------------


def _key(g):
    return round(float(g), 12)


def per_system_topt(systems, definition, rearranger):
    """dgamma -> the analysed systems' T_opt (configured tie rule) at it, from their analysis data."""
    d = DEFINITIONS.index(definition)
    out = {}
    for s in systems:
        if not s.ok:
            continue
        rule = s.event.t_opt_ties
        if "t_opt_rules" in s.data and rule in TIE_RULES:
            t = np.asarray(s.data["t_opt_rules"][TIE_RULES.index(rule)], dtype=float)
        elif "t_opt" in s.data:
            t = np.asarray(s.data["t_opt"], dtype=float)
        else:
            continue
        if t.ndim != 3 or rearranger > t.shape[1]:
            continue
        for g, v in zip(s.data["snapshot_dgamma"], t[d, rearranger - 1]):
            out.setdefault(_key(g), []).append(float(v))
    return {k: np.asarray(v) for k, v in out.items()}


def limit_flags(rows, per_system, t_max, share=LIMIT_SHARE):
    """The t_opt.csv rows whose <T_opt> sits at a limit of 1..T_max (or a share >= ``share`` of systems does).

    ``per_system``: dgamma -> per-system T_opt values (or None / {} when not available: only the mean counts).
    Returns one dict per flagged row (columns :data:`LIMIT_COLUMNS`), ``limit`` = "1", "T_max" or "1, T_max".
    """
    per_system = per_system or {}
    out = []
    for r in rows:
        m = float(r["mean"])
        v = per_system.get(_key(r["dgamma"]), np.zeros(0))
        v = v[np.isfinite(v)]
        n1 = int(np.sum(np.isclose(v, 1.0)))
        nT = int(np.sum(np.isclose(v, float(t_max))))
        s1 = n1 / len(v) if len(v) else np.nan
        sT = nT / len(v) if len(v) else np.nan
        lim = []
        if np.isclose(m, 1.0) or (len(v) and s1 >= share):
            lim.append("1")
        if np.isclose(m, float(t_max)) or (len(v) and sT >= share):
            lim.append("T_max")
        if lim:
            out.append({"definition": r["definition"], "rearranger": r["rearranger"], "dgamma": r["dgamma"],
                        "mean": r["mean"], "n_systems": r["n_systems"], "n_values": len(v), "n_at_1": n1,
                        "n_at_T_max": nT, "share_at_1": s1, "share_at_T_max": sT, "limit": ", ".join(lim)})
    return out


def topt_data(summary, definition, rearranger, t_max):
    """Plain data of a <T_opt> panel: the selected tie rule's t_opt.csv rows, arrays and limit flags."""
    rows = sorted(select.table_rows(summary, "t_opt", definition=definition, rearranger=rearranger, selected=1),
                  key=lambda r: r["dgamma"])
    x, m, e = select.curve(rows)
    flags = limit_flags(rows, per_system_topt(summary.get("systems", []), definition, rearranger), t_max)
    rule = rows[0]["tie_rule"] if rows else ""
    return {"rows": rows, "x": x, "mean": m, "sem": e, "flags": flags, "t_max": t_max, "rule": rule,
            "label": r"$\langle T_{\mathrm{opt}}\rangle$", "color": style.COLOR_DEF[definition]}


# --- panels -----------------------------------------------------------------


def panel_topt(ax, d, title):
    """<T_opt> +- SEM with the search range 1..T_max and flagged limit points; returns (rows, flag rows)."""
    tm = d["t_max"]
    if not d["rows"]:
        style.no_data(ax)
        ax.set_title(title)
        return [], []
    style.band(ax, d["x"], d["mean"], d["sem"], d["label"], d["color"])
    for y in (1, tm):
        ax.axhline(y, color="0.35", ls="--", lw=0.9, zorder=1)
    ax.plot([], [], color="0.35", ls="--", lw=0.9, label=f"search range $T = 1..{tm}$")
    if d["flags"]:
        fx = [float(f["dgamma"]) for f in d["flags"]]
        fy = [float(f["mean"]) for f in d["flags"]]
        ax.plot(fx, fy, "X", ms=6, mfc="none", mec=style.COLOR_FLAG, mew=1.1, ls="none", zorder=5,
                label=f"at a limit ({len(fx)})")
    ax.set_ylim(-0.04 * tm, 1.08 * tm)
    style.sci_x(ax)
    ax.set_xlabel(style.LABEL_DGAMMA)
    ax.set_ylabel(r"$\langle T_{\mathrm{opt}}\rangle$ " + style.UNIT_TIME)
    ax.set_title(title)
    ax.legend(loc="best")
    return d["rows"], d["flags"]


# --- figures ----------------------------------------------------------------


def panel_slugs():
    rank = [(lt, dname) for lt, dname in zip("ab", DEFINITIONS)]
    topt = [(lt, f"t_opt_{dname}", dname) for lt, dname in zip("cd", DEFINITIONS)]
    return rank, topt


def _empty_csvs(summary, cfg):
    rank, topt = panel_slugs()
    csvs = [(f"{lt}_{dname}", RANKS_COLUMNS) for lt, dname in rank]
    for lt, slug, _ in topt:
        csvs += [(f"{lt}_{slug}", TOPT_COLUMNS), (f"{lt}_{slug}_limits", LIMIT_COLUMNS)]
    return csvs


def _draw(axs, summary, cfg, out_dir, name, rearranger):
    t_rep = select.t_report(summary, cfg)
    tm = select.t_max(summary, cfg)
    rank, topt = panel_slugs()
    for ax, (lt, dname) in zip(axs[0], rank):
        style.letter(ax, lt)
        data = ranks.curves(summary, dname, rearranger, RANK_METRICS, t_rep)
        rows = ranks.panel_rank(ax, data, style.DEF_LABEL[dname])
        style.panel_csv(out_dir, name, f"{lt}_{dname}", rows, RANKS_COLUMNS)
    for ax, (lt, slug, dname) in zip(axs[1], topt):
        style.letter(ax, lt)
        rows, flags = panel_topt(ax, topt_data(summary, dname, rearranger, tm), style.DEF_LABEL[dname])
        style.panel_csv(out_dir, name, f"{lt}_{slug}", rows, TOPT_COLUMNS)
        style.panel_csv(out_dir, name, f"{lt}_{slug}_limits", flags, LIMIT_COLUMNS)


def figure(name, rearranger):
    """(build, caption values) of figure ``name``: figure 4 for ``rearranger`` (registry: jampy.report.figures)."""

    def caption_values(summary, cfg):
        a = settings(cfg).analysis
        return {"T_max": a.T_max, "t_opt_ties": a.t_opt_ties, "systems": ranks.systems_text(summary, cfg, rearranger, RANK_METRICS)}

    return ranks.rank_figure(name, rearranger, _draw, _empty_csvs, "figure 4"), caption_values
