"""Rearrangement events in an AQS series (method.md sections 4 and 6).

All functions work on per-frame arrays (frame k at strain ``gamma_k``) and use
the pair of frames ``(t, t+1)``: ``dPE(t) = PE(t+1) - PE(t)``.
"""

from __future__ import annotations

import numpy as np

from jampy.vocabulary import TIE_RULES

#: PE drop above which a rearrangement is non-negligible (method.md section 4), eps.
EVENT_THRESHOLD = 1.1e-5


def energy_changes(pe) -> np.ndarray:
    """``dPE(t) = PE(t+1) - PE(t)`` for t = 0 .. n-2."""
    pe = np.asarray(pe, dtype=float)
    return pe[1:] - pe[:-1]


def select_event(pe, shear_stress, require_positive_stress: bool = True, min_frame: int = 0, valid=None):
    """The selected event: the pair (t, t+1) with the largest energy drop.

    Among the t with ``sigma_xy(t) >= 0`` (if ``require_positive_stress``; the
    paper's wording, "non-negative shear stress at the start of the drop",
    method.md section 4) and ``t >= min_frame``; only drops (dPE < 0) count.
    Returns t, or None if no frame qualifies. Ties go to the earliest t.
    ``valid`` (bool per frame, e.g. the FIRE ``converged`` flags) excludes every
    pair with an invalid frame t or t+1.
    """
    d = energy_changes(pe)
    sig = np.asarray(shear_stress, dtype=float)[:-1]
    ok = d < 0
    if require_positive_stress:
        ok &= sig >= 0
    ok[: max(0, min_frame)] = False
    if valid is not None:
        v = np.asarray(valid, dtype=bool)
        ok &= v[:-1] & v[1:]
    if not ok.any():
        return None
    cand = np.where(ok, d, np.inf)
    return int(np.argmin(cand))


def elastic_energy_changes(shear_stress, strain, box_area: float) -> np.ndarray:
    """``A sigma_xy(t) (gamma(t+1) - gamma(t))``: the PE change of step t were it elastic (eps).

    To first order in the strain step, an affine shear of a packing of area ``A`` (d^2)
    under shear stress ``sigma_xy`` (eps/d^2, the sign convention of :mod:`jampy.io.shear_nc`,
    dPE/dgamma = A sigma_xy) changes its energy by ``A sigma_xy dgamma``; the next order,
    ``A G dgamma^2 / 2``, is ~1e-3 of it at the paper's step. Against a negative stress the
    PE falls smoothly by this much at every step without any rearrangement.
    """
    sig = np.asarray(shear_stress, dtype=float)[:-1]
    return float(box_area) * sig * np.diff(np.asarray(strain, dtype=float))


def significant_events(pe, threshold: float = EVENT_THRESHOLD, shear_stress=None, elastic=None) -> np.ndarray:
    """Frames t whose PE drop ``-dPE(t)`` exceeds ``threshold`` (ascending).

    Parameters
    ----------
    pe : array (n_frames,)
        Potential energy per frame (eps).
    threshold : float
        Smallest drop that counts (eps; method.md section 4).
    shear_stress : array (n_frames,), optional
        With it, only the t with ``sigma_xy(t) >= 0`` (the drops the event selection may
        choose, the paper's non-negligible events).
    elastic : array (n_frames - 1,), optional
        The elastic part of each step's PE change (:func:`elastic_energy_changes`). With it, a
        step whose elastic part is negative (sheared against a negative stress) counts only if
        its drop beyond the elastic unloading, ``-(dPE - A sigma_xy dgamma)``, exceeds
        ``threshold`` too; steps at ``sigma_xy >= 0`` keep the paper's rule. Without it, any
        drop above ``threshold`` counts, smooth elastic unloading included.
    """
    d = energy_changes(pe)
    drop = -d
    if elastic is not None:
        el = np.asarray(elastic, dtype=float)
        if el.shape != d.shape:
            raise ValueError(f"elastic has shape {el.shape}, the PE changes {d.shape}")
        drop = drop + np.minimum(el, 0.0)  # the drop beyond an elastic unloading; unchanged where el >= 0
    t = np.flatnonzero(drop > threshold)
    if shear_stress is not None:
        t = t[np.asarray(shear_stress, dtype=float)[t] >= 0]
    return t


