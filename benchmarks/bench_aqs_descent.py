"""Which frame t does an inertia-free minimiser reach? The AQS step into a selected event frame, redone by the
gradient flow (and L-BFGS) from each FIRE trajectory's frame t - 1 (docs/results/reproduction.md, "Frames that are not
minima").

`bench_shear_ftol.py` found that the shear's FIRE force tolerance moves some selected events by one frame:
at ``shear.f_tol`` 1e-8 (the paper's) frame t of seeds 9 and 17 is a saddle and the event is (t, t + 1); at
1e-10 it is (t - 1, t). Two readings are possible: FIRE at 1e-8 stops on a saddle it would have left (its
force criterion is met on the way down from an instability), or FIRE at 1e-10, running 5-6x longer, gathers
enough inertia to hop a small barrier that a minimiser without inertia would not cross. This script tells
them apart. For each seed, at the frame t where the 1e-8 trajectory's selected event starts, it takes frame
t - 1 of each trajectory (as stored, and polished to a minimum at its own box with L-BFGS), applies the AQS
step (the affine shear by ``shear.dgamma``, as ``change_box ... remap``) and minimises on the analytic
Hertzian energy (its energies equal LAMMPS' tabulated ones to 1e-10 on these frames) in two ways: scipy's
L-BFGS-B from every start (:func:`jampy.physics.minimise.lbfgs`; fast, but its line search may step past a
small barrier too), and the gradient flow (steepest descent at a fixed step below 2 / lambda_max:
:func:`jampy.physics.gradient_flow.gradient_flow`), which defines the basin of attraction, from the loose trajectory's own frame (what
its FIRE started from), from the tight one's polished frame (the exact AQS step) and from the loose
trajectory's frame t itself (is it a minimum, whatever its lowest eigenvalue says?). The flow stops at a
minimum or once the energy has fallen by more than ``analysis.event_threshold`` below frame t - 1's (past an
event; L-BFGS finishes). Each row says which trajectory's frame t the result is (the one whose potential
energy it matches; and the rms distance to each, periodic images in the tilted cell) and whether its step
from frame t - 1 is itself an event.

The trajectories are those `bench_shear_ftol.py` leaves in its work folder
(``<workdir>/ftol<f_tol>/seed<K>/shear.nc``):

    OMP_NUM_THREADS=1 python benchmarks/bench_shear_ftol.py --seeds 6 9 15 17 20 --f-tol 1e-8 1e-10 --workdir /tmp/ftol
    OMP_NUM_THREADS=1 python benchmarks/bench_aqs_descent.py --seeds 6 9 15 17 20 --workdir /tmp/ftol
    OMP_NUM_THREADS=1 python benchmarks/bench_aqs_descent.py --records reproduction

The second form needs no trajectory: from every analysed record's selected event frame t (kept at full
precision) it runs the analysis' basin test (what analysis.nc's ``frame_t_flow`` and ``jampy flow-check`` hold)
and says whether frame t is a minimum, next to the record's lowest eigenvalue there.

At N = 2500 (measured next to two campaign jobs): 2-10 CPU-s per L-BFGS minimisation (seven per seed),
14-450 CPU-s per gradient flow (three per seed; ~2.2 ms per step on tree-searched forces, 5 000 to 200 000
steps; ~0.3 ms on the pair list of jampy.physics.gradient_flow). Results:
docs/benchmarks/index.md, "Which frame t is a minimum: the gradient flow against FIRE".
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..")))
sys.path.insert(0, os.path.abspath(os.path.dirname(__file__)))

from bench_shear_ftol import events  # the analysis' own event plan, as that benchmark reports it

from jampy import config as jconfig
from jampy.geometry.box import Box
from jampy.io.shear_nc import ShearTrajectory
from jampy.physics import gradient_flow as gf
from jampy.physics.hessian import energy
from jampy.physics.minimise import lbfgs

#: L-BFGS-B's projected-gradient tolerance (largest force component, eps/d): 100x below the largest force
#: component FIRE's 1e-10 rms criterion allows, and above the round-off at which its line search stalls
GTOL = 1e-12
#: two minima are the same where their potential energies agree to this (eps): the same minimum reached at
#: f_tol 1e-8 and 1e-10 differs by <= 1e-9 on these frames, two sides of an event by more than the event
#: threshold 1.1e-5
SAME_PE = 1e-7
#: the gradient flow's step in units of 1 / lambda_max (stable below 2; the analysis' own) and, in the trajectory
#: mode, its largest force component at a minimum (eps/d; FIRE's 1e-10 rms criterion allows a few times that; the
#: records mode is the analysis' basin test, whose minimum criterion is gradient_flow.FMAX_MINIMUM, 1e-12)
FLOW_STEP = gf.STEP_FACTOR
FLOW_FMAX = 1e-10


def affine_step(pos, box: Box, dgamma: float):
    """The AQS strain step: x += dgamma * y (positions from the dump, ylo = 0) and the tilt raised by
    dgamma * ly, as LAMMPS' ``change_box all xy final ... remap``."""
    p = np.array(pos, dtype=float)
    p[:, 0] += dgamma * p[:, 1]
    return p, Box(box.lx, box.ly, box.xy + dgamma * box.ly)


