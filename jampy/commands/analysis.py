"""analyse, certify, analyse-window, report, record: one system's analysis, the ensemble report, records
(logic: :mod:`jampy.pipeline.jobs`, :mod:`jampy.report.build`)."""

from __future__ import annotations

from jampy import config as jconfig
from jampy.commands import command, load_cfg
from jampy.io.outputs import CommandFiles
from jampy.pipeline import jobs


def _report(args):
    from jampy.report import build

    formats = build.check_formats_option(args.formats)  # checked first, before the configuration is read
    build.report(load_cfg(args), args.analysis, args.out_dir, shear=args.shear, formats=formats,
                 league_md=args.league_md, log=args.log)


def add(sub) -> None:
    """Add this group's subcommands to ``sub``."""
    q = command(sub, "analyse", lambda a: jobs.analyse(load_cfg(a), a.nc, a.out, frames=a.frames, log=a.log),
                "per-system analysis of shear.nc -> analysis.nc", cfg=True, nc=True, out="analysis.nc written",
                log=True, force=True)
    q.add_argument("--frames", nargs="*", help="window chunks from `jampy analyse-window` (analysis.frames_per_job)")
    command(sub, "certify", lambda a: jobs.certify(load_cfg(a), a.nc, a.out, log=a.log), "every frame the analysis "
            "of shear.nc uses taken to a certified local minimum (or shown past an instability) -> minima.nc "
            "(analysis.minima: certified)", cfg=True, nc=True, out="minima.nc written", log=True, force=True)
    q = command(sub, "analyse-window", lambda a: jobs.analyse_window(load_cfg(a), a.nc, a.chunk, a.out, log=a.log),
                "diagonalise one chunk of a system's window frames (analysis.frames_per_job) -> .npz read by "
                "`jampy analyse --frames`", cfg=True, nc=True, out=".npz written", log=True, force=True)
    q.add_argument("--chunk", type=jconfig.non_negative_int, required=True, help="chunk index 0 .. n_chunks - 1")
    q = command(sub, "report", _report, "ensemble statistics, figures and report from analysis.nc files",
                cfg=True, log=True, force=True)
    q.add_argument("--analysis", nargs="+", required=True, help="analysis.nc (or analysed record, records.dir/seed<K>.nc) of every system")
    q.add_argument("--shear", nargs="*", help="shear.nc files (for snapshot figures)")
    q.add_argument("--out-dir", required=True, help="directory of report.md, the figures and the tables")
    q.add_argument("--formats", nargs="+", default=None, metavar="EXT",
                   help="file formats of every figure, png required (default: the configuration's report.formats, png pdf)")
    q.add_argument("--league-md", default=None, metavar="FILE",
                   help="the league table's league.md (rule league) to link from report.md")
    q = command(sub, "record", lambda a: jobs.record(load_cfg(a), a.nc, a.out, analysis=a.analysis,
                                                     compress_record=a.compress_record, benchmark=a.benchmark,
                                                     log=a.log),
                "compact per-system record to commit (records.dir/seed<K>.nc): the analysis without per-snapshot "
                "particle arrays, or the simulation stage alone", cfg=True, nc=True, out="record written (netCDF4)",
                log=True, force=True)
    q.add_argument("--analysis", help="its analysis.nc (analysis stage; without it: the simulation stage)")
    q.add_argument("--compress-record", help="its compress.tsv (compression steps and FIRE iterations)")
    q.add_argument("--benchmark", nargs="*", help="STAGE=FILE[,FILE...] Snakemake benchmark files "
                   "(stages prepare, jam, shear, analyse): the record keeps their CPU and wall time")


def _benchmark_files(args):
    return [f for b in (args.benchmark or []) for f in b.split("=", 1)[-1].split(",") if f]


#: the write rule of each subcommand (:data:`jampy.cli.COMMAND_FILES`)
FILES = {
    "analyse": CommandFiles(inputs=("config", "nc", "frames"), outputs=("out",), logs=("log",),
                            other=("config_json", "force")),
    "certify": CommandFiles(inputs=("config", "nc"), outputs=("out",), logs=("log",), other=("config_json", "force")),
    "analyse-window": CommandFiles(inputs=("config", "nc"), outputs=("out",), logs=("log",),
                                   other=("config_json", "chunk", "force")),
    "report": CommandFiles(inputs=("config", "analysis", "shear", "league_md"), folders={"out_dir": ("report.md",)},
                           logs=("log",), other=("config_json", "formats", "force")),
    "record": CommandFiles(inputs=("config", "nc", "analysis", "compress_record"), outputs=("out",), logs=("log",),
                           other=("config_json", "benchmark", "force"), implicit_inputs=_benchmark_files),
}
