"""Figures 1-4 and S1-S4 of the paper (method.md section 7) from the ensemble summary.

:func:`make_all` writes, under ``out_dir``, ``NAME.png`` and ``NAME.pdf`` for
every name in :data:`FIGURES`, and one tidy CSV per plotted panel,
``NAME_<panel>.csv`` (``<panel>`` = the panel letter printed in the figure
plus a short slug), holding exactly the numbers drawn. The rank curves
(figures 3, 4, S4) are written as the subset of ``ranks.csv`` / ``t_opt.csv``
rows they plot, in the same columns and number format, so a figure CSV can be
compared line by line with the ensemble tables.

Choices (documented here and in report.md):

- *Shown system* (figures 1 and 2): the analysed system with the highest
  Spearman correlation between critical-mode participation and D2min (ties
  and NaN: the first in seed order); figure 1's "worst" snapshots are the
  analysed system with the lowest Spearman correlation (the same system when
  only one was analysed, which the panel title says).
- *Snapshots*: positions of shear.nc at the event frame t, wrapped into the
  sheared (Lees-Edwards) cell spanned by a = (lx, 0), b = (xy, ly), with the
  periodic images of the disks cut by the cell edges; disks at their true
  diameter. Rattlers at the event are drawn grey (no value). The top
  ``n_rearrangers`` particles of the definition matching the colouring are
  outlined in black (critical-mode participation for c and participation,
  D2min for D2min).
- *Translations*: the two eigenvalues of smallest ``|omega^2|`` of a spectrum
  are the trivial translations and are left out of figure 2's density of
  states and participation spectra. Other negative ``omega^2`` are counted
  and reported on the panel (omega = NaN); in figure 1 frames with a negative
  eigenvalue among the lowest ones are marked by red triangles.
- *Common omega binning* (figure 2): linear bins from 0 to the largest omega
  of all analysed spectra; the participation curves are per-system bin
  averages, then the mean and SEM over the systems with modes in the bin.
- ``<D2min>(t, t+1)`` is plotted at ``gamma_t``.
- Units: reduced Lennard-Jones-like units of the simulation, small diameter
  ``d``, energy ``eps``, mass ``m``, time ``tau = sqrt(m d^2 / eps)``.

Missing data (no system with a selected event, no shear.nc for a snapshot,
a single rearranger, ...) give the panel a text saying so, never an error.
A figure whose builder still raises (a bug) is replaced by a placeholder with
the error text, the traceback goes to stderr and the failure is listed in
``figure_errors.txt`` (which report.md shows); ``strict=True`` re-raises.
"""

from __future__ import annotations

import sys
import traceback
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import colors as mcolors
from matplotlib.collections import EllipseCollection
from matplotlib.patches import Polygon
from matplotlib.ticker import MaxNLocator

from jampy.io.analysis_nc import DEFINITIONS
from jampy.physics.controllability import alpha
from jampy.pipeline.ensemble import RANKS_COLUMNS, TOPT_COLUMNS, mean_sem, write_csv

FIGURES = ["fig1", "fig2", "fig3", "fig4", "figS1", "figS2", "figS3", "figS4"]
ERRORS_FILE = "figure_errors.txt"

NO_EVENT = "no system with a selected event"
DPI = 150
DEF_LABEL = {"critical_mode": "top critical-mode particle", "d2min": r"top $D^2_{\min}$ particle"}
UNIT_STRESS = r"[$\varepsilon/d^2$]"
UNIT_ENERGY = r"[$\varepsilon$]"
UNIT_D2 = r"[$d^2$]"
UNIT_OMEGA = r"[$\tau^{-1}$]"
UNIT_TIME = r"[$\tau$]"
UNIT_C = r"[$\tau(1+\tau^2)$]"
LABEL_DGAMMA = r"$\Delta\gamma = \gamma_r - \gamma_p$ [1]"
LABEL_RANK = r"normalised rank $\langle r\rangle$ [1]"


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------


def _ok(summary):
    return [s for s in summary.get("systems", []) if s.ok]


def t_report(summary, cfg):
    """The reported horizons, largest first (from the analysis files, else cfg)."""
    ok = _ok(summary)
    if ok:
        tr = [int(t) for t in ok[0].data["T_report"]]
    else:
        tr = [int(t) for t in cfg.get("analysis", {}).get("T_report", [10, 50])]
    return sorted(tr, reverse=True)


def fig2_T(t_rep):
    """The two horizons of figure 2: 50 and 10 when reported, else the two largest."""
    if 50 in t_rep and 10 in t_rep:
        return [50, 10]
    return list(t_rep[:2])


def best_worst(summary):
    """(best, worst) analysed system by Spearman (NaN never wins; ties: first in seed order)."""
    ok = sorted(_ok(summary), key=lambda s: s.seed)
    if not ok:
        return None, None
    rho = np.array([s.data.get("spearman", np.nan) for s in ok], dtype=float)
    if not np.isfinite(rho).any():
        return ok[0], ok[0]
    return ok[int(np.nanargmax(rho))], ok[int(np.nanargmin(rho))]


def _pl(n, word):
    return f"{n} {word}" + ("" if n == 1 else "s")


def _no_data(ax, msg=NO_EVENT):
    ax.text(0.5, 0.5, msg, ha="center", va="center", transform=ax.transAxes, fontsize=10, color="0.3", wrap=True)
    ax.set_xticks([])
    ax.set_yticks([])


def _panel(ax, letter):
    ax.text(-0.02, 1.02, f"({letter})", transform=ax.transAxes, ha="right", va="bottom", fontweight="bold")


def _save(fig, out_dir, name):
    fig.savefig(out_dir / f"{name}.png", dpi=DPI)
    fig.savefig(out_dir / f"{name}.pdf")
    plt.close(fig)


def _csv(out_dir, name, panel, rows, columns):
    write_csv(out_dir / f"{name}_{panel}.csv", rows, columns)


