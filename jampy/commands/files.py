"""export, frame, upgrade: snapshots for other programs, one frame analysed (logic:
:mod:`jampy.pipeline.snapshots`), kept files rewritten at the current format version (:mod:`jampy.io.upgrade`)."""

from __future__ import annotations

from pathlib import Path

from jampy import config as jconfig
from jampy.commands import command
from jampy.io.outputs import CommandFiles


def _export(args):
    """Extended-XYZ snapshots with per-particle columns, for OVITO and ASE."""
    from jampy.pipeline.snapshots import export_extxyz

    export_extxyz(args.nc, args.out, analysis=args.analysis, frame=args.frame, snapshots=args.snapshots, T=args.T)


def _frame(args):
    """One frame end to end, from shear.nc or any LAMMPS dump with a box (layout: :mod:`jampy.io.frame`)."""
    from jampy.pipeline.snapshots import analyse_frame_file

    print(analyse_frame_file(args.input, args.out, frame=args.frame, diameters=args.diameters, T_max=args.T_max))


def _upgrade(args):
    """Rewrite each file in place at its format's current version (checked: only what the upgrade adds changes)."""
    from jampy.io.upgrade import upgrade_file

    for p in args.paths:
        print(f"{p}: {'upgraded to the current format version' if upgrade_file(p) else 'current'}")


def add(sub) -> None:
    """Add this group's subcommands to ``sub``."""
    q = command(sub, "export", _export, "extended-XYZ snapshots (radius, c_i(T), vibrality, participation, "
                "D2min) for OVITO / ASE", nc=True, out="FILE.extxyz: one multi-frame file (ase.io.write); "
                "otherwise a directory of frameNNNNN.extxyz", force=True)
    q.add_argument("--analysis", help="its analysis.nc (event frame, critical-mode participation, D2min, window)")
    g = q.add_mutually_exclusive_group()
    g.add_argument("--frame", type=int, nargs="+", help="frames to export (default: the event frame t, else 0)")
    g.add_argument("--snapshots", action="store_true", help="every window snapshot of the analysis")
    q.add_argument("--T", type=jconfig.positive_int, nargs="+", default=[10, 50], help="horizons of the c_T<T> columns (tau)")
    q = command(sub, "frame", _frame, "analyse one frame (rattlers, Hessian, modes, vibrality, c_i(T))",
                out="file written: .npz (numpy) or .nc (netCDF4)", force=True)
    q.add_argument("input", help="shear.nc or a LAMMPS text dump")
    q.add_argument("--frame", type=int, default=0, help="frame index (negative counts from the end; default 0)")
    q.add_argument("--diameters", type=jconfig.positive_float, nargs="+",
                   help="diameter per LAMMPS type, required for a dump (a shear.nc holds its own)")
    q.add_argument("--T-max", type=jconfig.positive_int, default=100, help="horizons T = 1..T_max for c_i(T) (default 100)")
    q = command(sub, "upgrade", _upgrade, "rewrite kept files in place at the current format version (checked: "
                "nothing but what the upgrade adds changes)")
    q.add_argument("paths", nargs="+", help="records, league files, packing archives, shear.nc, minima.nc or "
                   "analysis.nc")


#: the write rule of each subcommand (:data:`jampy.cli.COMMAND_FILES`)
FILES = {
    "export": CommandFiles(inputs=("nc", "analysis"), outputs=("out",), folders={"out": ("frame*.extxyz",)},
                           other=("frame", "snapshots", "T", "force"),
                           folder_if=lambda a, d: Path(a.out).suffix not in (".extxyz", ".xyz")),
    "frame": CommandFiles(inputs=("input",), outputs=("out",), other=("frame", "diameters", "T_max", "force")),
    # rewrites its inputs in place, each through a temporary copy checked against the original (jampy.io.upgrade)
    "upgrade": CommandFiles(inputs=("paths",)),
}
