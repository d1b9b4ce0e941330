"""Shared helpers of the simulation benchmarks (benchmarks/bench_*.py).

Runs jampy.simulate.runner.create/compress/shear in a scratch directory for a
modified copy of config.yaml, reads back the LAMMPS records and data files,
and computes packing observables (phi, pressure, non-rattler contact number).
"""

from __future__ import annotations

import io
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from jampy import config as jconfig  # noqa: E402
from jampy.simulate import runner as simulation  # noqa: E402
from jampy.io import shear_nc as trajectory  # noqa: E402
from jampy.geometry.box import Box  # noqa: E402
from jampy.physics.rattlers import find_rattlers  # noqa: E402

SCRATCH = Path(os.environ.get("JAMPY_BENCH_SCRATCH", ROOT / "benchmarks" / "out"))


deep_update = jconfig.merge  # over merged into base recursively (as Snakemake merges --configfile)


def make_cfg(overrides: dict | None = None, base: str = "config.yaml") -> dict:
    raw = yaml.safe_load((ROOT / base).read_text())
    return jconfig.validate(deep_update(raw, overrides or {}))


def workdir(name: str) -> Path:
    SCRATCH.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=name + "_", dir=SCRATCH))


def ensure_table(cfg: dict, wd: Path) -> Path:
    t = cfg["table"]
    path = wd / f"hertz_{t['spacing']}_{t['n_points']}.table"
    if not path.exists():
        simulation.make_table(cfg, path)
    return path


def child_cpu() -> float:
    """CPU seconds (user + sys) used so far by finished child processes (the lmp runs)."""
    import resource

    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_create(cfg, seed, wd, table=None):
    table = table or ensure_table(cfg, wd)
    out = wd / f"seed{seed}_initial.data"
    w = simulation.create(cfg, seed, table, out, wd / f"seed{seed}_create.log", log=io.StringIO())
    return out, w


def run_compress(cfg, seed, wd, data_in, tag="", table=None, script=None, extra=None):
    """Compress; returns (jammed data file, record dict, wall seconds)."""
    table = table or ensure_table(cfg, wd)
    out = wd / f"seed{seed}{tag}_jammed.data"
    rec = wd / f"seed{seed}{tag}_compress.tsv"
    c0 = child_cpu()
    if script is None:
        w = simulation.compress(cfg, seed, table, data_in, out, rec, wd / f"seed{seed}{tag}_compress.log", log=io.StringIO())
        r = trajectory.read_record(rec)
        r["_loop"] = loop_time(wd / f"seed{seed}{tag}_compress.log")
        r["_loopcpu"] = loop_cpu(wd / f"seed{seed}{tag}_compress.log")
        r["_cpu"] = child_cpu() - c0
        return out, r, w
    else:  # a benchmark variant of compress.lmp with extra -var's
        c = cfg["compression"]
        v = {"data_in": str(data_in), "data_out": str(out), "record": str(rec), "dphi": float(c["dphi"]),
             "p_target": float(c["p_target"]), "max_steps": c["max_steps"], "system": f"seed{seed}",
             **simulation._table_vars(cfg, table), **simulation._fire_vars(cfg, "compression"), **(extra or {})}
        w = run_script(script, v, wd / f"seed{seed}{tag}_compress.log")
    r = trajectory.read_record(rec)
    r["_loop"] = loop_time(wd / f"seed{seed}{tag}_compress.log")
    r["_loopcpu"] = loop_cpu(wd / f"seed{seed}{tag}_compress.log")
    r["_cpu"] = child_cpu() - c0
    return out, r, w


def run_shear(cfg, seed, wd, data_in, tag="", table=None):
    table = table or ensure_table(cfg, wd)
    dump = wd / f"seed{seed}{tag}_shear.dump"
    rec = wd / f"seed{seed}{tag}_shear.tsv"
    c0 = child_cpu()
    w = simulation.shear(cfg, seed, table, data_in, dump, rec, wd / f"seed{seed}{tag}_shear.log", log=io.StringIO())
    r = trajectory.read_record(rec)
    r["_cpu"] = child_cpu() - c0
    r["_loop"] = loop_time(wd / f"seed{seed}{tag}_shear.log")
    r["_loopcpu"] = loop_cpu(wd / f"seed{seed}{tag}_shear.log")
    return r, w


