"""Rearrangement statistics per FIRE setting: do our packings rearrange as the paper's?

For every (N, seed) one random initial state (``create``, phi = 0.6) is shared by all
settings; each setting compresses it (dphi = 1e-4 to p = 0.02, the paper's protocol)
and shears the packing by AQS (dgamma = 1e-5 to 0.01), with its own FIRE parameters
in each stage. Settings whose compression is identical share the packing.

Per system it records: phi at p = 0.02, non-rattler contact number, rattler fraction,
energy per particle and lowest non-trivial omega^2 of the jammed packing (frame 0),
initial sigma_xy and the strain where it first turns >= 0, shear modulus (median of
the first 10 step slopes), non-negligible events (PE drop > 1.1e-5) with sigma_xy >= 0
at their start and without that condition, all rearrangements (<D2min>(t, t+1) spikes
above 1e-6), the strain of the first qualifying event, the mean strain between
consecutive events, the mean PE drop, and CPU times. One JSON per system under
``benchmarks/out/rearr/`` (reruns skip what exists), then ``--summary`` prints the
tables of docs/benchmarks/index.md (means, SEM over systems, Welch / Fisher tests vs the paper's
time step where both exist).

    python benchmarks/bench_rearrangements.py --n 256 --settings default,hoomd --seeds 1-8
    python benchmarks/bench_rearrangements.py --summary
    python benchmarks/bench_rearrangements.py --quick          # smoke test, N = 32
"""

from __future__ import annotations

import argparse
import io
import json
import resource
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import SCRATCH, deep_update, diameters_of, make_cfg, packing_stats, phi_at_p23

from jampy.io import dump as jdump
from jampy.simulate import runner as simulation
from jampy.io import shear_nc as trajectory
from jampy.pipeline.frame import lowest_omega2
from jampy.physics.d2min import d2min

OUT = SCRATCH / "rearr"
EVENT = 1.1e-5  # PE drop of a non-negligible rearrangement (method.md 4)
D2MIN_SPIKE = 1e-6  # <D2min>(t, t+1) above which a step is a rearrangement

# FIRE of HOOMD-blue v2 (FIREEnergyMinimizer, Bitzek et al. 2006), as close as LAMMPS' min_style fire gets:
# velocity Verlet, no half step back, no initial delay, N_min = 5, f_inc 1.1, f_dec 0.5, alpha_start 0.1,
# f_alpha 0.99, first step dt/10, no floor on dt, no displacement cap, never gives up.
HOOMD = {"integrator": "verlet", "halfstepback": False, "initialdelay": False, "delaystep": 5, "dtgrow": 1.1,
         "dtshrink": 0.5, "alpha0": 0.1, "alphashrink": 0.99, "tmax": 10.0, "tmin": 1e-8, "dmax": 100.0, "vdfmax": 0}

# setting -> (compression overrides, shear overrides); each is merged over config.yaml
SETTINGS = {
    "default": ({}, {}),
    "hoomd": ({"fire": HOOMD}, {"fire": HOOMD}),
    "comp005": ({"fire": {"timestep": 0.005}}, {}),
    "shear005": ({}, {"fire": {"timestep": 0.005}}),
    "both005": ({"fire": {"timestep": 0.005}}, {"fire": {"timestep": 0.005}}),
    "hoomd_comp005": ({"fire": {**HOOMD, "timestep": 0.005}}, {"fire": HOOMD}),
    "hoomd_both005": ({"fire": {**HOOMD, "timestep": 0.005}}, {"fire": {**HOOMD, "timestep": 0.005}}),
    # not the paper's protocol (compression.dphi_unjammed): 10x larger area-fraction steps while p < 1e-6
    "dphi10": ({"compression": {"dphi_unjammed": 1e-3, "p_unjammed": 1e-6}}, {}),
    # compression.extrapolate: the paper's steps, each started from the extrapolated path of minima
    "extrap": ({"compression": {"extrapolate": True}}, {}),
    "extrap_dphi10": ({"compression": {"extrapolate": True, "dphi_unjammed": 1e-3, "p_unjammed": 1e-6}}, {}),
    # fire.timestep of the shear: the default packing sheared with a 4x larger maximum FIRE step
    "shear02": ({}, {"fire": {"timestep": 0.2}}),
    # shear.extrapolate: the default packing sheared from the extrapolated path of minima
    "shear_extrap": ({}, {"shear": {"extrapolate": True}}),
}
#: reference settings each setting is tested against (same seeds); default: the paper's time step
REFS = {"dphi10": ("default", "hoomd_comp005"), "extrap": ("default", "hoomd_comp005"),
        "extrap_dphi10": ("default", "hoomd_comp005"), "shear02": ("default",),
        "shear_extrap": ("default",)}


