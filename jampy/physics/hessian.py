"""Energy, forces, virial stress and dynamical matrix of Hertzian disk packings.

The total energy is ``E = sum_{pairs} U(r_ij)`` with the Hertzian pair energy
of :mod:`jampy.physics.potential`, ``U(r) = eps (1 - r/s_ij)^(5/2)`` for ``r < s_ij``
(eps = 1, energy units; lengths in units of the small diameter). Pairs come
from :func:`jampy.geometry.neighbors.contacts` with ``dr_ij = r_i - r_j`` (minimum
image in the Lees-Edwards box) and ``n_ij = dr_ij / r_ij``.

With unit masses (method.md sections 1 and 4) the dynamical matrix is the
Hessian ``D = d^2 E / dx dx``. For one contact the 2x2 block is

.. math::  K_{ij} = U''(r)\\, n n^T + \\frac{U'(r)}{r} (I - n n^T),

and ``D_ii += K``, ``D_jj += K``, ``D_ij = D_ji = -K``. Because every contact
contributes ``[[K, -K], [-K, K]]``, the rows of ``D`` sum to zero per
Cartesian component (rigid translations are zero modes).

References
----------
C. S. O'Hern, L. E. Silbert, A. J. Liu, S. R. Nagel, Phys. Rev. E 68, 011306
(2003) (dynamical matrix of jammed soft spheres).
M. Wyart, Ann. Phys. Fr. 30, 1 (2005) (stiffness and stress terms).
E. G. Teich, J. Z. Kim, D. S. Bassett, "Linear control theory for jammed
particle systems" (the method restated in /work/shared/method.md).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from jampy.geometry.box import Box
from jampy.geometry.neighbors import contacts
from jampy.physics import potential

__all__ = ["dynamical_matrix", "energy", "forces", "kept_indices", "virial_stress"]


def kept_indices(n: int, keep=None) -> np.ndarray:
    """Sorted original indices of the kept particles.

    Parameters
    ----------
    n : int
        Number of particles.
    keep : None, (n,) bool array, or int array
        ``None`` keeps all; a boolean mask keeps the ``True`` entries; an
        integer array lists the kept indices (order and duplicates ignored).

    Returns
    -------
    (n_kept,) ndarray of intp, ascending.
    """
    if keep is None:
        return np.arange(n, dtype=np.intp)
    k = np.asarray(keep)
    if k.dtype == bool:
        if k.shape != (n,):
            raise ValueError(f"boolean keep mask must have shape ({n},), got {k.shape}")
        return np.flatnonzero(k).astype(np.intp)
    k = np.unique(k.astype(np.intp))
    if k.size and (k[0] < 0 or k[-1] >= n):
        raise ValueError("keep indices out of range")
    return k


def energy(positions, diameters, box: Box, eps: float = 1.0) -> float:
    """Total Hertzian energy ``E = sum_pairs eps (1 - r/s)^(5/2)``.

    Parameters
    ----------
    positions : (N, 2) array_like
        Cartesian positions (length units).
    diameters : (N,) array_like
        Diameters (length units).
    box : Box
        Periodic box.
    eps : float, optional
        Energy scale (energy units, default 1).

    Returns
    -------
    float
        Total potential energy (energy units).
    """
    _, _, _, r, s = contacts(positions, diameters, box)
    return float(np.sum(potential.energy(r, s, eps)))


def pair_forces(dr, r, s, eps):
    """Force on i due to j, ``f_ij = -U'(r) n_ij`` (repulsive: along dr)."""
    fmag = -potential.denergy(r, s, eps)  # >= 0 for overlaps
    return (fmag / r)[:, None] * dr


def forces(positions, diameters, box: Box, eps: float = 1.0) -> np.ndarray:
    """Forces ``F = -dE/dr`` on every particle.

    Parameters
    ----------
    positions : (N, 2) array_like
    diameters : (N,) array_like
    box : Box
    eps : float, optional

    Returns
    -------
    (N, 2) ndarray
        Total force on each particle (energy / length units).
    """
    x = np.asarray(positions, dtype=float)
    i, j, dr, r, s = contacts(x, diameters, box)
    f = pair_forces(dr, r, s, eps)
    n = len(x)
    out = np.empty((n, 2))
    for c in range(2):
        out[:, c] = np.bincount(i, f[:, c], minlength=n) - np.bincount(j, f[:, c], minlength=n)
    return out


