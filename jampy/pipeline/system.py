"""Per-system analysis of an AQS trajectory (method.md sections 4-6).

:func:`analyse_system` runs the whole
per-system chain on ``shear.nc`` and writes ``analysis.nc`` (layout in
docs/outputs.md), from which every figure is re-plotted without
re-diagonalising.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import scipy.stats

from jampy import config as jconfig
from jampy.io import analysis_nc
from jampy.log import Progress, as_logger, eta_text
from jampy.vocabulary import METRICS, TIE_RULES
from jampy.io.shear_nc import ShearTrajectory
from jampy.physics import controllability as ctl
from jampy.physics import modes
from jampy.physics import predictors
from jampy.physics.d2min import d2min
from jampy.pipeline import events as ev
from jampy.pipeline import scores
from jampy.pipeline.frame import analyse_frame, lowest_modes, lowest_omega2


@dataclass(frozen=True)
class AnalysisSettings:
    """The ``analysis`` section of the configuration as explicit, typed fields (one place that reads it).

    Lengths in d (small diameter), energies in eps, strains dimensionless; every field is the
    schema key of the same name (jampy/schema/config.schema.yaml), ``league_*`` those of
    ``analysis.league``.
    """

    T_max: int
    T_report: tuple
    window: float
    window_stride: int
    min_window_snapshots: int
    n_rearrangers: int
    event_threshold: float
    require_significant_event: bool
    d2min_cutoff: float
    n_lowest: int
    spectrum_stride: int
    spectrum_method: str
    spearman_top_fraction: float
    n_extreme: int
    min_contacts: int
    t_opt_ties: str
    exclude_unstable: bool
    overlap_modes: int
    every_event: bool
    window_stops_at_previous_event: bool
    league_top_fraction: float
    league_soft_spot_modes: int

    @classmethod
    def from_config(cls, analysis: dict) -> AnalysisSettings:
        """From the validated ``cfg["analysis"]`` (defaults filled in by :func:`jampy.config.validate`)."""
        lg = analysis["league"]
        names = [f.name for f in fields(cls) if not f.name.startswith("league_")]
        return cls(**{k: (tuple(analysis[k]) if k == "T_report" else analysis[k]) for k in names},
                   league_top_fraction=lg["top_fraction"], league_soft_spot_modes=lg["soft_spot_modes"])


def analyse_system(nc_path, cfg: dict, out_path, log=None, label: str = "", frame_files=()) -> dict:
    """Per-system analysis of ``shear.nc``; writes ``analysis.nc``; returns a summary dict.

    Steps: per-frame series and <D2min>(t, t+1); the lowest eigenfrequencies
    of every ``spectrum_stride``-th frame; event selection; critical mode and
    D2min over the event; the window snapshots with vibrality, c_i(T) and
    normalised ranks of the rearrangers; Spearman correlation; the spectrum
    and mean |e_omega|^2 of extreme-controllability particles at frame t.
    Systems with no qualifying event or too few window snapshots get
    ``status`` != "ok" and only the series.

    ``frame_files``: chunks written by :func:`analyse_window_chunk` (``analysis.frames_per_job``);
    their frames are not diagonalised again, and the result is the same as without them.
    """
    a = AnalysisSettings.from_config(cfg["analysis"])
    progress = as_logger(log, label or Path(nc_path).parent.name).info
    T = np.arange(1, a.T_max + 1, dtype=float)
    T_rep = np.asarray(a.T_report, dtype=int)
    tr = ShearTrajectory(nc_path)
    try:
        diam = tr.diameters
        n = len(diam)
        nf = tr.n_frames
        strain, sigma, pe, converged = _series(tr)
        frames = [tr.frame(k) for k in range(nf)]
        attrs = tr.attrs()
    finally:
        tr.close()
    progress(f"{nf} frames of N = {n}")

    # <D2min>(t, t+1) over all frames
    d2m_mean = np.full(nf - 1, np.nan)
    for t in range(nf - 1):
        d = d2min(frames[t][0], frames[t + 1][0], frames[t][1], frames[t + 1][1], cutoff=a.d2min_cutoff)
        d2m_mean[t] = np.nanmean(d)
    progress("<D2min>(t, t+1) done")

    plan = plan_events(strain, sigma, pe, converged, a)
    dpe = plan["dpe"]
    t_ev, window, sig_events, qual_events = plan["t_ev"], plan["window"], plan["sig_events"], plan["qual_events"]
    summary = {"seed": int(attrs.get("seed", -1)), "status": plan["status"], "reason": plan["reason"],
               "event_frame": -1 if t_ev is None else int(t_ev),
               "n_unconverged_frames": int((~converged).sum()),
               "compression_unconverged_steps": int(attrs.get("compression_unconverged_steps", 0)),
               "n_events_qualifying": len(qual_events),
               "first_event_strain": float(strain[qual_events[0]]) if len(qual_events) else float("nan")}
    if summary["n_unconverged_frames"]:
        progress(f"{summary['n_unconverged_frames']} shear frames did not meet the FIRE criteria "
                 "(excluded from events and window)")
    result = {}
    stored = {}
    expect = chunk_provenance(attrs, cfg)
    for path in frame_files:  # window frames decomposed by `jampy analyse-window` jobs
        stored.update(read_window_chunk(path, expect=expect))
    if frame_files:
        progress(f"{len(stored)} window frames read from {len(frame_files)} analyse-window chunks")
    if summary["status"] == "ok":
        others = plan["others"]
        result = _event_analysis(frames, diam, t_ev, window, strain, T, T_rep, a, progress, others=others,
                                 dgamma_step=float(cfg["shear"]["dgamma"]),
                                 stored=stored)
        progress(f"{len(others)} events analysed ({'every non-negligible event' if a.every_event else 'the selected one'})")
        summary["omega_c"] = result["omega_c"]
        summary["omega2_c"] = result["omega2_c"]
        summary["spearman"] = result["spearman"]
        for k in ("critical_overlap", "max_overlap_mode", "d2min_top_rattler", "n_unstable_excluded"):
            summary[k] = result[k]
        summary["strain_to_previous_event"] = ev.strain_to_previous_event(t_ev, sig_events, strain)
        summary["t_opt_ties"] = a.t_opt_ties
    # the lowest eigenfrequencies of every spectrum_stride-th frame; the window frames already have their
    # full spectrum from the event analysis (no frame is diagonalised twice)
    spectrum_frames = set(range(0, nf, a.spectrum_stride))
    if t_ev is not None:
        spectrum_frames |= {t_ev, t_ev + 1}
    low = np.full((nf, a.n_lowest), np.nan)
    for f, lw in result.get("window_lowest", {}).items():
        low[f] = lw
    spectrum_frames = sorted(spectrum_frames - set(result.get("window_lowest", {})))
    t0 = time.perf_counter()
    for j, k in enumerate(spectrum_frames):
        low[k] = lowest_omega2(frames[k][0], diam, frames[k][1], a.n_lowest, a.spectrum_method,
                               a.min_contacts)
        if (j + 1) % max(1, len(spectrum_frames) // 10) == 0:
            progress(f"lowest eigenfrequencies {j + 1}/{len(spectrum_frames)} frames "
                     f"({time.perf_counter() - t0:.1f} s; {eta_text(j + 1, len(spectrum_frames), time.perf_counter() - t0)})")
    # Spearman correlation (critical mode at t vs D2min over (t, t+1)) at every non-negligible event
    ev_rho = np.full(len(sig_events), np.nan)
    for q, t in enumerate(sig_events):
        if int(t) in result.get("event_rho", {}):  # an analysed event: from its full decomposition
            ev_rho[q] = result["event_rho"][int(t)]
        elif converged[t] and converged[t + 1]:
            ev_rho[q] = event_spearman(frames[t], frames[t + 1], diam, a)
    progress(f"Spearman correlation at {len(sig_events)} non-negligible events")
    series = {"strain": strain, "shear_stress": sigma, "potential_energy": pe, "dpe": dpe, "d2min_mean": d2m_mean,
              "lowest_omega2": low, "event_frames": sig_events, "event_dpe": dpe[sig_events],
              "event_dstrain": ev.strain_since_previous(sig_events, strain),
              "event_spearman": ev_rho}
    event = None
    if summary["status"] == "ok":
        event = {**result, "T": T, "T_report": T_rep, "rattler_event": result["rattlers_event"].astype(np.int8),
                 "rank_c": result["rank_c"]}
    from jampy.io.record import file_identity

    ident = {**attrs, "analysis_config": json.dumps(jconfig.analysis_identity(cfg), sort_keys=True),
             "analysis_hash": jconfig.analysis_hash(cfg), "source_shear": file_identity(nc_path)}
    analysis_nc.write(out_path, summary={**summary, "n_atoms": n}, series=series, event=event, provenance=ident)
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
    idx = modes.lowest_nontrivial_indices(fa.omega2, fa.evecs, k)
    out = np.full(k, np.nan)
    if norm > 0 and len(idx):
        out[: len(idx)] = np.abs(fa.evecs[:, idx].T @ flat) / norm
    return out


def snapshot_dgamma(t: int, window, dgamma_step: float) -> np.ndarray:
    """gamma_r - gamma_p of window frames before the event at ``t``: the AQS step count times
    ``shear.dgamma``, one rounding, so that every system shares the same dgamma coordinate exactly
    (differences of the trajectory's strains differ by ~1e-18 between systems)."""
    return (t - np.asarray(window, dtype=np.int64)) * dgamma_step


def _event_analysis(frames, diam, t_ev, window, strain, T, T_rep, a, progress, others=(), stored=None,
                    dgamma_step=None):
    n = len(diam)
    k_r = a.n_rearrangers
    pos_t, box_t = frames[t_ev]
    pos_t1, box_t1 = frames[t_ev + 1]
    fa = analyse_frame(pos_t, diam, box_t, T, a.min_contacts)
    w2c, part, d2_ev, rearr = _rearrangers(fa, frames[t_ev], frames[t_ev + 1], k_r, a)
    rat = fa.rattlers
    top_all = ev.top_k(d2_ev, 1)
    d2min_top_rattler = bool(len(top_all) and rat[top_all[0]])
    # every event (analysis.every_event): the decomposition at each event frame, kept for its window
    # (kept as StoredFrame, without eigenvectors: ~N^2 memory per event otherwise)
    cache = {}
    event_rho = {int(t_ev): spearman_top(part, d2_ev, fa.rattlers, a.spearman_top_fraction)}
    stored = dict(stored or {})
    evs = []
    for t, w in others:
        if t == t_ev:
            rr = rearr
        else:
            fa_t = analyse_frame(frames[t][0], diam, frames[t][1], T, a.min_contacts)
            _, part_t, d2_t, rr = _rearrangers(fa_t, frames[t], frames[t + 1], k_r, a)
            event_rho[int(t)] = spearman_top(part_t, d2_t, fa_t.rattlers, a.spearman_top_fraction)
            cache[int(t)] = stored_frame(fa_t, len(diam), a)
            del fa_t
        evs.append({"t": int(t), "index": {int(f): q for q, f in enumerate(w)}, "rearr": rr, "window": w,
                    "rank_c": np.full((2, k_r, len(w), len(T)), np.nan), "rank_v": np.full((2, k_r, len(w)), np.nan),
                    "n_unstable": np.zeros(len(w), dtype=int)})
    overlaps = critical_mode_overlaps(fa, pos_t, pos_t1, box_t, box_t1, a.overlap_modes)
    rho = event_rho[int(t_ev)]
    # the league table's scores of c_i(T) at every T (jampy.pipeline.scores), on the rearranging set
    # of the ROC metrics: the top league.top_fraction of non-rattlers by D2min over the event
    positives = scores.positives_from_d2min(d2_ev, rat, a.league_top_fraction)
    # participation spectrum of the extreme-controllability particles at frame t
    P = modes.participation(fa.evecs)  # (n_kept, modes)
    ext = np.full((len(T_rep), 2, len(fa.omega2)), np.nan)
    for q, tq in enumerate(T_rep):
        ck = fa.c[fa.kept, tq - 1]
        order = np.argsort(-ck)
        ext[q, 0] = P[order[: a.n_extreme]].mean(axis=0)
        ext[q, 1] = P[order[-a.n_extreme:]].mean(axis=0)
    ns = len(window)
    rank_c = np.full((2, k_r, ns, len(T)), np.nan)
    rank_v = np.full((2, k_r, ns), np.nan)
    c_rep = np.full((ns, len(T_rep), n), np.nan)
    vib = np.full((ns, n), np.nan)
    n_rat = np.zeros(ns, dtype=int)
    n_unst = np.zeros(ns, dtype=int)
    scores_c = np.full((len(METRICS), ns, len(T)), np.nan)
    soft = np.full((ns, n), np.nan)
    window_lowest = {}
    main = {int(f): q for q, f in enumerate(window)}
    todo = sorted(set(main).union(*(e["index"] for e in evs)))
    pr = Progress(len(todo))
    for j, f in enumerate(todo):
        fr = cache.pop(f, None) or stored.pop(f, None)
        if fr is None:
            fr = stored_frame(fa if f == t_ev else analyse_frame(frames[f][0], diam, frames[f][1], T, a.min_contacts),
                              n, a)
        window_lowest[f] = fr.lowest
        rc = rv = None
        for e in evs:  # every other event whose window holds this frame: ranks of its rearrangers
            q = e["index"].get(f)
            if q is None:
                continue
            if rc is None:
                rc = ctl.normalised_rank(fr.c, axis=0)
                rv = ctl.normalised_rank(fr.vibrality)
            for d in range(2):
                idx = e["rearr"][d]
                e["rank_c"][d, : len(idx), q] = rc[idx]
                e["rank_v"][d, : len(idx), q] = rv[idx]
            e["n_unstable"][q] = fr.n_unstable
        if pr.due(j + 1):
            progress(f"window snapshot {pr.text(j + 1)}")
        s = main.get(f)
        if s is None:
            continue
        sc = scores.score(fr.c, rearr, positives, a.league_top_fraction)
        scores_c[:, s] = np.stack([sc[m] for m in METRICS])
        soft[s] = fr.soft
        if rc is None:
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
    n_excl = 0
    if a.exclude_unstable:
        bad = n_unst > 0
        n_excl = int(bad.sum())
        rank_c[:, :, bad] = np.nan
        rank_v[:, :, bad] = np.nan
        scores_c[:, bad] = np.nan
    by_rule = [ev.optimal_horizon(rank_c, T, ties=rule) for rule in TIE_RULES]  # r_opt, tied: rule-free
    t_opt_rules = np.stack([o[0] for o in by_rule])
    _, r_opt, tied = by_rule[0]
    t_opt = t_opt_rules[TIE_RULES.index(a.t_opt_ties)]
    every = _every_event_arrays(evs, t_ev, strain, T, k_r, a, dgamma_step)
    return {
        **every,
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
        "snapshot_dgamma": (strain[t_ev] - strain[window] if dgamma_step is None
                            else snapshot_dgamma(t_ev, window, dgamma_step)),
        "rank_c": rank_c,
        "rank_v": rank_v,
        "t_opt": t_opt,
        "rank_c_opt": r_opt,
        "c_report": c_rep,
        "vibrality": vib,
        "n_rattlers": n_rat,
        "n_unstable": n_unst,
        "scores_c": scores_c,
        "soft_spot": soft,
        "league_positive": positives.astype(np.int8),
        "window_lowest": window_lowest,
        "event_rho": event_rho,
    }


def _rearrangers(fa, frame_t, frame_t1, k_r, a):
    """Critical-mode eigenvalue and participation, D2min over (t, t+1) and the top-k rearrangers
    (definition order of DEFINITIONS) of an event from the decomposition ``fa`` of frame t.

    Rearrangers by D2min are chosen among the non-rattlers of frame t: a rattler has no c_i or v_i,
    so it would drop out of the rank averages and make the averaged set change with dgamma.
    """
    (pos_t, box_t), (pos_t1, box_t1) = frame_t, frame_t1
    n = len(pos_t)
    _, w2c, ec = modes.lowest_nontrivial(fa.omega2, fa.evecs, warn=False)
    part = np.zeros(n)
    part[fa.kept] = modes.participation(ec[:, None])[:, 0]
    d2 = d2min(pos_t, pos_t1, box_t, box_t1, cutoff=a.d2min_cutoff)
    rearr = np.vstack([ev.top_k(part, k_r), ev.top_k(d2, k_r, exclude=fa.rattlers)])
    return w2c, part, d2, rearr


def _every_event_arrays(evs, t_ev, strain, T, k_r, a, dgamma_step=None) -> dict:
    """The ``all_event_*`` variables of analysis.nc: one row per analysed event, windows NaN-padded."""
    n_ev = len(evs)
    width = max([len(e["window"]) for e in evs] or [1])
    out = {
        "all_event_frame": np.array([e["t"] for e in evs], dtype=np.int64),
        "all_event_selected": np.array([int(e["t"] == t_ev) for e in evs], dtype=np.int8),
        "all_event_dgamma": np.full((n_ev, width), np.nan),
        "all_event_snapshot_frame": np.full((n_ev, width), -1, dtype=np.int64),
        "all_event_rank_c": np.full((n_ev, 2, k_r, width, len(T)), np.nan, dtype=np.float32),
        "all_event_rank_v": np.full((n_ev, 2, k_r, width), np.nan),
        "all_event_rank_c_opt": np.full((n_ev, 2, k_r, width), np.nan),
        "all_event_t_opt": np.full((n_ev, 2, k_r, width), np.nan),
        "all_event_rearrangers": np.zeros((n_ev, 2, k_r), dtype=np.int64),
    }
    for i, e in enumerate(evs):
        w = len(e["window"])
        if a.exclude_unstable:
            bad = e["n_unstable"] > 0
            e["rank_c"][:, :, bad] = np.nan
            e["rank_v"][:, :, bad] = np.nan
        t_opt, r_opt, _ = ev.optimal_horizon(e["rank_c"], T, ties=a.t_opt_ties)
        out["all_event_dgamma"][i, :w] = (strain[e["t"]] - strain[e["window"]] if dgamma_step is None
                                          else snapshot_dgamma(e["t"], e["window"], dgamma_step))
        out["all_event_snapshot_frame"][i, :w] = e["window"]
        out["all_event_rank_c"][i, :, :, :w] = e["rank_c"]
        out["all_event_rank_v"][i, :, :, :w] = e["rank_v"]
        out["all_event_rank_c_opt"][i, :, :, :w] = r_opt
        out["all_event_t_opt"][i, :, :, :w] = t_opt
        out["all_event_rearrangers"][i, :, : e["rearr"].shape[1]] = e["rearr"]
    return out


def _series(tr):
    """strain, shear stress, potential energy and the converged flags of a trajectory (all converged
    for files written before the flag existed): what :func:`plan_events` needs."""
    nf = tr.n_frames
    converged = tr.series("converged").astype(bool) if "converged" in tr.variables else np.ones(nf, bool)
    return tr.series("strain"), tr.series("shear_stress"), tr.series("potential_energy"), converged


def plan_events(strain, sigma, pe, converged, a) -> dict:
    """Event selection and windows from the per-frame series alone (no decomposition).

    Returns ``t_ev`` (selected event frame or None), ``status``/``reason``, ``dpe`` (PE(t+1) - PE(t)), ``window`` (its
    snapshot frames), ``sig_events`` (every PE drop > event_threshold), ``qual_events`` (those
    with sigma_xy(t) >= 0), ``others`` (:func:`events_to_analyse`, empty unless status is ok) and
    ``todo`` (every frame a window holds, sorted) and ``event_frames`` (the frames t of the
    analysed events, decomposed where their rearrangers are chosen).
    """
    dpe = ev.energy_changes(pe)
    # frames FIRE did not converge (kept with fire.on_unconverged: flag) are never an event or a snapshot
    t_ev = ev.select_event(pe, sigma, valid=converged)
    out = {"t_ev": t_ev, "status": "ok", "reason": "", "window": np.zeros(0, dtype=int), "others": [], "todo": [],
           "event_frames": set(), "dpe": dpe,
           "sig_events": ev.significant_events(pe, a.event_threshold),
           "qual_events": ev.significant_events(pe, a.event_threshold, shear_stress=sigma)}
    if t_ev is None:
        out.update(status="skipped", reason="no PE drop with sigma_xy(t) >= 0")
        return out
    window = ev.window_frames(t_ev, strain, a.window, a.window_stride)
    window = window[converged[window]]
    out["window"] = window
    if a.require_significant_event and -dpe[t_ev] <= a.event_threshold:
        out.update(status="skipped",
                   reason=f"largest PE drop with sigma_xy(t) >= 0 is {-dpe[t_ev]:.3g} <= event_threshold "
                          "(analysis.require_significant_event: true)")
    elif len(window) < a.min_window_snapshots:
        out.update(status="skipped", reason=f"only {len(window)} window snapshots (< {a.min_window_snapshots})")
    if out["status"] == "ok":
        out["others"] = events_to_analyse(t_ev, pe, sigma, strain, converged, a)
        out["event_frames"] = {int(t_ev)} | {int(t) for t, _ in out["others"]}
        out["todo"] = sorted({int(f) for f in window}.union(*({int(f) for f in w} for _, w in out["others"])))
    return out


def chunk_frames(plan: dict, frames_per_job: int, chunk: int) -> list:
    """The frames of window chunk ``chunk``: the window frames that are not event frames (those are
    decomposed by the system job itself), in order, ``frames_per_job`` per chunk."""
    todo = [f for f in plan["todo"] if f not in plan["event_frames"]]
    return todo[chunk * frames_per_job:(chunk + 1) * frames_per_job]


def analyse_window_chunk(nc_path, cfg: dict, chunk: int, out_path, log=None, label: str = "") -> int:
    """Decompose one chunk of a system's window frames (rule ``analyse_window``); returns the frame count.

    Writes ``out_path`` (``.npz``): per frame its full spectrum, c_i(T) for every T, vibrality,
    rattlers, negative-mode count and soft-spot participation, what the system job needs from a
    window frame. Frames are chosen by :func:`chunk_frames` from the same event plan the system
    job computes, so the chunks of a system partition its window frames.
    """
    a = AnalysisSettings.from_config(cfg["analysis"])
    progress = as_logger(log, label or Path(nc_path).parent.name).info
    T = np.arange(1, a.T_max + 1, dtype=float)
    tr = ShearTrajectory(nc_path)
    try:
        diam = tr.diameters
        plan = plan_events(*_series(tr), a)
        mine = chunk_frames(plan, cfg["analysis"]["frames_per_job"], chunk) if plan["status"] == "ok" else []
        data = {"frames": np.asarray(mine, dtype=np.int64),
                "provenance": np.asarray(chunk_provenance(tr.attrs(), cfg))}
        pr = Progress(len(mine), parts=5)
        for j, f in enumerate(mine):
            pos, box = tr.frame(f)
            st = stored_frame(analyse_frame(pos, diam, box, T, a.min_contacts), len(diam), a)
            for name in STORED_FIELDS:
                data[f"{name}_{f}"] = np.asarray(getattr(st, name))
            if pr.due(j + 1):
                progress(f"window chunk {chunk}: frame {pr.text(j + 1)}")
    finally:
        tr.close()
    tmp = Path(str(out_path) + ".part.npz")
    np.savez(tmp, **data)
    tmp.replace(out_path)
    progress(f"wrote {out_path}: {len(mine)} window frames")
    return len(mine)


@dataclass
class StoredFrame:
    """What the window loop needs from a decomposed frame (no eigenvectors): the ``n_lowest`` lowest
    non-translation eigenvalues, c_i(T) for every T, vibrality, rattlers, the negative-mode count and
    the soft-spot participation. Written to and read from analyse-window chunks."""

    lowest: np.ndarray
    c: np.ndarray
    vibrality: np.ndarray
    rattlers: np.ndarray
    n_unstable: int
    soft: np.ndarray


STORED_FIELDS = ("lowest", "c", "vibrality", "rattlers", "n_unstable", "soft")


def stored_frame(fa, n: int, a) -> StoredFrame:
    """:class:`StoredFrame` of a :class:`FrameAnalysis` (the translations found by eigenvector content,
    as :func:`jampy.pipeline.frame.lowest_omega2` does)."""
    low = modes.lowest_nontrivial_values(fa.omega2, fa.evecs, a.n_lowest)
    soft = predictors.soft_spot_participation(fa.omega2, fa.evecs, fa.kept, n, a.league_soft_spot_modes)
    return StoredFrame(low, fa.c, fa.vibrality, fa.rattlers, int(fa.n_unstable), soft)


def chunk_provenance(shear_attrs: dict, cfg: dict) -> str:
    """What a window chunk was computed from: the system's seed and simulation hash and the analysis
    configuration (without frames_per_job); the system job refuses chunks of another."""
    an = {k: v for k, v in cfg["analysis"].items() if k != "frames_per_job"}
    return json.dumps({"seed": int(shear_attrs.get("seed", -1)), "config_hash": str(shear_attrs.get("config_hash", "")),
                       "analysis": an}, sort_keys=True)


def read_window_chunk(path, expect: str | None = None) -> dict:
    """frame -> :class:`StoredFrame` of one chunk file; ``expect``: the :func:`chunk_provenance` it must have."""
    with np.load(path) as z:
        if expect is not None and str(z["provenance"]) != expect:
            raise ValueError(f"{path}: window chunk of another system or analysis configuration "
                             f"({str(z['provenance'])[:120]}...); delete it to recompute")
        return {int(f): StoredFrame(*(z[f"{name}_{f}"] if name != "n_unstable" else int(z[f"{name}_{f}"])
                                      for name in STORED_FIELDS)) for f in z["frames"]}


def events_to_analyse(t_ev, pe, sigma, strain, converged, a) -> list:
    """(t, window frames) of every event analysed by the every-event extension (issue 13).

    With ``analysis.every_event`` every non-negligible event (PE drop > event_threshold with
    sigma_xy(t) >= 0, frames t and t+1 converged), else the selected event alone with the
    selected event's window. With ``every_event``, each window spans dgamma in [0, window] before
    its event, stopped after the previous non-negligible event with
    ``analysis.window_stops_at_previous_event``; other events with fewer than
    ``min_window_snapshots`` snapshots are left out (the selected event is always kept).
    """
    if not a.every_event:
        w = ev.window_frames(t_ev, strain, a.window, a.window_stride)
        return [(int(t_ev), w[converged[w]])]
    cand = set()
    if a.every_event:
        q = ev.significant_events(pe, a.event_threshold, shear_stress=sigma)
        cand = {int(t) for t in q if converged[t] and converged[t + 1]}
    cand.add(int(t_ev))
    sig = ev.significant_events(pe, a.event_threshold)
    out = []
    for t in sorted(cand):
        w = ev.window_frames(t, strain, a.window, a.window_stride)
        w = w[converged[w]]
        prev = sig[sig < t]
        if a.window_stops_at_previous_event and len(prev):
            w = w[w > prev[-1]]
        if len(w) >= a.min_window_snapshots or t == t_ev:
            out.append((t, w))
    return out


def spearman_top(participation, d2min_event, rattlers, top_fraction: float) -> float:
    """Spearman rho of critical-mode participation and D2min over the top fraction (>= 3) of
    non-rattlers by D2min (method.md section 6)."""
    top = scores.top_by_d2min(d2min_event, rattlers, top_fraction, minimum=3)
    return float(scipy.stats.spearmanr(participation[top], d2min_event[top]).statistic)


def event_spearman(frame_t, frame_t1, diam, a) -> float:
    """:func:`spearman_top` at an event (t, t+1) from the lowest non-trivial mode of frame t.

    The critical mode is taken from the lowest few modes (shift-invert ``eigsh`` for large
    frames, as :func:`jampy.pipeline.frame.lowest_omega2`), so other events than the selected
    one cost no dense diagonalisation.
    """
    (pos_t, box_t), (pos_t1, box_t1) = frame_t, frame_t1
    n = len(diam)
    rat, D, w2, V = lowest_modes(pos_t, diam, box_t, 4, a.spectrum_method, a.min_contacts)
    _, _, ec = modes.lowest_nontrivial(w2, V, warn=False, scale=modes.spectral_scale(D))
    part = np.zeros(n)
    part[~rat] = modes.participation(ec[:, None])[:, 0]
    d2 = d2min(pos_t, pos_t1, box_t, box_t1, cutoff=a.d2min_cutoff)
    return spearman_top(part, d2, rat, a.spearman_top_fraction)