def _key(over: dict) -> str:
    return json.dumps(over, sort_keys=True)


def _cfg(N: int, over: dict, quick: bool) -> dict:
    base = {"system": {"n_particles": N}}
    if quick:
        base = deep_update(base, {"compression": {"dphi": 2e-3}, "shear": {"dgamma": 1e-4, "gamma_final": 0.01}})
    return make_cfg(deep_update(base, over))


def _cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _packing(N, seed, setting, quick):
    """Jammed packing of (N, seed) with the setting's compression (shared by equal compressions)."""
    comp = SETTINGS[setting][0]
    tag = {_key(SETTINGS[s][0]): s for s in reversed(list(SETTINGS))}[_key(comp)]  # first setting with it
    wd = OUT / ("quick" if quick else "") / f"N{N}" / "packings"
    wd.mkdir(parents=True, exist_ok=True)
    cfg = _cfg(N, comp, quick)
    table = wd / "hertz.table"
    if not table.exists():
        tmp = table.with_suffix(f".tmp{time.time_ns()}")
        simulation.make_table(cfg, tmp)
        tmp.replace(table)
    init = wd / f"seed{seed}_initial.data"
    if not init.exists():  # written under a temporary name: concurrent runs never read half a file
        tmp = init.with_suffix(f".tmp{time.time_ns()}")
        simulation.create(cfg, seed, table, tmp, wd / f"seed{seed}_create.lammps.log", log=io.StringIO())
        tmp.replace(init)
    out = wd / f"seed{seed}_{tag}_jammed.data"
    rec = wd / f"seed{seed}_{tag}_compress.tsv"
    meta = wd / f"seed{seed}_{tag}_compress.json"
    if not out.exists():
        c0, t0 = _cpu_children(), time.perf_counter()
        tmp = out.with_suffix(f".tmp{time.time_ns()}")
        simulation.compress(cfg, seed, table, init, tmp, rec, wd / f"seed{seed}_{tag}_compress.lammps.log",
                            log=io.StringIO())
        meta.write_text(json.dumps({"cpu_s": _cpu_children() - c0, "wall_s": time.perf_counter() - t0}))
        tmp.replace(out)
    return cfg, table, out, rec, json.loads(meta.read_text())


def _events(rec):
    pe, sig, strain = rec["potential_energy"], rec["shear_stress"], rec["strain"]
    d = np.diff(pe)
    big = np.flatnonzero(-d > EVENT)
    qual = big[sig[big] >= 0]
    return pe, sig, strain, d, big, qual


def _d2min_means(dump_path, diam):
    frames = list(jdump.iter_frames(dump_path))
    out = np.empty(len(frames) - 1)
    for k in range(len(frames) - 1):
        a, b = frames[k], frames[k + 1]
        out[k] = float(np.mean(d2min(a.positions, b.positions, a.box, b.box, cutoff=2.0)))
    return out, frames[0]


