"""One system's committed record (:mod:`jampy.io.record`) made from its workflow files.

:func:`make_record` reads ``shear.nc`` (and ``analysis.nc`` once the system is analysed,
``compress.tsv`` and the Snakemake benchmark files where they exist) and writes
``<records.dir>/seed<K>.nc``; :func:`summarise_records` gives the event statistics of an
ensemble of records of either stage (docs/results/reproduction.md).
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from jampy import config as jconfig
from jampy.geometry.box import Box
from jampy.io import analysis_nc, benchmark, shear_nc
from jampy.io import record as rec_io
from jampy.io.paths import seed_of
from jampy.io.shear_nc import ShearTrajectory, read_record
from jampy.log import as_logger
from jampy.physics.rattlers import find_rattlers
from jampy.pipeline import inputs
from jampy.pipeline.paired import wilson_interval
from jampy.pipeline.system import plan_events

#: AQS steps of the least-squares shear modulus (as benchmarks/bench_compression.py)
SHEAR_MODULUS_STEPS = 10


#: a frame that FIRE reports converged is not a minimum when its lowest eigenvalue omega^2 is below
#: -NOT_MINIMUM_REL_TOL ||D||_2 (||D||_2 ~ 4 eps/d^2: the largest eigenvalue at the event frame). 1e-6 ||D||
#: is ~1e7 times the dense eigensolver's round-off on an eigenvalue (~1e-13 ||D||) and 6 times below the
#: softest stable mode of the N = 2500 records (omega_C^2 = 2.4e-5, seed 8), so it separates the two
#: (docs/results/reproduction.md, "Frames that are not minima"); modes.DEFAULT_REL_TOL (1e-11) is the analysis' own, stricter,
#: zero test for one spectrum.
NOT_MINIMUM_REL_TOL = 1e-6


def frames_not_minima(lowest_omega2, converged, norm: float, *, rel_tol: float = NOT_MINIMUM_REL_TOL) -> np.ndarray:
    """The frames whose minimisation met FIRE's criteria although the dynamical matrix there has a negative
    eigenvalue: saddle points, not minima (the force criterion stopped FIRE past an instability).

    Parameters
    ----------
    lowest_omega2 : (frames, k) array_like
        The k lowest non-translation eigenvalues of every frame (eps / (m d^2); NaN where there are fewer).
    converged : (frames,) array_like of bool
        FIRE met both criteria (frames that did not are flagged as such elsewhere and left out here).
    norm : float
        ``||D||_2`` (same units): the scale of the tolerance.
    rel_tol : float, keyword
        A frame is not a minimum when its lowest eigenvalue is below ``-rel_tol * norm``.

    Returns
    -------
    (m,) int array
        The frame indices, ascending.
    """
    w = np.asarray(lowest_omega2, dtype=float)
    if w.ndim != 2 or len(w) != len(converged):
        raise ValueError(f"lowest_omega2 of shape {w.shape} against {len(converged)} frames")
    if not (math.isfinite(norm) and norm > 0):
        raise ValueError(f"norm must be a positive number (||D||_2), got {norm}")
    lowest = np.min(np.where(np.isnan(w), np.inf, w), axis=1)
    return np.flatnonzero((lowest < -float(rel_tol) * float(norm)) & np.asarray(converged, dtype=bool))


#: record stage -> file suffix of ``<records.dir>/seed<K><suffix>``
RECORD_SUFFIX = {"analysis": ".nc", "simulation": ".simulation.nc", "league": ".league.nc"}


def record_path(cfg: dict, seed: int, stage: str = "analysis") -> Path:
    """Where the record of ``seed`` lives: ``<records.dir>/seed<K>.nc`` (analysed),
    ``seed<K>.simulation.nc`` (the simulation stage, kept until the system is analysed) or
    ``seed<K>.league.nc`` (its league file, ``records.league``)."""
    return Path(cfg["records"]["dir"]) / f"seed{int(seed)}{RECORD_SUFFIX[stage]}"


def packings_dir(cfg: dict) -> Path:
    """The folder of the kept packings: ``records.packings``, or ``records.dir`` where that is null (or absent)."""
    return Path(cfg["records"].get("packings") or cfg["records"]["dir"])


def packing_path(cfg: dict, seed: int) -> Path:
    """Where the jammed packing of ``seed`` is kept (:mod:`jampy.io.packing`): ``<records.packings>/seed<K>.packing.tar.gz``
    (:func:`packings_dir`)."""
    return packings_dir(cfg) / f"seed{int(seed)}.packing.tar.gz"


def _packing_state(cfg: dict, run_dir, seed: int) -> bool | None:
    """:func:`jampy.io.packing.restored` for the kept packing of ``seed`` in ``run_dir``, the archive read once
    and checked to be this run's packing (``PackingError`` otherwise)."""
    from jampy.io import packing

    path = packing_path(cfg, seed)
    ident, _ = packing.read(path)
    packing.check_identity(path, ident, seed=seed, simulation_hash=jconfig.simulation_hash(cfg),
                           packing_hash=jconfig.packing_hash(cfg))
    return packing.restored(ident, run_dir, seed)


def _not_the_kept_packing(cfg: dict, run_dir, seeds) -> rec_io.RecordError:
    return rec_io.RecordError(
        f"{Path(run_dir)}/seed<K>/jammed.data or compress.tsv of seeds {seeds}: not the kept packing "
        f"{packing_path(cfg, seeds[0]).parent}/seed<K>.packing.tar.gz (SHA-256 differs: compressed again or "
        f"changed); move {Path(run_dir)}/seed<K>/ of these seeds aside and the run restores the kept packing")