def _log_lines(lammps_log):
    """The whole LAMMPS log: the gzipped copy that jampy keeps after a successful run, else the file."""
    import gzip

    gz = Path(str(lammps_log) + ".gz")
    if gz.exists():
        with gzip.open(gz, "rt", errors="replace") as fh:
            return fh.read().splitlines()
    return Path(lammps_log).read_text().splitlines()


def loop_cpu(lammps_log) -> float:
    """CPU seconds inside the minimize loops: sum of LAMMPS 'Loop time' x its '% CPU use' (no start-up)."""
    t, last = 0.0, 0.0
    for line in _log_lines(lammps_log):
        if line.startswith("Loop time of "):
            last = float(line.split()[3])
        elif "% CPU use with" in line:
            t += last * float(line.split("%")[0]) / 100.0
    return t


def loop_time(lammps_log) -> float:
    """Sum of LAMMPS 'Loop time' of all minimize calls in a log (excludes start-up, table reading)."""
    t = 0.0
    for line in _log_lines(lammps_log):
        if line.startswith("Loop time of "):
            t += float(line.split()[3])
    return t


def run_script(script: Path, variables: dict, lammps_log) -> float:
    """Run a LAMMPS script that is not in lammps_inputs/ (benchmark variants)."""
    from jampy.simulate import lammps_env

    cmd = lammps_env.lmp_command(1) + ["-in", str(script), "-log", str(lammps_log), "-nocite",
                                       "-var", "inputs", str(simulation.inputs_dir())]
    for k, v in variables.items():
        cmd += ["-var", k, simulation._fmt(v)]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=lammps_env.lmp_environment(), capture_output=True, text=True)
    if p.returncode:
        raise RuntimeError(f"{script} failed ({p.returncode}):\n{p.stdout[-3000:]}")
    return time.perf_counter() - t0


def read_data(path):
    """Positions (N,2), types (N,), Box of a LAMMPS data file written by write_data."""
    lines = Path(path).read_text().splitlines()
    xlo = xhi = ylo = yhi = None
    xy = 0.0
    atoms = []
    k = 0
    while k < len(lines):
        s = lines[k].split()
        if len(s) >= 4 and s[2:4] == ["xlo", "xhi"]:
            xlo, xhi = float(s[0]), float(s[1])
        elif len(s) >= 4 and s[2:4] == ["ylo", "yhi"]:
            ylo, yhi = float(s[0]), float(s[1])
        elif len(s) >= 6 and s[3:6] == ["xy", "xz", "yz"]:
            xy = float(s[0])
        elif s and s[0] == "Atoms":
            k += 2
            while k < len(lines) and lines[k].strip():
                atoms.append(lines[k].split())
                k += 1
            continue
        k += 1
    a = np.array(atoms, dtype=float)
    order = np.argsort(a[:, 0])
    a = a[order]
    return a[:, 2:4].copy(), a[:, 1].astype(int), Box(xhi - xlo, yhi - ylo, xy)


def diameters_of(types, cfg):
    d = np.asarray(cfg["system"]["diameters"], dtype=float)
    return d[np.asarray(types) - 1]


def packing_stats(path, cfg) -> dict:
    """phi, pressure (numpy), non-rattler mean contact number z, rattler fraction."""
    from jampy.physics import hessian

    x, t, box = read_data(path)
    d = diameters_of(t, cfg)
    phi = np.pi / 4 * np.sum(d**2) / box.area
    ratt, info = find_rattlers(x, d, box, return_info=True)
    z = info["contacts"][~ratt].mean() if (~ratt).any() else 0.0
    st = hessian.virial_stress(x, d, box)
    return {"phi": float(phi), "p": st["pressure"], "z": float(z), "f_ratt": float(ratt.mean()), "N": len(x)}