def virial_stress(positions, diameters, box: Box, eps: float = 1.0) -> dict:
    """Virial (zero-temperature) stress of the packing.

    With ``r_kl = r_k - r_l`` and ``f_kl`` the force on ``k`` due to ``l``,
    each pair counted once, the virial tensor is
    ``W_ab = sum_pairs r_kl,a f_kl,b`` (symmetric for central forces) and

    * pressure ``p = (1 / (2A)) sum_pairs f_kl . r_kl = tr(W) / (2A)``,
    * shear stress ``sigma_xy = -(1/A) sum_pairs r_kl,x f_kl,y = -W_xy / A``,

    with ``A = lx ly`` (method.md sections 2 and 3). Sign: ``p > 0`` for a
    compressed packing; ``sigma_xy = (1/A) dE/dgamma`` for an affine simple
    shear ``x -> x + gamma y`` (the stress a shearing wall must overcome).

    Parameters
    ----------
    positions : (N, 2) array_like
    diameters : (N,) array_like
    box : Box
    eps : float, optional

    Returns
    -------
    dict
        ``pressure`` (float), ``sigma_xy`` (float), ``stress`` (2x2 array,
        ``-W / A``, so that ``stress[0, 1] = sigma_xy`` and
        ``-tr(stress)/2 = p``), ``virial`` (2x2 array ``W``, energy units),
        ``area`` (float), ``n_contacts`` (int). Stress in energy / length^2.
    """
    i, j, dr, r, s = contacts(positions, diameters, box)
    f = pair_forces(dr, r, s, eps)
    W = dr.T @ f  # W_ab = sum r_a f_b
    A = box.area
    return {
        "pressure": float(np.trace(W) / (2.0 * A)),
        "sigma_xy": float(-W[0, 1] / A),
        "stress": -W / A,
        "virial": W,
        "area": float(A),
        "n_contacts": len(i),
    }


def dynamical_matrix(
    positions,
    diameters,
    box: Box,
    keep=None,
    eps: float = 1.0,
) -> sp.csr_matrix:
    """Sparse dynamical matrix (Hessian of the Hertzian energy, unit masses).

    Parameters
    ----------
    positions : (N, 2) array_like
        Cartesian positions (length units).
    diameters : (N,) array_like
        Diameters (length units).
    box : Box
        Periodic box.
    keep : None, (N,) bool array, or int array, optional
        Particles to keep (e.g. ``~find_rattlers(...)``). The result is the
        Hessian of the energy of the **kept sub-packing**: contacts with a
        removed particle are dropped entirely (they contribute neither to the
        diagonal nor elsewhere). This is what "removing rattlers" means and it
        keeps rows summing to zero; it is *not* the principal submatrix of
        the full Hessian (which would pin the removed particles).
    eps : float, optional
        Energy scale (default 1).

    Returns
    -------
    scipy.sparse.csr_matrix, shape (2n, 2n)
        ``n`` kept particles in ascending original index; degrees of freedom
        ordered ``x0, y0, x1, y1, ...``. Units energy / length^2 (with unit
        masses, eigenvalues are ``omega^2``). Symmetric to round-off exactly
        (``D_ij`` and ``D_ji`` are the same floating-point numbers).
    """
    x = np.asarray(positions, dtype=float)
    n_all = len(x)
    kept = kept_indices(n_all, keep)
    n = len(kept)
    i, j, dr, r, s = contacts(x, diameters, box)
    # map to kept numbering; drop contacts with a removed particle
    new = np.full(n_all, -1, dtype=np.intp)
    new[kept] = np.arange(n, dtype=np.intp)
    a, b = new[i], new[j]
    sel = (a >= 0) & (b >= 0)
    a, b, dr, r, s = a[sel], b[sel], dr[sel], r[sel], s[sel]

    nv = dr / r[:, None]
    d1 = potential.denergy(r, s, eps)
    d2 = potential.d2energy(r, s, eps)
    t = d1 / r
    # K = (U'' - U'/r) n n^T + (U'/r) I, as (M, 2, 2)
    nn = nv[:, :, None] * nv[:, None, :]  # exactly symmetric (n0*n1 == n1*n0)
    K = (d2 - t)[:, None, None] * nn
    K[:, 0, 0] += t
    K[:, 1, 1] += t

    # 4 blocks per contact: (a,a) +K, (b,b) +K, (a,b) -K, (b,a) -K
    comp = np.array([0, 1])
    ra = 2 * a[:, None] + comp  # (M, 2)
    rb = 2 * b[:, None] + comp
    rows_blocks = [ra, rb, ra, rb]
    cols_blocks = [ra, rb, rb, ra]
    signs = [1.0, 1.0, -1.0, -1.0]
    rows = np.concatenate([np.repeat(R, 2, axis=1).ravel() for R in rows_blocks])
    cols = np.concatenate([np.tile(C, (1, 2)).ravel() for C in cols_blocks])
    vals = np.concatenate([sg * K.reshape(len(K), 4).ravel() for sg in signs])
    D = sp.coo_matrix((vals, (rows, cols)), shape=(2 * n, 2 * n)).tocsr()
    D.sum_duplicates()
    # Duplicate entries are summed in an order that can differ between (p, q)
    # and (q, p), leaving ~1e-16 relative asymmetry; averaging with the
    # transpose makes D bitwise symmetric (a + b == b + a in IEEE arithmetic).
    D = ((D + D.T) * 0.5).tocsr()
    D.sort_indices()
    return D