def flow_from(x, diameters, box: Box, *, e_from: float, threshold: float, step: float, cap: int):
    """:func:`jampy.physics.gradient_flow.gradient_flow` from ``x`` (``step`` in units of 1 / lambda_max at ``x``)
    until a minimum (largest force component below :data:`FLOW_FMAX`), a fall of more than ``threshold`` below
    ``e_from`` (past an event: L-BFGS then finishes, for the minimum the event ends in) or ``cap`` steps.
    Returns (positions, outcome text)."""
    r = gf.gradient_flow(x, diameters, box, fmax_tol=FLOW_FMAX, pe_floor=e_from - threshold, max_steps=cap,
                         step_factor=step)
    words = {"minimum": "a minimum", "fell": "past an event", "undecided": "undecided (step cap)"}[r.outcome]
    outcome, y = f"{words} after {r.steps} steps", r.positions
    if r.outcome == "fell":
        y = lbfgs(y, diameters, box, gtol=GTOL)
        outcome += ", then L-BFGS"
    return y, outcome


def rms_distance(a, b, box: Box) -> float:
    """Root-mean-square particle distance between two configurations in the same cell (minimum image)."""
    s = np.linalg.solve(box.h, (np.asarray(a) - np.asarray(b)).T)
    d = box.h @ (s - np.round(s))
    return float(np.sqrt((d**2).sum(0).mean()))


def scan_records(records_dir, seeds, cfg, cap: int, step: float = FLOW_STEP):
    """The basin test (:func:`jampy.physics.gradient_flow.basin_test`, what the analysis writes as
    ``frame_t_flow`` and ``jampy flow-check`` adds to older records) from each analysed record's selected event
    frame t (its stored positions, full precision): is frame t a minimum (the flow stops there) or past the
    instability (the flow falls by more than the event threshold: the rearrangement was already under way at
    t)? Next to it the record's lowest eigenvalue at t, which is what `frames_not_minima` counts."""
    from jampy.io import record as rec_io

    threshold = float(cfg["analysis"]["event_threshold"])
    print("| seed | frame t | omega_C^2 at t (record) | the flow from t | steps | PE fall (eps) | CPU s |")
    print("|---|---|---|---|---|---|---|")
    for path in sorted(Path(records_dir).glob("seed*[0-9].nc"), key=lambda p: int(p.stem[4:])):
        seed = int(path.stem[4:])
        if seeds and seed not in seeds:
            continue
        r = rec_io.read(path)
        t = int(r["attrs"]["event_frame"])
        if t < 0 or r["event_state"] is None:
            continue
        pos, cell, diam = r["event_state"]
        bt = gf.basin_test(pos, diam, Box(*cell), fall=threshold, max_steps=cap, step_factor=step)
        print(f"| {seed} | {t} | {float(r['attrs']['omega2_c']):.2g} | {bt.verdict} | {bt.steps} | "
              f"{bt.energy_fall:.2e} | {bt.cpu_s:.0f} |", flush=True)


