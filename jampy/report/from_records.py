"""The report, figure 3 and the league table rebuilt from a folder of committed records alone
(``jampy records DIR --report OUT | --headline-figure PNG | --league OUT``), with the configuration the records
carry (:func:`jampy.pipeline.record.records_config`): a fresh clone needs no run folder and no configuration
file."""

from __future__ import annotations

import tempfile
from pathlib import Path

from jampy import config as jconfig
from jampy.io.record import RecordError
from jampy.pipeline import ensemble, league
from jampy.pipeline.record import analysed_records, records_config
from jampy.report import figures
from jampy.report.figs import league as league_figure
from jampy.report.figs import style

__all__ = ["headline_figure", "league_from_records", "report_from_records"]


def report_from_records(folder, out_dir, *, formats=None) -> Path:
    """The ensemble report (report.md, every figure and the tables of ``jampy report``) of the analysed records
    of ``folder`` (``seed<K>.nc``), with the configuration they record (:func:`records_config`). Returns
    report.md's path."""
    from jampy.report import markdown as report

    files = analysed_records(folder)
    if not files:
        raise RecordError(f"{folder}: no analysed records (seed<K>.nc) to report")
    cfg = records_config(files)
    formats = style.check_formats(formats or jconfig.settings(cfg).report.formats)
    out_dir = Path(out_dir)
    summary = ensemble.summarise(files, out_dir, cfg=cfg)
    figs = figures.make_all(summary, cfg, {}, out_dir, formats=formats)
    return report.write_report(summary, cfg, figs, out_dir)


def headline_figure(folder, out_png) -> Path:
    """Figure 3 of the report (:mod:`jampy.report.figs.fig3`: the rearranger's rank by c_i(T = 50), c_i(T = 10)
    and vibrality against dgamma) of the analysed records of ``folder``, as a small PNG for a page kept in git
    (:func:`jampy.report.figs.style.web_copy`). Returns ``out_png``."""
    files = analysed_records(folder)
    if not files:
        raise RecordError(f"{folder}: no analysed records (seed<K>.nc) to draw")
    cfg = records_config(files)
    with tempfile.TemporaryDirectory() as tmp:
        summary = ensemble.summarise(files, tmp, cfg=cfg)
        with style.formats(("png",)), style.rc():
            figures.by_name("fig3").build(summary, cfg, {}, Path(tmp), {})
        Path(out_png).parent.mkdir(parents=True, exist_ok=True)
        return style.web_copy(Path(tmp) / "fig3.png", out_png)


def league_from_records(folder, out_dir) -> Path:
    """The league table of predictors (league.csv, league_curves.csv, league.png, league.md of ``jampy league``)
    from the analysed records of ``folder`` and their league files (``seed<K>.league.nc``, which keep the window
    snapshots' coordinates), with the configuration the records carry (:func:`records_config`). Returns
    league.md's path."""
    folder = Path(folder)
    files = analysed_records(folder)
    leagues = sorted(folder.glob("seed*.league.nc"))
    if not files or not leagues:
        raise RecordError(f"{folder}: the league needs analysed records (seed<K>.nc) and their league files "
                                 f"(seed<K>.league.nc, records.league: true); found {len(files)} and {len(leagues)}")
    cfg = records_config(files)
    out_dir = Path(out_dir)
    res = league.league_table(files, leagues, [], cfg, out_dir)
    league_figure.figure(res, cfg, out_dir)
    league_figure.markdown(res, cfg, out_dir)
    return out_dir / "league.md"
