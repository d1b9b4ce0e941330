"""pack, unpack, claims, paired, records, flow-check, stride-study: kept packings and records
(logic: :mod:`jampy.pipeline.jobs`, :mod:`jampy.pipeline.paired`, :mod:`jampy.report.records`,
:mod:`jampy.pipeline.record`, :mod:`jampy.pipeline.stride`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from jampy import config as jconfig
from jampy.commands import add_cfg, command, load_cfg
from jampy.io.outputs import CommandFiles
from jampy.pipeline import jobs


def _pack(args):
    out = jobs.pack(load_cfg(args), args.out, args.run_dir, args.seed)
    print(f"jampy pack: wrote {out} (seed {args.seed})")


def _unpack(args):
    written = jobs.unpack(load_cfg(args), args.archive, args.run_dir, args.seed)
    print(f"jampy unpack: {args.archive} -> " + ", ".join(str(w) for w in written))


def _claims(args):
    from jampy.pipeline.paired import claims, format_claims

    print(format_claims(claims(args.dir), args.format))


def _paired(args):
    from jampy.pipeline.paired import compare_minima, format_minima

    print(format_minima(compare_minima(args.a, args.b), args.format, label_a=args.a, label_b=args.b))


#: the options of ``jampy records`` that :func:`jampy.report.records.records` takes, by the same names
_RECORDS_OPTIONS = ("format", "no_headings", "section", "figure", "headline_figure", "report", "league", "by_flow",
                    "against", "update", "frame_tolerance")


def _records(args):
    from jampy.report.records import records

    records(args.dir, **{k: getattr(args, k) for k in _RECORDS_OPTIONS})


def _flow_check(args):
    from jampy.pipeline.record import flow_check

    flow_check(args.records, max_steps=args.max_steps, force=args.force)


def _stride_study(args):
    from jampy.pipeline.stride import stride_study

    print(stride_study(args.path, strides=args.strides))


def _add_records(sub) -> None:
    """``jampy records``: the records of a folder and what is drawn or rebuilt from them."""
    q = command(sub, "records", _records, "the records of a folder set against the paper: its main-text "
                "statements beside ours, event and packing statistics, every system (docs/results/reproduction.md)",
                force=True)
    q.add_argument("dir", nargs="?", default="reproduction", help="folder of seed<K>.nc records (default reproduction)")
    q.add_argument("--format", choices=("text", "markdown"), default="text", help="plain text with aligned columns "
                   "(default) or Markdown tables, each with its heading")
    from jampy.pipeline.record import RECORDS_SECTIONS

    q.add_argument("--section", nargs="+", choices=tuple(RECORDS_SECTIONS), metavar="NAME", help="print only these "
                   "parts: " + ", ".join(f"{k} ({v})" for k, v in RECORDS_SECTIONS.items()))
    q.add_argument("--no-headings", action="store_true", help="leave the headings out (a part to include under a "
                   "page's own headings, docs/results/_tables/)")
    q.add_argument("--figure", metavar="OUT_DIR", help="also draw figure S1 of every record (stress-strain curves "
                   "with their events, the sigma_xy(0) histogram) to OUT_DIR/records_stress_strain.{png,pdf} and CSVs")
    q.add_argument("--headline-figure", metavar="PNG", help="only draw figure 3 of the analysed records (the "
                   "rearranger's rank against dgamma), a small PNG for a page (docs/_static/headline.png)")
    q.add_argument("--report", metavar="OUT_DIR", help="only rebuild the ensemble report (report.md, every figure, "
                   "ranks.csv and the other tables of `jampy report`) from the analysed records, with the "
                   "configuration they record: no configuration file needed")
    q.add_argument("--league", metavar="OUT_DIR", help="only rebuild the league table of predictors (league.md, "
                   "league.png, league.csv of `jampy league`) from the analysed records and their seed<K>.league.nc, "
                   "with the configuration they record")
    q.add_argument("--against", metavar="DIR", help="a second folder of records: compare the two seed by seed "
                   "(paired differences B - A, the same events, FIRE iteration ratios)")
    q.add_argument("--update", metavar="FILE", help="also rewrite the generated parts of a Markdown file: the lines "
                   "between '<!-- begin: records -->' and '<!-- end: records -->', and the row of this N in the "
                   "table after '<!-- rows: size trend -->'")
    q.add_argument("--by-flow", action="store_true", help="compare the records whose frame t is a minimum with "
                   "those whose frame t is not (frame_t_flow): the event-frame numbers and every rank-curve cell, in "
                   "units of the combined SEM")
    q.add_argument("--frame-tolerance", type=jconfig.non_negative_int, help="with --against: two events are the same if their frames "
                   "differ by at most this many AQS steps (default jampy.pipeline.compare.FRAME_TOLERANCE, 2)")


def add(sub) -> None:
    """Add this group's subcommands to ``sub``."""
    packing = argparse.ArgumentParser(add_help=False)
    add_cfg(packing)
    packing.add_argument("--seed", type=jconfig.positive_int, required=True, help="the system's seed")
    packing.add_argument("--run-dir", required=True, help="the run's folder (results/<run_name>)")
    command(sub, "pack", _pack, "a jammed packing kept for later (records.packings/seed<K>.packing.tar.gz): "
            "jammed.data, compress.tsv and their benchmarks, to go on without the compression",
            out="archive written (.tar.gz)", force=True, parents=[packing])
    q = command(sub, "unpack", _unpack, "restore a packing archive into the run's folder (checked: seed, "
                "simulation configuration, SHA-256 of every file; never over an existing file)", parents=[packing])
    q.add_argument("--archive", required=True, help="records.packings/seed<K>.packing.tar.gz")
    q = command(sub, "claims", _claims, "the paper's main-text claims tested on a folder of analysed records, "
                "each by a stated rule with paired statistics over systems")
    q.add_argument("dir", nargs="?", default="reproduction", help="folder of seed<K>.nc records (default reproduction)")
    q.add_argument("--format", choices=("text", "markdown"), default="text", help="output format (default text)")
    q = command(sub, "paired", _paired, "two analyses of the same systems paired by seed (e.g. FIRE's frames and "
                "certified minima): event-frame numbers and rank curves as paired differences with paired SEMs")
    q.add_argument("a", help="folder of the first analysis' records (the difference is b - a)")
    q.add_argument("b", help="folder of the second analysis' records")
    q.add_argument("--format", choices=("text", "markdown"), default="text", help="output format (default text)")
    _add_records(sub)
    q = command(sub, "flow-check", _flow_check, "add the gradient flow's verdict on the selected frame t (a "
                "minimum, or past the instability?) to analysed records written before the analysis computed it "
                "(attributes frame_t_flow*; the record is otherwise unchanged)")
    q.add_argument("records", nargs="+", help="analysed records (records.dir/seed<K>.nc)")
    q.add_argument("--max-steps", type=jconfig.positive_int, help="the flow's step cap (default: the record's "
                   "analysis.flow_check_steps, or its default)")
    q.add_argument("--force", action="store_true", help="redo a record that has a verdict already")
    q = command(sub, "stride-study", _stride_study, "what analysis.window_stride k costs: stride-1 analyses "
                "subsampled, deviations in units of the SEM over systems (docs/results/reproduction.md)")
    q.add_argument("path", help="a run folder (seed*/analysis.nc) or a records folder, analysed at stride 1")
    q.add_argument("--strides", type=jconfig.positive_int, nargs="+", default=[2, 5, 10, 20], help="strides to test")


