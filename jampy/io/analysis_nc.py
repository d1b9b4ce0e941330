"""``analysis.nc``: the per-system analysis file, one layout for writing and reading.

:data:`SERIES` lists the variables every file has (per-frame series, events);
:data:`EVENT` those of a system with a selected event (``status == "ok"``);
:data:`ATTRIBUTES` the global attributes. :func:`write` and :func:`read` both
work from these tables, and docs/reference/outputs.md documents the same names (a test
checks that every name here appears there).
"""

from __future__ import annotations

from pathlib import Path

import netCDF4
import numpy as np

from jampy.io import formats, identity
from jampy.physics import predictors
from jampy.vocabulary import DEFINITIONS, METRICS, TIE_RULES

#: name -> (netCDF type, dimensions, units, description); present in every file
SERIES = {
    "strain": ("f8", ("frame",), "1", "shear strain gamma of the frame"),
    "shear_stress": ("f8", ("frame",), "eps/d^2", "sigma_xy of the frame"),
    "potential_energy": ("f8", ("frame",), "eps", "total potential energy of the frame"),
    "dpe": ("f8", ("pair",), "eps", "PE(t+1) - PE(t)"),
    "d2min_mean": ("f8", ("pair",), "d^2", "<D2min>(t, t+1) over particles"),
    "lowest_omega2": ("f8", ("frame", "lowest"), "eps/(m d^2)",
                      "lowest non-translation eigenvalues omega^2 (rattlers removed); NaN where not computed"),
    "event_frames": ("i8", ("event",), "1", "frames t of PE drops > event_threshold, any sign of sigma_xy(t), at sigma_xy(t) < 0 beyond the elastic "
                     "part A sigma_xy dgamma"),
    "event_dpe": ("f8", ("event",), "eps", "PE drop of each such event"),
    "event_dstrain": ("f8", ("event",), "1", "strain since the previous non-negligible event (NaN for the first)"),
    "event_spearman": ("f8", ("event",), "1",
                       "Spearman rho of critical-mode participation and D2min at each such event (top "
                       "spearman_top_fraction by D2min; NaN where a frame did not converge)"),
}

#: the spectral predictors of :data:`jampy.physics.predictors.REGISTRY` on every window snapshot
_PREDICTOR_VARIABLES = {p.variable: ("f8", ("dgamma", "atom"), p.units, p.long_name) for p in predictors.spectral()}

