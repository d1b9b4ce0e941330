"""The league table of rearrangement predictors: every predictor, the same events, frames and metrics.

Two stages, each a Snakemake rule:

1. :func:`evaluate_system` (rule ``league_system``, per system): on every window snapshot of
   the selected event it computes the local predictors of :data:`jampy.physics.predictors.REGISTRY`
   (those that need no spectrum) and scores them, with the spectral ones read from ``analysis.nc``,
   by :func:`jampy.pipeline.scores.score`; it also stores the radial structure functions of
   the event frame (the softness training data). Writes ``league.nc`` (:mod:`jampy.io.league_nc`).
2. :func:`league_table` (rule ``league``, the ensemble): trains the learned softness
   (Cubuk et al. 2015) on one half of the systems and evaluates it on the other (the halves
   are the seed parities, as for the held-out T_opt, and then swapped, so every system has an
   out-of-sample softness); adds ``c_i(T)`` at the reported horizons, at the horizon T* chosen
   per metric and dgamma on the other half (held out), and at T_opt (ranks only; chosen per
   system and snapshot after seeing the rearranger, so optimistic); and writes the curves and
   the table.

Every predictor is scored on the same particles: the non-rattlers of each snapshot (those
with a vibrality). Each is oriented a priori (:data:`jampy.physics.predictors.REGISTRY`), never by the outcome, so an
AUC below 0.5 means the stated orientation predicts worse than chance. Window snapshots with a
negative eigenvalue are left out for every predictor when ``analysis.exclude_unstable`` is set,
as for the rank curves. Means are over systems (one selected event each) with the SEM over
systems.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np

from jampy.geometry.neighbors import min_width
from jampy.io import analysis_nc, league_nc
from jampy.io.paths import seed_of_folder
from jampy.io.record import file_identity
from jampy.io.shear_nc import ShearTrajectory
from jampy.io.tables import write_csv
from jampy.log import as_logger, eta_text
from jampy.physics import predictors as pr
from jampy.physics.structure import CUT_WIDTHS, radial_structure_functions, species_of
from jampy.pipeline import scores
from jampy.pipeline.paired import paired
from jampy.pipeline.ensemble import (
    MismatchError,
    best_index,
    check_ensemble,
    load_system,
    mean_sem,
    stack_by_dgamma,
    value_at,
)
from jampy.vocabulary import DEFINITIONS, METRICS

CURVE_COLUMNS = ["predictor", "metric", "dgamma", "mean", "sem", "n_systems"]
TABLE_COLUMNS = ["predictor", "metric", "window_mean", "window_sem", "event_mean", "event_sem", "n_systems",
                 "chance"]
MU_MIN = 0.5


def mu_grid(lg: dict, box=None) -> np.ndarray:
    """Radii of the structure functions: 0.5 .. softness_mu_max step softness_dmu (length), cut to the
    radii whose Gaussians fit in half the smallest cell width of ``box`` (the minimum-image limit)."""
    mu = np.arange(MU_MIN, lg["softness_mu_max"] + 0.5 * lg["softness_dmu"], lg["softness_dmu"])
    if box is not None:
        mu = mu[mu + CUT_WIDTHS * lg["softness_width"] < 0.5 * min_width(box) * (1 - 1e-9)]
    return mu


def local_values(positions, diameters, box) -> dict:
    """The local (spectrum-free) predictors of one frame, raw, not oriented
    (:func:`jampy.physics.predictors.local_predictors`)."""
    return pr.local_predictors(positions, diameters, box)


def _raw_values(ev: dict, s: int, pos, diam, box) -> dict:
    """name -> raw values of every per-system predictor on window snapshot ``s``: the spectral ones from
    ``analysis.nc`` (``ev``: its event variables), the local ones computed on the frame."""
    spectral = {p.name: ev[p.variable][s] for p in pr.spectral()}
    return {**spectral, **local_values(pos, diam, box)}


def _oriented(name: str, values, valid) -> np.ndarray:
    """Predictor ``name``'s values oriented a priori (higher = predicted to rearrange), NaN off the scored
    particles ``valid``: what :func:`jampy.pipeline.scores.score` is given."""
    return np.where(valid, pr.by_name(name).orientation * np.asarray(values, dtype=float), np.nan)


def evaluate_system(shear_path, analysis_path, cfg: dict, out_path, log=None, label: str = "") -> dict:
    """Score the per-system predictors on every window snapshot; write ``league.nc``."""
    t_start = time.perf_counter()
    a = cfg["analysis"]
    lg = a["league"]
    progress = as_logger(log, label or Path(analysis_path).parent.name).info
    f = analysis_nc.read(analysis_path)
    at = f["attrs"]
    out = {"status": str(at["status"]), "reason": str(at["reason"]), "seed": int(at["seed"]),
           **{k: str(at[k]) for k in ("config_hash", "analysis_hash") if k in at},
           "source_analysis": file_identity(analysis_path), "source_shear": file_identity(shear_path)}
    if out["status"] != "ok":
        league_nc.write(out_path, out, None)
        progress(f"wrote {out_path} (no selected event: nothing to score)")
        return out
    ev = f["event"]
    frames_needed = [int(k) for k in ev["snapshot_frame"]]
    t_ev = int(at["event_frame"])
    tr = ShearTrajectory(shear_path)
    try:
        diam = tr.diameters
        frames = {k: tr.frame(k) for k in sorted(set(frames_needed) | {t_ev})}
    finally:
        tr.close()
    n = len(diam)
    rearr = ev["rearrangers"]
    positive = ev["league_positive"].astype(bool)
    bad = (ev["n_unstable"] > 0) if a["exclude_unstable"] else np.zeros(len(frames_needed), bool)
    names = pr.names(pr.per_system())  # league.nc's predictor dimension, in the registry's order
    sc = np.full((len(names), len(METRICS), len(frames_needed)), np.nan)
    # the particles scored at each snapshot, kept so that the ensemble stage needs no per-snapshot
    # particle array of analysis.nc (a record keeps the event snapshot's only)
    scored = np.isfinite(ev["vibrality"]) & ~bad[:, None]
    t0 = time.perf_counter()
    for s, k in enumerate(frames_needed):
        if bad[s]:
            continue
        pos, box = frames[k]
        valid = scored[s]
        vals = _raw_values(ev, s, pos, diam, box)
        for p, name in enumerate(names):
            r = scores.score(_oriented(name, vals[name], valid), rearr, positive, lg["top_fraction"])
            sc[p, :, s] = [r[m] for m in METRICS]
        if (s + 1) % max(1, len(frames_needed) // 5) == 0:
            el = time.perf_counter() - t0
            progress(f"league snapshot {s + 1}/{len(frames_needed)} ({el:.1f} s; "
                     f"{eta_text(s + 1, len(frames_needed), el)})")
    pos_t, box_t = frames[t_ev]
    mu = mu_grid(lg, box_t)
    feats = radial_structure_functions(pos_t, diam, box_t, mu, lg["softness_width"])
    out.update(cost_s=time.perf_counter() - t_start)
    league_nc.write(out_path, out, {
        "scores": sc, "scored": scored.astype(np.int8), "snapshot_frame": ev["snapshot_frame"],
        "snapshot_dgamma": ev["snapshot_dgamma"],
        "features_event": feats, "mu": mu, "species": species_of(diam), "positive": positive.astype(np.int8),
        "rattler_event": ev["rattler_event"], "d2min_event": ev["d2min_event"], "n_atoms": n,
        # the window snapshots' coordinates: the ensemble's softness is evaluated on them without shear.nc
        "window_positions": np.stack([frames[k][0] for k in frames_needed]),
        "window_boxes": [frames[k][1] for k in frames_needed], "diameter": diam}, names)
    progress(f"wrote {out_path}: {len(names)} predictors x {len(frames_needed)} snapshots in "
             f"{out['cost_s']:.1f} s")
    return out


#: event-frame structure functions recomputed from a shear.nc and the league file's float32 copy agree to this
#: relative tolerance when the shear is the trajectory the league was scored on (float32 rounding is 6e-8)
FEATURES_RTOL = 1e-5


def add_window(league_path, shear_path, cfg: dict, out_path, log=None) -> dict:
    """A league file written before jampy kept the window coordinates, with them added from its ``shear.nc``.

    The shear must be the trajectory the league was scored on: same seed and simulation hash where both
    record them, the same particles (species), every window snapshot's frame at the file's dgamma
    (:data:`STRAIN_ATOL`), the event frame's radial structure functions equal to the stored
    ``features_event`` (:data:`FEATURES_RTOL`), and the local predictors' ROC-AUC and precision on every
    kept snapshot equal to the stored scores (:data:`SCORE_ATOL`); otherwise
    ``MismatchError`` (the structure functions are computed with ``cfg``'s ``analysis.league``, so a league
    file of other settings fails the same check). A re-sheared system passes (LAMMPS reruns bit for bit on one machine). Scores and
    every other variable are copied unchanged; ``window_source`` records the shear's identity.
    Returns the written file's global attributes.
    """
    progress = as_logger(log, "league-window").info
    lr = league_nc.read(league_path)
    if lr.get("status") != "ok":
        raise ValueError(f"{league_path}: a skipped system's league file (status {lr.get('status')}): it has no "
                         "window to keep")
    if league_nc.keeps_window(lr):
        raise ValueError(f"{league_path}: already keeps the window coordinates")
    if str(lr.get("metrics", "")).split() != list(METRICS):
        raise MismatchError(f"{league_path}: metrics {lr.get('metrics')!r}, this jampy's are {' '.join(METRICS)!r}: "
                            "rerun the rule league_system")
    tr = ShearTrajectory(shear_path)
    try:
        at = tr.attrs()
        for key in ("seed", "config_hash"):
            if key in at and key in lr and str(at[key]) != str(lr[key]):
                raise MismatchError(f"{shear_path} has {key} {at[key]}, {league_path} {lr[key]}: not its trajectory")
        diam = tr.diameters
        frames_needed = [int(k) for k in lr["snapshot_frame"]]
        if len(diam) != len(lr["species"]) or not np.array_equal(species_of(diam), lr["species"]):
            raise MismatchError(f"{shear_path} has other particles than {league_path} ({len(diam)} and "
                                f"{len(lr['species'])} atoms or other species)")
        if max(frames_needed) >= tr.n_frames:
            raise MismatchError(f"{shear_path} has {tr.n_frames} frames, {league_path} needs frame "
                                f"{max(frames_needed)}")
        frames = [tr.frame(k) for k in frames_needed]
        strain = tr.series("strain")
    finally:
        tr.close()
    zero = np.flatnonzero(np.asarray(lr["dgamma"]) == 0)
    if not len(zero):
        raise MismatchError(f"{league_path}: no window snapshot at dgamma = 0 (the event frame) to check "
                            f"{shear_path} against")
    i0 = int(zero[0])
    pos_t, box_t = frames[i0]
    G = radial_structure_functions(pos_t, diam, box_t, lr["mu"], cfg["analysis"]["league"]["softness_width"])
    if not np.allclose(G, lr["features_event"], rtol=FEATURES_RTOL, atol=FEATURES_RTOL * float(np.abs(G).max())):
        worst = float(np.abs(G - lr["features_event"]).max())
        raise MismatchError(f"{shear_path}: its event frame's structure functions differ from {league_path}'s by "
                            f"up to {worst:.3g}: not the trajectory it was scored on (or a re-shear that differs "
                            "by more than round-off)")
    _check_window_strain(lr, strain, frames_needed, i0, league_path, shear_path)
    _check_snapshot_scores(lr, frames, diam, cfg, league_path, shear_path)
    attrs = {k: v for k, v in lr.items() if k not in league_nc.VARIABLES and k not in league_nc.WINDOW_VARIABLES
             and k not in ("Conventions", "title", "predictors", "metrics", "_path")}
    attrs["window_source"] = file_identity(shear_path)
    data = {("snapshot_dgamma" if k == "dgamma" else k): lr[k] for k in league_nc.VARIABLES}
    data.update(n_atoms=len(diam), window_positions=np.stack([f[0] for f in frames]),
                window_boxes=[f[1] for f in frames], diameter=diam)
    league_nc.write(out_path, attrs, data, str(lr["predictors"]).split())
    same = attrs["window_source"] == str(lr.get("source_shear", ""))
    progress(f"wrote {out_path}: {league_path} with the coordinates of its {len(frames)} window snapshots from "
             f"{shear_path} ({'the file it was scored from' if same else 'not byte for byte the file it was scored from (a re-shear?): checked at every window snapshot'})")
    return attrs


#: a window snapshot's strain from shear.nc against the league file's dgamma (both in strain units; the
#: trajectory's strains are sums of steps, ~1e-18 apart from the step count times dgamma)
STRAIN_ATOL = 1e-12
#: local predictors' ROC-AUC and precision recomputed on a window snapshot against the stored scores:
#: one swapped pair of near-tied values moves an AUC by 1 / (n_pos n_neg) (3e-6 at N = 2500), so this allows
#: round-off of a re-shear and refuses another configuration
SCORE_ATOL = 1e-4


def _check_window_strain(lr, strain, frames_needed, i0: int, league_path, shear_path) -> None:
    """Every window snapshot's gamma_t - gamma_k from the shear equals the league file's dgamma (``i0``: the
    snapshot of the event frame t, at dgamma = 0)."""
    got = strain[frames_needed[i0]] - strain[np.asarray(frames_needed)]
    bad = np.flatnonzero(np.abs(got - np.asarray(lr["dgamma"])) > STRAIN_ATOL)
    if len(bad):
        k = int(bad[0])
        raise MismatchError(f"{shear_path}: window snapshot {k} (frame {frames_needed[k]}) is at dgamma {got[k]:.6g}, "
                            f"{league_path} has {lr['dgamma'][k]:.6g}: not the trajectory it was scored on")


def _check_snapshot_scores(lr, frames, diam, cfg, league_path, shear_path) -> None:
    """The local predictors' ROC-AUC and precision on every kept window snapshot, recomputed on the shear's
    coordinates, equal the stored scores (:data:`SCORE_ATOL`; ~10 s for 201 snapshots of N = 2500)."""
    names = str(lr["predictors"]).split()
    dummy = np.zeros((len(DEFINITIONS), 1), int)  # the rank metrics need the rearrangers; AUC and precision do not
    positive = lr["positive"].astype(bool)
    for k, (pos, box) in enumerate(frames):
        if np.all(np.isnan(lr["scores"][:, :, k])):
            continue  # left out (unstable): nothing stored to compare
        vals = local_values(pos, diam, box)
        for name in (n for n in names if n in vals):
            r = scores.score(_oriented(name, vals[name], lr["scored"][k].astype(bool)), dummy, positive,
                             cfg["analysis"]["league"]["top_fraction"])
            for met in ("auc", "precision"):
                want = float(lr["scores"][names.index(name), METRICS.index(met), k])
                if not (np.isnan(want) and np.isnan(r[met])) and not abs(r[met] - want) <= SCORE_ATOL:
                    raise MismatchError(f"{shear_path}: {name}'s {met} on window snapshot {k} (frame "
                                        f"{int(lr['snapshot_frame'][k])}) is {r[met]:.6g}, {league_path} has "
                                        f"{want:.6g}: not the trajectory it was scored on")


# --------------------------------------------------------------------------- softness


def _n_mu(leagues) -> int:
    """Radii every system has: each league.nc cuts the grid to its own box (the minimum-image limit)."""
    return min(len(lr["mu"]) for lr in leagues)


def _features(lr, n_mu: int) -> np.ndarray:
    """The event-frame structure functions on the first n_mu radii (species-major columns)."""
    f = lr["features_event"]
    n_sp = f.shape[1] // len(lr["mu"])
    return f.reshape(len(f), n_sp, len(lr["mu"]))[:, :, :n_mu].reshape(len(f), n_sp * n_mu)


def _training_set(leagues, n_mu: int):
    """Features and labels of the event frames: positives = the rearranging set, negatives = non-rattlers
    with D2min below the median (clearly not rearranging, as Cubuk et al. take 'hard' particles)."""
    X, y = [], []
    for lr in leagues:
        rat = lr["rattler_event"].astype(bool)
        d2 = lr["d2min_event"]
        pos = lr["positive"].astype(bool)
        ok = ~rat & np.isfinite(d2)
        neg = ok & ~pos & (d2 < np.nanmedian(d2[ok]))
        sel = pos | neg
        X.append(np.column_stack([_features(lr, n_mu)[sel], lr["species"][sel]]))
        y.append(pos[sel].astype(int))
    return (np.vstack(X), np.concatenate(y)) if X else (np.zeros((0, 1)), np.zeros(0, int))


def train_softness(leagues, C: float, n_mu: int | None = None):
    """Standardised logistic regression (class-balanced) on :func:`_training_set`; None if one class is absent."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    X, y = _training_set(leagues, _n_mu(leagues) if n_mu is None else n_mu)
    if len(np.unique(y)) < 2:
        return None
    clf = make_pipeline(StandardScaler(), LogisticRegression(C=C, class_weight="balanced", max_iter=2000))
    clf.fit(X, y)
    return clf


