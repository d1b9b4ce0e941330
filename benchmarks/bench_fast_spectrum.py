"""Benchmark of the fast spectral path (jampy.physics.fast_spectrum) against the dense one.

Usage::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_fast_spectrum.py \\
        --n 256 512 1024 2500 [--dense-max 2500] [--repeats 3] [--k-low 100] [--distance 4]
    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_fast_spectrum.py \\
        --shear-nc results/<run>/seed7/shear.nc --record reproduction/seed7.nc --frames 0 68 69 70

Per N (packings made by :func:`bench_analysis.load_or_make_packing`: bidisperse Hertzian disks,
L-BFGS-B and a Newton polish, rescaled to p = 0.02) it times one frame both ways (median of
``--repeats``, CPU time of the process: with one BLAS thread the one-core cost whatever else runs;
the dense path once per N above ``--dense-max`` is skipped and its time given by the
``N^3`` fit of the measured ones, marked as a fit), the peak of traced Python memory of each path
(:mod:`tracemalloc`: numpy buffers, LAPACK workspace excluded) and the normalised-rank errors of the
fast path against the dense one (max over particles, per T), with the frame's a-posteriori estimate.

``--tile 10000``: that N is the generated N/4 packing repeated 2 x 2. ``--u-distance``/``--u-horizon``
(with the last ``--k-low``/``--distance``): also the split estimator, a third row per N; on real frames
each pair is one setting, with ``--no-check`` without the a-posteriori estimate. ``--memory`` traces
the sizes N >= 2000 inside their timed run (one run each).

``--shear-nc``: real window frames of an AQS run instead; per frame and T the max and 99th
percentile of the rank error over the non-rattlers and the error of the top 1..5 rearrangers of the
record (``rearrangers``, both definitions).

Dense path: rattlers, dynamical matrix, :func:`jampy.physics.modes.normal_modes` (dense),
vibrality and c_i(T) for T = 1..100. Fast path: :func:`jampy.physics.fast_spectrum.fast_predictors`
on the same dynamical matrix (its own low modes, error estimate included).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import tracemalloc

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "benchmarks"))

from jampy.physics import controllability as ctl  # noqa: E402
from jampy.physics import fast_spectrum as fs  # noqa: E402
from jampy.physics import modes  # noqa: E402
from jampy.physics.hessian import dynamical_matrix  # noqa: E402
from jampy.physics.rattlers import find_rattlers  # noqa: E402

T = np.arange(1, 101, dtype=float)
SHOW_T = (1, 2, 3, 5, 10, 20, 50, 100)


def dense(D):
    w, V = modes.normal_modes(D)
    return ctl.vibrality(w, V, warn=False), ctl.average_controllability(w, V, T, warn=False)


def _split_kw(args, i=0):
    """The split estimator's options (``--u-distance``/``--u-horizon``, the i-th pair), or none."""
    if not args.u_distance:
        return {}
    return {"u_distance": args.u_distance[i], "u_horizon": args.u_horizon[i]}


def fast(D, args):
    return fs.fast_predictors(D, T, k_low=args.k_low[0], distance=args.distance[0], **_split_kw(args))


def timed(fn, repeats):
    """Median CPU time of this process (``time.process_time``: with one BLAS thread the one-core
    cost, insensitive to other jobs on a shared machine) and the last result."""
    ts, out = [], None
    for _ in range(repeats):
        t0 = time.process_time()
        out = fn()
        ts.append(time.process_time() - t0)
    return float(np.median(ts)), out


def peak_mem(fn):
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 2**20


def rank_err(a, b):
    return np.abs(ctl.normalised_rank(a) - ctl.normalised_rank(b))


def tile(x, d, box):
    """The packing repeated 2 x 2 (edge vectors a = (lx, 0), b = (xy, ly) doubled): a mechanically stable
    periodic state of 4 N particles whose spectrum holds the original's 4 times over (its Bloch
    wavevectors 0 and pi of the doubled cell), a hard case of degenerate modes."""
    from jampy.geometry.box import Box

    shifts = [i * np.array([box.lx, 0.0]) + j * np.array([box.xy, box.ly]) for j in (0, 1) for i in (0, 1)]
    return (np.concatenate([x + s for s in shifts]), np.tile(d, 4), Box(2 * box.lx, 2 * box.ly, 2 * box.xy))


def _row(n, M, path, t, t_dense, mem, ev, ec, r, note=""):
    worst = int(T[np.nanargmax(ec)]) if np.isfinite(ec).any() else -1
    emax = np.nanmax(ec) if np.isfinite(ec).any() else np.nan
    est = f"{r.rank_error:.4f}" if r is not None else "-"
    ratio = f"{t / t_dense:.3f}" + (" (fit)" if note == "fit" else "") if path != "dense" else "1"
    td = f"{t:.3g} (fit)" if path == "dense" and note == "fit" else f"{t:.3g}"
    return (f"| {n} | {M} | {path} | {td} | {ratio} | {mem:.0f} | "
            f"{ev:.4f} | {emax:.4f} ({worst}) | {est} | " + " | ".join(f"{ec[t_ - 1]:.4f}" for t_ in SHOW_T) + " |")


