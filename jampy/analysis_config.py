"""Checks of the ``analysis`` section of config.yaml beyond its schema.

Keys, types, ranges, defaults and meaning are in ``jampy/schema/config.schema.yaml``
(and README's key table); the schema validation has filled the defaults in
before :func:`validate` runs. This module adds the checks that relate keys.
"""

from __future__ import annotations

import copy


def validate(section: dict, cfg: dict) -> dict:
    """Return a copy of the analysis section; raise ConfigError naming a bad key."""
    from .config import ConfigError

    out = copy.deepcopy(section)
    bad = [t for t in out["T_report"] if not 1 <= t <= out["T_max"]]
    if bad:
        raise ConfigError(f"config key 'analysis.T_report': {bad} outside 1 .. analysis.T_max = {out['T_max']}")
    n = cfg.get("system", {}).get("n_particles")
    if n is not None and out["n_rearrangers"] > n:
        raise ConfigError(f"config key 'analysis.n_rearrangers': {out['n_rearrangers']} exceeds N = {n}")
    return out
