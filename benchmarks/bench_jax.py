"""The same FIRE relaxation in JAX (CPU, float64, 1 thread) against the LAMMPS path.

Packing: the jammed N = 1024 packing of bench_potential.py (seed 1), perturbed by Gaussian displacements
of sd 1e-3 (rng seed 0). Potential: Hertzian U = (1 - r/s)^2.5 (jax_md.energy.soft_sphere_neighbor_list with
epsilon = alpha = 2.5, sigma = contact distances; neighbour skin 0.3 as in hertz.lmp). FIRE: a jax
re-implementation of LAMMPS' min_style fire as jampy configures it (integrator eulerimplicit, halfstepback,
initialdelay, delaystep 20, dtgrow 1.1, dtshrink 0.5, alpha0 0.25, alphashrink 0.99, dmax 0.1,
dt_max = 0.05, dt_start = dt_max / tmax = 0.005, tmin 0.02), because jax_md.minimize.fire_descent
differs (velocity Verlet, no half step back, and F_norm = sqrt(|F|^2 + 1e-6) in its mixing step, which
is not scale-free at |F| ~ 1e-6..1e-8); fire_descent is timed per iteration as well.
Convergence: exactly fire.lmp's rule with the shear tolerances (|F| < 1e-8 sqrt(2N), then 100 more
iterations from a fresh FIRE state, dE/N < 1e-10; up to 5 rounds).

    python benchmarks/bench_jax.py [--quick]
"""

from __future__ import annotations

import os

os.environ.setdefault("JAX_ENABLE_X64", "1")
os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")
os.environ.setdefault("JAX_PLATFORMS", "cpu")

import argparse
import time

import numpy as np

from _common import cached_packing, machine_summary, make_cfg, read_data, table_md, workdir
from jampy.simulate import lammps_env
from jampy.simulate import runner as simulation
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


F_TOL, E_TOL, CHECK, ROUNDS = 1e-8, 1e-10, 100, 5
DTMAX, TMAX, TMIN = 0.05, 10.0, 0.02


def lammps_side(data, x_pert, wd, n_it, reps):
    spec = _spec()
    path = wd / "hertz.table"
    write_table(path, spec, diameters=DIAM)
    lmp = lammps_env.lammps()
    N = None
    for c in ["units lj", "dimension 2", "atom_style atomic", "boundary p p p", "atom_modify map array sort 0 0.0",
              f"read_data {data}", *pair_commands(path, spec, diameters=DIAM), "neighbor 0.3 bin",
              "neigh_modify delay 0 every 1 check yes", "fix plane all enforce2d", "min_style fire",
              f"min_modify integrator eulerimplicit tmax {TMAX} tmin {TMIN} vdfmax 2000 halfstepback yes",
              f"timestep {DTMAX / TMAX}", "thermo_style custom step pe fnorm", "thermo_modify norm no", "thermo 100000"]:
        lmp.command(c)
    N = lmp.get_natoms()
    ids = lmp.numpy.extract_atom("id")[:N]

    def reset():
        lmp.numpy.extract_atom("x")[:N, :2] = x_pert[ids - 1]
        lmp.numpy.extract_atom("v")[:N, :] = 0.0

    per_it = []
    for _ in range(reps):
        reset()
        s0 = lmp.get_thermo("step")
        t0 = time.process_time()
        lmp.command(f"minimize 0.0 0.0 {n_it} {n_it}")
        per_it.append((time.process_time() - t0) / (lmp.get_thermo("step") - s0))
    for k, v in {"fire_ftol_norm": F_TOL * np.sqrt(2 * N), "fire_etol": E_TOL, "fire_check": CHECK,
                 "fire_maxiter": 1000000, "fire_rounds": ROUNDS, "fire_strict": 0}.items():
        lmp.command(f"variable {k} equal {float(v):.17g}")
    lmp.command('variable fire_context string "bench"')
    conv = []
    for _ in range(reps):
        reset()
        lmp.command("variable fire_round delete")
        t0 = time.process_time()
        lmp.command(f"include {simulation.inputs_dir() / 'fire.lmp'}")
        w = time.process_time() - t0
        conv.append((w, int(lmp.extract_variable("fire_iters")), int(lmp.extract_variable("fire_ok")),
                     lmp.get_thermo("pe"), float(lmp.extract_variable("fire_frms"))))
    lmp.close()
    return float(np.median(per_it)), conv


