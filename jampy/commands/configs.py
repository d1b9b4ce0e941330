"""validate, estimate, status, config-doc, resolve-config: configurations and runs
(logic: :mod:`jampy.pipeline.run_config`, :mod:`jampy.pipeline.estimate`, :mod:`jampy.pipeline.status`)."""

from __future__ import annotations

from pathlib import Path

from jampy import config as jconfig
from jampy.commands import command, load_cfg
from jampy.io.outputs import CommandFiles
from jampy.pipeline import run_config


def _validate(args):
    print(run_config.validate_files(args.config, args.base, args.no_base, args.resolved))


def _estimate(args):
    from jampy.pipeline.estimate import estimate, format_estimate

    cfg = run_config.merged(args.config or [], args.base, False)
    print(format_estimate(cfg, estimate(cfg), cores=args.cores))


def _status(args):
    from jampy.pipeline.status import status_text

    print(status_text(args.run, summary=args.summary))


def add(sub) -> None:
    """Add this group's subcommands to ``sub``."""
    q = command(sub, "validate", _validate, "validate config files merged as Snakemake merges them (errors name "
                "the key)", force=True)
    q.add_argument("config", nargs="*", help="YAML files, merged in order over the base (like --configfile); "
                   "none: ./config.yaml alone")
    q.add_argument("--base", help="file merged under them (default: ./config.yaml if it exists)")
    q.add_argument("--no-base", action="store_true", help="validate the files alone")
    q.add_argument("--resolved", help="also write the configuration with defaults to this file")
    q = command(sub, "estimate", _estimate, "expected CPU-hours per stage and disk use of a configuration")
    q.add_argument("config", nargs="*", help="override files merged over the base (like --configfile)")
    q.add_argument("--base", help="base file (default: ./config.yaml)")
    q.add_argument("--cores", type=jconfig.positive_int, default=2, help="cores for the wall-time estimate (default 2)")
    q = command(sub, "status", _status, "how far a run is: stage per system, running jobs with rate and ETA, "
                "skipped and failed systems")
    q.add_argument("run", nargs="?", help="results/<run_name> (default: the run of ./config.yaml)")
    q.add_argument("--summary", action="store_true", help="only the one-line summary")
    q = command(sub, "config-doc", lambda a: print(jconfig.markdown_table(reference=a.reference)),
                "print the configuration keys as a Markdown table")
    q.add_argument("--reference", action="store_true", help="with the type and unit columns (the documentation's "
                   "configuration reference)")
    command(sub, "resolve-config", lambda a: run_config.write_resolved(load_cfg(a), a.out), "write the validated "
            "configuration with every default filled in", cfg=True, out="YAML file written", force=True)


def _base_config(args):
    """./config.yaml, read by validate and estimate as the base of the files given (unless --no-base)."""
    return [] if getattr(args, "no_base", False) or getattr(args, "base", None) else [Path("config.yaml")]


#: the write rule of each subcommand (:data:`jampy.cli.COMMAND_FILES`)
FILES = {
    "validate": CommandFiles(inputs=("config", "base"), outputs=("resolved",), other=("no_base", "force"),
                             implicit_inputs=_base_config),
    "estimate": CommandFiles(inputs=("config", "base"), other=("cores",), implicit_inputs=_base_config),
    "status": CommandFiles(inputs=("run",), other=("summary",)),
    "config-doc": CommandFiles(other=("reference",)),
    "resolve-config": CommandFiles(inputs=("config",), outputs=("out",), other=("config_json", "force")),
}
