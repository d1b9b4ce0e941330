"""The gradient flow of the Hertzian energy, and the basin test it gives: is a configuration a minimum?

A minimiser's force criterion cannot tell a minimum from a point on the slow way down past an
instability: after a saddle-node bifurcation (the AQS step through a plastic event) the force is small in
a wide region around the vanished minimum, whatever the lowest eigenvalue there, and FIRE's force
tolerance may be met there (docs/results/reproduction.md, "Frames that are not minima"). The gradient flow
``dx/ds = F(x)`` defines the basin of attraction of each minimum: it crosses no barrier. Integrated by
explicit Euler at a fixed step below ``2 / lambda_max`` (no inertia, no line search, so a step of the
integrator crosses no barrier the flow does not), it either stops at a minimum close to the start or falls
by a rearrangement's energy: the start was past an instability.

The forces use a fixed pair list with a skin (Verlet list), rebuilt from the tree search of
:func:`jampy.geometry.neighbors.pairs` once a particle has moved half the skin, so that a flow of 10^5
steps costs far less than 10^5 tree searches; the image shift of each listed pair is fixed at the build
(the flow does not wrap positions), so its separation is ``x_i - x_j + shift_ij`` exactly.

Units: lj (d, eps; unit masses), as everywhere in jampy.

References
----------
.. [1] C. E. Maloney, A. Lemaitre, Phys. Rev. E 74, 016118 (2006) (AQS: the event as a saddle-node
   bifurcation).
.. [2] D. J. Wales, *Energy Landscapes* (Cambridge, 2003), ch. 4 (basins of attraction of the
   steepest-descent flow).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg

from jampy.geometry.box import Box
from jampy.geometry.neighbors import contact_distance, pairs
from jampy.physics import potential
from jampy.physics.hessian import dynamical_matrix, pair_forces

__all__ = ["BasinTest", "FlowResult", "PairList", "basin_test", "gradient_flow", "largest_eigenvalue"]

#: the flow's step in units of 1 / lambda_max: explicit Euler is stable below 2; 1.5 leaves room for the growth
#: of lambda_max along the flow (a rise of the energy between two checks lowers the step: :func:`gradient_flow`).
#: A third of it gave the same outcomes in three times the steps on six N = 2500 event frames (docs/benchmarks/index.md)
STEP_FACTOR = 1.5
#: a minimum: every force component below this (eps/d). 100x below the smallest force FIRE is asked for (rms
#: 1e-10), so that a point lingering past an instability with a force at FIRE's tolerance is not taken for one
#: (the flow's force there does not fall below its bottleneck value); convergence to a true minimum is
#: exponential, so the two extra decades cost ~2/3 more steps than 1e-10. Far above the forces' round-off
#: (pair forces ~1e-3 at the campaign's pressure, round-off ~1e-19)
FMAX_MINIMUM = 1e-12
#: pair-list skin (d): the list holds pairs closer than s_ij + SKIN and is rebuilt once a particle has moved
#: SKIN / 2 since the last build. A flow moves particles ~1e-3 d, so one build usually serves the whole flow
SKIN = 0.1
#: steps between energy checks (the energy costs about as much as a force evaluation)
CHECK_EVERY = 200
#: steps between two progress lines (~30 CPU-s at N = 2500)
PROGRESS_EVERY = 100_000
#: a rise of the energy between two checks by more than this fraction of it is an unstable step (explicit Euler
#: past its bound grows the energy exponentially); smaller rises are round-off of the sum over ~7 000 pair
#: energies (~1e-16 relative each), which near a minimum is all that changes
RISE_TOL = 1e-12


class PairList:
    """Hertzian forces and energy from a pair list with a skin, valid until a particle moves ``skin / 2``.

    Parameters
    ----------
    positions : (N, 2) array_like
        Cartesian positions (d), not necessarily wrapped.
    diameters : (N,) array_like
        Diameters (d).
    box : Box
        The periodic cell (fixed during the flow).
    skin : float
        Extra distance (d) beyond contact kept in the list.
    """

    def __init__(self, positions, diameters, box: Box, skin: float = SKIN):
        self.diameters = np.asarray(diameters, dtype=float)
        self.box, self.skin = box, float(skin)
        self.builds = 0
        self.build(positions)

    def build(self, positions) -> None:
        """Re-list the pairs closer than ``s_ij + skin`` at ``positions``."""
        x = np.array(positions, dtype=float)
        d = self.diameters
        i, j, dr = pairs(x, self.box, lambda a, b: contact_distance(d[a], d[b]) + self.skin,
                         rmax=float(d.max()) + self.skin)
        self.i, self.j = i, j
        self.s = contact_distance(d[i], d[j])
        self.shift = dr - (x[i] - x[j])  # a lattice vector per pair, exact while nothing is wrapped
        self.x0 = x
        self.builds += 1

    def _contacts(self, x):
        if np.einsum("ij,ij->i", x - self.x0, x - self.x0).max(initial=0.0) > (0.5 * self.skin) ** 2:
            self.build(x)  # two particles moving up to skin / 2 each cannot close a gap of skin unseen
        dr = x[self.i] - x[self.j] + self.shift
        r = np.sqrt(np.einsum("ij,ij->i", dr, dr))
        on = r < self.s
        return self.i[on], self.j[on], dr[on], r[on], self.s[on]

    def forces(self, x) -> np.ndarray:
        """Forces ``-dE/dx`` (N, 2) at ``x`` (eps/d), equal to :func:`jampy.physics.hessian.forces`."""
        i, j, dr, r, s = self._contacts(x)
        f = pair_forces(dr, r, s, 1.0)
        n = len(x)
        out = np.empty((n, 2))
        for c in range(2):
            out[:, c] = np.bincount(i, f[:, c], minlength=n) - np.bincount(j, f[:, c], minlength=n)
        return out

    def energy(self, x) -> float:
        """Total energy ``sum eps (1 - r/s)^(5/2)`` (eps), equal to :func:`jampy.physics.hessian.energy`."""
        _, _, _, r, s = self._contacts(x)
        return float(np.sum(potential.energy(r, s)))


def largest_eigenvalue(positions, diameters, box: Box) -> float:
    """lambda_max of the dynamical matrix (unit masses: the Hessian, eps/d^2), which bounds the stable step."""
    D = dynamical_matrix(positions, diameters, box).tocsc()
    return float(scipy.sparse.linalg.eigsh(D, k=1, which="LA", return_eigenvectors=False)[0])


@dataclass
class FlowResult:
    """Where a gradient flow stopped.

    Attributes
    ----------
    positions : (N, 2) ndarray
        The end point (d).
    outcome : str
        ``"minimum"`` (every force component below ``fmax_tol``), ``"fell"`` (the energy went below
        ``pe_floor``) or ``"undecided"`` (``max_steps`` reached first).
    steps : int
        Euler steps taken.
    energy : float
        Energy at the end point (eps).
    fmax : float
        Largest force component at the end point (eps/d).
    step : float
        The last step size (d^2/eps; NaN where the start was a minimum already).
    """

    positions: np.ndarray
    outcome: str
    steps: int
    energy: float
    fmax: float
    step: float


def gradient_flow(positions, diameters, box: Box, *, fmax_tol: float = FMAX_MINIMUM, pe_floor: float = -np.inf,
                  max_steps: int, step_factor: float = STEP_FACTOR, skin: float = SKIN, progress=None) -> FlowResult:
    """Explicit Euler of ``dx/ds = F(x)`` at a fixed step ``step_factor / lambda_max`` (lambda_max at the start).

    Parameters
    ----------
    positions, diameters, box
        The start (d) and the cell.
    fmax_tol : float, keyword
        Stop at a minimum: every force component below this (eps/d).
    pe_floor : float, keyword
        Stop once the energy (checked every :data:`CHECK_EVERY` steps) is below this (eps).
    max_steps : int, keyword
        Stop undecided after this many steps.
    step_factor : float, keyword
        The step in units of ``1 / lambda_max``; below 2 (explicit Euler's stability bound for the
        quadratic part). If the energy rises between two checks (lambda_max grew along the flow), lambda_max
        is computed again there and the step lowered to ``step_factor`` over it, so the flow stays stable.
    skin : float, keyword
        Pair-list skin (d), :class:`PairList`.
    progress : callable, optional
        Called with a line (steps, energy below the start, largest force, CPU time) every
        :data:`PROGRESS_EVERY` steps.

    Returns
    -------
    FlowResult
    """
    if not 0 < step_factor < 2:
        raise ValueError(f"step_factor must be in (0, 2) (explicit Euler's stability bound), got {step_factor}")
    if max_steps < 0:
        raise ValueError(f"max_steps must be >= 0, got {max_steps}")
    x = np.array(positions, dtype=float)
    pl = PairList(x, diameters, box, skin=skin)
    f = pl.forces(x)
    if np.abs(f).max(initial=0.0) < fmax_tol:  # e.g. no contact at all, where lambda_max is 0
        return FlowResult(x, "minimum", 0, pl.energy(x), float(np.abs(f).max(initial=0.0)), math.nan)
    h = step_factor / largest_eigenvalue(x, diameters, box)
    e_last = e_start = pl.energy(x)
    x_last = x.copy()
    k, t0 = 0, time.process_time()
    while True:
        f = pl.forces(x)
        fmax = float(np.abs(f).max(initial=0.0))
        if fmax < fmax_tol:
            return FlowResult(x, "minimum", k, pl.energy(x), fmax, h)
        if k and k % CHECK_EVERY == 0:
            e = pl.energy(x)
            if e > e_last * (1.0 + RISE_TOL):  # unstable step: back to the last check, with a smaller one
                x = x_last.copy()
                h = min(0.5 * h, step_factor / largest_eigenvalue(x, diameters, box))
                continue
            if e < pe_floor:
                return FlowResult(x, "fell", k, e, fmax, h)
            e_last, x_last = e, x.copy()
            if progress and k % PROGRESS_EVERY == 0:
                progress(f"gradient flow: {k} of at most {max_steps} steps, energy {e_start - e:.3g} below the start, "
                         f"largest force {fmax:.3g} ({time.process_time() - t0:.0f} CPU-s)")
        if k >= max_steps:
            return FlowResult(x, "undecided", k, pl.energy(x), fmax, h)
        x += h * f
        k += 1


@dataclass
class BasinTest:
    """Is a configuration a minimum? The gradient flow's answer (:func:`basin_test`).

    Attributes
    ----------
    verdict : str
        ``"minimum"`` (the flow stops at a minimum within ``fall`` of the start's energy), ``"not a minimum"``
        (it falls by more than ``fall``: the start was past an instability, the rearrangement under way) or
        ``"undecided"`` (neither within ``max_steps``).
    steps : int
        Flow steps taken.
    energy_fall : float
        Start energy minus end energy (eps), >= 0.
    rms_move : float
        Root-mean-square displacement from the start to the flow's end (d).
    fmax_start, fmax_end : float
        Largest force component at the start and at the end (eps/d).
    cpu_s : float
        Process CPU seconds of the test.
    """

    verdict: str
    steps: int
    energy_fall: float
    rms_move: float
    fmax_start: float
    fmax_end: float
    cpu_s: float


def basin_test(positions, diameters, box: Box, *, fall: float, max_steps: int, fmax_tol: float = FMAX_MINIMUM,
               step_factor: float = STEP_FACTOR, skin: float = SKIN, progress=None) -> BasinTest:
    """The gradient flow from a minimiser's end point: a minimum, or past an instability?

    Parameters
    ----------
    positions, diameters, box
        The configuration (d), e.g. an AQS frame that FIRE called converged.
    fall : float, keyword
        Energy fall (eps) that means a rearrangement, e.g. ``analysis.event_threshold``: a start within the
        basin of a minimum falls by far less (its distance to that minimum is set by the minimiser's force
        tolerance), a start past an instability by the event's drop.
    max_steps : int, keyword
        The flow's step cap. Soft starts (lowest eigenvalue ~1e-5) may need 10^6 steps.
    fmax_tol, step_factor, skin, progress
        As in :func:`gradient_flow`.

    Returns
    -------
    BasinTest
    """
    if not fall > 0:
        raise ValueError(f"fall must be > 0 (eps), got {fall}")
    t0 = time.process_time()
    x0 = np.asarray(positions, dtype=float)
    pl = PairList(x0, diameters, box, skin=skin)
    e0, fmax0 = pl.energy(x0), float(np.abs(pl.forces(x0)).max(initial=0.0))
    res = gradient_flow(x0, diameters, box, fmax_tol=fmax_tol, pe_floor=e0 - fall, max_steps=max_steps,
                        step_factor=step_factor, skin=skin, progress=progress)
    verdict = {"minimum": "minimum", "fell": "not a minimum", "undecided": "undecided"}[res.outcome]
    if res.outcome == "minimum" and e0 - res.energy > fall:  # reached between two energy checks
        verdict = "not a minimum"
    rms = float(np.sqrt(((res.positions - x0) ** 2).sum(1).mean()))
    return BasinTest(verdict, res.steps, max(e0 - res.energy, 0.0), rms, fmax0, res.fmax, time.process_time() - t0)
