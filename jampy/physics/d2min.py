"""Falk-Langer non-affine displacement D2min between two frames.

For particle ``i`` with neighbours ``j`` (``|r_ji| < cutoff`` in the
*reference* frame, method.md section 4),

.. math::

    D^2_{\\min,i} = \\min_J \\frac{1}{n_i} \\sum_j
        \\left| \\mathbf r_{ji}(t+1) - J\\, \\mathbf r_{ji}(t) \\right|^2 ,

with ``r_ji = r_j - r_i`` and ``n_i`` the neighbour count (the paper divides
by it; Falk and Langer's original sums). The minimiser is ``J = X Y^-1`` with
``X = sum r_ji(t+1) r_ji(t)^T`` and ``Y = sum r_ji(t) r_ji(t)^T``. The value
is evaluated as the explicit sum of squared residuals (not as
``tr(Z - X Y^-1 X^T)``, which cancels catastrophically for nearly affine
motion), so a purely affine map gives zero to round-off. Units: length^2.

Periodic images
---------------
Each reference vector is the minimum image in the reference box. The
current vector must be the *same* periodic image of ``j``, moved to the
current frame: with fractional coordinates ``s = H^-1 r`` of each frame, a
particle's wrap count between frames is ``k_i = rint(s_i(t+1) - s_i(t))``
(valid when each particle moves less than half a cell, in fractional units,
between the frames; an affine shear does not change ``s`` at all, so this
holds for any strain increment), the lattice image of the pair in the
reference frame is the integer vector ``m_ij`` with
``r_i(t) - r_j(t) = H(t) (s_i(t) - s_j(t) - m_ij)``, and the current vector is
``H(t+1) (s_i(t+1) - k_i - s_j(t+1) + k_j - m_ij)``. For an affine map of the
box (``H(t+1) = F H(t)``) this is exactly ``F`` times the reference vector,
for every pair, including pairs across the tilted Lees-Edwards boundary and
for strain increments large enough that the minimum image in the current box
would be a different image. For small steps it equals the minimum image of
``r_i(t+1) - r_j(t+1)`` in the current box.

Vectors here are computed as ``r_i - r_j = -r_ji``; D2min, ``X`` and ``Y`` are
even in the sign, so nothing depends on it.

References
----------
M. L. Falk and J. S. Langer, Phys. Rev. E 57, 7192 (1998).
LAMMPS ``fix nonaffine/displacement`` (EXTRA-FIX), style ``d2min``: it
selects neighbours in the *current* frame, divides by the neighbour count and
reports ``sqrt(D2min)`` (use ``neighbor_frame="current"`` here to match it).
"""

from __future__ import annotations

import numpy as np

from jampy.geometry.box import Box
from jampy.geometry.neighbors import pairs

__all__ = ["SINGULAR_RTOL", "d2min"]

#: A particle's Y is treated as singular (neighbour vectors collinear or fewer
#: than two neighbours) when det(Y) <= SINGULAR_RTOL * (tr Y)^2 / 4. Because
#: det / (tr/2)^2 = 4 l1 l2 / (l1 + l2)^2 for the eigenvalues l1 >= l2 of Y,
#: this flags ratios l2/l1 below ~SINGULAR_RTOL / 4.
SINGULAR_RTOL = 1e-10


def _consistent_vectors(ref_positions, positions, ref_box, box, i, j, dr_known, known_frame):
    """Vector of the same periodic image in the other frame (see module docs)."""
    s0 = ref_box.to_fractional(ref_positions)
    s1 = box.to_fractional(positions)
    s1 = s1 - np.rint(s1 - s0)  # unwrap each particle's wrap count
    ds0 = s0[i] - s0[j]
    ds1 = s1[i] - s1[j]
    if known_frame == "reference":
        m = np.rint(ds0 - ref_box.to_fractional(dr_known))
        return box.to_cartesian(ds1 - m)
    m = np.rint(ds1 - box.to_fractional(dr_known))
    return ref_box.to_cartesian(ds0 - m)


def _pair_vectors(x0, x1, ref_box, box, cutoff, neighbor_frame):
    """Neighbour pairs ``i < j`` selected in ``neighbor_frame`` and their vectors ``d0`` (reference), ``d1`` (current)."""
    if neighbor_frame == "reference":
        i, j, d0 = pairs(x0, ref_box, cutoff)
        d1 = _consistent_vectors(x0, x1, ref_box, box, i, j, d0, "reference")
    elif neighbor_frame == "current":
        i, j, d1 = pairs(x1, box, cutoff)
        d0 = _consistent_vectors(x0, x1, ref_box, box, i, j, d1, "current")
    else:
        raise ValueError(f"neighbor_frame must be 'reference' or 'current', got {neighbor_frame!r}")
    return i, j, d0, d1