def window_frames(league: dict, shear_path=None):
    """(diameters, [(positions, Box) per window snapshot]) of one system: decoded from its league file
    where it keeps them (:func:`jampy.io.league_nc.window_frames`), else read from its ``shear.nc``."""
    if league_nc.keeps_window(league):
        return league_nc.window_frames(league)
    if shear_path is None:
        raise ValueError(f"{league.get('_path', 'a league file')} (seed {league.get('seed')}) keeps no window "
                         "coordinates: give its shear.nc, or add them with "
                         "jampy league-window")
    tr = ShearTrajectory(shear_path)
    try:
        return tr.diameters, [tr.frame(int(k)) for k in league["snapshot_frame"]]
    finally:
        tr.close()


def softness_scores(clf, frames, system, league, lg, n_mu: int) -> np.ndarray:
    """(metric, snapshot) scores of the softness of ``clf`` on every window snapshot of one system, on the
    particles its league file scored (``system`` may be a record: no per-snapshot particle array is read).
    ``frames``: :func:`window_frames` of the system."""
    ev = system.data
    mu = league["mu"][:n_mu]
    diam, snapshots = frames
    if len(snapshots) != len(ev["snapshot_frame"]):
        raise MismatchError(f"{league.get('_path', 'league file')}: {len(snapshots)} window snapshots, its analysis "
                            f"{system.path} has {len(ev['snapshot_frame'])}")
    out = np.full((len(METRICS), len(snapshots)), np.nan)
    sp = species_of(diam)
    for s, (pos, box) in enumerate(snapshots):
        if np.all(np.isnan(league["scores"][:, :, s])):
            continue  # a snapshot left out (unstable) for every predictor
        G = radial_structure_functions(pos, diam, box, mu, lg["softness_width"])
        v = clf.decision_function(np.column_stack([G, sp]))
        v = np.where(league["scored"][s].astype(bool), v, np.nan)
        r = scores.score(v, ev["rearrangers"], league["positive"].astype(bool), lg["top_fraction"])
        out[:, s] = [r[m] for m in METRICS]
    return out


