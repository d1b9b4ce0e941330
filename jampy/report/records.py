"""``jampy records DIR``: a folder of committed records (``seed<K>.nc``) set against the paper, printed as plain
text or Markdown (:func:`records`), with the figures, report and league table rebuilt from them
(:mod:`jampy.report.from_records`), the comparison with a second folder or between the two frame-t flows
(:mod:`jampy.pipeline.compare`), and the generated parts of a Markdown page rewritten
(:func:`update_records_markdown`)."""

from __future__ import annotations

from pathlib import Path

from jampy import config as jconfig
from jampy.io.paths import write_text

__all__ = ["records", "update_records_markdown"]


def records(folder, *, format="text", no_headings=False, section=None, figure=None, headline_figure=None,
            report=None, league=None, by_flow=False, against=None, update=None, frame_tolerance=None) -> None:
    """What ``jampy records DIR`` prints (the options keep the names of the command's options): the records'
    summary (:func:`jampy.pipeline.record.format_records`, only ``section`` where given), or with ``against``
    the seed-by-seed comparison with a second folder, or with ``by_flow`` the frame-t-flow comparison;
    ``figure``, ``headline_figure``, ``report`` and ``league`` draw or rebuild from the records instead.
    Raises ``ConfigError`` for a folder without records and for options that do not go together."""
    from jampy.pipeline.record import format_records, record_files, summarise_records
    from jampy.report.markdown import markdown_to_text, without_headings

    paths = record_files(folder)
    if not paths:
        raise jconfig.ConfigError(f"{folder}: no records (seed<K>.nc) there")

    def emit(md):
        md = without_headings(md) if no_headings else md
        print(md if format == "markdown" else markdown_to_text(md))

    if figure is not None:
        from jampy.pipeline.record import recorded_curves
        from jampy.report.figs import figS1

        curves, thr = recorded_curves(paths)
        out = Path(figure)
        out.mkdir(parents=True, exist_ok=True)
        figS1.draw(curves, thr, out, name="records_stress_strain", labels=("event selected", "skipped"))
        print(f"jampy records: {out}/records_stress_strain.png: {len(curves)} systems of {folder}")
    if headline_figure is not None:
        from jampy.report.from_records import headline_figure as draw_headline

        print(f"jampy records: {draw_headline(folder, headline_figure)}: figure 3 of {folder}")
        return
    if report is not None:
        from jampy.report.from_records import report_from_records

        print(f"jampy records: {report_from_records(folder, report)}: the report of {folder}")
        return
    if league is not None:
        from jampy.report.from_records import league_from_records

        print(f"jampy records: {league_from_records(folder, league)}: the league table of {folder}")
        return
    if by_flow:
        from jampy.pipeline.compare import compare_by_flow, format_by_flow

        given = [o for o, v in (("--against", against), ("--update", update), ("--section", section),
                                ("--frame-tolerance", frame_tolerance)) if v is not None]
        if given:
            raise jconfig.ConfigError(f"--by-flow compares the records of {folder} among themselves: it takes no "
                                      f"{', '.join(given)}")

        emit(format_by_flow(compare_by_flow(paths)))
        return
    if against is None:
        summary = summarise_records(paths)
        emit(format_records(summary, sections=section))
        if update is not None:
            update_records_markdown(Path(update), summary, folder)
        return
    if section is not None:
        raise jconfig.ConfigError("--section selects parts of the records' own summary: it takes no --against")
    from jampy.pipeline.compare import FRAME_TOLERANCE, compare_records, format_comparison

    other = record_files(against)
    if not other:
        raise jconfig.ConfigError(f"--against {against}: no records (seed<K>.nc) there")
    tol = FRAME_TOLERANCE if frame_tolerance is None else frame_tolerance
    emit(format_comparison(compare_records(paths, other, frame_tolerance=tol), folder, against))


def update_records_markdown(path: Path, summary: dict, folder) -> None:
    """``jampy records --update FILE``: its generated parts, the block ``records`` and the size-trend row."""
    from jampy.pipeline.record import format_records, size_trend_row
    from jampy.report.markdown import replace_block, replace_table_row

    if not path.exists():
        raise jconfig.ConfigError(f"--update {path}: no such file")
    row = size_trend_row(summary)
    n_particles = row.split("|")[1].strip()  # the row's first cell
    text = replace_block(path.read_text(), "records", f"`jampy records {folder}` on the committed records gives:\n\n"
                         + format_records(summary), source=str(path))
    text = replace_table_row(text, "size trend", n_particles, row, source=str(path))
    write_text(path, text)
    print(f"jampy records: {path}: the records tables and the N = {n_particles} size-trend row updated")
