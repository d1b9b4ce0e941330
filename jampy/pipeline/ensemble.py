"""Ensemble statistics over the per-system ``analysis.nc`` files (method.md section 6).

Means over systems with the standard error of the mean (``std(ddof=1) /
sqrt(n)``; NaN for n < 2). NaN entries (a rearranger that is a rattler in a
snapshot, or a snapshot a short window lacks) are left out and counted in
``n_systems``.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from jampy.io import analysis_nc, shear_nc
from jampy.io.paths import seed_of_folder
from jampy.io.tables import write_csv
from jampy.physics import modes
from jampy.vocabulary import DEFINITIONS, TIE_RULES


@dataclass(frozen=True)
class EventSummary:
    """The selected event's scalar results of one analysis (analysis.nc global attributes of a system with
    ``status == "ok"``; :data:`jampy.io.analysis_nc.ATTRIBUTES`), every one required."""

    #: critical-mode frequency sign(omega2_c) sqrt(|omega2_c|) (tau^-1), negative where frame t is unstable
    omega_c: float
    #: critical-mode eigenvalue (eps/(m d^2))
    omega2_c: float
    spearman: float
    critical_overlap: float
    strain_to_previous_event: float
    max_overlap_mode: int
    d2min_top_rattler: int
    n_unstable_excluded: int
    t_opt_ties: str
    frame_t_flow: str
    frame_t_flow_steps: int

    @classmethod
    def from_attrs(cls, at: dict) -> "EventSummary":
        """From the attributes of an analysis (``jampy.io.analysis_nc.read(path)["attrs"]``, status ok); the
        frequency from its square, negative for an unstable frame t (the stored omega_c of such a frame may be its
        clipped value 0)."""
        w2 = float(at["omega2_c"])
        return cls(omega_c=modes.signed_frequency(w2), omega2_c=w2, spearman=float(at["spearman"]),
                   critical_overlap=float(at["critical_overlap"]),
                   strain_to_previous_event=float(at["strain_to_previous_event"]),
                   max_overlap_mode=int(at["max_overlap_mode"]), d2min_top_rattler=int(at["d2min_top_rattler"]),
                   n_unstable_excluded=int(at["n_unstable_excluded"]), t_opt_ties=str(at["t_opt_ties"]),
                   frame_t_flow=str(at["frame_t_flow"]), frame_t_flow_steps=int(at["frame_t_flow_steps"]))


@dataclass
class SystemResult:
    """What the ensemble needs from one ``analysis.nc`` (or analysed record), every field read from the file."""

    path: Path
    seed: int
    status: str
    reason: str
    event_frame: int
    strain: np.ndarray
    shear_stress: np.ndarray
    potential_energy: np.ndarray
    dpe: np.ndarray
    d2min_mean: np.ndarray
    lowest_omega2: np.ndarray
    event_frames: np.ndarray
    event_dstrain: np.ndarray
    event_spearman: np.ndarray
    n_events_qualifying: int
    first_event_strain: float
    n_unconverged_frames: int
    compression_unconverged_steps: int
    #: the selected event's variables (:data:`jampy.io.analysis_nc.EVENT`, :data:`~jampy.io.analysis_nc.EVENT_OPTIONAL`;
    #: empty without a selected event)
    data: dict = field(default_factory=dict)
    #: the selected event's scalar results (None without a selected event)
    event: EventSummary | None = None
    #: what the file says it is: config_hash (simulation), analysis_hash, analysis_config (JSON)
    provenance: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def load_system(path) -> SystemResult:
    """Read one ``analysis.nc`` or analysed record (layout: :mod:`jampy.io.analysis_nc`, upgraded to the current
    format by its reader)."""
    path = Path(path)
    f = analysis_nc.read(path)
    at, se = f["attrs"], f["series"]
    ok = str(at["status"]) == "ok"
    return SystemResult(
        path=path,
        seed=int(at["seed"]),
        status=str(at["status"]),
        reason=str(at["reason"]),
        event_frame=int(at["event_frame"]),
        n_events_qualifying=int(at["n_events_qualifying"]),
        first_event_strain=float(at["first_event_strain"]),
        n_unconverged_frames=int(at["n_unconverged_frames"]),
        compression_unconverged_steps=int(at["compression_unconverged_steps"]),
        provenance={k: str(at[k]) for k in ("config_hash", "analysis_hash", "analysis_config") if k in at},
        data=dict(f["event"]) if ok else {},
        event=EventSummary.from_attrs(at) if ok else None,
        **{k: se[k] for k in ("strain", "shear_stress", "potential_energy", "dpe", "d2min_mean", "lowest_omega2",
                              "event_frames", "event_dstrain", "event_spearman")},
    )


def mean_sem(x, axis=0):
    """Mean, standard error and count over ``axis``, NaN-aware."""
    x = np.asarray(x, dtype=float)
    n = np.sum(np.isfinite(x), axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # empty or single-system slices: NaN by design
        m = np.nanmean(np.where(np.isfinite(x), x, np.nan), axis=axis) if x.size else np.nan
        s = np.nanstd(x, axis=axis, ddof=1) / np.sqrt(n)
    s = np.where(n >= 2, s, np.nan)
    m = np.where(n >= 1, m, np.nan)
    return m, s, n


def stack_by_dgamma(systems, key, extract):
    """Align per-snapshot arrays of all systems on a common dgamma grid."""
    grid = sorted({round(float(g), 12) for s in systems for g in s.data["snapshot_dgamma"]})
    pos = {g: i for i, g in enumerate(grid)}
    out = None
    for k, s in enumerate(systems):
        arr = extract(s)  # (..., n_snapshot)
        if out is None:
            out = np.full((len(systems),) + arr.shape[:-1] + (len(grid),), np.nan)
        idx = [pos[round(float(g), 12)] for g in s.data["snapshot_dgamma"]]
        out[k][..., idx] = arr
    return np.asarray(grid), out


def heldout_topt_ranks(systems, n_r: int) -> dict:
    """r_c at a T_opt chosen on the other half of the systems (two-fold, per dgamma), per seed.

    r_c(T_opt) picks, per system and snapshot, the horizon after seeing where the particle
    ranks highest, an optimistic estimate. Here the systems are split by seed parity; for
    each half, T* maximises the mean rank over T of the *other* half at the same dgamma
    (definition and rearranger), and the system's value is its rank at T*. Returns
    ``seed -> array (definition, rearranger, snapshot)``.
    """
    grid, st = stack_by_dgamma(systems, "rank_c",
                                lambda s: np.moveaxis(s.data["rank_c"][:, :n_r], -1, -2))  # (sys, d, r, T, g)
    half = np.array([s.seed % 2 for s in systems])
    best = {h: best_index(st[half != h]) for h in (0, 1)}  # (d, r, g)
    pos = {round(float(g), 12): i for i, g in enumerate(grid)}
    out = {}
    for i, s in enumerate(systems):
        vals = value_at(st[i], best[half[i]])  # (d, r, g)
        idx = [pos[round(float(g), 12)] for g in s.data["snapshot_dgamma"]]
        out[s.seed] = vals[:, :, idx]
    return out


def best_index(st, axis: int = -2) -> np.ndarray:
    """The index along ``axis`` (of one system's array) with the highest NaN-mean over the systems of
    ``st`` (axis 0; the first maximiser); -1 where every value is NaN or ``st`` has no system.
    The held-out horizon choice: ``st`` holds the *other* systems."""
    shape = st.shape[1:]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a slice with no value: NaN
        m = np.nanmean(st, axis=0) if len(st) else np.full(shape, np.nan)
    k = np.argmax(np.where(np.isnan(m), -np.inf, m), axis=axis)
    return np.where(np.all(np.isnan(m), axis=axis), -1, k)


def value_at(a, k, axis: int = -2) -> np.ndarray:
    """``a`` taken at the index ``k`` along ``axis`` (:func:`best_index`), NaN where ``k`` is -1."""
    v = np.take_along_axis(a, np.expand_dims(np.maximum(k, 0), axis), axis=axis).squeeze(axis)
    return np.where(k < 0, np.nan, v)


def rank_metrics(good, T_report=None):
    """The rank curves of figures 3-4 and S4-S11 as ``name -> (system -> (definition, rearranger,
    snapshot) array)``: c_i at the reported horizons, at T_opt, at the held-out T*, vibrality; and
    the number of rearrangers every system has."""
    T_report = list(good[0].data["T_report"]) if T_report is None else list(T_report)
    metrics = {f"c_T{int(t)}": (lambda s, t=t: s.data["rank_c"][..., int(t) - 1]) for t in T_report}
    metrics["c_Topt"] = lambda s: s.data["rank_c_opt"]
    metrics["vibrality"] = lambda s: s.data["rank_v"]
    n_r = min(s.data["rearrangers"].shape[1] for s in good)
    held = heldout_topt_ranks(good, n_r)
    metrics["c_Topt_heldout"] = lambda s: held[s.seed]
    return metrics, n_r


def rank_curves(systems, T_report=None):
    """Rows of ranks.csv and t_opt.csv from the systems with status ok."""
    good = [s for s in systems if s.ok]
    if not good:
        return [], []
    T = good[0].data["T"]
    rows, trows = [], []
    metrics, n_r = rank_metrics(good, T_report)
    for name, fn in metrics.items():
        grid, st = stack_by_dgamma(good, name, lambda s, fn=fn: fn(s)[:, :n_r])  # (sys, def, r, dgamma)
        m, e, n = mean_sem(st, axis=0)
        for d, dname in enumerate(DEFINITIONS):
            for r in range(n_r):
                for g, dg in enumerate(grid):
                    rows.append({"definition": dname, "rearranger": r + 1, "metric": name, "dgamma": dg,
                                 "mean": m[d, r, g], "sem": e[d, r, g], "n_systems": int(n[d, r, g])})
    rule_of = good[0].event.t_opt_ties
    for q, rule in enumerate(TIE_RULES):
        grid, st = stack_by_dgamma(good, "t_opt", lambda s, q=q: s.data["t_opt_rules"][q][:, :n_r])
        m, e, n = mean_sem(st, axis=0)
        for d, dname in enumerate(DEFINITIONS):
            for r in range(n_r):
                for g, dg in enumerate(grid):
                    trows.append({"tie_rule": rule, "selected": int(rule == rule_of), "definition": dname,
                                  "rearranger": r + 1, "dgamma": dg, "mean": m[d, r, g], "sem": e[d, r, g],
                                  "n_systems": int(n[d, r, g])})
    del T
    return rows, trows


ALL_EVENTS_COLUMNS = ["definition", "rearranger", "metric", "dgamma", "mean", "sem", "n_systems", "n_events"]


def every_event_curves(systems, T_report=None):
    """Rows of ranks_all_events.csv: rank curves averaged over every analysed event.

    Per system, each event's curve is put on the common dgamma grid and the events of the system
    are averaged (NaN-aware); the mean and SEM are then over systems, since the events of one
    system are not independent. ``n_events`` counts the events with a value at that dgamma.
    Metrics: ``c_T<T>`` (reported horizons), ``c_Topt``, ``vibrality``.
    """
    good = [s for s in systems if s.ok and len(s.data["all_event_frame"])]
    if not good:
        return []
    T_report = list(good[0].data["T_report"]) if T_report is None else list(T_report)
    n_r = min(s.data["all_event_rank_v"].shape[2] for s in good)
    metrics = {f"c_T{int(t)}": (lambda d, t=t: d["all_event_rank_c"][..., int(t) - 1]) for t in T_report}
    metrics["c_Topt"] = lambda d: d["all_event_rank_c_opt"]
    metrics["vibrality"] = lambda d: d["all_event_rank_v"]
    grid = sorted({round(float(g), 12) for s in good for g in s.data["all_event_dgamma"].ravel() if np.isfinite(g)})
    pos = {g: i for i, g in enumerate(grid)}
    rows = []
    for name, fn in metrics.items():
        per_sys = np.full((len(good), 2, n_r, len(grid)), np.nan)
        n_ev = np.zeros((2, n_r, len(grid)), dtype=int)
        for k, s in enumerate(good):
            arr = np.asarray(fn(s.data), dtype=float)[:, :, :n_r]  # (event, def, r, width)
            st = np.full(arr.shape[:3] + (len(grid),), np.nan)
            for e, dg in enumerate(s.data["all_event_dgamma"]):
                ok = np.isfinite(dg)
                idx = [pos[round(float(g), 12)] for g in dg[ok]]
                st[e][..., idx] = arr[e][..., np.flatnonzero(ok)]
            n_ev += np.sum(np.isfinite(st), axis=0)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                per_sys[k] = np.nanmean(st, axis=0)
        m, e, n = mean_sem(per_sys, axis=0)
        for d, dname in enumerate(DEFINITIONS):
            for r in range(n_r):
                for g, dg in enumerate(grid):
                    rows.append({"definition": dname, "rearranger": r + 1, "metric": name, "dgamma": dg,
                                 "mean": m[d, r, g], "sem": e[d, r, g], "n_systems": int(n[d, r, g]),
                                 "n_events": int(n_ev[d, r, g])})
    return rows


def _first_nonnegative_strain(s) -> float:
    k = np.flatnonzero(s.shear_stress >= 0)
    return float(s.strain[k[0]]) if len(k) else float("nan")


def event_rate(systems) -> dict:
    """Ensemble event statistics: how often the systems rearrange.

    Non-negligible events are PE drops above the threshold with sigma_xy(t) >= 0
    at their start. Returns counts, the fraction of systems with none, the mean
    number per system and per unit strain, and the mean strain of the first.
    """
    n = np.array([s.n_events_qualifying for s in systems], dtype=float)
    first = np.array([s.first_event_strain for s in systems], dtype=float)
    span = np.array([s.strain[-1] - s.strain[0] for s in systems], dtype=float)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return {
            "n_systems": len(systems),
            "events_per_system": mean_sem(n) if len(n) else (np.nan, np.nan, 0),
            "events_per_strain": float(n.sum() / span.sum()) if len(n) and span.sum() > 0 else np.nan,
            "fraction_without": float(np.mean(n == 0)) if len(n) else np.nan,
            "fraction_two_or_more": float(np.mean(n >= 2)) if len(n) else np.nan,
            "first_event_strain": mean_sem(first[np.isfinite(first)]) if np.isfinite(first).any() else (np.nan, np.nan, 0),
            "fraction_negative_start": float(np.mean([s.shear_stress[0] < 0 for s in systems])) if systems else np.nan,
        }


#: the event columns of :func:`system_rows` for a system without a selected event
NO_EVENT_ROW = {"omega_c": np.nan, "spearman": np.nan, "strain_to_previous_event": np.nan, "critical_overlap": np.nan,
                "max_overlap_mode": -1, "d2min_top_rattler": "", "unstable_snapshots_excluded": 0, "frame_t_flow": "",
                "frame_t_flow_steps": -1}


def _event_row(e: EventSummary | None) -> dict:
    """The event columns of :func:`system_rows` (:data:`NO_EVENT_ROW` without a selected event)."""
    if e is None:
        return dict(NO_EVENT_ROW)
    return {"omega_c": e.omega_c, "spearman": e.spearman, "strain_to_previous_event": e.strain_to_previous_event,
            "critical_overlap": e.critical_overlap, "max_overlap_mode": e.max_overlap_mode,
            "d2min_top_rattler": e.d2min_top_rattler, "unstable_snapshots_excluded": e.n_unstable_excluded,
            "frame_t_flow": e.frame_t_flow, "frame_t_flow_steps": e.frame_t_flow_steps}


def system_rows(systems):
    """One row per system: status, reason, event, omega_C, Spearman, initial stress, event statistics."""
    rows = []
    for s in systems:
        ev = _event_row(s.event)
        ds = s.event_dstrain[np.isfinite(s.event_dstrain)]
        rows.append({
            "seed": s.seed,
            "status": s.status,
            "reason": s.reason,
            "event_frame": s.event_frame,
            "event_strain": s.strain[s.event_frame] if s.event_frame >= 0 else np.nan,
            "event_dpe": s.dpe[s.event_frame] if s.event_frame >= 0 else np.nan,
            "omega_c": ev["omega_c"],
            "spearman": ev["spearman"],
            "initial_shear_stress": s.shear_stress[0],
            "n_events": len(s.event_frames),
            "n_events_qualifying": s.n_events_qualifying,
            "first_event_strain": s.first_event_strain,
            "strain_sigma_nonnegative": _first_nonnegative_strain(s),
            **{k: ev[k] for k in ("strain_to_previous_event", "critical_overlap", "max_overlap_mode",
                                  "d2min_top_rattler", "unstable_snapshots_excluded")},
            # is frame t a minimum? The gradient flow's verdict (analysis.nc frame_t_flow)
            "frame_t_flow": ev["frame_t_flow"],
            "frame_t_flow_steps": ev["frame_t_flow_steps"],
            "unconverged_shear_frames": s.n_unconverged_frames,
            "unconverged_compression_steps": s.compression_unconverged_steps,
            "mean_strain_between_events": ds.mean() if len(ds) else np.nan,
            "n_snapshots": len(s.data["snapshot_frame"]) if s.ok else 0,
            "n_events_analysed": len(s.data["all_event_frame"]) if s.ok else 0,
            # of those, how many frames t the gradient flow calls a minimum and not a minimum (-1: verdicts not
            # recorded, analysis.nc all_event_flow)
            **_event_flow_counts(s),
        })
    return rows


def _event_flow_counts(s) -> dict:
    """``events_analysed_minima`` and ``events_analysed_not_minima`` of a system (-1 where not recorded)."""
    codes = np.asarray(s.data["all_event_flow"]) if s.ok else np.zeros(0)
    if len(codes) and (codes == analysis_nc.FLOW_CODES["not recorded"]).all():
        return {"events_analysed_minima": -1, "events_analysed_not_minima": -1}
    return {"events_analysed_minima": int((codes == analysis_nc.FLOW_CODES["minimum"]).sum()),
            "events_analysed_not_minima": int((codes == analysis_nc.FLOW_CODES["not a minimum"]).sum())}


RANKS_COLUMNS = ["definition", "rearranger", "metric", "dgamma", "mean", "sem", "n_systems"]
TOPT_COLUMNS = ["tie_rule", "selected", "definition", "rearranger", "dgamma", "mean", "sem", "n_systems"]


class MismatchError(ValueError):
    """Files that do not belong to one ensemble; the message names both files and what differs."""


def check_ensemble(systems, cfg: dict | None = None, shear_paths=()) -> None:
    """Refuse systems that do not belong together, before any statistics.

    - two files of one seed (a system counted twice);
    - different simulation configurations (``config_hash``);
    - different analysis configurations (``analysis_hash``), naming the keys that differ;
    - with ``cfg``: a file of another configuration than the run's;
    - with ``shear_paths``: a ``seed<K>/shear.nc`` whose seed or configuration is not its analysis'.
    """
    from jampy import config as jconfig

    seen = {}
    for s in systems:
        if s.seed in seen:
            raise MismatchError(f"{seen[s.seed].path} and {s.path} are both seed {s.seed}: one system would be "
                                "counted twice (a copied shear.nc or analysis.nc?)")
        seen[s.seed] = s
    want = {}
    if cfg is not None:
        want = {"config_hash": jconfig.simulation_hash(cfg), "analysis_hash": jconfig.analysis_hash(cfg),
                "analysis_config": json.dumps(jconfig.analysis_identity(cfg), sort_keys=True)}
    first = systems[0] if systems else None
    for s in systems:
        for key, what in (("config_hash", "simulation"), ("analysis_hash", "analysis")):
            mine = s.provenance.get(key)
            if mine is None:
                continue
            if key in want and mine != want[key]:
                raise MismatchError(f"{s.path}: {what} configuration {mine}, the run's is {want[key]}"
                                    + _analysis_diff(s.provenance, want) + ": re-analyse it (delete it and rerun) "
                                    "or report it in its own run")
            ref = first.provenance.get(key)
            if ref is not None and mine != ref:
                raise MismatchError(f"{first.path} and {s.path} have different {what} configurations ({ref} and "
                                    f"{mine}{_analysis_diff(first.provenance, s.provenance)})")
    by_seed = {}
    for p in shear_paths:
        p = Path(p)
        if seed_of_folder(p) is not None:
            by_seed[seed_of_folder(p)] = p
    for s in systems:
        p = by_seed.get(s.seed)
        if p is None or not p.exists():
            continue
        with shear_nc.ShearTrajectory(p) as tr:
            at = tr.identity()
        if int(at["seed"]) != s.seed or str(at.get("config_hash")) != s.provenance.get("config_hash",
                                                                                                 at.get("config_hash")):
            raise MismatchError(f"{p} (seed {at.get('seed')}, configuration {at.get('config_hash')}) is not the "
                                f"trajectory of {s.path} (seed {s.seed}, {s.provenance.get('config_hash')})")


def _analysis_diff(a: dict, b: dict) -> str:
    from jampy import config as jconfig

    try:
        d = jconfig.identity_diffs(json.loads(a["analysis_config"]), json.loads(b["analysis_config"]))
    except (KeyError, TypeError, ValueError):
        return ""
    return f"; analysis.{', analysis.'.join(d)}" if d else ""


def summarise(analysis_paths, out_dir, cfg: dict | None = None, shear_paths=()) -> dict:
    """Write ranks.csv, t_opt.csv and systems.csv into ``out_dir``; return the loaded systems and stats.

    The files are first checked to belong together (:func:`check_ensemble`)."""
    systems = [load_system(p) for p in analysis_paths]
    check_ensemble(systems, cfg, shear_paths)
    out_dir = Path(out_dir)
    rows, trows = rank_curves(systems)
    write_csv(out_dir / "ranks.csv", rows, RANKS_COLUMNS)
    write_csv(out_dir / "t_opt.csv", trows, TOPT_COLUMNS)
    arows = every_event_curves(systems)
    write_csv(out_dir / "ranks_all_events.csv", arows, ALL_EVENTS_COLUMNS)
    srows = system_rows(systems)
    write_csv(out_dir / "systems.csv", srows)
    good = [s for s in systems if s.ok]
    oc = np.array([s.event.omega_c for s in good])
    between = np.concatenate([s.event_dstrain[np.isfinite(s.event_dstrain)] for s in systems] or [np.zeros(0)])
    stats = {
        "n_systems": len(systems),
        "n_ok": len(good),
        "skipped": [(s.seed, s.reason) for s in systems if not s.ok],
        "omega_c": mean_sem(oc) if len(oc) else (np.nan, np.nan, 0),
        "strain_between_events": mean_sem(between) if len(between) else (np.nan, np.nan, 0),
        "spearman": mean_sem(np.array([s.event.spearman for s in good])) if good else (np.nan, np.nan, 0),
        "event_rate": event_rate(systems),
        "events_analysed": int(sum(len(s.data["all_event_frame"]) for s in good)),
    }
    return {"systems": systems, "stats": stats, "ranks": rows, "t_opt": trows, "ranks_all_events": arows}


def system_files(folder) -> list[Path]:
    """The per-system analysis files of a folder: a run's ``seed*/analysis.nc``, else a records
    folder's analysed records ``seed<K>.nc`` (not the ``seed<K>.simulation.nc`` ones)."""
    folder = Path(folder)
    return sorted(folder.glob("seed*/analysis.nc")) or [f for f in sorted(folder.glob("seed*.nc"))
                                                         if f.name[4:-3].isdigit()]


def load_ensemble(path, status: str = "ok"):
    """Every system's analysis as one ``xarray.Dataset`` with a ``seed`` dimension.

    Parameters
    ----------
    path : path-like
        A run folder (``results/<run>``: its ``seed*/analysis.nc``) or a records folder
        (``reproduction/``: its ``seed*.nc``), or an iterable of files.
    status : str or None
        Keep only systems with this ``status`` (default ``"ok"``: those with a selected event,
        which have the window variables); None keeps all.

    Returns
    -------
    xarray.Dataset
        Variables of analysis.nc (docs/reference/outputs.md) stacked along ``seed``; coordinates that
        differ between systems (``event``, ``mode``, ``all_event``: per-system counts) are
        outer-joined and padded with NaN. ``dgamma`` is exact (step count x shear.dgamma), so
        the systems share one window grid. The files are first checked to belong to one run
        (:func:`check_ensemble`).
    """
    import xarray as xr

    p = Path(path) if isinstance(path, (str, Path)) else None
    if p is not None and p.is_dir():
        files = system_files(p)
    else:
        files = [Path(f) for f in ([path] if p is not None else path)]
    if not files:
        raise FileNotFoundError(f"{path}: no seed*/analysis.nc or seed*.nc files")
    systems = [load_system(f) for f in files]
    check_ensemble(systems)
    keep = [(s.seed, f) for s, f in zip(systems, files) if status is None or s.status == status]
    if not keep:
        raise ValueError(f"{path}: no system with status {status!r}")
    parts = []
    for seed, f in sorted(keep):
        ds = analysis_nc.open_dataset(f)
        # an index for every dimension, so that per-system counts (all_event, all_dgamma) outer-join
        ds = ds.assign_coords({d: np.arange(n) for d, n in ds.sizes.items() if d not in ds.coords})
        parts.append(ds.expand_dims(seed=[seed]))
    grids = [p["dgamma"].values for p in parts if "dgamma" in p.coords]
    exact = np.unique(np.concatenate(grids)) if grids else np.zeros(0)
    if len(exact) != len(np.unique(np.round(exact, 12))):  # grids that differ by round-off: joined as one
        parts = [p.assign_coords(dgamma=np.round(p["dgamma"].values, 12)) if "dgamma" in p.coords else p
                 for p in parts]
    return xr.concat(parts, dim="seed", join="outer", combine_attrs="drop_conflicts", data_vars="all",
                     coords="different", compat="equals")
