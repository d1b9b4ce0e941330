"""The certified trajectory: every frame the analysis uses taken to a certified local minimum.

:func:`certify_trajectory` reads ``shear.nc`` (FIRE's frames as they stop, the paper's), certifies the frames
the event analysis needs (:func:`frames_to_certify`: the selected event's window, its frame t + 1, and a margin
of frames before every non-negligible PE drop, where a frame past an instability can hide) with
:func:`jampy.physics.certify.certify_minimum`, and writes ``minima.nc``: the same layout as ``shear.nc``, those
frames replaced by their certified states (energy, stress, pressure and rms force computed again there), and
per frame the certificate (variables :data:`CERTIFICATE_VARIABLES`). The event selection is then redone on the
certified series, so that where FIRE's frame t lies past the instability the event starts where the certified
trajectory says it does; frames the new plan needs are certified in turn until the plan needs no new frame.

Only the frames near events and in the window are certified: elsewhere FIRE's end point lies within
``|F|^2 / lambda_min`` (~1e-9 eps at N = 2500) of its minimum's energy, far below the event threshold, so it
changes no event; those frames carry the verdict ``"not certified"``.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import netCDF4
import numpy as np

from jampy import config as jconfig
from jampy.io.record import file_identity
from jampy.io.shear_nc import ShearTrajectory
from jampy.log import as_logger, eta_text
from jampy.physics.certify import VERDICTS, certify_minimum
from jampy.physics.hessian import forces, virial_stress
from jampy.pipeline.events import window_frames

__all__ = ["CERTIFICATE_VARIABLES", "certify_trajectory", "frames_to_certify", "read_certificates"]

#: frames before each non-negligible PE drop certified with it: FIRE may stop more than one frame past an
#: instability (each step's FIRE starts from the last end point); the plan is iterated until the earliest
#: of them is followed by this many minima
MARGIN = 3

#: per-frame certificate variables of minima.nc: name -> (netCDF type, units, long name)
CERTIFICATE_VARIABLES = {
    "certificate": ("i1", "1", "1 certified minimum, 0 left its basin (past an instability), -1 undecided, "
                               "-2 not certified (FIRE's end point)"),
    "certificate_fmax": ("f8", "eps/d", "largest force component at the certified state"),
    "certificate_fmax_fire": ("f8", "eps/d", "largest force component at FIRE's end point"),
    "certificate_energy_change": ("f8", "eps", "certified minus FIRE's total energy"),
    "certificate_rms_move": ("f8", "d", "rms displacement from FIRE's end point"),
    "certificate_max_move": ("f8", "d", "largest displacement from FIRE's end point"),
    "certificate_n_negative": ("i4", "1", "negative pivots of the pinned backbone Hessian at the certified state"),
    "certificate_newton_iterations": ("i4", "1", "Newton iterations"),
    "certificate_flow_steps": ("i4", "1", "gradient-flow steps"),
    "certificate_cpu_s": ("f8", "s", "CPU seconds of the certification"),
}


def frames_to_certify(plan: dict, strain, window: float, margin: int = MARGIN) -> set[int]:
    """The frames an event plan (:func:`jampy.pipeline.system.plan_events`) analyses, every AQS frame of the
    analysed events' windows (``window`` in strain; at any ``analysis.window_stride``, so that the certificates
    cover the whole window), and ``margin`` frames before each non-negligible PE drop (any sign of sigma_xy)
    through its frame t + 1."""
    n_frames = len(strain)
    out = {int(f) for f in plan["todo"]} | {int(f) for f in plan["window"]}
    for t in plan["event_frames"] | ({int(plan["t_ev"])} if plan["t_ev"] is not None else set()):
        out |= {int(t), int(t) + 1} | {int(f) for f in window_frames(int(t), strain, window)}
    for t in np.asarray(plan["sig_events"], dtype=int):
        out |= set(range(max(0, int(t) - margin), int(t) + 2))
    return {f for f in out if 0 <= f < n_frames}


def _certified_series(tr: ShearTrajectory, diam, certs: dict):
    """Energy, shear stress, pressure, rms force and converged flags with the certified frames' values."""
    pe, sigma = tr.series("potential_energy").astype(float), tr.series("shear_stress").astype(float)
    pressure, rms = tr.series("pressure").astype(float), tr.series("rms_force").astype(float)
    conv = tr.converged().copy()
    for f, (c, vs) in certs.items():
        pe[f], sigma[f], pressure[f] = c.energy, vs["sigma_xy"], vs["pressure"]
        rms[f] = float(np.sqrt(np.mean(forces(c.positions, diam, tr.box(f)) ** 2)))
        conv[f] = c.verdict in ("minimum", "left basin")
    return pe, sigma, pressure, rms, conv


def _plan(tr, strain, series, a):
    from jampy.pipeline.system import plan_events  # the analysis' own event plan (no second copy of its rules)

    pe, sigma, _, _, conv = series
    return plan_events(strain, sigma, pe, conv, tr.box(0).area, a)