def _rows(summary, key, **match):
    out = []
    for r in summary.get(key, []):
        if all((r[k] in v) if isinstance(v, (list, tuple, set)) else r[k] == v for k, v in match.items()):
            out.append(r)
    return out


def _curve(rows):
    rows = sorted(rows, key=lambda r: r["dgamma"])
    return (np.array([float(r["dgamma"]) for r in rows]), np.array([float(r["mean"]) for r in rows]),
            np.array([float(r["sem"]) for r in rows]))


def _sci_x(ax):
    if ax.get_xscale() == "linear":
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-2, 3), useMathText=True)


def _band(ax, x, m, e, label, color, ls="-", marker="o"):
    ax.plot(x, m, ls=ls, marker=marker, ms=3.5 if marker == "o" else 5, color=color, label=label,
            mfc=color if marker == "o" else "none")
    lo, hi = m - e, m + e
    if np.isfinite(lo).any():
        ax.fill_between(x, lo, hi, color=color, alpha=0.25, lw=0, where=np.isfinite(lo))


def _n_label(rows):
    n = [int(r["n_systems"]) for r in rows]
    if not n:
        return ""
    return f"n = {min(n)}" if min(n) == max(n) else f"n = {min(n)}..{max(n)}"


def _read_frame(shear_paths, seed, frame):
    """(positions, box, diameters) of one frame, or an explanatory string."""
    from jampy.io.shear_nc import ShearTrajectory

    path = shear_paths.get(int(seed)) if shear_paths else None
    if path is None or not Path(path).exists():
        return f"shear.nc of seed {seed} not available"
    try:
        with ShearTrajectory(path) as tr:
            if not 0 <= frame < tr.n_frames:
                return f"frame {frame} not in {path}"
            pos, box = tr.frame(frame)
            return pos, box, tr.diameters
    except (OSError, KeyError, IndexError, ValueError) as exc:
        return f"cannot read {Path(path).name} of seed {seed}: {exc}"


def _periodic_copies(pos, diam, box):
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


def _draw_packing(fig, ax, frame, values, *, label, cmap="viridis", log=False, highlight=(), title=""):
    """Disks at true size in the periodic sheared cell, coloured by ``values`` (NaN grey).

    Returns the rows (particle, x, y, diameter, value) of the primary copies.
    """
    pos, box, diam = frame
    values = np.asarray(values, dtype=float)
    idx, xy = _periodic_copies(pos, diam, box)
    verts = np.array([[0.0, 0.0], [box.lx, 0.0], [box.lx + box.xy, box.ly], [box.xy, box.ly]])
    cell = Polygon(verts, closed=True, fill=False, edgecolor="k", lw=0.8, transform=ax.transData, zorder=3)
    ax.add_patch(cell)
    cm = plt.get_cmap(cmap).with_extremes(bad="0.85")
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
                             offset_transform=ax.transData, cmap=cm, norm=norm, edgecolors="0.35",
                             linewidths=0.15)
    coll.set_array(np.ma.masked_invalid(v))
    ax.add_collection(coll)
    coll.set_clip_path(cell)
    hl = np.isin(idx, np.asarray(highlight, dtype=int))
    if hl.any():
        ring = EllipseCollection(diam[idx[hl]], diam[idx[hl]], np.zeros(hl.sum()), units="xy", offsets=xy[hl],
                                 offset_transform=ax.transData, facecolors="none", edgecolors="k",
                                 linewidths=1.2, zorder=2)
        ax.add_collection(ring)
        ring.set_clip_path(cell)
    pad = 0.02 * box.ly
    ax.set_xlim(min(0.0, box.xy) - pad, box.lx + max(0.0, box.xy) + pad)
    ax.set_ylim(-pad, box.ly + pad)
    ax.set_aspect("equal")
    ax.set_xlabel(r"$x$ [$d$]")
    ax.set_ylabel(r"$y$ [$d$]")
    if title:
        ax.set_title(title, fontsize=9)
    fig.colorbar(coll, ax=ax, shrink=0.85, label=label)
    n = len(pos)
    wrapped = box.wrap(pos)
    return [{"particle": i, "x": wrapped[i, 0], "y": wrapped[i, 1], "diameter": diam[i], "value": values[i]}
            for i in range(n)]


def _snapshot_panel(fig, ax, letter, out_dir, name, slug, shear_paths, system, values, *, quantity, label,
                    title, log=False, cmap="viridis", highlight=(), frame_cache=None):
    _panel(ax, letter)
    columns = ["seed", "frame", "particle", "x", "y", "diameter", "rattler", quantity]

    def empty(msg):
        _no_data(ax, msg)
        if title:
            ax.set_title(title, fontsize=9)
        _csv(out_dir, name, f"{letter}_{slug}", [], columns)

    if system is None:
        return empty(NO_EVENT)
    t = int(system.event_frame)
    key = (system.seed, t)
    if frame_cache is not None and key in frame_cache:
        fr = frame_cache[key]
    else:
        fr = _read_frame(shear_paths, system.seed, t)
        if frame_cache is not None:
            frame_cache[key] = fr
    if isinstance(fr, str):
        return empty(fr)
    if len(fr[0]) != len(values):
        return empty(f"shear.nc of seed {system.seed} has {len(fr[0])} particles, analysis.nc {len(values)}")
    rat = np.asarray(system.data.get("rattler_event", np.zeros(len(values))), dtype=bool)
    v = np.where(rat, np.nan, np.asarray(values, dtype=float))
    rows = _draw_packing(fig, ax, fr, v, label=label, cmap=cmap, log=log, highlight=highlight, title=title)
    out = [{"seed": system.seed, "frame": t, "particle": r["particle"], "x": r["x"], "y": r["y"],
            "diameter": r["diameter"], "rattler": int(rat[r["particle"]]), quantity: r["value"]} for r in rows]
    _csv(out_dir, name, f"{letter}_{slug}", out, columns)


