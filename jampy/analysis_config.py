"""Validation of the ``analysis`` section of config.yaml (defaults filled in).

Keys, defaults and meaning (method.md sections 4-6):

- ``T_max`` (100): horizons T = 1 .. T_max (time units) for c_i(T) and T_opt.
- ``T_report`` ([10, 50]): horizons whose c_i are stored for every particle and
  reported as <r_c> curves (figures 2 and 3).
- ``window`` (0.002): analysis window before each selected event,
  dgamma = gamma_r - gamma_p in [0, window].
- ``window_stride`` (1): every window_stride-th frame of the window is analysed
  (1 = every frame, the paper).
- ``min_window_snapshots`` (2): a system with fewer snapshots in its window is
  listed in the report and skipped.
- ``n_rearrangers`` (5): top 1..n_rearrangers particles by critical-mode
  participation and by D2min.
- ``event_threshold`` (1.1e-5): PE drop (eps) of a non-negligible rearrangement.
- ``d2min_cutoff`` (2.0): neighbour cutoff of D2min (small diameters).
- ``n_lowest`` (4): lowest non-trivial eigenfrequencies stored for every frame.
- ``spectrum_stride`` (1): the lowest eigenfrequencies are computed every
  spectrum_stride-th frame (and always at the event frames t and t+1).
- ``spectrum_method`` ("sparse"): "sparse" (shift-invert eigsh) or "dense" for
  the per-frame lowest eigenfrequencies; the window always uses the full
  dense spectrum.
- ``spearman_top_fraction`` (0.05): Spearman correlation of critical-mode
  participation and D2min over the particles in the top fraction by D2min.
- ``n_extreme`` (10): the highest- and lowest-controllability particles whose
  mean |e_omega|^2 is stored (figure 2).
- ``min_contacts`` (3): rattlers have fewer contacts (d + 1), removed iteratively.
- ``require_significant_event`` (true): skip (and list) a system whose largest
  PE drop with sigma_xy(t) > 0 is below ``event_threshold``.
"""

from __future__ import annotations

import copy

DEFAULTS = {
    "T_max": 100,
    "T_report": [10, 50],
    "window": 0.002,
    "window_stride": 1,
    "min_window_snapshots": 2,
    "n_rearrangers": 5,
    "event_threshold": 1.1e-5,
    "d2min_cutoff": 2.0,
    "n_lowest": 4,
    "spectrum_stride": 1,
    "spectrum_method": "sparse",
    "spearman_top_fraction": 0.05,
    "n_extreme": 10,
    "min_contacts": 3,
    "require_significant_event": True,
}

_INT_POS = ("T_max", "window_stride", "min_window_snapshots", "n_rearrangers", "n_lowest", "spectrum_stride",
            "n_extreme", "min_contacts")
_FLOAT_POS = ("window", "event_threshold", "d2min_cutoff", "spearman_top_fraction")


def validate(section: dict, cfg: dict) -> dict:
    """Return the analysis section with defaults; raise ConfigError naming a bad key."""
    from .config import ConfigError

    if section is None:
        section = {}
    if not isinstance(section, dict):
        raise ConfigError(f"config key 'analysis': must be a mapping, got {type(section).__name__}")
    out = copy.deepcopy(DEFAULTS)
    for k, v in section.items():
        if k not in DEFAULTS:
            raise ConfigError(f"config key 'analysis.{k}': unknown key (allowed: {', '.join(sorted(DEFAULTS))})")
        out[k] = v
    for k in _INT_POS:
        v = out[k]
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ConfigError(f"config key 'analysis.{k}': {v!r} must be a positive integer")
    for k in _FLOAT_POS:
        v = out[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
            raise ConfigError(f"config key 'analysis.{k}': {v!r} must be a positive number")
    if not isinstance(out["require_significant_event"], bool):
        raise ConfigError(f"config key 'analysis.require_significant_event': {out['require_significant_event']!r} must be true or false")
    if out["spearman_top_fraction"] > 1:
        raise ConfigError(f"config key 'analysis.spearman_top_fraction': {out['spearman_top_fraction']} must be <= 1")
    if out["spectrum_method"] not in ("sparse", "dense"):
        raise ConfigError(f"config key 'analysis.spectrum_method': {out['spectrum_method']!r} is not one of sparse, dense")
    tr = out["T_report"]
    if not isinstance(tr, list) or not tr or not all(isinstance(t, int) and not isinstance(t, bool) for t in tr):
        raise ConfigError(f"config key 'analysis.T_report': {tr!r} must be a non-empty list of integers")
    bad = [t for t in tr if not 1 <= t <= out["T_max"]]
    if bad:
        raise ConfigError(f"config key 'analysis.T_report': {bad} outside 1 .. analysis.T_max = {out['T_max']}")
    n = cfg.get("system", {}).get("n_particles")
    if n is not None and out["n_rearrangers"] > n:
        raise ConfigError(f"config key 'analysis.n_rearrangers': {out['n_rearrangers']} exceeds N = {n}")
    return out
