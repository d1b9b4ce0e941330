"""Per-system analysis of an AQS trajectory (method.md sections 4-6).

:func:`analyse_system` runs the whole
per-system chain on ``shear.nc`` and writes ``analysis.nc`` (layout in
docs/reference/outputs.md), from which every figure is re-plotted without
re-diagonalising. Its results are an :class:`EventAnalysis`: the selected event
(:class:`EventResult`), its window snapshots (:class:`WindowResult`) and every analysed
event (:class:`EveryEventResult`), whose ``as_dict()`` are the ``analysis.nc`` variables.
:func:`analyse_window_chunk` decomposes a share of the window frames in a job of its own
(:mod:`jampy.io.window_chunk`). The functions take the analysis settings as ``a``, the
``analysis`` section of :func:`jampy.config.settings` (lengths in d, energies in eps, strains
dimensionless; ``a.league`` the league-table section).
"""

from __future__ import annotations

import functools
import json
import time
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np
import scipy.stats

from jampy import config as jconfig
from jampy.io import analysis_nc, shear_nc, window_chunk
from jampy.io.record import file_identity
from jampy.io.shear_nc import ShearTrajectory
from jampy.io.window_chunk import StoredFrame
from jampy.log import Progress, as_logger, eta_text
from jampy.physics import controllability as ctl
from jampy.physics import modes, predictors
from jampy.physics.d2min import d2min
from jampy.physics.gradient_flow import basin_test
from jampy.pipeline import events as ev
from jampy.pipeline import scores
from jampy.pipeline.frame import analyse_frame, lowest_modes, lowest_omega2
from jampy.vocabulary import METRICS, TIE_RULES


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
    a = jconfig.settings(cfg).analysis
    progress = as_logger(log, label or Path(nc_path).parent.name).info
    T = np.arange(1, a.T_max + 1, dtype=float)
    with ShearTrajectory(nc_path) as tr:
        diam = tr.diameters
        strain, sigma, pe, converged, box_area = _series(tr)
        attrs = tr.identity()
        frames = [tr.frame(k) for k in range(tr.n_frames)]
    n, nf = len(diam), len(frames)
    progress(f"{nf} frames of N = {n}")
    d2m_mean = _d2min_series(frames, a)
    progress("<D2min>(t, t+1) done")
    plan = plan_events(strain, sigma, pe, converged, box_area, a)
    summary = _summary(plan, attrs, strain, converged)
    if summary["n_unconverged_frames"]:
        progress(f"{summary['n_unconverged_frames']} shear frames did not meet the FIRE criteria "
                 "(excluded from events and window)")
    stored = _read_chunks(frame_files, chunk_provenance(attrs, cfg), progress)
    result = None
    if summary["status"] == "ok":
        result = _event_analysis(frames, diam, plan["t_ev"], plan["window"], T, a, progress, plan["others"], stored,
                                 float(cfg["shear"]["dgamma"]))
        progress(f"{len(plan['others'])} events analysed "
                 f"({'every non-negligible event' if a.every_event else 'the selected one'})")
        summary.update(result.attrs(), t_opt_ties=a.t_opt_ties,
                       strain_to_previous_event=ev.strain_to_previous_event(plan["t_ev"], plan["sig_events"], strain))
        summary.update(frame_t_flow(frames[plan["t_ev"]], diam, a, progress))
        flows = every_event_flows(frames, diam, result.every, summary, a, progress)
    low = _lowest_spectra(frames, diam, plan["t_ev"], a, result.window.lowest if result else {}, progress)
    sig = plan["sig_events"]
    ev_rho = _event_spearmans(frames, diam, sig, converged, a, result.every.spearman if result else {})
    progress(f"Spearman correlation at {len(sig)} non-negligible events")
    series = {"strain": strain, "shear_stress": sigma, "potential_energy": pe, "dpe": plan["dpe"],
              "d2min_mean": d2m_mean, "lowest_omega2": low, "event_frames": sig, "event_dpe": plan["dpe"][sig],
              "event_dstrain": ev.strain_since_previous(sig, strain), "event_spearman": ev_rho}
    ident = {**attrs, "analysis_config": json.dumps(jconfig.analysis_identity(cfg), sort_keys=True),
             "analysis_hash": jconfig.analysis_hash(cfg), "source_shear": file_identity(nc_path)}
    analysis_nc.write(out_path, summary={**summary, "n_atoms": n}, series=series,
                      event={**result.as_dict(), **flows} if result else None, provenance=ident)
    progress(f"wrote {out_path} (status {summary['status']}{': ' + summary['reason'] if summary['reason'] else ''})")
    return summary