def seeds_to_unpack(cfg: dict, run_dir, packed) -> list[int]:
    """Of the seeds ``packed`` (whose ``packing_path`` exists), those whose packing must be restored into
    ``run_dir`` (rule unpack): the ones without a ``jammed.data`` there. A seed whose ``jammed.data`` is here
    is left to no rule (a source file, so that neither an mtime nor a code change compresses it again); one
    whose ``jammed.data`` or ``compress.tsv`` is not the archive's raises ``RecordError`` naming the seeds,
    and an archive of another packing configuration ``PackingError``, before any job runs (a record would not
    describe the kept packing)."""
    state = {int(s): _packing_state(cfg, run_dir, int(s)) for s in packed}
    foreign = [s for s, ok in state.items() if ok is False]
    if foreign:
        raise _not_the_kept_packing(cfg, run_dir, foreign)
    return [s for s, ok in state.items() if ok is None]


def record_files(folder) -> list[Path]:
    """The records of a folder, one per seed: the analysed one where it exists, else the simulation one."""
    best = {}
    for p in sorted(Path(folder).glob("seed*.nc")):
        analysed, simulated = seed_of(p.name, ".nc"), seed_of(p.name, ".simulation.nc")
        if analysed is not None:
            best[analysed] = p
        elif simulated is not None:
            best.setdefault(simulated, p)
    return [best[k] for k in sorted(best)]


def _shear_series(tr) -> dict:
    """The :data:`jampy.io.record.SHEAR_SERIES` of a trajectory (:meth:`ShearTrajectory.series_or_missing`)."""
    return {k: tr.series_or_missing(k) for k in rec_io.SHEAR_SERIES}


def _certificates(tr) -> dict:
    """The per-frame certificates of a certified trajectory (``minima.nc``), name -> (array, units, long name);
    empty for FIRE's ``shear.nc``."""
    from jampy.pipeline.certify import CERTIFICATE_VARIABLES

    if not tr.certified:
        return {}
    return {k: (tr.series(k), units, long_name) for k, (_, units, long_name) in CERTIFICATE_VARIABLES.items()}


def shear_modulus(strain, stress, converged, steps: int = SHEAR_MODULUS_STEPS) -> float:
    """G = d sigma_xy / d gamma: least-squares slope over the first ``steps`` AQS steps (NaN if an
    unconverged frame or a PE-drop-sized stress drop falls inside; eps/d^2)."""
    k = slice(0, steps + 1)
    g, s = np.asarray(strain[k], float), np.asarray(stress[k], float)
    if len(g) < 3 or not np.all(np.asarray(converged[k]) > 0) or np.any(np.diff(s) < 0):
        return float("nan")
    return float(np.polyfit(g, s, 1)[0])


def packing_properties(tr, series, compress_tsv=None, min_contacts: int = 3) -> dict:
    """The :data:`jampy.io.record.PACKING` attributes of a system, from frame 0 of its shear."""
    pos, box = tr.frame(0)
    d = tr.diameters
    ratt, info = find_rattlers(pos, d, box, min_contacts=min_contacts, return_info=True)
    out = {
        "phi": float(np.pi / 4 * np.sum(d**2) / box.area),
        "box_area": float(box.area),
        "pressure_0": float(series["pressure"][0]),
        "shear_stress_0": float(series["shear_stress"][0]),
        "contact_number": float(info["contacts"][~ratt].mean()) if (~ratt).any() else 0.0,
        "rattler_fraction": float(ratt.mean()),
        "shear_modulus": shear_modulus(series["strain"], series["shear_stress"], series["converged"]),
        "shear_fire_iterations": int(np.nansum(series["fire_iterations"])),
        "compression_steps": -1, "compression_fire_iterations": -1, "compression_affine_starts": -1,
    }
    if compress_tsv is not None and Path(compress_tsv).exists():
        c = read_record(compress_tsv)
        out["compression_steps"] = int(len(c["converged"]))
        out["compression_affine_starts"] = len(shear_nc.affine_starts(compress_tsv))
        if "fire_iterations" in c:
            out["compression_fire_iterations"] = int(np.sum(c["fire_iterations"]))
    return out


def benchmark_cost(benchmarks: dict) -> dict:
    """``cpu_s_<stage>``, ``wall_s_<stage>`` from Snakemake benchmark files ``{stage: path}`` (NaN if absent).

    A stage may be given several files (the window chunks of one system): their times are summed."""
    out = {k: float("nan") for k in rec_io.COST}
    for stage, paths in benchmarks.items():
        paths = [paths] if isinstance(paths, (str, Path)) else list(paths)
        cpu = wall = 0.0
        found = False
        for p in paths:
            if p is None or not Path(p).exists():
                continue
            row = benchmark.last_row(p)
            if row:
                found = True
                cpu += benchmark.cpu_seconds(row)
                wall += benchmark.wall_seconds(row)
        if found:
            out[f"cpu_s_{stage}"], out[f"wall_s_{stage}"] = cpu, wall
    return out


def with_earlier_runs(cost: dict, compress_tsv=None, shear_attrs=None) -> dict:
    """``cost`` (:func:`benchmark_cost`) plus the killed runs of a resumed compression (the ``#
    earlier_runs`` line of ``compress_tsv``) and of a resumed shear (``shear_earlier_*`` of shear.nc's
    attributes ``shear_attrs``), which the Snakemake benchmarks, holding each job's last run only,
    leave out. A stage without a benchmark stays NaN."""
    out = dict(cost)
    earlier = {"jam": benchmark.earlier_runs(compress_tsv) if compress_tsv and Path(compress_tsv).exists() else None,
               "shear": ({k: float(shear_attrs[f"shear_earlier_{k}"]) for k in ("runs", "cpu_s", "wall_s")}
                         if shear_attrs and "shear_earlier_runs" in shear_attrs else None)}
    for stage, e in earlier.items():
        if e:
            out[f"cpu_s_{stage}"] += e["cpu_s"]
            out[f"wall_s_{stage}"] += e["wall_s"]
    return out


