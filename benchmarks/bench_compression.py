"""Compression protocol cost vs packing statistics (docs/benchmarks/index.md, "The compression protocol").

Protocols (all from the same create() start at phi = 0.6 per seed, FIRE dt = 0.05 = jampy default):
  A  dphi = 1e-4 all the way (paper)
  B  dphi = 1e-3 all the way
  C  dphi = 1e-3 until p > 1e-4, then 1e-4 (benchmarks/compress_variant.lmp, p_switch)
Per packing: phi at p = 1e-5 (~phi_J), phi at p_target (interpolated), non-rattler mean z, rattler fraction,
and the shear modulus G = d sigma_xy / d gamma from a least-squares line over the first 10 AQS steps
(dgamma 1e-5, shear f_tol 1e-8).

    python benchmarks/bench_compression.py [--quick] [--seeds 3] [--N 256] [--reanalyse]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from _common import (VARIANT, phi_at_p23, phi_j_fit, machine_summary, make_cfg, med, packing_stats, pe_drops, phi_at_p, run_compress,
                     run_create, run_shear, table_md, workdir)

PROTOCOLS = {
    "A: dphi 1e-4": {"dphi": 1e-4, "extra": {}},
    "B: dphi 1e-3": {"dphi": 1e-3, "extra": {}},
    "C: 1e-3 then 1e-4 above p=1e-4": {"dphi": 1e-3, "extra": {"dphi2": 1e-4, "p_switch": 1e-4}},
}


def reanalyse(N, seeds):
    """Physics of the packings of the newest bench_compression run per seed, with a robust G."""
    import glob
    import os

    from _common import SCRATCH, trajectory
    cfg = make_cfg({"system": {"n_particles": N}})
    print(f"\n## Re-analysis of the stored runs (N = {N}): G = median over the first AQS steps of d sigma_xy / d gamma;"
          " phi_J = zero of a line fit of p^(2/3) vs phi over 1e-5 < p < 1e-3; phi(p=0.02) interpolated in p^(2/3)")
    hdr = ["protocol", "seed", "phi_J (fit)", "phi(p=0.02)", "z", "G (lstsq fit)", "G (median slope)", "PE drops > 1.1e-5",
           "same packing as A"]
    rows, vals = [], {}
    for seed in seeds:
        dirs = sorted(glob.glob(str(SCRATCH / f"comp_N{N}_s{seed}_*")), key=os.path.getmtime)
        d = Path(dirs[-1])
        pe0 = None
        for k, name in enumerate(PROTOCOLS):
            rec = trajectory.read_record(d / f"seed{seed}_P{k}_compress.tsv")
            srec = trajectory.read_record(d / f"seed{seed}_P{k}_shear.tsv")
            st = packing_stats(d / f"seed{seed}_P{k}_jammed.data", cfg)
            sl = np.diff(srec["shear_stress"]) / np.diff(srec["strain"])
            G_fit = np.polyfit(srec["strain"], srec["shear_stress"], 1)[0]
            same = "-" if k == 0 else ("yes" if abs(srec["potential_energy"][0] - pe0) < 1e-9 else "no")
            if k == 0:
                pe0 = srec["potential_energy"][0]
            v = {"phiJ": phi_j_fit(rec), "phit": phi_at_p23(rec, 0.02), "z": st["z"], "G": float(np.median(sl))}
            vals[(seed, name)] = v
            rows.append([name, seed, v["phiJ"], v["phit"], v["z"], G_fit, v["G"], len(pe_drops(srec)), same])
    print(table_md(hdr, rows, {"phi_J (fit)": ".5f", "phi(p=0.02)": ".5f", "z": ".4f", "G (lstsq fit)": ".4f",
                               "G (median slope)": ".4f"}))
    A = list(PROTOCOLS)[0]
    hdr = ["protocol", "mean phi_J", "mean phi(p=0.02)", "mean z", "mean G", "paired d phi_J vs A (mean +- sd)",
           "paired d phi_t vs A", "paired d z vs A", "paired dG/G vs A"]
    rows = []
    for name in PROTOCOLS:
        f = lambda key, name=name: np.array([vals[(s, name)][key] for s in seeds])
        fa = lambda key: np.array([vals[(s, A)][key] for s in seeds])
        pm = lambda x: f"{np.mean(x):+.2g} +- {np.std(x, ddof=1):.2g}" if len(x) > 1 else f"{np.mean(x):+.2g}"
        rows.append([name, float(f("phiJ").mean()), float(f("phit").mean()), float(f("z").mean()), float(f("G").mean()),
                     pm(f("phiJ") - fa("phiJ")), pm(f("phit") - fa("phit")), pm(f("z") - fa("z")),
                     pm(f("G") / fa("G") - 1)])
    print(table_md(hdr, rows, {"mean phi_J": ".5f", "mean phi(p=0.02)": ".5f", "mean z": ".4f", "mean G": ".4f"}))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--N", type=int, default=256)
    ap.add_argument("--dt", type=float, default=0.05)
    ap.add_argument("--reanalyse", action="store_true", help="only re-analyse the newest stored run per seed")
    a = ap.parse_args()
    N, seeds = a.N, list(range(1, a.seeds + 1))
    if a.reanalyse:
        if a.quick:
            N, seeds = 32, [1]
        reanalyse(N, seeds)
        return
    n_g = 10
    if a.quick:
        N, seeds = 32, [1]
    print(f"# bench_compression: {machine_summary()}")
    print(f"# N = {N}, seeds = {seeds}, FIRE dt = {a.dt}, shear modulus from {n_g} AQS steps")
    t0 = time.perf_counter()
    res = {}
    for seed in seeds:
        cfg0 = make_cfg({"system": {"n_particles": N}, "fire": {"timestep": a.dt}})
        wd = workdir(f"comp_N{N}_s{seed}")
        init, _ = run_create(cfg0, seed, wd)
        for k, (name, p) in enumerate(PROTOCOLS.items()):
            cfg = make_cfg({"system": {"n_particles": N}, "fire": {"timestep": a.dt},
                            "compression": {"dphi": p["dphi"]}, "shear": {"gamma_final": n_g * 1e-5}})
            out, rec, w = run_compress(cfg, seed, wd, init, tag=f"_P{k}", script=VARIANT, extra=p["extra"])
            st = packing_stats(out, cfg)
            srec, ws = run_shear(cfg, seed, wd, out, tag=f"_P{k}")
            g = srec["strain"]
            G = np.polyfit(g, srec["shear_stress"], 1)[0]
            res[(seed, name)] = {"steps": len(rec["step"]), "its": rec["fire_iterations"].sum(), "wall": rec["_cpu"],
                                     "loop": rec["_loop"], "phiJ": phi_at_p(rec, 1e-5), "phit": phi_at_p(rec, 0.02),
                                     "z": st["z"], "fr": st["f_ratt"], "G": G, "ndrop": len(pe_drops(srec))}
            r = res[(seed, name)]
            print(f"#  seed {seed} {name}: {r['steps']} steps {int(r['its'])} it {r['wall']:.1f} CPU s ({w:.0f} s wall) phiJ {r['phiJ']:.5f} "
                  f"phi_t {r['phit']:.5f} z {r['z']:.4f} G {G:.5f}", flush=True)

    print(f"\n## Compression protocols, N = {N}, {len(seeds)} seeds (per-seed values, then summary)")
    hdr = ["protocol", "seed", "steps", "FIRE it", "CPU s", "phi(p=1e-5)", "phi(p=0.02)", "z", "rattlers", "G"]
    rows = []
    for name in PROTOCOLS:
        for s in seeds:
            r = res[(s, name)]
            rows.append([name, s, r["steps"], int(r["its"]), r["wall"], r["phiJ"], r["phit"], r["z"], r["fr"], r["G"]])
    print(table_md(hdr, rows, {"phi(p=1e-5)": ".5f", "phi(p=0.02)": ".5f", "z": ".4f", "rattlers": ".3f",
                               "G": ".5f", "CPU s": ".1f"}))
    print()
    hdr = ["protocol", "median CPU s", "CPU ratio vs A", "mean phi_J", "sd", "mean phi(p=0.02)", "sd",
           "mean z", "sd", "mean G", "sd", "mean paired dphi_t vs A", "mean paired dG/G vs A"]
    rows = []
    A = list(PROTOCOLS)[0]
    for name in PROTOCOLS:
        rr = [res[(s, name)] for s in seeds]
        ra = [res[(s, A)] for s in seeds]
        f = lambda key, rr=rr: np.array([r[key] for r in rr])
        fa = lambda key, ra=ra: np.array([r[key] for r in ra])
        sd = lambda x: float(np.std(x, ddof=1)) if len(x) > 1 else float("nan")
        rows.append([name, med(f("wall")), med(f("wall") / fa("wall")), float(f("phiJ").mean()), sd(f("phiJ")),
                     float(f("phit").mean()), sd(f("phit")), float(f("z").mean()), sd(f("z")), float(f("G").mean()),
                     sd(f("G")), float(np.mean(f("phit") - fa("phit"))), float(np.mean(f("G") / fa("G") - 1))])
    print(table_md(hdr, rows, {"mean phi_J": ".5f", "mean phi(p=0.02)": ".5f", "mean z": ".4f", "mean G": ".5f",
                               "sd": ".2g", "mean paired dphi_t vs A": ".2g", "mean paired dG/G vs A": ".3f",
                               "median CPU s": ".1f", "CPU ratio vs A": ".3f"}))
    reanalyse(N, seeds)
    print(f"\n(total benchmark wall {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