def _event_span(ax, s):
    if s.event_frame >= 0 and s.event_frame + 1 < len(s.strain):
        g0, g1 = s.strain[s.event_frame], s.strain[s.event_frame + 1]
        ax.axvspan(g0, g1, color="C3", alpha=0.25, lw=0)
        ax.axvline(g0, color="C3", ls="--", lw=0.8)


# ---------------------------------------------------------------------------
# figure 1
# ---------------------------------------------------------------------------


def fig1(summary, cfg, shear_paths, out_dir, cache):
    name = "fig1"
    best, worst = best_worst(summary)
    systems = summary.get("systems", [])
    shown = best if best is not None else (systems[0] if systems else None)
    fig = plt.figure(figsize=(15, 9.5))
    outer = fig.add_gridspec(1, 2, width_ratios=[1.25, 2], left=0.065, right=0.97, bottom=0.06, top=0.91,
                             wspace=0.13)
    left = outer[0].subgridspec(4, 1, hspace=0.12)
    right = outer[1].subgridspec(2, 2, hspace=0.32, wspace=0.32)
    axs = [fig.add_subplot(left[0])]
    for k in range(1, 4):
        axs.append(fig.add_subplot(left[k], sharex=axs[0]))
    cols_series = ["seed", "frame", "strain"]
    if shown is None:
        for k, ax in enumerate(axs):
            _panel(ax, "abcd"[k])
            _no_data(ax, "no systems")
        for panel, col in zip(("a_shear_stress", "b_potential_energy", "c_d2min_mean", "d_frequencies"),
                              ("shear_stress", "potential_energy", "d2min_mean", "omega")):
            _csv(out_dir, name, panel, [], cols_series + [col])
    else:
        s = shown
        nf = len(s.strain)
        head = f"seed {s.seed}" + ("" if s.ok else f" (not analysed: {s.reason})")
        fig.suptitle(f"Figure 1: system {head}" + (f", Spearman {s.data['spearman']:.3f} (best)" if s.ok else ""))
        base = [{"seed": s.seed, "frame": k, "strain": s.strain[k]} for k in range(nf)]
        # (a) stress
        ax = axs[0]
        _panel(ax, "a")
        ax.plot(s.strain, s.shear_stress, "-", lw=1, color="C0")
        ax.axhline(0, color="0.6", lw=0.6)
        ax.set_ylabel(r"$\sigma_{xy}$ " + UNIT_STRESS)
        _csv(out_dir, name, "a_shear_stress", [dict(b, shear_stress=s.shear_stress[k]) for k, b in enumerate(base)],
             cols_series + ["shear_stress"])
        # (b) PE
        ax = axs[1]
        _panel(ax, "b")
        ax.plot(s.strain, s.potential_energy, "-", lw=1, color="C1")
        ax.set_ylabel(r"PE " + UNIT_ENERGY)
        _csv(out_dir, name, "b_potential_energy",
             [dict(b, potential_energy=s.potential_energy[k]) for k, b in enumerate(base)],
             cols_series + ["potential_energy"])
        # (c) <D2min>(t, t+1), at gamma_t
        ax = axs[2]
        _panel(ax, "c")
        d = np.asarray(s.d2min_mean, dtype=float)
        g = s.strain[: len(d)]
        pos = np.isfinite(d) & (d > 0)
        ax.plot(g[pos], d[pos], "-", lw=1, color="C2")
        ax.set_yscale("log")
        ax.set_ylabel(r"$\langle D^2_{\min}\rangle(t,t+1)$ " + UNIT_D2)
        _csv(out_dir, name, "c_d2min_mean", [dict(base[k], d2min_mean=d[k]) for k in range(len(d))],
             cols_series + ["d2min_mean"])
        # (d) lowest eigenfrequencies
        ax = axs[3]
        _panel(ax, "d")
        low = np.asarray(s.lowest_omega2, dtype=float)
        rows = []
        with np.errstate(invalid="ignore"):
            om = np.where(low >= 0, np.sqrt(np.where(low >= 0, low, 0.0)), np.nan)
        for j in range(low.shape[1]):
            m = np.isfinite(om[:, j]) & (om[:, j] > 0)
            ax.plot(s.strain[m], om[m, j], "-", lw=0.9, color=f"C{j % 10}", label=rf"$\omega_{j + 1}$")
            for k in range(nf):
                rows.append(dict(base[k], mode=j + 1, omega2=low[k, j], omega=om[k, j],
                                 negative=int(bool(low[k, j] < 0))))
        ax.set_yscale("log")
        neg = np.flatnonzero(np.any(low < 0, axis=1))
        if len(neg):
            ax.plot(s.strain[neg], np.full(len(neg), 0.03), "v", color="red", ms=4,
                    transform=ax.get_xaxis_transform(), label=r"$\omega^2<0$")
        ax.set_ylabel(r"lowest $\omega$ " + UNIT_OMEGA)
        ax.set_xlabel(r"strain $\gamma$ [1]")
        _sci_x(ax)
        ax.legend(fontsize=7, ncol=3, loc="upper right")
        _csv(out_dir, name, "d_frequencies", rows, cols_series + ["mode", "omega2", "omega", "negative"])
        for ax in axs:
            if s.ok:
                _event_span(ax, s)
        if s.ok:
            axs[0].text(s.strain[s.event_frame], 1.0, " event", color="C3", fontsize=8, va="top",
                        transform=axs[0].get_xaxis_transform())
        else:
            axs[0].text(0.5, 0.9, NO_EVENT, ha="center", va="top", transform=axs[0].transAxes, color="0.3",
                        bbox={"facecolor": "white", "edgecolor": "0.7", "alpha": 0.9})
        for ax in axs[:3]:
            ax.tick_params(labelbottom=False)
    same = best is not None and best is worst
    specs = [
        (right[0, 0], "e", "snapshot_best_participation", best, "participation", "critical-mode participation",
         r"$|e_{i,C}|^2$ [1]", False, "magma_r", 0),
        (right[0, 1], "f", "snapshot_best_d2min", best, "d2min_event", r"$D^2_{\min}(t,t+1)$",
         r"$D^2_{\min}$ " + UNIT_D2, True, "viridis", 1),
        (right[1, 0], "g", "snapshot_worst_participation", worst, "participation", "critical-mode participation",
         r"$|e_{i,C}|^2$ [1]", False, "magma_r", 0),
        (right[1, 1], "h", "snapshot_worst_d2min", worst, "d2min_event", r"$D^2_{\min}(t,t+1)$",
         r"$D^2_{\min}$ " + UNIT_D2, True, "viridis", 1),
    ]
    for spec, letter, slug, sysm, key, what, label, log, cmap, dfn in specs:
        ax = fig.add_subplot(spec)
        which = "best" if letter in "ef" else "worst"
        if sysm is None:
            _snapshot_panel(fig, ax, letter, out_dir, name, slug, shear_paths, None, None, quantity=key,
                            label=label, title="")
            ax.set_title(f"{which} Spearman: {NO_EVENT}", fontsize=9)
            continue
        title = (f"{which} Spearman: seed {sysm.seed}, $\\rho$ = {sysm.data['spearman']:.3f}"
                 f"{' (the only analysed system)' if same else ''}\n{what} at t = {sysm.event_frame}")
        _snapshot_panel(fig, ax, letter, out_dir, name, slug, shear_paths, sysm, sysm.data[key], quantity=key,
                        label=label, title=title, log=log, cmap=cmap, highlight=sysm.data["rearrangers"][dfn],
                        frame_cache=cache)
    _save(fig, out_dir, name)