def make_record(cfg: dict, shear_path, out_path, *, analysis_path=None, compress_tsv=None,
                benchmarks: dict | None = None, log=None) -> Path:
    """Write the record of one system; the analysis stage if ``analysis_path`` is given.

    Refuses (``RecordError``, before any work) inputs that do not belong together
    (:func:`check_inputs`), and a system whose run folder holds a ``jammed.data`` or ``compress.tsv`` other
    than its kept packing's (:func:`seeds_to_unpack`).
    """
    shear_path = Path(shear_path)
    with ShearTrajectory(shear_path) as tr:
        sa = tr.attrs()
        an = check_inputs(cfg, shear_path, sa, analysis_path)
        seed = int(shear_nc.attribute(sa, "seed"))
        # a system compressed again next to its kept packing would be recorded as the committed one (a packing of
        # another configuration in records.dir is not this system's)
        if packing_path(cfg, seed).exists():
            from jampy.io.packing import PackingError

            try:
                state = _packing_state(cfg, shear_path.parent.parent, seed)
            except PackingError:
                state = None
            if state is False:
                raise _not_the_kept_packing(cfg, shear_path.parent.parent, [seed])
        want = jconfig.simulation_hash(cfg)
        series = _shear_series(tr)
        certificates = _certificates(tr)
        props = packing_properties(tr, series, compress_tsv, cfg["analysis"]["min_contacts"])
        n = len(tr.diameters)
        attrs = {
            "record_stage": "analysis" if analysis_path is not None else "simulation",
            "seed": seed, "n_atoms": n, "run_name": cfg["run_name"],
            "config": json.dumps(jconfig.job_config(cfg), sort_keys=True),
            "config_hash": want,
            "analysis_hash": jconfig.analysis_hash(cfg),
            "jampy_version": str(sa.get("jampy_version", "")), "lammps_version": str(sa.get("lammps_version", "")),
            "cpu_model": str(sa["cpu_model"]),  # the shear's machine ("": not recorded, jampy.io.shear_nc)
            "source_shear": rec_io.file_identity(shear_path),
            "shear_modulus_steps": SHEAR_MODULUS_STEPS,
            "minima": "certified" if certificates else "fire",
            **props, **with_earlier_runs(benchmark_cost(benchmarks or {}), compress_tsv, sa),
        }
        from jampy import __version__

        attrs["jampy_version"] = __version__
        state = None
        if analysis_path is not None:
            attrs["source_analysis"] = rec_io.file_identity(analysis_path)
            t = int(an["event_frame"])
            if t >= 0:
                pos, box = tr.frame(t)
                state = (pos, (box.lx, box.ly, box.xy), tr.diameters)
        else:
            a = jconfig.settings(cfg).analysis
            plan = plan_events(series["strain"], series["shear_stress"], series["potential_energy"],
                               series["converged"].astype(bool), props["box_area"], a)
            q = plan["qual_events"]
            attrs.update(status=plan["status"], reason=plan["reason"],
                         event_frame=-1 if plan["t_ev"] is None else int(plan["t_ev"]),
                         n_events_qualifying=len(q),
                         first_event_strain=float(series["strain"][q[0]]) if len(q) else math.nan,
                         n_unconverged_frames=int((series["converged"] == 0).sum()),
                         compression_unconverged_steps=int(sa["compression_unconverged_steps"]),
                         event_dpe=float(plan["dpe"][plan["t_ev"]]) if plan["t_ev"] is not None else math.nan,
                         qualifying_event_frames=np.asarray(q, dtype="i4"))
    out = rec_io.write(out_path, attrs=attrs, shear=series, event_frame_state=state, analysis_path=analysis_path,
                       certificates=certificates)
    if log is not None:
        log.info("wrote %s (stage %s, %.2f MB)", out, attrs["record_stage"], Path(out).stat().st_size / 1e6)
    return out


def check_inputs(cfg: dict, shear_path, shear_attrs: dict, analysis_path=None) -> dict | None:
    """Refuse (``RecordError``, one line naming the files) inputs of a record that do not belong together.

    Refused: a ``shear.nc`` in a folder ``seed<K>`` that holds another seed's trajectory, or simulated
    with another configuration than ``cfg``; an ``analysis.nc`` of another seed or simulation than
    the ``shear.nc``, or analysed with another analysis configuration than ``cfg``.

    Returns
    -------
    dict or None
        The attributes of ``analysis.nc`` (None without ``analysis_path``).
    """
    inputs.check_trajectory(shear_path, shear_attrs, cfg, strict=True, error=rec_io.RecordError)
    if analysis_path is None:
        return None
    an = analysis_nc.read(analysis_path)["attrs"]
    inputs.check_analysis(analysis_path, an, shear_path, shear_attrs, cfg, strict=True, error=rec_io.RecordError)
    return an


def recorded_seeds(cfg: dict) -> list[int]:
    """Seeds of the ensemble whose analysed record exists in ``records.dir`` (the workflow skips them).

    Raises ``RecordError`` for a record there of another simulation configuration or seed (one
    line naming the file): records of different runs are never mixed.
    """
    out = []
    want = jconfig.simulation_hash(cfg)
    for seed in jconfig.seeds(cfg):
        path = record_path(cfg, seed)
        if not path.exists():
            continue
        at = rec_io.read(path)["attrs"]
        if int(at["seed"]) != seed:  # seed, config_hash and record_stage: required by the reader
            raise rec_io.RecordError(f"{path}: the record of seed {at['seed']}, not {seed}")
        if str(at["config_hash"]) != want:
            raise rec_io.RecordError(f"{path}: a record of simulation configuration {at['config_hash']}, this "
                                     f"run's is {want}: give records.dir another folder or restore the configuration")
        if at["record_stage"] != "analysis":
            raise rec_io.RecordError(f"{path}: a {at['record_stage']}-stage record under the analysed record's "
                                     f"name: rename it to {record_path(cfg, seed, 'simulation').name}")
        if at.get("record_stage") == "analysis":
            mine = jconfig.analysis_hash(cfg)
            if str(at.get("analysis_hash")) != mine:
                raise rec_io.RecordError(f"{path}: analysed with analysis configuration {at.get('analysis_hash')}, "
                                         f"this run's is {mine}: give records.dir another folder")
            out.append(seed)
    return out


#: the event attributes of an analysis record (:data:`jampy.io.analysis_nc.ATTRIBUTES`) that :func:`format_records`
#: tabulates per analysed system
ANALYSIS_RESULTS = ("omega_c", "omega2_c", "spearman", "critical_overlap", "max_overlap_mode", "n_unstable_excluded")


