"""The sets of a workflow run (jampy.pipeline.run_plan), built from the configuration and the records,
kept packings and league files on disk, without Snakemake."""

from __future__ import annotations

import shutil

import pytest
from _tiny import ROOT, tiny_config

from jampy import config as jconfig
from jampy.pipeline.run_plan import league_note, run_plan


def _records_cfg(records_dir):
    """config/reproduction.yaml (records.enabled, records.league) over config.yaml, its records in ``records_dir``."""
    cfg = jconfig.load(ROOT / "config/reproduction.yaml", base=ROOT / "config.yaml", ensemble=True)
    cfg["records"]["dir"] = str(records_dir)
    cfg["records"]["packings"] = None
    return cfg


def test_a_run_without_records_computes_every_seed(tmp_path):
    cfg = tiny_config()
    seeds = jconfig.seeds(cfg)
    plan = run_plan(cfg, str(tmp_path / "res"))
    assert plan.seeds == plan.to_compute == seeds and plan.recorded == []
    assert plan.packed == plan.unpack == plan.to_pack == plan.reshear == []
    assert plan.system_files == [f"{tmp_path}/res/seed{s}/analysis.nc" for s in seeds]
    assert plan.shear_files == [f"{tmp_path}/res/seed{s}/shear.nc" for s in seeds]
    assert plan.league_files == [f"{tmp_path}/res/seed{s}/league.nc" for s in seeds]
    assert plan.league_to_record == plan.league_shear == plan.simulation_records == []


def test_a_records_run_skips_the_recorded_and_unpacks_the_kept(tmp_path):
    """Seeds 1 and 2 recorded (2 without its league file: sheared again), seed 3's packing kept (unpacked, not
    packed), the others computed and packed after their jam."""
    recs = tmp_path / "recs"
    recs.mkdir()
    for name in ("seed1.nc", "seed1.league.nc", "seed2.nc", "seed3.packing.tar.gz"):
        shutil.copy(ROOT / "reproduction" / name, recs / name)
    cfg = _records_cfg(recs)
    seeds = jconfig.seeds(cfg)
    res = str(tmp_path / "res")
    plan = run_plan(cfg, res)
    rest = [s for s in seeds if s not in (1, 2)]
    assert plan.league and plan.recorded == [1, 2] and plan.to_compute == rest
    assert plan.reshear == [2]  # seed 1's league file keeps its window coordinates
    assert plan.packed == plan.unpack == [3]
    assert plan.to_pack == [s for s in rest if s != 3]
    assert plan.system_files == [f"{recs}/seed{s}.nc" for s in seeds] and plan.shear_files == []
    assert plan.league_files == [str(recs / f"seed{s}.league.nc") for s in seeds]
    assert plan.league_to_record == [s for s in seeds if s != 1]
    assert plan.simulation_records == [f"{recs}/seed{s}.simulation.nc" for s in rest]
    assert plan.league_shear == []


def test_a_kept_jammed_data_is_no_job_and_a_foreign_one_stops_the_run(tmp_path):
    from jampy.io import packing

    recs = tmp_path / "recs"
    recs.mkdir()
    shutil.copy(ROOT / "reproduction/seed3.packing.tar.gz", recs)
    cfg = _records_cfg(recs)
    res = tmp_path / "res"
    packing.extract(recs / "seed3.packing.tar.gz", res, seed=3, simulation_hash=jconfig.simulation_hash(cfg),
                    packing_hash=jconfig.packing_hash(cfg))
    plan = run_plan(cfg, str(res))
    assert plan.packed == [3] and plan.unpack == [] and 3 not in plan.to_pack
    (res / "seed3/jammed.data").write_text("another packing\n")
    with pytest.raises(Exception, match="seed3|jammed.data"):
        run_plan(cfg, str(res))


def test_league_note_only_where_the_league_is_ignored(tmp_path):
    cfg = _records_cfg(tmp_path)
    assert league_note(cfg) is None  # records.league: the league is built
    cfg["records"]["league"], cfg["analysis"]["league"]["enabled"] = False, True
    assert "records.league: true" in league_note(cfg)
    cfg["records"]["enabled"] = False
    assert league_note(cfg) is None
