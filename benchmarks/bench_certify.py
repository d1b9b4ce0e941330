"""Certifying AQS frames: Newton on the exact sparse Hessian (jampy.physics.certify) against the gradient flow
alone (jampy.physics.gradient_flow, explicit Euler to the same force tolerance), on real N = 2500 frames.

For each chosen frame of a system's FIRE trajectory (``shear.nc`` at the paper's f_tol = 1e-8) it prints the
CPU time of both routes, their ratio, the largest coordinate difference of the two end points (translation
removed) and the lowest non-trivial eigenvalue omega^2 at FIRE's frame, at the certified one and, for the
selected frame t, at the f_tol = 1e-10 trajectory's frame t kept in its record (``--ftol-record``):

    OMP_NUM_THREADS=1 python benchmarks/bench_certify.py --shear results/reproduction/seed1/shear.nc \
        --record reproduction/seed1.nc --ftol-record reproduction_ftol/seed1.nc --back 0 1 2 12 100

Results: docs/benchmarks/certified_minima.md.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..")))

from jampy.geometry.box import Box  # noqa: E402
from jampy.io import record as rec_io  # noqa: E402
from jampy.io.shear_nc import ShearTrajectory  # noqa: E402
from jampy.physics import certify, modes  # noqa: E402
from jampy.physics import gradient_flow as gf  # noqa: E402
from jampy.physics.hessian import dynamical_matrix  # noqa: E402
from jampy.physics.rattlers import find_rattlers  # noqa: E402

#: the flow's step cap (10^6 steps, ~5 CPU-min at N = 2500): frames it cannot finish are reported as such
FLOW_CAP = 1_000_000


def lowest(pos, diam, box) -> float:
    rat = find_rattlers(pos, diam, box)
    D = dynamical_matrix(pos, diam, box, keep=~rat)
    w, V = modes.normal_modes(D, method="sparse", k=6)
    return float(modes.lowest_nontrivial_values(w, V, 1)[0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--shear", required=True, help="FIRE's shear.nc of the system")
    ap.add_argument("--record", required=True, help="its record (for the selected frame t)")
    ap.add_argument("--ftol-record", help="the record of the same system sheared at f_tol = 1e-10")
    ap.add_argument("--back", type=int, nargs="+", default=[0, 1, 12], help="frames t - k to certify")
    ap.add_argument("--fall", type=float, default=1.1e-5, help="analysis.event_threshold (eps)")
    args = ap.parse_args()
    t = int(rec_io.read(args.record)["attrs"]["event_frame"])
    print(f"# {args.shear}: selected frame t = {t} (record {args.record})")
    print("| frame | verdict | Newton CPU-s | flow CPU-s (steps) | flow / Newton | max coordinate difference (d) | "
          "omega^2_1 FIRE | omega^2_1 certified |")
    print("|---|---|---|---|---|---|---|---|")
    with ShearTrajectory(args.shear) as tr:
        diam = tr.diameters
        for k in args.back:
            pos, box = tr.frame(t - k)
            c = certify.certify_minimum(pos, diam, box, fall=args.fall, max_flow_steps=FLOW_CAP)
            t0 = time.process_time()
            fl = gf.gradient_flow(pos, diam, box, pe_floor=c.energy_start - args.fall, max_steps=FLOW_CAP)
            t_flow = time.process_time() - t0
            if fl.outcome == "minimum":
                d = (c.positions - fl.positions)
                diff = f"{np.abs(d - d.mean(0)).max():.2e}"
            else:
                diff = f"flow {fl.outcome}"
            print(f"| t - {k} | {c.verdict} | {c.cpu_s:.2f} | {t_flow:.1f} ({fl.steps}) | {t_flow / c.cpu_s:.0f} | "
                  f"{diff} | {lowest(pos, diam, box):.4g} | {lowest(c.positions, diam, box):.4g} |", flush=True)
    if args.ftol_record:
        state = rec_io.read(args.ftol_record)["event_state"]
        t10 = int(rec_io.read(args.ftol_record)["attrs"]["event_frame"])
        pos, (lx, ly, xy), d10 = state
        print(f"# f_tol = 1e-10 trajectory, its frame t = {t10}: omega^2_1 = {lowest(pos, d10, Box(lx, ly, xy)):.4g}")


if __name__ == "__main__":
    main()