#: present when ``status == "ok"``
EVENT = {
    "T": ("f8", ("T",), "tau", "horizons T of c_i(T)"),
    "T_report": ("i4", ("T_report",), "tau", "horizons whose c_i are stored per particle"),
    "participation": ("f8", ("atom",), "1", "|e_i,C|^2 of the critical mode at frame t (0 for rattlers)"),
    "rattler_event": ("i1", ("atom",), "1", "1 for a rattler at frame t"),
    "d2min_event": ("f8", ("atom",), "d^2", "D2min over (t, t+1)"),
    "rearrangers": ("i8", ("definition", "rearranger"), "1",
                    "0-based particle indices (atom order of shear.nc), top first"),
    "omega2_event": ("f8", ("mode",), "eps/(m d^2)", "full spectrum at frame t"),
    "extreme_participation": ("f8", ("T_report", "group", "mode"), "1",
                              "mean |e_omega|^2 over the n_extreme highest (group 0) and lowest (group 1) c_i(T) "
                              "at frame t"),
    "snapshot_frame": ("i8", ("dgamma",), "1", "frame of each window snapshot"),
    "snapshot_dgamma": ("f8", ("dgamma",), "1", "gamma_r - gamma_p"),
    "rank_c": ("f4", ("definition", "rearranger", "dgamma", "T"), "1",
               "normalised rank of the rearranger by c_i(T) among non-rattlers"),
    "rank_v": ("f8", ("definition", "rearranger", "dgamma"), "1", "normalised rank by vibrality"),
    "t_opt": ("f8", ("definition", "rearranger", "dgamma"), "tau", "optimal horizon T_opt"),
    "rank_c_opt": ("f8", ("definition", "rearranger", "dgamma"), "1", "normalised rank at T_opt"),
    "c_report": ("f8", ("dgamma", "T_report", "atom"), "tau*(1+tau^2)",
                 "c_i(T) at the reported horizons; NaN for rattlers"),
    "vibrality": _PREDICTOR_VARIABLES["vibrality"],
    "n_rattlers": ("i4", ("dgamma",), "1", "rattlers in the snapshot"),
    "n_unstable": ("i4", ("dgamma",), "1", "negative eigenvalues (reported)"),
    "t_opt_tied": ("f8", ("definition", "rearranger", "dgamma"), "1",
                   "fraction of the horizons T = 1..T_max that share the highest rank"),
    "t_opt_rules": ("f8", ("tie_rule", "definition", "rearranger", "dgamma"), "tau",
                    "T_opt under each tie rule (tie_rule order: attribute tie_rules)"),
    "mode_overlap": ("f8", ("overlap_mode",), "1",
                     "|e_k . u| / |u| of the lowest non-trivial modes at t (0 = critical mode) with the non-affine "
                     "displacement u over (t, t+1)"),
    "scores_c": ("f8", ("metric", "dgamma", "T"), "1",
                 "league-table scores of c_i(T) at every T (metric order: attribute metrics; "
                 "jampy.pipeline.scores)"),
    **{k: v for k, v in _PREDICTOR_VARIABLES.items() if k != "vibrality"},  # after scores_c
    "all_event_frame": ("i8", ("all_event",), "1",
                        "frame t of each analysed event: every non-negligible one with sigma_xy(t) >= 0 "
                        "(analysis.every_event) or the selected one"),
    "all_event_selected": ("i1", ("all_event",), "1", "1 for the selected (largest) event"),
    "all_event_dgamma": ("f8", ("all_event", "all_dgamma"), "1", "gamma_r - gamma_p of each event's window snapshots "
                         "(NaN-padded)"),
    "all_event_snapshot_frame": ("i8", ("all_event", "all_dgamma"), "1",
                                 "frame of each event's window snapshots (-1 padding)"),
    "all_event_rearrangers": ("i8", ("all_event", "definition", "rearranger"), "1",
                              "top rearrangers of each event (0-based particle indices)"),
    "all_event_rank_c": ("f4", ("all_event", "definition", "rearranger", "all_dgamma", "T"), "1",
                         "normalised rank by c_i(T) of each event's rearrangers"),
    "all_event_rank_v": ("f8", ("all_event", "definition", "rearranger", "all_dgamma"), "1",
                         "normalised rank by vibrality"),
    "all_event_rank_c_opt": ("f8", ("all_event", "definition", "rearranger", "all_dgamma"), "1",
                             "normalised rank at T_opt"),
    "all_event_t_opt": ("f8", ("all_event", "definition", "rearranger", "all_dgamma"), "tau",
                        "T_opt (tie rule analysis.t_opt_ties)"),
    "league_positive": ("i1", ("atom",), "1",
                        "1 for the rearranging set of the ROC metrics: top analysis.league.top_fraction of "
                        "non-rattlers by D2min over the event"),
}

#: the gradient flow's verdicts (:func:`jampy.physics.gradient_flow.basin_test`) as the codes of ``all_event_flow``;
#: "not recorded": a file of format version 0 written without the per-event verdicts (:func:`_upgrade_v0_to_v1`)
FLOW_CODES = {"minimum": 1, "not a minimum": 0, "undecided": -1, "not tested": -2, "not recorded": -3}

#: present when ``status == "ok"``: the gradient flow's verdict on every analysed event (a file of format version 0
#: may lack them: its upgrade gives every event the code "not recorded", :func:`_upgrade_v0_to_v1`)
EVENT_OPTIONAL = {
    "all_event_flow": ("i1", ("all_event",), "1",
                       "is each analysed event's frame t a minimum? The gradient flow from it (analysis.flow_check_steps"
                       "): 1 minimum, 0 not a minimum (it falls by more than event_threshold), -1 undecided at the step "
                       "cap, -2 not tested"),
    "all_event_flow_steps": ("i8", ("all_event",), "1", "steps of that flow (-1 where not tested)"),
    "all_event_flow_fall": ("f8", ("all_event",), "eps", "energy of frame t minus that at the flow's end (NaN where "
                            "not tested)"),
}