def _packing_members(args):
    from jampy.io import packing

    return [Path(args.run_dir) / m for m in packing.members(args.seed)]


#: the write rule of each subcommand (:data:`jampy.cli.COMMAND_FILES`)
FILES = {
    "pack": CommandFiles(inputs=("config", "run_dir"), outputs=("out",), other=("config_json", "seed", "force"),
                         implicit_inputs=_packing_members),
    # never over an existing jammed.data or compress.tsv (no --force)
    "unpack": CommandFiles(inputs=("config", "archive"),
                           folders={"run_dir": ("seed{seed}/jammed.data", "seed{seed}/compress.tsv")},
                           other=("config_json", "seed")),
    "records": CommandFiles(inputs=("dir", "against"), outputs=("headline_figure",),
                            folders={"figure": ("records_stress_strain*",), "report": ("report.md",),
                                     "league": ("league.md", "league.csv")},
                            edits=("update",), other=("by_flow", "frame_tolerance", "force", "format", "section",
                                                      "no_headings")),
    "flow-check": CommandFiles(edits=("records",), other=("max_steps", "force")),
    "stride-study": CommandFiles(inputs=("path",), other=("strides",)),
    "claims": CommandFiles(inputs=("dir",), other=("format",)),
    "paired": CommandFiles(inputs=("a", "b"), other=("format",)),
}
