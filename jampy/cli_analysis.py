"""Analysis subcommands of the ``jampy`` CLI: analyse, report, frame."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np


from .cli import _load_cfg as _cfg
from .cli import _open_log as _log


def cmd_analyse(args):
    from .analysis import analyse_system

    cfg = _cfg(args)
    with _log(args.log) as log:
        s = analyse_system(args.nc, cfg, args.out, log=log, label=Path(args.nc).parent.name)
        print(json.dumps(s), file=log, flush=True)


def cmd_report(args):
    from . import ensemble

    cfg = _cfg(args)
    out = Path(args.out_dir)
    with _log(args.log) as log:
        t0 = time.perf_counter()
        summary = ensemble.summarise(args.analysis, out)
        print(f"[{time.strftime('%H:%M:%S')}] ensemble statistics of {len(args.analysis)} systems "
              f"({summary['stats']['n_ok']} analysed) in {time.perf_counter() - t0:.1f} s", file=log, flush=True)
        from . import figures, report

        shear = {int(Path(p).parent.name.removeprefix("seed")): p for p in (args.shear or [])}
        figs = figures.make_all(summary, cfg, shear, out)
        print(f"[{time.strftime('%H:%M:%S')}] {len(figs)} figures", file=log, flush=True)
        report.write_report(summary, cfg, figs, out)
        print(f"[{time.strftime('%H:%M:%S')}] wrote {out / 'report.md'}", file=log, flush=True)


def cmd_frame(args):
    """One frame end to end, from shear.nc or any LAMMPS dump with a box."""
    from . import analysis
    from .config import ConfigError

    path = Path(args.input)
    if path.suffix == ".nc":
        from .trajectory import ShearTrajectory

        with ShearTrajectory(path) as tr:
            if not -tr.n_frames <= args.frame < tr.n_frames:
                raise ConfigError(f"--frame {args.frame}: {path} has {tr.n_frames} frames")
            pos, box = tr.frame(args.frame)
            diam = tr.diameters
    else:
        from .dump import read_frames

        frs = read_frames(path)
        if not -len(frs) <= args.frame < len(frs):
            raise ConfigError(f"--frame {args.frame}: {path} has {len(frs)} frames")
        fr = frs[args.frame]
        pos, box = fr.positions, fr.box
        d = np.asarray(args.diameters, dtype=float)
        if fr.types.max() > len(d):
            raise ConfigError(f"--diameters {args.diameters}: dump has types up to {fr.types.max()}")
        diam = d[fr.types - 1]
    T = np.arange(1, args.T_max + 1, dtype=float)
    t0 = time.perf_counter()
    fa = analysis.analyse_frame(pos, diam, box, T)
    dt = time.perf_counter() - t0
    np.savez_compressed(args.out, rattlers=fa.rattlers, omega2=fa.omega2, c=fa.c, vibrality=fa.vibrality, T=T,
                        positions=pos, diameters=diam, box=[box.lx, box.ly, box.xy])
    nontriv = np.sort(fa.omega2)[2:4]
    print(f"{path} frame {args.frame}: N = {len(pos)}, {fa.rattlers.sum()} rattlers, lowest non-trivial omega^2 "
          f"{nontriv}, {fa.n_unstable} negative modes; {dt:.2f} s; wrote {args.out}")


def add_subcommands(sub):
    def cfg_args(q):
        g = q.add_mutually_exclusive_group(required=True)
        g.add_argument("--config")
        g.add_argument("--config-json")

    q = sub.add_parser("analyse", help="per-system analysis of shear.nc -> analysis.nc")
    cfg_args(q)
    q.add_argument("--nc", required=True, help="shear.nc of one system")
    q.add_argument("--out", required=True, help="analysis.nc written")
    q.add_argument("--log")
    q.set_defaults(func=cmd_analyse)

    q = sub.add_parser("report", help="ensemble statistics, figures and report from analysis.nc files")
    cfg_args(q)
    q.add_argument("--analysis", nargs="+", required=True)
    q.add_argument("--shear", nargs="*", help="shear.nc files (for snapshot figures)")
    q.add_argument("--out-dir", required=True)
    q.add_argument("--log")
    q.set_defaults(func=cmd_report)

    q = sub.add_parser("frame", help="analyse one frame (rattlers, Hessian, modes, vibrality, c_i(T))")
    q.add_argument("input", help="shear.nc or a LAMMPS text dump")
    q.add_argument("--frame", type=int, default=0)
    q.add_argument("--diameters", type=float, nargs="+", default=[1.0, 1.4], help="per LAMMPS type (dumps)")
    q.add_argument("--T-max", type=int, default=100)
    q.add_argument("--out", required=True, help=".npz written")
    q.set_defaults(func=cmd_frame)