#: present when ``status == "ok"`` and ``analysis.spectrum: fast``: the path and the error estimate of every window
#: snapshot (:func:`read` leaves them out where a file lacks them)
EVENT_FAST = {
    "snapshot_spectrum": ("i1", ("dgamma",), "1",
                          "which path computed each window snapshot (analysis.spectrum: fast; codes SPECTRUM_CODES): "
                          "0 dense (frame t), 1 fast, 2 fast, redone dense as its estimate exceeded analysis.fast.rank_tol"),
    "snapshot_spectrum_error": ("f8", ("dgamma", "T"), "1",
                                "the fast path's a-posteriori estimate of the largest normalised-rank error of c_i(T) "
                                "over the snapshot's non-rattlers, per T (NaN where it was not tried)"),
}

#: ``snapshot_spectrum`` codes: which path computed a window snapshot (:attr:`jampy.pipeline.frame.FrameAnalysis.spectrum`)
SPECTRUM_CODES = {"dense": 0, "fast": 1, "fast->dense": 2}

#: global attributes: name -> description ("event" ones only when status == "ok")
ATTRIBUTES = {
    "status": "ok, or skipped",
    "reason": "why a system was skipped (empty if ok)",
    "event_frame": "frame t of the selected event (-1 if none)",
    "n_events_qualifying": "non-negligible events (PE drop > event_threshold) with sigma_xy(t) >= 0",
    "first_event_strain": "strain of the first such event (NaN if none)",
    "n_unconverged_frames": "shear frames that missed the FIRE criteria (fire.on_unconverged: flag); never an "
                            "event or a window snapshot",
    "compression_unconverged_steps": "compression steps that missed the FIRE criteria (the jammed packing never)",
    "omega_c": "critical-mode frequency (event), sign(omega2_c) sqrt(|omega2_c|): negative where frame t is unstable",
    "omega2_c": "critical-mode eigenvalue (event)",
    "spearman": "Spearman correlation of participation and D2min over the top fraction by D2min (event)",
    "definitions": "names along the definition dimension (event)",
    "tie_rules": "names along the tie_rule dimension (event)",
    "metrics": "names along the metric dimension (event)",
    "t_opt_ties": "the tie rule of t_opt (analysis.t_opt_ties) (event)",
    "critical_overlap": "overlap of the critical mode with the non-affine displacement of the event (event)",
    "max_overlap_mode": "which of the lowest non-trivial modes overlaps most (0 = the critical mode) (event)",
    "d2min_top_rattler": "1 if the top D2min particle of the event is a rattler (rearrangers exclude it) (event)",
    "n_unstable_excluded": "window snapshots with omega^2 < 0 left out of the ranks (analysis.exclude_unstable) "
                           "(event)",
    "frame_t_flow": "is frame t a minimum? The gradient flow from it (analysis.flow_check_steps): 'minimum' (it stops "
                    "at one within event_threshold of frame t's energy), 'not a minimum' (it falls by more: frame t "
                    "was past the instability, though FIRE met its criteria), 'undecided' (neither within the step "
                    "cap) or 'not tested' (event)",
    "frame_t_flow_steps": "steps of that flow (event)",
    "frame_t_flow_max_steps": "its step cap, analysis.flow_check_steps (0: not tested) (event)",
    "frame_t_flow_fall": "energy of frame t minus that at the flow's end, eps (event)",
    "frame_t_flow_rms_move": "root-mean-square displacement from frame t to the flow's end, d (event)",
    "strain_to_previous_event": "strain from the selected event back to the previous non-negligible event, the "
                                "paper's <dgamma> (NaN if none) (event)",
}
#: the gradient flow from the selected frame t (:func:`jampy.physics.gradient_flow.basin_test`)
FLOW_ATTRS = ("frame_t_flow", "frame_t_flow_steps", "frame_t_flow_max_steps", "frame_t_flow_fall",
              "frame_t_flow_rms_move")
_EVENT_ATTRS = ("omega_c", "omega2_c", "spearman", "t_opt_ties", "critical_overlap", "max_overlap_mode",
                "d2min_top_rattler", "n_unstable_excluded", "strain_to_previous_event", *FLOW_ATTRS)
#: attributes a file of format version 0 may lack, with the value that stands for them (its upgrade,
#: :func:`_upgrade_v0_to_v1`, sets them; the event ones only where ``status == "ok"``)
ATTRIBUTE_DEFAULTS = {"first_event_strain": float("nan"),
                      "n_unconverged_frames": 0, "compression_unconverged_steps": 0, "omega_c": float("nan"),
                      "omega2_c": float("nan"), "spearman": float("nan"), "critical_overlap": float("nan"),
                      "strain_to_previous_event": float("nan"), "max_overlap_mode": -1, "d2min_top_rattler": -1,
                      "n_unstable_excluded": -1, "t_opt_ties": "first", "frame_t_flow": "not tested",
                      "frame_t_flow_steps": -1, "frame_t_flow_max_steps": 0, "frame_t_flow_fall": float("nan"),
                      "frame_t_flow_rms_move": float("nan")}