# ---------------------------------------------------------------------------
# figure 2
# ---------------------------------------------------------------------------


def _nontrivial_omega(w2):
    """Spectrum without the two smallest |omega^2|: (mask of kept modes, omega with NaN for negatives)."""
    w2 = np.asarray(w2, dtype=float)
    keep = np.ones(len(w2), dtype=bool)
    keep[np.argsort(np.abs(w2), kind="stable")[: min(2, len(w2))]] = False
    with np.errstate(invalid="ignore"):
        om = np.where(w2 >= 0, np.sqrt(np.where(w2 >= 0, w2, 0.0)), np.nan)
    return keep, om


def _omega_bins(ok):
    hi = 0.0
    n_modes = []
    for s in ok:
        keep, om = _nontrivial_omega(s.data["omega2_event"])
        v = om[keep & np.isfinite(om)]
        n_modes.append(len(v))
        if len(v):
            hi = max(hi, float(v.max()))
    if hi <= 0:
        return None
    nb = int(np.clip(np.sqrt(np.mean(n_modes)), 10, 50))
    return np.linspace(0.0, hi * (1 + 1e-9), nb + 1)


def fig2(summary, cfg, shear_paths, out_dir, cache):
    name = "fig2"
    ok = _ok(summary)
    t_rep = fig2_T(t_report(summary, cfg))
    fig = plt.figure(figsize=(16, 9))
    outer = fig.add_gridspec(2, 1, left=0.055, right=0.955, bottom=0.07, top=0.92, hspace=0.32)
    top = outer[0].subgridspec(1, 3, wspace=0.3)
    bottom = outer[1].subgridspec(1, 4, wspace=0.55, width_ratios=[1.25, 1, 1, 1])
    fig.suptitle("Figure 2: controllability weights, spectrum and extreme-controllability particles")
    # (a) alpha(omega, T)
    ax = fig.add_subplot(top[0])
    _panel(ax, "a")
    om_hi = 3.0
    for s in ok:
        w2 = np.asarray(s.data["omega2_event"], dtype=float)
        if np.isfinite(w2).any() and np.nanmax(w2) > 0:
            om_hi = max(om_hi, 1.2 * float(np.sqrt(np.nanmax(w2))))
    omega = np.logspace(-3, np.log10(om_hi), 240)
    Ts = np.arange(1, 51)
    cmap = plt.get_cmap("viridis")
    rows = []
    for T in Ts:
        a = alpha(omega**2, float(T))
        ax.plot(omega, a, color=cmap((T - 1) / 49), lw=0.8)
        rows.extend({"T": int(T), "omega": o, "omega2": o * o, "alpha": v} for o, v in zip(omega, a))
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\omega$ " + UNIT_OMEGA)
    ax.set_ylabel(r"$\alpha(\omega, T)$ " + UNIT_C)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=mcolors.Normalize(1, 50))
    fig.colorbar(sm, ax=ax, label=r"$T$ " + UNIT_TIME)
    ax.set_title(r"$\alpha(\omega,T)$, $T = 1..50$", fontsize=9)
    _csv(out_dir, name, "a_alpha", rows, ["T", "omega", "omega2", "alpha"])
    # (b) density of states at frame t
    ax = fig.add_subplot(top[1])
    _panel(ax, "b")
    bins = _omega_bins(ok) if ok else None
    dos_cols = ["omega_lo", "omega_hi", "omega_mid", "count", "density", "n_systems", "n_modes", "n_negative"]
    if bins is None:
        _no_data(ax)
        _csv(out_dir, name, "b_dos", [], dos_cols)
    else:
        allv, n_neg = [], 0
        for s in ok:
            keep, om = _nontrivial_omega(s.data["omega2_event"])
            n_neg += int(np.sum(keep & ~np.isfinite(om)))
            allv.append(om[keep & np.isfinite(om)])
        allv = np.concatenate(allv)
        cnt, _ = np.histogram(allv, bins=bins)
        dens = cnt / (cnt.sum() * np.diff(bins)) if cnt.sum() else cnt * 0.0
        ax.stairs(dens, bins, fill=True, alpha=0.5, color="C0")
        ax.stairs(dens, bins, color="C0")
        ax.set_xlabel(r"$\omega$ " + UNIT_OMEGA)
        ax.set_ylabel(r"density of states $D(\omega)$ " + r"[$\tau$]")
        ax.set_title(f"just before the events (frame t): {_pl(len(ok), 'system')}, {len(allv)} modes"
                     + (f", {n_neg} with $\\omega^2<0$ left out" if n_neg else ""), fontsize=9)
        mid = 0.5 * (bins[1:] + bins[:-1])
        _csv(out_dir, name, "b_dos",
             [{"omega_lo": bins[k], "omega_hi": bins[k + 1], "omega_mid": mid[k], "count": int(cnt[k]),
               "density": dens[k], "n_systems": len(ok), "n_modes": len(allv), "n_negative": n_neg}
              for k in range(len(cnt))], dos_cols)
    # (c), (d): mean |e_omega|^2 of the extreme-controllability particles
    ext_cols = ["T", "group", "omega_lo", "omega_hi", "omega_mid", "mean", "sem", "n_systems"]
    for q, (spec, letter) in enumerate(zip((top[2], bottom[0]), "cd")):
        ax = fig.add_subplot(spec)
        _panel(ax, letter)
        if q >= len(t_rep) or bins is None:
            _no_data(ax, NO_EVENT if bins is None else "no second reported horizon")
            _csv(out_dir, name, f"{letter}_extreme", [], ext_cols)
            continue
        T = t_rep[q]
        rows = []
        nb = len(bins) - 1
        mid = 0.5 * (bins[1:] + bins[:-1])
        n_ext = cfg.get("analysis", {}).get("n_extreme", 10)
        for g, (gname, color) in enumerate((("high", "C3"), ("low", "C0"))):
            per = np.full((len(ok), nb), np.nan)
            for k, s in enumerate(ok):
                trs = [int(t) for t in s.data["T_report"]]
                if T not in trs:
                    continue
                qi = trs.index(T)
                ep = np.asarray(s.data["extreme_participation"][qi, g], dtype=float)
                keep, om = _nontrivial_omega(s.data["omega2_event"])
                m = keep & np.isfinite(om) & np.isfinite(ep)
                b = np.clip(np.digitize(om[m], bins) - 1, 0, nb - 1)
                sums = np.bincount(b, weights=ep[m], minlength=nb)
                cnts = np.bincount(b, minlength=nb)
                with np.errstate(invalid="ignore", divide="ignore"):
                    per[k] = np.where(cnts > 0, sums / np.maximum(cnts, 1), np.nan)
            with warnings.catch_warnings():  # empty bins: NaN on purpose
                warnings.simplefilter("ignore", RuntimeWarning)
                mm, ee, nn = mean_sem(per, axis=0)
            sel = np.isfinite(mm) & (mm > 0)
            _band(ax, mid[sel], mm[sel], ee[sel], f"{n_ext} {gname}est $c_i(T={T})$", color)
            rows.extend({"T": T, "group": gname, "omega_lo": bins[j], "omega_hi": bins[j + 1], "omega_mid": mid[j],
                         "mean": mm[j], "sem": ee[j], "n_systems": int(nn[j])} for j in range(nb))
        ax.set_yscale("log")
        ax.set_xlabel(r"$\omega$ " + UNIT_OMEGA)
        ax.set_ylabel(r"mean $|e_{i,\omega}|^2$ [1]")
        ax.set_title(f"T = {T}, frame t ({_pl(len(ok), 'system')})", fontsize=9)
        ax.legend(fontsize=8)
        _csv(out_dir, name, f"{letter}_extreme_T{T}", rows, ext_cols)
    # (e)-(g) snapshots of the best-Spearman system at frame t
    best, _ = best_worst(summary)
    specs = [("e", "snapshot_participation", "participation", "critical-mode participation",
              r"$|e_{i,C}|^2$ [1]", False, "magma_r", None)]
    for q, T in enumerate(t_rep):
        specs.append(("fg"[q], f"snapshot_c_T{T}", f"c_T{T}", f"$c_i(T={T})$", f"$c_i(T={T})$ " + UNIT_C, True,
                      "cividis", T))
    for k, (letter, slug, qty, what, label, log, cmap, T) in enumerate(specs):
        ax = fig.add_subplot(bottom[k + 1])
        if best is None:
            _snapshot_panel(fig, ax, letter, out_dir, name, slug, shear_paths, None, None, quantity=qty,
                            label=label, title="")
            continue
        if T is None:
            vals = best.data["participation"]
        else:
            sf = list(np.asarray(best.data["snapshot_frame"]).astype(int))
            s0 = sf.index(best.event_frame) if best.event_frame in sf else 0
            qi = [int(t) for t in best.data["T_report"]].index(T)
            vals = best.data["c_report"][s0, qi]
        _snapshot_panel(fig, ax, letter, out_dir, name, slug, shear_paths, best, vals, quantity=qty, label=label,
                        title=f"seed {best.seed}, frame t = {best.event_frame}\n{what}", log=log, cmap=cmap,
                        highlight=best.data["rearrangers"][0], frame_cache=cache)
    _save(fig, out_dir, name)