def frame_t_flow(frame, diam, a, progress=None, what: str = "frame t") -> dict:
    """The :data:`jampy.io.analysis_nc.FLOW_ATTRS` of frame t: the gradient flow's basin test from it
    (:func:`jampy.physics.gradient_flow.basin_test`; a fall of ``analysis.event_threshold`` means past the
    instability) up to ``analysis.flow_check_steps`` steps, or "not tested" where that is 0."""
    cap = int(a.flow_check_steps)
    if cap == 0:
        return {k: analysis_nc.ATTRIBUTE_DEFAULTS[k] for k in analysis_nc.FLOW_ATTRS}  # "not tested"
    pos, box = frame
    bt = basin_test(pos, diam, box, fall=float(a.event_threshold), max_steps=cap, progress=progress)
    if progress:
        progress(f"{what} by the gradient flow: {bt.verdict} after {bt.steps} steps (cap {cap}), energy fall "
                 f"{bt.energy_fall:.3g}, rms move {bt.rms_move:.3g} ({bt.cpu_s:.1f} CPU-s)")
    return {"frame_t_flow": bt.verdict, "frame_t_flow_steps": int(bt.steps), "frame_t_flow_max_steps": cap,
            "frame_t_flow_fall": float(bt.energy_fall), "frame_t_flow_rms_move": float(bt.rms_move)}


def every_event_flows(frames, diam, every: EveryEventResult, selected: dict, a, progress=None) -> dict:
    """The :data:`jampy.io.analysis_nc.EVENT_OPTIONAL` flow variables: the basin test from each analysed event's
    frame t, the selected one's from ``selected`` (its :data:`~jampy.io.analysis_nc.FLOW_ATTRS`), the others'
    computed here (``analysis.every_event``; codes :data:`~jampy.io.analysis_nc.FLOW_CODES`)."""
    n_ev = len(every.frame)
    code, steps, fall = np.full(n_ev, analysis_nc.FLOW_CODES["not tested"], dtype=np.int8), np.full(n_ev, -1), \
        np.full(n_ev, np.nan)
    for e, t in enumerate(every.frame):
        if every.selected[e]:
            r = selected
        else:
            r = frame_t_flow(frames[int(t)], diam, a, progress, what=f"event {e + 1} of {n_ev} (frame t = {int(t)})")
        code[e] = analysis_nc.FLOW_CODES[r["frame_t_flow"]]
        if r["frame_t_flow"] != "not tested":
            steps[e], fall[e] = int(r["frame_t_flow_steps"]), float(r["frame_t_flow_fall"])
    return {"all_event_flow": code, "all_event_flow_steps": steps, "all_event_flow_fall": fall}


def _d2min_series(frames, a) -> np.ndarray:
    """<D2min>(t, t+1) over particles for every pair of consecutive frames (d^2)."""
    out = np.full(len(frames) - 1, np.nan)
    for t in range(len(frames) - 1):
        d = d2min(frames[t][0], frames[t + 1][0], frames[t][1], frames[t + 1][1], cutoff=a.d2min_cutoff)
        out[t] = np.nanmean(d)
    return out


def _summary(plan: dict, attrs: dict, strain, converged) -> dict:
    """The global attributes of ``analysis.nc`` that every system has, from the event plan."""
    t_ev, q = plan["t_ev"], plan["qual_events"]
    return {"seed": int(shear_nc.attribute(attrs, "seed")), "status": plan["status"], "reason": plan["reason"],
            "event_frame": -1 if t_ev is None else int(t_ev),
            "n_unconverged_frames": int((~converged).sum()),
            "compression_unconverged_steps": int(shear_nc.attribute(attrs, "compression_unconverged_steps")),
            "n_events_qualifying": len(q),
            "first_event_strain": float(strain[q[0]]) if len(q) else float("nan")}


def _read_chunks(frame_files, expect: str, progress) -> dict:
    """frame -> :class:`StoredFrame` of every window chunk (``jampy analyse-window`` jobs)."""
    stored = {}
    for path in frame_files:
        stored.update(window_chunk.read(path, expect, canonical=canonical_chunk_provenance))
    if frame_files:
        progress(f"{len(stored)} window frames read from {len(frame_files)} analyse-window chunks")
    return stored


