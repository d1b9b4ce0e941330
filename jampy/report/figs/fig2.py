"""Figure 2 (controllability weights, spectrum, extreme-controllability particles) and figure S12.

(a) alpha(omega, T) for T = 1..50; (b) the density of states at frame t over all analysed systems;
(c, d) the mean |e_omega|^2 of the n_extreme highest- and lowest-c_i(T) particles at T = 50 and 10,
pooled: every (system, mode) pair with omega in a bin counts once, as in the paper; (e-g) the
best-Spearman system at frame t coloured by critical-mode participation, c_i(50) and c_i(10).
Figure S12 is (c, d) as per-system bin means, then mean +- SEM over the systems. Both use
:data:`N_BINS` linear omega bins from 0 to the largest omega of all analysed spectra; the two
smallest |omega^2| of a spectrum (the translations) are left out, negative omega^2 counted.
Figure 2 is double column, (a, b) and (c, d) in two rows, the snapshots (e-g) in a third; figure S12
double column, one row. Counts (systems, modes, negative omega^2) are the caption's and the CSVs'.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import colors as mcolors

from jampy.config import settings
from jampy.physics.controllability import alpha
from jampy.pipeline.ensemble import mean_sem
from jampy.report.figs import select, snapshot, style

N_BINS = 100
GROUPS = (("high", style.COLOR_HIGH), ("low", style.COLOR_LOW))
DOS_COLUMNS = ["omega_lo", "omega_hi", "omega_mid", "count", "density", "n_systems", "n_modes", "n_negative"]
POOLED_COLUMNS = ["T", "group", "omega_lo", "omega_hi", "omega_mid", "mean", "n_modes", "n_systems"]
PER_SYSTEM_COLUMNS = ["T", "group", "omega_lo", "omega_hi", "omega_mid", "mean", "sem", "n_systems"]
WIDTH, HEIGHT = style.DOUBLE_COLUMN_IN, 6.2
S12_HEIGHT = 2.6


# --- data -------------------------------------------------------------------


def nontrivial_omega(w2):
    """Spectrum without the two smallest |omega^2|: (mask of kept modes, omega with NaN for negatives)."""
    w2 = np.asarray(w2, dtype=float)
    keep = np.ones(len(w2), dtype=bool)
    keep[np.argsort(np.abs(w2), kind="stable")[: min(2, len(w2))]] = False
    with np.errstate(invalid="ignore"):
        om = np.where(w2 >= 0, np.sqrt(np.where(w2 >= 0, w2, 0.0)), np.nan)
    return keep, om


def omega_bins(ok, n_bins=N_BINS):
    """``n_bins`` linear bins from 0 to just above the largest non-trivial omega (None without modes)."""
    hi = 0.0
    for s in ok:
        keep, om = nontrivial_omega(s.data["omega2_event"])
        v = om[keep & np.isfinite(om)]
        if len(v):
            hi = max(hi, float(v.max()))
    if hi <= 0:
        return None
    return np.linspace(0.0, hi * (1 + 1e-9), n_bins + 1)


def _bin_index(om, bins):
    return np.clip(np.digitize(om, bins) - 1, 0, len(bins) - 2)


def alpha_data(ok, Ts=range(1, 51)):
    om_hi = 3.0
    for s in ok:
        w2 = np.asarray(s.data["omega2_event"], dtype=float)
        if np.isfinite(w2).any() and np.nanmax(w2) > 0:
            om_hi = max(om_hi, 1.2 * float(np.sqrt(np.nanmax(w2))))
    omega = np.logspace(-3, np.log10(om_hi), 240)
    Ts = np.asarray(list(Ts))
    return {"omega": omega, "T": Ts, "alpha": np.array([alpha(omega**2, float(T)) for T in Ts])}


def dos_data(ok, bins):
    allv, n_neg = [], 0
    for s in ok:
        keep, om = nontrivial_omega(s.data["omega2_event"])
        n_neg += int(np.sum(keep & ~np.isfinite(om)))
        allv.append(om[keep & np.isfinite(om)])
    allv = np.concatenate(allv) if allv else np.zeros(0)
    cnt, _ = np.histogram(allv, bins=bins)
    dens = cnt / (cnt.sum() * np.diff(bins)) if cnt.sum() else cnt * 0.0
    return {"bins": bins, "count": cnt, "density": dens, "n_systems": len(ok), "n_modes": len(allv),
            "n_negative": n_neg}


def _extreme_modes(s, T, g):
    """(omega, mean |e_omega|^2 of group g) of the kept modes with finite values, or None without horizon T."""
    trs = [int(t) for t in s.data["T_report"]]
    if T not in trs:
        return None
    ep = np.asarray(s.data["extreme_participation"][trs.index(T), g], dtype=float)
    keep, om = nontrivial_omega(s.data["omega2_event"])
    m = keep & np.isfinite(om) & np.isfinite(ep)
    return om[m], ep[m]


def extreme_pooled(ok, bins, T):
    """Pooled bin means: every (system, mode) with omega in a bin counts once (the paper's average)."""
    nb = len(bins) - 1
    out = {"T": T, "bins": bins, "kind": "pooled", "groups": []}
    for g, (gname, color) in enumerate(GROUPS):
        sums, cnts, nsys = np.zeros(nb), np.zeros(nb, dtype=int), np.zeros(nb, dtype=int)
        for s in ok:
            v = _extreme_modes(s, T, g)
            if v is None:
                continue
            b = _bin_index(v[0], bins)
            sums += np.bincount(b, weights=v[1], minlength=nb)
            c = np.bincount(b, minlength=nb)
            cnts += c
            nsys += c > 0
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(cnts > 0, sums / np.maximum(cnts, 1), np.nan)
        out["groups"].append({"group": gname, "color": color, "mean": mean, "n_modes": cnts, "n_systems": nsys})
    return out


def extreme_per_system(ok, bins, T):
    """Per-system bin means, then mean +- SEM over the systems with modes in the bin (figure S12)."""
    nb = len(bins) - 1
    out = {"T": T, "bins": bins, "kind": "per_system", "groups": []}
    for g, (gname, color) in enumerate(GROUPS):
        per = np.full((len(ok), nb), np.nan)
        for k, s in enumerate(ok):
            v = _extreme_modes(s, T, g)
            if v is None:
                continue
            b = _bin_index(v[0], bins)
            sums = np.bincount(b, weights=v[1], minlength=nb)
            cnts = np.bincount(b, minlength=nb)
            with np.errstate(invalid="ignore", divide="ignore"):
                per[k] = np.where(cnts > 0, sums / np.maximum(cnts, 1), np.nan)
        mm, ee, nn = mean_sem(per, axis=0) if len(ok) else (np.full(nb, np.nan), np.full(nb, np.nan), np.zeros(nb))
        out["groups"].append({"group": gname, "color": color, "mean": np.asarray(mm, dtype=float),
                              "sem": np.asarray(ee, dtype=float), "n_systems": np.asarray(nn, dtype=int)})
    return out


def c_snapshot_values(system, T):
    """c_i(T) of every particle at the event frame t."""
    sf = list(np.asarray(system.data["snapshot_frame"]).astype(int))
    s0 = sf.index(system.event_frame) if system.event_frame in sf else 0
    qi = [int(t) for t in system.data["T_report"]].index(T)
    return system.data["c_report"][s0, qi]


# --- panels -----------------------------------------------------------------


def panel_alpha(ax, d):
    cmap = plt.get_cmap("viridis")
    Ts = d["T"]
    rows = []
    for T, a in zip(Ts, d["alpha"]):
        ax.plot(d["omega"], a, color=cmap((T - Ts.min()) / max(1, Ts.max() - Ts.min())), lw=0.8)
        rows.extend({"T": int(T), "omega": o, "omega2": o * o, "alpha": v} for o, v in zip(d["omega"], a))
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\omega$ " + style.UNIT_OMEGA)
    ax.set_ylabel(r"$\alpha(\omega, T)$ " + style.UNIT_C)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=mcolors.Normalize(Ts.min(), Ts.max()))
    ax.figure.colorbar(sm, ax=ax, label=r"$T$ " + style.UNIT_TIME)
    return rows


