"""Two-dimensional periodic box in LAMMPS' triclinic convention.

A LAMMPS 2D triclinic box has edge vectors ``a = (lx, 0)`` and ``b = (xy, ly)``;
the tilt ``xy`` (length units) realises Lees-Edwards simple shear with strain
``gamma = xy / ly``. Positions are Cartesian; the fractional coordinates are
``s = H^-1 (r - origin)`` with ``H = [[lx, xy], [0, ly]]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Box:
    """Periodic 2D box with tilt.

    Parameters
    ----------
    lx, ly : float
        Edge lengths along x and y (length units, here the small diameter).
    xy : float, optional
        Tilt factor in length units (LAMMPS ``xy``); simple-shear strain is
        ``xy / ly``.
    """

    lx: float
    ly: float
    xy: float = 0.0

    def __post_init__(self):
        if not (self.lx > 0 and self.ly > 0):
            raise ValueError(f"Box edge lengths must be positive, got lx={self.lx}, ly={self.ly}")

    @property
    def h(self) -> np.ndarray:
        """Cell matrix with the edge vectors as columns, ``[[lx, xy], [0, ly]]``."""
        return np.array([[self.lx, self.xy], [0.0, self.ly]])

    @property
    def area(self) -> float:
        """Box area ``lx * ly`` (the tilt does not change it)."""
        return self.lx * self.ly

    @property
    def strain(self) -> float:
        """Simple-shear strain ``gamma = xy / ly``."""
        return self.xy / self.ly

    def to_fractional(self, r: np.ndarray) -> np.ndarray:
        """Fractional coordinates ``s = H^-1 r`` (rows are vectors)."""
        r = np.asarray(r, dtype=float)
        s = np.empty_like(r)
        s[..., 1] = r[..., 1] / self.ly
        s[..., 0] = (r[..., 0] - self.xy * s[..., 1]) / self.lx
        return s

    def to_cartesian(self, s: np.ndarray) -> np.ndarray:
        """Cartesian vectors ``r = H s`` (rows are vectors)."""
        s = np.asarray(s, dtype=float)
        r = np.empty_like(s)
        r[..., 0] = self.lx * s[..., 0] + self.xy * s[..., 1]
        r[..., 1] = self.ly * s[..., 1]
        return r

    def wrap(self, r: np.ndarray) -> np.ndarray:
        """Map positions into the primary cell (fractional coordinates in [0, 1))."""
        s = self.to_fractional(r)
        s -= np.floor(s)
        return self.to_cartesian(s)

    def minimum_image(self, dr: np.ndarray) -> np.ndarray:
        """Minimum-image displacement vectors.

        Rounds the fractional components to the nearest integer, y first, as
        LAMMPS does for a tilted box. This is the true minimum image whenever
        ``|xy| <= lx / 2`` and the vectors are shorter than half the smallest
        box width, which holds for every pair inside the interaction range in
        the systems jampy builds.
        """
        d = np.array(dr, dtype=float, copy=True)
        ny = np.rint(d[..., 1] / self.ly)
        d[..., 1] -= ny * self.ly
        d[..., 0] -= ny * self.xy
        d[..., 0] -= np.rint(d[..., 0] / self.lx) * self.lx
        return d

    def sheared(self, dgamma: float) -> Box:
        """The box after raising the strain by ``dgamma`` (tilt += dgamma * ly)."""
        return Box(self.lx, self.ly, self.xy + dgamma * self.ly)