def scaling(args):
    import resource

    from bench_analysis import load_or_make_packing

    paths = {"fast": lambda D: fs.fast_predictors(D, T, k_low=args.k_low[0], distance=args.distance[0])}
    if args.u_distance:
        kl, dist = args.k_low[-1], args.distance[-1]
        paths["split"] = lambda D: fs.fast_predictors(D, T, k_low=kl, distance=dist, **_split_kw(args))
        print(f"# split: k_low={kl} distance={dist} {_split_kw(args)}")
    print("\n## Fast against dense path, one frame (median CPU s of repeats; one BLAS thread)")
    print(f"# fast: k_low={args.k_low[0]} distance={args.distance[0]}; memory: tracemalloc peak (MiB; numpy "
          "buffers, LAPACK workspace included as scipy allocates it); dense above --dense-max: N^3 fit")
    print("| N | dof | path | CPU s | / dense | MiB | max rank err v | max rank err c (worst T) | estimate | "
          + " | ".join(f"T={t}" for t in SHOW_T) + " |")
    print("|" + " --- |" * (9 + len(SHOW_T)), flush=True)
    fit, late = [], []
    for n in args.n:
        t0 = time.perf_counter()
        if n in args.tile:
            x, d, box = tile(*load_or_make_packing(n // 4, args.seed)[:3])
        else:
            x, d, box = load_or_make_packing(n, args.seed)[:3]
        t_pack = time.perf_counter() - t0
        rat = find_rattlers(x, d, box)
        D = dynamical_matrix(x, d, box, keep=~rat)
        M = D.shape[0]
        reps = args.repeats if n < 2000 else 1
        res = {}
        for name, fn in paths.items():
            if args.memory and n >= 2000:  # one run, traced (tracemalloc slows only Python-level allocations)
                tracemalloc.start()
                t_f, r = timed(lambda: fn(D), 1)
                m_f = tracemalloc.get_traced_memory()[1] / 2**20
                tracemalloc.stop()
            else:
                t_f, r = timed(lambda: fn(D), reps)
                m_f = peak_mem(lambda: fn(D)) if args.memory else np.nan
            res[name] = (t_f, m_f, r)
            print(f"# N={n}{' tiled 2x2 from N=' + str(n // 4) if n in args.tile else ''}: packing {t_pack:.0f} s; "
                  f"{name}: {t_f:.1f} CPU s, CPU parts " + ", ".join(
                      f"{k[4:-2]} {r.info[k]:.1f}" for k in ("cpu_low_s", "cpu_setup_s", "cpu_probe_s",
                                                             "cpu_check_s")), flush=True)
        note, n_label = "", f"{n} (tiled)" if n in args.tile else n
        if n <= args.dense_max:
            if args.memory and n >= 2000:  # one run, traced (a second one would double the largest cost)
                tracemalloc.start()
                t_d, (v_ref, c_ref) = timed(lambda: dense(D), 1)
                m_d = tracemalloc.get_traced_memory()[1] / 2**20
                tracemalloc.stop()
            else:
                t_d, (v_ref, c_ref) = timed(lambda: dense(D), reps)
                m_d = peak_mem(lambda: dense(D)) if args.memory else np.nan
            fit.append((M, t_d))
            print(_row(n_label, M, "dense", t_d, t_d, m_d, 0.0, np.zeros(T.size), None, note), flush=True)
            for name, (t_f, m_f, r) in res.items():
                ec = rank_err(r.c, c_ref).max(axis=0)
                ev = rank_err(r.vibrality, v_ref).max()
                print(_row(n_label, M, name, t_f, t_d, m_f, ev, ec, r, note), flush=True)
        else:
            late.append((f"{n} (tiled)" if n in args.tile else n, M, res))
    for n, M, res in late:  # the dense time of the sizes above --dense-max: the N^3 fit of the measured ones
        Ms, ts = np.array(fit).T
        t_d = float(np.median(ts / Ms**3)) * M**3
        print(_row(n, M, "dense", t_d, t_d, 8 * 3 * M * M / 2**20, np.nan, np.full(T.size, np.nan), None, "fit"))
        for name, (t_f, m_f, r) in res.items():
            print(_row(n, M, name, t_f, t_d, m_f, np.nan, np.full(T.size, np.nan), r, "fit"), flush=True)
    print(f"# peak resident set of the whole run: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10:.0f} MiB")


def real_frames(args):
    import netCDF4

    from jampy.io.shear_nc import ShearTrajectory

    traj = ShearTrajectory(args.shear_nc)
    rec = netCDF4.Dataset(args.record)
    rearr = np.asarray(rec["rearrangers"][:])  # (definition, rank)
    print("\n## Real window frames: rank error of the fast path against the dense one")
    print(f"# {args.shear_nc}, record {args.record}")
    print("# per frame and setting: max, 99th percentile over the non-rattlers and max over the top 1..5 "
          "rearrangers (both definitions) of |normalised rank error| per T; the frame's estimate; estimator")
    for k in args.frames:
        x, box = traj.positions(k), traj.box(k)
        d = traj.diameters
        rat = find_rattlers(x, d, box)
        D = dynamical_matrix(x, d, box, keep=~rat)
        t0 = time.process_time()
        v_ref, c_ref = dense(D)
        td = time.process_time() - t0
        kept = np.flatnonzero(~rat)
        pos = {int(p): i for i, p in enumerate(kept)}
        top = [pos[int(p)] for p in rearr.ravel() if int(p) in pos]
        print(f"\n### frame {k}: rattlers {int(rat.sum())}, dense {td:.1f} s")
        combos = [(kl, dist, {}) for kl in args.k_low for dist in args.distance] if not args.u_distance else [
            (args.k_low[min(i, len(args.k_low) - 1)], args.distance[min(i, len(args.distance) - 1)], _split_kw(args, i))
            for i in range(len(args.u_distance))]
        for kl, dist, kw in combos:
            t0 = time.process_time()
            r = fs.fast_predictors(D, T, k_low=kl, distance=dist, check=not args.no_check, **kw)
            tf = time.process_time() - t0
            e = rank_err(r.c, c_ref)
            ev = rank_err(r.vibrality, v_ref)
            parts = ", ".join(f"{k[4:-2]} {r.info[k]:.1f}" for k in ("cpu_low_s", "cpu_setup_s",
                                                                       "cpu_probe_s", "cpu_check_s"))
            worst = int(T[np.argmax(e.max(axis=0))])
            print(f"k_low={kl} distance={dist} {kw}: fast {tf:.1f} s ({tf / td:.3f} of dense; CPU parts {parts}; "
                  f"worst T {worst}; "
                  f"UL colours {r.info['n_colours_ul']}), lowest omega^2 "
                  f"{r.omega2[2]:.3e}, unstable {r.info['n_unstable']}, degree {r.info['degree']}, colours "
                  f"{r.info['n_colours']}, vibrality max err {ev.max():.4f}, estimate {r.rank_error:.4f}")
            print("| | " + " | ".join(f"T={t}" for t in SHOW_T) + " | all T |")
            print("|" + " --- |" * (len(SHOW_T) + 2))
            j = np.array(SHOW_T) - 1
            p99 = np.percentile(e, 99, axis=0)
            for name, row, tot in (("max", e.max(axis=0), e.max()), ("p99", p99, p99.max()),
                                   ("top 1-5", e[top].max(axis=0), e[top].max()),
                                   ("estimate", r.rank_error_T, np.max(r.rank_error_T))):
                print(f"| {name} | " + " | ".join(f"{row[i]:.4f}" for i in j) + f" | {tot:.4f} |")
            print("| estimator | " + " | ".join(str(r.info["estimator"][i]) for i in j) + " | |", flush=True)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, nargs="*", default=[256, 512, 1024, 2500])
    p.add_argument("--dense-max", type=int, default=2500)
    p.add_argument("--tile", type=int, nargs="*", default=[],
                   help="sizes N made by tiling the generated N/4 packing 2 x 2 (e.g. 10000)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--k-low", type=int, nargs="+", default=[fs.DEFAULT_K_LOW],
                   help="exact low modes (several: every combination, real frames only)")
    p.add_argument("--distance", type=int, nargs="+", default=[fs.DEFAULT_DISTANCE])
    p.add_argument("--u-distance", type=int, nargs="*", default=[],
                   help="the split estimator's U distance (several: paired with --u-horizon, --k-low, --distance)")
    p.add_argument("--u-horizon", type=float, nargs="*", default=[])
    p.add_argument("--no-check", action="store_true",
                   help="real frames: without the a-posteriori estimate (check=False: the split's UL below "
                        "u_horizon, S above)")
    p.add_argument("--memory", action="store_true", help="also trace the peak memory (one extra run per path)")
    p.add_argument("--shear-nc")
    p.add_argument("--record")
    p.add_argument("--frames", type=int, nargs="*", default=[0])
    args = p.parse_args(argv)
    print(f"# {platform.processor() or platform.machine()}, python {platform.python_version()}, "
          f"numpy {np.__version__}; OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; "
          f"load {os.getloadavg()[0]:.2f}; {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    if args.shear_nc:
        real_frames(args)
    else:
        scaling(args)


if __name__ == "__main__":
    main()