def run_system(N, seed, setting, quick=False) -> dict:
    dest = OUT / ("quick" if quick else "") / f"N{N}" / setting / f"seed{seed}.json"
    if dest.exists():
        return json.loads(dest.read_text())
    ccfg, table, jammed, crec_path, cmeta = _packing(N, seed, setting, quick)
    scfg = _cfg(N, SETTINGS[setting][1], quick)
    wd = dest.parent / f"seed{seed}_work"
    wd.mkdir(parents=True, exist_ok=True)
    c0, t0 = _cpu_children(), time.perf_counter()
    simulation.shear(scfg, seed, table, jammed, wd / "shear.dump", wd / "shear.tsv", wd / "shear.lammps.log",
                     log=io.StringIO())
    shear_cpu, shear_wall = _cpu_children() - c0, time.perf_counter() - t0
    rec = trajectory.read_record(wd / "shear.tsv")
    crec = trajectory.read_record(crec_path)
    pe, sig, strain, d, big, qual = _events(rec)
    stats = packing_stats(jammed, ccfg)
    _, types, _ = _read_types(jammed)
    diam = diameters_of(types, ccfg)
    t1 = time.perf_counter()
    d2m, f0 = _d2min_means(wd / "shear.dump", diam)
    w2 = lowest_omega2(f0.positions, diam, f0.box, k=1)[0]
    spikes = np.flatnonzero(d2m > D2MIN_SPIKE)
    slopes = np.diff(sig[:11]) / np.diff(strain[:11])
    pos = np.flatnonzero(sig >= 0)
    res = {
        "N": N, "seed": seed, "setting": setting,
        "compression_fire": SETTINGS[setting][0], "shear_fire": SETTINGS[setting][1],
        "phi_p002": phi_at_p23(crec, 0.02), "phi_final": float(crec["phi"][-1]), "p_final": float(crec["pressure"][-1]),
        "compress_steps": int(len(crec["phi"])), "compress_iterations": int(crec["fire_iterations"].sum()),
        "z": stats["z"], "rattler_fraction": stats["f_ratt"],
        "pe_per_particle": float(pe[0] / N), "lowest_omega2": float(w2),
        "sigma0": float(sig[0]), "gamma_sigma_positive": float(strain[pos[0]]) if len(pos) else float("nan"),
        "G": float(np.median(slopes)),
        "n_events_qualifying": int(len(qual)), "n_events_all": int(len(big)), "n_d2min_spikes": int(len(spikes)),
        # PE drops that are rearrangements (a <D2min> spike too): at sigma_xy < 0 the PE also falls elastically,
        # by |sigma_xy| A dgamma per step, which exceeds the threshold for coarse steps or large |sigma_xy|
        "n_events_plastic": int(len(np.intersect1d(big, spikes))),
        "gamma_first_event": float(strain[qual[0]]) if len(qual) else float("nan"),
        "gamma_first_any_event": float(strain[big[0]]) if len(big) else float("nan"),
        "mean_gap_events": float(np.mean(np.diff(strain[big]))) if len(big) > 1 else float("nan"),
        "mean_gap_spikes": float(np.mean(np.diff(strain[spikes]))) if len(spikes) > 1 else float("nan"),
        "mean_drop": float(np.mean(-d[big])) if len(big) else float("nan"),
        "largest_qualifying_drop": float(np.max(-d[qual])) if len(qual) else float("nan"),
        "any_drop_qualifying": bool(np.any((d < 0) & (sig[:-1] >= 0))),
        "event_frames": big.tolist(), "event_drops": (-d[big]).tolist(), "spike_frames": spikes.tolist(),
        "compress_cpu_s": cmeta["cpu_s"], "shear_cpu_s": shear_cpu, "shear_wall_s": shear_wall,
        "shear_iterations": int(rec["fire_iterations"].sum()), "post_s": time.perf_counter() - t1,
        "unconverged": int((rec["converged"] == 0).sum() + (crec["converged"] == 0).sum()),
    }
    dest.write_text(json.dumps(res, indent=1))
    (wd / "shear.dump").unlink()  # 60 MB at N = 1024; the record and the JSON keep what is needed
    return res


def _read_types(path):
    from _common import read_data

    return read_data(path)


def _seeds(spec: str):
    out = []
    for part in spec.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


