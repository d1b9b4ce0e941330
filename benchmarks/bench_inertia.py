"""Cost of the inertia check of the sparse lowest modes, on the frames of a real shear.nc.

``modes.normal_modes(method="sparse")`` finds the ``k`` modes nearest a shift ``sigma`` slightly
below 0 and then counts the eigenvalues below ``sigma`` (``modes.count_below``: Sylvester's law of
inertia on a sparse symmetric LDL^T of ``D - sigma I``); if the solve missed one (a frame past an
instability whose negative eigenvalue is further from ``sigma`` than the k lowest positive ones) it
is repeated from a shift below the spectrum. This script times, per frame, the bare shift-invert
solve (the sparse path without the check), the count, and the checked solve, and says on
which frames the bare solve missed an eigenvalue below ``sigma``:

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_inertia.py \\
        --nc results/reproduction/seed15/shear.nc --frames 0 250 500 750 936 937 1000
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..")))

from jampy.io.shear_nc import ShearTrajectory
from jampy.physics import modes
from jampy.physics.hessian import dynamical_matrix
from jampy.physics.rattlers import find_rattlers


def bare_nearest(D, k, sigma):
    """The solve without the check: the k modes nearest sigma (Rayleigh quotients)."""
    Ds = scipy.sparse.csc_matrix(D)
    v0 = np.random.default_rng(20240601).standard_normal(D.shape[0])
    _, v = scipy.sparse.linalg.eigsh(Ds, k=k, sigma=sigma, which="LM", v0=v0)
    return np.sort(np.einsum("ij,ij->j", v, Ds @ v))


def timed(repeats, f, *a, **kw):
    ts, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = f(*a, **kw)
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--nc", required=True, help="a shear.nc")
    ap.add_argument("--frames", type=int, nargs="+", help="frames (default: 10 evenly spaced)")
    ap.add_argument("--k", type=int, default=6, help="modes per solve (analysis.n_lowest + 2 translations)")
    ap.add_argument("--repeats", type=int, default=3, help="timings per frame (median)")
    args = ap.parse_args()
    print(f"# {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {args.nc}, k = {args.k}, "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}, medians of {args.repeats}")
    print("| frame | bare solve s | count_below s | checked solve s | checked / bare | eigenvalues below sigma "
          "| bare solve found | lowest omega^2 (checked) |")
    print("|---|---|---|---|---|---|---|---|")
    ratios, missed = [], []
    with ShearTrajectory(args.nc) as tr:
        frames = args.frames or list(np.linspace(0, len(tr) - 1, 10).astype(int))
        for f in frames:
            x, b, d = tr.positions(f), tr.box(f), tr.diameters
            D = dynamical_matrix(x, d, b, keep=~find_rattlers(x, d, b, min_contacts=3))
            sigma = -1e-6 * modes.spectral_scale(D)
            t_bare, w_bare = timed(args.repeats, bare_nearest, D, args.k, sigma)
            t_count, n_below = timed(args.repeats, modes.count_below, D, sigma)
            t_checked, (w, _) = timed(args.repeats, modes.normal_modes, D, method="sparse", k=args.k)
            found = int(np.count_nonzero(w_bare < sigma))
            if n_below is not None and n_below > found:
                missed.append(f)
            ratios.append(t_checked / t_bare)
            print(f"| {f} | {t_bare:.3f} | {t_count:.3f} | {t_checked:.3f} | {t_checked / t_bare:.2f} | {n_below} "
                  f"| {found} | {w[0]:.3g} |", flush=True)
    print(f"checked / bare solve: median {np.median(ratios):.2f} over {len(ratios)} frames; "
          f"frames where the bare solve missed an eigenvalue below sigma: {missed or 'none'}")


if __name__ == "__main__":
    main()