def read_summary(path) -> dict:
    """The per-system numbers of one record (either stage) for the ensemble event statistics."""
    r = rec_io.read(path)
    at, sh = r["attrs"], r["shear"]
    row = {k: at[k] for k in ("seed", "n_atoms", "record_stage", "status", "reason", "event_frame",
                                  "n_events_qualifying", "first_event_strain", *rec_io.PACKING, *rec_io.COST)}
    row["path"] = str(path)
    row["config_hash"], row["analysis_hash"] = at["config_hash"], at["analysis_hash"]
    row["record_mb"] = Path(path).stat().st_size / 1e6
    # what the analysis found at the selected event (analysis records with one; otherwise the values that stand
    # for "not computed", jampy.io.analysis_nc.ATTRIBUTE_DEFAULTS)
    analysed = at["record_stage"] == "analysis" and at["status"] == "ok"
    for k in (*ANALYSIS_RESULTS, *analysis_nc.FLOW_ATTRS):
        row[k] = at[k] if analysed else analysis_nc.ATTRIBUTE_DEFAULTS[k]
    row["n_snapshots"] = r["n_snapshots"]
    sig = sh["shear_stress"]
    k = np.flatnonzero(sig >= 0)
    row["strain_sigma_nonnegative"] = float(sh["strain"][k[0]]) if len(k) else math.nan
    dpe = np.diff(sh["potential_energy"])
    ef = row["event_frame"]
    has_event = ef is not None and ef >= 0
    row["event_dpe"] = float(dpe[ef]) if has_event else math.nan
    row["event_strain"] = float(sh["strain"][ef]) if has_event else math.nan
    row["max_drop"] = float(-dpe.min()) if len(dpe) else math.nan
    row["config"] = jconfig.with_implicit(json.loads(at["config"]))
    a = jconfig.settings(row["config"]).analysis
    area = row["box_area"] = float(at["box_area"])
    # the frames the analysis decomposes (the union of the analysed events' windows), for the selected
    # event alone and with analysis.every_event: what every_event would cost; and the non-negligible
    # events at sigma_xy >= 0 as the record's own analysis settings plan them (either stage)
    for key, every in (("frames_selected_event", False), ("frames_every_event", True)):
        plan = plan_events(sh["strain"], sig, sh["potential_energy"], sh["converged"].astype(bool), area,
                           dataclasses.replace(a, every_event=every))
        row[key] = len(plan["todo"])
    # non-negligible drops whatever the sign of sigma_xy(t), elastic unloading against a negative stress left out
    row["n_events_all"] = len(plan["sig_events"])
    row["qualifying_event_frames"] = [int(x) for x in plan["qual_events"]]
    row["abs_shear_stress_0"] = abs(float(row["shear_stress_0"]))
    row["strain_at_nonnegative_stress"] = eligible_strain(sh["strain"], sig, sh["converged"].astype(bool))
    row["strain_final"] = float(sh["strain"][-1])
    # frames that are saddle points although FIRE converged (analysis records: their per-frame lowest modes)
    row["event_frames_all"] = [int(x) for x in plan["sig_events"]]
    row["frames_not_minima"] = None
    if r["lowest_omega2"] is not None and math.isfinite(r["omega2_max_event"]):
        row["frames_not_minima"] = [int(x) for x in frames_not_minima(r["lowest_omega2"], sh["converged"],
                                                                       r["omega2_max_event"])]
        row["frames_checked"] = int(np.count_nonzero(sh["converged"]))
    return row


def add_frame_t_flow(path, *, max_steps: int | None = None, force: bool = False, log=None) -> dict | None:
    """Add the gradient flow's verdict on the selected frame t (:data:`jampy.io.analysis_nc.FLOW_ATTRS`) to an
    analysed record written before the analysis computed it, from the record's own frame t (kept at full
    precision) and its own ``analysis.event_threshold``.

    Parameters
    ----------
    path : path-like
        An analysis record (``records.dir/seed<K>.nc``).
    max_steps : int, optional
        The flow's step cap (default: the record's ``analysis.flow_check_steps``, or its schema default).
    force : bool
        Redo a record that has a verdict already (otherwise it is left as it is and None returned).

    Returns
    -------
    dict or None
        The attributes written; None for a record left alone (a verdict there, no selected event).
    """
    from jampy.pipeline.system import frame_t_flow

    r = rec_io.read(path)
    at = r["attrs"]
    lg = as_logger(log, f"{path}: seed {at['seed']}")
    if at["record_stage"] != "analysis" or int(at["event_frame"]) < 0 or r["event_state"] is None:
        lg.info("no analysed selected event, nothing to test")
        return None
    if at["frame_t_flow"] != "not tested" and not force:
        lg.info(f"frame t already has a verdict ({at['frame_t_flow']}); --force redoes it")
        return None
    cfg = jconfig.with_implicit(json.loads(at["config"]))
    a = jconfig.settings(cfg).analysis
    if max_steps is not None:
        a = dataclasses.replace(a, flow_check_steps=int(max_steps))
    if a.flow_check_steps <= 0:
        raise rec_io.RecordError(f"{path}: a step cap of {a.flow_check_steps} tests nothing (give --max-steps > 0)")
    pos, cell, diam = r["event_state"]
    attrs = frame_t_flow((pos, Box(*cell)), diam, a, progress=lg.info)
    rec_io.add_attributes(path, attrs, entries=_selected_flow_entries(path, attrs))
    lg.info("written")
    return attrs


def _selected_flow_entries(path, attrs: dict) -> dict:
    """The selected event's entries of the per-event verdicts (analysis.nc ``all_event_flow*``), kept equal to its
    ``frame_t_flow`` attributes; empty for a record without them."""
    return rec_io.selected_event_entries(path, {"all_event_flow": analysis_nc.FLOW_CODES[attrs["frame_t_flow"]],
                                                "all_event_flow_steps": int(attrs["frame_t_flow_steps"]),
                                                "all_event_flow_fall": float(attrs["frame_t_flow_fall"])})


