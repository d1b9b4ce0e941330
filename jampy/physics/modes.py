"""Normal modes of the dynamical matrix and their classification.

With unit masses the normal modes of a jammed packing are the eigenpairs
``(omega_k^2, e_k)`` of the dynamical matrix ``D`` (the Hessian of the energy,
units ``eps / sigma^2`` with ``sigma`` the small diameter; ``omega`` is then in
units of ``sqrt(eps / (m sigma^2))``). Degrees of freedom are ordered
``x0, y0, x1, y1, ...`` (the convention of :func:`jampy.physics.hessian.dynamical_matrix`),
so particle ``i`` owns rows ``2 i`` and ``2 i + 1`` of every eigenvector.

After rattler removal a periodic packing has exactly two zero modes, the
uniform translations along x and y (method.md section 4). Past an instability
(or when a minimisation stopped early) ``D`` can have genuinely negative
eigenvalues; independently of that, the two translation eigenvalues come out
of any floating-point eigensolver as round-off of either sign,
``|omega^2| ~ eps ||D||``. Nothing in this module clips or hides negative
eigenvalues: they are returned as computed, and :func:`classify_modes` tells
round-off from instability.

Performance: the dense solve is ``O(M^3)`` and dominates a frame. When
several processes share a machine (e.g. parallel Snakemake jobs), limit the
BLAS threads per process (``OPENBLAS_NUM_THREADS=1``); timings in
docs/benchmarks/index.md, "One analysed frame at N = 2500".

References
----------
.. [1] E. G. Teich, J. Z. Kim, D. S. Bassett, "Linear control theory for jammed
   particle systems" (method.md sections 4 and 5).
.. [2] E. Anderson et al., *LAPACK Users' Guide*, 3rd ed., SIAM (1999),
   section 4.7 (error bounds of the symmetric eigenproblem: eigenvalue errors
   ``p(n) eps ||D||``, eigenvector angles ``p(n) eps ||D|| / gap``).
.. [3] R. B. Lehoucq, D. C. Sorensen, C. Yang, *ARPACK Users' Guide*, SIAM
   (1998) (shift-invert Lanczos, used by :func:`scipy.sparse.linalg.eigsh`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

__all__ = [
    "DEFAULT_DRIVER",
    "signed_frequency",
    "DEFAULT_REL_TOL",
    "ModeClassification",
    "TranslationModeWarning",
    "UnstableModeWarning",
    "classify_modes",
    "count_below",
    "lowest_nontrivial",
    "normal_modes",
    "participation",
    "spectral_scale",
    "symmetric_lu",
    "symmetric_lu_inertia",
    "translation_vectors",
]

#: LAPACK driver of :func:`scipy.linalg.eigh` for the full spectrum: 'evd'
#: (divide and conquer), as fast as 'evr' (MRRR) and with markedly more
#: orthogonal eigenvectors, at the cost of a larger workspace (~2 M^2 doubles).
#: Measured with benchmarks/bench_analysis.py (docs/benchmarks/index.md, "One analysed frame at N = 2500"; "scipy.linalg.eigh
#: drivers").
DEFAULT_DRIVER = "evd"

#: Default relative tolerance of :func:`classify_modes`: an eigenvalue with
#: ``|omega^2| <= DEFAULT_REL_TOL * scale`` (``scale`` ~ ``||D||_2``) is a zero
#: mode within round-off. A backward-stable dense solver makes absolute
#: eigenvalue errors of a few ``eps ||D||`` (about 1e-15 ||D|| measured on
#: N = 2500 packings), while the critical mode one AQS step (dgamma = 1e-5)
#: before a rearrangement has ``omega^2 ~ 1e-8`` with ``||D|| ~ 1 - 10``. The
#: value 1e-11 (about 5e4 eps) sits between the two with a margin of more than
#: two decades on each side.
DEFAULT_REL_TOL = 1e-11


class UnstableModeWarning(RuntimeWarning):
    """The dynamical matrix has a genuinely negative eigenvalue (instability)."""


class TranslationModeWarning(RuntimeWarning):
    """The translations are not cleanly represented by the trivial modes."""


def _as_operator(D):
    """Return ``D`` as float64 CSR if sparse, as a float64 ndarray otherwise."""
    if scipy.sparse.issparse(D):
        return scipy.sparse.csr_matrix(D, dtype=np.float64)
    D = np.asarray(D, dtype=np.float64)
    if D.ndim != 2 or D.shape[0] != D.shape[1]:
        raise ValueError(f"D must be a square matrix, got shape {D.shape}")
    return D


def _dense_fortran(D):
    """A private Fortran-ordered dense copy of ``D`` for LAPACK (overwritten).

    ``D`` is symmetric, so the transpose of the C-ordered ``toarray()`` is the
    same matrix in Fortran order: no second copy (200 MB at M = 5000).
    """
    if scipy.sparse.issparse(D):
        return D.toarray().T
    return np.array(D, order="F", copy=True)


def _check_symmetric(D, rtol=1e-12):
    """Raise if ``D`` is not symmetric to ``rtol`` relative to ``max|D|``."""
    if scipy.sparse.issparse(D):
        diff = abs(D - D.T)
        asym = diff.max() if diff.nnz else 0.0
        size = abs(D).max() if D.nnz else 0.0
    else:
        asym = np.max(np.abs(D - D.T)) if D.size else 0.0
        size = np.max(np.abs(D)) if D.size else 0.0
    if asym > rtol * size:
        raise ValueError(
            f"D is not symmetric: max|D - D^T| = {asym:.3e} > {rtol:g} * max|D| = {rtol * size:.3e}"
        )


def spectral_scale(D) -> float:
    """Cheap upper bound of ``||D||_2``: the largest absolute row sum.

    Parameters
    ----------
    D : (M, M) array_like or sparse matrix
        Symmetric dynamical matrix (``eps / sigma^2``).

    Returns
    -------
    float
        ``max_a sum_b |D_ab|`` (Gershgorin), which bounds every ``|omega^2|``
        and is within a small factor of ``||D||_2`` for a dynamical matrix.
        Use it as the ``scale`` of :func:`classify_modes` for partial spectra,
        where the largest returned ``|omega^2|`` underestimates ``||D||``.
    """
    D = _as_operator(D)
    if scipy.sparse.issparse(D):
        return float(np.max(np.asarray(abs(D).sum(axis=1)).ravel(), initial=0.0))
    return float(np.max(np.abs(D).sum(axis=1), initial=0.0))


def normal_modes(D, method: str = "dense", k: int | None = None, sigma: float | None = None, *,
                 driver: str | None = None, subset_by_index=None, tol: float = 0.0, v0=None,
                 maxiter: int | None = None, check_symmetric: bool = True, exact_translations: bool = True):
    """Eigenvalues ``omega^2`` and eigenvectors of a dynamical matrix.

    Parameters
    ----------
    D : (M, M) array_like or scipy.sparse matrix
        Symmetric dynamical matrix, ``M = 2 n`` for ``n`` particles with dof
        order ``x0, y0, x1, y1, ...`` (units ``eps / sigma^2``; with unit masses
        its eigenvalues are the squared angular frequencies ``omega^2``).
    method : {"dense", "subset", "sparse"}, optional
        ``"dense"`` (default): the full spectrum, :func:`scipy.linalg.eigh`
        (``O(M^3)``, the reference). ``"subset"``: :func:`scipy.linalg.eigh`
        with ``subset_by_index``, default the ``k`` lowest modes. ``"sparse"``:
        the ``k`` lowest modes by shift-invert Lanczos,
        :func:`scipy.sparse.linalg.eigsh` (sparse LU of ``D - sigma I``).
    k : int, optional
        Number of lowest modes for ``"subset"`` and ``"sparse"``.
    sigma : float, optional
        Shift of ``"sparse"``. Default ``-1e-6 * spectral_scale(D)``: ``D - sigma I``
        is positive definite for a stable packing (zero modes included) and the
        modes nearest ``sigma`` are the lowest. Eigenvalues below ``sigma`` (a
        frame past an instability) are never lost: :func:`count_below` counts
        them (Sylvester's law of inertia), and when the ``k`` modes nearest
        ``sigma`` miss one, the shift moves below the lowest eigenvalue and the
        solve is repeated, so ``"sparse"`` always returns the ``k`` lowest.
    driver : str, optional
        LAPACK driver of :func:`scipy.linalg.eigh`: default :data:`DEFAULT_DRIVER`
        for ``"dense"``, ``"evr"`` for ``"subset"`` (``"evd"`` cannot do subsets).
    subset_by_index : (int, int), optional
        Inclusive index range ``[lo, hi]`` of the eigenpairs for ``"subset"``.
    tol, v0, maxiter : optional
        ARPACK's (``"sparse"``) relative accuracy (0: machine precision),
        starting vector (default a fixed pseudo-random vector: reproducible)
        and iteration limit.
    check_symmetric : bool, optional
        Raise ``ValueError`` if ``D`` is not symmetric to 1e-12 relative.
    exact_translations : bool, optional
        When the uniform translations ``t_x, t_y`` are null vectors of ``D``
        (``||D t|| <= 1e-12 spectral_scale(D)``: a periodic box), put them in
        exactly, with eigenvalues ``t^T D t``, and project them off the other
        modes (details in ``_finish``).

    Returns
    -------
    omega2 : (m,) ndarray
        Eigenvalues in ascending order, as computed: round-off values of the
        zero modes and genuinely negative eigenvalues are returned unchanged
        (see :func:`classify_modes`).
    evecs : (M, m) ndarray
        Orthonormal eigenvectors as columns, ``evecs[:, j]`` belongs to
        ``omega2[j]``. Sign and basis inside a degenerate eigenspace are
        arbitrary; per-particle sums (controllability, vibrality) do not
        depend on them.

    Notes
    -----
    Backward-stable solvers [2]_ make absolute eigenvalue errors of order
    ``eps ||D||`` and eigenvector angle errors ``eps ||D|| / gap``. For
    ``"sparse"`` the eigenvalues are the Rayleigh quotients ``e^T D e``.

    References
    ----------
    .. [1] Teich, Kim, Bassett, method.md section 4 (the paper used eigsh, and
       a full decomposition when precision required it).
    .. [2] Anderson et al., *LAPACK Users' Guide*, section 4.7.
    """
    D = _as_operator(D)
    if check_symmetric:
        _check_symmetric(D)
    if method == "dense":
        D, w, v = _dense_spectrum(D, k, subset_by_index, driver)
    elif method == "subset":
        D, w, v = _subset_spectrum(D, k, subset_by_index, driver)
    elif method == "sparse":
        D, w, v = _sparse_spectrum(D, k, sigma, tol, v0, maxiter)
    else:
        raise ValueError(f"unknown method {method!r}; expected 'dense', 'subset' or 'sparse'")
    return _finish(D, w, v, exact_translations)


def _dense_spectrum(D, k, subset_by_index, driver):
    """Every eigenpair of ``D`` by :func:`scipy.linalg.eigh` (``method="dense"`` of :func:`normal_modes`)."""
    if k is not None or subset_by_index is not None:
        raise ValueError("method='dense' computes the full spectrum; use method='subset' for part of it")
    w, v = scipy.linalg.eigh(_dense_fortran(D), driver=driver or DEFAULT_DRIVER, overwrite_a=True,
                             check_finite=False)
    return D, w, v


def _subset_spectrum(D, k, subset_by_index, driver):
    """Eigenpairs ``lo..hi`` (default the ``k`` lowest) by :func:`scipy.linalg.eigh` (``method="subset"``)."""
    M = D.shape[0]
    if subset_by_index is None:
        if k is None:
            raise ValueError("method='subset' needs k or subset_by_index")
        subset_by_index = (0, int(k) - 1)
    lo, hi = (int(i) for i in subset_by_index)
    if not 0 <= lo <= hi < M:
        raise ValueError(f"subset_by_index {subset_by_index} outside [0, {M - 1}]")
    w, v = scipy.linalg.eigh(_dense_fortran(D), driver=driver or "evr", subset_by_index=(lo, hi),
                             overwrite_a=True, check_finite=False)
    return D, w, v


def _sparse_spectrum(D, k, sigma, tol, v0, maxiter):
    """The ``k`` lowest modes by shift-invert :func:`scipy.sparse.linalg.eigsh` (``method="sparse"``).

    The ``k`` modes nearest ``sigma``, checked by :func:`count_below`: if ``D`` has more eigenvalues
    below ``sigma`` than those found, the solve is repeated from a shift below its whole spectrum
    (:func:`_shift_below_spectrum`), or, where the inertia cannot be read, the ``k`` lowest are
    taken from the dense matrix. Returns the CSC matrix used, the Rayleigh quotients ``e^T D e`` of
    the (orthonormal) Ritz vectors, and the vectors.
    """
    M = D.shape[0]
    if k is None:
        raise ValueError("method='sparse' needs k")
    k = int(k)
    if not 0 < k < M - 1:
        raise ValueError(f"method='sparse' needs 0 < k < M - 1 = {M - 1}, got k={k}; use 'dense'")
    Ds = scipy.sparse.csc_matrix(D)
    if sigma is None:
        sigma = -1e-6 * spectral_scale(Ds)
    if v0 is None:
        v0 = np.random.default_rng(20240601).standard_normal(M)

    def nearest(shift):
        w, v = scipy.sparse.linalg.eigsh(Ds, k=k, sigma=shift, which="LM", v0=v0, tol=tol, maxiter=maxiter)
        return np.einsum("ij,ij->j", v, Ds @ v), v

    w, v = nearest(sigma)
    n_below = count_below(Ds, sigma)
    if n_below is not None and n_below <= np.count_nonzero(w < sigma):
        return Ds, w, v
    # the k modes nearest sigma left out an eigenvalue below it: shift below the whole spectrum
    shift = _shift_below_spectrum(Ds, sigma)
    if shift is None:  # inertia not available (an off-diagonal pivot): the k lowest, dense
        _, w, v = _subset_spectrum(Ds.toarray(), k, None, None)
        return Ds, w, v
    w, v = nearest(shift)
    return Ds, w, v


def symmetric_lu(A):
    """SuperLU factorisation of a symmetric sparse matrix ``A`` (CSC) that keeps its symmetry:
    symmetric mode, a fill-reducing ordering of ``A^T + A`` and diagonal pivots only
    (``diag_pivot_thresh=0``). Used by :func:`count_below` (its pivots give the inertia) and by the
    sparse vibrality sum rule (:mod:`jampy.physics.sum_rules`, its solves). Raises ``RuntimeError``
    for an exactly singular ``A`` (scipy's)."""
    return scipy.sparse.linalg.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                    options={"SymmetricMode": True})


def count_below(D, sigma: float) -> int | None:
    """Number of eigenvalues of the symmetric matrix ``D`` below ``sigma``, without an eigensolve.

    Sylvester's law of inertia: a congruence ``P^T (D - sigma I) P = L diag(u) L^T`` keeps the
    number of negative eigenvalues, so it is the number of negative pivots ``u``. The factorisation
    is SuperLU's sparse LU (:func:`scipy.sparse.linalg.splu`) in symmetric mode with diagonal
    pivots only (``diag_pivot_thresh=0``), whose ``U`` is then ``diag(u) L^T``: 0.04-0.11 s at
    M = 5000, a fifth to a third of a shift-invert ``eigsh`` (docs/benchmarks/index.md, "The inertia check").

    Parameters
    ----------
    D : (M, M) array_like or scipy.sparse matrix
        Symmetric matrix (``eps / sigma^2``).
    sigma : float
        The shift (same units); should not be an eigenvalue.

    Returns
    -------
    int or None
        The count; None where SuperLU had to leave the diagonal (a row permutation other than the
        column one) or ``D - sigma I`` is singular, so that its pivots do not give the inertia.

    References
    ----------
    Golub & Van Loan, *Matrix Computations*, 4th ed., section 8.1 (Sylvester's law of inertia) and
    chapter 4 (LDL^T).
    """
    A = scipy.sparse.csc_matrix(D, dtype=float)
    A = (A - float(sigma) * scipy.sparse.identity(A.shape[0], format="csc")).tocsc()
    return symmetric_lu_inertia(A)[1]


def symmetric_lu_inertia(A):
    """:func:`symmetric_lu` of ``A`` and its number of negative pivots (Sylvester's law: of negative eigenvalues),
    ``(lu, count)``; ``lu`` is None for an exactly singular ``A`` and ``count`` None wherever the pivots do not
    give the inertia (SuperLU left the diagonal, or a pivot is not finite)."""
    try:
        lu = symmetric_lu(A)
    except RuntimeError:  # exactly singular
        return None, None
    if not np.array_equal(lu.perm_r, lu.perm_c):
        return lu, None
    u = lu.U.diagonal()
    return lu, (int(np.count_nonzero(u < 0)) if np.all(np.isfinite(u)) else None)


def _shift_below_spectrum(D, sigma: float, max_doublings: int = 64) -> float | None:
    """A shift below every eigenvalue of ``D`` (``count_below`` 0), stepping down from ``sigma``
    by doubling steps; None if the inertia cannot be read."""
    step = max(abs(float(sigma)), 1e-12 * spectral_scale(D))
    shift = float(sigma)
    for _ in range(max_doublings):
        shift -= step
        step *= 2.0
        c = count_below(D, shift)
        if c is None:
            return None
        if c == 0:
            return shift
    return None


def _finish(D, w, v, exact_translations, dim=2):
    """Exact translations (``exact_translations`` of :func:`normal_modes`), then ascending order.

    When ``D t = 0`` to ``1e-12 spectral_scale(D)``, the two computed modes of
    largest translation content are replaced by ``t_x, t_y`` with eigenvalues
    ``t^T D t`` (round-off, not clipped), and every other eigenvector with a
    translation component above 1e-14 is projected off the translations and
    renormalised. This removes the solver's ``eps ||D|| / omega_c^2`` mixing of
    a soft mode with the translations (``~1e-7`` for ``omega_c^2 = 1e-8``), the
    dominant eigenvector error just before an instability; what remains is
    ``eps ||D||`` over the gap to the next *physical* mode. If the translations
    are spread over more than two computed modes (other zero modes, e.g.
    rattlers left in ``D``), those modes are left as computed.
    """
    w = np.array(w, dtype=np.float64, copy=True)
    M = D.shape[0]
    if exact_translations and M % dim == 0 and v.shape[1] > 0:
        t = translation_vectors(M // dim, dim)
        Dt = np.asarray(D @ t)
        if np.max(np.abs(Dt)) <= 1e-12 * spectral_scale(D):
            c = t.T @ v  # (dim, m) translation components of every mode
            weight = np.sum(c * c, axis=0)
            top = np.argsort(-weight, kind="stable")[:dim]
            if top.size == dim and weight[top].sum() >= dim - 1e-6:
                # The translations lie in span(v[:, top]): use them exactly, and
                # project them off the other modes (below).
                v[:, top] = t
                w[top] = np.einsum("ij,ij->j", t, Dt)
                proj = np.ones(v.shape[1], dtype=bool)
                proj[top] = False
            else:
                proj = weight < 1e-6  # modes clearly apart from the translations
            # Only modes with a translation component above 1e-14 are touched:
            # below that the projection changes nothing beyond the solver's own
            # eigenvector error (eps ||D|| / gap), and skipping them keeps this
            # O(M m) pass (t^T v) the only full sweep over v.
            proj &= weight > 1e-28
            if proj.any():
                vo = v[:, proj] - t @ c[:, proj]
                vo /= np.linalg.norm(vo, axis=0)
                v[:, proj] = vo
    order = np.argsort(w, kind="stable")
    if np.any(order != np.arange(w.size)):
        w, v = w[order], v[:, order]
    return w, v


def translation_vectors(n_particles: int, dim: int = 2) -> np.ndarray:
    """Orthonormal uniform-translation vectors.

    Parameters
    ----------
    n_particles : int
        Number of particles ``n``.
    dim : int, optional
        Spatial dimension (2).

    Returns
    -------
    (dim * n, dim) ndarray
        Column ``a`` is the unit translation along axis ``a``:
        ``1/sqrt(n)`` on every dof ``dim * i + a``, 0 elsewhere.
    """
    t = np.zeros((dim * n_particles, dim))
    for a in range(dim):
        t[a::dim, a] = 1.0 / np.sqrt(n_particles)
    return t


def participation(evecs, direction: str | None = None, dim: int = 2) -> np.ndarray:
    """Per-particle participation ``|e_{i,k}|^2`` of every mode.

    Parameters
    ----------
    evecs : (dim * n, m) array_like
        Eigenvectors as columns, dof order ``x0, y0, x1, y1, ...``.
    direction : {None, "x", "y"}, optional
        ``None``: the squared norm of particle ``i``'s ``dim`` components,
        ``e_{2i,k}^2 + e_{2i+1,k}^2``. ``"x"`` or ``"y"``: that one component
        squared (input along one direction only, method.md section 8).
    dim : int, optional
        Spatial dimension (2).

    Returns
    -------
    P : (n, m) ndarray
        Dimensionless. For a complete orthonormal set of eigenvectors each row
        sums to ``dim`` (``direction=None``) or 1 (one direction).
    """
    evecs = np.asarray(evecs, dtype=np.float64)
    if evecs.ndim == 1:
        evecs = evecs[:, None]
    if evecs.shape[0] % dim:
        raise ValueError(f"evecs has {evecs.shape[0]} rows, not a multiple of dim={dim}")
    if direction is None:
        P = np.square(evecs[0::dim])
        for a in range(1, dim):
            P += np.square(evecs[a::dim])
        return P
    axes = {"x": 0, "y": 1, "z": 2}
    if direction not in axes or axes[direction] >= dim:
        raise ValueError(f"direction must be None, 'x' or 'y', got {direction!r}")
    return np.square(evecs[axes[direction]::dim])


@dataclass(frozen=True)
class ModeClassification:
    """Result of :func:`classify_modes` (all masks have the length of ``omega2``).

    Attributes
    ----------
    trivial : ndarray of bool
        The ``n_trivial`` translation modes.
    zero : ndarray of bool
        ``|omega^2| <= tol``: zero within round-off (the translations, and any
        other zero mode, e.g. of a rattler left in ``D``).
    unstable : ndarray of bool
        ``omega^2 < -tol``: genuinely negative eigenvalues (an instability).
    tol : float
        Absolute tolerance used, ``rel_tol * scale`` (``eps / sigma^2``).
    translation_weight : ndarray of float or None
        ``|t_x . e_k|^2 + |t_y . e_k|^2`` per mode (None without eigenvectors).
    """

    trivial: np.ndarray
    zero: np.ndarray
    unstable: np.ndarray
    tol: float
    translation_weight: np.ndarray | None

    @property
    def nontrivial(self) -> np.ndarray:
        """Mask of all modes except the translations."""
        return ~self.trivial

    @property
    def trivial_indices(self) -> np.ndarray:
        """Indices of the translation modes."""
        return np.flatnonzero(self.trivial)

    @property
    def n_unstable(self) -> int:
        """Number of genuinely negative eigenvalues."""
        return int(np.count_nonzero(self.unstable))

    @property
    def extra_zero(self) -> np.ndarray:
        """Zero modes that are not translations (floppy or rattler modes)."""
        return self.zero & ~self.trivial


def classify_modes(
    omega2,
    evecs=None,
    n_trivial: int = 2,
    rel_tol: float = DEFAULT_REL_TOL,
    *,
    scale: float | None = None,
    dim: int = 2,
    warn: bool = True,
) -> ModeClassification:
    """Identify the translation modes and flag genuinely negative modes.

    Parameters
    ----------
    omega2 : (m,) array_like
        Eigenvalues (``eps / sigma^2``), any order.
    evecs : (dim * n, m) array_like, optional
        Their eigenvectors as columns. With them the translations are found by
        their content (robust); without them the ``n_trivial`` eigenvalues of
        smallest ``|omega^2|`` are taken.
    n_trivial : int, optional
        Number of trivial modes: ``dim`` (2) translations in a periodic box,
        0 to treat every mode as physical.
    rel_tol : float, optional
        Zero tolerance relative to ``scale`` (:data:`DEFAULT_REL_TOL`).
    scale : float, optional
        Size of ``D`` (``eps / sigma^2``); default ``max |omega2|``, which is
        ``||D||_2`` for a full spectrum. For a partial spectrum pass
        :func:`spectral_scale` of ``D``.
    dim : int, optional
        Spatial dimension (2).
    warn : bool, optional
        Emit :class:`UnstableModeWarning` when a genuinely negative eigenvalue is
        present and :class:`TranslationModeWarning` when the translations are
        not captured cleanly by the trivial modes.

    Returns
    -------
    ModeClassification

    Notes
    -----
    Translations are located by projection: with the orthonormal uniform
    translations ``t_x, t_y`` (:func:`translation_vectors`) every mode gets the
    weight ``w_k = (t_x . e_k)^2 + (t_y . e_k)^2``. Since the exact translations
    lie in the null space of a periodic ``D``, ``sum_k w_k = dim`` over a
    complete basis and ``w_k`` is 1 for the two translation eigenvectors, or
    shared among the vectors of the (near-)zero eigenspace in whatever basis the
    solver returned; the ``n_trivial`` modes of largest ``w_k`` are the trivial
    ones. This does not depend on the eigenvalue order, so it still works when
    a negative eigenvalue (an instability) or an eigenvalue smaller than the
    translations' round-off sorts before them. If the selected weights sum to
    less than ``n_trivial - 1e-6`` the translations are mixed with other
    (near-)zero modes (rattlers left in ``D``, or the spectrum does not contain
    them); a :class:`TranslationModeWarning` says so.

    A mode is unstable when ``omega2 < -rel_tol * scale``: far beyond the
    ``~ eps ||D||`` round-off of a backward-stable eigensolver. Negative
    values are never altered.
    """
    omega2 = np.asarray(omega2, dtype=np.float64).ravel()
    m = omega2.size
    if scale is None:
        scale = float(np.max(np.abs(omega2), initial=0.0))
    tol = float(rel_tol) * float(scale)
    zero = np.abs(omega2) <= tol
    unstable = omega2 < -tol
    if n_trivial > m:
        raise ValueError(f"n_trivial={n_trivial} exceeds the number of modes {m}")
    trivial, weight = _trivial_modes(omega2, evecs, n_trivial, zero, tol, dim, warn)
    # the translations are zero modes by construction: never report them unstable
    unstable &= ~trivial
    if warn and unstable.any():
        _warn_unstable(omega2, unstable, tol)
    return ModeClassification(
        trivial=trivial, zero=zero, unstable=unstable, tol=tol, translation_weight=weight
    )


def _warn_unstable(omega2, unstable, tol):
    """:class:`UnstableModeWarning` for the caller of :func:`classify_modes`."""
    warnings.warn(
        f"{np.count_nonzero(unstable)} negative eigenvalue(s) beyond round-off "
        f"(lowest omega^2 = {omega2[unstable].min():.6e}, tol = {tol:.3e}): "
        "the configuration is past an instability",
        UnstableModeWarning,
        stacklevel=3,
    )


def _translation_weight(evecs, m: int, dim: int) -> np.ndarray:
    """``w_k = sum_a (t_a . e_k)^2`` of every mode, ``t_a`` the unit translations (dimensionless)."""
    evecs = np.asarray(evecs, dtype=np.float64)
    if evecs.ndim != 2 or evecs.shape[1] != m:
        raise ValueError(f"evecs must have shape (M, {m}), got {evecs.shape}")
    n = evecs.shape[0] // dim
    weight = np.zeros(m)
    for a in range(dim):
        weight += np.square(evecs[a::dim].sum(axis=0)) / n
    return weight


def _trivial_modes(omega2, evecs, n_trivial, zero, tol, dim, warn):
    """Mask of the ``n_trivial`` translation modes and their weights (:func:`classify_modes`, Notes).

    With ``evecs``: the modes of largest :func:`_translation_weight`; without:
    those of smallest ``|omega^2|``. Warns (for the caller of
    :func:`classify_modes`) when they hold less than ``n_trivial - 1e-6`` of the
    translations or are not zero within ``tol``.
    """
    trivial = np.zeros(omega2.size, dtype=bool)
    weight = None
    if n_trivial <= 0:
        return trivial, weight
    if evecs is not None:
        weight = _translation_weight(evecs, omega2.size, dim)
        idx = np.argsort(-weight, kind="stable")[:n_trivial]
        if warn and weight[idx].sum() < n_trivial - 1e-6:
            warnings.warn(
                f"the translations are spread over more than {n_trivial} modes "
                f"(captured weight {weight[idx].sum():.6f} of {n_trivial}): "
                "other (near-)zero modes are mixed with them (rattlers left in D?) "
                "or the spectrum does not contain them",
                TranslationModeWarning,
                stacklevel=3,
            )
    else:
        idx = np.argsort(np.abs(omega2), kind="stable")[:n_trivial]
    trivial[idx] = True
    if warn and not np.all(zero[idx]):
        warnings.warn(
            f"trivial modes with |omega^2| up to {np.max(np.abs(omega2[idx])):.3e} "
            f"> tol = {tol:.3e}: translations are not zero modes of D",
            TranslationModeWarning,
            stacklevel=3,
        )
    return trivial, weight


def lowest_nontrivial(omega2, evecs, n_trivial: int = 2, **classify_kwargs):
    """The lowest non-translation mode (the critical mode near an instability).

    Parameters
    ----------
    omega2 : (m,) array_like
        Eigenvalues (``eps / sigma^2``).
    evecs : (dim * n, m) array_like
        Eigenvectors as columns.
    n_trivial : int, optional
        Number of translation modes to skip (2).
    **classify_kwargs
        Passed to :func:`classify_modes` (``rel_tol``, ``scale``, ``warn``...).

    Returns
    -------
    index : int
        Column of the mode in ``evecs``.
    omega2_c : float
        Its eigenvalue, as computed (negative past an instability).
    e_c : (dim * n,) ndarray
        Its unit eigenvector. The per-particle participation of method.md
        section 4 is ``participation(e_c[:, None])[:, 0]``.
    """
    omega2 = np.asarray(omega2, dtype=np.float64).ravel()
    evecs = np.asarray(evecs, dtype=np.float64)
    cls = classify_modes(omega2, evecs, n_trivial=n_trivial, **classify_kwargs)
    candidates = np.flatnonzero(cls.nontrivial)
    if candidates.size == 0:
        raise ValueError("no non-trivial mode in the given spectrum")
    j = int(candidates[np.argmin(omega2[candidates])])
    return j, float(omega2[j]), evecs[:, j].copy()


def lowest_nontrivial_indices(omega2, evecs, k: int, **classify_kwargs) -> np.ndarray:
    """Columns of the ``k`` lowest non-translation modes, ascending in omega^2 (fewer if the spectrum has fewer).

    The translations are found by :func:`classify_modes` (by eigenvector content when ``evecs`` is
    given); ties in omega^2 keep the column order. ``omega2[idx]`` are the k lowest non-trivial
    eigenvalues, ``evecs[:, idx]`` their modes.
    """
    omega2 = np.asarray(omega2, dtype=np.float64).ravel()
    cls = classify_modes(omega2, evecs, warn=False, **classify_kwargs)
    cand = np.flatnonzero(cls.nontrivial)
    return cand[np.argsort(omega2[cand], kind="stable")][:k]


def lowest_nontrivial_values(omega2, evecs, k: int) -> np.ndarray:
    """The ``k`` lowest non-translation eigenvalues (:func:`lowest_nontrivial_indices`), NaN-padded to length k."""
    idx = lowest_nontrivial_indices(omega2, evecs, k)
    out = np.full(k, np.nan)
    out[: len(idx)] = np.asarray(omega2, dtype=np.float64).ravel()[idx]
    return out


def signed_frequency(omega2):
    """``sign(omega^2) sqrt(|omega^2|)`` (1/tau): the frequency of a mode, negative for an unstable one (an
    imaginary frequency ``i sqrt(-omega^2)``, written as its negative magnitude as phonon codes do), so that an
    unstable critical mode does not read as a zero mode."""
    w2 = np.asarray(omega2, dtype=float)
    out = np.sign(w2) * np.sqrt(np.abs(w2))
    return float(out) if out.ndim == 0 else out

