"""The ensemble report and the league table built from a run's files, as the rules build them
(``jampy report``: statistics, figures and report.md from every system's analysis.nc; ``jampy league``:
league.csv, league.png and league.md from every system's league.nc), each step's time in the progress log."""

from __future__ import annotations

import time
from pathlib import Path

from jampy import config as jconfig
from jampy.log import job_logger, open_log

__all__ = ["check_formats_option", "league", "report", "snapshot_sources"]


def snapshot_sources(shear_files, systems) -> dict:
    """seed -> the file of its snapshot panels: its shear.nc (``seed<K>/shear.nc``), else its record, which holds
    its own event frame (recognised by the record's ``program`` attribute, :func:`jampy.io.record.is_record`)."""
    from jampy.io.paths import seed_of_folder
    from jampy.io.record import is_record

    shear = {k: p for p in (shear_files or []) if (k := seed_of_folder(p)) is not None}
    shear.update({s.seed: s.path for s in systems if s.seed not in shear and is_record(s.path)})
    return shear


def check_formats_option(formats):
    """``jampy report --formats``, checked before the configuration is read
    (:func:`jampy.report.figs.style.check_formats`); None where not given. A bad one stops with one line."""
    from jampy.report.figs import style

    try:
        return style.check_formats(formats) if formats else None
    except ValueError as exc:
        raise SystemExit(f"jampy report: --formats: {exc}") from None


def report(cfg: dict, analysis, out_dir, *, shear=None, formats=None, league_md=None, log=None) -> Path:
    """The ensemble report of the systems ``analysis`` (analysis.nc or analysed records) into ``out_dir``:
    statistics (:func:`jampy.pipeline.ensemble.summarise`), every figure (:func:`jampy.report.figures.make_all`,
    snapshot panels from the ``shear`` files) in ``formats`` (default the configuration's report.formats) and
    report.md, linking ``league_md``. Returns report.md's path."""
    from jampy.pipeline import ensemble
    from jampy.report.figs import style

    formats = formats or style.check_formats(jconfig.settings(cfg).report.formats)  # validated with the configuration
    out = Path(out_dir)
    with open_log(log) as stream:
        t0 = time.perf_counter()
        summary = ensemble.summarise(analysis, out, cfg=cfg, shear_paths=shear or ())
        lg = job_logger(stream, "report")
        lg.info(f"ensemble statistics of {len(analysis)} systems "
                f"({summary['stats']['n_ok']} analysed) in {time.perf_counter() - t0:.1f} s")
        from jampy.report import figures
        from jampy.report import markdown as report_md

        figs = figures.make_all(summary, cfg, snapshot_sources(shear, summary["systems"]), out, formats=formats)
        lg.info(f"{len(figs)} figures ({summary['stats']['events_analysed']} events in the every-event figure)")
        report_md.write_report(summary, cfg, figs, out, league_md=league_md)
        lg.info(f"wrote {out / 'report.md'}")
    return out / "report.md"


def league(cfg: dict, analysis, leagues, shear, out_dir, *, log=None) -> Path:
    """The league table of predictors (:func:`jampy.pipeline.league.league_table`) of the systems ``analysis``
    with their league files ``leagues`` (``shear``: the shear.nc of those that keep no window coordinates) into
    ``out_dir``: league.csv, league_curves.csv, league.png, league.md. Returns league.md's path."""
    from jampy.pipeline import league as jleague
    from jampy.report.figs import league as league_figure

    out = Path(out_dir)
    with open_log(log) as stream:
        t0 = time.perf_counter()
        res = jleague.league_table(analysis, leagues, shear, cfg, out, log=stream)
        league_figure.figure(res, cfg, out)
        league_figure.markdown(res, cfg, out)
        job_logger(stream, "league").info(f"wrote {out / 'league.md'} and {out / 'league.png'} "
                                          f"({time.perf_counter() - t0:.1f} s)")
    return out / "league.md"