# --------------------------------------------------------------------------- ensemble


def _c_scores(good, T_report):
    """Per-system (metric, snapshot) arrays for the c_i(T)-based predictors."""
    per = {}
    for T in T_report:
        per[f"c_T{int(T)}"] = {s.seed: s.data["scores_c"][:, :, int(T) - 1] for s in good}
    # T*: per metric and dgamma, the T with the best mean score over the other seed-parity half
    grid, st = stack_by_dgamma(good, "scores_c", lambda s: np.moveaxis(s.data["scores_c"], -1, 1))  # (sys, M, T, g)
    half = np.array([s.seed % 2 for s in good])
    best = {h: best_index(st[half != h]) for h in (0, 1)}  # (M, g), from the other half
    k_all = best_index(st)  # in sample: all systems
    held = {s.seed: value_at(st[i], best[half[i]]) for i, s in enumerate(good)}
    insample = {s.seed: value_at(st[i], k_all) for i, s in enumerate(good)}
    pos = {round(float(g), 12): j for j, g in enumerate(grid)}

    def back(arrs):  # grid -> the system's own snapshots
        return {s.seed: arrs[s.seed][:, [pos[round(float(g), 12)] for g in s.data["snapshot_dgamma"]]] for s in good}

    per["c_Tbest_heldout"] = back(held)
    per["c_Tbest_insample"] = back(insample)
    # T_opt: rank metrics only (T_opt is defined for a rearranger, not for the whole packing)
    topt = {}
    for s in good:
        arr = np.full((len(METRICS), len(s.data["snapshot_frame"])), np.nan)
        r = s.data["rank_c_opt"]  # (def, rearranger, snapshot)
        for d, dname in enumerate(DEFINITIONS):
            arr[METRICS.index(f"rank_top1_{dname}")] = r[d, 0]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                arr[METRICS.index(f"rank_topk_{dname}")] = np.nanmean(r[d], axis=0)
        topt[s.seed] = arr
    per["c_Topt"] = topt
    return per