def scan_events(shear_paths, cfg, cap: int, step: float = FLOW_STEP):
    """The basin test from the frame t of every non-negligible event (PE drop > event_threshold, any sign of
    sigma_xy; the analysis' own event plan) of each shear.nc: how many events start from a minimum, not only the
    selected one? One row per event, then the totals with their 95 % Wilson intervals."""
    from jampy.pipeline.record import wilson_interval

    threshold = float(cfg["analysis"]["event_threshold"])
    print("| shear.nc | seed | event frame t | selected | PE drop (eps) | lowest omega^2 at t | the flow from t | steps | "
          "CPU s |")
    print("|---|---|---|---|---|---|---|---|---|")
    counts = {}
    for path in shear_paths:
        with ShearTrajectory(path) as tr:
            series = {k: tr.series(k) for k in ("strain", "shear_stress", "potential_energy")}
            series["converged"] = tr.converged()
            diam = np.asarray(tr.diameters)
            sel, evs = events(series, tr.box(0).area, cfg)
            seed = tr.attrs().get("seed", "?")
            frames = {t: tr.frame(t) for t in evs}
        dpe = np.diff(series["potential_energy"])
        for t in evs:
            pos, box = frames[t]
            w2 = lowest_eigenvalue(pos, diam, box)
            bt = gf.basin_test(pos, diam, box, fall=threshold, max_steps=cap, step_factor=step)
            key = ("selected" if t == sel else "other", bt.verdict)
            counts[key] = counts.get(key, 0) + 1
            print(f"| {path} | {seed} | {t} | {'yes' if t == sel else ''} | {-dpe[t]:.2g} | {w2:.2g} | {bt.verdict} | "
                  f"{bt.steps} | {bt.cpu_s:.0f} |", flush=True)
    print()
    for group in ("selected", "other"):
        n = sum(v for (g, _), v in counts.items() if g == group)
        k = counts.get((group, "not a minimum"), 0)
        if n:
            lo, hi = wilson_interval(k, n)
            print(f"- {group} events: not a minimum {k} of {n} ({k / n:.2f}, 95 % CI [{lo:.2f}, {hi:.2f}]); minimum "
                  f"{counts.get((group, 'minimum'), 0)}; undecided {counts.get((group, 'undecided'), 0)}")


