"""Benchmark of the per-frame analysis: rattlers, Hessian, modes, vibrality, c_i(T).

Usage::

    python benchmarks/bench_analysis.py [--n 2500] [--quick] [--repeats 3] [--seed 1]

For one jammed configuration (N = 2500 by default, ~5000 dof) it times one
frame end to end -- :func:`jampy.physics.rattlers.find_rattlers`,
:func:`jampy.physics.hessian.dynamical_matrix`, the full spectrum
(:func:`jampy.physics.modes.normal_modes`, dense), :func:`jampy.physics.controllability.vibrality`
and :func:`jampy.physics.controllability.average_controllability` for T = 1..100 -- and
compares the total with a bare :func:`scipy.linalg.eigh` of the same matrix,
measured in the same run (medians over repeats). The target is that everything
besides the eigensolver costs < 10 % of it. It also times the LAPACK drivers
('evd', 'evr', 'ev') and every partial-spectrum / approximate option, with
its error against the full reference: max |error| of c_i (absolute and
relative) and of the normalised rank, over all particles and T = 1..100.
Results: docs/benchmarks/index.md, "One analysed frame at N = 2500".

The configuration: a jammed packing is generated inside the benchmark (bidisperse 1.0/1.4 Hertzian
disks, random start at phi = 0.92, L-BFGS-B then sparse Newton polish,
isotropic rescaling until |p/0.02 - 1| < 2 %; about a minute for N = 2500),
cached as ``$TMPDIR/jampy_bench_packing_N{n}_seed{seed}.npz``.

``--quick``: one repeat, no 'ev' driver (QR iteration, several times slower).
Timings on a shared machine are noisy: the load average is printed, the bare
eigensolve and the frame are interleaved, and the non-eigensolver steps are
also timed one by one (their sum is the noise-robust overhead estimate).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time

import numpy as np
import scipy
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from jampy.geometry.box import Box  # noqa: E402
from jampy.physics.controllability import (  # noqa: E402
    average_controllability,
    normalised_rank,
    vibrality,
)
from jampy.physics.hessian import dynamical_matrix, forces, virial_stress  # noqa: E402
from jampy.physics.modes import (  # noqa: E402
    DEFAULT_DRIVER,
    classify_modes,
    normal_modes,
    spectral_scale,
    translation_vectors,
)
from jampy.physics.sum_rules import average_controllability_sumrule, pinv_diagonal  # noqa: E402
from jampy.physics.minimise import lbfgs  # noqa: E402
from jampy.physics.rattlers import find_rattlers  # noqa: E402

P_TARGET = 0.02
T_VALUES = np.arange(1, 101, dtype=float)


# ---------------------------------------------------------------------------
# packing
# ---------------------------------------------------------------------------


def _newton(x, d, box, iters=12, ftol=1e-14):
    """Newton steps on the backbone (one particle pinned), sparse LU."""
    for _ in range(iters):
        keep = ~find_rattlers(x, d, box)
        f = forces(x, d, box)
        fmax = np.abs(f[keep]).max()
        if fmax < ftol:
            break
        D = dynamical_matrix(x, d, box, keep=keep).tocsc()
        idx = np.arange(2, D.shape[0])
        lu = scipy.sparse.linalg.splu(D[idx][:, idx])
        step = np.zeros(D.shape[0])
        step[2:] = lu.solve(f[keep].ravel()[2:])
        xn = x.copy()
        xn[keep] += step.reshape(-1, 2)
        if np.abs(forces(xn, d, box)[keep]).max() >= fmax:
            break
        x = xn
    return x


def _relax(x, d, box):
    x = lbfgs(x, d, box, gtol=1e-9)
    return _newton(x, d, box)


def make_packing(n, seed, phi=0.92):
    """Jammed bidisperse Hertzian packing at p = 0.02 (see module docstring)."""
    rng = np.random.default_rng(seed)
    d = np.r_[np.full(n // 2, 1.0), np.full(n - n // 2, 1.4)]
    area = np.sum(np.pi * d**2 / 4)
    L = np.sqrt(area / phi)
    box = Box(L, L, 0.0)
    x = _relax(rng.random((n, 2)) * L, d, box)
    for _ in range(30):
        p = virial_stress(x, d, box)["pressure"]
        if abs(p / P_TARGET - 1) < 0.02:
            break
        dphi = max(phi - 0.842, 1e-3)
        phi_new = float(np.clip(phi + dphi * ((P_TARGET / max(p, 1e-8)) ** (2 / 3) - 1), phi - 0.02, phi + 0.02))
        f = np.sqrt(phi / phi_new)
        x, box, phi = x * f, Box(box.lx * f, box.ly * f, 0.0), phi_new
        x = _relax(x, d, box)
    else:
        raise RuntimeError("pressure did not converge")
    return box.wrap(x), d, box, phi


def load_or_make_packing(n, seed):
    path = os.path.join(tempfile.gettempdir(), f"jampy_bench_packing_N{n}_seed{seed}.npz")
    if os.path.exists(path):
        z = np.load(path)
        return z["positions"], z["diameters"], Box(float(z["lx"]), float(z["ly"]), float(z["xy"])), float(z["phi"]), path, 0.0
    t0 = time.perf_counter()
    x, d, box, phi = make_packing(n, seed)
    dt = time.perf_counter() - t0
    np.savez(path, positions=x, diameters=d, lx=box.lx, ly=box.ly, xy=box.xy, phi=phi)
    return x, d, box, phi, path, dt


# ---------------------------------------------------------------------------
# timing helpers
# ---------------------------------------------------------------------------


def timed(fn, repeats):
    """(median seconds, all seconds, last result)."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), times, out