#: the attributes of :data:`ATTRIBUTE_DEFAULTS` that every file has (the others: those with a selected event)
_ALWAYS = ("first_event_strain", "n_unconverged_frames", "compression_unconverged_steps")
_PROVENANCE = ("seed", "config_hash", "config", "jampy_version", "lammps_version", "analysis_config", "analysis_hash",
               "source_shear")


def write(path, *, summary: dict, series: dict, event: dict | None = None, provenance: dict | None = None) -> Path:
    """Write ``analysis.nc`` atomically (a ``.part`` file renamed at the end).

    Parameters
    ----------
    path : path-like
    summary : dict
        The :data:`ATTRIBUTES` (``status``, ``reason``, ``event_frame``, counts; for
        ``status == "ok"`` also ``omega_c``, ``omega2_c``, ``spearman``).
    series : dict
        Every :data:`SERIES` variable.
    event : dict, optional
        Every :data:`EVENT` variable (for ``status == "ok"``) and any of :data:`EVENT_OPTIONAL` and :data:`EVENT_FAST`.
    provenance : dict, optional
        Attributes copied from ``shear.nc`` (seed, hashes, versions).
    """
    path = Path(path)
    tmp = path.with_suffix(".nc.part")
    ok = summary["status"] == "ok"
    with netCDF4.Dataset(tmp, "w", format="NETCDF4") as nc:
        nc.program, nc.format_version = PROGRAM, FORMAT.current
        for k in _PROVENANCE:
            if provenance and k in provenance:
                setattr(nc, k, provenance[k])
        for k in ("status", "reason", "event_frame", "n_events_qualifying", "first_event_strain",
                  "n_unconverged_frames", "compression_unconverged_steps"):
            setattr(nc, k, summary[k])
        sizes = {"frame": len(series["strain"]), "pair": len(series["dpe"]),
                 "lowest": np.shape(series["lowest_omega2"])[1], "event": len(series["event_frames"]),
                 "atom": summary["n_atoms"]}
        tables = [SERIES]
        if ok:
            for k in _EVENT_ATTRS:
                val = summary[k]
                setattr(nc, k, int(val) if isinstance(val, (bool, np.bool_)) else val)
            nc.definitions = " ".join(DEFINITIONS)
            nc.tie_rules = " ".join(TIE_RULES)
            nc.metrics = " ".join(METRICS)
            sizes.update(definition=len(DEFINITIONS), rearranger=np.shape(event["rearrangers"])[1],
                         dgamma=len(event["snapshot_frame"]), T=len(event["T"]), T_report=len(event["T_report"]),
                         mode=len(event["omega2_event"]), group=2, tie_rule=len(TIE_RULES), metric=len(METRICS),
                         all_event=len(event["all_event_frame"]), all_dgamma=np.shape(event["all_event_dgamma"])[1],
                         overlap_mode=len(event["mode_overlap"]))
            tables += [EVENT, {k: v for k, v in {**EVENT_OPTIONAL, **EVENT_FAST}.items() if k in event}]
        nc.Conventions = "CF-1.8"
        nc.title = f"jampy per-system analysis (seed {summary.get('seed', '?')})"
        for dim, n in sizes.items():
            nc.createDimension(dim, n)
        # coordinate variables (xarray: ds.sel(dgamma=0.0, definition="d2min", T=50))
        coords = {"frame": ("i4", np.arange(sizes["frame"]), "1", "frame index"),
                  "pair": ("i4", np.arange(sizes["pair"]), "1", "frame t of the pair (t, t+1)"),
                  "lowest": ("i4", np.arange(1, sizes["lowest"] + 1), "1", "k-th lowest non-translation mode"),
                  "event": ("i4", np.arange(sizes["event"]), "1", "index of the non-negligible event")}
        if ok:
            coords.update(
                dgamma=("f8", np.asarray(event["snapshot_dgamma"]), "1", "strain before the event, gamma_r - gamma_p"),
                rearranger=("i4", np.arange(1, sizes["rearranger"] + 1), "1", "rank of the rearranger (1 = top)"),
                overlap_mode=("i4", np.arange(sizes["overlap_mode"]), "1", "k-th lowest non-trivial mode (0 = critical)"),
                group=("i4", np.arange(2), "1", "0: highest, 1: lowest controllability"),
                mode=("i4", np.arange(sizes["mode"]), "1", "mode index (ascending omega^2)"))
        for name, (dtype, vals, units, long_name) in coords.items():
            v = nc.createVariable(name, dtype, (name,))
            v.units, v.long_name = units, long_name
            v[:] = vals
        if ok:
            for name, labels in (("definition", DEFINITIONS), ("tie_rule", TIE_RULES), ("metric", METRICS)):
                v = nc.createVariable(name, str, (name,))
                v.long_name = f"{name} label"
                for i, lab in enumerate(labels):
                    v[i] = lab
        data = {**series, **(event or {})}
        for table in tables:
            for name, (dtype, dims, units, desc) in table.items():
                v = nc.createVariable(name, dtype, dims, zlib=True, complevel=1)
                v.units = units
                v.long_name = desc
                v.description = desc
                v[:] = np.asarray(data[name])
    tmp.replace(path)
    return path


