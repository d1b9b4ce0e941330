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
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg
import scipy.stats

from jampy.physics.modes import (
    DEFAULT_REL_TOL,
    classify_modes,
    participation,
    translation_vectors,
)

__all__ = [
    "ALPHA_SERIES_TERMS",
    "ALPHA_X_SWITCH",
    "alpha",
    "average_controllability",
    "average_controllability_sumrule",
    "normalised_rank",
    "pinv_diagonal",
    "subset_controllability",
    "vibrality",
    "vibrality_sumrule",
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
    *Derivation.* Splitting ``T(omega^2+1)/(2 omega^2) = T/2 + T/(2 omega^2)``
    and ``(omega^2-1) sin(x)/(4 omega^3) = sin(x)/(4 omega) - sin(x)/(4 omega^3)``
    and using ``T = x/(2 omega)``:
    ``sin(x)/(4 omega) = (T/2) sin(x)/x`` and
    ``T/(2 omega^2) - sin(x)/(4 omega^3) = (x - sin x)/(4 omega^3)
    = 2 T^3 (x - sin x)/x^3``. The two cancelling terms of order
    ``T/omega^2`` are thus combined exactly into ``S(x) = (x - sin x)/x^3``.
    ``C = sin(x)/x`` and ``S`` are entire functions of ``z = x^2 = 4 omega^2
    T^2``: ``C = sum_k (-z)^k/(2k+1)!`` and ``S = sum_k (-z)^k/(2k+3)!``, which
    continue to ``z < 0`` as ``sinh(y)/y`` and ``(sinh y - y)/y^3``
    (``y^2 = -z``).

    *No cancellation anywhere.* For ``z >= 0``: ``1 + C >= 1 - 0.2172 > 0.78``
    and ``S > 0``; for ``z < 0``: ``C >= 1`` and ``S >= 1/6``. So ``alpha`` is
    a sum of two positive terms and its relative error is at most the larger
    relative error of ``1 + C`` and ``S`` plus two roundings.

    *Switch point* :data:`ALPHA_X_SWITCH` ``= 2`` (``|z| < 4``: Taylor series
    with :data:`ALPHA_SERIES_TERMS` ``= 12`` terms by Horner's rule; beyond:
    closed form). Error bounds, ``u = 2^-53 = 1.1e-16`` [5]_:

    - Series, ``|z| < 4``: truncation below ``1e-17`` relative (first omitted
      terms ``4^12/25!``, ``4^12/27!``). Horner's rounding error is at most
      ``gamma_22 * sum_k |c_k||z|^k / |S(z)|`` with ``gamma_22 ~ 22 u``; the
      ratio of the absolute series to ``S`` is at most
      ``((sinh 2 - 2)/8)/((2 - sin 2)/8) = 1.49`` and for ``C`` is ``<= 5.8``
      relative to ``1 + C``; so ``<= 33 u`` and ``<= 130 u`` worst case
      (observed: a few ``u``).
    - Closed form, ``x >= 2``: ``sin`` has error ``<= u |sin x|`` (correctly
      rounded to within an ulp in glibc), the subtraction ``x - sin x`` adds
      relative ``u (1 + |sin x|/(x - sin x)) <= u (1 + 0.91/1.09) = 1.84 u``
      at ``x = 2`` and less beyond; the cube and division add ``3 u``. The
      sinc part ``sin(x)/x`` has absolute error ``<= 2 u |C|``, i.e. relative
      ``<= 2 u |C|/(1 + C) <= 1.2 u``. For ``z <= -4``, ``sinh y - y`` with
      ``sinh 2 = 3.63`` gives ``u (1 + 3.63/1.63) = 3.2 u``.
    - Input rounding: ``z`` and ``x`` carry a relative error of ``<= 3 u``;
      ``alpha`` is well conditioned in ``omega^2`` (``|d ln alpha / d ln z|
      <= 1`` for ``z >= 0``), so this adds ``<= 3 u``.

    The total is below ``200 u = 2.2e-14`` for every ``omega^2 >= 0``,
    comfortably under the ``1e-12`` requirement (tests/test_controllability.py
    checks ``1e-12`` against mpmath at 50 digits on a grid and around the
    switch; the largest error observed in a sweep of ``z`` over
    ``[1e-6, 1e4]`` and T in {1, 3, 37, 100} is ``3 u = 6.7e-16``). For
    ``omega^2 < 0`` the function itself grows like ``exp(y)``, so its
    condition number in ``omega^2`` is ``~ y/2``: the input rounding of ``y``
    then dominates, ``~ y u`` (observed ``2.9e-15`` at ``y ~ 17``; below
    ``1e-13`` up to the overflow at ``y ~ 710``). Round-off negatives
    (``|y| << 1``) are as accurate as positive ``omega^2``. A switch at ``|x| = 1`` would give the same
    order of accuracy; at ``|x| < 0.1`` the closed form ``S`` would lose
    ``~ -log10(x^2/6)`` digits, which is what the naive formula does at every
    ``omega T << 1``.

    The paper replaced ``alpha`` by ``T + T^3/3`` for ``|omega^2| < 1e-7``;
    that is off by a relative ``~ 4 omega^2 T^2 / 20`` (2e-5 for
    ``omega^2 = 1e-8, T = 100``); this function is exact to round-off.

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
        partial spectrum see :func:`average_controllability_sumrule`.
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


def _subset_matrix(subsets, n):
    """Sparse membership matrix (n_subsets, n) and whether a single subset was given."""
    if scipy.sparse.issparse(subsets):
        S = scipy.sparse.csr_matrix(subsets, dtype=np.float64, copy=True)
        if S.shape[1] != n:
            raise ValueError(f"subset matrix must have {n} columns, got {S.shape}")
        S.data[:] = 1.0
        return S, False
    if isinstance(subsets, np.ndarray) and subsets.dtype == bool:
        if subsets.ndim == 1:
            if subsets.size != n:
                raise ValueError(f"boolean mask must have length {n}, got {subsets.size}")
            return scipy.sparse.csr_matrix(subsets[None, :].astype(np.float64)), True
        if subsets.ndim == 2:
            if subsets.shape[1] != n:
                raise ValueError(f"boolean masks must have shape (n_subsets, {n}), got {subsets.shape}")
            return scipy.sparse.csr_matrix(subsets.astype(np.float64)), False
        raise ValueError("boolean subsets must be 1-d or 2-d")
    arr = np.asarray(subsets, dtype=object) if not isinstance(subsets, np.ndarray) else subsets
    # a single flat index array (integers) -> one subset
    if isinstance(subsets, np.ndarray) and np.issubdtype(subsets.dtype, np.integer) and subsets.ndim == 1:
        groups, single = [subsets], True
    elif arr.ndim == 1 and len(arr) and all(np.ndim(g) == 0 for g in subsets):
        groups, single = [np.asarray(subsets, dtype=np.intp)], True
    else:
        groups, single = list(subsets), False
    rows, cols = [], []
    for r, g in enumerate(groups):
        g = np.asarray(g, dtype=np.intp).ravel()
        if g.size and (g.min() < -n or g.max() >= n):
            raise IndexError(f"subset {r} has indices outside [0, {n})")
        g = np.unique(np.where(g < 0, g + n, g))  # a set: duplicates count once
        rows.append(np.full(g.size, r))
        cols.append(g)
    rows = np.concatenate(rows) if rows else np.zeros(0, np.intp)
    cols = np.concatenate(cols) if cols else np.zeros(0, np.intp)
    S = scipy.sparse.csr_matrix((np.ones(rows.size), (rows, cols)), shape=(len(groups), n))
    return S, single


def subset_controllability(
    omega2,
    evecs,
    T,
    subsets,
    *,
    direction: str | None = None,
    n_trivial: int = 2,
    rel_tol: float = DEFAULT_REL_TOL,
    scale: float | None = None,
    warn: bool = True,
):
    r"""Average controllability of particle subsets receiving input together.

    .. math:: c_S(T) = \sum_k \alpha(\omega_k, T) \sum_{i \in S} |e_{i,k}|^2

    (method.md section 8): ``B`` holds the velocity-input columns of every
    particle of ``S``.

    Parameters
    ----------
    omega2, evecs, T, direction, n_trivial, rel_tol, scale, warn
        As in :func:`average_controllability`.
    subsets : bool mask (n,), bool array (n_subsets, n), index array, list of index arrays, or sparse (n_subsets, n)
        The subset(s). Index arrays are treated as sets (duplicates count once;
        negative indices count from the end).

    Returns
    -------
    ndarray
        ``np.shape(T)`` for a single subset (mask or one index array), else
        ``(n_subsets,) + np.shape(T)``.

    Notes
    -----
    The trace is additive over the columns of ``B``, so ``c_S = sum_{i in S}
    c_i`` exactly: subset averages carry no information beyond the single-
    particle values (unlike, e.g., the smallest eigenvalue of ``W_C``). It is
    computed as ``(S @ P) @ alpha`` with the sparse membership matrix ``S``.
    """
    omega2, evecs = _as_spectrum(omega2, evecs)
    w2 = _exact_translations(omega2, evecs, n_trivial, rel_tol, scale, warn)
    T = np.asarray(T, dtype=np.float64)
    P = participation(evecs, direction=direction)
    S, single = _subset_matrix(subsets, P.shape[0])
    PS = np.asarray(S @ P)
    c = PS @ alpha(w2[:, None], T.reshape(1, -1))
    c = c.reshape((PS.shape[0],) + T.shape)
    return c[0] if single else c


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
        the translations are the only zero modes (see :func:`vibrality_sumrule`,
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
# sum rules: pseudo-inverse diagonal without eigenvectors
# ---------------------------------------------------------------------------


def pinv_diagonal(D, *, method: str = "dense", pin: int = 0, dim: int = 2, block: int = 512):
    r"""Diagonal of the Moore-Penrose pseudo-inverse ``D^+`` of a periodic ``D``.

    Parameters
    ----------
    D : (dim n, dim n) array_like or sparse
        Dynamical matrix whose null space is exactly the ``dim`` uniform
        translations (rattlers removed, periodic box).
    method : {"dense", "sparse"}, optional
        ``"dense"``: Cholesky factorisation of the pinned matrix and the
        inverse of its triangular factor (``~ 2 M^3 / 3`` flops, a fraction
        of a dense eigensolve). ``"sparse"``: sparse LU
        (:func:`scipy.sparse.linalg.splu`) and solves with blocks of unit
        vectors.
    pin : int, optional
        Particle whose ``dim`` dofs are held fixed to remove the null space.
    dim : int, optional
        Spatial dimension (2).
    block : int, optional
        Number of right-hand sides per sparse solve.

    Returns
    -------
    (dim n,) ndarray
        ``[D^+]_{aa}`` per dof (``m sigma^2 / eps``); sum pairs for the
        per-particle vibrality.

    Notes
    -----
    Let ``G`` be ``D_r^{-1}`` (``D`` with the pinned rows and columns removed)
    padded with zeros. ``G`` is a reflexive generalised inverse
    (``D G D = D``, ``G D G = G``), and ``D G`` is the identity on the range
    of ``D``, so ``D^+ = Q G Q`` with the projector ``Q = I - t t^T`` off the
    translations ``t`` (all four Penrose conditions hold). Hence

    ``[D^+]_aa = G_aa - 2 sum_b t_ab (G t_b)_a + sum_bc t_ab t_ac (t_b^T G t_c)``.

    Raises ``numpy.linalg.LinAlgError`` (dense) if the pinned matrix is not
    positive definite, i.e. when ``D`` has zero modes beyond the translations
    or negative eigenvalues.
    """
    if scipy.sparse.issparse(D):
        Ds = scipy.sparse.csc_matrix(D, dtype=np.float64)
    else:
        Ds = None
        Dd = np.asarray(D, dtype=np.float64)
    M = D.shape[0]
    n = M // dim
    keep = np.ones(M, dtype=bool)
    keep[dim * pin : dim * pin + dim] = False
    idx = np.flatnonzero(keep)
    t = translation_vectors(n, dim)
    tr = t[idx]
    g = np.zeros(M)
    Gt = np.zeros((M, dim))
    if method == "dense":
        A = (Ds[idx][:, idx].toarray() if Ds is not None else Dd[np.ix_(idx, idx)])
        A = np.asfortranarray(A)
        c, info = scipy.linalg.lapack.dpotrf(A, lower=1, overwrite_a=1, clean=1)
        if info != 0:
            raise np.linalg.LinAlgError(
                f"pinned dynamical matrix is not positive definite (dpotrf info={info}): "
                "zero modes beyond the translations, or an instability"
            )
        Linv, info = scipy.linalg.lapack.dtrtri(c, lower=1, overwrite_c=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"dtrtri failed (info={info})")
        # G = L^-T L^-1  ->  G_aa = sum_j (L^-1)_{ja}^2 (column norms)
        g[idx] = np.einsum("ij,ij->j", Linv, Linv)
        Gt[idx] = Linv.T @ (Linv @ tr)
    elif method == "sparse":
        if Ds is None:
            Ds = scipy.sparse.csc_matrix(Dd)
        A = Ds[idx][:, idx].tocsc()
        lu = scipy.sparse.linalg.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                      options={"SymmetricMode": True})
        Mr = idx.size
        diag = np.empty(Mr)
        for j0 in range(0, Mr, block):
            j1 = min(Mr, j0 + block)
            E = np.zeros((Mr, j1 - j0))
            E[np.arange(j0, j1), np.arange(j1 - j0)] = 1.0
            X = lu.solve(E)
            diag[j0:j1] = X[np.arange(j0, j1), np.arange(j1 - j0)]
        g[idx] = diag
        Gt[idx] = lu.solve(np.ascontiguousarray(tr))
    else:
        raise ValueError(f"unknown method {method!r}; expected 'dense' or 'sparse'")
    tGt = t.T @ Gt  # (dim, dim)
    return g - 2.0 * np.einsum("ab,ab->a", t, Gt) + np.einsum("ab,bc,ac->a", t, tGt, t)


def _per_particle(values_per_dof, direction, dim=2):
    values_per_dof = np.asarray(values_per_dof, dtype=np.float64)
    if direction is None:
        return values_per_dof.reshape(-1, dim).sum(axis=1)
    axes = {"x": 0, "y": 1}
    if direction not in axes:
        raise ValueError(f"direction must be None, 'x' or 'y', got {direction!r}")
    return values_per_dof[axes[direction]::dim]


def vibrality_sumrule(D, *, direction: str | None = None, method: str = "dense", **kwargs):
    r"""Vibrality without eigenvectors: ``v_i = Tr [D^+]_{ii}`` (2x2 block).

    Parameters
    ----------
    D : (2 n, 2 n) array_like or sparse
        Dynamical matrix with the translations as its only zero modes.
    direction : {None, "x", "y"}, optional
        Per-direction vibrality.
    method : {"dense", "sparse"}, optional
        See :func:`pinv_diagonal`.
    **kwargs
        Passed to :func:`pinv_diagonal`.

    Returns
    -------
    (n,) ndarray
        Equal to :func:`vibrality` of the full spectrum
        (``sum_j |e_ij|^2/omega_j^2 = [D^+]_ii`` by the spectral theorem).
    """
    return _per_particle(pinv_diagonal(D, method=method, **kwargs), direction)


def average_controllability_sumrule(
    omega2_low,
    evecs_low,
    T,
    pinv_diag,
    *,
    n_trivial: int = 2,
    direction: str | None = None,
    rel_tol: float = DEFAULT_REL_TOL,
    scale: float | None = None,
    warn: bool = True,
):
    r"""Approximate ``c_i(T)`` from the lowest modes and two exact sum rules.

    Split ``alpha = T/2 + T/(2 omega^2) + osc`` with the oscillating part
    ``osc = (omega^2 - 1) sin(2 omega T)/(4 omega^3)``. Over the complete
    spectrum, per dof ``a``, ``sum_k e_ak^2 = 1`` and ``sum_{k nontrivial}
    e_ak^2/omega_k^2 = [D^+]_aa`` (:func:`pinv_diagonal`). So, with the set
    ``K`` of computed modes (which must contain the translations) treated
    exactly and ``alpha ~ T/2 + T/(2 omega^2)`` for the modes not computed,

    .. math::

        c_i(T) \approx \frac{T}{2}\Big[s_i - \sum_{k\in K} p_{ik}\Big]
            + \frac{T}{2}\Big[v_i - \sum_{k \in K'} \frac{p_{ik}}{\omega_k^2}\Big]
            + \sum_{k\in K} p_{ik}\,\alpha(\omega_k, T),

    with ``s_i = 2`` (1 for one direction), ``v_i`` the pseudo-inverse trace
    and ``K'`` the non-trivial modes of ``K``. The only error is the dropped
    ``-sum_{k not in K} p_ik osc_k``; ``|osc| <= |omega^2 - 1|/(4 omega^3)``
    and its phases ``2 omega_k T`` decorrelate for large ``T``, so the
    approximation is good for large ``T`` and poor for ``T ~ 1``
    (measured in benchmarks/bench_analysis.py).

    Parameters
    ----------
    omega2_low : (k,) array_like
        The ``k`` lowest eigenvalues (e.g. ``normal_modes(D, "sparse", k=...)``).
    evecs_low : (2 n, k) array_like
        Their eigenvectors.
    T : float or array_like
        Horizon(s).
    pinv_diag : (2 n,) array_like
        ``[D^+]_aa`` per dof from :func:`pinv_diagonal`.
    n_trivial, direction, rel_tol, scale, warn
        As in :func:`vibrality` and :func:`average_controllability`.

    Returns
    -------
    ndarray, shape ``(n,) + np.shape(T)``
        Exact when ``K`` is the full spectrum.
    """
    omega2, evecs = _as_spectrum(omega2_low, evecs_low)
    T = np.asarray(T, dtype=np.float64)
    Tr = T.reshape(1, -1)
    cls = classify_modes(omega2, evecs, n_trivial=n_trivial, rel_tol=rel_tol, scale=scale, warn=warn)
    nt = cls.nontrivial
    P = participation(evecs, direction=direction)
    s0 = 2.0 if direction is None else 1.0
    v = _per_particle(pinv_diag, direction)
    rest_count = s0 - P.sum(axis=1)
    inv = np.zeros(omega2.size)
    inv[nt] = 1.0 / omega2[nt]
    rest_inv = v - P @ inv
    w2 = omega2.copy()
    w2[cls.trivial & cls.zero] = 0.0  # exact translations, as in average_controllability
    c = 0.5 * Tr * (rest_count + rest_inv)[:, None] + P @ alpha(w2[:, None], Tr)
    return c.reshape((P.shape[0],) + T.shape)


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