# ---------------------------------------------------------------- summary
QUANTS = [
    ("phi_p002", "phi(p=0.02)", ".5f"), ("z", "z (non-rattlers)", ".3f"), ("rattler_fraction", "rattlers", ".3f"),
    ("pe_per_particle", "PE/N", ".3e"), ("lowest_omega2", "lowest omega^2", ".2e"), ("G", "G", ".4f"),
    ("sigma0", "sigma_xy(0)", ".2e"), ("gamma_sigma_positive", "gamma(sigma>=0)", ".4f"),
    ("n_events_qualifying", "events sigma>=0", ".2f"), ("n_events_all", "events all", ".2f"),
    ("n_events_plastic", "events with D2min spike", ".2f"), ("n_d2min_spikes", "D2min spikes", ".2f"), ("gamma_first_event", "gamma first event", ".4f"),
    ("mean_gap_events", "mean gap", ".4f"), ("mean_drop", "mean dPE", ".2e"),
    ("compress_cpu_s", "compress CPU s", ".0f"), ("shear_cpu_s", "shear CPU s", ".0f"),
]


def _ms(x):
    x = np.asarray([v for v in x if v is not None and np.isfinite(v)], dtype=float)
    if len(x) == 0:
        return "-"
    if len(x) == 1:
        return f"{x[0]:.4g} (n=1)"
    return f"{x.mean():.4g} ± {x.std(ddof=1) / np.sqrt(len(x)):.2g}"


