"""Cost of the per-frame lowest eigenfrequencies against the window's dense work.

Per system the analysis diagonalises the window frames densely (rattlers, dynamical matrix,
full spectrum, vibrality, c_i(T) for T = 1..100: ``analyse_frame``) and finds the lowest
eigenvalues of every other frame by shift-invert Lanczos (``lowest_omega2``, method
"sparse"); the window frames take theirs from their full spectrum. This script times both
on one packing per N (pure-Python L-BFGS packing at phi = 0.94, sheared by 1e-3 with its
image of an AQS frame, one BLAS thread) and prints the ratio for the paper's protocol
(1001 frames, 201 in the window, so 800 sparse frames per system):

    ratio = 800 * t_sparse / (201 * t_dense)

and the error of the sparse eigenvalues against the dense ones.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_spectrum.py --n 512 1024 2500
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..")))

from jampy.geometry.box import Box
from jampy.physics import modes
from jampy.physics.minimise import lbfgs
from jampy.pipeline.frame import analyse_frame, lowest_omega2

N_FRAMES, N_WINDOW = 1001, 201


def packing(n, seed, phi=0.94):
    rng = np.random.default_rng(seed)
    d = np.r_[np.full(n // 2, 1.0), np.full(n - n // 2, 1.4)]
    L = np.sqrt(np.sum(np.pi * d**2 / 4) / phi)
    box = Box(L, L, 1e-3 * L)
    x = lbfgs(rng.random((n, 2)) * L, d, box, gtol=1e-10, maxiter=20000)
    return box.wrap(x), d, box


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, nargs="+", default=[512, 1024])
    ap.add_argument("--repeats", type=int, default=5, help="sparse solves per N (median)")
    ap.add_argument("--dense-repeats", type=int, default=3, help="dense frames per N (median)")
    ap.add_argument("--k", type=int, default=4, help="lowest eigenvalues per frame (analysis.n_lowest)")
    args = ap.parse_args()
    T = np.arange(1, 101, dtype=float)
    print(f"# {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}")
    print("| N | dense frame s (median) | sparse frame s (median) | sparse/dense | 800 sparse / 201 dense "
          "| max rel. error of the k lowest |")
    print("|---|---|---|---|---|---|")
    for n in args.n:
        x, d, box = packing(n, seed=n)
        td, ts = [], []
        for _ in range(args.dense_repeats):
            t0 = time.perf_counter()
            fa = analyse_frame(x, d, box, T, 3)
            td.append(time.perf_counter() - t0)
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            low = lowest_omega2(x, d, box, args.k, "sparse", 3)
            ts.append(time.perf_counter() - t0)
        cls = modes.classify_modes(fa.omega2, fa.evecs, warn=False)
        ref = np.sort(fa.omega2[cls.nontrivial])[: args.k]
        err = float(np.max(np.abs(low - ref) / np.abs(ref)))
        mdn, mts = float(np.median(td)), float(np.median(ts))
        ratio = (N_FRAMES - N_WINDOW) * mts / (N_WINDOW * mdn)
        print(f"| {n} | {mdn:.3f} | {mts:.4f} | {mts / mdn:.4f} | {100 * ratio:.1f} % | {err:.1e} |", flush=True)


if __name__ == "__main__":
    main()
