r"""Average controllability and vibrality of particles in a jammed packing.

Linearised dynamics with unit masses, ``x'' = -D x``, as the first-order system
``Y' = A Y + B u`` with ``Y = (x, x')``, ``A = [[0, I], [-D, 0]]`` and ``B`` the
velocity inputs of the driven particle(s). The controllability Gramian over a
horizon ``T`` is ``W_C = int_0^T e^{At} B B^T e^{A^T t} dt`` and the average
controllability is ``Tr W_C`` (method.md section 5). With the normal modes
``(omega_k^2, e_k)`` of ``D`` and input on particle ``i`` only,

.. math::

    c_i(T) = \sum_k \alpha(\omega_k, T) |e_{i,k}|^2,
    \qquad
    \alpha(\omega, T) = \int_0^T \Big[\frac{\sin^2 \omega t}{\omega^2}
                                    + \cos^2 \omega t\Big] dt
    = \frac{T(\omega^2 + 1)}{2\omega^2}
      + \frac{\sin(2\omega T)(\omega^2 - 1)}{4\omega^3}.

Units: reduced (Lennard-Jones-like) units with ``eps = m = sigma = 1`` (sigma
the small diameter): time in ``sqrt(m sigma^2 / eps)``, ``omega^2`` in
``eps / (m sigma^2)``. The trace adds the position block of the Gramian
(``int sin^2(omega t)/omega^2 dt``, dimension time^3 per unit input) to the
velocity block (``int cos^2(omega t) dt``, dimension time), so ``alpha`` and
``c_i`` are only meaningful in these reduced units, as in the paper.

Vibrality (Tong & Xu 2014) is ``v_i = sum_j |e_{i,j}|^2 / omega_j^2`` over all
modes but the two translations: the trace of particle ``i``'s diagonal block
of the Moore-Penrose pseudo-inverse ``D^+``.

References
----------
.. [1] E. G. Teich, J. Z. Kim, D. S. Bassett, "Linear control theory for jammed
   particle systems" (method.md sections 5 and 8).
.. [2] H. Tong, N. Xu, "Order parameter for structural heterogeneity in
   disordered solids", Phys. Rev. E 90, 010401(R) (2014) (vibrality).
.. [3] F. Pasqualetti, S. Zampieri, F. Bullo, "Controllability metrics,
   limitations and algorithms for complex networks", IEEE Trans. Control Netw.
   Syst. 1, 40 (2014) (average controllability = trace of the Gramian).
.. [4] C. F. Van Loan, "Computing integrals involving the matrix exponential",
   IEEE Trans. Autom. Control 23, 395 (1978) (used by the tests).
.. [5] N. J. Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed.,
   SIAM (2002), sections 3.1 and 5.1 (rounding-error bounds of sums and
   Horner's rule, used in :func:`alpha`).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import scipy.stats

from jampy.physics.modes import (
    DEFAULT_REL_TOL,
    classify_modes,
    participation,
)

__all__ = [
    "ALPHA_SERIES_TERMS",
    "ALPHA_X_SWITCH",
    "alpha",
    "average_controllability",
    "normalised_rank",
    "vibrality",
]

# ---------------------------------------------------------------------------
# alpha(omega, T)
# ---------------------------------------------------------------------------

#: Switch point of :func:`alpha` in ``|x|``, ``x = 2 omega T``: the Taylor
#: series is used for ``|x| < ALPHA_X_SWITCH``, the closed form beyond it.
ALPHA_X_SWITCH = 2.0

#: Number of Taylor terms (powers ``z^0 .. z^11`` of ``z = x^2``). At
#: ``|z| = 4`` the first omitted terms are ``4^12/25! = 1.1e-18`` (sinc part)
#: and ``4^12/27! = 1.5e-21`` (cubic part): below 1e-17 relative to the parts,
#: which are >= 0.78 and >= 0.136 there.
ALPHA_SERIES_TERMS = 12

# Taylor coefficients in powers of (-z):  C(z) = sin(x)/x,  S(z) = (x - sin x)/x^3.
_C_COEF = np.array([1.0 / math.factorial(2 * k + 1) for k in range(ALPHA_SERIES_TERMS)])
_S_COEF = np.array([1.0 / math.factorial(2 * k + 3) for k in range(ALPHA_SERIES_TERMS)])


def _horner(coef, u):
    """``sum_k coef[k] u^k`` by Horner's rule (``u`` an ndarray)."""
    out = np.full_like(u, coef[-1])
    for c in coef[-2::-1]:
        out *= u
        out += c
    return out


