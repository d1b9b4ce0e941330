"""Pair search in a 2D periodic (Lees-Edwards / LAMMPS triclinic) box.

All functions here return each unordered pair once, as index arrays ``i < j``
sorted lexicographically, together with the **minimum-image separation vector**

.. math::  \\mathbf{dr}_{ij} = \\mathbf{r}_i - \\mathbf{r}_j

(from ``j`` to ``i``; this is the ``r_kl = r_k - r_l`` of method.md with
``k = i``, ``l = j``, and the LAMMPS ``delx = x[i] - x[j]`` convention).

Algorithm
---------
Positions are mapped to fractional coordinates ``s = H^-1 r`` (``H`` the cell
matrix of :class:`jampy.geometry.box.Box`), wrapped into ``[0, 1)`` and scaled by
``(lx, ly)``. In these *unsheared* coordinates ``u = diag(lx, ly) s`` the
periodic images form a rectangular lattice, so :class:`scipy.spatial.cKDTree`
with ``boxsize=(lx, ly)`` finds the candidates. Cartesian separations are
``dr = M du`` with ``M = [[1, gamma], [0, 1]]`` (``gamma = xy / ly``), hence
``|du| <= |dr| / sigma_min(M)``; querying with the cutoff divided by the
smallest singular value of ``M`` gives a superset of the wanted pairs. The
exact minimum-image vectors are then computed with
:meth:`jampy.geometry.box.Box.minimum_image` and filtered with the true cutoff.

The minimum image is unique, and :meth:`Box.minimum_image` finds it, whenever
the cutoff is below half the smallest perpendicular width of the cell
(``ly`` and ``lx ly / sqrt(ly^2 + xy^2)``); :func:`pairs` checks this.

Units: lengths in units of the small-particle diameter (as everywhere in
jampy).

References
----------
A. W. Lees and S. F. Edwards, J. Phys. C 5, 1921 (1972).
M. P. Allen and D. J. Tildesley, *Computer Simulation of Liquids*, 2nd ed.
(OUP, 2017), sections 1.6 and 5.3 (periodic boundaries, neighbour lists).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Union

import numpy as np
from scipy.spatial import cKDTree

from jampy.geometry.box import Box

__all__ = ["contacts", "min_width", "pairs", "shear_singular_min"]

CutoffLike = Union[float, Callable[[np.ndarray, np.ndarray], np.ndarray]]


def contact_distance(diam_i, diam_j):
    """Contact distance ``s_ij = (s_i + s_j) / 2`` of two disks (length units)."""
    return 0.5 * (np.asarray(diam_i, dtype=float) + np.asarray(diam_j, dtype=float))


def shear_singular_min(box: Box) -> float:
    """Smallest singular value of the shear matrix ``[[1, gamma], [0, 1]]``.

    Parameters
    ----------
    box : Box
        The periodic box; ``gamma = box.xy / box.ly``.

    Returns
    -------
    float
        ``sigma_min = sqrt(1 + g^2/2 - |g| sqrt(1 + g^2/4))`` (dimensionless,
        1 for an unsheared box, decreasing with ``|gamma|``).
    """
    g = box.xy / box.ly
    # Eigenvalues of M^T M are 1 + g^2/2 +- |g| sqrt(1 + g^2/4); the product is
    # 1, so compute the small one as the reciprocal of the large one (stable).
    big = 1.0 + 0.5 * g * g + abs(g) * np.sqrt(1.0 + 0.25 * g * g)
    return float(1.0 / np.sqrt(big))


def min_width(box: Box) -> float:
    """Smallest perpendicular width of the (possibly tilted) cell.

    Parameters
    ----------
    box : Box

    Returns
    -------
    float
        ``min(ly, lx ly / sqrt(ly^2 + xy^2))`` (length units). Every lattice
        vector of the periodic images is at least this long.
    """
    return float(min(box.ly, box.lx * box.ly / np.hypot(box.ly, box.xy)))


def _unsheared(positions: np.ndarray, box: Box) -> np.ndarray:
    """Positions in the unsheared frame ``u = diag(lx, ly) (s mod 1)``, in ``[0, L)``."""
    s = box.to_fractional(positions)
    s -= np.floor(s)
    u = s * np.array([box.lx, box.ly])
    # s - floor(s) may round to exactly 1.0 for tiny negative s; cKDTree needs [0, L).
    L = np.array([box.lx, box.ly])
    u[u >= L] = 0.0
    u[u < 0.0] = 0.0
    return u


def _search_radius(box: Box, cutoff: CutoffLike, rmax: float | None) -> float:
    """The search radius of :func:`pairs` (length units), checked to be positive and below half the smallest cell width."""
    if callable(cutoff):
        if rmax is None:
            raise ValueError("a callable cutoff needs rmax, an upper bound of its values")
        rsearch = float(rmax)
    else:
        rsearch = float(cutoff)
    if not rsearch > 0:
        raise ValueError(f"cutoff must be positive, got {rsearch}")
    w = min_width(box)
    if not rsearch < 0.5 * w:
        raise ValueError(
            f"cutoff {rsearch} must be below half the smallest cell width ({0.5 * w}); "
            "the minimum image is not unique otherwise"
        )
    return rsearch


def pairs(
    positions: np.ndarray,
    box: Box,
    cutoff: CutoffLike,
    *,
    rmax: float | None = None,
):
    """All pairs closer than a cutoff, with Lees-Edwards minimum-image vectors.

    Parameters
    ----------
    positions : (N, 2) array_like of float
        Cartesian positions (length units). Need not be wrapped into the box.
    box : Box
        Periodic box (LAMMPS triclinic convention, tilt ``xy``).
    cutoff : float or callable
        Either a scalar cutoff (length units), or a callable
        ``cutoff(i, j) -> (M,) array`` giving a per-pair cutoff for candidate
        index arrays ``i < j`` (e.g. a contact distance by pair type). A
        callable needs ``rmax``, an upper bound of its values.
    rmax : float, optional
        Search radius used with a callable ``cutoff``; ignored otherwise.

    Returns
    -------
    i, j : (M,) ndarray of intp
        Pair indices with ``i < j``, sorted lexicographically by ``(i, j)``.
    dr : (M, 2) ndarray of float
        Minimum-image separation ``r_i - r_j`` (length units).

    Raises
    ------
    ValueError
        If the search radius is not below half the smallest cell width (the
        minimum image would not be unique, and pairs could be missed).

    Notes
    -----
    The selection is strict: a pair is returned iff ``|dr| < cutoff``.
    Cost: one tree build and one fixed-radius query, O(N) at fixed density.
    """
    x = np.asarray(positions, dtype=float)
    if x.ndim != 2 or x.shape[1] != 2:
        raise ValueError(f"positions must have shape (N, 2), got {x.shape}")
    rsearch = _search_radius(box, cutoff, rmax)
    n = len(x)
    empty = (np.empty(0, np.intp), np.empty(0, np.intp), np.empty((0, 2)))
    if n < 2:
        return empty

    u = _unsheared(x, box)
    tree = cKDTree(u, boxsize=(box.lx, box.ly))
    # Enlarge for the shear map, plus a relative safety margin for round-off
    # in the fractional mapping (it only adds candidates, filtered below).
    r_query = rsearch / shear_singular_min(box) * (1.0 + 1e-9)
    ij = tree.query_pairs(r_query, output_type="ndarray")
    if ij.size == 0:
        return empty
    ij = np.sort(ij, axis=1)  # i < j
    i = ij[:, 0].astype(np.intp)
    j = ij[:, 1].astype(np.intp)

    dr = box.minimum_image(x[i] - x[j])
    r2 = np.einsum("ij,ij->i", dr, dr)
    if callable(cutoff):
        c = np.asarray(cutoff(i, j), dtype=float)
        if np.any(c > rsearch):
            raise ValueError("callable cutoff returned values above rmax")
        sel = r2 < c * c
    else:
        sel = r2 < rsearch * rsearch
    i, j, dr = i[sel], j[sel], dr[sel]
    order = np.lexsort((j, i))
    return i[order], j[order], dr[order]


def contacts(positions: np.ndarray, diameters: np.ndarray, box: Box):
    """Overlapping pairs of disks (Hertzian contacts).

    Parameters
    ----------
    positions : (N, 2) array_like of float
        Cartesian positions (length units).
    diameters : (N,) array_like of float
        Disk diameters (length units).
    box : Box
        Periodic box.

    Returns
    -------
    i, j : (M,) ndarray of intp
        Pair indices, ``i < j``, lexicographically sorted.
    dr : (M, 2) ndarray
        Minimum-image separation ``r_i - r_j``.
    r : (M,) ndarray
        ``|dr|``.
    s : (M,) ndarray
        Contact distance ``s_ij = (d_i + d_j) / 2``; every returned pair has
        ``r < s`` (strict, the support of the Hertzian potential, and the
        LAMMPS ``rsq < cutsq`` test).
    """
    d = np.asarray(diameters, dtype=float)
    x = np.asarray(positions, dtype=float)
    if d.shape != (len(x),):
        raise ValueError(f"diameters must have shape ({len(x)},), got {d.shape}")
    if len(x) < 2:
        e = np.empty(0)
        return np.empty(0, np.intp), np.empty(0, np.intp), np.empty((0, 2)), e, e
    rmax = float(d.max())  # max_ij s_ij = max diameter
    i, j, dr = pairs(x, box, lambda a, b: contact_distance(d[a], d[b]), rmax=rmax)
    r = np.sqrt(np.einsum("ij,ij->i", dr, dr))
    s = contact_distance(d[i], d[j])
    return i, j, dr, r, s
