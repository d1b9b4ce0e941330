"""pair_style table resolution / spacing / interpolation vs the analytic Hertzian force.

Packing: jammed N = 1024 (seed 1; create + compress, FIRE dt = 0.05, dphi = 1e-3, p_target 0.02;
cached in benchmarks/out/packings). For each table variant (N_table in 2000, 20000, 100000, 400000;
spacing rsq / r; style linear / spline) and for pair_style lepton (analytic, LEPTON package):
  * per-pair force error on all contacts (compute pair/local dist force, matched to numpy pairs by atom ids),
    against F(r) = 2.5/s (1 - r/s)^1.5: max and rms absolute error, max relative error;
  * per-particle force error against jampy.hessian.forces (numpy analytic): max |dF_i| and rms per dof
    (compare with the FIRE tolerances f_tol = 1e-7 compression, 1e-8 shear);
  * energy error per particle;
  * cost of 2000 FIRE iterations (minimize 0 0 2000 2000, settings.lmp's FIRE settings, dt 0.05) from the
    same packing perturbed by Gaussian displacements (sd 1e-3): CPU time of this process, median of 7
    round-robin repeats over all variants after one warm-up round.

    python benchmarks/bench_potential.py [--quick]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from _common import cached_packing, diameters_of, machine_summary, make_cfg, read_data, table_md, workdir
from jampy.physics import hessian
from jampy.simulate import lammps_env
from jampy.physics import potential
from jampy.geometry.neighbors import contacts
from jampy.simulate.table import pair_commands, write_table


def _spec(**kw):
    """The schema's default table settings (defaults live only there), with some replaced."""
    import dataclasses

    from jampy import config as _jc
    from jampy.simulate.runner import table_spec as _ts

    cfg = _jc.validate({"run_name": "t", "system": {"n_particles": 64}, "compression": {}, "shear": {}, "fire": {},
                        "table": {}})
    return dataclasses.replace(_ts(cfg), **kw)


DIAM = (1.0, 1.4)  # the paper's diameters (method.md section 1), explicit as the table writer requires


FIRE = ["min_style fire", "min_modify integrator eulerimplicit tmax 10.0 tmin 0.02 vdfmax 2000 halfstepback yes",
        "timestep 0.005"]


def lammps_instance(data, pair_cmds):
    lmp = lammps_env.lammps()
    for c in ["units lj", "dimension 2", "atom_style atomic", "boundary p p p", "atom_modify map array sort 0 0.0",
              f"read_data {data}", *pair_cmds, "neighbor 0.3 bin", "neigh_modify delay 0 every 1 check yes",
              "fix plane all enforce2d", *FIRE, "thermo_style custom step pe fnorm", "thermo_modify norm no", "thermo 100000",
              "compute pl all pair/local dist force", "compute pp all property/local patom1 patom2"]:
        lmp.command(c)
    return lmp


def lepton_cmds(d=(1.0, 1.4)):
    cmds = [f"pair_style lepton {max(d)}"]
    for ti in (1, 2):
        for tj in (ti, 2):
            if tj < ti:
                continue
            s = 0.5 * (d[ti - 1] + d[tj - 1])
            cmds.append(f'pair_coeff {ti} {tj} "(1-r/{s!r})^2.5" {s!r}')
    return cmds


def evaluate(lmp, ref):
    """Force errors of the LAMMPS instance at the packing positions."""
    from lammps import LMP_STYLE_LOCAL, LMP_TYPE_ARRAY

    lmp.command("run 0")
    nat = lmp.get_natoms()
    ids = lmp.numpy.extract_atom("id")[:nat]
    f = np.array(lmp.numpy.extract_atom("f")[:nat, :2])
    f_sorted = f[np.argsort(ids)]
    pl = np.array(lmp.numpy.extract_compute("pl", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY))
    pp = np.array(lmp.numpy.extract_compute("pp", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY)).astype(np.int64)
    a, b = np.minimum(pp[:, 0], pp[:, 1]) - 1, np.maximum(pp[:, 0], pp[:, 1]) - 1
    key = a * nat + b
    sel = np.isin(key, ref["key"])
    order = np.argsort(key[sel])
    dist, force = pl[sel, 0][order], pl[sel, 1][order]
    k_sorted = key[sel][order]
    assert np.array_equal(k_sorted, ref["key_sorted"]), "pair/local pairs do not match the numpy contacts"
    assert np.max(np.abs(dist - ref["r_sorted"])) < 1e-9, "pair distance mismatch"
    Fa = potential.force(dist, ref["s_sorted"])
    dF = force - Fa
    dFi = f_sorted - ref["f"]
    pe = lmp.get_thermo("pe")
    return {"pair_max": np.max(np.abs(dF)), "pair_rms": np.sqrt(np.mean(dF**2)),
            "pair_rel": np.max(np.abs(dF) / Fa), "part_max": np.max(np.linalg.norm(dFi, axis=1)),
            "part_rms": np.sqrt(np.mean(dFi**2)), "de": abs(pe - ref["pe"]) / nat}


DECADES = [(1e-7, 1e-6), (1e-6, 1e-5), (1e-5, 1e-4), (1e-4, 1e-3), (1e-3, 1e-2), (1e-2, 1e-1)]


def tiny_overlap_errors(lmp, wd, tag, npts=400):
    """Max relative force error of the 1-1 (s = 1) interaction per decade of overlap 1 - r/s (pair_write)."""
    out = []
    for k, (lo, hi) in enumerate(DECADES):
        f = wd / f"pw_{tag}_{k}.txt"
        if f.exists():
            f.unlink()
        lmp.command(f"pair_write 1 1 {npts} r {1 - hi!r} {1 - lo!r} {f} PW")
        rows = [ln.split() for ln in f.read_text().splitlines()]
        a = np.array([[float(x) for x in r[1:4]] for r in rows if len(r) == 4 and r[0].isdigit()])
        r, fr = a[:, 0], a[:, 2]
        fa = potential.force(r, 1.0)
        out.append(float(np.max(np.abs(fr - fa) / fa)))
    return out


