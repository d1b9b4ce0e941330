"""End-to-end cost per system at N = 2500 (default dt = 0.05 vs paper dt = 0.005), extrapolated.

Measured at N = 2500 (seed 1), for both FIRE time steps, CPU seconds of the lmp process:
  R1  create at phi = 0.80 (unjammed), then 3 compression steps of dphi = 1e-4
  R2  create at phi = 0.835 (at/just above jamming), then 3 steps of dphi = 1e-4
  R3  jammed packing (create at 0.86 + dphi 1e-3 compression at dt 0.05 to p = 0.02), then 3 more
      dphi = 1e-4 steps, and 20 AQS shear steps (dgamma = 1e-5, shear tolerances)
Extrapolation: the full dphi = 1e-4 compression profile (FIRE iterations per step vs pressure) is taken from
the N = 256 protocol-A runs of bench_compression.py (benchmarks/out/comp_N256_s*/seed*_P0_compress.tsv,
dt = 0.05); steps are classed unjammed (p < 1e-6), near jamming (1e-6 <= p < 1e-3), jammed (p >= 1e-3).
Iterations per step at N = 2500 = N256 profile x (median it/step N2500 / median it/step N256) measured in the
same class (R1 -> unjammed, R2 -> near, R3 -> jammed); dt = 0.005 multiplies by the measured N2500 it/step ratio
dt 0.005 / dt 0.05 in each class. CPU = iterations x measured CPU per iteration at N = 2500 (LAMMPS loop time x %CPU; per-minimize
overhead included, start-up excluded). Shear: 1000 steps x measured N2500 it/step x (full-run / first-20-steps it/step ratio from
bench_fire.py's N = 256 shear runs when available, else 1).

    python benchmarks/bench_e2e.py [--quick] [--reuse]
"""

from __future__ import annotations

import argparse
import glob
import time

import numpy as np

from _common import (SCRATCH, VARIANT, cached_packing, child_cpu, machine_summary, make_cfg, med, run_compress, run_create,
                     run_shear, table_md, workdir, trajectory)


def classify(p):
    return np.where(p < 1e-6, "unjammed", np.where(p < 1e-3, "near", "jammed"))


USE_CACHE = True


def _cached(key, fn):
    """Per-measurement cache (benchmarks/out/e2e_cache), so that an interrupted run loses little."""
    import pickle
    if not USE_CACHE:
        return fn()
    d = SCRATCH / "e2e_cache"
    d.mkdir(parents=True, exist_ok=True)
    f = d / (key + ".pkl")
    if f.exists():
        return pickle.loads(f.read_bytes())
    v = fn()
    f.write_bytes(pickle.dumps(v))
    return v


