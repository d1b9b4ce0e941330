"""How well a per-particle predictor picks out the rearranging particles (one frame).

Every predictor of the league table (and c_i(T) at every horizon) is scored
by :func:`score` with the same metrics, on the same particles:

- ``rank_top1_<definition>``: normalised rank (1 = highest value, 0 = lowest,
  0.5 = chance) of the top rearranger of a definition (critical mode, D2min);
- ``rank_topk_<definition>``: the mean normalised rank of the top 1..k
  rearrangers (k = ``analysis.n_rearrangers``, 5 in the paper);
- ``auc``: ROC-AUC of the predictor for the event's top ``top_fraction`` of
  particles by D2min (the Mann-Whitney probability that a rearranging particle
  scores above a non-rearranging one; 0.5 = chance, ties count one half);
- ``precision``: the fraction of the ``top_fraction`` highest-scoring particles
  that are among those rearranging particles (chance = ``top_fraction``; a tie group
  at the cut counts with the share of it that fits, so ties are not broken by index).

Particles scored: the valid ones of the frame (non-rattlers with a finite value).
The rearranging set for AUC and precision is chosen among the non-rattlers of the
event frame t (the D2min rearrangers' rule) and intersected with the valid ones.

Reference: T. Fawcett, Pattern Recognition Letters 27, 861 (2006) (ROC analysis);
D. Richard et al., Phys. Rev. Materials 4, 113609 (2020) (indicators of plasticity
compared by ranks and ROC curves).
"""

from __future__ import annotations

import numpy as np
import scipy.stats

from jampy.physics.controllability import normalised_rank
from jampy.vocabulary import DEFINITIONS, METRICS

__all__ = ["METRICS", "positives_from_d2min", "score", "top_by_d2min"]



def top_by_d2min(d2min, rattlers, top_fraction: float, minimum: int = 1) -> np.ndarray:
    """Indices of the top ``top_fraction`` (at least ``minimum``) of the non-rattlers with a finite D2min,
    highest first (ties in index order)."""
    d2 = np.asarray(d2min, dtype=float)
    ok = np.flatnonzero(np.isfinite(d2) & ~np.asarray(rattlers, dtype=bool))
    n_top = max(minimum, int(round(top_fraction * len(ok))))
    return ok[np.argsort(-d2[ok], kind="stable")[:n_top]]


def positives_from_d2min(d2min, rattlers, top_fraction: float) -> np.ndarray:
    """The rearranging set of the ROC metrics: the top ``top_fraction`` of non-rattlers by D2min (>= 1)."""
    out = np.zeros(len(d2min), dtype=bool)
    out[top_by_d2min(d2min, rattlers, top_fraction)] = True
    return out


def _precision_at(v, y, k: int) -> float:
    """Fraction of positives among the k highest values; a tie group straddling the cut counts with the
    share of its members that fit (the expectation over random tie-breaking), so the result does not
    depend on the particles' order."""
    kth = np.sort(v)[::-1][k - 1]
    above = v > kth
    tied = v == kth
    n_above = int(above.sum())
    return float((y[above].sum() + (k - n_above) * y[tied].mean()) / k)


def score(values, rearrangers, positives, top_fraction: float) -> dict:
    """The :data:`METRICS` of one or several predictors on one frame.

    Parameters
    ----------
    values : (N,) or (N, P) array_like
        Predictor values, oriented so that higher means "predicted to rearrange"; NaN for
        particles not scored (rattlers of the frame).
    rearrangers : (2, k) array of int
        Top-k particle indices per definition (order of :data:`DEFINITIONS`), top first.
    positives : (N,) bool array
        The rearranging set of the ROC metrics (:func:`positives_from_d2min`).
    top_fraction : float
        Fraction of the valid particles taken as predicted for ``precision``.

    Returns
    -------
    dict
        metric name -> (P,) array (a float for 1-D ``values``). NaN where undefined (no valid
        particle, no positive or no negative among them).
    """
    v = np.asarray(values, dtype=float)
    one = v.ndim == 1
    if one:
        v = v[:, None]
    n, p = v.shape
    pos = np.asarray(positives, dtype=bool)
    rr = np.asarray(rearrangers)
    out = {m: np.full(p, np.nan) for m in METRICS}
    ranks = normalised_rank(v, axis=0)  # NaN-aware; 1 = highest
    for d, name in enumerate(DEFINITIONS):
        r = ranks[rr[d]]  # (k, P)
        out[f"rank_top1_{name}"] = r[0]
        with np.errstate(invalid="ignore"):
            cnt = np.sum(np.isfinite(r), axis=0)
            out[f"rank_topk_{name}"] = np.where(cnt > 0, np.nansum(r, axis=0) / np.maximum(cnt, 1), np.nan)
    for c in range(p):
        col = v[:, c]
        valid = np.flatnonzero(np.isfinite(col))
        m = len(valid)
        if m < 2:
            continue
        y = pos[valid]
        n_pos = int(y.sum())
        n_neg = m - n_pos
        if n_pos and n_neg:
            asc = scipy.stats.rankdata(col[valid], method="average")
            out["auc"][c] = (asc[y].sum() - n_pos * (n_pos + 1) / 2.0) / (n_pos * n_neg)
        if n_pos:
            out["precision"][c] = _precision_at(col[valid], y, max(1, int(round(top_fraction * m))))
    if one:
        return {k: float(val[0]) for k, val in out.items()}
    return out
