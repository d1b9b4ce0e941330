"""Figure 1: one system through its selected event, and snapshots of the best and worst Spearman systems.

(a) sigma_xy, (b) PE, (c) <D2min>(t, t+1) (at gamma_t), (d) the lowest eigenfrequencies versus strain,
the event marked; (e) a zoom on sigma_xy and PE around the event; (f, g) the best-Spearman system at
frame t coloured by critical-mode participation and by D2min, (h, i) the same for the worst-Spearman
system. With one analysed system (or no finite Spearman) best and worst are the same system: one row
of snapshots, and the panel below it says so. Double column (:data:`style.DOUBLE_COLUMN_IN`): the
series (a-d) on the left, the zoom (e) and the snapshots on the right; seeds, Spearman values and
frames are the caption's (:func:`caption_facts`).
"""

from __future__ import annotations

import numpy as np

from jampy.config import settings
from jampy.report.figs import select, snapshot, style

NAME = "fig1"
SERIES_COLUMNS = ["seed", "frame", "strain"]
ZOOM_HALF_WIDTH = 8  # frames either side of the event in panel (e)
WIDTH, HEIGHT = style.DOUBLE_COLUMN_IN, 5.0


# --- data -------------------------------------------------------------------


def series_data(system):
    """Plain arrays of the strain series of one system (omega = sqrt(omega^2), NaN where negative)."""
    low = np.asarray(system.lowest_omega2, dtype=float)
    with np.errstate(invalid="ignore"):
        om = np.where(low >= 0, np.sqrt(np.where(low >= 0, low, 0.0)), np.nan)
    ev = int(system.event_frame) if system.ok else -1
    return {"seed": system.seed, "strain": np.asarray(system.strain, dtype=float),
            "shear_stress": np.asarray(system.shear_stress, dtype=float),
            "potential_energy": np.asarray(system.potential_energy, dtype=float),
            "d2min_mean": np.asarray(system.d2min_mean, dtype=float), "omega2": low, "omega": om,
            "event_frame": ev}


def zoom_frames(d, half_width=ZOOM_HALF_WIDTH):
    """The frames of the zoom panel: the event (t, t+1) and ``half_width`` frames either side."""
    t, nf = d["event_frame"], len(d["strain"])
    if t < 0:
        return np.zeros(0, dtype=int)
    return np.arange(max(0, t - half_width), min(nf, t + 2 + half_width))


# --- panels -----------------------------------------------------------------


def _event_span(ax, d):
    t, g = d["event_frame"], d["strain"]
    if t >= 0 and t + 1 < len(g):
        ax.axvspan(g[t], g[t + 1], color="C3", alpha=0.25, lw=0)
        ax.axvline(g[t], color="C3", ls="--", lw=0.8)


def _series_rows(d, col, values):
    return [{"seed": d["seed"], "frame": k, "strain": d["strain"][k], col: values[k]} for k in range(len(values))]


def panel_shear_stress(ax, d):
    ax.plot(d["strain"], d["shear_stress"], "-", lw=1, color="C0")
    ax.axhline(0, color="0.6", lw=0.6)
    ax.set_ylabel(r"$\sigma_{xy}$ " + style.UNIT_STRESS)
    _event_span(ax, d)
    return _series_rows(d, "shear_stress", d["shear_stress"])


def panel_potential_energy(ax, d):
    ax.plot(d["strain"], d["potential_energy"], "-", lw=1, color="C1")
    ax.set_ylabel(r"PE " + style.UNIT_ENERGY)
    _event_span(ax, d)
    return _series_rows(d, "potential_energy", d["potential_energy"])


def panel_d2min_mean(ax, d):
    v = d["d2min_mean"]
    g = d["strain"][: len(v)]
    pos = np.isfinite(v) & (v > 0)
    ax.plot(g[pos], v[pos], "-", lw=1, color="C2")
    ax.set_yscale("log")
    ax.set_ylabel(r"$\langle D^2_{\min}\rangle(t,t+1)$ " + style.UNIT_D2)
    _event_span(ax, d)
    return _series_rows(d, "d2min_mean", v)