def _lowest_spectra(frames, diam, t_ev, a, known: dict, progress) -> np.ndarray:
    """(frame, n_lowest) lowest eigenvalues of every ``spectrum_stride``-th frame and of t, t + 1 (NaN elsewhere).

    ``known``: frame -> those of the window frames, which have their full spectrum from the event
    analysis (no frame is diagonalised twice).
    """
    nf = len(frames)
    wanted = set(range(0, nf, a.spectrum_stride)) | (set() if t_ev is None else {t_ev, t_ev + 1})
    low = np.full((nf, a.n_lowest), np.nan)
    for f, lw in known.items():
        low[f] = lw
    todo = sorted(wanted - set(known))
    t0 = time.perf_counter()
    for j, k in enumerate(todo):
        low[k] = lowest_omega2(frames[k][0], diam, frames[k][1], a.n_lowest, a.spectrum_method, a.min_contacts)
        if (j + 1) % max(1, len(todo) // 10) == 0:
            el = time.perf_counter() - t0
            progress(f"lowest eigenfrequencies {j + 1}/{len(todo)} frames ({el:.1f} s; "
                     f"{eta_text(j + 1, len(todo), el)})")
    return low


def _event_spearmans(frames, diam, sig_events, converged, a, known: dict) -> np.ndarray:
    """Spearman rho (critical mode at t vs D2min over (t, t+1)) at every non-negligible event: ``known``
    (frame -> rho of the analysed events, from their full decomposition), else :func:`event_spearman`;
    NaN where t or t + 1 did not converge."""
    out = np.full(len(sig_events), np.nan)
    for q, t in enumerate(sig_events):
        if int(t) in known:
            out[q] = known[int(t)]
        elif converged[t] and converged[t + 1]:
            out[q] = event_spearman(frames[t], frames[t + 1], diam, a)
    return out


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


@dataclass
class EventResult:
    """The selected event (t, t+1), from the full decomposition of frame t (arrays over all N particles).

    Attributes
    ----------
    omega2_c : float
        Eigenvalue of the critical mode, the lowest non-trivial one (eps/(m d^2)).
    participation : (N,) ndarray
        ``|e_i,C|^2`` of the critical mode (dimensionless; 0 for rattlers).
    rattlers : (N,) bool ndarray
        Rattlers of frame t.
    d2min : (N,) ndarray
        D2min over (t, t+1) (d^2).
    rearrangers : (definition, n_rearrangers) int ndarray
        Top particles by each definition of :data:`jampy.vocabulary.DEFINITIONS`, top first.
    spearman : float
        :func:`spearman_top` of the participation and D2min.
    omega2 : (modes,) ndarray
        Full spectrum of frame t (eps/(m d^2)).
    extreme_participation : (T_report, 2, modes) ndarray
        Mean ``|e_omega|^2`` over the ``n_extreme`` highest (group 0) and lowest (group 1) c_i(T).
    mode_overlap : (overlap_modes,) ndarray
        :func:`critical_mode_overlaps` (dimensionless).
    d2min_top_rattler : bool
        The top particle by D2min is a rattler (the rearrangers by D2min exclude it).
    positives : (N,) bool ndarray
        Rearranging set of the league's ROC metrics (:func:`jampy.pipeline.scores.positives_from_d2min`).
    """

    omega2_c: float
    participation: np.ndarray
    rattlers: np.ndarray
    d2min: np.ndarray
    rearrangers: np.ndarray
    spearman: float
    omega2: np.ndarray
    extreme_participation: np.ndarray
    mode_overlap: np.ndarray
    d2min_top_rattler: bool
    positives: np.ndarray

    @property
    def omega_c(self) -> float:
        """Critical-mode frequency (1/tau), negative for an unstable frame t (:func:`jampy.physics.modes.signed_frequency`)."""
        return modes.signed_frequency(self.omega2_c)

    @property
    def max_overlap_mode(self) -> int:
        """Which of the lowest non-trivial modes overlaps most with the displacement (-1 if none)."""
        return int(np.nanargmax(self.mode_overlap)) if np.isfinite(self.mode_overlap).any() else -1

    def attrs(self) -> dict:
        """The event's global attributes of ``analysis.nc``."""
        return {"omega_c": self.omega_c, "omega2_c": float(self.omega2_c), "spearman": self.spearman,
                "critical_overlap": float(self.mode_overlap[0]), "max_overlap_mode": self.max_overlap_mode,
                "d2min_top_rattler": self.d2min_top_rattler}

    def as_dict(self) -> dict:
        """The event's variables of ``analysis.nc`` (:data:`jampy.io.analysis_nc.EVENT` names)."""
        return {"participation": self.participation, "rattler_event": self.rattlers.astype(np.int8),
                "d2min_event": self.d2min, "rearrangers": self.rearrangers, "omega2_event": self.omega2,
                "extreme_participation": self.extreme_participation, "mode_overlap": self.mode_overlap,
                "league_positive": self.positives.astype(np.int8)}


@dataclass
class WindowResult:
    """The window snapshots of the selected event (``ns`` snapshots, ``k`` rearrangers per definition).

    Attributes
    ----------
    snapshot_frame : (ns,) int ndarray
    snapshot_dgamma : (ns,) ndarray
        gamma_r - gamma_p (:func:`snapshot_dgamma`; dimensionless).
    rank_c : (definition, k, ns, T_max) ndarray
        Normalised rank of each rearranger by c_i(T) among the non-rattlers (dimensionless).
    rank_v : (definition, k, ns) ndarray
        Normalised rank by vibrality.
    t_opt, rank_c_opt, t_opt_tied : (definition, k, ns) ndarray
        T_opt (tau, tie rule ``analysis.t_opt_ties``), the rank there, the fraction of horizons tied.
    t_opt_rules : (tie_rule, definition, k, ns) ndarray
        T_opt under every rule of :data:`jampy.vocabulary.TIE_RULES` (tau).
    c_report : (ns, T_report, N) ndarray
        c_i(T) at the reported horizons (tau (1 + tau^2)); NaN for rattlers.
    predictors : dict
        ``analysis.nc`` variable -> (ns, N) values of every spectral predictor
        (:func:`jampy.physics.predictors.spectral`), NaN for rattlers.
    n_rattlers, n_unstable : (ns,) int ndarray
        Rattlers and negative eigenvalues of each snapshot.
    scores_c : (metric, ns, T_max) ndarray
        League scores of c_i(T) (:mod:`jampy.pipeline.scores`).
    n_unstable_excluded : int
        Snapshots left out of the ranks and scores (``analysis.exclude_unstable``).
    lowest : dict
        frame -> (n_lowest,) lowest eigenvalues (eps/(m d^2)) of every window frame decomposed.
    spectrum : dict
        With ``analysis.spectrum: fast``: ``snapshot_spectrum`` (ns,) int8, the path of each snapshot
        (:data:`jampy.io.analysis_nc.SPECTRUM_CODES`), and ``snapshot_spectrum_error`` (ns, T_max), the fast
        path's rank-error estimate per T (NaN where not tried); empty with ``dense``.
    """

    snapshot_frame: np.ndarray
    snapshot_dgamma: np.ndarray
    rank_c: np.ndarray
    rank_v: np.ndarray
    t_opt: np.ndarray
    rank_c_opt: np.ndarray
    t_opt_tied: np.ndarray
    t_opt_rules: np.ndarray
    c_report: np.ndarray
    predictors: dict
    n_rattlers: np.ndarray
    n_unstable: np.ndarray
    scores_c: np.ndarray
    n_unstable_excluded: int
    lowest: dict
    spectrum: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        """The window variables of ``analysis.nc`` (:data:`jampy.io.analysis_nc.EVENT` names, and the
        ``snapshot_spectrum*`` ones of :data:`~jampy.io.analysis_nc.EVENT_FAST` with a fast spectrum)."""
        keys = ("snapshot_frame", "snapshot_dgamma", "rank_c", "rank_v", "t_opt", "rank_c_opt", "c_report",
                "n_rattlers", "n_unstable", "scores_c", "t_opt_tied", "t_opt_rules")
        return {**{k: getattr(self, k) for k in keys}, **self.predictors, **self.spectrum}


@dataclass
class EveryEventResult:
    """Every analysed event (``analysis.every_event``; else the selected one): the ``all_event_*`` variables.

    Attributes
    ----------
    frame : (E,) int ndarray
        Frame t of each event.
    selected : (E,) int8 ndarray
        1 for the selected event.
    dgamma : (E, W) ndarray
        gamma_r - gamma_p of each event's window snapshots, NaN-padded to the longest window W.
    snapshot_frame : (E, W) int ndarray
        Their frames (-1 padding).
    rearrangers : (E, definition, k) int ndarray
    rank_c : (E, definition, k, W, T_max) float32 ndarray
    rank_v, rank_c_opt, t_opt : (E, definition, k, W) ndarray
        Ranks by vibrality and at T_opt, and T_opt (tau, tie rule ``analysis.t_opt_ties``).
    spearman : dict
        frame t -> :func:`spearman_top` of every analysed event (from its full decomposition).
    """

    frame: np.ndarray
    selected: np.ndarray
    dgamma: np.ndarray
    snapshot_frame: np.ndarray
    rearrangers: np.ndarray
    rank_c: np.ndarray
    rank_v: np.ndarray
    rank_c_opt: np.ndarray
    t_opt: np.ndarray
    spearman: dict

    def as_dict(self) -> dict:
        """The ``all_event_*`` variables of ``analysis.nc``."""
        return {f"all_event_{f.name}": getattr(self, f.name) for f in fields(self) if f.name != "spearman"}


@dataclass
class EventAnalysis:
    """The analysis of a system with a selected event: the event, its window, every analysed event."""

    T: np.ndarray
    T_report: np.ndarray
    event: EventResult
    window: WindowResult
    every: EveryEventResult

    def as_dict(self) -> dict:
        """Every :data:`jampy.io.analysis_nc.EVENT` variable."""
        return {"T": self.T, "T_report": self.T_report, **self.event.as_dict(), **self.window.as_dict(),
                **self.every.as_dict()}

    def attrs(self) -> dict:
        """The event's global attributes of ``analysis.nc`` (besides the tie rule and the previous event)."""
        return {**self.event.attrs(), "n_unstable_excluded": self.window.n_unstable_excluded}


@dataclass
class _EventWindow:
    """Ranks of one analysed event's rearrangers on its window frames, filled frame by frame."""

    t: int
    window: np.ndarray
    rearrangers: np.ndarray
    rank_c: np.ndarray
    rank_v: np.ndarray
    n_unstable: np.ndarray

    @classmethod
    def empty(cls, t, window, rearrangers, k_r: int, n_T: int) -> _EventWindow:
        """Event ``t`` with its window frames and rearrangers, every rank NaN (``n_T`` horizons)."""
        ns = len(window)
        return cls(int(t), window, rearrangers, np.full((2, k_r, ns, n_T), np.nan), np.full((2, k_r, ns), np.nan),
                   np.zeros(ns, dtype=int))

    @functools.cached_property
    def index(self) -> dict:
        """frame -> snapshot index."""
        return {int(f): q for q, f in enumerate(self.window)}

    def record(self, q: int, ranks, n_unstable: int) -> None:
        """Snapshot ``q``: the ranks (by c_i(T), by vibrality) of the rearrangers and the frame's instability."""
        rc, rv = ranks
        for d in range(2):
            idx = self.rearrangers[d]
            self.rank_c[d, : len(idx), q] = rc[idx]
            self.rank_v[d, : len(idx), q] = rv[idx]
        self.n_unstable[q] = n_unstable

    def exclude_unstable(self) -> int:
        """NaN the ranks of the snapshots with a negative eigenvalue; returns how many."""
        bad = self.n_unstable > 0
        self.rank_c[:, :, bad] = np.nan
        self.rank_v[:, :, bad] = np.nan
        return int(bad.sum())


def _ranks(fr) -> tuple:
    """Normalised ranks of every particle by c_i(T) (N, T) and by vibrality (N,), NaN for rattlers."""
    return ctl.normalised_rank(fr.c, axis=0), ctl.normalised_rank(fr.vibrality)


def _event_analysis(frames, diam, t_ev, window, T, a, progress, others, stored, dgamma_step) -> EventAnalysis:
    """The selected event at ``t_ev``, its window snapshots and every event of ``others`` (:func:`events_to_analyse`).

    ``stored``: frame -> :class:`StoredFrame` already decomposed (window chunks); no frame is
    decomposed twice.
    """
    fa = analyse_frame(frames[t_ev][0], diam, frames[t_ev][1], T, a.min_contacts)
    event = _selected_event(fa, frames[t_ev], frames[t_ev + 1], a)
    evs, ready, rho = _other_events(frames, diam, others, t_ev, event.rearrangers, T, a)
    rho[int(t_ev)] = event.spearman
    main = _EventWindow.empty(t_ev, window, event.rearrangers, a.n_rearrangers, len(T))
    acc = _Snapshots.empty(len(window), len(diam), a, T)
    lowest = _window_loop(frames, diam, T, a, fa, main, acc, evs, event.positives, {**stored, **ready}, progress)
    win = _window_result(main, acc, a, T, snapshot_dgamma(t_ev, window, dgamma_step), lowest)
    every = _every_event(evs, t_ev, T, a, dgamma_step, rho)
    return EventAnalysis(T, np.asarray(a.T_report, dtype=int), event, win, every)


def _selected_event(fa, frame_t, frame_t1, a) -> EventResult:
    """:class:`EventResult` of the decomposition ``fa`` of frame t and the frames t, t + 1."""
    w2c, part, d2_ev, rearr = _rearrangers(fa, frame_t, frame_t1, a.n_rearrangers, a)
    top_all = ev.top_k(d2_ev, 1)
    P = modes.participation(fa.evecs)  # (n_kept, modes)
    T_rep = np.asarray(a.T_report, dtype=int)
    ext = np.full((len(T_rep), 2, len(fa.omega2)), np.nan)
    for q, tq in enumerate(T_rep):
        order = np.argsort(-fa.c[fa.kept, tq - 1])
        ext[q, 0] = P[order[: a.n_extreme]].mean(axis=0)
        ext[q, 1] = P[order[-a.n_extreme:]].mean(axis=0)
    overlaps = critical_mode_overlaps(fa, frame_t[0], frame_t1[0], frame_t[1], frame_t1[1], a.overlap_modes)
    return EventResult(
        omega2_c=w2c, participation=part, rattlers=fa.rattlers, d2min=d2_ev, rearrangers=rearr,
        spearman=spearman_top(part, d2_ev, fa.rattlers, a.spearman_top_fraction), omega2=fa.omega2,
        extreme_participation=ext, mode_overlap=overlaps,
        d2min_top_rattler=bool(len(top_all) and fa.rattlers[top_all[0]]),
        # the league's rearranging set: the top league.top_fraction of non-rattlers by D2min over the event
        positives=scores.positives_from_d2min(d2_ev, fa.rattlers, a.league.top_fraction))


def _other_events(frames, diam, others, t_ev, rearr, T, a):
    """Per analysed event its :class:`_EventWindow`; the :class:`StoredFrame` of the event frames other than
    ``t_ev`` (kept without eigenvectors: ~N^2 memory per event otherwise) and their Spearman rho."""
    evs, ready, rho = [], {}, {}
    for t, w in others:
        rr = rearr
        if t != t_ev:
            fa_t = analyse_frame(frames[t][0], diam, frames[t][1], T, a.min_contacts)
            _, part_t, d2_t, rr = _rearrangers(fa_t, frames[t], frames[t + 1], a.n_rearrangers, a)
            rho[int(t)] = spearman_top(part_t, d2_t, fa_t.rattlers, a.spearman_top_fraction)
            ready[int(t)] = stored_frame(fa_t, len(diam), a)
            del fa_t
        evs.append(_EventWindow.empty(t, w, rr, a.n_rearrangers, len(T)))
    return evs, ready, rho


@dataclass
class _Snapshots:
    """Per-snapshot arrays of the selected event's window besides the ranks, filled frame by frame."""

    c_report: np.ndarray
    predictors: dict
    n_rattlers: np.ndarray
    scores_c: np.ndarray
    spectrum_path: np.ndarray
    spectrum_error: np.ndarray

    @classmethod
    def empty(cls, ns: int, n: int, a, T) -> _Snapshots:
        """``ns`` snapshots of ``n`` particles, every value NaN (counts 0, paths dense)."""
        return cls(np.full((ns, len(a.T_report), n), np.nan),
                   {p.variable: np.full((ns, n), np.nan) for p in predictors.spectral()},
                   np.zeros(ns, dtype=int), np.full((len(METRICS), ns, len(T)), np.nan),
                   np.zeros(ns, dtype=np.int8), np.full((ns, len(T)), np.nan))

    def spectrum(self, a) -> dict:
        """The ``snapshot_spectrum*`` variables of ``analysis.nc`` with ``analysis.spectrum: fast``, else none."""
        if a.spectrum != "fast":
            return {}
        return {"snapshot_spectrum": self.spectrum_path, "snapshot_spectrum_error": self.spectrum_error}

    def record(self, s: int, fr, rearr, positives, a) -> None:
        """Snapshot ``s`` from its :class:`StoredFrame` ``fr``."""
        sc = scores.score(fr.c, rearr, positives, a.league.top_fraction)
        self.scores_c[:, s] = np.stack([sc[m] for m in METRICS])
        for p in predictors.spectral():
            self.predictors[p.variable][s] = fr.values[p.name]
        self.c_report[s] = fr.c[:, np.asarray(a.T_report, dtype=int) - 1].T
        self.n_rattlers[s] = fr.rattlers.sum()
        self.spectrum_path[s] = analysis_nc.SPECTRUM_CODES[fr.spectrum]
        if fr.spectrum_error_T is not None:
            self.spectrum_error[s] = fr.spectrum_error_T


def _window_loop(frames, diam, T, a, fa, main, acc, evs, positives, ready, progress) -> dict:
    """Decompose (or take from ``ready``) every frame of every window once and record it in the selected
    event's window ``main`` and ``acc`` and in each event's ranks ``evs``; returns frame -> lowest eigenvalues."""
    n = len(diam)
    t_ev = main.t
    todo = sorted(set(main.index).union(*(e.index for e in evs)))
    lowest = {}
    pr = Progress(len(todo))
    for j, f in enumerate(todo):
        fr = ready.pop(f, None)
        if fr is None:
            fr = stored_frame(fa if f == t_ev else analyse_frame(frames[f][0], diam, frames[f][1], T, a.min_contacts,
                                                                 spectrum=a.spectrum, fast=a.fast), n, a)
        lowest[f] = fr.lowest
        ranks = None
        for e in (e for e in evs if f in e.index):  # every event whose window holds this frame
            ranks = ranks or _ranks(fr)
            e.record(e.index[f], ranks, fr.n_unstable)
        if pr.due(j + 1):
            progress(f"window snapshot {pr.text(j + 1)}")
        if f in main.index:
            main.record(main.index[f], ranks or _ranks(fr), fr.n_unstable)
            acc.record(main.index[f], fr, main.rearrangers, positives, a)
    return lowest


def _window_result(main, acc, a, T, dgamma, lowest) -> WindowResult:
    """:class:`WindowResult` of the filled windows: unstable snapshots left out (``analysis.exclude_unstable``),
    T_opt under every tie rule."""
    n_excl = 0
    if a.exclude_unstable:
        n_excl = main.exclude_unstable()
        acc.scores_c[:, main.n_unstable > 0] = np.nan
    by_rule = [ev.optimal_horizon(main.rank_c, T, ties=rule) for rule in TIE_RULES]  # r_opt, tied: rule-free
    t_opt_rules = np.stack([o[0] for o in by_rule])
    _, r_opt, tied = by_rule[0]
    return WindowResult(
        snapshot_frame=main.window, snapshot_dgamma=dgamma, rank_c=main.rank_c, rank_v=main.rank_v,
        t_opt=t_opt_rules[TIE_RULES.index(a.t_opt_ties)], rank_c_opt=r_opt, t_opt_tied=tied,
        t_opt_rules=t_opt_rules, c_report=acc.c_report, predictors=acc.predictors, n_rattlers=acc.n_rattlers,
        n_unstable=main.n_unstable, scores_c=acc.scores_c, n_unstable_excluded=n_excl, lowest=lowest,
        spectrum=acc.spectrum(a))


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


def _every_event(evs, t_ev, T, a, dgamma_step: float, spearman: dict) -> EveryEventResult:
    """:class:`EveryEventResult` of the filled event windows ``evs`` (windows NaN-padded to the longest)."""
    n_ev, k_r = len(evs), a.n_rearrangers
    width = max([len(e.window) for e in evs] or [1])
    out = EveryEventResult(
        frame=np.array([e.t for e in evs], dtype=np.int64),
        selected=np.array([int(e.t == t_ev) for e in evs], dtype=np.int8),
        dgamma=np.full((n_ev, width), np.nan),
        snapshot_frame=np.full((n_ev, width), -1, dtype=np.int64),
        rearrangers=np.zeros((n_ev, 2, k_r), dtype=np.int64),
        rank_c=np.full((n_ev, 2, k_r, width, len(T)), np.nan, dtype=np.float32),
        rank_v=np.full((n_ev, 2, k_r, width), np.nan),
        rank_c_opt=np.full((n_ev, 2, k_r, width), np.nan),
        t_opt=np.full((n_ev, 2, k_r, width), np.nan),
        spearman=spearman)
    for i, e in enumerate(evs):
        w = len(e.window)
        if a.exclude_unstable:
            e.exclude_unstable()
        t_opt, r_opt, _ = ev.optimal_horizon(e.rank_c, T, ties=a.t_opt_ties)
        out.dgamma[i, :w] = snapshot_dgamma(e.t, e.window, dgamma_step)
        out.snapshot_frame[i, :w] = e.window
        out.rank_c[i, :, :, :w] = e.rank_c
        out.rank_v[i, :, :, :w] = e.rank_v
        out.rank_c_opt[i, :, :, :w] = r_opt
        out.t_opt[i, :, :, :w] = t_opt
        out.rearrangers[i, :, : e.rearrangers.shape[1]] = e.rearrangers
    return out


def _series(tr):
    """strain, shear stress, potential energy, the converged flags and the box area (d^2, frame 0's; an
    AQS tilt keeps it) of a trajectory: what :func:`plan_events` needs."""
    return (tr.series("strain"), tr.series("shear_stress"), tr.series("potential_energy"), tr.converged(),
            tr.box(0).area)


def plan_events(strain, sigma, pe, converged, box_area, a) -> dict:
    """Event selection and windows from the per-frame series alone (no decomposition).

    Returns ``t_ev`` (selected event frame or None), ``status``/``reason``, ``dpe`` (PE(t+1) - PE(t)), ``window`` (its
    snapshot frames), ``sig_events`` (every PE drop > event_threshold, whatever the sign of sigma_xy(t), that is
    not an elastic unloading: at sigma_xy(t) < 0 the drop beyond ``box_area`` sigma_xy dgamma must exceed the
    threshold too, :func:`jampy.pipeline.events.significant_events`), ``qual_events`` (the PE drops >
    event_threshold with sigma_xy(t) >= 0, the paper's), ``others`` (:func:`events_to_analyse`, empty unless status
    is ok) and ``todo`` (every frame a window holds, sorted) and ``event_frames`` (the frames t of the analysed
    events, decomposed where their rearrangers are chosen).
    """
    dpe = ev.energy_changes(pe)
    # frames FIRE did not converge (kept with fire.on_unconverged: flag) are never an event or a snapshot
    t_ev = ev.select_event(pe, sigma, valid=converged)
    out = {"t_ev": t_ev, "status": "ok", "reason": "", "window": np.zeros(0, dtype=int), "others": [], "todo": [],
           "event_frames": set(), "dpe": dpe,
           "sig_events": any_sign_events(pe, sigma, strain, box_area, a),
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
        out["others"] = events_to_analyse(t_ev, pe, sigma, strain, converged, out["sig_events"], a)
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

    Writes ``out_path`` (:mod:`jampy.io.window_chunk`): per frame its lowest eigenvalues, c_i(T) for
    every T, rattlers, negative-mode count and every spectral predictor, what the system job needs
    from a window frame. Frames are chosen by :func:`chunk_frames` from the same event plan the system
    job computes, so the chunks of a system partition its window frames.
    """
    a = jconfig.settings(cfg).analysis
    progress = as_logger(log, label or Path(nc_path).parent.name).info
    T = np.arange(1, a.T_max + 1, dtype=float)
    tr = ShearTrajectory(nc_path)
    try:
        diam = tr.diameters
        plan = plan_events(*_series(tr), a)
        mine = chunk_frames(plan, cfg["analysis"]["frames_per_job"], chunk) if plan["status"] == "ok" else []
        provenance = chunk_provenance(tr.identity(), cfg)
        done = {}
        pr = Progress(len(mine), parts=5)
        for j, f in enumerate(mine):
            pos, box = tr.frame(f)
            done[int(f)] = stored_frame(analyse_frame(pos, diam, box, T, a.min_contacts, spectrum=a.spectrum,
                                                      fast=a.fast), len(diam), a)
            if pr.due(j + 1):
                progress(f"window chunk {chunk}: frame {pr.text(j + 1)}")
    finally:
        tr.close()
    window_chunk.write(out_path, done, provenance)
    progress(f"wrote {out_path}: {len(mine)} window frames")
    return len(mine)


def stored_frame(fa, n: int, a) -> StoredFrame:
    """:class:`StoredFrame` of a :class:`FrameAnalysis`: its lowest eigenvalues (the translations found by
    eigenvector content, as :func:`jampy.pipeline.frame.lowest_omega2` does) and every spectral predictor of
    :data:`jampy.physics.predictors.REGISTRY`."""
    low = modes.lowest_nontrivial_values(fa.omega2, fa.evecs, a.n_lowest)
    values = {p.name: p.compute(fa, a.league) for p in predictors.spectral()}
    for name, v in values.items():
        if np.shape(v) != (n,):
            raise ValueError(f"spectral predictor {name} returned shape {np.shape(v)}, not one value per particle ({n})")
    return StoredFrame(low, fa.c, fa.rattlers, int(fa.n_unstable), values, fa.spectrum_error, fa.spectrum,
                       fa.spectrum_error_T)


def chunk_provenance(shear_attrs: dict, cfg: dict) -> str:
    """What a window chunk was computed from: the system's seed and simulation hash and the analysis
    configuration without :data:`jampy.config.ANALYSIS_NON_IDENTITY` (how the work is split, the frame t flow
    check: neither changes a chunk); the system job refuses chunks of another."""
    return canonical_chunk_provenance(json.dumps({"seed": int(shear_nc.attribute(shear_attrs, "seed")),
                                                  "config_hash": str(shear_nc.attribute(shear_attrs, "config_hash")),
                                                  "analysis": cfg["analysis"]}))


def canonical_chunk_provenance(text: str) -> str:
    """A chunk provenance (JSON) with :data:`jampy.config.ANALYSIS_NON_IDENTITY` left out of its analysis
    configuration, keys sorted: what :func:`window_chunk.read <jampy.io.window_chunk.read>` compares, so that a
    chunk whose provenance includes such a key (``flow_check_steps``) still counts.
    ``ValueError`` for text that is not such JSON."""
    try:
        d = json.loads(text)
        d["analysis"] = {k: v for k, v in d["analysis"].items() if k not in jconfig.ANALYSIS_NON_IDENTITY}
    except (json.JSONDecodeError, KeyError, TypeError, AttributeError):
        raise ValueError(f"not a window chunk provenance: {text[:120]}") from None
    return json.dumps(d, sort_keys=True)


def any_sign_events(pe, sigma, strain, box_area, a) -> np.ndarray:
    """The non-negligible events whatever the sign of sigma_xy(t): PE drops > event_threshold that are not
    an elastic unloading against a negative stress (:func:`jampy.pipeline.events.significant_events`)."""
    return ev.significant_events(pe, a.event_threshold, elastic=ev.elastic_energy_changes(sigma, strain, box_area))


def events_to_analyse(t_ev, pe, sigma, strain, converged, sig_events, a) -> list:
    """(t, window frames) of every event analysed: every non-negligible one, or the selected one alone.

    With ``analysis.every_event`` every non-negligible event (PE drop > event_threshold with
    sigma_xy(t) >= 0, frames t and t+1 converged), else the selected event alone with the
    selected event's window. With ``every_event``, each window spans dgamma in [0, window] before
    its event, stopped after the previous event of ``sig_events`` (the non-negligible events of either sign of
    sigma_xy, :func:`any_sign_events`, as :func:`plan_events` has them) with
    ``analysis.window_stops_at_previous_event``; other events with fewer than
    ``min_window_snapshots`` snapshots are left out (the selected event is always kept).
    """
    if not a.every_event:
        w = ev.window_frames(t_ev, strain, a.window, a.window_stride)
        return [(int(t_ev), w[converged[w]])]
    q = ev.significant_events(pe, a.event_threshold, shear_stress=sigma)
    cand = {int(t) for t in q if converged[t] and converged[t + 1]} | {int(t_ev)}
    sig = np.asarray(sig_events, dtype=int)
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
