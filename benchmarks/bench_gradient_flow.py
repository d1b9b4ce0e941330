"""The gradient flow's cost: forces from the pair list with a skin (jampy.physics.gradient_flow.PairList) against
the tree-searched forces of jampy.physics.hessian.forces (one cKDTree build and query per call), on real
N = 2500 event frames t of the committed records.

For each record it prints the median time of one force evaluation both ways (and their ratio), then runs the
same explicit-Euler flow (step 1.5 / lambda_max, ``--steps`` steps, no stop) on both and prints the CPU time of
each and the largest coordinate difference of the two end points (the same arithmetic on the same pairs, so
round-off at most):

    OMP_NUM_THREADS=1 python benchmarks/bench_gradient_flow.py --records reproduction --seeds 9 23

Results: docs/benchmarks/index.md, "The gradient flow: pair list against tree search".
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..")))

from jampy.geometry.box import Box
from jampy.io import record as rec_io
from jampy.physics import gradient_flow as gf
from jampy.physics.hessian import forces


def median_time(repeats: int, fn, *args) -> float:
    """Median CPU time of ``fn(*args)`` over ``repeats`` calls (s; CPU, since this machine is shared)."""
    out = []
    for _ in range(repeats):
        t0 = time.process_time()
        fn(*args)
        out.append(time.process_time() - t0)
    return float(np.median(out))


def tree_flow(x, diam, box, h: float, steps: int):
    """The baseline: explicit Euler on the tree-searched forces."""
    x = np.array(x, dtype=float)
    for _ in range(steps):
        x += h * forces(x, diam, box)
    return x


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--records", default="reproduction", help="folder of analysed records")
    ap.add_argument("--seeds", type=int, nargs="+", default=[9, 23])
    ap.add_argument("--steps", type=int, default=2000, help="flow steps of the end-to-end comparison")
    ap.add_argument("--repeats", type=int, default=51, help="force evaluations per median")
    args = ap.parse_args()
    print(f"# bench_gradient_flow {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {args.steps} flow steps, "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}")
    print("| seed | N | force: tree (CPU ms) | force: pair list (CPU ms) | ratio | flow: tree (CPU s) | flow: pair list "
          "(CPU s) | ratio | max end-point difference (d) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for seed in args.seeds:
        r = rec_io.read(Path(args.records) / f"seed{seed}.nc")
        pos, cell, diam = r["event_state"]
        box = Box(*cell)
        pl = gf.PairList(pos, diam, box)
        t_tree = median_time(args.repeats, forces, pos, diam, box)
        t_list = median_time(args.repeats, pl.forces, pos)
        h = gf.STEP_FACTOR / gf.largest_eigenvalue(pos, diam, box)
        c0 = time.process_time()
        x_tree = tree_flow(pos, diam, box, h, args.steps)
        c1 = time.process_time()
        res = gf.gradient_flow(pos, diam, box, fmax_tol=0.0, max_steps=args.steps)
        c2 = time.process_time()
        diff = float(np.abs(res.positions - x_tree).max())
        print(f"| {seed} | {len(diam)} | {1e3 * t_tree:.2f} | {1e3 * t_list:.3f} | {t_tree / t_list:.1f} | "
              f"{c1 - c0:.1f} | {c2 - c1:.1f} | {(c1 - c0) / (c2 - c1):.1f} | {diff:.1e} |", flush=True)


if __name__ == "__main__":
    main()