def _read_leagues(league_paths, systems) -> dict:
    """seed -> :func:`jampy.io.league_nc.read` of every league file; refuses two files of one seed and a file scored
    from another analysis than the system's ``analysis.nc`` (``MismatchError``)."""
    leagues = {}
    by_seed = {s.seed: s for s in systems}
    for path in league_paths:
        lr = league_nc.read(path)
        seed = int(lr["seed"])
        if seed in leagues:
            raise MismatchError(f"{leagues[seed]['_path']} and {path} are both the league file of seed {seed}")
        s = by_seed.get(seed)
        for key in ("config_hash", "analysis_hash"):
            if s is not None and str(lr[key]) != s.provenance[key]:
                raise MismatchError(f"{path} was scored from another analysis than {s.path} ({key} {lr[key]} "
                                    f"and {s.provenance[key]}): delete it and rerun the rule league_system")
        lr["_path"] = str(path)
        leagues[seed] = lr
    return leagues


def scores_of(lr: dict, name: str) -> np.ndarray:
    """The (metric, snapshot) scores of predictor ``name`` in the league file read as ``lr``, found by the file's
    own ``predictors`` names; a file without that predictor is refused naming it and the remedy."""
    names = str(lr["predictors"]).split()
    if name not in names:
        raise MismatchError(f"{lr['_path']} has no scores of the predictor {name} (it has {', '.join(names)}): "
                            "delete it and rerun the rule league_system")
    return lr["scores"][names.index(name)]


