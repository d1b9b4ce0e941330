"""What the figures show: analysed systems, reported horizons, best/worst system, table rows."""

from __future__ import annotations

import numpy as np

from jampy.config import settings


def ok_systems(summary):
    """The analysed systems (status ok) of the summary, in its order."""
    return [s for s in summary.get("systems", []) if s.ok]


def t_report(summary, cfg):
    """The reported horizons, largest first (from the analysis files, else cfg)."""
    ok = ok_systems(summary)
    if ok:
        tr = [int(t) for t in ok[0].data["T_report"]]
    else:
        tr = [int(t) for t in settings(cfg).analysis.T_report]
    return sorted(tr, reverse=True)


def fig2_T(t_rep):
    """The two horizons of figures 2 and 3: 50 and 10 when reported, else the two largest."""
    if 50 in t_rep and 10 in t_rep:
        return [50, 10]
    return list(t_rep[:2])


def horizons_text(summary, cfg):
    """The horizons of figures 2 and 3 as a caption says them: "T = 50 and T = 10"."""
    return " and ".join(f"T = {T}" for T in fig2_T(t_report(summary, cfg)))


def t_max(summary, cfg):
    """The largest horizon of the T_opt search (the analysis files' T, else analysis.T_max)."""
    ok = ok_systems(summary)
    if ok and "T" in ok[0].data and len(ok[0].data["T"]):
        return int(round(float(np.max(ok[0].data["T"]))))
    return int(settings(cfg).analysis.T_max)


def best_worst(summary):
    """(best, worst) analysed system by Spearman (NaN never wins; ties: first in seed order)."""
    ok = sorted(ok_systems(summary), key=lambda s: s.seed)
    if not ok:
        return None, None
    rho = np.array([s.event.spearman for s in ok], dtype=float)
    if not np.isfinite(rho).any():
        return ok[0], ok[0]
    return ok[int(np.nanargmax(rho))], ok[int(np.nanargmin(rho))]


def n_rearrangers(summary):
    """How many rearrangers per definition the rank tables hold (0 without rank curves)."""
    return max([int(r["rearranger"]) for r in summary.get("ranks", [])] or [0])


def table_rows(summary, key, **match):
    """Rows of summary[key] ("ranks" or "t_opt") whose columns equal (or are in) the given values."""
    out = []
    for r in summary.get(key, []):
        if all((r[k] in v) if isinstance(v, (list, tuple, set)) else r[k] == v for k, v in match.items()):
            out.append(r)
    return out


def curve(rows):
    """(dgamma, mean, sem) arrays of table rows, sorted by dgamma."""
    rows = sorted(rows, key=lambda r: r["dgamma"])
    return (np.array([float(r["dgamma"]) for r in rows]), np.array([float(r["mean"]) for r in rows]),
            np.array([float(r["sem"]) for r in rows]))


def system_series(system, name):
    """A per-system series (attribute, else data entry) as a float array, or None."""
    v = getattr(system, name, None)
    if v is None:
        v = (getattr(system, "data", None) or {}).get(name)
    if v is None:
        return None
    return np.asarray(v, dtype=float)