def panel_dos(ax, d):
    bins, dens = d["bins"], d["density"]
    ax.stairs(dens, bins, fill=True, alpha=0.5, color="0.5")
    ax.stairs(dens, bins, color="0.2", lw=0.8)
    ax.set_xlabel(r"$\omega$ " + style.UNIT_OMEGA)
    ax.set_ylabel(r"density of states $D(\omega)$ [$\tau$]")
    mid = 0.5 * (bins[1:] + bins[:-1])
    return [{"omega_lo": bins[k], "omega_hi": bins[k + 1], "omega_mid": mid[k], "count": int(d["count"][k]),
             "density": dens[k], "n_systems": d["n_systems"], "n_modes": d["n_modes"], "n_negative": d["n_negative"]}
            for k in range(len(dens))]


EXTREME_DECADES = 8
"""Decades of panels (c, d) below their largest bin mean. A bin holding one or two modes in which the group has
almost no weight (1e-25 in the highest-omega bin at N = 2500) would otherwise squash the other 100 bins into
the top of the panel; such bins are drawn as triangles on the lower axis limit, their values in the CSVs."""


def _floor_log_axis(ax, mid, groups, decades=EXTREME_DECADES):
    """Lower y-limit of a log panel at ``decades`` below its largest mean; means below it as triangles there."""
    means = [np.asarray(g["mean"], dtype=float) for g in groups]
    pos = np.concatenate([m[np.isfinite(m) & (m > 0)] for m in means] or [np.array([])])
    if pos.size == 0:
        return
    floor = pos.max() * 10.0 ** -decades
    if pos.min() >= floor:
        return
    for g, m in zip(groups, means):
        low = np.isfinite(m) & (m > 0) & (m < floor)
        if low.any():
            ax.plot(mid[low], np.full(low.sum(), floor), "v", ms=4, color=g["color"], clip_on=False, zorder=3)
    ax.set_ylim(bottom=floor)


