"""Frames that are not minima against the shear's FIRE force tolerance (docs/results/reproduction.md, "Frames that are not
minima"): what a tighter ``shear.f_tol`` costs and whether it removes them.

At N = 2500, 26 of 13 013 frames that met both of the paper's FIRE criteria (rms force per dof < 1e-8, energy
change < 1e-10) have a negative eigenvalue, 8 of them the frame t of a non-negligible event: FIRE stopped on the
force criterion on its way down from an instability. This script shears the kept packings of the given seeds
(``<records.packings>/seed<K>.packing.tar.gz``, unpacked with ``jampy unpack``, sheared with ``jampy shear``, the
rules' own commands) at each ``--f-tol``, and per run reports the FIRE iterations (and their ratio to the first
tolerance's), the frames whose lowest eigenvalue is below ``-1e-6 ||D||_2`` (rattlers removed as in the analysis;
``modes.count_below``, ``||D||_2`` of frame 0), the non-negligible events of any sign (``plan_events``, the
analysis' own), the selected event and, at it, the analysis' critical-mode overlaps and Spearman rho from
frame t's lowest modes. For the first tolerance it also says whether the run repeats the committed record's
shear (same machine type: bit for bit) and compares its unstable frames with the record's; with
``--reference-from-record`` that row is read from the record instead (no shear).

    OMP_NUM_THREADS=1 python benchmarks/bench_shear_ftol.py --config config/reproduction.yaml \\
        --seeds 9 15 17 23 --f-tol 1e-8 1e-10 --workdir /tmp/ftol
    OMP_NUM_THREADS=1 python benchmarks/bench_shear_ftol.py --seeds 6 20 --reference-from-record --workdir /tmp/ftol

Costs per seed at N = 2500: a shear at 1e-8 of ~1.7 CPU-min, at 1e-10 ~9 (5-6x the FIRE iterations), and a
scan of its 1001 frames (~0.15 s each); each shear's scan is kept in ``scan.npz`` beside its shear.nc.
Results: docs/benchmarks/index.md, "FIRE force tolerance of the shear".
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import scipy.sparse.linalg

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..")))

from jampy import config as jconfig
from jampy.io import record as rec_io
from jampy.io.shear_nc import ShearTrajectory
from jampy.physics import modes
from jampy.physics.hessian import dynamical_matrix
from jampy.physics.rattlers import find_rattlers
from jampy.pipeline import record as rec
from jampy.pipeline.frame import lowest_modes
from jampy.pipeline.system import critical_mode_overlaps, event_spearman, plan_events


def jampy(*args, log):
    """Run one jampy command (as the rules do), its output appended to ``log``; raise on failure."""
    with open(log, "a") as fh:
        r = subprocess.run(["jampy", *map(str, args)], stdout=fh, stderr=subprocess.STDOUT)
    if r.returncode:
        raise SystemExit(f"jampy {args[0]} failed (rc {r.returncode}); see {log}")


def shear(cfg, seed, f_tol, work, archive, table, log):
    """Unpack the packing of ``seed`` into its own run folder and shear it at ``f_tol``; returns (shear.nc, CPU s)."""
    run = work / f"ftol{f_tol:g}"
    d = run / f"seed{seed}"
    nc = d / "shear.nc"
    c = json.loads(json.dumps(cfg))
    c["shear"]["f_tol"] = f_tol
    cjson = json.dumps(c)
    if nc.exists():
        return nc, float("nan")
    if not (d / "jammed.data").exists():
        # the packing's own configuration (its simulation hash), whatever the shear tolerance asked for here
        jampy("unpack", "--config-json", json.dumps(cfg), "--seed", seed, "--run-dir", run, "--archive", archive,
              log=log)
    t0 = time.process_time()
    r0 = os.times()
    jampy("shear", "--config-json", cjson, "--seed", seed, "--table", table, "--lammps-log", d / "shear.lammps.log",
          "--log", log, "--data-in", d / "jammed.data", "--dump", d / "shear.dump", "--record", d / "shear.tsv",
          "--nc", nc, "--compress-record", d / "compress.tsv", log=log)
    r1 = os.times()
    (d / "shear.dump").unlink(missing_ok=True)
    return nc, (r1.children_user + r1.children_system - r0.children_user - r0.children_system) + (time.process_time() - t0)


def scan(nc, min_contacts):
    """Per frame: the count of eigenvalues below -1e-6 ||D||_2 (``||D||_2`` of frame 0), and the lowest eigenvalue
    of the frames with one; plus the series ``plan_events`` needs. Kept in ``scan.npz`` beside ``nc``."""
    cache = Path(nc).with_name("scan.npz")
    with ShearTrajectory(nc) as tr:
        series = {k: tr.series(k) for k in ("strain", "shear_stress", "potential_energy", "fire_iterations")}
        series["converged"] = tr.converged()
        box0 = tr.box(0)
        area = box0.lx * box0.ly
        if cache.exists() and cache.stat().st_mtime > Path(nc).stat().st_mtime:
            z = np.load(cache)
            return z["counts"], z["lowest"], float(z["norm"]), series, area
        norm = None
        counts, lowest = np.zeros(len(tr), int), np.full(len(tr), np.nan)
        for k in range(len(tr)):
            pos, box = tr.frame(k)
            rat = find_rattlers(pos, tr.diameters, box, min_contacts=min_contacts)
            D = dynamical_matrix(pos, tr.diameters, box, keep=~rat).tocsc()
            if norm is None:
                norm = float(scipy.sparse.linalg.eigsh(D, k=1, which="LA", return_eigenvectors=False)[0])
            sigma = -rec.NOT_MINIMUM_REL_TOL * norm
            n = modes.count_below(D, sigma)
            if n is None:  # pivots left the diagonal: the dense count
                n = int(np.count_nonzero(np.linalg.eigvalsh(D.toarray()) < sigma))
            counts[k] = n
            if n:
                w, _ = modes.normal_modes(D, method="sparse", k=4)
                lowest[k] = float(np.min(w))
    np.savez(cache, counts=counts, lowest=lowest, norm=norm)
    return counts, lowest, norm, series, area


def event_numbers(nc, t, cfg):
    """At the event (t, t + 1), as the analysis takes them from frame t's lowest modes (shift-invert, rattlers
    removed): omega_C^2, the overlap of the 4 lowest modes with the non-affine displacement (entry 0 the
    critical mode) and the Spearman rho of critical-mode participation and D2min over the top D2min fraction."""
    a = jconfig.settings(cfg).analysis
    with ShearTrajectory(nc) as tr:
        ft, ft1 = tr.frame(t), tr.frame(t + 1)
        diam = tr.diameters
    rat, _, w2, V = lowest_modes(ft[0], diam, ft[1], a.n_lowest, a.spectrum_method, a.min_contacts)
    fa = SimpleNamespace(kept=np.flatnonzero(~rat), omega2=w2, evecs=V)
    ov = critical_mode_overlaps(fa, ft[0], ft1[0], ft[1], ft1[1], a.n_lowest)
    idx = modes.lowest_nontrivial_indices(w2, V, 1)
    return float(w2[idx[0]]), ov, event_spearman(ft, ft1, diam, a)


def events(series, area, cfg):
    """The analysis' own event plan of a shear (``area``: the box's, d^2): (selected frame t or -1, non-negligible
    events of any sign)."""
    a = jconfig.settings(cfg).analysis
    plan = plan_events(series["strain"], series["shear_stress"], series["potential_energy"], series["converged"],
                       area, dataclasses.replace(a, every_event=False))
    return (-1 if plan["t_ev"] is None else int(plan["t_ev"])), [int(x) for x in plan["sig_events"]]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", nargs="+", default=["config/reproduction.yaml"],
                    help="configuration files merged over config.yaml (as --configfile)")
    ap.add_argument("--seeds", type=int, nargs="+", required=True)
    ap.add_argument("--f-tol", type=float, nargs="+", default=[1e-8, 1e-10],
                    help="shear.f_tol values (rms force per dof, eps/d); the first is the reference")
    ap.add_argument("--workdir", required=True, help="scratch folder (run folders, logs)")
    ap.add_argument("--reference-from-record", action="store_true",
                    help="the first f_tol's row from the committed record (its shear series, FIRE iterations and "
                         "per-frame lowest modes) instead of a new shear: valid where this machine repeats the "
                         "records bit for bit (the first row of a run without this option says so)")
    args = ap.parse_args()
    work = Path(args.workdir).resolve()
    work.mkdir(parents=True, exist_ok=True)
    log = work / "bench_shear_ftol.log"
    cfg = jconfig.load(*args.config, base="config.yaml", ensemble=True)
    table = work / "hertz.table"
    if not table.exists():
        jampy("table", "--config-json", json.dumps(cfg), "--out", table, log=log)
    rdir = Path(cfg["records"]["dir"])
    print(f"# bench_shear_ftol {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, seeds {args.seeds}, "
          f"f_tol {args.f_tol}, threshold -{rec.NOT_MINIMUM_REL_TOL:g} ||D||_2, OMP_NUM_THREADS="
          f"{os.environ.get('OMP_NUM_THREADS')}")
    print("| seed | f_tol | FIRE iterations | ratio to first | shear CPU s | frames not minima (lowest omega^2) | "
          "non-negligible events (any sign) | selected t | t a minimum | omega_C^2 at t | overlap of the 4 lowest "
          "modes | Spearman rho | note |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for seed in args.seeds:
        archive = rec.packing_path(cfg, seed)
        first_its = None
        recp = rdir / f"seed{seed}.nc"
        for f_tol in args.f_tol:
            if f_tol == args.f_tol[0] and args.reference_from_record:
                r = rec_io.read(recp)
                series = {**r["shear"], "converged": r["shear"]["converged"].astype(bool)}
                bad = rec.frames_not_minima(r["lowest_omega2"], series["converged"], r["omega2_max_event"])
                lowest = np.nanmin(np.where(np.isnan(r["lowest_omega2"]), np.inf, r["lowest_omega2"]), axis=1)
                t, ev = events(series, rec.box_area(r["attrs"], cfg), cfg)
                its = first_its = int(series["fire_iterations"].sum())
                cpu = float(r["attrs"].get("cpu_s_shear", float("nan")))
                cells = ", ".join(f"{k} ({lowest[k]:.2g})" for k in bad) or "none"
                at = r["attrs"]
                ov = f"critical {at['critical_overlap']:.2f}, mode {at['max_overlap_mode']} most"
                print(f"| {seed} | {f_tol:g} | {its} | 1.00 | {cpu:.0f} | {len(bad)}: {cells} | {ev} | {t} | "
                      f"{'no' if t in set(bad.tolist()) else 'yes'} | {at['omega2_c']:.3g} | {ov} | "
                      f"{at['spearman']:.2f} | the committed record |", flush=True)
                continue
            nc, cpu = shear(cfg, seed, f_tol, work, archive, table, log)
            counts, lowest, _, series, area = scan(nc, jconfig.settings(cfg).analysis.min_contacts)
            its = int(series["fire_iterations"].sum())
            first_its = first_its or its
            bad = np.flatnonzero((counts > 0) & series["converged"])
            t, ev = events(series, area, cfg)
            note = ""
            if f_tol == args.f_tol[0] and recp.exists():
                r = rec_io.read(recp)
                same = all(np.array_equal(r["shear"][k], series[k]) for k in ("potential_energy", "shear_stress"))
                dpe = float(np.max(np.abs(r["shear"]["potential_energy"] - series["potential_energy"])))
                rb = rec.frames_not_minima(r["lowest_omega2"], r["shear"]["converged"], r["omega2_max_event"])
                note = (f"record's shear {'repeated bit for bit' if same else f'not repeated (max |dPE| {dpe:.2g})'}; "
                        f"record's frames not minima {rb.tolist()}")
            cells = ", ".join(f"{k} ({lowest[k]:.2g})" for k in bad) or "none"
            w2c, ov, rho = event_numbers(nc, t, cfg) if t >= 0 else (np.nan, np.full(4, np.nan), np.nan)
            print(f"| {seed} | {f_tol:g} | {its} | {its / first_its:.2f} | {cpu:.0f} | {len(bad)}: {cells} | "
                  f"{ev} | {t} | {'no' if t in set(bad.tolist()) else 'yes'} | {w2c:.3g} | "
                  f"{', '.join(f'{x:.2f}' for x in ov)} | {rho:.2f} | {note} |", flush=True)


if __name__ == "__main__":
    main()