def eligible_strain(strain, sigma, converged) -> float:
    """The strain over which an event is eligible (the paper's sign rule): the sum of the AQS steps t -> t + 1
    that start at sigma_xy(t) >= 0 between two converged frames."""
    strain, sigma, ok = np.asarray(strain, float), np.asarray(sigma, float), np.asarray(converged, bool)
    step = (sigma[:-1] >= 0) & ok[:-1] & ok[1:]
    return float(np.sum(np.diff(strain)[step]))


def eligible_event_rate(counts, strains, n_reference: int = 100) -> dict:
    """Eligible events as a Poisson process in strain, pooled over systems.

    Parameters
    ----------
    counts : array_like of int
        Non-negligible events at sigma_xy >= 0 of each system.
    strains : array_like of float
        Each system's :func:`eligible_strain` (the exposure).
    n_reference : int
        A number of systems for ``p_all_reference`` (the paper's 100).

    Returns
    -------
    dict
        ``rate`` (events per unit strain: sum of counts / sum of strains), ``events``, ``strain``,
        ``expected_without`` (sum over systems of exp(-rate x own strain): the systems expected to have
        no eligible event), ``observed_without``, ``p_without`` (expected_without / n),
        ``p_all_reference`` ((1 - p_without) ** n_reference) and ``dispersion`` (variance / mean of the
        counts, 1 for a Poisson process; NaN for fewer than 2 systems).
    """
    c, x = np.asarray(counts, float), np.asarray(strains, float)
    n, total, exposure = len(c), float(c.sum()), float(x.sum())
    rate = total / exposure if exposure > 0 else math.nan
    expected = float(np.sum(np.exp(-rate * x))) if n and exposure > 0 else math.nan
    p = expected / n if n else math.nan
    return {"rate": rate, "events": int(total), "strain": exposure, "expected_without": expected,
            "observed_without": int(np.sum(c == 0)), "p_without": p, "p_all_reference": (1.0 - p) ** n_reference,
            "n_reference": n_reference,
            "dispersion": float(c.var(ddof=1) / c.mean()) if n > 1 and c.mean() > 0 else math.nan}


@dataclass
class RecordedCurve:
    """One record's stress-strain curve and event plan (figure S1 of every sheared system)."""

    seed: int
    status: str
    event_frame: int
    strain: np.ndarray
    shear_stress: np.ndarray
    dpe: np.ndarray

    @property
    def ok(self) -> bool:
        """The event plan selected an event that the analysis takes (status ok)."""
        return self.status == "ok"


def recorded_curves(paths) -> tuple[list[RecordedCurve], float]:
    """The curves of records of one run (either stage, seed order) and the run's event threshold (eps)."""
    records = [(p, rec_io.read(p)) for p in paths]
    check_same_run([{"seed": r["attrs"]["seed"], "path": str(p), "config_hash": r["attrs"].get("config_hash")}
                    for p, r in records])
    curves, thr = [], None
    for _, r in records:
        at, sh = r["attrs"], r["shear"]
        if thr is None:
            thr = jconfig.settings(json.loads(at["config"])).analysis.event_threshold
        curves.append(RecordedCurve(seed=int(at["seed"]), status=str(at.get("status", "")),
                                    event_frame=int(at.get("event_frame", -1)), strain=np.asarray(sh["strain"], float),
                                    shear_stress=np.asarray(sh["shear_stress"], float),
                                    dpe=np.diff(np.asarray(sh["potential_energy"], float))))
    return sorted(curves, key=lambda c: c.seed), thr


def check_same_run(rows) -> None:
    """Refuse records of different simulation or analysis configurations (``config_hash``, ``analysis_hash``,
    where the rows have it) or duplicated seeds (one line, both files)."""
    by_seed, hashes, analyses = {}, {}, {}
    for r in rows:
        if r["seed"] in by_seed:
            raise rec_io.RecordError(f"{by_seed[r['seed']]} and {r['path']} are both seed {r['seed']}")
        by_seed[r["seed"]] = r["path"]
        hashes.setdefault(r["config_hash"], r["path"])
        if "analysis_hash" in r:
            analyses.setdefault(r["analysis_hash"], r["path"])
    if len(hashes) > 1:
        (h1, p1), (h2, p2) = list(hashes.items())[:2]
        raise rec_io.RecordError(f"{p1} (configuration hash {h1}) and {p2} ({h2}) are of different simulations")
    if len(analyses) > 1:
        (h1, p1), (h2, p2) = list(analyses.items())[:2]
        raise rec_io.RecordError(f"{p1} (analysis hash {h1}) and {p2} ({h2}) are of different analysis "
                                 "configurations: one folder of records holds one analysis")


def _mean_sem(x) -> tuple[float, float, int]:
    x = np.asarray([v for v in x if v is not None and np.isfinite(v)], dtype=float)
    if len(x) == 0:
        return (math.nan, math.nan, 0)
    return (float(x.mean()), float(x.std(ddof=1) / np.sqrt(len(x))) if len(x) > 1 else math.nan, len(x))