def panel_extreme(ax, d, n_extreme):
    """Mean |e_omega|^2 of the high (red) and low (blue) c_i(T) groups; pooled or per-system mean +- SEM."""
    bins, T = d["bins"], d["T"]
    mid = 0.5 * (bins[1:] + bins[:-1])
    rows = []
    for grp in d["groups"]:
        m = grp["mean"]
        sel = np.isfinite(m) & (m > 0)
        label = f"{n_extreme} {grp['group']}est $c_i$"
        if d["kind"] == "pooled":
            ax.plot(mid[sel], m[sel], "o-", ms=2.5, lw=0.9, color=grp["color"], label=label)
            rows += [{"T": T, "group": grp["group"], "omega_lo": bins[j], "omega_hi": bins[j + 1], "omega_mid": mid[j],
                      "mean": m[j], "n_modes": int(grp["n_modes"][j]), "n_systems": int(grp["n_systems"][j])}
                     for j in range(len(m))]
        else:
            style.band(ax, mid[sel], m[sel], grp["sem"][sel], label, grp["color"], ms=2.5)
            rows += [{"T": T, "group": grp["group"], "omega_lo": bins[j], "omega_hi": bins[j + 1], "omega_mid": mid[j],
                      "mean": m[j], "sem": grp["sem"][j], "n_systems": int(grp["n_systems"][j])}
                     for j in range(len(m))]
    ax.set_yscale("log")
    _floor_log_axis(ax, mid, d["groups"])
    ax.set_xlabel(r"$\omega$ " + style.UNIT_OMEGA)
    ax.set_ylabel(r"mean $|e_{i,\omega}|^2$ [1]")
    ax.set_title(f"$T = {T}$")
    ax.legend(loc="best")
    return rows


# --- figures ----------------------------------------------------------------


def _extreme_panels(fig, axs, letters, ok, bins, t_rep, cfg, out_dir, name, kind):
    n_ext = settings(cfg).analysis.n_extreme
    cols = POOLED_COLUMNS if kind == "pooled" else PER_SYSTEM_COLUMNS
    fn = extreme_pooled if kind == "pooled" else extreme_per_system
    drawn = []
    for q, (ax, lt) in enumerate(zip(axs, letters)):
        style.letter(ax, lt)
        if q >= len(t_rep) or bins is None:
            style.no_data(ax, style.NO_EVENT if bins is None else "no second reported horizon")
            style.panel_csv(out_dir, name, f"{lt}_extreme", [], cols)
            continue
        T = t_rep[q]
        rows = panel_extreme(ax, fn(ok, bins, T), n_ext)
        style.panel_csv(out_dir, name, f"{lt}_extreme_T{T}", rows, cols)
        drawn.append(ax)
    return drawn