def jax_side(x0, box_l, species, n_it, reps):
    import jax
    import jax.numpy as jnp
    from jax import lax
    from jax_md import energy, minimize, space

    disp, shift = space.periodic(box_l)
    sig = jnp.array([[1.0, 1.2], [1.2, 1.4]])
    nbr_fn, e_fn = energy.soft_sphere_neighbor_list(disp, box_l, species=jnp.array(species), sigma=sig,
                                                    epsilon=2.5, alpha=2.5, dr_threshold=0.3)
    R0 = jnp.array(np.mod(x0, box_l))
    nbrs0 = nbr_fn.allocate(R0, extra_capacity=64)
    grad = jax.grad(e_fn)
    n = R0.shape[0]
    ftol2 = (F_TOL * np.sqrt(2 * n)) ** 2
    dt0 = DTMAX / TMAX

    def force(R, nb):
        return -grad(R, nb)

    def init(R, nb):
        return {"R": R, "V": jnp.zeros_like(R), "F": force(R, nb), "dt": jnp.array(dt0), "dtv": jnp.array(dt0),
                    "alpha": jnp.array(0.25), "since_neg": jnp.array(0), "it": jnp.array(0), "nb": nb}

    def step(s):
        # one LAMMPS min_fire iteration (eulerimplicit, halfstepback, initialdelay, delaystep 20)
        R, V, F, dt, alpha = s["R"], s["V"], s["F"], s["dt"], s["alpha"]
        it = s["it"] + 1
        vdotf = jnp.sum(V * F)
        pos = vdotf > 0
        since_neg = jnp.where(pos, s["since_neg"] + 1, 0)
        grow = pos & (since_neg > 20)
        shrink = (~pos) & (it >= 20) & (dt * 0.5 >= TMIN * dt0)
        dt_new = jnp.where(grow, jnp.minimum(dt * 1.1, DTMAX), jnp.where(shrink, dt * 0.5, dt))
        alpha = jnp.where(grow, alpha * 0.99, jnp.where(shrink, 0.25, alpha))
        R = jnp.where(pos, R, R - 0.5 * s["dtv"] * V)
        V = jnp.where(pos, V, 0.0)
        vmax = jnp.max(jnp.abs(V))
        dtv = jnp.where(dt_new * vmax > 0.1, 0.1 / jnp.maximum(vmax, 1e-300), dt_new)
        V = V + dtv * F
        vv, ff = jnp.sum(V * V), jnp.sum(F * F)
        scale2 = jnp.where(ff <= 1e-20, 0.0, alpha * jnp.sqrt(vv / jnp.maximum(ff, 1e-300)))
        V = jnp.where(pos, (1 - alpha) * V + scale2 * F, V)
        R = R + dtv * V
        nb = s["nb"].update(R)
        return {"R": R, "V": V, "F": force(R, nb), "dt": dt_new, "dtv": dtv, "alpha": alpha, "since_neg": since_neg, "it": it, "nb": nb}

    @jax.jit
    def fixed(R, nb):
        return lax.fori_loop(0, n_it, lambda _, s: step(s), init(R, nb))

    @jax.jit
    def converge(R, nb):
        def to_ftol(R, nb):
            s = lax.while_loop(lambda s: (jnp.sum(s["F"] ** 2) >= ftol2) & (s["it"] < 1000000), step, init(R, nb))
            return s

        def round_(c):
            R, nb, total, _, _, k, _ = c
            s = to_ftol(R, nb)
            ea = e_fn(s["R"], s["nb"])
            s2 = lax.fori_loop(0, CHECK, lambda _, t: step(t), init(s["R"], s["nb"]))
            eb = e_fn(s2["R"], s2["nb"])
            fn2 = jnp.sum(s2["F"] ** 2)
            ok = (fn2 < ftol2) & (jnp.abs(eb - ea) / n < E_TOL)
            return (s2["R"], s2["nb"], total + s["it"] + s2["it"], ok, eb, k + 1, fn2)

        c0 = (R, nb, jnp.array(0), jnp.array(False), jnp.array(0.0), jnp.array(0), jnp.array(0.0))
        return lax.while_loop(lambda c: (~c[3]) & (c[5] < ROUNDS), round_, c0)

    fd_init, fd_apply = minimize.fire_descent(lambda R, neighbor: e_fn(R, neighbor), shift, dt_start=dt0,
                                              dt_max=DTMAX, n_min=20, alpha_start=0.25)

    @jax.jit
    def jaxmd_fixed(R, nb):
        def body(_, c):
            st, nb = c
            st = fd_apply(st, neighbor=nb)
            return st, nb.update(st.position)
        return lax.fori_loop(0, n_it, body, (fd_init(R, neighbor=nb), nb))

    out = {}
    for name, fn in (("fixed", fixed), ("jaxmd", jaxmd_fixed)):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(R0, nbrs0))
        comp = time.perf_counter() - t0
        ts = []
        for _ in range(reps):
            t0 = time.process_time()
            jax.block_until_ready(fn(R0, nbrs0))
            ts.append((time.process_time() - t0) / n_it)
        out[name] = (float(np.median(ts)), comp)
    t0 = time.perf_counter()
    c = jax.block_until_ready(converge(R0, nbrs0))
    comp = time.perf_counter() - t0
    conv = []
    for _ in range(reps):
        t0 = time.process_time()
        c = jax.block_until_ready(converge(R0, nbrs0))
        conv.append((time.process_time() - t0, int(c[2]), int(c[3]), float(c[4]), float(np.sqrt(c[6] / (2 * n)))))
    overflow = bool(c[1].did_buffer_overflow)
    out["converge"] = (conv, comp, overflow)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    N, n_it, reps = 1024, 2000, 3
    if a.quick:
        N, n_it, reps = 64, 500, 2
    import jax
    print(f"# bench_jax: {machine_summary()}, jax {jax.__version__}, XLA_FLAGS={os.environ['XLA_FLAGS']}")
    data, _ = cached_packing(N, 1, dt=0.05, dphi=1e-3)
    make_cfg({"system": {"n_particles": N}})
    x, t, box = read_data(data)
    assert box.xy == 0 and abs(box.lx - box.ly) < 1e-12
    x_pert = x + np.random.default_rng(0).normal(0, 1e-3, x.shape)
    wd = workdir(f"jax_N{N}")
    lmp_it, lmp_conv = lammps_side(data, x_pert, wd, n_it, reps)
    jx = jax_side(x_pert, box.lx, t - 1, n_it, reps)
    conv, comp, overflow = jx["converge"]
    print(f"\n## FIRE relaxation of the perturbed jammed N = {N} packing (CPU time of this process, 1 thread each; medians of {reps})")
    hdr = ["code", "CPU us / FIRE it", "ratio vs LAMMPS", "converged: CPU s", "FIRE it", "ok", "final PE", "rms F/dof",
           "jit compile wall s"]
    lw = [c[0] for c in lmp_conv]
    jw = [c[0] for c in conv]
    rows = [["LAMMPS table (fire.lmp)", 1e6 * lmp_it, 1.0, float(np.median(lw)), lmp_conv[0][1], lmp_conv[0][2],
             f"{lmp_conv[0][3]:.12g}", lmp_conv[0][4], "-"],
            ["JAX, LAMMPS-FIRE clone", 1e6 * jx["fixed"][0], jx["fixed"][0] / lmp_it, float(np.median(jw)),
             conv[0][1], conv[0][2], f"{conv[0][3]:.12g}", conv[0][4], f"{jx['fixed'][1]:.1f} / {comp:.1f}"],
            ["JAX-MD fire_descent", 1e6 * jx["jaxmd"][0], jx["jaxmd"][0] / lmp_it, "-", "-", "-", "-", "-",
             f"{jx['jaxmd'][1]:.1f}"]]
    print(table_md(hdr, rows, {"CPU us / FIRE it": ".1f", "ratio vs LAMMPS": ".2f", "converged: CPU s": ".3f",
                               "rms F/dof": ".2e"}))
    print(f"(converged-run CPU per iteration: LAMMPS {1e6 * np.median(lw) / lmp_conv[0][1]:.1f} us, "
          f"JAX {1e6 * np.median(jw) / conv[0][1]:.1f} us; neighbour-list overflow in JAX: {overflow})")


if __name__ == "__main__":
    main()
