"""Certified local minima: an AQS frame taken from a minimiser's end point to the minimum of its basin.

A force tolerance does not make a minimum. FIRE stops an AQS frame once the rms force is below
``shear.f_tol`` (the paper's 1e-8 eps/d); the distance to the minimum of that basin is then up to
``|F| / lambda_min`` along the softest mode, which next to an instability (lambda_min -> 0) moves the
critical mode's eigenvalue by tens of percent, and after a saddle-node bifurcation the end point may lie
past the instability, on the slow way down into the next basin (docs/explanation/certified_minima.md).

:func:`certify_minimum` takes such an end point to a tolerance where the quantities analysed stop
change, and says what it found:

1. **Newton** on the exact sparse Hessian from the start: the backbone (non-rattlers, one particle pinned
   against the translations) is solved with SuperLU in symmetric mode, whose pivots give the inertia of the
   pinned Hessian at every iterate (Sylvester's law: no negative pivot <=> a strict minimum modulo
   translations). Rattlers take a Newton step of their own 2 x 2 block (pseudo-inverse on its positive part),
   the backbone held fixed. A step is accepted only if the energy does not rise, no particle moves more than
   :data:`TRUST_RADIUS` and the inertia stays positive. Converged: every force component below ``fmax_tol``.
2. Where Newton is refused (a negative pivot: the start is not in a convex region; a rising energy; a step
   beyond the trust radius), the **gradient flow** ``dx/ds = F`` (:func:`jampy.physics.gradient_flow.gradient_flow`,
   which crosses no barrier) goes on in chunks of :data:`FLOW_CHUNK` steps, Newton tried again after each chunk.
   The flow either reaches Newton's region of a minimum within ``fall`` of the start's energy (the start was in
   that minimum's basin: verdict ``"minimum"``) or falls by more than ``fall`` (the start was past an instability:
   verdict ``"left basin"``; the state reported is the minimum the flow then reaches, a post-rearrangement
   state at the same strain).

The certificate (:class:`Certificate`) keeps the final largest force, the inertia, the lowest pivot-checked
stability, the steps of each method and the displacement from the start.

Units: lj (d, eps; unit masses), as everywhere in jampy.

References
----------
J. Nocedal, S. J. Wright, *Numerical Optimization*, 2nd ed. (Springer, 2006), ch. 3 and 4 (Newton's method,
its safeguards, trust regions).
G. H. Golub, C. F. Van Loan, *Matrix Computations*, 4th ed., section 8.1 (Sylvester's law of inertia).
C. E. Maloney, A. Lemaitre, Phys. Rev. E 74, 016118 (2006) (the AQS event as a saddle-node bifurcation).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from jampy.geometry.box import Box
from jampy.physics.gradient_flow import FMAX_MINIMUM, gradient_flow
from jampy.physics.hessian import dynamical_matrix, energy, forces
from jampy.physics.modes import symmetric_lu_inertia
from jampy.physics.rattlers import find_rattlers

__all__ = ["VERDICTS", "Certificate", "certify_minimum", "newton_polish"]

#: the verdicts of :func:`certify_minimum`, with their integer codes in the certified trajectory
VERDICTS = {"minimum": 1, "left basin": 0, "undecided": -1, "not certified": -2}
#: largest displacement (d) of any particle in one accepted Newton step. A step from FIRE's end point at
#: f_tol = 1e-8 moves the softest mode by |F| / lambda_min <~ 1e-4 d (lambda_min >~ 1e-5 next to an event);
#: 1e-2 d, a tenth of the typical overlap at p = 0.02, admits every such step and refuses the long
#: steps Newton takes where the quadratic model has no minimum nearby (past a saddle-node bifurcation)
TRUST_RADIUS = 1e-2
#: Newton iterations before the attempt is given up. Quadratic convergence from |F| ~ 1e-8 reaches
#: 1e-12 in 2-4 steps; rattlers resting on a Hertzian contact converge linearly (the overlap falls by a
#: factor 3 per step, force ~ overlap^(3/2)), which the cap leaves room for
MAX_NEWTON = 30
#: a rise of the energy by more than this fraction of it refuses a Newton step; smaller rises are round-off
#: of the sum over ~7 000 pair energies (~1e-16 relative each)
RISE_TOL = 1e-12
#: gradient-flow steps between two Newton attempts (~6 CPU-s at N = 2500)
FLOW_CHUNK = 20_000
#: regularisation (eps/d^2) of a rattler's 2 x 2 block: eigenvalues below it are not inverted (a rattler's
#: tangential direction, of zero or negative stiffness from the prestress of its contact)
RATTLER_STIFFNESS_FLOOR = 1e-12


@dataclass
class Certificate:
    """What :func:`certify_minimum` found for one configuration.

    Attributes
    ----------
    positions : (N, 2) ndarray
        The certified state (d): the minimum of the start's basin (``"minimum"``), the minimum the flow
        reached after falling out of it (``"left basin"``), or the last state tried (``"undecided"``).
    verdict : str
        One of :data:`VERDICTS`.
    method : str
        ``"newton"`` (Newton from the start), ``"flow+newton"`` (the flow first) or ``"none"`` (undecided).
    fmax_start, fmax : float
        Largest force component at the start and at the certified state (eps/d).
    energy_start, energy : float
        Total energy at the start and at the certified state (eps).
    rms_move, max_move : float
        Root-mean-square and largest particle displacement from the start (d).
    n_negative : int
        Negative pivots of the pinned backbone Hessian at the certified state (0 for a minimum; -1 where
        the inertia could not be read).
    newton_iterations, flow_steps : int
        Newton iterations accepted and gradient-flow steps taken.
    cpu_s : float
        Process CPU seconds.
    """

    positions: np.ndarray
    verdict: str
    method: str
    fmax_start: float
    fmax: float
    energy_start: float
    energy: float
    rms_move: float
    max_move: float
    n_negative: int
    newton_iterations: int
    flow_steps: int
    cpu_s: float

    @property
    def energy_change(self) -> float:
        """Certified minus start energy (eps), <= 0 up to round-off."""
        return self.energy - self.energy_start


def _backbone_factor(x, diam, box: Box, rattlers):
    """Pinned backbone Hessian (principal submatrix of the full Hessian over the non-rattlers' dofs, the
    first non-rattler pinned) factorised in symmetric mode, its dof indices, and its negative pivot count
    (-1 where SuperLU left the diagonal, so the pivots do not give the inertia)."""
    H = dynamical_matrix(x, diam, box).tocsc()
    back = np.flatnonzero(~rattlers)
    dof = np.ravel(np.column_stack([2 * back, 2 * back + 1]))[2:]  # pin the first backbone particle
    lu, neg = symmetric_lu_inertia(H[dof][:, dof].tocsc())  # lu None: exactly singular, a floppy backbone
    return lu, dof, H, -1 if neg is None else neg


def _rattler_steps(H: sp.csr_matrix, f, rattlers) -> np.ndarray:
    """Per rattler, the Newton step of its own 2 x 2 block with every other particle fixed (pseudo-inverse
    on the eigenvalues above :data:`RATTLER_STIFFNESS_FLOOR`); zero for the rest."""
    step = np.zeros_like(f)
    for r in np.flatnonzero(rattlers):
        blk = H[2 * r:2 * r + 2, 2 * r:2 * r + 2].toarray()
        w, V = np.linalg.eigh(blk)
        good = w > RATTLER_STIFFNESS_FLOOR
        if good.any():
            step[r] = V[:, good] @ ((V[:, good].T @ f[r]) / w[good])
    return step


def newton_polish(positions, diameters, box: Box, *, fmax_tol: float = FMAX_MINIMUM, max_iterations: int = MAX_NEWTON,
                  trust_radius: float = TRUST_RADIUS, min_contacts: int = 3):
    """Safeguarded Newton iteration to a strict minimum (module docstring, step 1).

    Parameters
    ----------
    positions, diameters, box
        The start (d) and the cell.
    fmax_tol : float, keyword
        Converged once every force component is below this (eps/d).
    max_iterations : int, keyword
        Iteration cap.
    trust_radius : float, keyword
        Largest particle displacement (d) of an accepted step.
    min_contacts : int, keyword
        Rattler criterion (:func:`jampy.physics.rattlers.find_rattlers`).

    Returns
    -------
    x : (N, 2) ndarray
        The last accepted iterate.
    outcome : str
        ``"converged"`` (forces below ``fmax_tol`` and no negative pivot there), ``"indefinite"`` (a negative
        pivot: not in a convex region), ``"refused"`` (a step raised the energy or left the trust radius) or
        ``"cap"``.
    iterations : int
        Accepted steps.
    n_negative : int
        Negative pivots of the pinned backbone Hessian at ``x`` (-1 if unreadable).
    """
    x = np.array(positions, dtype=float)
    diam = np.asarray(diameters, dtype=float)
    e = energy(x, diam, box)
    for it in range(max_iterations + 1):
        f = forces(x, diam, box)
        rattlers = find_rattlers(x, diam, box, min_contacts=min_contacts)
        if rattlers.all():
            return x, ("converged" if np.abs(f).max(initial=0.0) < fmax_tol else "indefinite"), it, -1
        lu, dof, H, neg = _backbone_factor(x, diam, box, rattlers)
        if neg != 0:
            return x, "indefinite", it, neg
        if np.abs(f).max(initial=0.0) < fmax_tol:
            return x, "converged", it, neg
        if it == max_iterations:
            return x, "cap", it, neg
        step = _rattler_steps(H.tocsr(), f, rattlers).ravel()
        step[dof] = lu.solve(f.ravel()[dof])
        step = step.reshape(-1, 2)
        if not np.isfinite(step).all() or np.sqrt((step ** 2).sum(1)).max() > trust_radius:
            return x, "refused", it, neg
        xn = x + step
        en = energy(xn, diam, box)
        if en > e + RISE_TOL * abs(e):
            return x, "refused", it, neg
        x, e = xn, en
    raise AssertionError("unreachable")


def certify_minimum(positions, diameters, box: Box, *, fall: float, max_flow_steps: int,
                    fmax_tol: float = FMAX_MINIMUM, min_contacts: int = 3, progress=None) -> Certificate:
    """Take a minimiser's end point to the minimum of its basin, or show that it left the basin.

    Parameters
    ----------
    positions, diameters, box
        The start (d), e.g. an AQS frame as FIRE stopped it, and the cell.
    fall : float, keyword
        Energy fall (eps) that means a rearrangement (``analysis.event_threshold``, 1.1e-5): a start in a
        basin falls by ~|F|^2 / lambda_min, orders of magnitude less.
    max_flow_steps : int, keyword
        Cap on the gradient-flow steps (``analysis.flow_check_steps``); reached, the verdict is ``"undecided"``.
    fmax_tol : float, keyword
        A minimum: every force component below this (eps/d).
    min_contacts : int, keyword
        Rattler criterion.
    progress : callable, optional
        Called with a line per flow chunk.

    Returns
    -------
    Certificate
    """
    if not fall > 0:
        raise ValueError(f"fall must be > 0 (eps), got {fall}")
    if max_flow_steps < 0:
        raise ValueError(f"max_flow_steps must be >= 0, got {max_flow_steps}")
    t0 = time.process_time()
    x0 = np.asarray(positions, dtype=float)
    diam = np.asarray(diameters, dtype=float)
    e0 = energy(x0, diam, box)
    fmax0 = float(np.abs(forces(x0, diam, box)).max(initial=0.0))
    kw = {"fmax_tol": fmax_tol, "min_contacts": min_contacts}
    x, outcome, its, neg = newton_polish(x0, diam, box, **kw)
    method, steps, left = "newton", 0, False
    while outcome != "converged" and steps < max_flow_steps:
        method = "flow+newton"
        chunk = min(FLOW_CHUNK, max_flow_steps - steps)
        pe_floor = -np.inf if left else e0 - fall
        res = gradient_flow(x, diam, box, fmax_tol=fmax_tol, pe_floor=pe_floor, max_steps=chunk)
        x, steps = res.positions, steps + max(res.steps, 1)
        left = left or res.energy < e0 - fall
        x, outcome, k, neg = newton_polish(x, diam, box, **kw)
        its += k
        if progress:
            progress(f"certify: {steps} flow steps, energy {e0 - energy(x, diam, box):.3g} below the start, "
                     f"Newton {outcome}")
    e = energy(x, diam, box)
    if outcome == "converged":
        verdict = "left basin" if (left or e < e0 - fall) else "minimum"
    else:
        verdict, method = "undecided", "none"
    d = x - x0
    move = np.sqrt((d ** 2).sum(1))
    return Certificate(positions=x, verdict=verdict, method=method, fmax_start=fmax0,
                       fmax=float(np.abs(forces(x, diam, box)).max(initial=0.0)), energy_start=e0, energy=e,
                       rms_move=float(np.sqrt((move ** 2).mean())), max_move=float(move.max(initial=0.0)),
                       n_negative=int(neg), newton_iterations=int(its), flow_steps=int(steps),
                       cpu_s=time.process_time() - t0)
