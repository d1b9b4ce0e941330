"""The configuration files a user names (``jampy validate``, ``jampy estimate``, ``jampy status``): merged in
order over the base file (``./config.yaml`` unless ``--base`` or ``--no-base``), as Snakemake merges its
``--configfile`` overlays, and the run folder a configuration names (``results/<run_name>``)."""

from __future__ import annotations

from pathlib import Path

from jampy import config as jconfig
from jampy.io.paths import atomic

__all__ = ["base_file", "merged", "run_folder", "validate_files", "write_resolved"]


def base_file(files, base_arg, no_base):
    """The file merged under ``files``: --base, else ./config.yaml if it exists and is not among them."""
    if no_base:
        return None
    cand = Path(base_arg) if base_arg else Path("config.yaml")
    if cand.exists() and all(Path(f).resolve() != cand.resolve() for f in files):
        return cand
    return None


def validate_files(files, base=None, no_base=False, resolved=None) -> str:
    """Validate the YAML ``files`` merged over the base (:func:`base_file`; no files: ./config.yaml, or ``base``,
    alone) and, with ``resolved``, write the configuration with every default filled in there. Returns the line
    ``jampy validate`` prints: the files, the configuration hash, the ensemble. Raises ``ConfigError`` naming the
    key or file."""
    if not files:
        if not Path(base or "config.yaml").exists():
            raise jconfig.ConfigError(f"{base or 'config.yaml'}: no such file here; give the files to validate")
        files, base, no_base = [base or "config.yaml"], None, True
    base = base_file(files, base, no_base)
    cfg = jconfig.load(*files, base=base, ensemble=True)
    names = " + ".join(str(f) for f in ([base] if base else []) + list(files))
    line = (f"{names}: valid (hash {jconfig.config_hash(cfg)}); {cfg['system']['n_systems']} systems of "
            f"N = {cfg['system']['n_particles']}, seeds {jconfig.seeds(cfg)[0]}..{jconfig.seeds(cfg)[-1]}")
    if resolved:
        write_resolved(cfg, resolved)
    return line


def write_resolved(cfg: dict, out) -> None:
    """The validated configuration ``cfg`` with every default filled in, written to ``out`` (atomically)."""
    with atomic(out) as tmp:
        jconfig.write_resolved(cfg, tmp)


def merged(files, base_arg, no_base) -> dict:
    """The validated ensemble configuration of ``files`` merged over the base (:func:`base_file`); no files:
    the base alone. Raises ``ConfigError`` where there is neither."""
    base = base_file(files, base_arg, no_base)
    if not files and base is None:
        raise jconfig.ConfigError(f"{base_arg or 'config.yaml'}: no such file here: give the configuration files "
                                  f"(e.g. jampy estimate <repo>/config.yaml) or run it in the repository")
    return jconfig.load(*files, base=base, ensemble=True) if files else jconfig.load(base, ensemble=True)


def run_folder(run=None) -> Path:
    """The run folder ``run``, or without it ``results/<run_name>`` of ./config.yaml; ``ConfigError`` where
    there is none."""
    run_dir = Path(run) if run else None
    if run_dir is None:
        if not Path("config.yaml").exists():
            raise jconfig.ConfigError("no ./config.yaml here: give the run folder (results/<run_name>)")
        run_dir = Path("results") / str(jconfig.load("config.yaml", ensemble=True)["run_name"])
    if not run_dir.is_dir():
        raise jconfig.ConfigError(f"{run_dir}: no such run folder (give results/<run_name>)")
    return run_dir
