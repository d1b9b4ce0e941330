"""league-system, league, league-window: the league table of predictors (logic: :mod:`jampy.pipeline.jobs`,
:func:`jampy.report.build.league`)."""

from __future__ import annotations

from jampy.commands import command, load_cfg
from jampy.io.outputs import CommandFiles
from jampy.pipeline import jobs


def _league(args):
    from jampy.report import build

    build.league(load_cfg(args), args.analysis, args.league, args.shear, args.out_dir, log=args.log)


def add(sub) -> None:
    """Add this group's subcommands to ``sub``."""
    q = command(sub, "league-system", lambda a: jobs.league_system(load_cfg(a), a.nc, a.analysis, a.out, log=a.log),
                "league table, one system: score every predictor on the window snapshots -> league.nc", cfg=True,
                nc=True, out="league.nc written", log=True, force=True)
    q.add_argument("--analysis", required=True, help="its analysis.nc")
    q = command(sub, "league", _league, "league table of rearrangement predictors over the ensemble (trains "
                "the softness) -> league.csv, league_curves.csv, league.png, league.md", cfg=True, log=True, force=True)
    q.add_argument("--analysis", nargs="+", required=True, help="analysis.nc (or analysed record, records.dir/seed<K>.nc) of every system")
    q.add_argument("--league", nargs="+", required=True, help="league.nc of every system")
    q.add_argument("--shear", nargs="*", default=[], help="shear.nc of the systems whose league file keeps no window "
                   "coordinates (the softness is evaluated on them)")
    q.add_argument("--out-dir", required=True, help="directory of the league outputs")
    q = command(sub, "league-window", lambda a: jobs.league_window(load_cfg(a), a.league, a.nc, a.out, log=a.log),
                "a league.nc without window coordinates, with the window snapshots' coordinates added from its "
                "shear.nc (then the league needs no shear.nc)", cfg=True, nc=True,
                out="league.nc written (not the input)", log=True, force=True)
    q.add_argument("--league", required=True, help="the league.nc without window coordinates")


#: the write rule of each subcommand (:data:`jampy.cli.COMMAND_FILES`)
FILES = {
    "league-system": CommandFiles(inputs=("config", "nc", "analysis"), outputs=("out",), logs=("log",),
                                  other=("config_json", "force")),
    "league": CommandFiles(inputs=("config", "analysis", "league", "shear"),
                           folders={"out_dir": ("league.md", "league.csv")}, logs=("log",),
                           other=("config_json", "force")),
    "league-window": CommandFiles(inputs=("config", "nc", "league"), outputs=("out",), logs=("log",),
                                  other=("config_json", "force")),
}