def measure(N, n_steps, n_shear, dts, skip=()):
    meas = {}
    wd = workdir(f"e2e_N{N}")
    # start-up cost (LAMMPS launch, table reading): the create run
    for label, phi0 in (("R1", 0.80), ("R2", 0.835)):
        for dt in dts:
            cfg = make_cfg({"system": {"n_particles": N, "phi_initial": phi0}, "fire": {"timestep": dt}})
            if dt == dts[0]:
                wdl = workdir(f"e2e_N{N}_{label}")
                c0 = child_cpu()
                init, _ = run_create(cfg, 1, wdl)
                startup = child_cpu() - c0
            if (label, dt) in skip:
                continue

            def go(cfg=cfg, wdl=wdl, init=init, label=label, dt=dt, startup=startup):
                out, rec, w = run_compress(cfg, 1, wdl, init, tag=f"_{label}_dt{dt}", script=VARIANT,
                                           extra={"n_stop": n_steps})
                return {"rec": rec, "cpu": rec["_cpu"], "startup": startup}
            meas[(label, dt)] = _cached(f"N{N}_{label}_dt{dt}_n{n_steps}", go)
            rec = meas[(label, dt)]["rec"]
            print(f"#  {label} dt {dt}: it/step {rec['fire_iterations'].astype(int).tolist()} p {rec['pressure'][-1]:.3g}"
                  f" CPU {rec['_cpu']:.1f} s", flush=True)
    jam, info = cached_packing(N, 1, dt=0.05, dphi=1e-3, phi_initial=0.86)
    if not info["cached"]:
        r = info["record"]
        print(f"#  jammed N={N} packing: {len(r['step'])} steps, {int(r['fire_iterations'].sum())} it, "
              f"{info['wall_compress']:.0f} s wall", flush=True)
    for dt in dts:
        cfg = make_cfg({"system": {"n_particles": N}, "fire": {"timestep": dt}, "compression": {"p_target": 1.0},
                        "shear": {"gamma_final": n_shear * 1e-5}})
        def go_c(cfg=cfg, dt=dt):
            out, rec, w = run_compress(cfg, 1, wd, jam, tag=f"_R3_dt{dt}", script=VARIANT, extra={"n_stop": n_steps})
            return {"rec": rec, "cpu": rec["_cpu"], "startup": startup}

        def go_s(cfg=cfg, dt=dt):
            srec, ws = run_shear(cfg, 1, wd, jam, tag=f"_dt{dt}")
            return {"rec": srec, "cpu": srec["_cpu"], "startup": startup}
        meas[("R3", dt)] = _cached(f"N{N}_R3_dt{dt}_n{n_steps}", go_c)
        meas[("shear", dt)] = _cached(f"N{N}_shear_dt{dt}_n{n_shear}", go_s)
        rec, srec = meas[("R3", dt)]["rec"], meas[("shear", dt)]["rec"]
        print(f"#  R3 dt {dt}: compress it/step {rec['fire_iterations'].astype(int).tolist()}; shear it/step "
              f"{srec['fire_iterations'].astype(int).tolist()} CPU {srec['_cpu']:.1f} s", flush=True)
    for m in meas.values():
        m["it_step"] = med(m["rec"]["fire_iterations"][1:])
    return meas, startup


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--N", type=int, default=2500)
    ap.add_argument("--reuse", action="store_true", help="re-use the stored measurements, redo the extrapolation")
    a = ap.parse_args()
    N, N_small, n_steps, n_shear, dts = a.N, 256, 3, 20, [0.05, 0.005]
    if a.quick:
        global USE_CACHE
        USE_CACHE = False
        N, N_small, n_steps, n_shear = 64, 32, 2, 3
    print(f"# bench_e2e: {machine_summary()}")
    t0 = time.perf_counter()
    import pickle
    cache = SCRATCH / f"e2e_measurements_N{N}.pkl"
    if a.reuse and cache.exists():  # only the extrapolation is redone (e.g. after bench_fire finished)
        meas, startup, meas_s = pickle.loads(cache.read_bytes())
        print(f"# re-using the measurements stored in {cache}")
    else:
        meas_s, _ = measure(N_small, n_steps, n_shear, dts)
        # R2 (through jamming) at dt = 0.005 is too slow at N = 2500 on this machine (> 10 min for its first
        # minimisation): its dt ratio is taken from N_small
        meas, startup = measure(N, n_steps, n_shear, dts, skip={("R2", 0.005)})
        meas[("R2", 0.005)] = dict(meas_s[("R2", 0.005)], from_small=True)
        meas[("R2", 0.005)]["it_step"] = meas[("R2", 0.05)]["it_step"] * meas_s[("R2", 0.005)]["it_step"] / meas_s[("R2", 0.05)]["it_step"]
        cache.write_bytes(pickle.dumps((meas, startup, meas_s)))
    print(f"# N = {N_small} same sets, median it/step (dt 0.05 / 0.005): " + ", ".join(
        f"{k}: {meas_s[(k, 0.05)]['it_step']:.0f} / {meas_s[(k, 0.005)]['it_step']:.0f}" for k in ("R1", "R2", "R3", "shear")))
    # --- measured table
    print(f"\n## Measured at N = {N} (seed 1); step 0 (re-minimisation of the start) excluded from it/step")
    hdr = ["set", "dt", "p (last)", "median it/step", "CPU us/it", "CPU s/step", "it ratio dt0.005/dt0.05"]
    rows, per_it = [], {}
    for key in ("R1", "R2", "R3", "shear"):
        for dt in dts:
            m = meas[(key, dt)]
            its = m["rec"]["fire_iterations"]
            us = m["rec"]["_loopcpu"] / its.sum() if not m.get("from_small") else float("nan")
            per_it[(key, dt)] = us
            p = m["rec"]["pressure"][-1] if not m.get("from_small") else float("nan")
            ratio = meas[(key, 0.005)]["it_step"] / meas[(key, 0.05)]["it_step"]
            rows.append([key, dt, p, m["it_step"], 1e6 * us, us * m["it_step"], ratio if dt == 0.005 else "-"])
    print(table_md(hdr, rows, {"p (last)": ".3g", "CPU us/it": ".1f", "CPU s/step": ".3f", "median it/step": ".0f"}))
    print(f"(CPU us/it: LAMMPS loop time x its %CPU, start-up excluded (start-up ~{startup:.2f} s CPU per run); R2 at dt 0.005 not run at N = {N}: its it/step "
          f"= N{N} dt-0.05 value x the N{N_small} dt ratio, p and CPU/it n/a)")

    # --- extrapolation
    import os
    latest = {}
    for f in glob.glob(str(SCRATCH / "comp_N256_s*" / "seed*_P0_compress.tsv")):  # newest run per seed
        seed = os.path.basename(f).split("_")[0]
        if seed not in latest or os.path.getmtime(f) > os.path.getmtime(latest[seed]):
            latest[seed] = f
    prof = [latest[k] for k in sorted(latest)]
    if not prof:
        print("\n(no N = 256 protocol-A profile found: run bench_compression.py first for the extrapolation)")
        return
    recs = [trajectory.read_record(f) for f in prof]
    cls_of = {"R1": "unjammed", "R2": None, "R3": "jammed"}
    cls_of["R2"] = str(classify(np.array([meas[("R2", 0.05)]["rec"]["pressure"][-1]]))[0])
    us_it = {dt: float(np.nanmedian([per_it[(k, dt)] for k in ("R1", "R2", "R3")])) for dt in dts}
    print(f"\n## Extrapolation to the full protocol at N = {N} ({len(recs)} N = 256 profiles: {[p.split('/')[-2] for p in prof]})")
    hdr = ["class", "N256 steps (mean)", "N256 it/step (median)", f"set: it/step N{N_small} -> N{N}", "scale", f"N{N} it (dt 0.05)",
           f"N{N} it (dt 0.005)"]
    rows, tot, tot256_all = [], {0.05: 0.0, 0.005: 0.0}, {}
    for cls in ("unjammed", "near", "jammed"):
        st = np.mean([np.sum(classify(r["pressure"]) == cls) for r in recs])
        its256 = np.concatenate([r["fire_iterations"][classify(r["pressure"]) == cls] for r in recs])
        tot256 = np.mean([r["fire_iterations"][classify(r["pressure"]) == cls].sum() for r in recs])
        sets = [k for k, c in cls_of.items() if c == cls]
        if not sets:  # nothing measured in this class at N: use the unjammed scale
            sets = ["R1"]
        k = sets[0]
        scale = meas[(k, 0.05)]["it_step"] / meas_s[(k, 0.05)]["it_step"]
        r5 = meas[(k, 0.005)]["it_step"] / meas[(k, 0.05)]["it_step"]
        it5, it05 = tot256 * scale, tot256 * scale * r5
        tot[0.05] += it5
        tot[0.005] += it05
        rows.append([cls, st, float(np.median(its256)) if its256.size else 0.0, f"{k}: {meas_s[(k, 0.05)]['it_step']:.0f} -> {meas[(k, 0.05)]['it_step']:.0f}",
                     scale, it5, it05])
        tot256_all[cls] = tot256
    print(table_md(hdr, rows, {"N256 steps (mean)": ".0f", "N256 it/step (median)": ".0f", "scale": ".2f",
                               f"N{N} it (dt 0.05)": ".3g", f"N{N} it (dt 0.005)": ".3g"}))
    corr = 1.0
    fire_runs = sorted(glob.glob(str(SCRATCH / "fire_N256_s*" / "seed*_dt0.05_tm10.0_shear.tsv")))
    fire_runs = [f for f in fire_runs if len(open(f).readlines()) > 300]  # complete runs (gamma_f >= 0.003) only
    if fire_runs:
        sr = [trajectory.read_record(f)["fire_iterations"] for f in fire_runs]
        corr = med([x[1:].mean() / np.median(x[1:n_shear + 1]) for x in sr if len(x) > n_shear + 1])
    nsh = 1000
    print(f"\n## Per system and ensemble (N = {N}, 100 systems), CPU on this machine, 1 core per system")
    hdr = ["setting", "compression it", "compression CPU h", "shear it", "shear CPU h", "system CPU h", "100 systems CPU h"]
    rows = []
    for dt, name in ((0.05, "default (dt 0.05)"), (0.005, "paper (dt 0.005)")):
        sh_it = nsh * meas[("shear", dt)]["it_step"] * corr
        c_h = tot[dt] * us_it[dt] / 3600
        s_h = sh_it * per_it[("shear", dt)] / 3600
        rows.append([name, tot[dt], c_h, sh_it, s_h, c_h + s_h, 100 * (c_h + s_h)])
    print(table_md(hdr, rows, {"compression it": ".3g", "shear it": ".3g", "compression CPU h": ".2f",
                               "shear CPU h": ".2f", "system CPU h": ".2f", "100 systems CPU h": ".0f"}))
    print(f"(shear correction full run / first {n_shear} steps from {len(fire_runs)} N = 256 runs: {corr:.2f}; "
          f"CPU us/it used: {({k: round(1e6 * v, 1) for k, v in us_it.items()})}; total wall {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