def _sinc_parts(omega2, T):
    r"""``C = sin(x)/x`` and ``S = (x - sin x)/x^3`` with ``x = 2 T sqrt(omega2)``.

    Both are entire functions of ``z = x^2 = 4 omega2 T^2`` and are evaluated as
    such, so ``omega2 < 0`` gives their analytic continuation
    ``sinh(y)/y`` and ``(sinh y - y)/y^3`` with ``y = 2 T sqrt(-omega2)``.
    """
    z = 4.0 * omega2 * T * T
    C = np.full(z.shape, np.nan)
    S = np.full(z.shape, np.nan)
    small = np.abs(z) < ALPHA_X_SWITCH**2
    if small.any():
        u = -z[small]
        C[small] = _horner(_C_COEF, u)
        S[small] = _horner(_S_COEF, u)
    with np.errstate(over="ignore", invalid="ignore"):
        pos = (z >= ALPHA_X_SWITCH**2)
        if pos.any():
            x = 2.0 * T[pos] * np.sqrt(omega2[pos])
            s = np.sin(x)
            C[pos] = s / x
            S[pos] = (x - s) / (x * x * x)
        neg = (z <= -(ALPHA_X_SWITCH**2))
        if neg.any():
            y = 2.0 * np.abs(T[neg]) * np.sqrt(-omega2[neg])
            sh = np.sinh(y)
            C[neg] = sh / y
            S[neg] = (sh - y) / (y * y * y)
    return C, S


def alpha(omega2, T):
    r"""Controllability weight ``alpha(omega, T)`` of one normal mode.

    .. math::

        \alpha = \frac{T(\omega^2+1)}{2\omega^2}
               + \frac{\sin(2\omega T)(\omega^2-1)}{4\omega^3}
               = \frac{T}{2}\Big(1 + \frac{\sin x}{x}\Big)
                 + 2T^3\,\frac{x - \sin x}{x^3},
        \qquad x = 2\omega T,

    evaluated as a function of ``omega^2`` without cancellation.

    Parameters
    ----------
    omega2 : array_like
        Squared angular frequency ``omega^2`` (``eps / (m sigma^2)``): an
        eigenvalue of the dynamical matrix. Negative values are allowed.
    T : array_like
        Control horizon (``sqrt(m sigma^2 / eps)``). Broadcast against
        ``omega2``.

    Returns
    -------
    ndarray
        ``alpha``, shape ``broadcast(omega2, T)``. ``alpha(0, T) = T + T^3/3``.
        For ``omega2 < 0`` the analytic continuation in ``omega^2`` (the
        Gramian of the exponentially unstable mode):
        ``T (kappa^2 - 1)/(2 kappa^2) + sinh(2 kappa T)(kappa^2 + 1)/(4 kappa^3)``
        with ``kappa^2 = -omega^2``; it overflows to ``inf`` once
        ``2 kappa T > ~710``. NaN in, NaN out.

    Notes
    -----
    ``alpha`` is the sum of two positive terms, evaluated through the entire
    functions ``C = sin(x)/x`` and ``S = (x - sin x)/x^3`` of ``z = x^2``: a
    Taylor series of :data:`ALPHA_SERIES_TERMS` terms by Horner's rule for
    ``|x| <`` :data:`ALPHA_X_SWITCH`, the closed form beyond. Relative error
    below ``200 u = 2.2e-14`` (``u = 2^-53``) for every ``omega^2 >= 0`` and
    ``~ y u`` for ``omega^2 < 0``, set by the condition number
    (``y = 2 T sqrt(-omega^2)``); the derivation and the error bounds are in docs/explanation/method.md
    section 10.1, measured errors in docs/benchmarks/index.md ("The accuracy of alpha(omega, T)").

    References
    ----------
    .. [1] Teich, Kim, Bassett, method.md section 5.
    .. [5] N. J. Higham, *Accuracy and Stability of Numerical Algorithms*,
       2nd ed. (2002), eq. (5.3) (Horner) and section 3.1.
    """
    omega2 = np.asarray(omega2, dtype=np.float64)
    T = np.asarray(T, dtype=np.float64)
    omega2, T = np.broadcast_arrays(omega2, T)
    C, S = _sinc_parts(omega2, T)
    with np.errstate(over="ignore", invalid="ignore"):
        out = 0.5 * T * (1.0 + C) + 2.0 * (T * T * T) * S
    return out[()] if out.ndim == 0 else out


# ---------------------------------------------------------------------------
# controllability and vibrality from eigenpairs
# ---------------------------------------------------------------------------