def _check_window_sources(good, leagues, shear) -> None:
    """Every analysed system's window snapshots can be read, from its league file or its shear.nc, where the
    softness will be scored (systems of both seed parities)."""
    if len({s.seed % 2 for s in good}) < 2:
        return
    lacking = [s.seed for s in good if not league_nc.keeps_window(leagues[s.seed])
               and (s.seed not in shear or not Path(shear[s.seed]).exists())]
    if lacking:  # before any training: name every file, and the two remedies
        files = ", ".join(leagues[k]["_path"] for k in lacking)
        raise MismatchError(f"{files}: no window coordinates in these league files and no shear.nc of "
                            f"seed{'s' if len(lacking) > 1 else ''} {', '.join(map(str, lacking))} found: pass "
                            "--shear results/<run>/seed<K>/shear.nc, or add them with jampy league-window")


def _softness(good, leagues, shear, lg, progress):
    """seed -> (metric, snapshot) scores of the learned softness, two-fold by seed parity (trained on the
    systems of the other parity; NaN where that half is empty), and a one-line note on what was scored."""
    soft = {}
    t0 = time.perf_counter()
    n_mu = _n_mu([leagues[s.seed] for s in good])  # one grid for the ensemble
    for h in (0, 1):
        test = [s for s in good if s.seed % 2 == h]
        train = [leagues[s.seed] for s in good if s.seed % 2 != h]
        clf = train_softness(train, lg["softness_C"], n_mu) if train and test else None
        for s in test:
            if clf is None:
                soft[s.seed] = np.full((len(METRICS), len(s.data["snapshot_frame"])), np.nan)
            else:
                frames = window_frames(leagues[s.seed], shear.get(s.seed))
                soft[s.seed] = softness_scores(clf, frames, s, leagues[s.seed], lg, n_mu)
    n_scored = sum(np.isfinite(v).any() for v in soft.values())
    note = (f"softness scored on {n_scored} of {len(good)} systems (trained on the other seed parity)"
            if n_scored else "softness not scored: it needs analysed systems of both seed parities")
    progress(f"{note} ({time.perf_counter() - t0:.1f} s)")
    return soft, note


