r"""Vibrality and average controllability without the dense spectrum.

Both predictors are diagonals of matrix functions of the dynamical matrix ``D``
(units ``eps / sigma^2``, unit masses; :mod:`jampy.physics.controllability`):

.. math::

    v_i = \operatorname{tr}[D^+]_{ii}, \qquad
    c_i(T) = \operatorname{tr}[\alpha(D, T)]_{ii},

with ``[.]_{ii}`` particle ``i``'s 2x2 diagonal block. :func:`fast_predictors` computes them from

1. the ``k`` lowest modes, exactly, by shift-invert Lanczos with the inertia check of
   :func:`jampy.physics.modes.normal_modes` (translations, soft and unstable modes, the critical
   mode of an event);
2. the exact ``diag(D^+)`` from one sparse LU of the pinned ``D``
   (:func:`jampy.physics.sum_rules.pinv_diagonal`, ``method="sparse"``);
3. the Chebyshev interpolant ``p_T`` of the entire function ``alpha(., T)`` on an interval holding
   the spectrum, whose diagonal in ``D`` is read by probe vectors of a distance-``d`` colouring of
   the contact graph (:class:`Probes`, :func:`probe_moments`);

combined into three estimates of ``c_i(T)`` (``U``: the probed polynomial with the low modes'
values exchanged for the exact ones; ``S``: the same on the spectrum above the low modes, with the
known parts of its probing error taken off; ``SR``: the sum rules of
:func:`jampy.physics.sum_rules.average_controllability_sumrule`, no probing), of which the one with
the smaller a-posteriori rank-error estimate is kept per ``T``. The method, its error analysis and
why it does not reach a rank error of 0.005 at intermediate ``T``: docs/explanation/fast_spectrum.md;
measurements: docs/benchmarks/fast_spectrum.md.

References
----------
.. [1] L. Lin, Y. Saad, C. Yang, "Approximating spectral densities of large
   matrices", SIAM Review 58, 34 (2016) (Chebyshev expansions of matrix
   functions).
.. [2] J. M. Tang, Y. Saad, "A probing method for computing the diagonal of a
   matrix inverse", Numer. Linear Algebra Appl. 19, 485 (2012) (probing by
   graph colourings of the sparsity pattern).
.. [3] M. Benzi, G. H. Golub, "Bounds for the entries of matrix functions with
   applications to preconditioning", BIT 39, 417 (1999) (off-diagonal decay of
   smooth functions of local matrices).
.. [4] L. N. Trefethen, *Approximation Theory and Approximation Practice*,
   SIAM (2013), chapters 3 and 4 (Chebyshev coefficients, interpolation, the
   truncation bound).
.. [5] E. G. Teich, J. Z. Kim, D. S. Bassett, "Linear control theory for jammed
   particle systems" (method.md section 5).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.fft
import scipy.sparse
import scipy.special

from jampy.physics import modes
from jampy.physics.controllability import alpha, normalised_rank

__all__ = [
    "CHEBYSHEV_TOL",
    "DEFAULT_DISTANCE",
    "DEFAULT_K_LOW",
    "FastResult",
    "PinnedSolver",
    "Probes",
    "UPPER_MARGIN",
    "lanczos_upper_bound",
    "pinv_diagonal_forward",
    "particle_graph",
    "RANK_TOL",
    "chebyshev_coefficients",
    "chebyshev_degree",
    "colouring",
    "fast_predictors",
    "probe_moments",
]

#: Truncation tolerance of the Chebyshev expansions, relative to ``max |alpha|`` on the
#: interval (``T + T^3/3``, at ``omega^2 = 0``): the expansion is cut where the sum of the
#: absolute values of the remaining coefficients (a bound of the uniform error, Trefethen
#: ch. 4) falls below it. At T = 100 that is an absolute 3e-5 on c_i >= T = 100, a relative
#: 3e-7, four decades under the probing error, so it never decides a rank; past the degree
#: that resolves the oscillation (~T sqrt(lambda_max)) the coefficients decay
#: super-exponentially, so a tighter value costs only a few more terms.
CHEBYSHEV_TOL = 1e-10

#: Default number of exact lowest modes (translations included). At N = 2500 shift-invert
#: Lanczos for 100 modes costs ~6 % of a dense eigensolve and reaches omega^2 ~ 0.018; 400
#: modes (omega^2 ~ 0.09) halve the rank error at T >= 5 for 2.5x the time of the whole fast
#: frame (docs/benchmarks/fast_spectrum.md, the frontier).
DEFAULT_K_LOW = 100

#: Default distance of the probing colouring (graph distance in the contact graph of
#: the non-rattlers: two particles of one colour are more than this many contacts apart).
#: 4 gives 35 colours (70 probes) at N = 2500 and rank errors <= 0.0032 at T <= 2; each step
#: of distance adds ~12 colours and moves the accurate range of the probed estimate by ~T = 0.5.
DEFAULT_DISTANCE = 4

#: Largest normalised-rank error (per particle, per T and for the vibrality) the frame's
#: a-posteriori estimate may reach before the caller falls back to the dense path
#: (the accuracy target of the fast path: 0.005 of the ranking, 12 places at N = 2500).
RANK_TOL = 5e-3


# --------------------------------------------------------------------------- Chebyshev


def chebyshev_coefficients(f, a: float, b: float, n_nodes: int) -> np.ndarray:
    r"""Chebyshev coefficients of ``f`` on ``[a, b]`` by interpolation at the Chebyshev points.

    ``f(lambda) ~ sum_j c_j T_j(x)`` with ``x = (2 lambda - a - b) / (b - a)``: the
    interpolant in the ``n_nodes`` Chebyshev points of the first kind
    ``x_m = cos(pi (m + 1/2) / n_nodes)``, by a type-II DCT. The interpolant's
    coefficients differ from the expansion's by the aliased tail
    (``|c_j^interp - c_j| <= sum_{k >= n_nodes} |c_k|``, Trefethen ch. 4), negligible
    once ``n_nodes`` is past the degree the function needs.

    Parameters
    ----------
    f : callable
        Vectorised; ``f(lambda)`` returns an array of shape ``(n_nodes,)`` or
        ``(n_nodes, n_f)`` (several functions at once).
    a, b : float
        The interval (``eps / sigma^2``), ``a < b``.
    n_nodes : int
        Number of points (the coefficients ``c_0 .. c_{n_nodes - 1}``).

    Returns
    -------
    ndarray, shape ``(n_nodes,)`` or ``(n_nodes, n_f)``
    """
    if not b > a:
        raise ValueError(f"chebyshev_coefficients needs a < b, got [{a}, {b}]")
    m = np.arange(n_nodes)
    x = np.cos(np.pi * (m + 0.5) / n_nodes)
    lam = 0.5 * (a + b) + 0.5 * (b - a) * x
    vals = np.asarray(f(lam), dtype=np.float64)
    c = scipy.fft.dct(vals, type=2, axis=0) / n_nodes
    c[0] *= 0.5
    return c


def chebyshev_degree(coef, tol: float = CHEBYSHEV_TOL) -> int:
    """Smallest degree ``n`` with ``sum_{j > n} |c_j| <= tol * max_lambda |g|`` for every column.

    ``max |g|`` is estimated by ``sum_j |c_j|`` (an upper bound of the sup norm on
    the interval). Returns ``len(coef) - 1`` if the tail never falls that low
    (the caller then needs more nodes).
    """
    coef = np.asarray(coef, dtype=np.float64)
    if coef.ndim == 1:
        coef = coef[:, None]
    a = np.abs(coef)
    scale = a.sum(axis=0)
    tail = np.cumsum(a[::-1], axis=0)[::-1]  # tail[j] = sum_{k >= j} |c_k|
    ok = tail <= tol * np.where(scale > 0, scale, 1.0)
    n = 0
    for col in range(coef.shape[1]):
        good = np.flatnonzero(ok[:, col])
        first = good[0] if good.size else coef.shape[0]
        # tail[first] small: degree first - 1 keeps c_0 .. c_{first-1}
        n = max(n, int(first) - 1)
    return max(n, 1)


def _cheb_eval(coef, lam, a, b):
    """``sum_j coef[j] T_j(x(lam))`` by the three-term recurrence (``coef`` (n+1,) or (n+1, n_f))."""
    x = (2.0 * np.asarray(lam, dtype=np.float64) - a - b) / (b - a)
    coef = np.asarray(coef)
    t0 = np.ones_like(x)
    t1 = x
    out = np.multiply.outer(t0, coef[0])
    if len(coef) > 1:
        out = out + np.multiply.outer(t1, coef[1])
    for j in range(2, len(coef)):
        t0, t1 = t1, 2.0 * x * t1 - t0
        out = out + np.multiply.outer(t1, coef[j])
    return out


# --------------------------------------------------------------------------- probing


def particle_graph(D, dim: int = 2):
    """Contact graph of the particles from the block sparsity of ``D`` (CSR, bool, no diagonal)."""
    D = scipy.sparse.coo_matrix(D)
    n = D.shape[0] // dim
    keep = D.data != 0
    r, c = D.row[keep] // dim, D.col[keep] // dim
    off = r != c
    A = scipy.sparse.csr_matrix((np.ones(np.count_nonzero(off), dtype=bool), (r[off], c[off])), shape=(n, n))
    A.sum_duplicates()
    return A


def colouring(A, distance: int) -> np.ndarray:
    """Greedy colouring of the ``distance``-th power of the graph ``A``: particles of one colour are
    more than ``distance`` edges apart.

    Parameters
    ----------
    A : (n, n) sparse
        Adjacency (symmetric; :func:`particle_graph`).
    distance : int
        >= 1.

    Returns
    -------
    (n,) ndarray of int
        Colours ``0 .. n_colours - 1`` (greedy in the order of decreasing degree of the
        power graph, smallest free colour; at most ``max degree + 1`` colours).
    """
    if distance < 1:
        raise ValueError(f"colouring distance must be >= 1, got {distance}")
    n = A.shape[0]
    A = scipy.sparse.csr_matrix(A, dtype=np.int32)
    Ad = scipy.sparse.identity(n, dtype=np.int32, format="csr") + A
    P = Ad.copy()
    for _ in range(distance - 1):
        P = P @ Ad
        P.data[:] = 1
    P = scipy.sparse.csr_matrix(P)
    indptr, indices = P.indptr, P.indices
    order = np.argsort(-np.diff(indptr), kind="stable")
    colour = np.full(n, -1, dtype=np.int64)
    for i in order:
        nb = colour[indices[indptr[i]:indptr[i + 1]]]
        nb = nb[nb >= 0]
        if nb.size == 0:
            colour[i] = 0
            continue
        used = np.zeros(nb.max() + 2, dtype=bool)
        used[nb] = True
        colour[i] = int(np.argmin(used))
    return colour


class Probes:
    """Probe vectors of a colouring: one per (colour, component).

    ``Z[:, probe[p]]`` is the probe that holds dof ``p`` (``z_{c,a}`` is 1 on component ``a``
    of every particle of colour ``c``). For any matrix ``X`` with ``Y = X Z`` the probed
    diagonal ``Pi(X)_p = Y[p, probe[p]] = X_pp + sum_{q != p, probe(q) = probe(p)} X_pq``
    (:meth:`gather`); the error ``E(X) = Pi(X) - diag X`` is the sum over the same-colour
    dofs, which vanishes for entries between particles within ``distance`` contacts.
    """

    def __init__(self, colour, dim: int = 2):
        colour = np.asarray(colour, dtype=np.intp)
        n = colour.size
        self.dim = dim
        self.n_colours = int(colour.max()) + 1
        self.probe = (np.repeat(colour, dim) * dim + np.tile(np.arange(dim), n)).astype(np.intp)
        self.rows = np.arange(n * dim)
        self.n_probes = self.n_colours * dim

    def matrix(self) -> np.ndarray:
        """``Z``, shape ``(M, n_probes)``."""
        Z = np.zeros((self.rows.size, self.n_probes))
        Z[self.rows, self.probe] = 1.0
        return Z

    def gather(self, Y) -> np.ndarray:
        """``Pi`` per dof from ``Y = X Z``."""
        return Y[self.rows, self.probe]

    def low_rank(self, V) -> np.ndarray:
        """``G[p, k] = Pi(v_k v_k^T)_p - v_{pk}^2``: the probing error of each rank-one ``v_k v_k^T``
        (so ``E(V diag(w) V^T) = G @ w``, per dof)."""
        VZ = V.T @ self.matrix()  # (k, n_probes)
        return V * VZ[:, self.probe].T - V * V


def _per_particle(x, dim=2):
    """Sum over the ``dim`` dofs of each particle along axis 0."""
    x = np.asarray(x)
    return x.reshape((-1, dim) + x.shape[1:]).sum(axis=1)


def probe_moments(D, probes: Probes, a: float, b: float, degree: int, deflate=None, project=None) -> np.ndarray:
    r"""Probed diagonals of the Chebyshev polynomials of ``D``: ``mu[j] = Pi(T_j(\hat D) Q)`` per dof.

    With ``\hat D = (2 D - (a + b) I) / (b - a)`` the block recurrence
    ``X_{j+1} = 2 \hat D X_j - X_{j-1}`` runs on all probes at once from
    ``X_0 = Q Z``, ``Q = I - W W^T`` (``W = deflate``, orthonormal columns: the exact low
    modes, so that ``T_j(\hat D) Q`` is the polynomial on the rest of the spectrum). The
    columns ``project`` (eigenvectors with eigenvalues below ``a``, where ``T_j`` grows
    exponentially) are projected out again after every step.

    Parameters
    ----------
    D : (M, M) sparse
        Dynamical matrix (``eps / sigma^2``).
    probes : Probes
    a, b : float
        Interval containing the spectrum of ``D`` on the range of ``Q`` (``eps / sigma^2``).
    degree : int
        Highest degree.
    deflate, project : (M, k) ndarray, optional

    Returns
    -------
    (degree + 1, M) ndarray
    """
    D = scipy.sparse.csr_matrix(D, dtype=np.float64)
    M = D.shape[0]
    c0, h = 0.5 * (a + b), 0.5 * (b - a)
    Dh = ((D - c0 * scipy.sparse.identity(M, format="csr")) * (1.0 / h)).tocsr()
    Z = probes.matrix()
    if deflate is not None and deflate.shape[1]:
        Z -= deflate @ (deflate.T @ Z)

    def proj(X):
        if project is not None and project.shape[1]:
            X -= project @ (project.T @ X)
        return X

    mu = np.empty((degree + 1, M))
    x0 = proj(Z)
    mu[0] = probes.gather(x0)
    if degree == 0:
        return mu
    x1 = proj(Dh @ x0)
    mu[1] = probes.gather(x1)
    for j in range(2, degree + 1):
        x2 = Dh @ x1
        x2 *= 2.0
        x2 -= x0
        proj(x2)
        mu[j] = probes.gather(x2)
        x0, x1 = x1, x2
    return mu


class PinnedSolver:
    r"""``D^+ X`` for a periodic ``D`` (translations its only null space) by one sparse LU.

    ``D^+ = P G P`` with ``P = I - t t^T`` the projector off the unit translations and ``G``
    the inverse of ``D`` with particle ``pin``'s rows and columns removed (zero-padded): the
    pinned inverse is a generalised inverse, and projecting both sides gives the
    Moore-Penrose one (docs/method.md section 10; :func:`jampy.physics.sum_rules.pinv_diagonal`).
    The factorisation is SuperLU's (:func:`jampy.physics.modes.symmetric_lu`), which also
    serves indefinite ``D`` (frames past an instability).
    """

    def __init__(self, D, pin: int = 0, dim: int = 2):
        Ds = scipy.sparse.csc_matrix(D, dtype=np.float64)
        M = Ds.shape[0]
        keep = np.ones(M, dtype=bool)
        keep[dim * pin: dim * pin + dim] = False
        self.idx = np.flatnonzero(keep)
        self.M = M
        self.t = modes.translation_vectors(M // dim, dim)
        self.lu = modes.symmetric_lu(Ds[self.idx][:, self.idx].tocsc())

    def solve(self, X) -> np.ndarray:
        """``D^+ X`` (``X`` of shape (M, r))."""
        X = np.asarray(X, dtype=np.float64)
        X = X - self.t @ (self.t.T @ X)
        Y = np.zeros_like(X)
        Y[self.idx] = self.lu.solve(np.ascontiguousarray(X[self.idx]))
        return Y - self.t @ (self.t.T @ Y)


def pinv_diagonal_forward(D, pin: int = 0, dim: int = 2, block: int = 256) -> np.ndarray:
    r"""``diag(D^+)`` per dof of a periodic ``D`` from one sparse ``LDL^T``, forward solves only.

    The pinned matrix ``A`` (particle ``pin`` removed) is factorised by SuperLU in symmetric mode
    with diagonal pivots (:func:`jampy.physics.modes.symmetric_lu`): ``P A P^T = L U`` with
    ``U = diag(u) L^T``, so ``(A^{-1})_{p_j p_j} = sum_k (L^{-1})_{kj}^2 / u_k``, which needs only
    the forward solves ``L^{-1} e_j`` (unit lower triangular, zero above row ``j``: each block of
    right-hand sides is solved on the trailing rows only). Then ``[D^+]_{aa}`` follows from
    ``diag(A^{-1})`` and ``A^{-1} t`` as in :func:`jampy.physics.sum_rules.pinv_diagonal`
    (docs/method.md section 10). Same result as ``pinv_diagonal(method="sparse")`` to round-off,
    at about a third of its cost (half the sweeps, half the rows).

    Parameters
    ----------
    D : (dim n, dim n) sparse
        Dynamical matrix (``eps / sigma^2``), null space exactly the translations.
    pin : int, optional
        Particle held fixed.
    dim : int, optional
    block : int, optional
        Right-hand sides per triangular solve.

    Returns
    -------
    (dim n,) ndarray
        ``[D^+]_aa`` (``m sigma^2 / eps``).

    Raises
    ------
    numpy.linalg.LinAlgError
        SuperLU left the diagonal (the symmetric factorisation is not available).
    """
    import scipy.sparse.linalg

    Ds = scipy.sparse.csc_matrix(D, dtype=np.float64)
    M = Ds.shape[0]
    keep = np.ones(M, dtype=bool)
    keep[dim * pin: dim * pin + dim] = False
    idx = np.flatnonzero(keep)
    A = Ds[idx][:, idx].tocsc()
    lu = modes.symmetric_lu(A)
    if not np.array_equal(lu.perm_r, lu.perm_c):
        raise np.linalg.LinAlgError("SuperLU pivoted off the diagonal: no symmetric LDL^T of the pinned matrix")
    L = lu.L.tocsr()
    u = lu.U.diagonal()
    Mr = A.shape[0]
    d_perm = np.empty(Mr)
    for j0 in range(0, Mr, block):
        j1 = min(Mr, j0 + block)
        Lt = L[j0:, j0:]
        E = np.zeros((Mr - j0, j1 - j0))
        E[np.arange(j1 - j0), np.arange(j1 - j0)] = 1.0
        X = scipy.sparse.linalg.spsolve_triangular(Lt, E, lower=True, unit_diagonal=True)
        d_perm[j0:j1] = np.einsum("ij,ij->j", X, X / u[j0:, None])
    t = modes.translation_vectors(M // dim, dim)
    g = np.zeros(M)
    Gt = np.zeros((M, dim))
    g[idx] = d_perm[lu.perm_c]
    Gt[idx] = lu.solve(np.ascontiguousarray(t[idx]))
    tGt = t.T @ Gt
    return g - 2.0 * np.einsum("ab,ab->a", t, Gt) + np.einsum("ab,bc,ac->a", t, tGt, t)


def lanczos_upper_bound(D, v0=None, tol: float = 1e-6) -> float:
    """An upper bound of the largest eigenvalue of symmetric ``D``: the Ritz value of
    :func:`scipy.sparse.linalg.eigsh` (``which="LA"``) plus its residual norm (there is an
    eigenvalue within ``||D x - theta x||`` of ``theta``, Parlett ch. 4) and a relative margin
    of :data:`UPPER_MARGIN`; never above the Gershgorin bound."""
    import scipy.sparse.linalg

    D = scipy.sparse.csr_matrix(D, dtype=np.float64)
    M = D.shape[0]
    if v0 is None:
        v0 = np.random.default_rng(7).standard_normal(M)
    w, x = scipy.sparse.linalg.eigsh(D, k=1, which="LA", tol=tol, v0=v0)
    x = x[:, 0]
    theta = float(x @ (D @ x))
    r = float(np.linalg.norm(D @ x - theta * x))
    return min(theta + r + UPPER_MARGIN * abs(theta), modes.spectral_scale(D))


#: Relative margin added to the Lanczos bound of the largest eigenvalue: the Chebyshev
#: expansion stays accurate slightly outside its interval (the polynomials grow only as
#: ``exp(n sqrt(2 delta))`` at a relative distance ``delta``), so 1e-3 covers a Ritz value that
#: is not yet the top eigenvalue to well within the truncation tolerance.
UPPER_MARGIN = 1e-3


@dataclass
class FastResult:
    """Result of :func:`fast_predictors` (arrays over the particles of ``D``).

    Attributes
    ----------
    vibrality : (n,) ndarray
        ``tr [D^+]_ii`` (``m sigma^2 / eps``), translations excluded.
    c : (n, n_T) ndarray
        ``c_i(T)`` (reduced units, :func:`jampy.physics.controllability.average_controllability`).
    omega2, evecs : ndarray
        The exact low modes (ascending; translations exact), as
        :func:`jampy.physics.modes.normal_modes` returns them.
    rank_error : float
        A-posteriori estimate: the largest normalised-rank difference (over particles, T and
        the vibrality) between the result and the same computation with colourings one
        contact shorter.
    rank_error_T : (n_T,) ndarray
        The same per T; ``rank_error_v`` for the vibrality.
    info : dict
        Interval, degree, colours, timings (``time_*_s`` wall clock, ``cpu_*_s`` CPU time of the process, s).
    """

    vibrality: np.ndarray
    c: np.ndarray
    omega2: np.ndarray
    evecs: np.ndarray
    rank_error: float
    rank_error_T: np.ndarray
    rank_error_v: float
    info: dict = field(default_factory=dict)


def _estimate(D, T, w2, V, cls, solver, graph, distance, distance_v, a, b, coef, alpha_low, project,
              v_exact=None):
    """One probed estimate at colouring distances ``distance`` (c) and ``distance_v`` (v, unless
    ``v_exact`` is given): ``v`` and the two estimates ``c_U``, ``c_S`` of c (Notes of
    :func:`fast_predictors`)."""
    trivial = cls.trivial
    neg = cls.unstable
    inv_low = np.zeros(w2.size)
    inv_low[~trivial] = 1.0 / w2[~trivial]
    P_low = modes.participation(V)  # (n, k)
    n_col_v = 0
    if v_exact is None:
        # vibrality: exact low part + probed high part of D^+ (its probes deflated by the low modes)
        pv = Probes(colouring(graph, distance_v))
        n_col_v = pv.n_colours
        Zv = pv.matrix()
        Yv = solver.solve(Zv) - V @ (inv_low[:, None] * (V.T @ Zv))
        v = P_low @ inv_low + _per_particle(pv.gather(Yv))
    else:
        v = v_exact
    pc = Probes(colouring(graph, distance))
    mu = probe_moments(D, pc, a, b, coef.shape[0] - 1, project=project)
    Pi_p = _per_particle(mu.T @ coef)  # (n, n_T): Pi(p_T(D) Q_u), the unstable modes projected out
    p_low = _cheb_eval(coef, w2, a, b)  # (k, n_T)
    p_low[neg] = 0.0  # projected out of the recurrence
    G = _per_particle(pc.low_rank(V))  # (n, k): E(v_k v_k^T)
    # U: the polynomial on the whole spectrum, its low-mode part replaced by the exact alpha
    c_u = P_low @ alpha_low + Pi_p - P_low @ p_low
    if neg.any():
        # the unstable modes are projected out of the recurrence, so Pi_p misses their probing
        # error: put it back with alpha's own value there, which leaves E(alpha(D)) (local at small
        # T) as the error instead of adding the nonlocal -alpha_u E(e_u e_u^T) of an extended mode
        c_u = c_u + G[:, neg] @ alpha_low[neg]
    # S: the low modes deflated, and the probing error of T/2 (Q + D^+ Q) taken off
    Zc = pc.matrix()
    Yc = solver.solve(Zc) - V @ (inv_low[:, None] * (V.T @ Zc))  # D^+ Q Z
    dplus_err = _per_particle(pc.gather(Yc)) - (v - P_low @ inv_low)  # E(D^+ Q)
    eye_err = -G.sum(axis=1)  # E(Q) = -E(V V^T)
    c_s = (P_low @ alpha_low + Pi_p - (G + P_low) @ p_low
           - 0.5 * T[None, :] * (eye_err + dplus_err)[:, None])
    # SR: the two sum rules alone, the oscillating part of the rest dropped (= c_S without Pi(R_high))
    c_sr = P_low @ alpha_low + 0.5 * T[None, :] * ((2.0 - P_low.sum(axis=1)) + (v - P_low @ inv_low))[:, None]
    return v, c_u, c_s, c_sr, pc.n_colours, n_col_v


def _probed_u(D, w2, V, cls, graph, distance, a, b, coef, alpha_low, project):
    """Estimate U alone (the probed polynomial with the low modes' values exchanged for the exact ones) at
    colouring distance ``distance``, for the horizons of ``coef`` (columns) and ``alpha_low``; and the colours."""
    neg = cls.unstable
    pc = Probes(colouring(graph, distance))
    mu = probe_moments(D, pc, a, b, coef.shape[0] - 1, project=project)
    P_low = modes.participation(V)
    p_low = _cheb_eval(coef, w2, a, b)
    p_low[neg] = 0.0  # projected out of the recurrence
    c_u = P_low @ alpha_low + _per_particle(mu.T @ coef) - P_low @ p_low
    if neg.any():  # the unstable modes' own probing error, as in _estimate
        c_u = c_u + _per_particle(pc.low_rank(V[:, neg])) @ alpha_low[neg]
    return c_u, pc.n_colours


def _split(D, T, w2, V, cls, graph, u_distance, u_horizon, a, b, tol, max_nodes, alpha_low, project, c, choice,
           err_T, c_s, c2_s, check):
    """The split estimator of :func:`fast_predictors` (``u_distance``, ``u_horizon``): per T the estimate with
    the smallest a-posteriori rank error among those already picked (U or SR, ``choice``, ``err_T``), S
    (rank change to ``distance - 1``: ``c2_s``) and UL, U at ``u_distance`` for ``T <= u_horizon`` (rank change to
    ``u_distance - 1``). Without ``check``: UL where it applies, S elsewhere (no estimate)."""
    iu = T <= u_horizon
    if not iu.any():
        return c, choice, err_T, 0
    coef, _ = _alpha_expansion(T[iu], a, b, tol, max_nodes)
    c_ul, n_col = _probed_u(D, w2, V, cls, graph, u_distance, a, b, coef, alpha_low[:, iu], project)
    c, choice = c.copy(), choice.astype("<U2")
    if not check or u_distance < 2:
        c[:, iu], choice[iu] = c_ul, "UL"
        c[:, ~iu], choice[~iu] = c_s[:, ~iu], "S"
        return c, choice, err_T, n_col
    c2_ul, _ = _probed_u(D, w2, V, cls, graph, u_distance - 1, a, b, coef, alpha_low[:, iu], project)
    e_ul = np.full(T.size, np.inf)
    e_ul[iu] = np.max(np.abs(normalised_rank(c_ul) - normalised_rank(c2_ul)), axis=0)
    e_s = np.full(T.size, np.inf)
    if c2_s is not None:
        e_s = np.max(np.abs(normalised_rank(c_s) - normalised_rank(c2_s)), axis=0)
    full_ul = np.zeros_like(c)
    full_ul[:, iu] = c_ul
    for name, e, cand in (("S", e_s, c_s), ("UL", e_ul, full_ul)):
        better = e < err_T
        c[:, better], choice[better], err_T = cand[:, better], name, np.where(better, e, err_T)
    return c, choice, err_T, n_col


def _low_modes(D, k_low: int, low_modes):
    """The ``k_low`` lowest modes of ``D`` (given, dense for small frames, else shift-invert Lanczos)."""
    if low_modes is not None:
        w2, V = (np.asarray(x, dtype=np.float64) for x in low_modes)
        return w2, V
    if D.shape[0] <= 4 * k_low or D.shape[0] <= 400:
        w2, V = modes.normal_modes(D)
        return w2[:k_low], np.ascontiguousarray(V[:, :k_low])
    return modes.normal_modes(D, method="sparse", k=k_low)


def _alpha_expansion(T, a: float, b: float, tol: float, max_nodes: int):
    """Chebyshev coefficients of alpha(lambda, T) on [a, b] (entire in lambda: the analytic continuation on
    [a, 0)), the node count doubled from 256 until the truncation degree is below it, and that degree."""

    def f(lam):
        return alpha(lam[:, None], T[None, :])

    n_nodes = 256
    while True:
        coef = chebyshev_coefficients(f, a, b, n_nodes)
        deg = chebyshev_degree(coef, tol)
        if deg < n_nodes - 8 or n_nodes >= max_nodes:
            return coef[: deg + 1], deg
        n_nodes *= 2


def _pick(v, v2, c_u, c2_u, c_s, c_sr):
    """Per T the estimate kept (U or SR, the smaller estimated rank error), those errors, and the vibrality's
    rank change between the two probing distances."""
    err_v = float(np.max(np.abs(normalised_rank(v) - normalised_rank(v2))))
    e_u = np.max(np.abs(normalised_rank(c_u) - normalised_rank(c2_u)), axis=0)
    e_sr = np.max(np.abs(normalised_rank(c_sr) - normalised_rank(c_s)), axis=0)
    return np.where(e_u <= e_sr, "U", "SR"), np.minimum(e_u, e_sr), err_v


#: the estimates of :func:`fast_predictors` (its ``info["estimator"]`` names the one kept per T).
#:
#: With ``K`` the low modes, ``p_ik = |e_ik|^2``, ``Q = I - V_K V_K^T``, ``Pi`` the probed
#: diagonal and ``E = Pi - diag`` its error (:class:`Probes`):
#:
#: - U: ``sum_K (alpha_k - p(lambda_k)) p_ik + Pi(p(D))``, error ``E(alpha(D))``, small while
#:   the kick response ``alpha(D, T)`` stays within the colouring distance (``T <~ d/2``);
#: - S: ``sum_K alpha_k p_ik + Pi(p(D) Q) - (T/2)(E(Q) + E(D^+ Q))``, both known
#:   (``E(Q) = -E(V V^T)`` from the low modes, ``E(D^+ Q)`` from the probed ``D^+ Q`` and the
#:   exact vibrality); error ``E`` of the oscillating remainder above the low modes;
#: - SR: the two sum rules, error the dropped oscillating remainder, small once
#:   ``1/T^2`` is well below the largest low eigenvalue.
#:
#: - UL (the split estimator, ``u_distance``/``u_horizon``): U once more at a longer distance for the
#:   horizons ``T <= u_horizon`` only, whose kick response ``alpha(D, T)`` reaches about ``1.3 T`` contacts
#:   on N = 2500 frames (docs/explanation/fast_spectrum.md).
#:
#: The estimate of U is its rank change between distances ``d`` and ``d - 1``; that of SR its
#: rank difference to S; with the split estimator, that of S and UL their rank changes to the distance
#: one shorter. Negative eigenvalues (past an instability) are among the low modes:
#: they enter exactly and are projected out of the recurrence at every step, so the interval
#: ``[a, b]`` starts just below 0. Frames with ``M <= max(400, 4 k_low)`` take their low modes
#: from the dense spectrum.
ESTIMATES = ("U", "S", "SR", "UL")


def fast_predictors(D, T, *, k_low: int = DEFAULT_K_LOW, distance: int = DEFAULT_DISTANCE,
                    distance_v: int | None = None, check: bool = True, tol: float = CHEBYSHEV_TOL,
                    low_modes=None, max_nodes: int = 8192, vibrality: str = "exact",
                    u_below: float = 10.0, u_distance: int | None = None,
                    u_horizon: float | None = None) -> FastResult:
    r"""Vibrality and ``c_i(T)`` of one frame from ``k_low`` exact modes and a probed Chebyshev expansion.

    Parameters
    ----------
    D : (M, M) sparse
        Dynamical matrix of the non-rattlers (``eps / sigma^2``; the translations its only zero modes).
    T : array_like
        Horizons (``sqrt(m sigma^2 / eps)``), e.g. ``np.arange(1, 101)``.
    k_low : int, optional
        Exact lowest modes (translations included; shift-invert Lanczos with the inertia check of
        :func:`jampy.physics.modes.normal_modes`), or ``low_modes`` = (omega2, evecs) if already computed.
    distance, distance_v : int, optional
        Colouring distances of the probing of the polynomial and of ``D^+`` (default ``2 distance``).
    check : bool, optional
        Repeat with both distances one shorter for the error estimate (else NaN).
    tol, max_nodes : optional
        :data:`CHEBYSHEV_TOL` and the largest number of Chebyshev points tried.
    vibrality : {"exact", "probe"}, optional
        ``diag(D^+)`` by the sparse pinned inverse, or its low-mode part exactly and the rest probed
        (rank errors ~0.17 at N = 2500: for measurements only).
    u_below : float, optional
        Without ``check``: estimate U for ``T <= u_below``, SR above.
    u_distance, u_horizon : optional
        The split estimator (:data:`ESTIMATES`, ``"UL"``): estimate U once more at the longer colouring
        distance ``u_distance``, for the horizons ``T <= u_horizon`` only (its Chebyshev degree is that of
        those horizons, so the probes cost ``~ u_distance^2 u_horizon``); it competes per T with U, S and SR,
        S then with its own estimate (the rank change to ``distance - 1``). Both or neither.

    Returns
    -------
    FastResult
        ``info`` also holds the estimates ``c_u``, ``c_s``, ``c_sr`` and, per T, the one kept (``estimator``;
        the estimates U, S, SR and UL and their errors: :data:`ESTIMATES`).
    """
    t0, p0 = time.perf_counter(), time.process_time()
    D, T, k_low, distance_v = _checked_arguments(D, T, k_low, distance, distance_v, vibrality, u_distance, u_horizon)
    w2, V = _low_modes(D, k_low, low_modes)
    t_low, p_low_ = time.perf_counter(), time.process_time()
    cls = modes.classify_modes(w2, V, scale=modes.spectral_scale(D), warn=False)
    w2x = np.where(cls.trivial & cls.zero, 0.0, w2)
    lam_edge, neg, b = float(np.max(w2)), cls.unstable, lanczos_upper_bound(D)
    a = -1e-3 * max(lam_edge, 1e-12 * b)
    alpha_low = alpha(w2x[:, None], T[None, :])  # (k, n_T), exact
    coef, deg = _alpha_expansion(T, a, b, tol, max_nodes)
    solver = PinnedSolver(D)
    graph = particle_graph(D)
    v_exact = _per_particle(pinv_diagonal_forward(D)) if vibrality == "exact" else None
    t_coef, p_coef = time.perf_counter(), time.process_time()
    project = V[:, neg] if neg.any() else None
    v, c_u, c_s, c_sr, n_col, n_col_v = _estimate(D, T, w2x, V, cls, solver, graph, distance, distance_v, a, b, coef,
                                            alpha_low, project, v_exact)
    t_probe, p_probe = time.perf_counter(), time.process_time()
    err_T = np.full(T.size, np.nan)
    err_v = 0.0 if v_exact is not None else np.nan
    choice, c2_s = np.where(T <= u_below, "U", "SR"), None
    if check and distance > 1:
        v2, c2_u, c2_s, _, _, _ = _estimate(D, T, w2x, V, cls, solver, graph, distance - 1, max(distance_v - 1, 1),
                                            a, b, coef, alpha_low, project, v_exact)
        choice, err_T, e_v = _pick(v, v2, c_u, c2_u, c_s, c_sr)
        err_v = err_v if v_exact is not None else e_v
    c = np.where((choice == "U")[None, :], c_u, c_sr)
    n_col_ul = 0
    if u_distance is not None:
        c, choice, err_T, n_col_ul = _split(D, T, w2x, V, cls, graph, int(u_distance), float(u_horizon), a, b, tol,
                                            max_nodes, alpha_low, project, c, choice, err_T, c_s, c2_s, check)
    t_check, p_check = time.perf_counter(), time.process_time()
    err = float(max(err_v, np.max(err_T))) if np.isfinite(err_v) and np.isfinite(err_T).all() else math.nan
    info = {
        "interval": (a, b), "lambda_edge": lam_edge, "degree": deg, "n_colours": n_col, "n_colours_v": n_col_v,
        "distance": distance, "distance_v": distance_v, "k_low": int(w2.size), "n_unstable": cls.n_unstable,
        "estimator": choice, "c_u": c_u, "c_s": c_s, "c_sr": c_sr, "n_colours_ul": n_col_ul,
        **_timings(("low", "setup", "probe", "check"), (t0, t_low, t_coef, t_probe, t_check),
                   (p0, p_low_, p_coef, p_probe, p_check)),
    }
    return FastResult(v, c, w2, V, err, err_T, err_v, info)


def _checked_arguments(D, T, k_low, distance, distance_v, vibrality, u_distance, u_horizon):
    """:func:`fast_predictors`' arguments checked before any work: (D as CSR, T as a 1-d array, k_low capped at
    M - 2, distance_v defaulted to 2 distance)."""
    if (u_distance is None) != (u_horizon is None):
        raise ValueError("fast_predictors: give both u_distance and u_horizon, or neither")
    if vibrality not in ("exact", "probe"):
        raise ValueError(f"vibrality must be 'exact' or 'probe', got {vibrality!r}")
    D = scipy.sparse.csr_matrix(D, dtype=np.float64)
    if D.shape[0] % 2:
        raise ValueError(f"D has odd size {D.shape[0]}; expected 2 dofs per particle")
    T = np.asarray(T, dtype=np.float64).ravel()
    return D, T, int(min(k_low, D.shape[0] - 2)), 2 * distance if distance_v is None else int(distance_v)


def _timings(parts, wall, cpu) -> dict:
    """``time_<part>_s`` and ``cpu_<part>_s`` between consecutive marks of ``wall`` and ``cpu``, and ``time_s``."""
    out = {f"time_{p}_s": wall[i + 1] - wall[i] for i, p in enumerate(parts)}
    out.update({f"cpu_{p}_s": cpu[i + 1] - cpu[i] for i, p in enumerate(parts)})
    out["time_s"] = wall[-1] - wall[0]
    return out