def summary():
    from scipy import stats as sst

    rows = [json.loads(p.read_text()) for p in sorted(OUT.glob("N*/*/seed*.json")) if p.parent.name != "packings"]
    if not rows:
        print("no results under", OUT)
        return
    cells = {}
    for r in rows:
        cells.setdefault((r["N"], r["setting"]), []).append(r)
    order = list(SETTINGS)
    print(f"## Rearrangement statistics per setting (mean ± SEM over systems; {len(rows)} systems)\n")
    hdr = ["N", "setting", "systems", "no event > 1.1e-5 (sigma>=0)", "selectable (any drop, sigma>=0)"] + [
        q[1] for q in QUANTS]
    print("| " + " | ".join(hdr) + " |\n|" + "---|" * len(hdr))
    for (N, s) in sorted(cells, key=lambda c: (c[0], order.index(c[1]))):
        rs = cells[(N, s)]
        none = sum(r["n_events_qualifying"] == 0 for r in rs)
        sel = sum(bool(r["any_drop_qualifying"]) for r in rs)
        line = [str(N), s, str(len(rs)), f"{none}/{len(rs)}", f"{sel}/{len(rs)}"] + [
            _ms([r[q] for r in rs]) for q, _, _ in QUANTS]
        print("| " + " | ".join(line) + " |")
    # paired / two-sample tests against the paper's compression time step
    print("\n## Tests against comp005 (FIRE 2.0, compression dt 0.005) and hoomd_comp005 (dphi10: against default "
          "and hoomd_comp005), same seeds\n")
    print("| N | setting | vs | quantity | mean A | mean B | Welch p | paired (same seeds) mean diff ± SEM |")
    print("|---|---|---|---|---|---|---|---|")
    for (N, s) in sorted(cells):
        for ref in REFS.get(s, ("comp005", "hoomd_comp005")):
            if s == ref or (N, ref) not in cells:
                continue
            A = {r["seed"]: r for r in cells[(N, s)]}
            B = {r["seed"]: r for r in cells[(N, ref)]}
            fa = [sum(bool(r["any_drop_qualifying"]) for r in X.values()) for X in (A, B)]
            pf = sst.fisher_exact([[fa[0], len(A) - fa[0]], [fa[1], len(B) - fa[1]]]).pvalue
            print(f"| {N} | {s} | {ref} | selectable fraction | {fa[0]}/{len(A)} | {fa[1]}/{len(B)} | "
                  f"{pf:.3g} (Fisher) | - |")
            for q in ("phi_p002", "z", "rattler_fraction", "pe_per_particle", "G", "sigma0", "n_events_qualifying",
                      "n_d2min_spikes", "gamma_first_event", "mean_drop", "lowest_omega2"):
                a = np.array([A[k][q] for k in A], float)
                b = np.array([B[k][q] for k in B], float)
                a, b = a[np.isfinite(a)], b[np.isfinite(b)]
                p = sst.ttest_ind(a, b, equal_var=False).pvalue if len(a) > 1 and len(b) > 1 else float("nan")
                common = sorted(set(A) & set(B))
                dd = np.array([A[k][q] - B[k][q] for k in common], float)
                dd = dd[np.isfinite(dd)]
                pd = f"{dd.mean():+.3g} ± {dd.std(ddof=1) / np.sqrt(len(dd)):.2g} (n={len(dd)})" if len(dd) > 1 else "-"
                print(f"| {N} | {s} | {ref} | {q} | {a.mean() if len(a) else np.nan:.4g} | "
                      f"{b.mean() if len(b) else np.nan:.4g} | {p:.3g} | {pd} |")


    # cost per setting: FIRE iterations are exact (load-independent); CPU seconds are of a shared machine
    print("\n## Cost per setting (medians over seeds; iteration ratio against default of the same N and seeds)\n")
    print("| N | setting | systems | compression FIRE it | ratio | compression CPU s | shear FIRE it | ratio "
          "| shear CPU s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for (N, s) in sorted(cells, key=lambda c: (c[0], order.index(c[1]))):
        rs = cells[(N, s)]
        ref = {r["seed"]: r for r in cells.get((N, "default"), [])}
        common = [r for r in rs if r["seed"] in ref]

        def ratio(key, common=common, ref=ref):
            if not common:
                return "-"
            return f"{np.median([ref[r['seed']][key] / r[key] for r in common]):.2f}x"

        print(f"| {N} | {s} | {len(rs)} | {np.median([r['compress_iterations'] for r in rs]):.3g} | "
              f"{ratio('compress_iterations')} | {np.median([r['compress_cpu_s'] for r in rs]):.1f} | "
              f"{np.median([r['shear_iterations'] for r in rs]):.3g} | {ratio('shear_iterations')} | "
              f"{np.median([r['shear_cpu_s'] for r in rs]):.1f} |")
    # shear-only settings: the same packings as default, so the events can be compared frame by frame
    shear_only = [c for c in cells if c[1] != "default" and not SETTINGS[c[1]][0]]
    for (N, s) in sorted(shear_only):
        ref = {r["seed"]: r for r in cells.get((N, "default"), [])}
        print(f"\n## Events of {s} against default at N = {N} (same packings; PE drops > {EVENT:g})\n")
        print("| seed | event frames, default | event frames, " + s + " | same frames and sizes (4 digits) |")
        print("|---|---|---|---|")
        n_same = 0
        for r in sorted(cells[(N, s)], key=lambda r: r["seed"]):
            if r["seed"] not in ref:
                continue
            d = ref[r["seed"]]
            same = d["event_frames"] == r["event_frames"] and np.allclose(d["event_drops"], r["event_drops"],
                                                                          rtol=5e-4, atol=0)
            n_same += same
            print(f"| {r['seed']} | {d['event_frames']} | {r['event_frames']} | {'yes' if same else 'no'} |")
        print(f"\n{n_same} of {sum(r['seed'] in ref for r in cells[(N, s)])} packings with the same events.")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, nargs="*", default=[256], help="system sizes N")
    ap.add_argument("--settings", default="default", help=f"comma-separated, from {', '.join(SETTINGS)}")
    ap.add_argument("--seeds", default="1-8", help="seeds, e.g. 1-8 or 1,3,5")
    ap.add_argument("--summary", action="store_true", help="print the tables of the stored results")
    ap.add_argument("--quick", action="store_true", help="smoke test: N = 32, coarse steps")
    a = ap.parse_args(argv)
    if a.summary:
        summary()
        return
    ns = [32] if a.quick else a.n
    settings = a.settings.split(",")
    for N in ns:
        for seed in _seeds("1-2" if a.quick else a.seeds):
            for s in settings:
                t0 = time.perf_counter()
                r = run_system(N, seed, s, quick=a.quick)
                print(f"[{time.strftime('%H:%M:%S')}] N {N} seed {seed} {s}: events(sigma>=0) {r['n_events_qualifying']} "
                      f"all {r['n_events_all']} spikes {r['n_d2min_spikes']} phi {r['phi_p002']:.5f} "
                      f"sigma0 {r['sigma0']:.2e} compress {r['compress_cpu_s']:.0f} s shear {r['shear_cpu_s']:.0f} s "
                      f"({time.perf_counter() - t0:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