def _upgrade_v0_to_v1(c: formats.Content) -> None:
    """Format version 0 -> 1 (analysis.nc and the analysis part of an analysed record): the attributes of
    :data:`ATTRIBUTE_DEFAULTS` a file lacks at the value that stands for them (NaN: not computed; -1 / "not
    tested": not done; 0 counts: none recorded, the files of that layout flagged none), and, with a selected event,
    the per-event verdicts :data:`EVENT_OPTIONAL` as "not recorded" (steps -1, fall NaN) where the file lacks them."""
    ok = c.attrs.get("status") == "ok"
    for k, v in ATTRIBUTE_DEFAULTS.items():
        if ok or k in _ALWAYS:
            c.default(k, v)
    if ok and c.has("all_event_frame") and not c.has("all_event_flow"):
        n = c.dims["all_event"]
        for name, values in (("all_event_flow", np.full(n, FLOW_CODES["not recorded"], np.int8)),
                             ("all_event_flow_steps", np.full(n, -1, np.int64)),
                             ("all_event_flow_fall", np.full(n, np.nan))):
            dtype, dims, units, desc = EVENT_OPTIONAL[name]
            c.add(name, values.astype(dtype), dtype, dims, units, desc)


#: the ``program`` attribute of an analysis.nc
PROGRAM = "jampy analysis"
#: the format of analysis.nc (:mod:`jampy.io.formats`): version 1 carries ``format_version`` and every attribute
#: and variable of the tables above; version 0 (no ``format_version``) may lack :data:`ATTRIBUTE_DEFAULTS` and
#: :data:`EVENT_OPTIONAL`
FORMAT = formats.register("analysis", 1, {0: _upgrade_v0_to_v1})


#: the attribute of an analysed record that holds the format version of its analysis part (its ``format_version``
#: is the record format's, :data:`jampy.io.record.FORMAT`)
RECORD_ATTRIBUTE = "analysis_format_version"


def upgraded_content(nc, path) -> formats.Content:
    """The :class:`jampy.io.formats.Content` of an open analysis.nc, or of the analysis part of an analysed record
    (its version: :data:`RECORD_ATTRIBUTE`), upgraded by :data:`FORMAT`."""
    c = formats.netcdf_content(nc, path)
    if c.attrs.get("program") == "jampy record":
        return formats.upgrade(FORMAT, c, attribute=RECORD_ATTRIBUTE)
    return formats.upgrade(FORMAT, c)


def open_dataset(path):
    """The analysis.nc or analysed record ``path`` as a loaded ``xarray.Dataset``, upgraded to the current format
    (:func:`upgraded_content`: its attributes and the variables the upgrade adds)."""
    import xarray as xr

    with netCDF4.Dataset(path) as nc:
        c = upgraded_content(nc, path)
    with xr.open_dataset(path, engine="netcdf4") as ds:
        ds = ds.load()
    ds.attrs = dict(c.attrs)
    for name, v in c.added.items():
        ds[name] = xr.Variable(v.dims, v.values, {"units": v.units, "long_name": v.long_name})
    return ds


