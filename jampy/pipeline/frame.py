"""One frame end to end: rattlers, dynamical matrix, spectrum, vibrality, c_i(T).

:func:`analyse_frame` is what the per-system analysis (and ``jampy frame``) runs on
every window snapshot: the full dense spectrum (``spectrum="dense"``), or the fast path of
:mod:`jampy.physics.fast_spectrum` with its error estimate and a dense fallback
(``spectrum="fast"``, ``analysis.spectrum``); :func:`lowest_omega2` is the cheap per-frame
spectrum of figure 1 (shift-invert ``eigsh`` for large frames).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from jampy.physics import controllability as ctl
from jampy.physics import fast_spectrum, modes
from jampy.physics.hessian import dynamical_matrix
from jampy.physics.rattlers import find_rattlers


@dataclass
class FrameAnalysis:
    """Result of :func:`analyse_frame` for one packing (arrays over all N particles).

    ``c`` and ``vibrality`` are NaN for rattlers; ``omega2`` and ``evecs`` are
    the spectrum of the dynamical matrix of the kept (non-rattler) particles: all of it
    (``spectrum == "dense"``) or its ``k_low`` lowest modes (``"fast"``).
    ``spectrum`` says which path gave the result (``"dense"``, ``"fast"``, or
    ``"fast->dense"`` for a fast frame whose estimate exceeded the tolerance and was redone
    dense); ``spectrum_error`` is the fast path's a-posteriori normalised-rank error estimate
    (NaN for a dense frame; for a fallback, the estimate that triggered it), and
    ``spectrum_error_T`` the same per horizon ``T`` (None for a dense frame or without ``T``).
    """

    rattlers: np.ndarray
    kept: np.ndarray
    omega2: np.ndarray
    evecs: np.ndarray
    c: np.ndarray | None
    vibrality: np.ndarray
    n_unstable: int
    spectrum: str = "dense"
    spectrum_error: float = float("nan")
    spectrum_error_T: np.ndarray | None = None


def _spread(values_kept, kept, n, fill=np.nan):
    out = np.full((n,) + values_kept.shape[1:], fill, dtype=float)
    out[kept] = values_kept
    return out


def analyse_frame(positions, diameters, box, T=None, min_contacts: int = 3, *, spectrum: str = "dense",
                  fast=None) -> FrameAnalysis:
    """Rattlers, dynamical matrix, spectrum, vibrality and c_i(T) of one frame.

    Parameters
    ----------
    positions : (N, 2) array
        Positions (length).
    diameters : (N,) array
    box : jampy.geometry.box.Box
    T : array_like, optional
        Horizons for c_i(T) (time units); None skips c.
    min_contacts : int
        Rattler criterion (d + 1 = 3 in 2D), applied iteratively.
    spectrum : {"dense", "fast"}
        ``analysis.spectrum``: the full eigendecomposition, or
        :func:`jampy.physics.fast_spectrum.fast_predictors` with a dense redo where its
        estimate exceeds ``fast.rank_tol``.
    fast : object or dict, optional
        ``analysis.fast`` (``k_low``, ``distance``, ``rank_tol``, ``u_distance``, ``u_horizon``); default the schema's.
    """
    if spectrum not in ("dense", "fast"):
        raise ValueError(f"analysis.spectrum must be 'dense' or 'fast', got {spectrum!r}")
    n = len(positions)
    rat = find_rattlers(positions, diameters, box, min_contacts=min_contacts)
    kept = np.flatnonzero(~rat)
    D = dynamical_matrix(positions, diameters, box, keep=~rat)
    err, err_T = float("nan"), None
    if spectrum == "fast" and T is not None:
        opt = _fast_options(fast)
        split = {"u_distance": int(opt["u_distance"]), "u_horizon": float(opt["u_horizon"])} if opt["u_distance"] else {}
        r = fast_spectrum.fast_predictors(D, np.asarray(T, dtype=float), k_low=opt["k_low"],
                                          distance=opt["distance"], **split)
        cls = modes.classify_modes(r.omega2, r.evecs, scale=modes.spectral_scale(D), warn=False)
        err, err_T = r.rank_error, np.asarray(r.rank_error_T, dtype=float)
        if np.isfinite(err) and err <= opt["rank_tol"]:
            return FrameAnalysis(rat, kept, r.omega2, r.evecs, _spread(r.c, kept, n), _spread(r.vibrality, kept, n),
                                 cls.n_unstable, "fast", err, err_T)
        spectrum = "fast->dense"
    w2, V = modes.normal_modes(D)
    cls = modes.classify_modes(w2, V, warn=False)
    v = _spread(ctl.vibrality(w2, V, warn=False), kept, n)
    c = None
    if T is not None:
        c = _spread(ctl.average_controllability(w2, V, np.asarray(T, dtype=float), warn=False), kept, n)
    return FrameAnalysis(rat, kept, w2, V, c, v, cls.n_unstable, spectrum, err, err_T)


def _fast_options(fast) -> dict:
    """``analysis.fast`` as a dict with every key (schema defaults for those not given)."""
    out = {"k_low": fast_spectrum.DEFAULT_K_LOW, "distance": fast_spectrum.DEFAULT_DISTANCE,
           "rank_tol": fast_spectrum.RANK_TOL, "u_distance": 0, "u_horizon": 15.0}
    if fast is None:
        return out
    given = fast if isinstance(fast, dict) else {k: getattr(fast, k) for k in out if hasattr(fast, k)}
    out.update({k: v for k, v in given.items() if v is not None})
    return out


def lowest_modes(positions, diameters, box, k: int, method: str = "sparse", min_contacts: int = 3):
    """At least the k + 2 lowest modes of a frame (rattlers removed): shift-invert ``eigsh`` for large
    frames, the full dense spectrum for small ones (or ``method="dense"``).

    Returns ``rattlers, D, omega2, evecs`` (D: the dynamical matrix of the non-rattlers).
    """
    rat = find_rattlers(positions, diameters, box, min_contacts=min_contacts)
    D = dynamical_matrix(positions, diameters, box, keep=~rat)
    m = D.shape[0]
    if method == "dense" or m <= 4 * (k + 2) or m <= 400:
        w2, V = modes.normal_modes(D)
    else:
        w2, V = modes.normal_modes(D, method="sparse", k=min(m - 1, k + 2))
    return rat, D, w2, V


def lowest_omega2(positions, diameters, box, k: int, method: str = "sparse", min_contacts: int = 3):
    """The k lowest non-translation eigenvalues omega^2 of a frame (rattlers removed)."""
    _, _, w2, V = lowest_modes(positions, diameters, box, k, method, min_contacts)
    return modes.lowest_nontrivial_values(w2, V, k)
