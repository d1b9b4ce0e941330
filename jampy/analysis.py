"""Per-system analysis of an AQS trajectory (method.md sections 4-6).

:func:`analyse_frame` is one frame end to end (rattlers, dynamical matrix,
full spectrum, vibrality, c_i(T)); :func:`analyse_system` runs the whole
per-system chain on ``shear.nc`` and writes ``analysis.nc`` (layout in
docs/outputs.md), from which every figure is re-plotted without
re-diagonalising.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import netCDF4
import numpy as np
import scipy.stats

from . import controllability as ctl
from . import events as ev
from . import modes
from .d2min import d2min
from .hessian import dynamical_matrix
from .rattlers import find_rattlers
from .trajectory import ShearTrajectory

DEFINITIONS = ("critical_mode", "d2min")


@dataclass
class FrameAnalysis:
    """Result of :func:`analyse_frame` for one packing (arrays over all N particles).

    ``c`` and ``vibrality`` are NaN for rattlers; ``omega2`` and ``evecs`` are
    the spectrum of the dynamical matrix of the kept (non-rattler) particles.
    """

    rattlers: np.ndarray
    kept: np.ndarray
    omega2: np.ndarray
    evecs: np.ndarray
    c: np.ndarray | None
    vibrality: np.ndarray
    n_unstable: int


def _spread(values_kept, kept, n, fill=np.nan):
    out = np.full((n,) + values_kept.shape[1:], fill, dtype=float)
    out[kept] = values_kept
    return out


def analyse_frame(positions, diameters, box, T=None, min_contacts: int = 3) -> FrameAnalysis:
    """Rattlers, dynamical matrix, full spectrum, vibrality and c_i(T) of one frame.

    Parameters
    ----------
    positions : (N, 2) array
        Positions (length).
    diameters : (N,) array
    box : jampy.box.Box
    T : array_like, optional
        Horizons for c_i(T) (time units); None skips c.
    min_contacts : int
        Rattler criterion (d + 1 = 3 in 2D), applied iteratively.
    """
    n = len(positions)
    rat = find_rattlers(positions, diameters, box, min_contacts=min_contacts)
    kept = np.flatnonzero(~rat)
    D = dynamical_matrix(positions, diameters, box, keep=~rat)
    w2, V = modes.normal_modes(D)
    cls = modes.classify_modes(w2, V, warn=False)
    v = _spread(ctl.vibrality(w2, V, warn=False), kept, n)
    c = None
    if T is not None:
        c = _spread(ctl.average_controllability(w2, V, np.asarray(T, dtype=float), warn=False), kept, n)
    return FrameAnalysis(rat, kept, w2, V, c, v, cls.n_unstable)


def lowest_omega2(positions, diameters, box, k: int, method: str = "sparse", min_contacts: int = 3):
    """The k lowest non-translation eigenvalues omega^2 of a frame (rattlers removed)."""
    rat = find_rattlers(positions, diameters, box, min_contacts=min_contacts)
    D = dynamical_matrix(positions, diameters, box, keep=~rat)
    m = D.shape[0]
    if method == "dense" or m <= 4 * (k + 2) or m <= 400:
        w2, V = modes.normal_modes(D)
    else:
        w2, V = modes.normal_modes(D, method="sparse", k=min(m - 1, k + 2))
    cls = modes.classify_modes(w2, V, warn=False)
    nontriv = np.sort(w2[cls.nontrivial])
    out = np.full(k, np.nan)
    out[: min(k, len(nontriv))] = nontriv[:k]
    return out


class _Progress:
    def __init__(self, label, log):
        self.label, self.log, self.t0 = label, log or sys.stderr, time.perf_counter()

    def __call__(self, msg):
        print(f"[{time.strftime('%H:%M:%S')} +{time.perf_counter() - self.t0:8.1f}s] {self.label}: {msg}",
              file=self.log, flush=True)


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
    progress = _Progress(label or Path(nc_path).parent.name, log)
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
    t_ev = ev.select_event(pe, sigma)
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
                     f"({time.perf_counter() - t0:.1f} s)")

    summary = {"seed": int(attrs.get("seed", -1)), "status": "ok", "reason": "", "event_frame": -1}
    result = {}
    qual_events = ev.significant_events(pe, a["event_threshold"], shear_stress=sigma)
    summary["n_events_qualifying"] = len(qual_events)
    summary["first_event_strain"] = float(strain[qual_events[0]]) if len(qual_events) else float("nan")
    if t_ev is None:
        summary.update(status="skipped", reason="no PE drop with sigma_xy(t) >= 0")
    else:
        window = ev.window_frames(t_ev, strain, a["window"], a["window_stride"])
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
        summary["spearman"] = result["spearman"]
    _write(out_path, attrs, a, strain, sigma, pe, d2m_mean, low, sig_events, dpe, summary, result, T, T_rep, n)
    progress(f"wrote {out_path} (status {summary['status']}{': ' + summary['reason'] if summary['reason'] else ''})")
    return summary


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
    rearr = np.vstack([
        ev.top_k(part, k_r),
        ev.top_k(d2_ev, k_r),
    ])
    # Spearman correlation over the top fraction of particles by D2min
    finite = np.flatnonzero(np.isfinite(d2_ev))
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
            progress(f"window snapshot {s + 1}/{ns} ({time.perf_counter() - t0:.1f} s)")
    t_opt, r_opt = ev.optimal_horizon(rank_c, T)
    return {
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


def _write(out_path, attrs, a, strain, sigma, pe, d2m_mean, low, sig_events, dpe, summary, res, T, T_rep, n):
    out_path = Path(out_path)
    tmp = out_path.with_suffix(".nc.part")
    with netCDF4.Dataset(tmp, "w", format="NETCDF4") as nc:
        nc.program = "jampy analysis"
        for k in ("seed", "config_hash", "config", "jampy_version", "lammps_version"):
            if k in attrs:
                setattr(nc, k, attrs[k])
        nc.status = summary["status"]
        nc.reason = summary["reason"]
        nc.event_frame = int(summary["event_frame"])
        nc.n_events_qualifying = int(summary["n_events_qualifying"])
        nc.first_event_strain = float(summary["first_event_strain"])
        nf = len(strain)
        nc.createDimension("frame", nf)
        nc.createDimension("pair", nf - 1)
        nc.createDimension("lowest", low.shape[1])
        nc.createDimension("atom", n)
        nc.createDimension("event", len(sig_events))

        def var(name, dtype, dims, data, units="1", desc=""):
            v = nc.createVariable(name, dtype, dims, zlib=True, complevel=1)
            v.units = units
            if desc:
                v.description = desc
            v[:] = data
            return v

        var("strain", "f8", ("frame",), strain)
        var("shear_stress", "f8", ("frame",), sigma, "eps/d^2")
        var("potential_energy", "f8", ("frame",), pe, "eps")
        var("dpe", "f8", ("pair",), dpe, "eps", "PE(t+1) - PE(t)")
        var("d2min_mean", "f8", ("pair",), d2m_mean, "d^2", "<D2min>(t, t+1) over particles")
        var("lowest_omega2", "f8", ("frame", "lowest"), low, "eps/(m d^2)",
            "lowest non-translation eigenvalues omega^2 (rattlers removed); NaN where not computed")
        var("event_frames", "i8", ("event",), sig_events, "frame", "t of PE drops > event_threshold")
        var("event_dpe", "f8", ("event",), dpe[sig_events], "eps")
        var("event_dstrain", "f8", ("event",), ev.strain_since_previous(sig_events, strain), "1",
            "strain since the previous non-negligible event (NaN for the first)")
        if summary["status"] == "ok":
            nc.omega_c = res["omega_c"]
            nc.omega2_c = res["omega2_c"]
            nc.spearman = res["spearman"]
            nc.createDimension("definition", 2)
            nc.definitions = " ".join(DEFINITIONS)
            nc.createDimension("rearranger", res["rearrangers"].shape[1])
            nc.createDimension("snapshot", len(res["snapshot_frame"]))
            nc.createDimension("T", len(T))
            nc.createDimension("T_report", len(T_rep))
            nc.createDimension("mode", len(res["omega2_event"]))
            nc.createDimension("group", 2)
            var("T", "f8", ("T",), T, "time")
            var("T_report", "i4", ("T_report",), T_rep, "time")
            var("participation", "f8", ("atom",), res["participation"], "1",
                "|e_i,C|^2 of the critical mode at frame t (0 for rattlers)")
            var("rattler_event", "i1", ("atom",), res["rattlers_event"].astype(np.int8))
            var("d2min_event", "f8", ("atom",), res["d2min_event"], "d^2", "D2min over (t, t+1)")
            var("rearrangers", "i8", ("definition", "rearranger"), res["rearrangers"], "index",
                "0-based particle indices (atom order of shear.nc), top first")
            var("omega2_event", "f8", ("mode",), res["omega2_event"], "eps/(m d^2)", "full spectrum at frame t")
            var("extreme_participation", "f8", ("T_report", "group", "mode"), res["extreme_participation"], "1",
                "mean |e_omega|^2 over the n_extreme highest (group 0) and lowest (group 1) c_i(T) at frame t")
            var("snapshot_frame", "i8", ("snapshot",), res["snapshot_frame"], "frame")
            var("snapshot_dgamma", "f8", ("snapshot",), res["snapshot_dgamma"], "1", "gamma_r - gamma_p")
            var("rank_c", "f4", ("definition", "rearranger", "snapshot", "T"), res["rank_c"], "1",
                "normalised rank of the rearranger by c_i(T) among non-rattlers")
            var("rank_v", "f8", ("definition", "rearranger", "snapshot"), res["rank_v"], "1")
            var("t_opt", "f8", ("definition", "rearranger", "snapshot"), res["t_opt"], "time")
            var("rank_c_opt", "f8", ("definition", "rearranger", "snapshot"), res["rank_c_opt"], "1")
            var("c_report", "f8", ("snapshot", "T_report", "atom"), res["c_report"], "time(1+time^2)",
                "c_i(T) at the reported horizons; NaN for rattlers")
            var("vibrality", "f8", ("snapshot", "atom"), res["vibrality"], "m d^2/eps")
            var("n_rattlers", "i4", ("snapshot",), res["n_rattlers"])
            var("n_unstable", "i4", ("snapshot",), res["n_unstable"], "1", "negative eigenvalues (reported)")
    tmp.replace(out_path)