def pe_drops(rec, thresh=1.1e-5):
    pe = rec["potential_energy"]
    d = np.diff(pe)
    drops = -d[d < -thresh]
    return drops


def machine_summary() -> str:
    try:
        ls = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        model = next((ln.split(":", 1)[1].strip() for ln in ls.splitlines() if ln.startswith("Model name")), "?")
    except Exception:
        model = platform.processor()
    import importlib.metadata as md
    return (f"{model}, nproc = {os.cpu_count()}, Python {platform.python_version()}, "
            f"LAMMPS wheel {md.version('lammps')}, numpy {np.__version__}, date {time.strftime('%Y-%m-%d %H:%M %Z')}")


def table_md(header, rows, fmt=None) -> str:
    fmt = fmt or {}
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for r in rows:
        cells = []
        for h, v in zip(header, r):
            if isinstance(v, float):
                cells.append(format(v, fmt.get(h, ".4g")))
            else:
                cells.append(str(v))
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


VARIANT = ROOT / "benchmarks" / "compress_variant.lmp"


def cached_packing(N: int, seed: int, *, dt=0.05, dphi=1e-3, phi_stop=None, phi_initial=0.6, p_target=0.02):
    """Packing made by create + compress (variant script when phi_stop is set), cached on disk.

    Returns (data file, info dict with walls and record) -- the info of the run that made it,
    or {"cached": True} when it was already on disk.
    """
    cache = SCRATCH / "packings"
    cache.mkdir(parents=True, exist_ok=True)
    name = f"N{N}_s{seed}_phi0{phi_initial}_dt{dt}_dphi{dphi}_" + (f"stop{phi_stop}" if phi_stop else f"p{p_target}")
    out = cache / (name + ".data")
    if out.exists():
        return out, {"cached": True}
    cfg = make_cfg({"system": {"n_particles": N, "phi_initial": phi_initial}, "fire": {"timestep": dt},
                    "compression": {"dphi": dphi, "p_target": p_target}})
    wd = workdir("pack_" + name)
    d0, w0 = run_create(cfg, seed, wd)
    extra = {"phi_stop": phi_stop} if phi_stop else {}
    d1, rec, w1 = run_compress(cfg, seed, wd, d0, script=VARIANT, extra=extra)
    Path(d1).replace(out)
    return out, {"cached": False, "wall_create": w0, "wall_compress": w1, "record": rec}


def phi_at_p(rec, p0, exponent=1.0):
    """Area fraction where the compression record's pressure first crosses p0, interpolating p**exponent
    linearly in phi (exponent 2/3: p^(2/3) is linear in phi for Hertzian disks, p ~ (phi - phi_J)^1.5)."""
    p, phi = rec["pressure"] ** exponent, rec["phi"]
    q = p0**exponent
    k = int(np.argmax(p > q))
    if p[k] <= q:
        return float("nan")
    if k == 0:
        return float(phi[0])
    return float(phi[k - 1] + (q - p[k - 1]) * (phi[k] - phi[k - 1]) / (p[k] - p[k - 1]))


def phi_at_p23(rec, p0):
    """:func:`phi_at_p` interpolating p^(2/3)."""
    return phi_at_p(rec, p0, exponent=2 / 3)


def phi_j_fit(rec, plo=1e-5, phi_hi=1e-3):
    """phi_J from a straight-line fit of p^(2/3) against phi over the steps with plo < p < phi_hi."""
    p, phi = rec["pressure"], rec["phi"]
    sel = (p > plo) & (p < phi_hi)
    if sel.sum() < 3:
        return float("nan")
    a, b = np.polyfit(phi[sel], p[sel] ** (2 / 3), 1)
    return float(-b / a)


def med(x):
    return float(np.median(np.asarray(x, dtype=float)))