def panel_frequencies(ax, d):
    """Lowest eigenfrequencies; the legend sits outside the axes, to the right."""
    g, om, low = d["strain"], d["omega"], d["omega2"]
    rows = []
    for j in range(low.shape[1]):
        m = np.isfinite(om[:, j]) & (om[:, j] > 0)
        ax.plot(g[m], om[m, j], "-", lw=0.9, color=f"C{j % 10}", label=rf"$\omega_{j + 1}$")
        rows += [{"seed": d["seed"], "frame": k, "strain": g[k], "mode": j + 1, "omega2": low[k, j],
                  "omega": om[k, j], "negative": int(bool(low[k, j] < 0))} for k in range(len(g))]
    ax.set_yscale("log")
    neg = np.flatnonzero(np.any(low < 0, axis=1))
    if len(neg):
        ax.plot(g[neg], np.full(len(neg), 0.03), "v", color="red", ms=4, transform=ax.get_xaxis_transform(),
                label=r"$\omega^2<0$")
    ax.set_ylabel(r"lowest $\omega$ " + style.UNIT_OMEGA)
    ax.set_xlabel(r"strain $\gamma$ [1]")
    style.sci_x(ax)
    _event_span(ax, d)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    return rows


def panel_zoom(ax, d, frames):
    """sigma_xy (left axis) and PE (right axis) on the frames around the event."""
    if not len(frames):
        style.no_data(ax, f"seed {d['seed']}: no selected event")
        return []
    g = d["strain"][frames]
    s, p = d["shear_stress"][frames], d["potential_energy"][frames]
    ax.plot(g, s, "o-", ms=3, lw=1, color="C0", label=r"$\sigma_{xy}$")
    ax.set_ylabel(r"$\sigma_{xy}$ " + style.UNIT_STRESS, color="C0")
    ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3), useMathText=True)
    bx = ax.twinx()
    bx.plot(g, p, "s--", ms=3, lw=1, color="C1", label="PE")
    bx.set_ylabel(r"PE " + style.UNIT_ENERGY, color="C1")
    bx.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3), useMathText=True)
    _event_span(ax, d)
    ax.set_xlabel(r"strain $\gamma$ [1]")
    style.sci_x(ax)
    # no legend to cover the curves: the axis labels carry the colours, the caption the markers and frames
    return [{"seed": d["seed"], "frame": int(k), "strain": d["strain"][k], "shear_stress": d["shear_stress"][k],
             "potential_energy": d["potential_energy"][k]} for k in frames]


# --- figure -----------------------------------------------------------------

SNAPSHOTS = [  # (slug part, key in system.data, what, colour-bar label, log, cmap, definition index)
    ("participation", "participation", "critical-mode participation", r"$|e_{i,C}|^2$ [1]", False, style.CMAP_SEQ, 0),
    ("d2min", "d2min_event", r"$D^2_{\min}(t,t+1)$", r"$D^2_{\min}$ " + style.UNIT_D2, True, style.CMAP_SEQ, 1),
]


def caption_facts(summary):
    """What the caption of figure 1 says about the data shown: the series' system, zoom frames, snapshot rows.

    Returns a dict: ``series`` (the system of panels a-e or None), ``zoom`` (its zoom frames), ``rows``
    (``[(which, system), ...]`` of the snapshot rows, which = "best" / "worst"), ``same`` (best is worst).
    """
    best, worst = select.best_worst(summary)
    systems = summary.get("systems", [])
    shown = best if best is not None else (systems[0] if systems else None)
    same = best is not None and best is worst
    rows = [("best", best)] if same or best is None else [("best", best), ("worst", worst)]
    if best is None:
        rows = [("best", None), ("worst", None)]
    zoom = zoom_frames(series_data(shown)) if shown is not None else np.zeros(0, dtype=int)
    return {"series": shown, "zoom": zoom, "rows": rows, "same": same}