def lowest_eigenvalue(pos, diameters, box: Box) -> float:
    """The lowest eigenvalue of the rattler-free dynamical matrix above the two translations (eps/d^2), as the
    analysis' frames_not_minima reads it."""
    from jampy.pipeline.frame import lowest_omega2

    return float(lowest_omega2(pos, diameters, box, k=1)[0])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", nargs="+", default=["config/reproduction.yaml"],
                    help="configuration files merged over config.yaml (as --configfile)")
    ap.add_argument("--seeds", type=int, nargs="+", help="seeds (required without --records; all with it)")
    ap.add_argument("--records", metavar="DIR", help="instead: the flow from every analysed record's selected "
                    "event frame t in DIR (no trajectories needed)")
    ap.add_argument("--shear", nargs="+", metavar="SHEAR_NC", help="instead: the basin test from the frame t of "
                    "every non-negligible event of these shear.nc files")
    ap.add_argument("--f-tol", type=float, nargs=2, default=[1e-8, 1e-10], metavar=("LOOSE", "TIGHT"),
                    help="the two shear.f_tol of bench_shear_ftol.py's trajectories; frame t is LOOSE's selected one")
    ap.add_argument("--workdir", help="bench_shear_ftol.py's work folder (without --records)")
    ap.add_argument("--flow-cap", type=int, default=200_000, help="most gradient-flow steps per start")
    ap.add_argument("--flow-step", type=float, default=FLOW_STEP,
                    help="the flow's step in units of 1 / lambda_max (stable below 2; a smaller one checks that the "
                         "outcome does not depend on it)")
    args = ap.parse_args()
    cfg = jconfig.load(*args.config, base="config.yaml", ensemble=True)
    if args.records:
        print(f"# bench_aqs_descent --records {args.records} {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
              f"gradient flow at a step of {args.flow_step:g} / lambda_max to a largest force of {FLOW_FMAX:g} (cap "
              f"{args.flow_cap} steps)")
        return scan_records(args.records, args.seeds, cfg, args.flow_cap, args.flow_step)
    if args.shear:
        print(f"# bench_aqs_descent --shear {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, the analysis' basin "
              f"test (cap {args.flow_cap} steps, step {args.flow_step:g} / lambda_max)")
        return scan_events(args.shear, cfg, args.flow_cap, args.flow_step)
    if not (args.seeds and args.workdir):
        ap.error("--seeds and --workdir are required without --records")
    dgamma = float(cfg["shear"]["dgamma"])
    threshold = float(cfg["analysis"]["event_threshold"])
    names = [f"f_tol {f:g}" for f in args.f_tol]
    print(f"# bench_aqs_descent {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, seeds {args.seeds}, "
          f"L-BFGS-B gtol {GTOL:g}, gradient flow at {args.flow_step:g} / lambda_max to {FLOW_FMAX:g} (cap {args.flow_cap}), "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}")
    print(f"| seed | frame t | selected t ({names[0]}; {names[1]}) | PE at t ({names[0]}; {names[1]}) | start: frame t-1 of "
          f"| minimiser | outcome | PE at t | PE drop from the start's frame (t-1; t for 'frame t itself') | rms distance to t ({names[0]}; {names[1]}) | reaches | CPU s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for seed in args.seeds:
        paths = [Path(args.workdir) / f"ftol{f:g}" / f"seed{seed}" / "shear.nc" for f in args.f_tol]
        pe, sel = [], []
        for p in paths:
            with ShearTrajectory(p) as tr:
                series = {k: tr.series(k) for k in ("strain", "shear_stress", "potential_energy")}
                series["converged"] = tr.converged()
                diam = np.asarray(tr.diameters)
                area = tr.box(0).area
                sel.append(events(series, area, cfg)[0])
                pe.append(series["potential_energy"])
        t = sel[0]
        if t < 1:
            print(f"| {seed} | - | {sel[0]}; {sel[1]} | | | | no selected event at {names[0]} | | | | | |")
            continue
        lead = f"| {seed} | {t} | {sel[0]}; {sel[1]} | {pe[0][t]:.10f}; {pe[1][t]:.10f} |"
        at_t = []
        for p in paths:
            with ShearTrajectory(p) as tr:
                at_t.append(tr.frame(t))
        for i, (name, p) in enumerate(zip(names, paths)):
            with ShearTrajectory(p) as tr:
                pos0, box0 = tr.frame(t - 1)
            polished = lbfgs(pos0, diam, box0, gtol=GTOL)
            starts = [("as stored", pos0), ("polished", polished)] + ([("frame t itself", None)] if i == 0 else [])
            for how, start in starts:
                if start is None:  # is the loose trajectory's frame t a minimum at all? (no strain step)
                    x, box = at_t[0][0], at_t[0][1]
                else:
                    x, box = affine_step(start, box0, dgamma)
                # the energy the start comes from: frame t - 1's, or frame t's own where the flow starts there
                e_prev = energy(x, diam, box) if start is None else energy(start, diam, box0)
                # the flow from the loose trajectory's own frame (what its FIRE started from) and from the tight
                # one's polished to a minimum (the exact AQS step); L-BFGS from every start
                runs = ["L-BFGS"] + (["gradient flow"] if (i, how) in ((0, "as stored"), (0, "frame t itself"),
                                                                     (1, "polished")) else [])
                for how_min in runs:
                    t0 = time.process_time()
                    if how_min == "L-BFGS":
                        y, outcome = lbfgs(x, diam, box, gtol=GTOL), "converged"
                    else:
                        y, outcome = flow_from(x, diam, box, e_from=e_prev, threshold=threshold,
                                               step=args.flow_step, cap=args.flow_cap)
                    cpu = time.process_time() - t0
                    e = energy(y, diam, box)
                    drop = e_prev - e  # an event (the rearrangement done in this minimisation) above the threshold
                    d = [rms_distance(y, a[0], box) for a in at_t]
                    de = [abs(e - q[t]) for q in pe]
                    hits = [n for n, x in zip(names, de) if x < SAME_PE]
                    reach = " and ".join(hits) if hits else f"neither (PE {min(de):.1e} from the nearer)"
                    print(f"{lead} {name}, {how} | {how_min} | {outcome} | {e:.10f} | "
                          f"{drop:.2e}{' (an event)' if drop > threshold else ''} | {d[0]:.1e}; {d[1]:.1e} | {reach} | "
                          f"{cpu:.0f} |", flush=True)


if __name__ == "__main__":
    main()