def frame(x, d, box, T):
    """One frame end to end, the production path."""
    ratt = find_rattlers(x, d, box)
    D = dynamical_matrix(x, d, box, keep=~ratt)
    w, V = normal_modes(D)
    v = vibrality(w, V)
    c = average_controllability(w, V, T)
    return ratt, D, w, V, v, c


def errors(c_approx, c_ref):
    r_a, r_r = normalised_rank(c_approx, axis=0), normalised_rank(c_ref, axis=0)
    dr = np.abs(r_a - r_r)
    t10 = T_VALUES >= 10
    return {
        "abs": float(np.max(np.abs(c_approx - c_ref))),
        "rel": float(np.max(np.abs(c_approx / c_ref - 1))),
        "dr": float(dr.max()),
        "dr10": float(dr[:, t10].max()),
        "dr_mean": float(dr.mean()),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2500, help="number of particles (default 2500)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=None, help="repeats per timing (default 3, --quick 1)")
    ap.add_argument("--quick", action="store_true", help="one repeat, skip the slow 'ev' driver")
    ap.add_argument("--k", type=int, nargs="*", default=None,
                    help="k values of the partial-spectrum options (default 50 200 500)")
    ap.add_argument("--drivers", nargs="*", default=None,
                    help="LAPACK drivers to time (default evd evr ev; --quick: evd evr)")
    args = ap.parse_args(argv)
    reps = args.repeats or (1 if args.quick else 3)
    ks = args.k or [50, 200, 500]

    x, d, box, phi, path, t_make = load_or_make_packing(args.n, args.seed)
    st = virial_stress(x, d, box)
    ratt = find_rattlers(x, d, box)
    n_kept = int((~ratt).sum())
    M = 2 * n_kept
    print(f"# jampy analysis benchmark: N = {args.n}, seed {args.seed}")
    print(f"# packing generated in-benchmark (L-BFGS-B + sparse Newton; {'cached' if t_make == 0 else f'made in {t_make:.0f} s'}): "
          f"{path}")
    print(f"#   phi = {phi:.4f}, p = {st['pressure']:.5f}, sigma_xy = {st['sigma_xy']:.2e}, "
          f"max |F| = {np.abs(forces(x, d, box)[~ratt]).max():.1e}, rattlers = {int(ratt.sum())}, dof M = {M}")
    threads = {k: os.environ[k] for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS") if k in os.environ}
    print(f"# python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
          f"{os.cpu_count()} CPUs, BLAS threads env {threads or 'unset (all cores)'}, "
          f"load average {os.getloadavg()[0]:.2f} at start; medians of {reps} run(s)")

    D = dynamical_matrix(x, d, box, keep=~ratt)
    Dd = D.toarray()
    scipy.linalg.eigh(Dd[:400, :400])  # warm-up: BLAS threads, page faults

    # --- end to end, interleaved with the bare eigensolve ------------------------
    # Each repeat runs the bare eigh and then the whole frame, so that both see
    # the same machine load (this machine is shared).
    t_eig, t_frame = [], []
    for _ in range(reps):
        t0 = time.perf_counter()
        scipy.linalg.eigh(Dd, driver=DEFAULT_DRIVER)
        t_eig.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        out = frame(x, d, box, T_VALUES)
        t_frame.append(time.perf_counter() - t0)
        del out
    eig_med, frame_med = float(np.median(t_eig)), float(np.median(t_frame))
    w, V = normal_modes(D)

    from jampy.physics.modes import _check_symmetric, _finish  # the non-LAPACK parts of normal_modes

    r5 = max(5, reps)
    steps = {
        "find_rattlers": timed(lambda: find_rattlers(x, d, box), r5)[0],
        "dynamical_matrix (rattlers removed)": timed(lambda: dynamical_matrix(x, d, box, keep=~ratt), r5)[0],
        "normal_modes: symmetry check": timed(lambda: _check_symmetric(D), r5)[0],
        "normal_modes: densify (toarray)": timed(lambda: D.toarray(), r5)[0],
        "normal_modes: exact translations": None,  # timed below on prepared copies
        "classify_modes": timed(lambda: classify_modes(w, V), r5)[0],
        "vibrality": timed(lambda: vibrality(w, V), r5)[0],
        "average_controllability T=1..100": timed(lambda: average_controllability(w, V, T_VALUES), r5)[0],
    }
    copies = iter([np.array(V, order="F", copy=True) for _ in range(r5)])  # _finish works in place
    steps["normal_modes: exact translations"] = timed(lambda: _finish(D, w.copy(), next(copies), True), r5)[0]
    print(f"\n## one frame end to end (driver '{DEFAULT_DRIVER}'), T = 1..100; "
          f"{reps} interleaved repeats")
    print(f"{'step':38s} {'median_s':>9s} {'% of eigh':>9s}")
    print(f"{'bare scipy.linalg.eigh':38s} {eig_med:9.3f} {100.0:8.1f}%   runs: "
          + ", ".join(f"{t:.2f}" for t in t_eig))
    for name, med in steps.items():
        print(f"{name:38s} {med:9.3f} {100 * med / eig_med:8.1f}%")
    t_sum = sum(steps.values())
    print(f"{'sum of the steps besides eigh':38s} {t_sum:9.3f} {100 * t_sum / eig_med:8.1f}%   "
          f"(timed one by one, {r5} repeats each)")
    print(f"{'total frame() (all of the above)':38s} {frame_med:9.3f} {100 * frame_med / eig_med:8.1f}%   runs: "
          + ", ".join(f"{t:.2f}" for t in t_frame))
    print(f"total / bare eigh = {frame_med / eig_med:.3f} (median of per-repeat ratios "
          f"{np.median(np.array(t_frame) / np.array(t_eig)):.3f}); everything besides the eigensolver: "
          f"{100 * (frame_med - eig_med) / eig_med:.1f} % of it (target < 10 %)")
    t_eig_runs, t_eig = t_eig, eig_med

    # --- LAPACK drivers --------------------------------------------------------
    print("\n## scipy.linalg.eigh drivers (dense, eigenvectors), same matrix")
    print("#   orth = max|V^T V - I|, resid = max|D V - V diag(w)| / ||D||_2 (quality of the eigenpairs)")
    print(f"{'driver':8s} {'median_s':>9s} {'orth':>9s} {'resid':>9s}  runs_s")
    normD = float(w.max())
    for drv in args.drivers or (["evd", "evr"] + ([] if args.quick else ["ev"])):
        if drv == DEFAULT_DRIVER:
            med, ts = eig_med, t_eig_runs
            wd, Vd = scipy.linalg.eigh(Dd, driver=drv)
        else:
            med, ts, (wd, Vd) = timed(lambda drv=drv: scipy.linalg.eigh(Dd, driver=drv), reps if drv != "ev" else 1)
        orth = np.abs(Vd.T @ Vd - np.eye(M)).max()
        resid = np.abs(Dd @ Vd - Vd * wd).max() / normD
        del wd, Vd
        note = " (the interleaved runs above)" if drv == DEFAULT_DRIVER else ""
        print(f"{drv:8s} {med:9.2f} {orth:9.1e} {resid:9.1e}  " + ", ".join(f"{t:.2f}" for t in ts) + note)

    # --- reference --------------------------------------------------------------
    cls = classify_modes(w, V)
    c_ref = average_controllability(w, V, T_VALUES)
    v_ref = vibrality(w, V)
    nontriv = w[cls.nontrivial]
    print(f"\n# spectrum: omega^2 in [{nontriv.min():.3e}, {w.max():.3f}], translations "
          f"{w[cls.trivial]}, unstable {cls.n_unstable}, spectral_scale {spectral_scale(D):.3f}")

    # --- vibrality without eigenvectors -----------------------------------------
    print("\n## vibrality without eigenvectors (sum rule: trace of pinv(D) diagonal blocks)")
    print(f"{'method':34s} {'median_s':>9s} {'% of eigh':>9s} {'max rel err v':>14s} {'max |dr_v|':>10s}")
    pinv = {}
    for meth in ("dense", "sparse"):
        med, ts, pd = timed(lambda meth=meth: pinv_diagonal(D, method=meth), reps if meth == "dense" else 1)
        pinv[meth] = (med, pd)
        v_sr = pd.reshape(-1, 2).sum(1)
        dr = np.abs(normalised_rank(v_sr) - normalised_rank(v_ref)).max()
        print(f"{'pinv_diagonal ' + meth:34s} {med:9.3f} {100 * med / t_eig:8.1f}% "
              f"{np.max(np.abs(v_sr / v_ref - 1)):14.2e} {dr:10.2e}")
    t_pinv, pdiag = min(pinv.values(), key=lambda p: p[0])

    # --- approximate / partial options ------------------------------------------
    print("\n## partial-spectrum / approximate options vs the full reference (all particles, T = 1..100)")
    print("#   time = everything after the Hessian (eigensolve + pinv diagonal + c_i); "
          "dr = |normalised rank error|")
    hdr = (f"{'option':34s} {'time_s':>8s} {'speedup':>8s} {'max|dc|':>10s} {'max|dc|/c':>10s} "
           f"{'max dr':>8s} {'max dr T>=10':>12s} {'mean dr':>8s}")
    print(hdr)
    t_full = frame_med - steps["find_rattlers"] - steps["dynamical_matrix (rattlers removed)"]
    print(f"{'full dense (reference)':34s} {t_full:8.2f} {1.0:8.2f} {0:10.1e} {0:10.1e} {0:8.3f} {0:12.3f} {0:8.4f}")
    n = n_kept
    t_tr = translation_vectors(n)

    approx = {}

    def report(name, t, c):
        approx[name] = c
        e = errors(c, c_ref)
        print(f"{name:34s} {t:8.2f} {t_full / t:8.2f} {e['abs']:10.2e} {e['rel']:10.2e} "
              f"{e['dr']:8.3f} {e['dr10']:12.3f} {e['dr_mean']:8.4f}")

    # sum rules only: translations exact, everything else alpha ~ T/2 (1 + 1/omega^2)
    t0 = time.perf_counter()
    c = average_controllability_sumrule(np.zeros(2), t_tr, T_VALUES, pdiag)
    report("sum rules only (no eigenvectors)", t_pinv + time.perf_counter() - t0, c)
    for k in ks:
        if k >= M - 1:
            continue
        tk, _, (wk, Vk) = timed(lambda k=k: normal_modes(D, method="sparse", k=k), 1)
        t0 = time.perf_counter()
        c = average_controllability_sumrule(wk, Vk, T_VALUES, pdiag, scale=spectral_scale(D))
        report(f"eigsh k={k} + sum rules", tk + t_pinv + time.perf_counter() - t0, c)
    for k in ks[-1:]:
        tk, _, (wk, Vk) = timed(lambda k=k: normal_modes(D, method="subset", k=k), 1)
        t0 = time.perf_counter()
        c = average_controllability_sumrule(wk, Vk, T_VALUES, pdiag, scale=spectral_scale(D))
        report(f"eigh subset k={k} + sum rules", tk + t_pinv + time.perf_counter() - t0, c)
    # the same truncation without the sum rules (plain partial sum), for contrast
    k = ks[-1]
    c = average_controllability(w[:k], V[:, :k], T_VALUES, warn=False)
    approx[f"(partial sum, k={k}, no sum rules)"] = c
    e = errors(c, c_ref)
    print(f"{f'(partial sum, k={k}, no sum rules)':34s} {'-':>8s} {'-':>8s} {e['abs']:10.2e} {e['rel']:10.2e} "
          f"{e['dr']:8.3f} {e['dr10']:12.3f} {e['dr_mean']:8.4f}")
    sel_T = [1, 2, 5, 10, 20, 50, 100]
    r_ref = normalised_rank(c_ref, axis=0)
    print("\n## max |normalised rank error| at selected T (all particles)")
    print(f"{'option':34s} " + " ".join(f"{'T=' + str(t):>7s}" for t in sel_T))
    for name, c in approx.items():
        dr = np.abs(normalised_rank(c, axis=0) - r_ref).max(axis=0)
        print(f"{name:34s} " + " ".join(f"{dr[t - 1]:7.3f}" for t in sel_T))
    dr_v = np.abs(normalised_rank(v_ref)[:, None] - r_ref).max(axis=0)
    print(f"{'(vibrality rank vs c_i rank)':34s} " + " ".join(f"{dr_v[t - 1]:7.3f}" for t in sel_T))
    print(f"\n# load average at end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
