r"""Sum rules of average controllability and vibrality, and controllability of particle subsets.

Three exact identities of the per-particle quantities of
:mod:`jampy.physics.controllability` (units and conventions there):

- additivity over the inputs: the average controllability of a subset ``S``
  of particles driven together is ``c_S(T) = sum_{i in S} c_i(T)``
  (:func:`subset_controllability`, method.md section 8);
- the pseudo-inverse sum rule ``sum_{k nontrivial} e_ak^2 / omega_k^2 =
  [D^+]_aa``: the vibrality without eigenvectors (:func:`pinv_diagonal`,
  :func:`vibrality_sumrule`, method.md section 10);
- completeness ``sum_k e_ak^2 = 1``, which with the previous rule gives
  ``c_i(T)`` from the lowest modes only, approximately
  (:func:`average_controllability_sumrule`).

The analysis pipeline uses the full spectrum; these functions are for API
users, the tests and the benchmarks (docs/benchmarks/index.md, "One analysed frame at N = 2500").

References
----------
.. [1] E. G. Teich, J. Z. Kim, D. S. Bassett, "Linear control theory for jammed
   particle systems" (method.md sections 5 and 8).
.. [2] H. Tong, N. Xu, "Order parameter for structural heterogeneity in
   disordered solids", Phys. Rev. E 90, 010401(R) (2014) (vibrality).
.. [3] A. Ben-Israel, T. N. E. Greville, *Generalized Inverses: Theory and
   Applications*, 2nd ed., Springer (2003) (reflexive generalised inverses,
   the Moore-Penrose conditions).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.sparse

from jampy.physics.controllability import _as_spectrum, _exact_translations, alpha
from jampy.physics.modes import (
    DEFAULT_REL_TOL,
    classify_modes,
    participation,
    symmetric_lu,
    translation_vectors,
)

__all__ = [
    "average_controllability_sumrule",
    "pinv_diagonal",
    "subset_controllability",
    "vibrality_sumrule",
]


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
        As in :func:`~jampy.physics.controllability.average_controllability`.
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


def pinv_diagonal(D, *, method: str = "dense", pin: int = 0, dim: int = 2, block: int = 512):
    r"""Diagonal of the Moore-Penrose pseudo-inverse ``D^+`` of a periodic ``D``.

    .. math::

        [D^+]_{aa} = G_{aa} - 2 \sum_b t_{ab} (G t_b)_a
                     + \sum_{bc} t_{ab} t_{ac}\, t_b^T G t_c

    with ``G`` the inverse of ``D`` with particle ``pin``'s rows and columns
    removed, padded with zeros, and ``t_b`` the unit translations
    (derivation: docs/explanation/method.md section 10; the module's reference [3]).

    Parameters
    ----------
    D : (dim n, dim n) array_like or sparse
        Dynamical matrix (``eps / sigma^2``) whose null space is exactly the
        ``dim`` uniform translations (rattlers removed, periodic box).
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

    Raises
    ------
    numpy.linalg.LinAlgError
        (dense) The pinned matrix is not positive definite: ``D`` has zero
        modes beyond the translations, or negative eigenvalues.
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
    g = np.zeros(M)
    Gt = np.zeros((M, dim))
    if method == "dense":
        A = (Ds[idx][:, idx].toarray() if Ds is not None else Dd[np.ix_(idx, idx)])
        g[idx], Gt[idx] = _pinned_inverse_dense(A, t[idx])
    elif method == "sparse":
        if Ds is None:
            Ds = scipy.sparse.csc_matrix(Dd)
        g[idx], Gt[idx] = _pinned_inverse_sparse(Ds[idx][:, idx].tocsc(), t[idx], block)
    else:
        raise ValueError(f"unknown method {method!r}; expected 'dense' or 'sparse'")
    tGt = t.T @ Gt  # (dim, dim)
    return g - 2.0 * np.einsum("ab,ab->a", t, Gt) + np.einsum("ab,bc,ac->a", t, tGt, t)


def _pinned_inverse_dense(A, tr):
    """``diag(A^-1)`` and ``A^-1 tr`` of the pinned matrix ``A`` by Cholesky (LAPACK dpotrf, dtrtri)."""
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
    # A^-1 = L^-T L^-1  ->  (A^-1)_aa = sum_j (L^-1)_{ja}^2 (column norms)
    return np.einsum("ij,ij->j", Linv, Linv), Linv.T @ (Linv @ tr)


def _pinned_inverse_sparse(A, tr, block: int):
    """``diag(A^-1)`` and ``A^-1 tr`` of the sparse pinned matrix ``A`` (CSC) by sparse LU, ``block`` columns a solve."""
    lu = symmetric_lu(A)
    Mr = A.shape[0]
    diag = np.empty(Mr)
    for j0 in range(0, Mr, block):
        j1 = min(Mr, j0 + block)
        E = np.zeros((Mr, j1 - j0))
        E[np.arange(j0, j1), np.arange(j1 - j0)] = 1.0
        X = lu.solve(E)
        diag[j0:j1] = X[np.arange(j0, j1), np.arange(j1 - j0)]
    return diag, lu.solve(np.ascontiguousarray(tr))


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
        Equal to :func:`~jampy.physics.controllability.vibrality` of the full spectrum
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
        As in :func:`~jampy.physics.controllability.vibrality` and :func:`~jampy.physics.controllability.average_controllability`.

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