def certify_trajectory(nc_path, cfg: dict, out_path, log=None, label: str = "") -> dict:
    """Certify the frames the analysis of ``nc_path`` uses and write ``minima.nc`` (module docstring).

    Parameters
    ----------
    nc_path : path
        ``shear.nc`` (FIRE's frames).
    cfg : dict
        Validated configuration; uses ``analysis`` (event plan, ``event_threshold`` as the fall that means a
        rearrangement, ``flow_check_steps`` as the flow's step cap, ``min_contacts``).
    out_path : path
        ``minima.nc`` written (atomically: a ``.part`` file renamed).
    log, label
        Progress logger and its label.

    Returns
    -------
    dict
        Counts per verdict, the FIRE and certified selected frames t, and the CPU seconds.
    """
    a = jconfig.settings(cfg).analysis
    progress = as_logger(log, label or Path(nc_path).parent.name).info
    t0 = time.process_time()
    certs: dict[int, tuple] = {}
    with ShearTrajectory(nc_path) as tr:
        diam, strain = tr.diameters, tr.series("strain").astype(float)
        series = _certified_series(tr, diam, {})
        plan = fire_plan = _plan(tr, strain, series, a)
        need = frames_to_certify(fire_plan, strain, float(a.window))
        while True:
            todo = sorted(need - set(certs))
            if not todo:
                break
            progress(f"certifying {len(todo)} frames ({len(certs)} done)")
            t1 = time.perf_counter()
            for j, f in enumerate(todo):
                pos, box = tr.frame(f)
                c = certify_minimum(pos, diam, box, fall=float(a.event_threshold),
                                    max_flow_steps=int(a.flow_check_steps), min_contacts=int(a.min_contacts))
                certs[f] = (c, virial_stress(c.positions, diam, box))
                if c.verdict != "minimum" or (j + 1) % 25 == 0:
                    el = time.perf_counter() - t1
                    progress(f"frame {f}: {c.verdict} ({c.method}, {c.newton_iterations} Newton, {c.flow_steps} flow "
                             f"steps, max move {c.max_move:.2e} d, dE {c.energy_change:.2e}); {j + 1}/{len(todo)} "
                             f"{eta_text(j + 1, len(todo), el)}")
            series = _certified_series(tr, diam, certs)
            plan = _plan(tr, strain, series, a)
            need = need | frames_to_certify(plan, strain, float(a.window))
        _write(nc_path, out_path, tr, certs, series, cfg)
    verdicts = [c.verdict for c, _ in certs.values()]
    out = {v: verdicts.count(v) for v in VERDICTS if v != "not certified"}
    out.update(fire_event_frame=-1 if fire_plan["t_ev"] is None else int(fire_plan["t_ev"]),
               event_frame=-1 if plan["t_ev"] is None else int(plan["t_ev"]), cpu_s=time.process_time() - t0)
    progress(f"wrote {out_path}: {out}")
    return out


def _write(nc_path, out_path, tr: ShearTrajectory, certs: dict, series, cfg: dict) -> None:
    """``shear.nc`` copied, the certified frames and series replaced, the certificate variables added."""
    out_path = Path(out_path)
    tmp = out_path.with_name(out_path.name + ".part")
    tr_n = tr.n_frames
    shutil.copyfile(nc_path, tmp)
    pe, sigma, pressure, rms, conv = series
    with netCDF4.Dataset(tmp, "a") as nc:
        nc.set_fill_off()
        for f, (c, _) in certs.items():
            xyz = np.zeros((len(c.positions), 3))
            xyz[:, :2] = c.positions
            nc["coordinates"][f] = xyz
        nc["potential_energy"][:] = pe
        nc["shear_stress"][:] = sigma
        nc["pressure"][:] = pressure
        nc["rms_force"][:] = rms
        nc["converged"][:] = conv.astype(np.int32)
        cols = {name: np.full(tr_n, np.nan if t == "f8" else (VERDICTS["not certified"] if name == "certificate"
                                                                else -1)) for name, (t, _, _) in
                CERTIFICATE_VARIABLES.items()}
        for f, (c, _) in certs.items():
            cols["certificate"][f] = VERDICTS[c.verdict]
            cols["certificate_fmax"][f], cols["certificate_fmax_fire"][f] = c.fmax, c.fmax_start
            cols["certificate_energy_change"][f] = c.energy_change
            cols["certificate_rms_move"][f], cols["certificate_max_move"][f] = c.rms_move, c.max_move
            cols["certificate_n_negative"][f] = c.n_negative
            cols["certificate_newton_iterations"][f] = c.newton_iterations
            cols["certificate_flow_steps"][f] = c.flow_steps
            cols["certificate_cpu_s"][f] = c.cpu_s
        for name, (typ, units, long_name) in CERTIFICATE_VARIABLES.items():
            v = nc.createVariable(name, typ, ("frame",))
            v.units, v.long_name = units, long_name
            v[:] = cols[name].astype(typ)
        nc.minima = "certified"
        nc.certificate_fmax_tol = float(cert_tol())
        nc.source_shear = file_identity(nc_path)
        nc.title = "jampy AQS shear trajectory at certified minima (2D, lengths in small diameters d)"
    tmp.replace(out_path)


def cert_tol() -> float:
    """The force tolerance (eps/d) of a certified minimum."""
    from jampy.physics.gradient_flow import FMAX_MINIMUM

    return FMAX_MINIMUM


def read_certificates(path) -> dict:
    """The :data:`CERTIFICATE_VARIABLES` of a ``minima.nc`` as arrays over frames."""
    with ShearTrajectory(path) as tr:
        missing = [k for k in CERTIFICATE_VARIABLES if k not in tr.variables]
        if missing:
            raise ValueError(f"{path}: not a certified trajectory (no variable {missing[0]})")
        return {k: tr.series(k) for k in CERTIFICATE_VARIABLES}
