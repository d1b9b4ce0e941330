"""lammps-command, table, create, compress, shear: the LAMMPS stages (logic: :mod:`jampy.simulate.runner`,
:func:`jampy.pipeline.jobs.shear`)."""

from __future__ import annotations

import argparse

from jampy import config as jconfig
from jampy.commands import add_cfg, command, load_cfg
from jampy.io.outputs import CommandFiles
from jampy.log import open_log


def _lammps_command(args):
    """Print the full ``lmp`` command line of one stage of one system, for running it by hand."""
    import shlex

    from jampy.simulate.runner import by_hand_command

    print(shlex.join(by_hand_command(args.stage, load_cfg(args), args.seed, args.table, args.ranks)))


def _table(args):
    from jampy.io.paths import atomic
    from jampy.simulate.runner import make_table

    cfg = load_cfg(args)
    with atomic(args.out) as tmp:
        make_table(cfg, tmp)


def _create(args):
    from jampy.simulate import runner as sim

    cfg = load_cfg(args)
    with open_log(args.log) as log:
        sim.create(cfg, args.seed, args.table, args.out, args.lammps_log, log)


def _compress(args):
    from jampy.simulate import runner as sim

    cfg = load_cfg(args)
    with open_log(args.log) as log:
        sim.compress(cfg, args.seed, args.table, args.data_in, args.out, args.record, args.lammps_log, log,
                     ranks=args.ranks)


def _shear(args):
    from jampy.pipeline import jobs

    jobs.shear(load_cfg(args), args.seed, args.table, args.data_in, args.dump, args.record, args.nc,
               args.lammps_log, compress_record=args.compress_record, ranks=args.ranks, log=args.log)


def add(sub) -> None:
    """Add this group's subcommands to ``sub``."""
    q = command(sub, "lammps-command", _lammps_command, "print the lmp command line of one stage, to run it by "
                "hand in one folder: create -> initial.data, compress -> jammed.data + compress.tsv, shear -> "
                "shear.dump + shear.tsv (docs/howto/lammps_by_hand.md)", cfg=True)
    q.add_argument("stage", choices=["create", "compress", "shear"], help="which LAMMPS script")
    q.add_argument("--seed", type=jconfig.positive_int, default=1, help="system seed (default 1)")
    q.add_argument("--table", default="hertz.table", help="table file written by 'jampy table'")
    q.add_argument("--ranks", type=jconfig.positive_int, default=1, help="MPI ranks")
    command(sub, "table", _table, "write the Hertzian pair_style table file", cfg=True,
            out="table file written (sections HERTZ_11, HERTZ_12, HERTZ_22)", force=True)
    stage = argparse.ArgumentParser(add_help=False)
    add_cfg(stage)
    stage.add_argument("--seed", type=jconfig.positive_int, required=True, help="system seed")
    stage.add_argument("--table", required=True, help="table file written by 'jampy table'")
    stage.add_argument("--lammps-log", required=True, help="LAMMPS log: written plain while LAMMPS runs, left "
                       "gzipped (FILE.gz) when it finishes; FILE.gz given: FILE while it runs")
    stage.add_argument("--log", help="progress log (default: stderr)")
    stage.add_argument("--ranks", type=jconfig.positive_int, default=1, help="MPI ranks")
    stage.add_argument("--force", action="store_true", help="replace existing output files")
    command(sub, "create", _create, "random initial packing (LAMMPS create.lmp)", out="LAMMPS data file",
            parents=[stage])
    q = command(sub, "compress", _compress, "compress to p_target (LAMMPS compress.lmp)", parents=[stage])
    q.add_argument("--data-in", required=True, help="random packing (LAMMPS data file from 'jampy create')")
    q.add_argument("--out", required=True, help="jammed LAMMPS data file")
    q.add_argument("--record", required=True, help="per-step record (tsv)")
    q = command(sub, "shear", _shear, "AQS shear (LAMMPS shear.lmp) and shear.nc", parents=[stage])
    q.add_argument("--data-in", required=True, help="jammed packing (LAMMPS data file from 'jampy compress')")
    q.add_argument("--dump", required=True, help="LAMMPS text dump written (every frame, full precision)")
    q.add_argument("--record", required=True, help="per-frame record written (tsv)")
    q.add_argument("--nc", required=True, help="netCDF4 (AMBER) trajectory written")
    q.add_argument("--compress-record", help="compress.tsv of the packing: its unconverged steps go into shear.nc")


_STAGE = ("config_json", "seed", "ranks", "force")

#: the write rule of each subcommand (:data:`jampy.cli.COMMAND_FILES`)
FILES = {
    "lammps-command": CommandFiles(inputs=("config", "table"), other=("config_json", "stage", "seed", "ranks")),
    "table": CommandFiles(inputs=("config",), outputs=("out",), other=("config_json", "force")),
    "create": CommandFiles(inputs=("config", "table"), outputs=("out",), logs=("lammps_log", "log"), other=_STAGE),
    "compress": CommandFiles(inputs=("config", "table", "data_in"), outputs=("out", "record"),
                             logs=("lammps_log", "log"), other=_STAGE),
    "shear": CommandFiles(inputs=("config", "table", "data_in", "compress_record"), outputs=("dump", "record", "nc"),
                          logs=("lammps_log", "log"), other=_STAGE),
}
