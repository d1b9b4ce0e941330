"""Where the fast spectral path's error comes from, on one real frame, from the frame's dense spectrum.

Usage::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/diagnose_fast_spectrum.py \\
        <shear.nc> <frame> <cache-tag> [--part coarse|fine]

With the exact eigenpairs ``(lambda_k, e_k)`` the probed diagonal of any function ``f(D)`` is exact and
cheap, ``Pi(f(D))_p = sum_k f(lambda_k) V_pk (V^T Z)_{k, probe(p)}`` (``Z`` the probes of a distance-``d``
colouring, :class:`jampy.physics.fast_spectrum.Probes`), for every T at once: no Chebyshev truncation,
no Lanczos. Each row is the largest normalised-rank error over the non-rattlers, against the dense
``c_i(T)``, of one estimator (docs/explanation/fast_spectrum.md):

- ``SR k``: the sum rules with the k lowest modes, the oscillating rest dropped;
- ``U d``: the probed ``alpha(D, T)``;
- ``S k d``: the sum rules plus the probed oscillating remainder ``R`` on the modes above the k lowest;
- ``Udefl k d`` (coarse part): the probed ``alpha`` on the modes above the k lowest, no control variates.

The coarse part also prints the light cone of ``alpha(D, T)``: the largest 2x2-block norm of
``alpha(D, T)_ij`` relative to the diagonal block at graph distance r (contacts) from three particles;
the fine part the Chebyshev degree per largest horizon and the CPU time of the pieces. The dense
spectrum is cached in ``/tmp/spectrum/<cache-tag>.npz``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
import scipy.sparse.csgraph

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from jampy.io.shear_nc import ShearTrajectory  # noqa: E402
from jampy.physics import controllability as ctl  # noqa: E402
from jampy.physics import fast_spectrum as fs  # noqa: E402
from jampy.physics import modes  # noqa: E402
from jampy.physics.hessian import dynamical_matrix  # noqa: E402
from jampy.physics.rattlers import find_rattlers  # noqa: E402

T = np.arange(1, 101, dtype=float)


def setup(nc, frame, tag):
    tr = ShearTrajectory(nc)
    x, box, d = tr.positions(frame), tr.box(frame), tr.diameters
    rat = find_rattlers(x, d, box)
    D = dynamical_matrix(x, d, box, keep=~rat)
    cache = f"/tmp/spectrum/{tag}.npz"
    if os.path.exists(cache):
        z = np.load(cache)
        w, V = z["w"], z["V"]
    else:
        t0 = time.process_time()
        w, V = modes.normal_modes(D)
        print("dense eig", time.process_time() - t0, flush=True)
        os.makedirs(os.path.dirname(cache), exist_ok=True)
        np.savez(cache, w=w, V=V)
    cls = modes.classify_modes(w, V, scale=modes.spectral_scale(D), warn=False)
    c_ref = ctl.average_controllability(w, V, T, warn=False)
    v_ref = ctl.vibrality(w, V, warn=False)
    w2 = np.where(cls.trivial, 0.0, w)
    A = ctl.alpha(w2[:, None], T[None, :])  # (M, nT)
    inv = np.where(cls.trivial, 0.0, 1.0 / np.where(cls.trivial, 1.0, w2))
    R = A - 0.5 * T[None, :] - 0.5 * T[None, :] * inv[:, None]  # alpha = T/2 + T/(2 lam) + R
    R[cls.trivial] = A[cls.trivial] - 0.5 * T[None, :]
    print(f"frame {frame}: M={D.shape[0]}, rattlers {int(rat.sum())}, unstable {cls.n_unstable}, lowest {w[:4]}")
    return D, w, V, w2, A, inv, R, modes.participation(V), ctl.normalised_rank(c_ref), v_ref


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("shear_nc")
    p.add_argument("frame", type=int)
    p.add_argument("tag")
    p.add_argument("--part", choices=("coarse", "fine"), default="coarse")
    args = p.parse_args(argv)
    D, w, V, w2, A, inv, R, P, r_ref, v_ref = setup(args.shear_nc, args.frame, args.tag)
    show = [1, 2, 3, 4, 5, 7, 10, 15, 20, 30, 50, 100] if args.part == "coarse" else \
        [5, 7, 8, 9, 10, 11, 12, 13, 15, 20, 30, 50, 100]

    def row(name, c):
        e = np.abs(ctl.normalised_rank(c) - r_ref).max(axis=0)
        tail = e.max() if args.part == "coarse" else e[9:].max()
        print(f"| {name} | " + " | ".join(f"{e[t - 1]:.4f}" for t in show) + f" | {tail:.4f} |", flush=True)

    def sumrule(k):
        return P[:, :k] @ A[:k] + 0.5 * T[None, :] * ((2 - P[:, :k].sum(1)) + (v_ref - P[:, :k] @ inv[:k]))[:, None]

    last = " | all |" if args.part == "coarse" else " | T>=10 |"
    print("| estimate | " + " | ".join(f"T={t}" for t in show) + last)
    G = fs.particle_graph(D)
    if args.part == "coarse":
        for k in (100, 200, 400, 800, 1600, 3200):
            row(f"SR k={k} (lam_e={w[k - 1]:.3f})", sumrule(k))
    dists = (4, 6, 8, 10, 12, 14, 16) if args.part == "coarse" else (8, 10, 12, 14, 16, 18, 20)
    for dist in dists:
        pr = fs.Probes(fs.colouring(G, dist))
        B = V.T @ pr.matrix()  # (modes, probes)
        Wp = (V * B[:, pr.probe].T).reshape(-1, 2, V.shape[1]).sum(1)  # (n, modes): Pi of each e_k e_k^T
        if args.part == "coarse" or dist >= 12:
            row(f"U d={dist} ({pr.n_colours} col)", Wp @ A)
        for k in ((100, 400) if args.part == "coarse" else ((200, 300, 400) if dist <= 14 else ())):
            row(f"S k={k} d={dist}", sumrule(k) + Wp[:, k:] @ R[k:])
            if args.part == "coarse":
                row(f"Udefl k={k} d={dist}", P[:, :k] @ A[:k] + Wp[:, k:] @ A[k:])
    if args.part == "coarse":
        idx = [0, 500, 1500]
        dist = scipy.sparse.csgraph.shortest_path(G, unweighted=True, indices=idx)
        for T0 in (2, 5, 10, 20, 50):
            a = ctl.alpha(w2, float(T0))
            prof = []
            for ii, i in enumerate(idx):
                blk = np.sqrt((((V[2 * i:2 * i + 2] * a) @ V.T).reshape(2, -1, 2) ** 2).sum(axis=(0, 2)))
                blk /= blk[i]
                prof.append([blk[dist[ii] == r].max() if (dist[ii] == r).any() else np.nan for r in range(0, 31, 2)])
            print(f"T={T0} max rel |alpha_ij| at graph distance 0,2,..,30: "
                  + " ".join(f"{v:.1e}" for v in np.nanmax(prof, 0)), flush=True)
        return
    b = fs.lanczos_upper_bound(D)
    for Tm in (3, 5, 7, 10, 12, 15, 20, 50, 100):
        _, deg = fs._alpha_expansion(np.arange(1, Tm + 1, dtype=float), -1e-5, b, fs.CHEBYSHEV_TOL, 8192)
        print(f"degree T<={Tm}: {deg}")
    for k in (100, 200, 400):
        t0 = time.process_time()
        fs._low_modes(D, k, None)
        print(f"lanczos k={k}: {time.process_time() - t0:.1f} CPU s", flush=True)
    t0 = time.process_time()
    fs.pinv_diagonal_forward(D)
    print(f"vibrality {time.process_time() - t0:.1f} CPU s", flush=True)


if __name__ == "__main__":
    main()