def read_attrs(path) -> dict:
    """The global attributes of ``analysis.nc`` alone (no variable is read), upgraded to the current format
    (:func:`jampy.io.formats.upgrade`); ``ValueError`` if it cannot be read."""
    try:
        with netCDF4.Dataset(path) as nc:
            return upgraded_content(nc, path).attrs
    except OSError as exc:
        raise ValueError(f"{path}: cannot be read ({' '.join(str(exc).split())}); it may be truncated: delete it "
                         "and rerun the analysis (rule analyse_system)") from None


def read(path) -> dict:
    """Read ``analysis.nc``: ``{"attrs": {...}, "series": {...}, "event": {...} or {}}``.

    Float variables come back with masked values as NaN. The content is upgraded to the current format
    (:func:`upgraded_content`; a newer format version is refused, :class:`jampy.io.formats.FormatError`), then
    every attribute and variable of the tables is required and the file's identity and outcome checked
    (:func:`jampy.io.identity.check_analysis`: seed, hashes, status, event_frame, ...).
    """
    path = Path(path)
    try:
        return _read(path)
    except (OSError, RuntimeError, KeyError, IndexError) as exc:
        raise ValueError(f"{path}: cannot be read ({' '.join(str(exc).split())}); it may be truncated: delete it "
                         "and rerun the analysis (rule analyse_system)") from None


def _read(path: Path) -> dict:
    with netCDF4.Dataset(path) as nc:
        c = upgraded_content(nc, path)

        def get(name):
            return c.added[name].values if name in c.added else c.read(name)

        attrs = c.attrs
        identity.require(path, attrs, ("status",))
        ok = attrs["status"] == "ok"
        need = list(SERIES) + (list(EVENT) + list(EVENT_OPTIONAL) if ok else [])
        missing = [k for k in need if not c.has(k)]
        if missing:
            version = getattr(nc, RECORD_ATTRIBUTE if attrs.get("program") == "jampy record" else formats.ATTRIBUTE, 0)
            raise ValueError(
                f"{path}: no variable {missing[0]!r}{f' (nor {len(missing) - 1} more)' if len(missing) > 1 else ''}, "
                f"which format version {version} has: written by another jampy version "
                f"({attrs.get('jampy_version', 'unknown')}) or not as jampy writes it; delete it and rerun the analysis "
                "(rule analyse_system) to re-analyse the kept simulation")
        identity.require(path, attrs, [k for k in ATTRIBUTES if ok or k not in _EVENT_ATTRS
                                       and k not in ("definitions", "tie_rules", "metrics")])
        series = {k: get(k) for k in SERIES}
        identity.check_analysis(path, attrs, len(series["strain"]))
        event = {k: get(k) for k in (*EVENT, *EVENT_OPTIONAL)} if ok else {}
        if ok:  # written only with analysis.spectrum: fast (a configuration choice, not the file's age)
            event.update({k: get(k) for k in EVENT_FAST if c.has(k)})
    check_finite(path, attrs, series, event)
    return {"attrs": attrs, "series": series, "event": event}


#: the series of every analysis.nc that are finite at every entry
FINITE_SERIES = ("strain", "shear_stress", "potential_energy", "dpe")
#: the attributes of an analysed event (status ok) that are finite
FINITE_EVENT_ATTRS = ("omega_c", "omega2_c")
#: the rank arrays of an analysed event that hold at least one finite entry (NaN marks a left-out snapshot)
RANKS = ("rank_c", "rank_v")


def check_finite(path, attrs: dict, series: dict, event: dict) -> None:
    """Refuse (``ValueError`` naming file, variable and index) an analysis whose :data:`FINITE_SERIES` hold a NaN or
    an infinity, or, with ``status == "ok"``, whose :data:`FINITE_EVENT_ATTRS` are not finite or whose
    :data:`RANKS` are NaN everywhere."""
    for k in FINITE_SERIES:
        if k in series:
            identity.check_finite(path, k, series[k])
    if attrs.get("status") != "ok":
        return
    for k in FINITE_EVENT_ATTRS:
        if k in attrs and not np.isfinite(float(attrs[k])):
            raise identity.IdentityError(f"{path}: global attribute {k!r} is {attrs[k]} (an analysed event has a "
                                         f"finite critical mode); {identity.REMEDY}")
    for k in RANKS:
        if k in event and not np.isfinite(np.asarray(event[k], dtype=float)).any():
            raise identity.IdentityError(f"{path}: variable {k!r} is NaN everywhere (an analysed event ranks its "
                                         f"rearrangers); {identity.REMEDY}")
