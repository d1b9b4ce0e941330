"""Small periodic spring networks and reference linear algebra for the tests.

Independent of jampy.physics.hessian: the dynamical matrix of central-force springs
``U = k/2 (r - r0)^2`` is assembled here from its 2x2 pair blocks
``K = U'' n n^T + (U'/r)(I - n n^T)``, so its rows sum to zero and the two
uniform translations are exact zero modes (periodic box, no walls).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg


def pair_hessian(pos, pairs, box_l, d1, d2):
    """Dynamical matrix (dense, dof order x0, y0, x1, ...) of pair interactions.

    ``d1``, ``d2`` are U'(r) and U''(r) per pair; ``box_l = (lx, ly)``.
    """
    n = len(pos)
    i, j = pairs[:, 0], pairs[:, 1]
    L = np.asarray(box_l, float)
    d = pos[j] - pos[i]
    d -= np.rint(d / L) * L
    r = np.linalg.norm(d, axis=1)
    nv = d / r[:, None]
    nn = nv[:, :, None] * nv[:, None, :]
    K = d2[:, None, None] * nn + (d1 / r)[:, None, None] * (np.eye(2) - nn)
    D = np.zeros((2 * n, 2 * n))
    for a in range(2):
        for b in range(2):
            np.add.at(D, (2 * i + a, 2 * j + b), -K[:, a, b])
            np.add.at(D, (2 * j + a, 2 * i + b), -K[:, a, b])
            np.add.at(D, (2 * i + a, 2 * i + b), K[:, a, b])
            np.add.at(D, (2 * j + a, 2 * j + b), K[:, a, b])
    return 0.5 * (D + D.T)


def random_spring_network(n=12, box=3.0, rc=1.45, seed=0, prestrain=0.05):
    """Random rigid spring network in a periodic square box.

    Returns ``(D, pos, pairs)``. Springs join all pairs closer than ``rc``
    (minimum image); stiffness uniform in [0.5, 1.5]; rest lengths shorter
    than the bond length by up to ``prestrain`` (tension, which keeps every
    node with two non-collinear bonds stable). The network is checked to have
    exactly the 2 translation zero modes.
    """
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, box, size=(n, 2))
    L = np.array([box, box])
    ii, jj = np.triu_indices(n, 1)
    d = pos[jj] - pos[ii]
    d -= np.rint(d / L) * L
    r = np.linalg.norm(d, axis=1)
    sel = r < rc
    pairs = np.stack([ii[sel], jj[sel]], axis=1)
    r = r[sel]
    k = rng.uniform(0.5, 1.5, size=len(r))
    r0 = r * (1.0 - prestrain * rng.uniform(0, 1, size=len(r)))
    D = pair_hessian(pos, pairs, L, k * (r - r0), k)
    w = np.linalg.eigvalsh(D)
    assert np.sum(np.abs(w) < 1e-9 * w[-1]) == 2 and w[2] > 1e-4, "network not rigid"
    return D, pos, pairs


def triangular_lattice(nx=4, ny=4, a=1.0):
    """Perfect triangular lattice of unit springs at rest length (many exact degeneracies)."""
    pos = []
    for row in range(ny):
        for col in range(nx):
            pos.append(((col + 0.5 * (row % 2)) * a, row * a * np.sqrt(3) / 2))
    pos = np.array(pos)
    L = np.array([nx * a, ny * a * np.sqrt(3) / 2])
    n = len(pos)
    ii, jj = np.triu_indices(n, 1)
    d = pos[jj] - pos[ii]
    d -= np.rint(d / L) * L
    r = np.linalg.norm(d, axis=1)
    sel = np.abs(r - a) < 1e-9
    pairs = np.stack([ii[sel], jj[sel]], axis=1)
    D = pair_hessian(pos, pairs, L, np.zeros(sel.sum()), np.ones(sel.sum()))
    return D, pos, pairs


def gramian_trace(D, cols, T):
    """``Tr W_C(T)`` by Van Loan's block exponential (no eigen-decomposition).

    ``A = [[0, I], [-D, 0]]``, ``B`` = unit velocity inputs on dofs ``cols``.
    ``expm([[-A, B B^T], [0, A^T]] T) = [[F11, G12], [0, F22]]`` and
    ``W_C = F22^T G12 = int_0^T e^{At} B B^T e^{A^T t} dt`` (Van Loan 1978).
    """
    M = D.shape[0]
    A = np.zeros((2 * M, 2 * M))
    A[:M, M:] = np.eye(M)
    A[M:, :M] = -D
    Q = np.zeros((2 * M, 2 * M))
    cols = np.atleast_1d(cols)
    Q[M + cols, M + cols] = 1.0
    H = np.zeros((4 * M, 4 * M))
    H[: 2 * M, : 2 * M] = -A
    H[: 2 * M, 2 * M :] = Q
    H[2 * M :, 2 * M :] = A.T
    E = scipy.linalg.expm(H * T)
    W = E[2 * M :, 2 * M :].T @ E[: 2 * M, 2 * M :]
    return np.trace(W)


def rank_one_shift(D, target):
    """``D`` with its lowest non-trivial eigenvalue moved to ``target``.

    Keeps symmetry and the translation null space (the shifted eigenvector is
    orthogonal to the translations). Returns ``(D_new, e)``.
    """
    w, V = np.linalg.eigh(D)
    # lowest non-trivial: skip the two modes of largest translation content
    n = D.shape[0] // 2
    tw = (V[0::2].sum(0) ** 2 + V[1::2].sum(0) ** 2) / n
    order = [k for k in np.argsort(w) if k not in np.argsort(-tw)[:2]]
    k = order[0]
    e = V[:, k]
    return D + (target - w[k]) * np.outer(e, e), e


def gramian_traces_doubling(D, cols, T0, n_doublings):
    """``Tr W_C`` at ``T0 * 2^j``, j = 0..n_doublings, from one expm.

    The Van Loan matrix is block upper triangular with constant blocks, so
    ``expm(H (2T)) = expm(H T)^2`` and each doubling is one matrix product.
    Returns ``(T_values, traces)``.
    """
    M = D.shape[0]
    A = np.zeros((2 * M, 2 * M))
    A[:M, M:] = np.eye(M)
    A[M:, :M] = -D
    cols = np.atleast_1d(cols)
    H = np.zeros((4 * M, 4 * M))
    H[: 2 * M, : 2 * M] = -A
    H[M + cols, 2 * M + M + cols] = 1.0  # Q = B B^T in the upper-right block
    H[2 * M :, 2 * M :] = A.T
    E = scipy.linalg.expm(H * T0)
    Ts, out = [], []
    for j in range(n_doublings + 1):
        if j:
            E = E @ E
        W = E[2 * M :, 2 * M :].T @ E[: 2 * M, 2 * M :]
        Ts.append(T0 * 2**j)
        out.append(np.trace(W))
    return np.array(Ts), np.array(out)
