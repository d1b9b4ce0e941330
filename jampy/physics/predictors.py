"""Per-particle structural and mechanical predictors of rearrangement, and their registry.

The league table of predictors (:mod:`jampy.pipeline.league`) compares these
with average controllability ``c_i(T)`` on the same frames.
Every function takes one frame (positions, diameters, box; the spectrum where it
needs one) and returns one value per particle, in the atom order of the input.

:data:`REGISTRY` lists every predictor of the league table, in the table's order, with its
orientation, units and what it needs (:class:`Predictor`); the league table
(:mod:`jampy.pipeline.league`), the window loop of the per-system analysis
(:mod:`jampy.pipeline.system`, for the spectral ones), the window chunks and ``analysis.nc``
(:mod:`jampy.io`) all loop over it. Adding a predictor is one function and one entry
(CONTRIBUTING.md, "Adding a predictor").

Units: the simulation's (length = small diameter ``d``, energy ``eps``). The contact-based ones
take ``pairs=``, the output of :func:`jampy.geometry.neighbors.contacts`, to share one pair search.

References
----------
M. L. Manning and A. J. Liu, Phys. Rev. Lett. 107, 108302 (2011): soft spots,
participation in the lowest-frequency modes.
D. Richard et al., Phys. Rev. Materials 4, 113609 (2020): a comparison of
structural indicators of plasticity (local energy, stress, free volume, soft
modes, vibrality, learned softness).
A. P. Thompson, S. J. Plimpton, W. Mattson, J. Chem. Phys. 131, 154107 (2009):
the per-atom virial split of LAMMPS ``compute stress/atom`` followed here.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial import Voronoi

from jampy.geometry.box import Box
from jampy.geometry.neighbors import contacts
from jampy.physics import modes, potential
from jampy.physics.hessian import pair_forces
from jampy.physics.rattlers import contact_numbers

__all__ = ["REGISTRY", "Frame", "Predictor", "by_name", "contact_number", "free_area", "local_energy",
           "local_stress", "local_predictors", "names", "per_system", "soft_spot_participation", "spectral",
           "voronoi_areas"]


def local_energy(positions, diameters, box: Box, eps: float = 1.0, pairs=None) -> np.ndarray:
    """Per-particle potential energy: each pair's Hertzian energy split equally between its two disks.

    Returns
    -------
    (N,) ndarray
        Energy units; sums to the total energy (``jampy.physics.hessian.energy``), and equals
        LAMMPS ``compute pe/atom`` for a pair potential.
    """
    n = len(positions)
    i, j, _, r, s = contacts(positions, diameters, box) if pairs is None else pairs
    e = 0.5 * potential.energy(r, s, eps)
    return np.bincount(i, e, minlength=n) + np.bincount(j, e, minlength=n)


def local_stress(positions, diameters, box: Box, eps: float = 1.0, pairs=None) -> dict:
    """Per-particle virial pressure and shear stress (stress x area, LAMMPS' ``stress/atom`` split).

    With ``W_i = (1/2) sum_j r_ij (x) f_ij`` (each pair's virial split equally, ``r_ij = r_i - r_j``,
    ``f_ij`` the force on ``i`` due to ``j``):

    * ``pressure_i = tr(W_i) / 2`` (> 0 for a compressed particle),
    * ``shear_stress_i = -W_i,xy`` (the sign of ``sigma_xy = -W_xy / A`` of
      :func:`jampy.physics.hessian.virial_stress`).

    Summed over particles and divided by the box area they give the global pressure and
    ``sigma_xy``. They are LAMMPS' ``compute stress/atom`` components up to its sign
    convention (``-(s_xx + s_yy)/2`` and ``s_xy``).

    Returns
    -------
    dict
        ``pressure``, ``shear_stress``: (N,) arrays, energy units (stress x area).
    """
    n = len(positions)
    i, j, dr, r, s = contacts(positions, diameters, box) if pairs is None else pairs
    f = pair_forces(dr, r, s, eps)
    w_tr = 0.5 * np.einsum("ij,ij->i", dr, f)      # pair's tr(W), split below
    w_xy = 0.5 * 0.5 * (dr[:, 0] * f[:, 1] + dr[:, 1] * f[:, 0])  # symmetric for central forces
    tr = np.bincount(i, w_tr, minlength=n) + np.bincount(j, w_tr, minlength=n)
    xy = np.bincount(i, w_xy, minlength=n) + np.bincount(j, w_xy, minlength=n)
    return {"pressure": 0.5 * tr, "shear_stress": -xy}


def contact_number(positions, diameters, box: Box, pairs=None) -> np.ndarray:
    """Number of overlapping neighbours of each disk (strict ``r < s``; rattlers included)."""
    i, j, *_ = contacts(positions, diameters, box) if pairs is None else pairs
    return contact_numbers(i, j, len(positions)).astype(float)


#: periodic images within this distance (length) of the cell are tessellated with the particles; a
#: cell of a jammed packing reaches ~1 d from its centre, so its neighbours are all within ~2 d
VORONOI_MARGIN = 4.0


def voronoi_areas(positions, box: Box, margin: float = VORONOI_MARGIN) -> np.ndarray:
    """Area of each particle's Voronoi cell in the periodic (sheared) box.

    The wrapped positions and their periodic images (shifts ``n a + m b``, cell vectors
    ``a = (lx, 0)``, ``b = (xy, ly)``) within ``margin`` of the cell are tessellated with
    :class:`scipy.spatial.Voronoi`; the cells of the central copies tile the box. The areas are
    checked to sum to ``lx * ly`` (relative 1e-9); if they do not (a cell reaching past the
    margin, as in a dilute gas), all eight neighbouring images are used instead.

    Returns
    -------
    (N,) ndarray
        Length^2. NaN for a cell that is unbounded even in the full 3x3 tiling.
    """
    from jampy.geometry.neighbors import min_width

    x = box.wrap(np.asarray(positions, dtype=float))
    n = len(x)
    frac = box.to_fractional(x)
    m = margin / min_width(box)
    out = _voronoi_central(x, frac, box, m)
    if not (np.isfinite(out).all() and abs(out.sum() - box.area) <= 1e-9 * box.area) and m < 1:
        out = _voronoi_central(x, frac, box, 1.0)
    return out[:n]


def _voronoi_central(x, frac, box: Box, m: float) -> np.ndarray:
    n = len(x)
    a = np.array([box.lx, 0.0])
    b = np.array([box.xy, box.ly])
    pts = [x]
    for p in (-1, 0, 1):
        for q in (-1, 0, 1):
            if (p, q) == (0, 0):
                continue
            f = frac + [p, q]
            keep = (f[:, 0] > -m) & (f[:, 0] < 1 + m) & (f[:, 1] > -m) & (f[:, 1] < 1 + m)
            pts.append(x[keep] + p * a + q * b)
    allp = np.vstack(pts)
    vor = Voronoi(allp)
    # a cell's area is the sum over its ridges of the triangles (site, ridge end 1, ridge end 2)
    rp = np.asarray(vor.ridge_points)
    rv = np.asarray(vor.ridge_vertices)
    finite = (rv >= 0).all(axis=1)
    area = np.zeros(len(allp))
    open_cell = np.zeros(len(allp), dtype=bool)
    for side in (0, 1):
        open_cell[rp[~finite, side]] = True
        site = allp[rp[finite, side]]
        v1, v2 = vor.vertices[rv[finite, 0]] - site, vor.vertices[rv[finite, 1]] - site
        np.add.at(area, rp[finite, side], 0.5 * np.abs(v1[:, 0] * v2[:, 1] - v1[:, 1] * v2[:, 0]))
    out = area[:n]
    out[open_cell[:n]] = np.nan
    return out


def free_area(positions, diameters, box: Box, per_species: bool = False) -> np.ndarray:
    """Voronoi cell area minus the disk's own area, ``A_i - pi d_i^2 / 4`` (length^2; < 0 when squeezed).

    The plain Voronoi construction splits every pair at its midpoint, whatever the diameters, so in a
    bidisperse packing small disks get systematically more free area than large ones (+0.3 against
    -0.2 d^2 in the tiny test packings). ``per_species=True`` standardises the free area within each
    species (zero mean, unit standard deviation per diameter; dimensionless), which removes that
    offset and leaves the local variation the indicator is meant to measure.
    """
    d = np.asarray(diameters, dtype=float)
    fa = voronoi_areas(positions, box) - np.pi * d**2 / 4.0
    if not per_species:
        return fa
    out = np.full_like(fa, np.nan)
    for size in np.unique(d):
        m = (d == size) & np.isfinite(fa)
        sd = fa[m].std()
        out[m] = (fa[m] - fa[m].mean()) / sd if sd > 0 else 0.0
    return out


def soft_spot_participation(omega2, evecs, kept, n: int, k: int) -> np.ndarray:
    """Participation of each particle in the ``k`` lowest non-trivial modes (Manning & Liu 2011).

    ``P_i = sum_{modes m among the k lowest} |e_i,m|^2``, the two translations left out.

    Parameters
    ----------
    omega2 : (M,) array_like
        Spectrum of the dynamical matrix of the ``kept`` particles.
    evecs : (2 len(kept), M) array_like
        Eigenvectors as columns.
    kept : (len(kept),) array of int
        Particle indices the spectrum belongs to (the non-rattlers).
    n : int
        Total number of particles.
    k : int
        Number of modes (fewer if the spectrum has fewer non-trivial modes).

    Returns
    -------
    (n,) ndarray
        Dimensionless, NaN for particles not in ``kept``; sums to ``min(k, M - 2)`` over
        the kept particles.
    """
    idx = modes.lowest_nontrivial_indices(omega2, evecs, k)
    out = np.full(n, np.nan)
    out[np.asarray(kept)] = modes.participation(np.asarray(evecs)[:, idx]).sum(axis=1)
    return out


# --------------------------------------------------------------------------- the registry


class Frame:
    """One frame as the spectrum-free predictors see it: positions (length), diameters (length), box.

    The contact search (:attr:`pairs`) and the per-particle virial (:attr:`stress`) are done once
    and shared by every predictor that uses them.
    """

    def __init__(self, positions, diameters, box: Box):
        self.positions, self.diameters, self.box = positions, diameters, box

    @functools.cached_property
    def pairs(self):
        """:func:`jampy.geometry.neighbors.contacts` of the frame."""
        return contacts(self.positions, self.diameters, self.box)

    @functools.cached_property
    def stress(self) -> dict:
        """:func:`local_stress` of the frame."""
        return local_stress(self.positions, self.diameters, self.box, pairs=self.pairs)


@dataclass(frozen=True)
class Predictor:
    """One per-particle predictor of rearrangement (an entry of :data:`REGISTRY`).

    Attributes
    ----------
    name : str
        Its name in ``league.nc``, ``league.csv`` and ``league_curves.csv``.
    orientation : int
        +1 if larger values predict rearrangement, -1 if smaller ones do; set a priori, never
        from the outcome (the league scores ``orientation * value``).
    description : str
        One line for the report's list of predictors (what it is, a reference).
    units : str
        Units of the raw value (``d``: small diameter, ``eps``: energy, ``m``: mass; ``1``: none).
    kind : str
        ``"local"``: computed from positions alone, ``compute(frame: Frame) -> (N,)``, per window
        snapshot by the rule ``league_system``; ``"spectral"``: needs the frame's spectrum,
        ``compute(spectrum, league) -> (N,)`` with ``spectrum`` the
        :class:`jampy.pipeline.frame.FrameAnalysis` of the frame and ``league`` the
        ``analysis.league`` settings, computed in the window loop of the per-system analysis and
        stored in ``analysis.nc`` (variable :attr:`variable`, dimensions dgamma, atom) and in the
        window chunks (key :attr:`chunk_key`); ``"learned"``: trained across systems by
        :func:`jampy.pipeline.league.league_table` (``compute`` None).
    compute : callable or None
        The per-particle values, raw (not oriented), NaN where undefined; rattlers are left out
        of the scores whatever their value.
    variable : str
        Spectral: the ``analysis.nc`` variable; default the name.
    long_name : str
        Spectral: the ``long_name`` of that variable; default the description.
    chunk_key : str
        Spectral: the key prefix in the window chunk files; default the variable.
    """

    name: str
    orientation: int
    description: str
    units: str
    kind: str
    compute: Callable | None = None
    variable: str = ""
    long_name: str = ""
    chunk_key: str = ""

    def __post_init__(self):
        if self.orientation not in (-1, 1) or self.kind not in ("local", "spectral", "learned"):
            raise ValueError(f"predictor {self.name}: orientation must be +1 or -1 and kind local, spectral or "
                             f"learned, not {self.orientation} and {self.kind!r}")
        if self.kind == "spectral":
            object.__setattr__(self, "variable", self.variable or self.name)
            object.__setattr__(self, "long_name", self.long_name or self.description)
            object.__setattr__(self, "chunk_key", self.chunk_key or self.variable)


def _vibrality(spectrum, league) -> np.ndarray:
    """The vibrality of :func:`jampy.pipeline.frame.analyse_frame` (computed with c_i(T))."""
    return spectrum.vibrality


def _soft_spots(spectrum, league) -> np.ndarray:
    """:func:`soft_spot_participation` in the ``analysis.league.soft_spot_modes`` lowest modes."""
    return soft_spot_participation(spectrum.omega2, spectrum.evecs, spectrum.kept, len(spectrum.rattlers),
                                   league.soft_spot_modes)


def _local_energy(frame: Frame) -> np.ndarray:
    """:func:`local_energy` (eps)."""
    return local_energy(frame.positions, frame.diameters, frame.box, pairs=frame.pairs)


def _pressure(frame: Frame) -> np.ndarray:
    """Per-particle virial pressure of :func:`local_stress` (eps, stress x area)."""
    return frame.stress["pressure"]


def _shear_stress(frame: Frame) -> np.ndarray:
    """Per-particle virial shear stress of :func:`local_stress` (eps, stress x area)."""
    return frame.stress["shear_stress"]


def _contact_number(frame: Frame) -> np.ndarray:
    """:func:`contact_number` (rattlers included)."""
    return contact_number(frame.positions, frame.diameters, frame.box, pairs=frame.pairs)


def _free_area(frame: Frame) -> np.ndarray:
    """:func:`free_area` standardised within each species (dimensionless)."""
    return free_area(frame.positions, frame.diameters, frame.box, per_species=True)


#: every predictor of the league table, in its order (league.nc's predictor dimension: the
#: local and spectral ones, in this order; league.csv: c_i(T) first, then all of these)
REGISTRY = (
    Predictor("vibrality", +1, "vibrality v_i = sum_k |e_i,k|^2 / omega_k^2 (Tong & Xu 2014)", "m d^2/eps",
              "spectral", _vibrality, long_name="vibrality v_i; NaN for rattlers"),
    Predictor("soft_spots", +1, "participation in the analysis.league.soft_spot_modes lowest modes (Manning & Liu "
              "2011)", "1", "spectral", _soft_spots, variable="soft_spot", chunk_key="soft",
              long_name="participation in the analysis.league.soft_spot_modes lowest non-trivial modes; NaN for "
                        "rattlers"),
    Predictor("local_energy", +1, "per-particle Hertzian energy (half of each contact's energy)", "eps", "local",
              _local_energy),
    Predictor("pressure", -1, "per-particle virial pressure, low = weakly held", "eps", "local", _pressure),
    Predictor("shear_stress", +1, "per-particle virial shear stress sigma_xy (the loading direction)", "eps",
              "local", _shear_stress),
    Predictor("contact_number", -1, "number of contacts, few = under-constrained", "1", "local", _contact_number),
    Predictor("free_area", +1, "Voronoi cell area minus the disk area, standardised within each species (a plain "
              "Voronoi cell favours small disks)", "1", "local", _free_area),
    Predictor("softness", +1, "learned softness: logistic regression on radial structure functions (Cubuk et al. "
              "2015), trained on the other half of the systems", "1", "learned"),
)


# The functions below read REGISTRY when called, never at import, so that every consumer (the league, the
# per-system analysis, the report) sees one registry, also one a test extends.


def by_name(name: str) -> Predictor:
    """The :data:`REGISTRY` entry called ``name``."""
    return {p.name: p for p in REGISTRY}[name]


def names(predictors=None) -> tuple:
    """The names of ``predictors`` (default: all of :data:`REGISTRY`), in order."""
    return tuple(p.name for p in (REGISTRY if predictors is None else predictors))


def spectral() -> tuple:
    """The spectral predictors of :data:`REGISTRY`, in order."""
    return tuple(p for p in REGISTRY if p.kind == "spectral")


def per_system() -> tuple:
    """The predictors scored per system (``league.nc``'s predictor dimension): spectral and local, in order."""
    return tuple(p for p in REGISTRY if p.kind != "learned")


def local_predictors(positions, diameters, box: Box) -> dict:
    """name -> raw values of every local predictor of :data:`REGISTRY` on one frame (one contact search)."""
    frame = Frame(positions, diameters, box)
    return {p.name: p.compute(frame) for p in REGISTRY if p.kind == "local"}