def _best_fit_deformation(i, j, d0, d1, n):
    """Neighbour counts, the mask of determined fits and ``J = X Y^-1`` per particle (NaN where ``Y`` is singular).

    ``X = sum_j d1_j d0_j^T`` and ``Y = sum_j d0_j d0_j^T`` over the neighbours
    of each particle (both ends of every pair), with closed-form 2x2 inverses.
    """
    def acc(w):
        return np.bincount(i, w, minlength=n) + np.bincount(j, w, minlength=n)

    counts = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    X00, X01 = acc(d1[:, 0] * d0[:, 0]), acc(d1[:, 0] * d0[:, 1])
    X10, X11 = acc(d1[:, 1] * d0[:, 0]), acc(d1[:, 1] * d0[:, 1])
    Y00, Y01, Y11 = acc(d0[:, 0] ** 2), acc(d0[:, 0] * d0[:, 1]), acc(d0[:, 1] ** 2)
    det = Y00 * Y11 - Y01 * Y01
    tr = Y00 + Y11
    ok = det > SINGULAR_RTOL * 0.25 * tr * tr
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(ok, 1.0 / det, np.nan)
    # J = X Y^-1, Y^-1 = [[Y11, -Y01], [-Y01, Y00]] / det
    J = np.empty((n, 2, 2))
    J[:, 0, 0] = (X00 * Y11 - X01 * Y01) * inv
    J[:, 0, 1] = (X01 * Y00 - X00 * Y01) * inv
    J[:, 1, 0] = (X10 * Y11 - X11 * Y01) * inv
    J[:, 1, 1] = (X11 * Y00 - X10 * Y01) * inv
    return counts, ok, J


def d2min(
    ref_positions,
    positions,
    ref_box: Box,
    box: Box,
    cutoff: float = 2.0,
    *,
    neighbor_frame: str = "reference",
    return_counts: bool = False,
    return_J: bool = False,
):
    """Per-particle D2min between a reference and a current frame.

    Parameters
    ----------
    ref_positions : (N, 2) array_like
        Positions at ``t`` (length units), wrapped or not.
    positions : (N, 2) array_like
        Positions at ``t+1``, same particle order.
    ref_box, box : Box
        Boxes of the two frames (tilt may differ: Lees-Edwards shear).
    cutoff : float, optional
        Neighbour cutoff (length units), strict ``|r_ji| < cutoff``;
        default 2.0 (method.md section 4).
    neighbor_frame : {"reference", "current"}, optional
        Frame in which neighbours are selected. ``"reference"`` (default) is
        the method's definition; ``"current"`` reproduces LAMMPS
        ``fix nonaffine/displacement ... d2min custom``.
    return_counts : bool, optional
        Also return the neighbour count ``n_i`` (int array).
    return_J : bool, optional
        Also return the best-fit local deformation tensors ``J`` (N, 2, 2);
        NaN where undefined.

    Returns
    -------
    d2 : (N,) ndarray
        D2min (length^2), the mean over neighbours of the squared residual.
        NaN for particles with fewer than two non-collinear neighbours
        (``Y`` singular, see :data:`SINGULAR_RTOL`), where ``J`` is not
        determined.
    counts : (N,) ndarray of int, optional
    J : (N, 2, 2) ndarray, optional

    Notes
    -----
    The formula and the periodic images: module docstring (Falk and Langer
    1998). Fully vectorised over pairs (each found once by
    :func:`jampy.geometry.neighbors.pairs`; both ends accumulate via ``bincount``)
    with closed-form batched 2x2 inverses.
    """
    x0 = np.asarray(ref_positions, dtype=float)
    x1 = np.asarray(positions, dtype=float)
    if x0.shape != x1.shape or x0.ndim != 2 or x0.shape[1] != 2:
        raise ValueError(f"position arrays must both be (N, 2), got {x0.shape}, {x1.shape}")
    n = len(x0)
    i, j, d0, d1 = _pair_vectors(x0, x1, ref_box, box, cutoff, neighbor_frame)
    counts, ok, J = _best_fit_deformation(i, j, d0, d1, n)

    def residual2(Jp):
        e = d1 - np.einsum("pab,pb->pa", Jp, d0)
        return np.einsum("pa,pa->p", e, e)

    ssum = np.bincount(i, residual2(J[i]), minlength=n) + np.bincount(j, residual2(J[j]), minlength=n)
    with np.errstate(divide="ignore", invalid="ignore"):
        d2 = np.where(ok, ssum / counts, np.nan)
    out = [d2]
    if return_counts:
        out.append(counts)
    if return_J:
        out.append(J)
    return out[0] if len(out) == 1 else tuple(out)