def time_fire(lmp, x_pert, n_it=2000):
    """(CPU seconds per FIRE iteration, wall seconds per iteration, iterations) of one minimize call."""
    nat = lmp.get_natoms()
    ids = lmp.numpy.extract_atom("id")[:nat]
    x = lmp.numpy.extract_atom("x")
    x[:nat, :2] = x_pert[ids - 1]
    lmp.numpy.extract_atom("v")[:nat, :] = 0.0
    s0 = lmp.get_thermo("step")
    c0, t0 = time.process_time(), time.perf_counter()
    lmp.command(f"minimize 0.0 0.0 {n_it} {n_it}")
    c1, t1 = time.process_time(), time.perf_counter()
    n = max(1, int(lmp.get_thermo("step") - s0))
    return (c1 - c0) / n, (t1 - t0) / n, n


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    N, sizes, n_it, reps = 1024, [2000, 20000, 100000, 400000], 2000, 7
    if a.quick:
        N, sizes, n_it, reps = 64, [2000, 100000], 500, 2
    print(f"# bench_potential: {machine_summary()}")
    data, info = cached_packing(N, 1, dt=0.05, dphi=1e-3)
    cfg = make_cfg({"system": {"n_particles": N}})
    x, t, box = read_data(data)
    d = diameters_of(t, cfg)
    i, j, dr, r, s = contacts(x, d, box)
    key = i * N + j
    o = np.argsort(key)
    from jampy.physics.potential import energy
    ref = {"key": key, "key_sorted": key[o], "r_sorted": r[o], "s_sorted": s[o], "f": hessian.forces(x, d, box),
           "pe": float(np.sum(energy(r, s)))}
    ov = 1 - r / s
    print(f"# packing {data.name}: N = {N}, {len(r)} contacts, overlap 1-r/s: min {ov.min():.3g}, median "
          f"{np.median(ov):.3g}, max {ov.max():.3g}; {np.sum(ov < 1e-4)} contacts with overlap < 1e-4; "
          f"rms analytic force per dof {np.sqrt(np.mean(ref['f']**2)):.3g}; median pair force "
          f"{np.median(potential.force(r, s)):.3g}")
    rng = np.random.default_rng(0)
    x_pert = x + rng.normal(0, 1e-3, x.shape)
    wd = workdir(f"potential_N{N}")
    variants = [(n, sp, st) for n in sizes for sp in ("rsq", "r") for st in ("linear", "spline")]
    rows = []
    results, tiny = {}, {}
    for n, sp, st in variants + [("lepton",) * 3]:
        if n == "lepton":
            cmds, label = lepton_cmds(), ("lepton", "-", "analytic")
        else:
            spec = _spec(n_points=n, style=st, spacing=sp)
            path = wd / f"hertz_{sp}_{n}.table"
            if not path.exists():
                write_table(path, spec, diameters=DIAM)
            cmds, label = pair_commands(path, spec, diameters=DIAM), (n, sp, st)
        lmp = lammps_instance(data, cmds)
        results[label] = [lmp, evaluate(lmp, ref), [], []]
        tiny[label] = tiny_overlap_errors(lmp, wd, "_".join(map(str, label)))
    # timing: round robin over the variants (fair under a fluctuating load), CPU time of this process
    for rep in range(reps + 1):
        for _label, r in results.items():
            c, w, nits = time_fire(r[0], x_pert, n_it)
            if rep > 0:  # first round = warm-up
                r[2].append(c)
                r[3].append(w)
        print(f"#  timing round {rep} done ({nits} it per call)", flush=True)
    for r in results.values():
        r[0].close()
    t_lep = np.median(results[("lepton", "-", "analytic")][2])
    t_def = np.median(results.get((100000, "rsq", "spline"), results[("lepton", "-", "analytic")])[2])
    for label, (_, e, tc, tw) in results.items():
        tpi = np.median(tc)
        rows.append([*label, e["pair_max"], e["pair_rms"], e["pair_rel"], e["part_max"], e["part_rms"], e["de"],
                     1e6 * tpi, 1e6 * np.median(tw), tpi / t_def, tpi / t_lep])
    hdr = ["N_table", "spacing", "style", "pair |dF| max", "pair dF rms", "pair max rel", "particle |dF_i| max",
           "particle rms/dof", "|dE|/N", "CPU us/FIRE it", "wall us/it", "cost / default", "cost / lepton"]
    print(f"\n## Hertzian force error on the jammed N = {N} packing and FIRE cost ({n_it} it, median of {reps})")
    print(table_md(hdr, rows, dict.fromkeys(hdr[3:9], ".2e") | {"CPU us/FIRE it": ".1f", "wall us/it": ".1f", "cost / default": ".3f",
                                                            "cost / lepton": ".3f"}))
    print("(default = 100000 rsq spline; FIRE tolerances: rms force per dof 1e-7 (compression), 1e-8 (shear))")
    print("\n## Max relative force error |F_table - F| / F of the AA (s = 1) table per decade of overlap 1 - r/s "
          "(pair_write, 400 points per decade)")
    hdr = ["N_table", "spacing", "style"] + [f"[{lo:.0e},{hi:.0e})" for lo, hi in DECADES]
    print(table_md(hdr, [[*k, *v] for k, v in tiny.items()], dict.fromkeys(hdr[3:], ".1e")))


if __name__ == "__main__":
    main()