def summarise_records(paths) -> dict:
    """Event and packing statistics of an ensemble of records (either stage), checked to be one run.

    Returns ``{"rows": per-system rows, "stats": {...}}``: the fraction of systems with a selectable
    event (the paper's rule: a PE drop starting at sigma_xy >= 0 within the strain range) and with a
    non-negligible one (drop > event_threshold), each with its 95 % Wilson interval; events per
    system, first-event strain, sigma_xy(0), phi, z, G (mean, SEM, n); CPU per stage; ``headline``, our
    numbers beside the paper's main-text statements (:func:`jampy.pipeline.headline.headline`).
    """
    rows = sorted((read_summary(p) for p in paths), key=lambda r: int(r["seed"]))
    check_same_run(rows)
    n = len(rows)
    done = _analysed(rows)
    sel = sum(int(r["event_frame"]) >= 0 for r in rows)
    sig = sum(int(r["n_events_qualifying"]) > 0 for r in rows)
    stats = {
        "n_systems": n,
        "n_analysed": sum(r["record_stage"] == "analysis" for r in rows),
        "selectable": (sel, wilson_interval(sel, n)),
        "non_negligible": (sig, wilson_interval(sig, n)),
        "events_per_system": _mean_sem([r["n_events_qualifying"] for r in rows]),
        "first_event_strain": _mean_sem([r["first_event_strain"] for r in rows]),
        "events_all_per_system": _mean_sem([r["n_events_all"] for r in rows]),
        "frames_selected_event": _mean_sem([r["frames_selected_event"] for r in rows]),
        "frames_every_event": _mean_sem([r["frames_every_event"] for r in rows]),
        "shear_stress_0": _mean_sem([r["shear_stress_0"] for r in rows]),
        "abs_shear_stress_0": _mean_sem([r["abs_shear_stress_0"] for r in rows]),
        "negative_start": sum(r["shear_stress_0"] < 0 for r in rows),
        "strain_sigma_nonnegative": _mean_sem([r["strain_sigma_nonnegative"] for r in rows]),
        **{k: _mean_sem([r[k] for r in rows]) for k in ("phi", "contact_number", "shear_modulus", "rattler_fraction",
                                                        "pressure_0")},
        # the analysis cost of a system without a selectable event (nothing to diagonalise) is left out
        **{k: _mean_sem([r[k] for r in rows if not k.endswith("_analyse") or int(r["event_frame"]) >= 0])
           for k in rec_io.COST},
        **{k: _mean_sem([r[k] for r in done]) for k in ("omega_c", "spearman", "critical_overlap")},
        "critical_mode_overlaps_most": sum(int(r["max_overlap_mode"]) == 0 for r in done),
        "not_minima": _not_minima_stats(done),
        "frame_t_flow": {v: sum(str(r["frame_t_flow"]) == v for r in done) for v in FLOW_VERDICTS},
        "event_rate": eligible_event_rate([r["n_events_qualifying"] for r in rows],
                                          [r["strain_at_nonnegative_stress"] for r in rows]),
        "headline": _headline(done, n_selected=sel, n_systems=n),
    }
    return {"rows": rows, "stats": stats}


def _headline(done, *, n_selected: int, n_systems: int) -> list[dict]:
    """:func:`jampy.pipeline.headline.headline` of the analysed records with a selected event ``done`` that hold
    the rank curves (:func:`jampy.io.record.holds_ranks`; the n of each row counts them)."""
    from jampy.pipeline.ensemble import load_system
    from jampy.pipeline.headline import headline

    return headline([load_system(r["path"]) for r in done if rec_io.holds_ranks(r["path"])], n_selected=n_selected,
                    n_systems=n_systems)


#: the verdicts of the gradient flow from frame t (analysis.nc ``frame_t_flow``)
FLOW_VERDICTS = ("minimum", "not a minimum", "undecided", "not tested")


def _flow_cell(r: dict) -> str:
    """``not a minimum (5 000 steps)``: the gradient flow's verdict on a system's frame t."""
    v = str(r["frame_t_flow"])
    return v if v == "not tested" else f"{v} ({int(r['frame_t_flow_steps']):,} steps)".replace(",", " ")


def _flow_line(counts: dict, n: int) -> list[str]:
    """The summary sentence of the gradient flow's verdicts on the selected frames t."""
    if counts["not tested"] == n:
        return []
    return ["", "The selected frame t by the gradient flow from it (analysis.flow_check_steps; jampy flow-check "
                f"adds it to an older record): a minimum in {counts['minimum']}, not a minimum (it falls by more "
                f"than event_threshold: past the instability) in {counts['not a minimum']}, undecided within the "
                f"step cap in {counts['undecided']}" + (f", not tested in {counts['not tested']}"
                                                         if counts["not tested"] else "") + f" (of {n})."]


def _not_minima_stats(done) -> dict:
    """Totals of :func:`frames_not_minima` over the analysed systems whose records hold every frame's lowest modes:
    frames checked (FIRE-converged) and not minima; non-negligible events of any sign, those whose frame t is not a
    minimum, and the selected events among them."""
    rows = [r for r in done if r["frames_not_minima"] is not None]
    nm = [set(r["frames_not_minima"]) for r in rows]
    return {"systems": len(rows), "frames": sum(r["frames_checked"] for r in rows),
            "not_minima": sum(len(x) for x in nm), "events": sum(len(r["event_frames_all"]) for r in rows),
            "events_not_minima": sum(len(x & set(r["event_frames_all"])) for x, r in zip(nm, rows)),
            "selected_not_minima": sum(int(r["event_frame"]) in x for x, r in zip(nm, rows))}


def _not_minima_cell(r: dict) -> str:
    """``3 (t: 937)``: a system's frames that are not minima and the event frames t among them; n/a for a record
    without every frame's lowest modes."""
    if r["frames_not_minima"] is None:
        return "n/a"
    ev = sorted(set(r["frames_not_minima"]) & set(r["event_frames_all"]))
    return f"{len(r['frames_not_minima'])}" + (f" (t: {', '.join(map(str, ev))})" if ev else "")


def _analysed(rows) -> list[dict]:
    """The rows of analysis records with a selected event."""
    return [r for r in rows if r["record_stage"] == "analysis" and int(r["event_frame"]) >= 0]


def _rate_rows(r: dict, n: int) -> list[tuple[str, str]]:
    """The :func:`eligible_event_rate` rows (quantity, value) of :func:`format_records`."""
    return [("non-negligible events per unit strain at sigma_xy >= 0 (pooled, as a Poisson process in strain)",
             f"{r['rate']:.4g} ({r['events']} events over {r['strain']:.4g} of strain)"),
            ("systems expected without one at that rate (sum of exp(-rate x each system's strain at sigma_xy >= 0))",
             f"{r['expected_without']:.3g} of {n} ({100 * r['p_without']:.2g} % per system; observed "
             f"{r['observed_without']}); all of {r['n_reference']} with one: probability {r['p_all_reference']:.2g}"),
            ("variance / mean of the events per system (1 for a Poisson process)", f"{r['dispersion']:.3g}")]