def shown_text(summary):
    """The data-dependent sentences of figure 1's caption: the systems shown, the frames of the zoom and snapshots."""
    f = caption_facts(summary)
    shown, zoom = f["series"], f["zoom"]
    if shown is None:
        return f"No systems, so every panel says so (\"no systems\", \"{style.NO_EVENT}\")."
    best = f["rows"][0][1]
    if best is None:
        why = f" (not analysed: {shown.reason})" if shown.reason else ""
        return (f"No system has a selected event, so the event-dependent panels say \"{style.NO_EVENT}\". "
                f"Panels (a)-(e) show the series of seed {shown.seed}{why} instead.")
    t = shown.event_frame
    highest = "" if f["same"] else ", the highest of the analysed systems"
    out = (f"Shown in (a)-(e): seed {shown.seed} (Spearman rho = {style.num(shown.event.spearman, 3)}{highest}), "
           f"its selected event at frames t = {t}, t+1 (gamma_t = {style.num(shown.strain[t])}); the zoom (e) covers "
           f"frames {zoom[0]}..{zoom[-1]} (sigma_xy: circles, PE: squares). ")
    if f["same"]:
        n_ok = len(select.ok_systems(summary))
        why = "only one system was analysed" if n_ok == 1 else "no analysed system has a finite Spearman correlation"
        return out + (f"Snapshots (f, g): seed {best.seed} at frame t = {best.event_frame}; {why}, so the best and "
                      "worst Spearman systems are the same and only one row of snapshots (f, g) is drawn.")
    worst = f["rows"][1][1]
    return out + (f"Snapshots (f, g): seed {best.seed} (best Spearman) at frame t = {best.event_frame}; (h, i): "
                  f"seed {worst.seed} (the lowest, rho = {style.num(worst.event.spearman, 3)}) at frame t = "
                  f"{worst.event_frame}.")


def caption_values(summary, cfg):
    """The slots of figure 1's caption (captions/fig1.rst)."""
    a = settings(cfg).analysis
    return {"n_lowest": a.n_lowest, "n_rearrangers": a.n_rearrangers, "shown": shown_text(summary)}


#: the smallest disk of a snapshot panel spans at least this many points (at 300 dpi about 8 pixels), so that
#: every disk of a large packing is seen: the panels go into a full-width 2 x 2 grid below the series when
#: the right column would give them less (N >~ 1000)
DISK_MIN_PT = 2.0
#: the right column's snapshot panels: about 1.15 in wide (7 in figure, two panels with colour bars)
RIGHT_PANEL_IN = 1.15
#: what a snapshot panel needs beyond its square (title, axis labels, colour bar), vertically (inches)
SNAPSHOT_MARGIN_IN = 0.65


def snapshot_side_in(n: int) -> float:
    """The side (inches) of a snapshot panel in which the small disk (diameter 1) of a packing of ``n`` disks spans
    :data:`DISK_MIN_PT`: the box side is about 1.05 sqrt(n) small diameters (bidisperse 1 : 1.4 at phi ~ 0.84)."""
    return DISK_MIN_PT * 1.05 * float(np.sqrt(n)) / 72.0


def layout(n: int):
    """The figure and its grid for ``n`` disks: ``(fig, series, zoom, snap)``, ``series`` the four series rows,
    ``zoom`` panel (e)'s cell and ``snap(i, j)`` snapshot row i, column j (``j`` None: the whole row).

    Small packings: the snapshots under the zoom in the right column (:data:`HEIGHT` tall). Where that column's
    panels are narrower than :func:`snapshot_side_in`, a 2 x 2 grid of snapshots spans the full width below.
    """
    side = snapshot_side_in(n)
    if side <= RIGHT_PANEL_IN:
        fig = style.figure(WIDTH, HEIGHT)
        outer = fig.add_gridspec(1, 2, width_ratios=[1, 1.05])
        right = outer[1].subgridspec(3, 2, height_ratios=[1.1, 1, 1])
        return (fig, outer[0].subgridspec(4, 1), right[0, :],
                lambda i, j: right[1 + i, :] if j is None else right[1 + i, j])
    row = min(side, WIDTH / 2 - 0.9) + SNAPSHOT_MARGIN_IN  # two panels a row, each with its colour bar
    fig = style.figure(WIDTH, HEIGHT + 2 * row)
    outer = fig.add_gridspec(2, 1, height_ratios=[HEIGHT, 2 * row])
    top = outer[0].subgridspec(1, 2, width_ratios=[1, 1.05])
    snaps = outer[1].subgridspec(2, 2)
    return fig, top[0].subgridspec(4, 1), top[1], lambda i, j: snaps[i, :] if j is None else snaps[i, j]