# ---------------------------------------------------------------------------
# rank figures 3, 4, S4
# ---------------------------------------------------------------------------


def _rank_panel(ax, summary, definition, rearranger, metrics, title, legend=True):
    """Curves of <r> vs dgamma for the given metrics; returns the ranks.csv rows drawn."""
    drawn = []
    styles = ["C3", "C2", "C4", "C5"]  # red and green for the first two horizons: distinct hues, not red/orange
    k = 0
    for metric, label in metrics:
        rows = _rows(summary, "ranks", definition=definition, rearranger=rearranger, metric=metric)
        if not rows:
            continue
        x, m, e = _curve(rows)
        color = "C0" if metric == "vibrality" else styles[k % len(styles)]
        if metric != "vibrality":
            k += 1
        vib = metric == "vibrality"
        _band(ax, x, m, e, f"{label} ({_n_label(rows)})", color, ls="--" if vib else "-", marker="s" if vib else "o")
        drawn.extend(sorted(rows, key=lambda r: r["dgamma"]))
    if not drawn:
        _no_data(ax)
    else:
        ax.axhline(0.5, color="0.6", lw=0.6, ls=":", label="chance (0.5)")
        ax.set_ylim(-0.02, 1.02)
        if legend:
            ax.legend(fontsize=7, loc="lower left")
    _sci_x(ax)
    ax.set_xlabel(LABEL_DGAMMA)
    ax.set_ylabel(LABEL_RANK)
    ax.set_title(title, fontsize=9)
    return drawn


