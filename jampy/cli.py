"""Command-line interface: ``jampy <subcommand> ...`` (see ``jampy --help``).

Simulation subcommands are what the Snakemake rules call; each takes the
validated configuration either as a file (``--config``) or as the JSON string
the rules pass (``--config-json``), and explicit input and output paths.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time
from pathlib import Path

from . import config as jconfig


def _load_cfg(args) -> dict:
    if getattr(args, "config_json", None):
        return jconfig.validate(json.loads(args.config_json))
    if getattr(args, "config", None):
        return jconfig.load(args.config)
    raise SystemExit("jampy: give --config FILE or --config-json JSON")


def _add_cfg(p):
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--config", help="YAML configuration file")
    g.add_argument("--config-json", help="configuration as a JSON string (what the Snakemake rules pass)")


def _open_log(path):
    if path is None:
        return contextlib.nullcontext(sys.stderr)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    return open(path, "a")


def cmd_validate(args):
    cfg = jconfig.load(args.config)
    print(f"{args.config}: valid (hash {jconfig.config_hash(cfg)}); {cfg['system']['n_systems']} systems of "
          f"N = {cfg['system']['n_particles']}, seeds {jconfig.seeds(cfg)[0]}..{jconfig.seeds(cfg)[-1]}")
    if args.resolved:
        jconfig.write_resolved(cfg, args.resolved)


def cmd_table(args):
    from .simulation import make_table

    cfg = _load_cfg(args)
    make_table(cfg, args.out)


def cmd_create(args):
    from . import simulation as sim

    cfg = _load_cfg(args)
    with _open_log(args.log) as log:
        sim.create(cfg, args.seed, args.table, args.out, args.lammps_log, log)


def cmd_compress(args):
    from . import simulation as sim

    cfg = _load_cfg(args)
    with _open_log(args.log) as log:
        sim.compress(cfg, args.seed, args.table, args.data_in, args.out, args.record, args.lammps_log, log,
                     ranks=args.ranks)


def cmd_shear(args):
    from . import simulation as sim
    from .trajectory import write_shear_netcdf

    cfg = _load_cfg(args)
    with _open_log(args.log) as log:
        sim.shear(cfg, args.seed, args.table, args.data_in, args.dump, args.record, args.lammps_log, log,
                  ranks=args.ranks)
        t0 = time.perf_counter()
        n = write_shear_netcdf(args.nc, args.dump, args.record, cfg["system"]["diameters"],
                               attrs=sim.provenance(cfg, args.seed))
        print(f"[{time.strftime('%H:%M:%S')}] wrote {args.nc}: {n} frames in {time.perf_counter() - t0:.1f} s",
              file=log, flush=True)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="jampy", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    q = sub.add_parser("validate", help="validate a config file (errors name the key)")
    q.add_argument("config")
    q.add_argument("--resolved", help="also write the configuration with defaults to this file")
    q.set_defaults(func=cmd_validate)

    q = sub.add_parser("config-doc", help="print the configuration keys as a Markdown table")
    q.set_defaults(func=lambda a: print(jconfig.markdown_table()))

    q = sub.add_parser("table", help="write the Hertzian pair_style table file")
    _add_cfg(q)
    q.add_argument("--out", required=True)
    q.set_defaults(func=cmd_table)

    common = argparse.ArgumentParser(add_help=False)
    _add_cfg(common)
    common.add_argument("--seed", type=int, required=True, help="system seed")
    common.add_argument("--table", required=True, help="table file written by 'jampy table'")
    common.add_argument("--lammps-log", required=True, help="LAMMPS log file")
    common.add_argument("--log", help="progress log (default: stderr)")
    common.add_argument("--ranks", type=int, default=1, help="MPI ranks")

    q = sub.add_parser("create", parents=[common], help="random initial packing (LAMMPS create.lmp)")
    q.add_argument("--out", required=True, help="LAMMPS data file")
    q.set_defaults(func=cmd_create)

    q = sub.add_parser("compress", parents=[common], help="compress to p_target (LAMMPS compress.lmp)")
    q.add_argument("--data-in", required=True)
    q.add_argument("--out", required=True, help="jammed LAMMPS data file")
    q.add_argument("--record", required=True, help="per-step record (tsv)")
    q.set_defaults(func=cmd_compress)

    q = sub.add_parser("shear", parents=[common], help="AQS shear (LAMMPS shear.lmp) and shear.nc")
    q.add_argument("--data-in", required=True)
    q.add_argument("--dump", required=True)
    q.add_argument("--record", required=True)
    q.add_argument("--nc", required=True, help="netCDF4 (AMBER) trajectory written")
    q.set_defaults(func=cmd_shear)

    try:
        from . import cli_analysis

        cli_analysis.add_subcommands(sub)
    except ImportError:
        pass
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except jconfig.ConfigError as exc:
        print(f"jampy: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # LammpsError and friends: one clear line, non-zero status
        from .simulation import LammpsError

        if isinstance(exc, (LammpsError, FileNotFoundError, ValueError)):
            print(f"jampy: error: {exc}", file=sys.stderr)
            return 1
        raise
    return 0


if __name__ == "__main__":
    sys.exit(main())