def _exact_translations(omega2, evecs, n_trivial, rel_tol, scale, warn):
    """Eigenvalues with the translation modes set to their exact value 0.

    The translations are exact zero modes of a periodic D; their computed
    eigenvalues are round-off ~ eps ||D||, which alpha would amplify by
    |d alpha/d omega^2| = T^5/15 at omega^2 = 0 (a relative 1e-11 at T = 100).
    Only modes that classify_modes finds to be translations *and* zero within
    tolerance are replaced; the caller's array is not modified.
    """
    if n_trivial == 0:
        if warn:
            classify_modes(omega2, None, n_trivial=0, rel_tol=rel_tol, scale=scale, warn=True)
        return omega2
    cls = classify_modes(omega2, evecs, n_trivial=n_trivial, rel_tol=rel_tol, scale=scale, warn=warn)
    w2 = omega2.copy()
    w2[cls.trivial & cls.zero] = 0.0
    return w2


def _as_spectrum(omega2, evecs):
    omega2 = np.asarray(omega2, dtype=np.float64).ravel()
    evecs = np.asarray(evecs, dtype=np.float64)
    if evecs.ndim != 2 or evecs.shape[1] != omega2.size:
        raise ValueError(
            f"evecs must have shape (M, {omega2.size}) (eigenvectors as columns), got {evecs.shape}"
        )
    return omega2, evecs


def average_controllability(
    omega2,
    evecs,
    T,
    *,
    direction: str | None = None,
    n_trivial: int = 2,
    rel_tol: float = DEFAULT_REL_TOL,
    scale: float | None = None,
    warn: bool = True,
):
    r"""Per-particle average controllability ``c_i(T) = Tr W_C``.

    .. math:: c_i(T) = \sum_k \alpha(\omega_k, T)\, |e_{i,k}|^2

    over all modes given, zero modes included (method.md section 5).

    Parameters
    ----------
    omega2 : (m,) array_like
        Eigenvalues ``omega_k^2`` of the dynamical matrix (``eps/(m sigma^2)``).
    evecs : (2 n, m) array_like
        Orthonormal eigenvectors as columns, dof order ``x0, y0, x1, ...``.
        For the exact ``c_i`` pass the full spectrum (``m = 2 n``); for a
        partial spectrum see :func:`jampy.physics.sum_rules.average_controllability_sumrule`.
    T : float or array_like
        Horizon(s) (``sqrt(m sigma^2 / eps)``), e.g. ``np.arange(1, 101)``.
    direction : {None, "x", "y"}, optional
        ``None``: input on both velocity components of particle ``i``
        (``B`` = the 2 columns of ``[0; I]`` of particle ``i``). ``"x"``/``"y"``:
        input along that direction only (one column; method.md section 8):
        ``|e_{i,k}|^2`` becomes ``e_{2i,k}^2`` or ``e_{2i+1,k}^2``, and
        ``c^x_i + c^y_i = c_i``.
    n_trivial : int, optional
        Number of translation modes (2). They are identified by
        :func:`jampy.physics.modes.classify_modes` (eigenvector content) and, when zero
        within tolerance, enter with their exact eigenvalue ``omega^2 = 0``
        instead of the round-off value (which ``alpha`` would amplify by
        ``T^5/15``); they are *included* in the sum, with weight
        ``alpha(0, T) = T + T^3/3``. ``n_trivial=0`` uses every eigenvalue
        exactly as given.
    rel_tol, scale : float, optional
        Zero tolerance of :func:`jampy.physics.modes.classify_modes`. Genuinely
        negative eigenvalues (``omega2 < -rel_tol * scale``, scale default
        ``max|omega2|``) trigger an :class:`jampy.physics.modes.UnstableModeWarning`; they enter
        through the analytic continuation of :func:`alpha`, which is the exact
        Gramian of the linearised unstable system.
    warn : bool, optional
        Set False to silence the warnings of :func:`jampy.physics.modes.classify_modes`.

    Returns
    -------
    c : ndarray, shape ``(n,) + np.shape(T)``
        ``c[i, j] = c_i(T[j])`` for 1-d ``T``. Computed as one matrix product
        ``P @ alpha`` with ``P[i, k] = |e_{i,k}|^2`` (:func:`jampy.physics.modes.participation`)
        and ``alpha[k, j] = alpha(omega_k, T_j)``: ``O(n m n_T)`` flops.

    Notes
    -----
    Every term is non-negative for ``omega2 >= 0``, so ``c_i`` has the relative
    accuracy of ``alpha`` and of the participations; the basis chosen inside a
    degenerate eigenspace does not matter (``sum_{k in cluster} e_k e_k^T`` is
    basis independent and ``alpha`` is constant on the cluster).

    References
    ----------
    .. [1] Teich, Kim, Bassett, method.md section 5.
    .. [3] Pasqualetti, Zampieri, Bullo (2014).
    """
    omega2, evecs = _as_spectrum(omega2, evecs)
    w2 = _exact_translations(omega2, evecs, n_trivial, rel_tol, scale, warn)
    T = np.asarray(T, dtype=np.float64)
    P = participation(evecs, direction=direction)
    a = alpha(w2[:, None], T.reshape(1, -1))
    c = P @ a
    return c.reshape((P.shape[0],) + T.shape)


