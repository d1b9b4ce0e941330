"""Input files that belong together, checked before any work: one line naming the files.

A command given a ``shear.nc`` and an ``analysis.nc`` (analyse, league-system, export, record)
refuses, before it computes anything, a trajectory in the folder ``seed<K>`` that holds another
seed, a trajectory simulated with another configuration than the one given, and an analysis of
another system or analysis configuration. Every file records what it is (``seed``,
``config_hash``, ``analysis_hash``: docs/reference/outputs.md); a file without one of those attributes is
refused (:mod:`jampy.io.identity`), never read with a default.
"""

from __future__ import annotations

from pathlib import Path

from jampy import config as jconfig
from jampy.io import identity
from jampy.io.paths import seed_of_folder


def check_trajectory(path, attrs: dict, cfg: dict | None = None, *, strict: bool = False,
                     error: type[Exception] = jconfig.ConfigError) -> None:
    """Refuse a ``shear.nc`` (its global attributes ``attrs``) in the folder of another seed, or of
    another simulation configuration than ``cfg``, or one without its identity (``seed``, ``config_hash``;
    raises ``error``). ``strict`` is accepted for callers of earlier versions; the identity is always required."""
    try:
        identity.check_shear(path, attrs)
    except identity.IdentityError as exc:
        raise error(str(exc)) from None
    folder = seed_of_folder(Path(path).resolve())
    if folder is not None and int(attrs["seed"]) != folder:
        raise error(f"{path} holds the trajectory of seed {attrs['seed']}, not of seed{folder}: a copied file? "
                    "Delete it and rerun the shear rule")
    if cfg is None:
        return
    want = jconfig.simulation_hash(cfg)
    if str(attrs.get("config_hash")) != want:
        raise error(f"{path} was simulated with configuration hash {attrs.get('config_hash')}, the configuration "
                    f"given hashes to {want}: give the run's configuration (results/<run>/config.yaml)")


def check_analysis(path, attrs: dict, shear_path, shear_attrs: dict, cfg: dict | None = None, *,
                   strict: bool = False, error: type[Exception] = jconfig.ConfigError) -> None:
    """Refuse an ``analysis.nc`` (global attributes ``attrs``) that is not of the trajectory ``shear_path``
    (its seed and simulation hash) or, with ``cfg``, not of its analysis configuration, or one without its identity
    (``seed``, ``config_hash``, ``analysis_hash``; raises ``error``)."""
    try:
        identity.require(path, attrs, ("seed", "config_hash", "analysis_hash"))
    except identity.IdentityError as exc:
        raise error(str(exc)) from None
    for key in ("seed", "config_hash"):
        if str(attrs.get(key)) != str(shear_attrs.get(key)):
            raise error(f"{path} ({key} {attrs.get(key)}) is not the analysis of {shear_path} ({key} "
                        f"{shear_attrs.get(key)}): give the analysis.nc of the same system")
    if cfg is not None and str(attrs["analysis_hash"]) != jconfig.analysis_hash(cfg):
        raise error(f"{path} was analysed with analysis configuration {attrs['analysis_hash']}, the configuration "
                    f"given hashes to {jconfig.analysis_hash(cfg)}")


def check_trajectory_file(nc, cfg: dict | None = None) -> dict:
    """Refuse, before any work, a shear.nc of another configuration than ``cfg`` or one that sits in the
    folder of another seed (:func:`check_trajectory`); returns its attributes."""
    from jampy.io.shear_nc import ShearTrajectory

    with ShearTrajectory(nc) as tr:
        at = tr.attrs()
    check_trajectory(nc, at, cfg)
    return at


def check_analysis_file(analysis, shear_at: dict, nc, cfg: dict | None = None) -> None:
    """Refuse an analysis.nc that is not of the trajectory ``nc`` (seed, simulation hash) or, with ``cfg``,
    not of its analysis configuration (:func:`check_analysis`)."""
    from jampy.io.analysis_nc import read_attrs

    check_analysis(analysis, read_attrs(analysis), nc, shear_at, cfg)