def _sci(m: float, e: float) -> str:
    """``(1.4 ± 0.3)e-4``: a mean and its SEM on the mean's power of ten."""
    if not (math.isfinite(m) and m != 0):
        return f"{m:.2g} ± {e:.2g}"
    p = math.floor(math.log10(abs(m)))
    return f"({m / 10**p:.1f} ± {e / 10**p:.1f})e{p}"


def size_trend_row(summary: dict) -> str:
    """One row of the size-trend table (docs/results/reproduction.md, "Events", the size trend) from
    :func:`summarise_records`, its columns: N, systems, selectable, events at sigma_xy >= 0 per system, events of
    any sign (elastic unloading left out), the latter per 1000 particles, mean abs(sigma_xy(0)), the strain where
    sigma_xy first >= 0 and the first event strain (mean ± SEM)."""
    st, rows = summary["stats"], summary["rows"]
    sizes = {int(r["n_atoms"]) for r in rows}
    if len(sizes) != 1:
        raise rec_io.RecordError(f"records of several system sizes {sorted(sizes)}: a size-trend row is one N")
    n_part, n = sizes.pop(), st["n_systems"]
    ev, ev_all = st["events_per_system"], st["events_all_per_system"]
    cells = [str(n_part), str(n), f"{st['selectable'][0]}/{n}", f"{ev[0]:.2f} ± {ev[1]:.2f}",
             f"{ev_all[0]:.2f} ± {ev_all[1]:.2f}", f"{1000 * ev_all[0] / n_part:.1f}",
             _sci(*st["abs_shear_stress_0"][:2]),
             "{:.4f} ± {:.4f}".format(*st["strain_sigma_nonnegative"][:2]),
             "{:.4f} ± {:.4f}".format(*st["first_event_strain"][:2])]
    return "| " + " | ".join(cells) + " |"


def _ms(stat, fmt: str = ".4g", sem_fmt: str | None = None) -> str:
    """``mean ± SEM (n = k)`` of a :func:`_mean_sem` triple (the SEM in ``sem_fmt``, default ``fmt``); "n/a" for
    n = 0."""
    m, e, k = stat
    return f"{m:{fmt}} ± {e:{sem_fmt or fmt}} (n = {k})" if k else "n/a"


#: the parts of :func:`format_records`, in order, and their headings
RECORDS_SECTIONS = {
    "brief": "The paper's main-text statements and ours, in short",
    "paper": "The paper's main-text statements and ours",
    "events": "Events and packings",
    "systems": "Systems",
    "analysed": "Analysed systems",
}

#: the paper's statement beside a row of the events table (the rows without one have none)
PAPER_EVENTS = {"selectable": "100 of 100 systems (N = 2500)"}


def format_records(summary: dict, sections=None, headings: bool = True) -> str:
    """The Markdown of :func:`summarise_records`: the paper's statements beside ours, the ensemble statistics,
    one row per system, what the analysis found per analysed system.

    Parameters
    ----------
    summary : dict
        :func:`summarise_records` output.
    sections : sequence of str, optional
        Keys of :data:`RECORDS_SECTIONS` to print, in that order (default all but "brief", the short form of
        "paper"; a section with nothing to say, e.g. "analysed" for simulation records, is left out).
    headings : bool
        A ``##`` heading per section (:data:`RECORDS_SECTIONS`).
    """
    sections = [k for k in RECORDS_SECTIONS if k != "brief"] if sections is None else list(sections)
    unknown = [x for x in sections if x not in RECORDS_SECTIONS]
    if unknown:
        raise ValueError(f"unknown section {unknown[0]!r} (known: {', '.join(RECORDS_SECTIONS)})")
    from jampy.pipeline.headline import brief_table

    parts = {"brief": lambda summary: brief_table(summary["stats"].get("headline") or []), "paper": _paper_rows, "events": _events_rows, "systems": _system_rows, "analysed": _analysed_rows}
    out = []
    for key in sections:
        body = parts[key](summary)
        if not body:
            continue
        if out:
            out.append("")
        out += ([f"## {RECORDS_SECTIONS[key]}", ""] if headings else []) + body
    return "\n".join(out)


def _paper_rows(summary: dict) -> list[str]:
    """The headline table: each of the paper's main-text statements beside our number."""
    rows = summary["stats"].get("headline") or []
    if not rows:
        return []
    return (["| quantity | the paper (N = 2500, 100 systems) | ours (mean ± SEM over systems) |", "| --- | --- | --- |"]
            + [f"| {r['quantity']} | {r['paper']} | {r['ours']} |" for r in rows])


def _events_rows(summary: dict) -> list[str]:
    """The ensemble statistics of every record, the paper's statement beside the row that has one."""
    st = summary["stats"]

    def ms(key, fmt=".4g"):
        return _ms(st[key], fmt)

    n = st["n_systems"]
    (s, (lo, hi)), (q, (qlo, qhi)) = st["selectable"], st["non_negligible"]
    rows = [("systems", f"{n} ({st['n_analysed']} analysed)"),
            ("with a selectable event (PE drop at sigma_xy >= 0)", f"{s}/{n} = {s / n:.2f}, 95 % CI [{lo:.2f}, {hi:.2f}]",
             PAPER_EVENTS["selectable"]),
            ("with a non-negligible one (drop > event_threshold)", f"{q}/{n} = {q / n:.2f}, 95 % CI [{qlo:.2f}, {qhi:.2f}]"),
            ("non-negligible events per system", ms('events_per_system', '.3g')),
            ("non-negligible events per system, any sign of sigma_xy (elastic unloading at sigma_xy < 0 left out)",
             ms('events_all_per_system', '.3g')),
            ("strain of the first non-negligible event", ms('first_event_strain')),
            ("frames analysed per system: selected event; every event (analysis.every_event)",
             f"{ms('frames_selected_event', '.4g')}; {ms('frames_every_event', '.4g')}"),
            ("sigma_xy(gamma = 0) (eps/d^2)", f"{ms('shear_stress_0')}; {st['negative_start']}/{n} negative"),
            ("abs(sigma_xy(gamma = 0)) (eps/d^2)", ms('abs_shear_stress_0')),
            ("strain where sigma_xy first >= 0", ms('strain_sigma_nonnegative')),
            *_rate_rows(st["event_rate"], n),
            ("phi", ms('phi', '.5f')), ("z (non-rattlers)", ms('contact_number')),
            ("rattler fraction", ms('rattler_fraction', '.3g')),
            ("G (eps/d^2, first 10 AQS steps)", ms('shear_modulus')),
            *((f"CPU {k.removeprefix('cpu_s_')} (min per system{' with a selected event' if 'analyse' in k else ''})",
               f"{st[k][0] / 60:.1f} ± {st[k][1] / 60:.1f} (n = {st[k][2]})") for k in rec_io.COST
              if k.startswith("cpu_s_") and st[k][2])]
    return (["| quantity | value | the paper |", "| --- | --- | --- |"]
            + [f"| {r[0]} | {r[1]} | {r[2] if len(r) > 2 else ''} |" for r in rows])