def _topt_panel(ax, summary, rearranger, title, legend=True):
    drawn = []
    for d, dname in enumerate(DEFINITIONS):
        rows = _rows(summary, "t_opt", definition=dname, rearranger=rearranger, selected=1)  # the configured tie rule
        if not rows:
            continue
        x, m, e = _curve(rows)
        _band(ax, x, m, e, f"{DEF_LABEL[dname]} ({_n_label(rows)})", f"C{d}")
        drawn.extend(sorted(rows, key=lambda r: r["dgamma"]))
    if not drawn:
        _no_data(ax)
    elif legend:
        ax.legend(fontsize=7)
    _sci_x(ax)
    ax.set_xlabel(LABEL_DGAMMA)
    ax.set_ylabel(r"$\langle T_{\mathrm{opt}}\rangle$ " + UNIT_TIME)
    ax.set_title(title, fontsize=9)
    return drawn


def _fig3_metrics(t_rep):
    return [(f"c_T{T}", rf"$\langle r_c(T={T})\rangle$") for T in t_rep] + [("vibrality", r"$\langle r_v\rangle$")]


FIG4_METRICS = [("c_Topt", r"$\langle r_c(T_{\mathrm{opt}})\rangle$"), ("vibrality", r"$\langle r_v\rangle$")]


def fig3(summary, cfg, shear_paths, out_dir, cache):
    name = "fig3"
    metrics = _fig3_metrics(t_report(summary, cfg))
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.12, top=0.86, wspace=0.08)
    fig.suptitle(r"Figure 3: rank of the rearranging particle by $c_i(T)$ and by vibrality (mean $\pm$ SEM)")
    for ax, letter, dname in zip(axs, "ab", DEFINITIONS):
        _panel(ax, letter)
        rows = _rank_panel(ax, summary, dname, 1, metrics, DEF_LABEL[dname])
        _csv(out_dir, name, f"{letter}_{dname}", rows, RANKS_COLUMNS)
    _save(fig, out_dir, name)


def fig4(summary, cfg, shear_paths, out_dir, cache):
    name = "fig4"
    fig, axs = plt.subplots(1, 3, figsize=(15, 4.5))
    fig.subplots_adjust(left=0.05, right=0.985, bottom=0.12, top=0.86, wspace=0.22)
    fig.suptitle(r"Figure 4: rank at the optimal horizon $T_{\mathrm{opt}}$, vibrality rank, and "
                 r"$\langle T_{\mathrm{opt}}\rangle$ (mean $\pm$ SEM)")
    for ax, letter, dname in zip(axs, "ab", DEFINITIONS):
        _panel(ax, letter)
        rows = _rank_panel(ax, summary, dname, 1, FIG4_METRICS, DEF_LABEL[dname])
        _csv(out_dir, name, f"{letter}_{dname}", rows, RANKS_COLUMNS)
    _panel(axs[2], "c")
    rows = _topt_panel(axs[2], summary, 1, r"optimal horizon, both definitions")
    _csv(out_dir, name, "c_t_opt", rows, TOPT_COLUMNS)
    _save(fig, out_dir, name)


def figS4(summary, cfg, shear_paths, out_dir, cache):
    name = "figS4"
    n_r = max([int(r["rearranger"]) for r in summary.get("ranks", [])] or [1])
    m3 = _fig3_metrics(t_report(summary, cfg))
    extra = list(range(2, n_r + 1))
    if not extra:
        fig, ax = plt.subplots(figsize=(6, 3))
        fig.subplots_adjust(left=0.1, right=0.95, bottom=0.1, top=0.85)
        _panel(ax, "a")
        _no_data(ax, NO_EVENT if not summary.get("ranks") else "only one rearranger per definition")
        ax.set_title("Figure S4: 2nd..5th rearrangers", fontsize=9)
        for slug, cols in (("a_fig3", RANKS_COLUMNS), ("b_fig4", RANKS_COLUMNS), ("c_t_opt", TOPT_COLUMNS)):
            _csv(out_dir, name, slug, [], cols)
        _save(fig, out_dir, name)
        return
    h = 3.0 * len(extra) + 0.8
    fig, axs = plt.subplots(len(extra), 5, figsize=(20, h), squeeze=False)
    fig.subplots_adjust(left=0.04, right=0.99, bottom=0.6 / h, top=1 - 0.75 / h, wspace=0.22, hspace=0.5)
    fig.suptitle(f"Figure S4: rearrangers 2..{n_r} (columns: figure 3 and figure 4 panels; mean $\\pm$ SEM)")
    r3, r4, rt = [], [], []
    for i, r in enumerate(extra):
        for j, dname in enumerate(DEFINITIONS):
            r3 += _rank_panel(axs[i, j], summary, dname, r, m3, f"fig. 3, rearranger {r}: {DEF_LABEL[dname]}",
                              legend=i == 0)
            r4 += _rank_panel(axs[i, 2 + j], summary, dname, r, FIG4_METRICS,
                              f"fig. 4, rearranger {r}: {DEF_LABEL[dname]}", legend=i == 0)
        rt += _topt_panel(axs[i, 4], summary, r, f"fig. 4, rearranger {r}: optimal horizon", legend=i == 0)
    for j, letter in enumerate("abcde"):
        _panel(axs[0, j], letter)
    _csv(out_dir, name, "ab_fig3", r3, RANKS_COLUMNS)
    _csv(out_dir, name, "cd_fig4", r4, RANKS_COLUMNS)
    _csv(out_dir, name, "e_t_opt", rt, TOPT_COLUMNS)
    _save(fig, out_dir, name)