def counts_text(summary):
    """Figure 2's counts: systems and modes in the density of states, negative omega^2 left out, the snapshot."""
    ok = select.ok_systems(summary)
    bins = omega_bins(ok) if ok else None
    if bins is None:
        return f"No analysed spectrum: panels (b)-(g) say \"{style.NO_EVENT}\"."
    d = dos_data(ok, bins)
    neg = f"; {d['n_negative']} modes with omega^2 < 0 left out" if d["n_negative"] else ""
    best, _ = select.best_worst(summary)
    return (f"Panels (b)-(d): {d['n_modes']} non-trivial modes of {style.pl(d['n_systems'], 'analysed system')} at "
            f"their frame t{neg}. Snapshots (e-g): seed {best.seed} at frame t = {best.event_frame}.")


def caption_values(summary, cfg):
    """The slots of figure 2's caption (captions/fig2.rst)."""
    return {"n_extreme": settings(cfg).analysis.n_extreme, "horizons": select.horizons_text(summary, cfg),
            "counts": counts_text(summary)}


def caption_values_s12(summary, cfg):
    """The slots of figure S12's caption (captions/figS12.rst)."""
    return {"n_extreme": settings(cfg).analysis.n_extreme, "horizons": select.horizons_text(summary, cfg),
            "counts": f"; {style.pl(len(select.ok_systems(summary)), 'analysed system')}"}


@style.styled
def build(summary, cfg, shear_paths, out_dir, cache):
    name = "fig2"
    ok = select.ok_systems(summary)
    t_rep = select.fig2_T(select.t_report(summary, cfg))
    fig = style.figure(WIDTH, HEIGHT)
    outer = fig.add_gridspec(3, 1, height_ratios=[1, 1, 1.05])
    top = outer[0].subgridspec(1, 2)
    middle = outer[1].subgridspec(1, 2)
    bottom = outer[2].subgridspec(1, 3)
    ax = fig.add_subplot(top[0])
    style.letter(ax, "a")
    style.panel_csv(out_dir, name, "a_alpha", panel_alpha(ax, alpha_data(ok)), ["T", "omega", "omega2", "alpha"])
    ax = fig.add_subplot(top[1])
    style.letter(ax, "b")
    bins = omega_bins(ok) if ok else None
    if bins is None:
        style.no_data(ax)
        style.panel_csv(out_dir, name, "b_dos", [], DOS_COLUMNS)
    else:
        style.panel_csv(out_dir, name, "b_dos", panel_dos(ax, dos_data(ok, bins)), DOS_COLUMNS)
    cax = fig.add_subplot(middle[0])
    dax = fig.add_subplot(middle[1])
    style.share_ylim(_extreme_panels(fig, [cax, dax], "cd", ok, bins, t_rep, cfg, out_dir, name, "pooled"))
    best, _ = select.best_worst(summary)
    specs = [("participation", "participation", r"$|e_{i,C}|^2$ [1]", False, style.CMAP_SEQ, None)]
    specs += [(f"c_T{T}", f"c_T{T}", f"$c_i(T={T})$ " + style.UNIT_C, True, style.CMAP_C, T) for T in t_rep]
    snaps = np.empty((1, len(specs)), dtype=object)
    for k, (part, qty, label, log, cmap, T) in enumerate(specs):
        ax = snaps[0, k] = fig.add_subplot(bottom[k])
        lt = "efg"[k]
        if best is None:
            snapshot.snapshot(ax, lt, out_dir, name, f"snapshot_{part}", style.NO_EVENT, qty, label=label)
            continue
        vals = best.data["participation"] if T is None else c_snapshot_values(best, T)
        data = snapshot.snapshot_data(best, vals, shear_paths, qty, cache)
        snapshot.snapshot(ax, lt, out_dir, name, f"snapshot_{part}", data, qty, label=label, log=log, cmap=cmap,
                          highlight=best.data["rearrangers"][0])
    style.outer_labels(snaps)
    style.save(fig, out_dir, name)


@style.styled
def build_s12(summary, cfg, shear_paths, out_dir, cache):
    """Figure S12: figure 2 (c, d) as per-system bin means, mean +- SEM over systems."""
    name = "figS12"
    ok = select.ok_systems(summary)
    t_rep = select.fig2_T(select.t_report(summary, cfg))
    fig, axs = style.subplots(1, 2, style.DOUBLE_COLUMN_IN, S12_HEIGHT)
    bins = omega_bins(ok) if ok else None
    style.share_ylim(_extreme_panels(fig, axs, "ab", ok, bins, t_rep, cfg, out_dir, name, "per_system"))
    style.save(fig, out_dir, name)