def vibrality(
    omega2,
    evecs,
    n_trivial: int = 2,
    *,
    direction: str | None = None,
    rel_tol: float = DEFAULT_REL_TOL,
    scale: float | None = None,
    warn: bool = True,
):
    r"""Vibrality ``v_i = sum_j |e_{i,j}|^2 / omega_j^2`` (Tong & Xu 2014).

    Parameters
    ----------
    omega2 : (m,) array_like
        Eigenvalues (``eps/(m sigma^2)``), full spectrum for the exact value.
    evecs : (2 n, m) array_like
        Eigenvectors as columns.
    n_trivial : int, optional
        Number of translation modes to exclude (2). They are identified by
        their eigenvector content with :func:`jampy.physics.modes.classify_modes`, not
        by position in the spectrum.
    direction : {None, "x", "y"}, optional
        Per-direction vibrality (one component of ``e_i``).
    rel_tol, scale : float, optional
        Zero tolerance of :func:`jampy.physics.modes.classify_modes`.
    warn : bool, optional
        Warn (``RuntimeWarning``) when non-trivial zero modes remain (their
        ``1/omega^2`` is round-off: remove rattlers first), and on unstable modes.

    Returns
    -------
    v : (n,) ndarray
        Units ``m sigma^2 / eps`` (inverse stiffness). Equals the trace of
        particle ``i``'s diagonal 2x2 block of the pseudo-inverse ``D^+`` when
        the translations are the only zero modes (see :func:`jampy.physics.sum_rules.vibrality_sumrule`,
        which computes it without eigenvectors). Genuinely negative modes
        contribute ``|e_i|^2/omega^2 < 0`` as they are. With a partial spectrum
        this is the partial sum over the given modes.
    """
    omega2, evecs = _as_spectrum(omega2, evecs)
    cls = classify_modes(omega2, evecs, n_trivial=n_trivial, rel_tol=rel_tol, scale=scale, warn=warn)
    nt = cls.nontrivial
    if warn and np.any(cls.zero & nt):
        warnings.warn(
            f"{np.count_nonzero(cls.zero & nt)} non-trivial zero mode(s) "
            f"(|omega^2| <= {cls.tol:.3e}): their 1/omega^2 is round-off; remove rattlers",
            RuntimeWarning,
            stacklevel=2,
        )
    inv = np.zeros(omega2.size)
    inv[nt] = 1.0 / omega2[nt]  # trivial modes get weight 0 (no copy of evecs[:, nt])
    return participation(evecs, direction=direction) @ inv


# ---------------------------------------------------------------------------
# ranks
# ---------------------------------------------------------------------------


def normalised_rank(values, axis: int = 0):
    r"""Normalised rank in [0, 1]: 1 for the highest value, 0 for the lowest.

    Parameters
    ----------
    values : array_like
        Scores (e.g. ``c_i(T)`` or ``v_i``), ranked along ``axis``.
    axis : int, optional
        Axis along which the particles are (0: one column per ``T``).

    Returns
    -------
    ndarray of float, same shape as ``values``
        ``(rank - 1)/(n_valid - 1)`` with ``rank`` from
        :func:`scipy.stats.rankdata` (``method="average"``: tied values share the
        average of their ranks) and ``n_valid`` the number of non-NaN entries
        along ``axis``.

    Notes
    -----
    NaN-safe: NaN entries are left out of the ranking and get NaN; the other
    entries are ranked among themselves (so ``0`` and ``1`` are still attained).
    ``+-inf`` are ordinary values. A slice with a single valid value, or with all
    values tied, gives 0.5 (the average of the extreme ranks).
    """
    values = np.asarray(values, dtype=np.float64)
    if values.ndim == 0:
        raise ValueError("normalised_rank needs at least one axis")
    nan = np.isnan(values)
    if nan.any():
        r = scipy.stats.rankdata(values, method="average", axis=axis, nan_policy="omit")
    else:
        r = scipy.stats.rankdata(values, method="average", axis=axis)
    r = np.asarray(r, dtype=np.float64)
    n_valid = np.sum(~nan, axis=axis, keepdims=True)
    denom = n_valid - 1.0
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(denom > 0, (r - 1.0) / np.where(denom > 0, denom, 1.0), 0.5)
    out[nan] = np.nan
    return out
