"""A predictor added by one registry entry alone reaches every output that lists predictors.

The toy predictor is the contact number under another name (registered by monkeypatching
``jampy.physics.predictors.REGISTRY``, nothing else edited), so its scores have an independent
oracle: they must equal the ``contact_number`` rows of the same run to the last bit, while every other
row stays what the tiny run wrote. It is followed through what a new predictor changes: the per-system
league files (``league.nc``), the league table built from the committed-record form of the analysis
(``seed<K>.nc`` records with their league files beside them), ``league.md``, report.md's league
sentence and the generated docs table.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest
from _docs import generator

from jampy.io import league_nc
from jampy.physics import predictors as pr

TOY = "toy_contacts"
SEEDS = (1, 2, 3)


def _toy(frame: pr.Frame) -> np.ndarray:
    """The contact number (the oracle) under another name."""
    return pr.contact_number(frame.positions, frame.diameters, frame.box, pairs=frame.pairs)


def _with_toy() -> tuple:
    """The registry with the toy entry before the learned predictor (where CONTRIBUTING.md puts a new local one)."""
    toy = pr.Predictor(TOY, -1, "contact number again (a test's toy predictor)", "1", "local", _toy)
    learned = [p for p in pr.REGISTRY if p.kind == "learned"]
    return (*[p for p in pr.REGISTRY if p.kind != "learned"], toy, *learned)


def _rows(path) -> list[dict]:
    with open(path) as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def toy_league(tiny_run, tmp_path_factory):
    """The league stage of the tiny run redone with the toy predictor registered: league files, records, table."""
    from _tiny import TINY

    from jampy.pipeline import league
    from jampy.pipeline import record as rec
    from jampy.report.figs import league as league_figure

    cfg = tiny_run
    tmp = tmp_path_factory.mktemp("toy")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(pr, "REGISTRY", _with_toy())
        records, leagues = [], []
        for s in SEEDS:
            d = TINY / f"seed{s}"
            leagues.append(tmp / f"seed{s}.league.nc")
            league.evaluate_system(d / "shear.nc", d / "analysis.nc", cfg, leagues[-1])
            records.append(rec.make_record(cfg, d / "shear.nc", tmp / f"seed{s}.nc", analysis_path=d / "analysis.nc",
                                           compress_tsv=d / "compress.tsv"))
        out = tmp / "league"
        res = league.league_table(records, leagues, [], cfg, out)
        league_figure.figure(res, cfg, out)
        league_figure.markdown(res, cfg, out)
    return cfg, tmp, res


def test_toy_predictor_is_scored_in_every_league_file(toy_league):
    _, tmp, _ = toy_league
    names = pr.names(_with_toy())
    scored = 0
    for s in SEEDS:
        lr = league_nc.read(tmp / f"seed{s}.league.nc")
        if lr["status"] != "ok":
            continue
        scored += 1
        got = str(lr["predictors"]).split()
        assert got == [n for n in names if n != "softness"]  # the registry's per-system ones, in its order
        np.testing.assert_array_equal(lr["scores"][got.index(TOY)], lr["scores"][got.index("contact_number")])
    assert scored >= 2


def test_toy_predictor_rows_in_the_league_table_and_nothing_else_changed(toy_league):
    """league.csv from the records: the toy's rows equal contact_number's, in the registry's place; every other
    row is the tiny run's own league.csv row (made from analysis.nc, without the toy)."""
    from _tiny import TINY

    _, tmp, res = toy_league
    rows = _rows(tmp / "league" / "league.csv")
    order = list(dict.fromkeys(r["predictor"] for r in rows))
    c_rows = [n for n in order if n.startswith("c_")]
    assert order == [*c_rows, *pr.names(_with_toy())] == res["predictors"]
    by = {(r["predictor"], r["metric"]): r for r in rows}
    toy = [r for r in rows if r["predictor"] == TOY]
    assert toy
    for r in toy:
        same = by[("contact_number", r["metric"])]
        assert {k: v for k, v in r.items() if k != "predictor"} == {k: v for k, v in same.items() if k != "predictor"}
    assert [r for r in rows if r["predictor"] != TOY] == _rows(TINY / "league" / "league.csv")


def test_toy_predictor_in_league_md_report_md_and_the_docs(toy_league, monkeypatch):
    from _tiny import TINY

    from jampy.pipeline import ensemble
    from jampy.report import markdown

    cfg, tmp, _ = toy_league
    md = (tmp / "league" / "league.md").read_text()
    assert f"- `{TOY}` (-): contact number again (a test's toy predictor)" in md
    assert "| toy contacts |" in md  # its row of the table
    monkeypatch.setattr(pr, "REGISTRY", _with_toy())
    out = tmp / "report"
    summary = ensemble.summarise([TINY / f"seed{s}/analysis.nc" for s in SEEDS], out, cfg=cfg)
    markdown.write_report(summary, cfg, [], out, league_md=tmp / "league" / "league.md")
    assert "free area, toy contacts, softness) scored on the same events" in (out / "report.md").read_text()
    assert f"| `{TOY}` | -1 (negated) | local | 1 |" in generator().predictors()