def league_table(analysis_paths, league_paths, shear_paths, cfg: dict, out_dir, log=None) -> dict:
    """Ensemble league table: ``league_curves.csv`` (per dgamma) and ``league.csv`` (the table).

    ``shear_paths`` (``seed<K>/shear.nc``) are needed only for league files without the window coordinates
    (:func:`jampy.io.league_nc.needs_shear`); a league file's own coordinates are used where it keeps them.

    Returns ``{"curves": rows, "table": rows, "n_systems": int, "softness": str, "predictors": [...]}``.
    """
    lg = cfg["analysis"]["league"]
    progress = as_logger(log, "league").info
    out_dir = Path(out_dir)
    systems = [load_system(p) for p in analysis_paths]
    check_ensemble(systems, cfg, shear_paths)
    leagues = _read_leagues(league_paths, systems)
    shear = {seed_of_folder(p): p for p in shear_paths}
    good = [s for s in systems if s.ok and s.seed in leagues and "scores_c" in s.data]
    _check_window_sources(good, leagues, shear)
    per = {}
    note = ""
    if good:
        T_rep = [int(t) for t in good[0].data["T_report"]]
        per.update(_c_scores(good, T_rep))
        for name in pr.names(pr.per_system()):
            per[name] = {s.seed: scores_of(leagues[s.seed], name) for s in good}
        per["softness"], note = _softness(good, leagues, shear, lg, progress)
    curves, table, per_system, windows = [], [], [], {}
    order = [k for k in per if k.startswith("c_T") and k[3:].isdigit()] + \
        ["c_Tbest_heldout", "c_Tbest_insample", "c_Topt", *pr.names()]
    chance = {m: (0.5 if m != "precision" else lg["top_fraction"]) for m in METRICS}
    for name in [k for k in order if k in per]:
        grid, st = stack_by_dgamma(good, name, lambda s, name=name: per[name][s.seed])  # (sys, M, g)
        m, e, n = mean_sem(st, axis=0)
        for q, met in enumerate(METRICS):
            for g, dg in enumerate(grid):
                curves.append({"predictor": name, "metric": met, "dgamma": dg, "mean": m[q, g], "sem": e[q, g],
                               "n_systems": int(n[q, g])})
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                win = np.nanmean(st[:, q, :], axis=1)  # per system: mean over its window
            windows[(name, met)] = dict(zip((s.seed for s in good), win))
            per_system += [{"seed": s.seed, "predictor": name, "metric": met, "window_mean": float(v)}
                           for s, v in zip(good, win)]
            wm, we, wn = mean_sem(win)
            j0 = int(np.argmin(grid)) if len(grid) else 0
            em, ee, _ = mean_sem(st[:, q, j0]) if len(grid) else (np.nan, np.nan, 0)
            table.append({"predictor": name, "metric": met, "window_mean": float(wm), "window_sem": float(we),
                          "event_mean": float(em), "event_sem": float(ee), "n_systems": int(wn),
                          "chance": chance[met]})
    by_T = c_by_horizon(good)
    versus = paired_against_leader(table, windows)
    write_csv(out_dir / "league_curves.csv", curves, CURVE_COLUMNS)
    write_csv(out_dir / "league.csv", table, TABLE_COLUMNS)
    write_csv(out_dir / "league_systems.csv", per_system, SYSTEM_COLUMNS)
    write_csv(out_dir / "league_paired.csv", versus, PAIRED_COLUMNS)
    write_csv(out_dir / "league_by_T.csv", by_T, BY_T_COLUMNS)
    progress(f"league table of {len(order)} predictors over {len(good)} systems -> {out_dir / 'league.csv'}")
    return {"curves": curves, "table": table, "by_T": by_T, "n_systems": len(good), "softness": note,
            "predictors": [k for k in order if k in per], "per_system": per_system, "paired": versus}


