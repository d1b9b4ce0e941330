"""The run guard: a configuration may not recompute or overwrite results a run already holds.

``results/<run_name>/config.yaml`` records the configuration a run was computed with, and every
``shear.nc`` and ``analysis.nc`` its simulation and analysis hashes (``config_hash``,
``analysis_hash``). :func:`check_run_directory` compares a new configuration with them before any
job starts (the Snakefile calls it) and names every key that would change a computed result.
"""

from __future__ import annotations

from pathlib import Path

import netCDF4
import yaml

from jampy import config


def check_run_directory(cfg: dict, results_root="results") -> Path:
    """Refuse a configuration change that would recompute or overwrite results of an existing run.

    ``results/<run_name>/config.yaml`` records the configuration the run was computed with.
    Every key either leaves computed results untouched or is refused here, naming it:

    - the :data:`config.NON_RESULT_KEYS` (ensemble size and first seed, MPI ranks) may change: they are not
      in the jobs' params, so no computed job reruns;
    - a simulation key (:data:`config.SIMULATION_SECTIONS`) is refused: give the run a new run_name;
    - an analysis key is refused while analysis results exist (``seed*/analysis.nc`` or
      ``report/``); delete those to re-analyse the same simulations (they are kept).

    Raises
    ------
    config.ConfigError
        Naming every differing key, the saved file and what to do.
    """
    run_dir = Path(results_root) / cfg["run_name"]
    saved = run_dir / "config.yaml"
    if not saved.exists():
        _check_run_files(cfg, run_dir)
    if saved.exists():
        old = config.without_defaulted(yaml.safe_load(saved.read_text()) or {})
        diffs = config.leaf_diffs(old, config.without_defaulted(cfg), config.SIMULATION_SECTIONS)
        if diffs:
            raise config.ConfigError(
                f"{saved} was computed with a different simulation configuration ("
                + "; ".join(diffs)
                + f"). Give the new configuration its own run_name, or delete {run_dir} to recompute."
            )
        adiffs = config.leaf_diffs(old, config.without_defaulted(cfg), ("analysis",))
        analysed = sorted(run_dir.glob("seed*/analysis.nc")) + ([run_dir / "report"] if (run_dir / "report").exists() else [])
        if adiffs and analysed:
            raise config.ConfigError(
                f"{saved} was analysed with a different analysis configuration ("
                + "; ".join(adiffs)
                + f"). The simulations can be kept: delete {run_dir}/seed*/analysis.nc and {run_dir}/report "
                "to re-analyse them with the new keys, or give the new configuration its own run_name."
            )
    return run_dir


def _check_run_files(cfg: dict, run_dir: Path) -> None:
    """The run guard without ``results/<run>/config.yaml``: every shear.nc and analysis.nc records the
    configuration it was made with (``config_hash``, ``analysis_hash``); refuse a configuration that
    would recompute them."""
    sim, ana = config.simulation_hash(cfg), config.analysis_hash(cfg)
    for name, key, want, what in (("shear.nc", "config_hash", sim, "simulation"),
                                  ("analysis.nc", "config_hash", sim, "simulation"),
                                  ("analysis.nc", "analysis_hash", ana, "analysis")):
        for path in sorted(run_dir.glob(f"seed*/{name}")):
            try:
                with netCDF4.Dataset(path) as nc:
                    have = str(getattr(nc, key)) if key in nc.ncattrs() else None
            except OSError:
                continue  # an unreadable file is remade by its rule
            if have is not None and have != want:
                raise config.ConfigError(
                    f"{path} was computed with {what} configuration {have}, this configuration's is {want} "
                    f"({run_dir / 'config.yaml'} is missing, so the keys that differ cannot be named). Give the "
                    f"new configuration its own run_name, or delete {run_dir} to recompute.")
    _check_kept_packings(cfg, run_dir)


def _check_kept_packings(cfg: dict, run_dir: Path) -> None:
    """Without ``results/<run>/config.yaml``: refuse a configuration of another packing protocol than that of a
    kept packing (``records.packings/seed<K>.packing.tar.gz``) the run folder holds, restored byte for byte; its
    compression would rerun and replace the restored packing."""
    from jampy.io import packing
    from jampy.io.paths import seed_of

    folder = Path(cfg["records"]["packings"] or cfg["records"]["dir"])
    mine = config.packing_hash(cfg)
    for data in sorted(run_dir.glob("seed*/jammed.data")):
        seed = seed_of(data.parent.name)
        archive = folder / f"seed{seed}.packing.tar.gz"
        if seed is None or not archive.exists():
            continue
        try:
            ident, _ = packing.read(archive)
        except packing.PackingError:
            continue  # a damaged archive is named by the rule that reads it
        have = ident.get("packing_hash")
        if have is not None and str(have) != mine and packing.restored(ident, run_dir, seed):
            raise config.ConfigError(
                f"{data} is the kept packing {archive} (packing configuration {have}), this configuration's is "
                f"{mine} ({run_dir / 'config.yaml'} is missing, so the keys that differ cannot be named): the "
                "compression would run again over it. Restore the system, compression, fire and table sections, or "
                "give the new configuration its own run_name.")
