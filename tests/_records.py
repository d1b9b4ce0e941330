"""Synthetic records (jampy.io.record) of set packings and events, for the records' unit tests."""

from __future__ import annotations

import json
import math

import numpy as np

from jampy.io import record as rec_io

#: frames of a synthetic shear (gamma = 0 .. 0.01 in steps of 1e-5, as the paper's)
N_FRAMES = 1001
#: PE drop of every synthetic event (eps): far above the default event_threshold (1.1e-5)
DROP = 1e-3


def shear_series(events, stress_0=1e-4):
    """A stress-strain series with PE drops of DROP after each frame t in ``events``, sigma_xy = stress_0 + 0.05 gamma."""
    strain = np.linspace(0.0, 0.01, N_FRAMES)
    pe = 0.5 * strain**2 * 1e3
    for t in events:
        pe[t + 1:] -= DROP
    return {"strain": strain, "shear_stress": stress_0 + 0.05 * strain, "potential_energy": pe,
            "pressure": np.full(N_FRAMES, 0.02), "fire_iterations": np.full(N_FRAMES, 100),
            "converged": np.ones(N_FRAMES, dtype="i1")}


def record_config(extrapolate=True) -> dict:
    """The job configuration of a synthetic record: the repository's config.yaml with compression.extrapolate
    set (``None``: left out, as :func:`jampy.config.job_config` does at its default)."""
    import yaml
    from _tiny import ROOT

    from jampy import config as jconfig

    cfg = yaml.safe_load((ROOT / "config.yaml").read_text())
    cfg["compression"]["extrapolate"] = bool(extrapolate)
    cfg = jconfig.per_system(jconfig.validate(cfg))
    if extrapolate is None:
        del cfg["compression"]["extrapolate"]
    return cfg


def record_identity(cfg: dict) -> dict:
    """The identity attributes of a record of the job configuration ``cfg`` (its hashes computed from it)."""
    from jampy import config as jconfig

    full = jconfig.validate(cfg)
    return {"config": json.dumps(cfg), "config_hash": jconfig.simulation_hash(full),
            "analysis_hash": jconfig.analysis_hash(full)}


def write_record(path, seed, *, events, phi, n_atoms=64, extrapolate=True, iterations=1000, stress_0=1e-4):
    """A simulation-stage record of seed ``seed``: PE drops of DROP after the frames ``events`` (the last one
    selected; none and status "skipped" without events), area fraction ``phi`` and z = 5 + phi, sigma_xy =
    stress_0 + 0.05 gamma. Its configuration is :func:`record_config` (records of different ``extrapolate`` are
    of different simulations)."""
    sel = max(events) if events else -1
    attrs = {"record_stage": "simulation", "seed": seed, "n_atoms": n_atoms, "run_name": "synthetic",
             **record_identity(record_config(extrapolate)),
             "status": "ok" if events else "skipped", "reason": "" if events else "no PE drop", "event_frame": sel, "n_events_qualifying": len(events),
             "first_event_strain": 1e-5 * min(events) if events else math.nan,
             "phi": phi, "pressure_0": 0.02, "shear_stress_0": stress_0, "contact_number": 5.0 + phi,
             "rattler_fraction": 0.0, "shear_modulus": 0.05, "compression_steps": 10,
             "compression_fire_iterations": iterations, "shear_fire_iterations": 500,
             "box_area": np.pi / 4 * n_atoms / 2 * (1.0 + 1.4**2) / phi, "compression_affine_starts": 0,
             "cpu_model": "synthetic", "minima": "fire", "n_unconverged_frames": 0, "compression_unconverged_steps": 0,
             **dict.fromkeys(rec_io.COST, 1.0), "event_dpe": -DROP if events else math.nan}
    return rec_io.write(path, attrs=attrs, shear=shear_series(events, stress_0))
