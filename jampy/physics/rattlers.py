"""Rattler identification by iterative contact counting.

A rattler is a particle with fewer than ``min_contacts`` contacts (``d + 1 = 3``
in 2D for frictionless disks, method.md section 4). Removing a rattler lowers
the contact number of its neighbours, which can make them rattlers too, so the
removal is repeated until no particle is left under-coordinated.

The result is the set of particles outside the ``min_contacts``-*core* of the
contact graph (the largest subgraph in which every vertex has degree
``>= min_contacts``). The core is unique, so the answer does not depend on the
order of removal: removing all under-coordinated particles at once per sweep
(as here and in LAMMPS ``compute rattlers/atom``) and removing them one at a
time give the same final set, given enough sweeps.

A contact is an overlapping pair, ``r_ij < s_ij = (d_i + d_j)/2`` (strict),
see :func:`jampy.geometry.neighbors.contacts`.

References
----------
C. S. O'Hern, L. E. Silbert, A. J. Liu, S. R. Nagel, Phys. Rev. E 68, 011306
(2003) (rattlers in jammed packings).
LAMMPS ``compute rattlers/atom`` (EXTRA-COMPUTE package), the same iteration
with a cap ``ntries`` on the number of sweeps.
"""

from __future__ import annotations

import numpy as np

from jampy.geometry.box import Box
from jampy.geometry.neighbors import contacts

__all__ = ["contact_numbers", "find_rattlers", "rattlers_from_pairs"]


def contact_numbers(i, j, n: int, alive=None) -> np.ndarray:
    """Contact number of every particle from a pair list.

    Parameters
    ----------
    i, j : (M,) int arrays
        Contact pairs (each once).
    n : int
        Number of particles.
    alive : (n,) bool array, optional
        If given, only contacts between two alive particles count.

    Returns
    -------
    (n,) ndarray of int
    """
    i = np.asarray(i, dtype=np.intp)
    j = np.asarray(j, dtype=np.intp)
    if alive is not None:
        sel = alive[i] & alive[j]
        i, j = i[sel], j[sel]
    return np.bincount(i, minlength=n) + np.bincount(j, minlength=n)


def rattlers_from_pairs(i, j, n: int, min_contacts: int = 3, max_iter=None, return_info=False):
    """Iterative rattler removal on a given contact graph.

    Parameters
    ----------
    i, j : (M,) int arrays
        Contact pairs, each unordered pair once.
    n : int
        Number of particles.
    min_contacts : int, optional
        A particle with fewer contacts than this (among the not yet removed
        particles) is a rattler. Default 3 (``d + 1`` in 2D).
    max_iter : int, optional
        Maximum number of removal sweeps (LAMMPS' ``ntries``). ``None``
        (default) iterates until nothing changes, which takes at most
        ``n + 1`` sweeps.
    return_info : bool, optional
        Also return a dict with ``sweeps`` (removal sweeps that flagged new
        rattlers), ``converged`` (bool) and ``contacts`` (final contact
        numbers among non-rattlers; 0 for rattlers).

    Returns
    -------
    rattler : (n,) ndarray of bool
        True for rattlers.
    info : dict, optional
    """
    i = np.asarray(i, dtype=np.intp)
    j = np.asarray(j, dtype=np.intp)
    alive = np.ones(n, dtype=bool)
    limit = n + 1 if max_iter is None else int(max_iter)
    sweeps = 0
    converged = False
    while True:
        z = contact_numbers(i, j, n, alive)
        new = alive & (z < min_contacts)
        if not new.any():
            converged = True
            break
        if sweeps >= limit:
            break
        alive &= ~new
        sweeps += 1
        # keep only contacts among survivors (cheaper later sweeps)
        sel = alive[i] & alive[j]
        i, j = i[sel], j[sel]
    rattler = ~alive
    if return_info:
        z = contact_numbers(i, j, n, alive)
        z[rattler] = 0
        return rattler, {"sweeps": sweeps, "converged": converged, "contacts": z}
    return rattler


def find_rattlers(
    positions,
    diameters,
    box: Box,
    min_contacts: int = 3,
    max_iter=None,
    return_info=False,
):
    """Boolean rattler mask of a packing (True = rattler).

    Parameters
    ----------
    positions : (N, 2) array_like
        Cartesian positions (length units).
    diameters : (N,) array_like
        Diameters (length units).
    box : Box
        Periodic (Lees-Edwards) box.
    min_contacts : int, optional
        Minimum number of contacts of a non-rattler (default 3 = d + 1).
    max_iter : int, optional
        Cap on removal sweeps (``None``: until converged). With
        ``max_iter = k`` the result equals LAMMPS ``compute rattlers/atom``
        with ``ntries = k``.
    return_info : bool, optional
        See :func:`rattlers_from_pairs`.

    Returns
    -------
    (N,) ndarray of bool, and optionally an info dict.

    Notes
    -----
    Contacts are ``r_ij < s_ij``. A contact of vanishing overlap (as a
    rattler resting on a neighbour with zero force) counts as a contact; in
    a well-minimised packing such contacts carry no force and no stiffness
    worth mentioning, and the particles involved are usually rattlers anyway.
    """
    x = np.asarray(positions, dtype=float)
    i, j, _, _, _ = contacts(x, diameters, box)
    return rattlers_from_pairs(i, j, len(x), min_contacts, max_iter, return_info)
