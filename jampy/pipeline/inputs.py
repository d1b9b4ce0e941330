"""Input files that belong together, checked before any work: one line naming the files.

A command given a ``shear.nc`` and an ``analysis.nc`` (analyse, league-system, export, record)
refuses, before it computes anything, a trajectory in the folder ``seed<K>`` that holds another
seed, a trajectory simulated with another configuration than the one given, and an analysis of
another system or analysis configuration. Every file records what it is (``seed``,
``config_hash``, ``analysis_hash``: docs/reference/outputs.md); a file without one of those attributes is
accepted unless ``strict`` (the records, whose provenance must be complete).
"""

from __future__ import annotations

from pathlib import Path

from jampy import config as jconfig
from jampy.io.paths import seed_of_folder


def check_trajectory(path, attrs: dict, cfg: dict | None = None, *, strict: bool = False,
                     error: type[Exception] = jconfig.ConfigError) -> None:
    """Refuse a ``shear.nc`` (its global attributes ``attrs``) in the folder of another seed, or of
    another simulation configuration than ``cfg`` (raises ``error``)."""
    folder = seed_of_folder(Path(path).resolve())
    if folder is not None and "seed" in attrs and int(attrs["seed"]) != folder:
        raise error(f"{path} holds the trajectory of seed {attrs['seed']}, not of seed{folder}: a copied file? "
                    "Delete it and rerun the shear rule")
    if cfg is None or ("config_hash" not in attrs and not strict):
        return
    want = jconfig.simulation_hash(cfg)
    if str(attrs.get("config_hash")) != want:
        raise error(f"{path} was simulated with configuration hash {attrs.get('config_hash')}, the configuration "
                    f"given hashes to {want}: give the run's configuration (results/<run>/config.yaml)")


def check_analysis(path, attrs: dict, shear_path, shear_attrs: dict, cfg: dict | None = None, *,
                   strict: bool = False, error: type[Exception] = jconfig.ConfigError) -> None:
    """Refuse an ``analysis.nc`` (global attributes ``attrs``) that is not of the trajectory ``shear_path``
    (its seed and simulation hash) or, with ``cfg``, not of its analysis configuration (raises ``error``)."""
    for key in ("seed", "config_hash"):
        if (strict or (key in attrs and key in shear_attrs)) and str(attrs.get(key)) != str(shear_attrs.get(key)):
            raise error(f"{path} ({key} {attrs.get(key)}) is not the analysis of {shear_path} ({key} "
                        f"{shear_attrs.get(key)}): give the analysis.nc of the same system")
    if cfg is not None and "analysis_hash" in attrs and str(attrs["analysis_hash"]) != jconfig.analysis_hash(cfg):
        raise error(f"{path} was analysed with analysis configuration {attrs['analysis_hash']}, the configuration "
                    f"given hashes to {jconfig.analysis_hash(cfg)}")
