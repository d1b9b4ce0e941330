"""FIRE maximum time step (fire.timestep) and tmax vs cost and physics (docs/benchmarks/index.md, "The FIRE time step").

Protocol (N = 256, seeds 1..3 by default):
  * base packing per seed: create (phi = 0.6) + compression with dt = 0.05, dphi = 1e-3 up to
    phi = 0.80 (below jamming), cached in benchmarks/out/packings;
  * compression: from that base, dphi = 1e-3 to p_target = 0.02 with every dt
    (FIRE iterations and wall time per step; phi at p = 1e-5 ~ phi_J, phi at p_target, z);
  * shear: AQS (dgamma 1e-5 to gamma_f) of ONE common jammed packing per seed (the dt = 0.05
    compression above) with every dt, and with tmax in {2, 20} at dt = 0.05: iterations and wall
    per step, max |d sigma_xy| against the dt = 0.005 run of the same seed, PE drops > 1.1e-5
    per unit strain and their mean size.

    python benchmarks/bench_fire.py [--quick] [--seeds 3] [--gamma-f 0.004] [--compress-0005]
    python benchmarks/bench_fire.py --shear-dts 0.02,0.05,0.2 --gamma-f 0.01 --seeds 4   # event statistics
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from _common import (cached_packing, machine_summary, make_cfg, med, packing_stats, pe_drops, phi_at_p,
                     run_compress, run_shear, table_md, workdir, VARIANT)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--N", type=int, default=256)
    ap.add_argument("--gamma-f", type=float, default=0.004)
    ap.add_argument("--compress-0005", action="store_true",
                    help="also compress with dt = 0.005 (first seed only; ~50 CPU s at N = 256)")
    ap.add_argument("--shear-dts", type=str, default=None,
                    help="comma list: shear only with these dt (first = reference), compression only at dt 0.05")
    a = ap.parse_args()
    dts = [0.005, 0.01, 0.02, 0.05, 0.1, 0.2]
    N, seeds, gf = a.N, list(range(1, a.seeds + 1)), a.gamma_f
    comp_dts = [0.01, 0.02, 0.05, 0.1, 0.2]   # all seeds; dt = 0.005 only for the first seed (cost)
    comp_dts0 = ([0.005] if a.compress_0005 else []) + comp_dts
    if a.shear_dts:
        dts = [float(x) for x in a.shear_dts.split(",")]
        comp_dts = comp_dts0 = [0.05]
    if a.quick:
        N, seeds, gf, dts, comp_dts, comp_dts0 = 64, [1], 2e-4, [0.05, 0.2], [0.05, 0.2], [0.05, 0.2]
    print(f"# bench_fire: {machine_summary()}")
    print(f"# N = {N}, seeds = {seeds}, shear to gamma_f = {gf}, compression dphi = 1e-3 from phi = 0.80")
    t_start = time.perf_counter()
    comp, shear = {}, {}
    for seed in seeds:
        base, _ = cached_packing(N, seed, dt=0.05, dphi=1e-3, phi_stop=0.80)
        wd = workdir(f"fire_N{N}_s{seed}")
        jammed_ref = None
        for dt in (comp_dts0 if seed == seeds[0] else comp_dts):
            cfg = make_cfg({"system": {"n_particles": N}, "fire": {"timestep": dt}, "compression": {"dphi": 1e-3}})
            out, rec, w = run_compress(cfg, seed, wd, base, tag=f"_dt{dt}", script=VARIANT)
            st = packing_stats(out, cfg)
            n = len(rec["step"])
            comp[(seed, dt)] = {"steps": n, "its": rec["fire_iterations"].sum(), "wall": rec["_cpu"], "total": w,
                                    "phiJ": phi_at_p(rec, 1e-5), "phi_t": phi_at_p(rec, 0.02), "z": st["z"]}
            if dt == 0.05:
                jammed_ref = out
            print(f"#  seed {seed} compress dt {dt}: {n} steps, {int(rec['fire_iterations'].sum())} it, {w:.1f} s",
                  flush=True)
        runs = [(dt, 10.0) for dt in dts] + ([(0.05, 2.0), (0.05, 20.0)] if not (a.quick or a.shear_dts) else [])
        for dt, tmax in runs:
            cfg = make_cfg({"system": {"n_particles": N}, "fire": {"timestep": dt, "tmax": tmax},
                            "shear": {"gamma_final": gf}})
            rec, w = run_shear(cfg, seed, wd, jammed_ref, tag=f"_dt{dt}_tm{tmax}")
            shear[(seed, dt, tmax)] = {"rec": rec, "wall": rec["_cpu"], "total": w}
            print(f"#  seed {seed} shear dt {dt} tmax {tmax}: {int(rec['fire_iterations'].sum())} it, {w:.1f} s",
                  flush=True)

    print("\n## FIRE time step: compression (dphi = 1e-3 from phi = 0.80 to p = 0.02), medians over seeds")
    hdr = ["dt", "seeds", "it/step", "CPU ms/step", "CPU us/it", "CPU ratio vs dt=0.05", "phi(p=1e-5)", "phi(p=0.02)",
           f"|dphi_t| vs dt={comp_dts[0]} (max)", "z", f"|dz| vs dt={comp_dts[0]} (max)"]
    rows = []
    ref_dt = comp_dts[0]
    for dt in comp_dts0:
        ss = [s for s in seeds if (s, dt) in comp]
        c = [comp[(s, dt)] for s in ss]
        ref = [comp[(s, 0.05 if 0.05 in comp_dts else comp_dts[0])] for s in ss]
        r0 = [comp[(s, ref_dt)] for s in ss]
        rows.append([dt, len(ss), med([x["its"] / x["steps"] for x in c]), med([1e3 * x["wall"] / x["steps"] for x in c]),
                     med([1e6 * x["wall"] / x["its"] for x in c]),
                     med([x["wall"] / y["wall"] for x, y in zip(c, ref)]),
                     med([x["phiJ"] for x in c]), med([x["phi_t"] for x in c]),
                     max(abs(x["phi_t"] - y["phi_t"]) for x, y in zip(c, r0)), med([x["z"] for x in c]),
                     max(abs(x["z"] - y["z"]) for x, y in zip(c, r0))])
    print(table_md(hdr, rows, {"phi(p=1e-5)": ".5f", "phi(p=0.02)": ".5f", "z": ".4f"}))

    print(f"\n## FIRE time step and tmax: AQS shear (dgamma = 1e-5 to {gf}) of the same packing per seed")
    hdr = ["dt", "tmax", "it/step", "CPU ms/step", "CPU ratio vs dt=0.05", f"max|d sigma_xy| vs dt={dts[0]}",
           "median |d sigma_xy|", "drops/unit strain", "mean drop", "#drops (all seeds)"]
    rows = []
    ref_key = (dts[0], 10.0)
    for dt, tmax in runs:
        ss = [shear[(s, dt, tmax)] for s in seeds]
        r0 = [shear[(s,) + ref_key] for s in seeds]
        r5 = [shear[(s, 0.05, 10.0)] for s in seeds]
        steps = [len(x["rec"]["frame"]) for x in ss]
        dsig = [np.abs(x["rec"]["shear_stress"] - y["rec"]["shear_stress"]) for x, y in zip(ss, r0)]
        drops = [pe_drops(x["rec"]) for x in ss]
        alld = np.concatenate(drops) if drops else np.array([])
        rows.append([dt, tmax, med([x["rec"]["fire_iterations"].sum() / n for x, n in zip(ss, steps)]),
                     med([1e3 * x["wall"] / n for x, n in zip(ss, steps)]),
                     med([x["wall"] / y["wall"] for x, y in zip(ss, r5)]),
                     max(float(d.max()) for d in dsig), med([np.median(d) for d in dsig]),
                     np.mean([len(d) / gf for d in drops]), float(alld.mean()) if alld.size else float("nan"),
                     int(alld.size)])
    print(table_md(hdr, rows, {f"max|d sigma_xy| vs dt={dts[0]}": ".3g", "median |d sigma_xy|": ".3g",
                               "mean drop": ".3g"}))
    sig = np.abs(np.concatenate([shear[(s,) + ref_key]["rec"]["shear_stress"] for s in seeds]))
    print(f"\n(scale: median |sigma_xy| of the dt = {ref_key[0]} runs = {np.median(sig):.3g}; "
          f"total benchmark wall {time.perf_counter() - t_start:.0f} s)")


if __name__ == "__main__":
    main()
