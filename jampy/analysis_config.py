"""Validation of the ``analysis`` section of config.yaml (defaults filled in)."""

from __future__ import annotations

import copy

DEFAULTS = {}


def validate(section: dict, cfg: dict) -> dict:
    """Return the analysis section with defaults; raise ConfigError naming a bad key."""
    from .config import ConfigError

    if not isinstance(section, dict):
        raise ConfigError(f"config key 'analysis': must be a mapping, got {type(section).__name__}")
    out = copy.deepcopy(DEFAULTS)
    for k, v in section.items():
        if k not in DEFAULTS:
            raise ConfigError(f"config key 'analysis.{k}': unknown key (allowed: {', '.join(sorted(DEFAULTS)) or 'none yet'})")
        out[k] = v
    return out
