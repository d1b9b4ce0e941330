"""Per-system analysis of an AQS trajectory (method.md sections 4-6).

:func:`analyse_system` runs the whole
per-system chain on ``shear.nc`` and writes ``analysis.nc`` (layout in
docs/outputs.md), from which every figure is re-plotted without
re-diagonalising.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import scipy.stats

from jampy.io import analysis_nc
from jampy.log import as_logger, eta_text
from jampy.io.analysis_nc import DEFINITIONS  # noqa: F401  (re-exported: the definition names)
from jampy.io.shear_nc import ShearTrajectory
from jampy.physics import controllability as ctl
from jampy.physics import modes
from jampy.physics.d2min import d2min
from jampy.pipeline import events as ev
from jampy.pipeline.frame import analyse_frame, lowest_omega2


def analyse_system(nc_path, cfg: dict, out_path, log=None, label: str = "") -> dict:
    """Per-system analysis of ``shear.nc``; writes ``analysis.nc``; returns a summary dict.

    Steps: per-frame series and <D2min>(t, t+1); the lowest eigenfrequencies
    of every ``spectrum_stride``-th frame; event selection; critical mode and
    D2min over the event; the window snapshots with vibrality, c_i(T) and
    normalised ranks of the rearrangers; Spearman correlation; the spectrum
    and mean |e_omega|^2 of extreme-controllability particles at frame t.
    Systems with no qualifying event or too few window snapshots get
    ``status`` != "ok" and only the series.
    """
    a = cfg["analysis"]
    progress = as_logger(log, label or Path(nc_path).parent.name).info
    T = np.arange(1, a["T_max"] + 1, dtype=float)
    T_rep = np.asarray(a["T_report"], dtype=int)
    tr = ShearTrajectory(nc_path)
    try:
        diam = tr.diameters
        n = len(diam)
        nf = tr.n_frames
        strain = tr.series("strain")
        sigma = tr.series("shear_stress")
        pe = tr.series("potential_energy")
        converged = tr.series("converged").astype(bool) if "converged" in tr.variables else np.ones(nf, bool)
        frames = [tr.frame(k) for k in range(nf)]
        attrs = tr.attrs()
    finally:
        tr.close()
    progress(f"{nf} frames of N = {n}")

    # <D2min>(t, t+1) over all frames
    d2m_mean = np.full(nf - 1, np.nan)
    for t in range(nf - 1):
        d = d2min(frames[t][0], frames[t + 1][0], frames[t][1], frames[t + 1][1], cutoff=a["d2min_cutoff"])
        d2m_mean[t] = np.nanmean(d)
    progress("<D2min>(t, t+1) done")

    dpe = ev.energy_changes(pe)
    # frames FIRE did not converge (kept with fire.on_unconverged: flag) are never an event or a snapshot
    t_ev = ev.select_event(pe, sigma, valid=converged)
    sig_events = ev.significant_events(pe, a["event_threshold"])
    spectrum_frames = set(range(0, nf, a["spectrum_stride"]))
    if t_ev is not None:
        spectrum_frames |= {t_ev, t_ev + 1}
    spectrum_frames = sorted(spectrum_frames)
    low = np.full((nf, a["n_lowest"]), np.nan)
    t0 = time.perf_counter()
    for j, k in enumerate(spectrum_frames):
        low[k] = lowest_omega2(frames[k][0], diam, frames[k][1], a["n_lowest"], a["spectrum_method"],
                               a["min_contacts"])
        if (j + 1) % max(1, len(spectrum_frames) // 10) == 0:
            progress(f"lowest eigenfrequencies {j + 1}/{len(spectrum_frames)} frames "
                     f"({time.perf_counter() - t0:.1f} s; {eta_text(j + 1, len(spectrum_frames), time.perf_counter() - t0)})")

    summary = {"seed": int(attrs.get("seed", -1)), "status": "ok", "reason": "", "event_frame": -1,
               "n_unconverged_frames": int((~converged).sum()),
               "compression_unconverged_steps": int(attrs.get("compression_unconverged_steps", 0))}
    if summary["n_unconverged_frames"]:
        progress(f"{summary['n_unconverged_frames']} shear frames did not meet the FIRE criteria "
                 "(excluded from events and window)")
    result = {}
    qual_events = ev.significant_events(pe, a["event_threshold"], shear_stress=sigma)
    summary["n_events_qualifying"] = len(qual_events)
    summary["first_event_strain"] = float(strain[qual_events[0]]) if len(qual_events) else float("nan")
    if t_ev is None:
        summary.update(status="skipped", reason="no PE drop with sigma_xy(t) >= 0")
    else:
        window = ev.window_frames(t_ev, strain, a["window"], a["window_stride"])
        window = window[converged[window]]
        if a["require_significant_event"] and -dpe[t_ev] <= a["event_threshold"]:
            summary.update(status="skipped",
                           reason=f"largest PE drop with sigma_xy(t) >= 0 is {-dpe[t_ev]:.3g} <= event_threshold "
                                  "(analysis.require_significant_event: true)")
        elif len(window) < a["min_window_snapshots"]:
            summary.update(status="skipped",
                           reason=f"only {len(window)} window snapshots (< {a['min_window_snapshots']})")
        summary["event_frame"] = int(t_ev)
    if summary["status"] == "ok":
        result = _event_analysis(frames, diam, t_ev, window, strain, T, T_rep, a, progress)
        summary["omega_c"] = result["omega_c"]
        summary["omega2_c"] = result["omega2_c"]
        summary["spearman"] = result["spearman"]
        for k in ("critical_overlap", "max_overlap_mode", "d2min_top_rattler", "n_unstable_excluded"):
            summary[k] = result[k]
        summary["strain_to_previous_event"] = ev.strain_to_previous_event(t_ev, sig_events, strain)
        summary["t_opt_ties"] = a["t_opt_ties"]
    series = {"strain": strain, "shear_stress": sigma, "potential_energy": pe, "dpe": dpe, "d2min_mean": d2m_mean,
              "lowest_omega2": low, "event_frames": sig_events, "event_dpe": dpe[sig_events],
              "event_dstrain": ev.strain_since_previous(sig_events, strain)}
    event = None
    if summary["status"] == "ok":
        event = {**result, "T": T, "T_report": T_rep, "rattler_event": result["rattlers_event"].astype(np.int8),
                 "rank_c": result["rank_c"]}
    analysis_nc.write(out_path, summary={**summary, "n_atoms": n}, series=series, event=event, provenance=attrs)
    progress(f"wrote {out_path} (status {summary['status']}{': ' + summary['reason'] if summary['reason'] else ''})")
    return summary


def critical_mode_overlaps(fa, pos_t, pos_t1, box_t, box_t1, k: int) -> np.ndarray:
    """Overlap |e_k . u| / |u| of the k lowest non-trivial modes at t with the non-affine displacement u.

    u is the displacement t -> t+1 of the non-rattlers (minimum image in the sheared box of
    frame t+1) minus the affine shear ``dgamma * y_i`` along x and minus its mean (a uniform
    translation, which lies in the trivial modes). Entry 0 is the critical mode (the lowest
    non-trivial one); the mode that actually moves is the argmax.
    """
    d = box_t1.minimum_image(pos_t1 - pos_t)
    dgamma = box_t1.strain - box_t.strain
    u = d[fa.kept].copy()
    u[:, 0] -= dgamma * pos_t[fa.kept, 1]
    u -= u.mean(axis=0)
    flat = u.reshape(-1)
    norm = np.linalg.norm(flat)
    cls = modes.classify_modes(fa.omega2, fa.evecs, warn=False)
    cand = np.flatnonzero(cls.nontrivial)
    idx = cand[np.argsort(fa.omega2[cand], kind="stable")][:k]
    out = np.full(k, np.nan)
    if norm > 0 and len(idx):
        out[: len(idx)] = np.abs(fa.evecs[:, idx].T @ flat) / norm
    return out


def _event_analysis(frames, diam, t_ev, window, strain, T, T_rep, a, progress):
    n = len(diam)
    k_r = a["n_rearrangers"]
    pos_t, box_t = frames[t_ev]
    pos_t1, box_t1 = frames[t_ev + 1]
    fa = analyse_frame(pos_t, diam, box_t, T, a["min_contacts"])
    jc, w2c, ec = modes.lowest_nontrivial(fa.omega2, fa.evecs, warn=False)
    part = np.zeros(n)
    part[fa.kept] = modes.participation(ec[:, None])[:, 0]
    d2_ev = d2min(pos_t, pos_t1, box_t, box_t1, cutoff=a["d2min_cutoff"])
    # rearrangers by D2min are chosen among the non-rattlers of frame t: a rattler has no c_i or v_i,
    # so it would drop out of the rank averages and make the averaged set change with dgamma
    rat = fa.rattlers
    top_all = ev.top_k(d2_ev, 1)
    d2min_top_rattler = bool(len(top_all) and rat[top_all[0]])
    rearr = np.vstack([
        ev.top_k(part, k_r),
        ev.top_k(d2_ev, k_r, exclude=rat),
    ])
    overlaps = critical_mode_overlaps(fa, pos_t, pos_t1, box_t, box_t1, a["overlap_modes"])
    # Spearman correlation over the top fraction of non-rattler particles by D2min
    finite = np.flatnonzero(np.isfinite(d2_ev) & ~rat)
    n_top = max(3, int(round(a["spearman_top_fraction"] * len(finite))))
    top = finite[np.argsort(-d2_ev[finite])[:n_top]]
    rho = float(scipy.stats.spearmanr(part[top], d2_ev[top]).statistic)
    # participation spectrum of the extreme-controllability particles at frame t
    P = modes.participation(fa.evecs)  # (n_kept, modes)
    ext = np.full((len(T_rep), 2, len(fa.omega2)), np.nan)
    for q, tq in enumerate(T_rep):
        ck = fa.c[fa.kept, tq - 1]
        order = np.argsort(-ck)
        ext[q, 0] = P[order[: a["n_extreme"]]].mean(axis=0)
        ext[q, 1] = P[order[-a["n_extreme"]:]].mean(axis=0)
    ns = len(window)
    rank_c = np.full((2, k_r, ns, len(T)), np.nan)
    rank_v = np.full((2, k_r, ns), np.nan)
    c_rep = np.full((ns, len(T_rep), n), np.nan)
    vib = np.full((ns, n), np.nan)
    n_rat = np.zeros(ns, dtype=int)
    n_unst = np.zeros(ns, dtype=int)
    t0 = time.perf_counter()
    for s, f in enumerate(window):
        fr = fa if f == t_ev else analyse_frame(frames[f][0], diam, frames[f][1], T, a["min_contacts"])
        rc = ctl.normalised_rank(fr.c, axis=0)  # (n, T), NaN for rattlers
        rv = ctl.normalised_rank(fr.vibrality)
        for d in range(2):
            idx = rearr[d]
            rank_c[d, : len(idx), s] = rc[idx]
            rank_v[d, : len(idx), s] = rv[idx]
        c_rep[s] = fr.c[:, T_rep - 1].T
        vib[s] = fr.vibrality
        n_rat[s] = fr.rattlers.sum()
        n_unst[s] = fr.n_unstable
        if (s + 1) % max(1, ns // 10) == 0:
            progress(f"window snapshot {s + 1}/{ns} ({time.perf_counter() - t0:.1f} s; "
                     f"{eta_text(s + 1, ns, time.perf_counter() - t0)})")
    n_excl = 0
    if a["exclude_unstable"]:
        bad = n_unst > 0
        n_excl = int(bad.sum())
        rank_c[:, :, bad] = np.nan
        rank_v[:, :, bad] = np.nan
    by_rule = [ev.optimal_horizon(rank_c, T, ties=rule) for rule in ev.TIE_RULES]  # r_opt, tied: rule-free
    t_opt_rules = np.stack([o[0] for o in by_rule])
    _, r_opt, tied = by_rule[0]
    t_opt = t_opt_rules[ev.TIE_RULES.index(a["t_opt_ties"])]
    return {
        "t_opt_tied": tied,
        "t_opt_rules": t_opt_rules,
        "n_unstable_excluded": n_excl,
        "d2min_top_rattler": d2min_top_rattler,
        "mode_overlap": overlaps,
        "critical_overlap": float(overlaps[0]),
        "max_overlap_mode": int(np.nanargmax(overlaps)) if np.isfinite(overlaps).any() else -1,
        "omega_c": float(np.sqrt(max(w2c, 0.0))),
        "omega2_c": float(w2c),
        "participation": part,
        "rattlers_event": fa.rattlers,
        "d2min_event": d2_ev,
        "rearrangers": rearr,
        "spearman": rho,
        "omega2_event": fa.omega2,
        "extreme_participation": ext,
        "snapshot_frame": window,
        "snapshot_dgamma": strain[t_ev] - strain[window],
        "rank_c": rank_c,
        "rank_v": rank_v,
        "t_opt": t_opt,
        "rank_c_opt": r_opt,
        "c_report": c_rep,
        "vibrality": vib,
        "n_rattlers": n_rat,
        "n_unstable": n_unst,
    }