def strain_since_previous(events, strain) -> np.ndarray:
    """Strain between each event and the previous one (NaN for the first).

    The event at t happens between ``strain[t]`` and ``strain[t+1]``; intervals
    are measured between the frames t before the events.
    """
    events = np.asarray(events, dtype=int)
    strain = np.asarray(strain, dtype=float)
    out = np.full(len(events), np.nan)
    if len(events) > 1:
        out[1:] = np.diff(strain[events])
    return out


def window_frames(t: int, strain, window: float, stride: int = 1) -> np.ndarray:
    """Snapshot frames before the event at t with ``dgamma = strain[t] - strain[f]`` in [0, window].

    Ordered by increasing dgamma (frame t first), every ``stride``-th frame.
    A relative slack of 1e-9 keeps the end point despite strain round-off.
    """
    strain = np.asarray(strain, dtype=float)
    frames = np.arange(t, -1, -1)
    dg = strain[t] - strain[frames]
    keep = dg <= window * (1 + 1e-9) + 1e-15
    return frames[keep][::stride]




def optimal_horizon(ranks, T, ties: str = "first"):
    """T_opt: the horizon that gives a particle its highest rank.

    Parameters
    ----------
    ranks : array (..., len(T))
        Normalised rank of the particle at each horizon.
    T : array (len(T),)
        Horizons.
    ties : {"first", "last", "mean", "median"}
        Which of the horizons that share the highest rank is T_opt: the smallest, the
        largest, or the mean or median of all of them (normalised ranks are multiples of
        1/(n-1), so ties are exact and frequent).

    Returns
    -------
    t_opt, r_opt, tied : arrays (...)
        T_opt by the rule, the highest rank (the same for every rule), and the fraction
        of the horizons that attain it. NaN where all ranks are NaN (e.g. a rattler).
    """
    if ties not in TIE_RULES:
        raise ValueError(f"ties must be one of {TIE_RULES}, got {ties!r}")
    ranks = np.asarray(ranks, dtype=float)
    T = np.asarray(T, dtype=float)
    allnan = np.all(np.isnan(ranks), axis=-1)
    filled = np.where(np.isnan(ranks), -np.inf, ranks)
    r_best = filled.max(axis=-1)
    is_max = filled == r_best[..., None]
    n_max = is_max.sum(axis=-1)
    if ties == "first":
        t_opt = T[np.argmax(is_max, axis=-1)]
    elif ties == "last":
        t_opt = T[len(T) - 1 - np.argmax(is_max[..., ::-1], axis=-1)]
    elif ties == "mean":
        t_opt = (is_max * T).sum(axis=-1) / np.maximum(n_max, 1)
    else:  # median of the maximisers (mean of the two middle ones for an even count)
        Tm = np.where(is_max, T, np.nan)
        t_opt = np.nanmedian(np.where(allnan[..., None], 0.0, Tm), axis=-1)
    nan = np.nan
    return (np.where(allnan, nan, t_opt), np.where(allnan, nan, r_best),
            np.where(allnan, nan, n_max / len(T)))


def strain_to_previous_event(t_event: int, events, strain) -> float:
    """Strain from the selected event at ``t_event`` back to the previous non-negligible event.

    The paper's <dgamma> (the typical strain between the selected event and the previous
    non-negligible one, which sets its window of 0.002); NaN if no event precedes it.
    """
    events = np.asarray(events, dtype=int)
    prev = events[events < t_event]
    return float(strain[t_event] - strain[prev[-1]]) if len(prev) else float("nan")


def top_k(values, k: int, exclude=None) -> np.ndarray:
    """Indices of the k largest values (descending), NaN and ``exclude`` skipped."""
    v = np.array(values, dtype=float)
    if exclude is not None:
        v[np.asarray(exclude, dtype=bool)] = np.nan
    order = np.argsort(np.where(np.isnan(v), -np.inf, -v), kind="stable")
    order = order[~np.isnan(v[order])]
    return order[:k]