def _system_rows(summary: dict) -> list[str]:
    """One row per record: its stage, selected event, events and packing."""
    out = ["| seed | stage | event frame | PE drop (eps) | non-negligible events | first event strain | "
           "sigma_xy(0) | phi | z | G |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in summary["rows"]:
        out.append(f"| {r['seed']} | {r['record_stage']} | {r['event_frame']} | {-r['event_dpe']:.3g} | "
                   f"{r['n_events_qualifying']} | {r['first_event_strain']:.5g} | {r['shear_stress_0']:.3g} | "
                   f"{r['phi']:.5f} | {r['contact_number']:.4f} | {r['shear_modulus']:.4g} |")
    return out


def _analysed_rows(summary: dict) -> list[str]:
    """:func:`format_records`' part on the analysed systems: what the analysis found at each selected event
    (nothing where no record has been analysed)."""
    st, done = summary["stats"], _analysed(summary["rows"])
    if not done:
        return []

    def ms(key):
        return _ms(st[key], ".3g", ".2g")

    out = [f"Analysed systems with a selected event ({len(done)}): omega_C {ms('omega_c')} tau^-1; Spearman "
               f"rho of critical-mode participation and D2min (top D2min fraction) {ms('spearman')}; overlap of the "
               f"critical mode with the event's non-affine displacement {ms('critical_overlap')}; the critical mode "
               f"is the lowest mode that overlaps most in {st['critical_mode_overlaps_most']} of {len(done)}.",
           *_not_minima_line(st["not_minima"]), *_flow_line(st["frame_t_flow"], len(done)), "",
           "| seed | event frame | strain | window snapshots | unstable excluded | omega_C (tau^-1) | omega_C^2 | "
           "Spearman rho | critical-mode overlap | mode overlapping most (0 = critical) | frames not minima "
           "(event frames t) | frame t by the gradient flow | CPU analyse (min) | record (MB) |", "| --- " * 14 + "|"]
    for r in done:
        out.append(f"| {r['seed']} | {r['event_frame']} | {r['event_strain']:.5g} | {r['n_snapshots']} | "
                   f"{r['n_unstable_excluded']} | {r['omega_c']:.3g} | {r['omega2_c']:.3g} | {r['spearman']:.2f} | "
                   f"{r['critical_overlap']:.2f} | {r['max_overlap_mode']} | {_not_minima_cell(r)} | {_flow_cell(r)} | "
                   f"{r['cpu_s_analyse'] / 60:.0f} | {r['record_mb']:.1f} |")
    return out


def _not_minima_line(nm: dict) -> list[str]:
    """The summary sentence of :func:`_not_minima_stats` (none where no record holds every frame's lowest modes)."""
    if not nm["systems"]:
        return []
    return ["", f"Frames that FIRE reports converged but that are not minima (lowest eigenvalue below "
                f"-{NOT_MINIMUM_REL_TOL:g} ||D||_2): {nm['not_minima']} of {nm['frames']} in {nm['systems']} analysed "
                f"systems; {nm['events_not_minima']} of their {nm['events']} non-negligible events (any sign of "
                f"sigma_xy) start from one, {nm['selected_not_minima']} of them selected events."]


def records_config(paths) -> dict:
    """The validated configuration an ensemble of records was run with, from their own ``config`` attribute
    (:func:`jampy.config.job_config` of the run; the report section at its defaults), so that a folder of
    records needs no configuration file. Refuses (``RecordError``, both files named) records of different
    configurations."""
    paths = [Path(p) for p in paths]
    if not paths:
        raise rec_io.RecordError("no records given")
    first = None
    for p in paths:
        at = analysis_nc.read_attrs(p)
        key = (str(at.get("config_hash")), str(at.get("analysis_hash")))
        if first is None:
            first, cfg_json, src = key, str(at["config"]), p
        elif key != first:
            raise rec_io.RecordError(f"{src} (configuration {first[0]}, analysis {first[1]}) and {p} ({key[0]}, "
                                     f"{key[1]}) are records of different configurations")
    return jconfig.validate(jconfig.with_implicit(json.loads(cfg_json)))


def analysed_records(folder) -> list[Path]:
    """The analysed records ``seed<K>.nc`` of a folder (:func:`jampy.pipeline.ensemble.system_files`), in the
    order of their seeds (1, 2, ..., 10, not 1, 10, 2)."""
    from jampy.pipeline import ensemble

    return sorted(ensemble.system_files(folder), key=lambda p: seed_of(p.name, ".nc") or 0)


def flow_check(records, *, max_steps=None, force=False, log=None) -> None:
    """``jampy flow-check``: the gradient flow's verdict on frame t added to each analysed record of ``records``
    (:func:`add_frame_t_flow`, progress to ``log``, default stdout); ``ConfigError`` naming those that are not
    files, before any flow runs."""
    import sys

    paths = [Path(p) for p in records]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise jconfig.ConfigError(f"no such record: {', '.join(missing)}")
    for p in paths:
        add_frame_t_flow(p, max_steps=max_steps, force=force, log=sys.stdout if log is None else log)