# ---------------------------------------------------------------------------
# supplementary S1-S3
# ---------------------------------------------------------------------------


def _hist_bins(v, lo=None, hi=None):
    v = np.asarray(v, dtype=float)
    if lo is None:
        lo, hi = float(v.min()), float(v.max())
    if hi <= lo:
        lo, hi = lo - 0.5 * abs(lo or 1e-3), hi + 0.5 * abs(hi or 1e-3)
    nb = int(np.clip(np.ceil(np.sqrt(len(v))) + 1, 5, 40))
    return np.linspace(lo, hi, nb + 1)


def figS1(summary, cfg, shear_paths, out_dir, cache):
    name = "figS1"
    systems = summary.get("systems", [])
    thr = cfg.get("analysis", {}).get("event_threshold", 1.1e-5)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4.8), gridspec_kw={"width_ratios": [1.6, 1]})
    fig.subplots_adjust(left=0.08, right=0.97, bottom=0.12, top=0.9, wspace=0.3)
    _panel(ax, "a")
    _panel(bx, "b")
    # (a) every stress-strain curve, offset, with its events
    ccols = ["seed", "status", "offset", "frame", "strain", "shear_stress", "event"]
    crow = []
    if not systems:
        _no_data(ax, "no systems")
    else:
        scale = float(np.nanmedian([np.nanmedian(np.abs(s.shear_stress)) for s in systems])) or 1.0
        for k, s in enumerate(sorted(systems, key=lambda s: s.seed)):
            off = 4 * scale * k
            col = f"C{k % 10}" if s.ok else "0.6"
            ax.plot(s.strain, s.shear_stress + off, color=col, lw=0.8)
            ax.axhline(off, color=col, lw=0.3, ls=":")
            evs = np.flatnonzero((-s.dpe > thr) & (s.shear_stress[:-1] >= 0))
            ax.plot(s.strain[evs], s.shear_stress[evs] + off, "o", ms=3, color=col, mfc="none")
            if s.event_frame >= 0:
                t = s.event_frame
                ax.plot(s.strain[t], s.shear_stress[t] + off, "*", ms=9, color=col, mec="k", mew=0.5)
            ax.annotate(f"{s.seed}", (s.strain[-1], s.shear_stress[-1] + off), fontsize=6, xytext=(2, 0),
                        textcoords="offset points", va="center")
            marks = {int(t): "event" for t in evs}
            if s.event_frame >= 0:
                marks[int(s.event_frame)] = "selected"
            crow += [{"seed": s.seed, "status": s.status, "offset": off, "frame": f, "strain": float(s.strain[f]),
                      "shear_stress": float(s.shear_stress[f]), "event": marks.get(f, "")}
                     for f in range(len(s.strain))]
        ax.plot([], [], "o", color="k", mfc="none", ms=3, label=f"PE drop > {thr:.2g} at $\\sigma_{{xy}}\\geq 0$")
        ax.plot([], [], "*", color="k", ms=8, label="selected event")
        ax.legend(fontsize=7, loc="upper left")
        ax.set_title(f"Figure S1: stress-strain curves of {len(systems)} systems (offset {4 * scale:.2g} each)",
                     fontsize=9)
        _sci_x(ax)
    ax.set_xlabel(r"strain $\gamma$ [1]")
    ax.set_ylabel(r"$\sigma_{xy}$ + offset " + UNIT_STRESS)
    _csv(out_dir, name, "a_stress_strain", crow, ccols)
    # (b) initial shear stress
    rows = [{"seed": s.seed, "status": s.status, "initial_shear_stress": float(s.shear_stress[0])} for s in systems]
    _csv(out_dir, name, "b_initial_stress", rows, ["seed", "status", "initial_shear_stress"])
    hcols = ["bin_lo", "bin_hi", "count_analysed", "count_skipped"]
    if not systems:
        _no_data(bx, "no systems")
        _csv(out_dir, name, "b_histogram", [], hcols)
    else:
        v = np.array([r["initial_shear_stress"] for r in rows])
        okm = np.array([s.ok for s in systems])
        bins = _hist_bins(v)
        c_ok, _ = np.histogram(v[okm], bins)
        c_sk, _ = np.histogram(v[~okm], bins)
        bx.stairs(c_ok + c_sk, bins, fill=True, color="0.75", label=f"skipped ({(~okm).sum()})")
        bx.stairs(c_ok, bins, fill=True, color="C0", label=f"analysed ({okm.sum()})")
        bx.axvline(0, color="k", lw=0.8, ls="--")
        bx.legend(fontsize=8)
        bx.set_title(f"initial shear stress ({int((v < 0).sum())} of {len(v)} negative)", fontsize=9)
        _csv(out_dir, name, "b_histogram", [{"bin_lo": bins[k], "bin_hi": bins[k + 1], "count_analysed": int(c_ok[k]),
                                             "count_skipped": int(c_sk[k])} for k in range(len(c_ok))], hcols)
    bx.set_xlabel(r"$\sigma_{xy}(\gamma=0)$ " + UNIT_STRESS)
    bx.set_ylabel("number of systems [1]")
    bx.yaxis.set_major_locator(MaxNLocator(integer=True))
    _save(fig, out_dir, name)