@style.styled
def build(summary, cfg, shear_paths, out_dir, cache):
    name = NAME
    facts = caption_facts(summary)
    shown, rows_snap, same = facts["series"], facts["rows"], facts["same"]
    best = rows_snap[0][1]
    fig, series, zoom_spec, snap_spec = layout(cfg["system"]["n_particles"])
    axs = [fig.add_subplot(series[0])]
    for k in range(1, 4):
        axs.append(fig.add_subplot(series[k], sharex=axs[0]))
    zax = fig.add_subplot(zoom_spec)
    panels = [("a_shear_stress", "shear_stress", panel_shear_stress),
              ("b_potential_energy", "potential_energy", panel_potential_energy),
              ("c_d2min_mean", "d2min_mean", panel_d2min_mean),
              ("d_frequencies", None, panel_frequencies)]
    freq_cols = [*SERIES_COLUMNS, "mode", "omega2", "omega", "negative"]
    zoom_cols = [*SERIES_COLUMNS, "shear_stress", "potential_energy"]
    if shown is None:
        for (slug, col, _), ax in zip(panels, axs):
            style.letter(ax, slug[0])
            style.no_data(ax, "no systems")
            style.panel_csv(out_dir, name, slug, [], freq_cols if col is None else [*SERIES_COLUMNS, col])
        style.letter(zax, "e")
        style.no_data(zax, "no systems")
        style.panel_csv(out_dir, name, "e_zoom", [], zoom_cols)
    else:
        d = series_data(shown)
        for (slug, col, fn), ax in zip(panels, axs):
            style.letter(ax, slug[0])
            rows = fn(ax, d)
            style.panel_csv(out_dir, name, slug, rows, freq_cols if col is None else [*SERIES_COLUMNS, col])
        if shown.ok:
            axs[0].text(d["strain"][d["event_frame"]], 1.0, " event", color="C3", va="top",
                        transform=axs[0].get_xaxis_transform())
        else:
            axs[0].text(0.5, 0.9, style.NO_EVENT, ha="center", va="top", transform=axs[0].transAxes, color="0.3",
                        bbox={"facecolor": "white", "edgecolor": "0.7", "alpha": 0.9})
        for ax in axs[:3]:
            ax.tick_params(labelbottom=False)
        style.letter(zax, "e")
        style.panel_csv(out_dir, name, "e_zoom", panel_zoom(zax, d, facts["zoom"]), zoom_cols)
    if len(rows_snap) == 1:  # one system: one row of snapshots, and the second row says why
        tax = fig.add_subplot(snap_spec(1, None))
        tax.axis("off")
        tax.text(0.5, 0.6, f"best and worst Spearman: the same system\n(seed {best.seed}): one row of snapshots",
                 ha="center", va="center", color="0.25", transform=tax.transAxes)
    letters = iter("fghi")
    snaps = np.empty((len(rows_snap), len(SNAPSHOTS)), dtype=object)
    for i, (which, sysm) in enumerate(rows_snap):
        for j, (part, key, _, label, log, cmap, dfn) in enumerate(SNAPSHOTS):
            ax = snaps[i, j] = fig.add_subplot(snap_spec(i, j))
            lt = next(letters)
            slug = f"snapshot_{which}_{part}"
            if sysm is None:
                snapshot.snapshot(ax, lt, out_dir, name, slug, style.NO_EVENT, key, label=label)
                continue
            title = f"{'best = worst' if same else which}: seed {sysm.seed}"
            data = snapshot.snapshot_data(sysm, sysm.data[key], shear_paths, key, cache)
            snapshot.snapshot(ax, lt, out_dir, name, slug, data, key, label=label, title=title, log=log, cmap=cmap,
                              highlight=sysm.data["rearrangers"][dfn])
    style.outer_labels(snaps)
    style.save(fig, out_dir, name)
