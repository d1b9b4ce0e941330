"""Hertzian pair potential of soft disks.

``U(r) = eps (1 - r/s)^(5/2)`` for ``r < s`` and 0 otherwise, with
``s = (s_i + s_j) / 2`` the contact distance (method.md section 1; note there is
no 2/5 prefactor). Energies in units of ``eps``, lengths in units of the small
diameter.

References
----------
K. L. Johnson, *Contact Mechanics* (1985); D. J. Durian, PRL 75, 4780 (1995).
"""

from __future__ import annotations

import numpy as np

from jampy.geometry.neighbors import contact_distance  # noqa: F401  (s_ij, re-exported with the potential)

EXPONENT = 2.5


def _overlap(r, s):
    r = np.asarray(r, dtype=float)
    s = np.asarray(s, dtype=float)
    return np.where(r < s, 1.0 - r / s, 0.0), s


def energy(r, s, eps=1.0):
    """Pair energy ``eps (1 - r/s)^(5/2)`` (0 beyond contact)."""
    x, s = _overlap(r, s)
    return eps * x**2.5


def denergy(r, s, eps=1.0):
    """First radial derivative ``dU/dr = -(5/2) eps/s (1 - r/s)^(3/2)``."""
    x, s = _overlap(r, s)
    return -2.5 * eps / s * x**1.5


def d2energy(r, s, eps=1.0):
    """Second radial derivative ``d2U/dr2 = (15/4) eps/s^2 (1 - r/s)^(1/2)``."""
    x, s = _overlap(r, s)
    return 3.75 * eps / s**2 * np.sqrt(x)


def force(r, s, eps=1.0):
    """Radial force magnitude ``-dU/dr`` (positive: repulsive)."""
    return -denergy(r, s, eps)