def figS2(summary, cfg, shear_paths, out_dir, cache):
    name = "figS2"
    systems = summary.get("systems", [])
    thr = float(cfg.get("analysis", {}).get("event_threshold", 1.1e-5))
    fig, ax = plt.subplots(figsize=(6.5, 5))
    fig.subplots_adjust(left=0.13, right=0.97, bottom=0.11, top=0.92)
    _panel(ax, "a")
    rows = []
    for s in systems:
        for t in range(len(s.dpe)):
            rows.append({"seed": s.seed, "frame": t, "strain": s.strain[t], "dpe": s.dpe[t],
                         "abs_dpe": abs(s.dpe[t]), "d2min_mean": s.d2min_mean[t], "drop": int(s.dpe[t] < 0),
                         "significant": int(-s.dpe[t] > thr), "selected_event": int(s.ok and t == s.event_frame)})
    _csv(out_dir, name, "a_d2min_vs_dpe", rows, ["seed", "frame", "strain", "dpe", "abs_dpe", "d2min_mean", "drop",
                                                  "significant", "selected_event"])
    if not rows:
        _no_data(ax, "no systems")
    else:
        x = np.array([r["abs_dpe"] for r in rows], dtype=float)
        y = np.array([r["d2min_mean"] for r in rows], dtype=float)
        drop = np.array([r["drop"] for r in rows], dtype=bool)
        sel = np.array([r["selected_event"] for r in rows], dtype=bool)
        good = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
        ax.scatter(x[good & ~drop], y[good & ~drop], s=6, facecolors="none", edgecolors="0.6", lw=0.5,
                   label=r"$\Delta$PE > 0 (rise)")
        ax.scatter(x[good & drop], y[good & drop], s=6, color="C0", alpha=0.7, lw=0, label=r"$\Delta$PE < 0 (drop)")
        if (good & sel).any():
            ax.scatter(x[good & sel], y[good & sel], s=60, marker="*", color="C3", label="selected events", zorder=3)
        ax.axvline(thr, color="k", ls="--", lw=0.8, label=f"threshold {thr:.2g} " + r"$\varepsilon$")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.legend(fontsize=7, loc="upper left")
        ax.set_title(f"Figure S2: all {good.sum()} frame pairs of {len(systems)} systems", fontsize=9)
    ax.set_xlabel(r"$|\Delta\mathrm{PE}(t,t+1)|$ " + UNIT_ENERGY)
    ax.set_ylabel(r"$\langle D^2_{\min}\rangle(t,t+1)$ " + UNIT_D2)
    _save(fig, out_dir, name)


def figS3(summary, cfg, shear_paths, out_dir, cache):
    name = "figS3"
    ok = _ok(summary)
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.13, top=0.9)
    _panel(ax, "a")
    rows = [{"seed": s.seed, "spearman": s.data.get("spearman", np.nan)} for s in ok]
    _csv(out_dir, name, "a_spearman", rows, ["seed", "spearman"])
    hcols = ["bin_lo", "bin_hi", "count"]
    rho = np.array([r["spearman"] for r in rows], dtype=float)
    rho = rho[np.isfinite(rho)]
    if not len(rho):
        _no_data(ax)
        _csv(out_dir, name, "a_histogram", [], hcols)
    else:
        bins = _hist_bins(rho, -1.0, 1.0)
        cnt, _ = np.histogram(rho, bins)
        ax.stairs(cnt, bins, fill=True, color="C2", alpha=0.7)
        with warnings.catch_warnings():  # n = 1: SEM undefined (NaN) on purpose
            warnings.simplefilter("ignore", RuntimeWarning)
            m, e, n = mean_sem(rho)
        ax.axvline(float(m), color="k", ls="--", lw=0.8, label=f"mean {float(m):.3f} (n = {int(n)})")
        ax.legend(fontsize=8)
        _csv(out_dir, name, "a_histogram", [{"bin_lo": bins[k], "bin_hi": bins[k + 1], "count": int(cnt[k])}
                                            for k in range(len(cnt))], hcols)
    frac = cfg.get("analysis", {}).get("spearman_top_fraction", 0.05)
    ax.set_title(f"Figure S3: Spearman correlation of $|e_{{i,C}}|^2$ and $D^2_{{\\min}}$ "
                 f"(top {100 * frac:g} % by $D^2_{{\\min}}$)", fontsize=9)
    ax.set_xlabel(r"Spearman $\rho$ [1]")
    ax.set_ylabel("number of systems [1]")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlim(-1.05, 1.05)
    _save(fig, out_dir, name)


# ---------------------------------------------------------------------------


BUILDERS = {"fig1": fig1, "fig2": fig2, "fig3": fig3, "fig4": fig4, "figS1": figS1, "figS2": figS2,
            "figS3": figS3, "figS4": figS4}


def _placeholder(out_dir, name, msg):
    fig, ax = plt.subplots(figsize=(6, 3))
    _no_data(ax, f"{name} could not be drawn:\n{msg}")
    _save(fig, out_dir, name)


def make_all(summary, cfg, shear_paths, out_dir, strict: bool = False) -> list[str]:
    """Draw every figure of :data:`FIGURES` into ``out_dir`` (PNG, PDF, per-panel CSVs).

    Parameters
    ----------
    summary : dict
        :func:`jampy.pipeline.ensemble.summarise` output ("systems", "stats", "ranks", "t_opt").
    cfg : dict
        Validated configuration (``analysis`` section used).
    shear_paths : dict[int, path]
        seed -> shear.nc, for the snapshot panels (missing seeds give a text panel).
    out_dir : path
    strict : bool
        Re-raise a failing figure builder instead of drawing a placeholder.

    Returns
    -------
    list of str
        The figure names written (always all of :data:`FIGURES`).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    shear_paths = {int(k): v for k, v in (shear_paths or {}).items()}
    errors = []
    cache = {}
    with plt.rc_context({"font.size": 9, "axes.titlesize": 9, "pdf.compression": 6}):
        for name in FIGURES:
            try:
                BUILDERS[name](summary, cfg, shear_paths, out_dir, cache)
            except Exception as exc:  # a bug: keep the other figures and the report
                plt.close("all")
                if strict:
                    raise
                print(f"jampy.report.figures: {name} failed:\n{traceback.format_exc()}", file=sys.stderr, flush=True)
                errors.append(f"{name}: {type(exc).__name__}: {exc}")
                _placeholder(out_dir, name, f"{type(exc).__name__}: {exc}")
    err = out_dir / ERRORS_FILE
    if errors:
        err.write_text("\n".join(errors) + "\n")
    elif err.exists():
        err.unlink()
    return list(FIGURES)