#: league_systems.csv: every system's window mean of every predictor and metric (the league's per-system values)
SYSTEM_COLUMNS = ["seed", "predictor", "metric", "window_mean"]
#: league_paired.csv: every predictor against the metric's leader on the same systems (paired difference)
PAIRED_COLUMNS = ["metric", "leader", "predictor", "difference", "paired_sem", "n_systems", "n_pos", "n_neg",
                  "p_sign", "p_permutation"]


#: league rows that are not predictions: horizons chosen knowing the rearranger (per snapshot, c_Topt, or per
#: ensemble on the same systems, c_Tbest_insample); they are compared with the leader, never the leader
IN_SAMPLE = ("c_Topt", "c_Tbest_insample")


def paired_against_leader(table, windows) -> list:
    """Rows of league_paired.csv: per metric, each predictor's window mean minus that of the prediction with the
    highest window mean (the leader; :data:`IN_SAMPLE` rows are not predictions), system by system
    (:func:`jampy.pipeline.paired.paired`): two predictors scored on the same systems are compared by their
    paired difference, not by their separate SEMs."""
    rows = []
    for met in METRICS:
        ranked = [r for r in table if r["metric"] == met and np.isfinite(r["window_mean"])]
        if not [r for r in ranked if r["predictor"] not in IN_SAMPLE]:
            continue
        lead = max((r for r in ranked if r["predictor"] not in IN_SAMPLE), key=lambda r: r["window_mean"])["predictor"]
        wl = windows[(lead, met)]
        for r in ranked:
            if r["predictor"] == lead:
                continue
            wp = windows[(r["predictor"], met)]
            st = paired([wp[k] - wl[k] for k in wl if k in wp])
            rows.append({"metric": met, "leader": lead, "predictor": r["predictor"], "difference": st.mean,
                         "paired_sem": st.sem, "n_systems": st.n, "n_pos": st.n_pos, "n_neg": st.n_neg,
                         "p_sign": st.p_sign, "p_permutation": st.p_perm})
    return rows


BY_T_COLUMNS = ["T", "metric", "window_mean", "window_sem", "n_systems"]


def c_by_horizon(good) -> list:
    """Rows of league_by_T.csv: every metric of c_i(T) at every horizon T = 1..T_max, the window mean
    per system, then mean and SEM over systems (the league table's rule)."""
    rows = []
    if not good:
        return rows
    T = good[0].data["T"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        win = np.stack([np.nanmean(s.data["scores_c"], axis=1) for s in good])  # (sys, metric, T)
    m, e, n = mean_sem(win, axis=0)
    for q, met in enumerate(METRICS):
        for k, t in enumerate(T):
            rows.append({"T": int(t), "metric": met, "window_mean": float(m[q, k]), "window_sem": float(e[q, k]),
                         "n_systems": int(n[q, k])})
    return rows
