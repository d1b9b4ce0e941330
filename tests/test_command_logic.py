"""The logic of the jampy commands called directly, without the command line: each refuses bad input with one
line naming the option or file before any work, and returns what the command prints."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from _dump import DUMP
from _tiny import ROOT

from jampy.config import ConfigError


def test_frame_state_of_a_dump_maps_the_diameters_by_type(tmp_path):
    from jampy.pipeline.snapshots import frame_state

    p = tmp_path / "t.dump"
    p.write_text(DUMP)
    pos, box, d = frame_state(p, 0, [1.0, 1.4])
    np.testing.assert_array_equal(d, [1.0, 1.4, 1.0])
    np.testing.assert_array_equal(pos, [[0.5, 0.5], [2.0, 2.0], [4.0, 1.0]])
    assert (box.lx, box.ly) == (5.0, 5.0)
    assert frame_state(p, -1, [1.0, 1.4])[2].tolist() == d.tolist()  # negative counts from the end
    with pytest.raises(ConfigError, match="--diameters: .* does not hold the particle sizes"):
        frame_state(p, 0)
    with pytest.raises(ConfigError, match="dump has types up to 2"):
        frame_state(p, 0, [1.0])
    with pytest.raises(ConfigError, match="--frame 1: .* has 1 frames"):
        frame_state(p, 1, [1.0, 1.4])


def test_export_refuses_bad_horizons_before_reading_the_trajectory(tmp_path):
    from jampy.pipeline.snapshots import export_extxyz

    for T in ([10, 10], [0, 5]):
        with pytest.raises(ConfigError, match="horizons must be distinct integers >= 1"):
            export_extxyz(tmp_path / "absent.nc", tmp_path / "out", T=T)
    assert not (tmp_path / "out").exists()


def test_benchmarks_by_stage_and_the_unsplit_window():
    from jampy.pipeline import jobs

    assert jobs.parse_benchmarks(["jam=a.tsv", "analyse=b.tsv,c.tsv"]) == {"jam": ["a.tsv"],
                                                                          "analyse": ["b.tsv", "c.tsv"]}
    assert jobs.parse_benchmarks(None) == {}
    with pytest.raises(ConfigError, match="analysis.frames_per_job"):
        jobs.check_window_split({"analysis": {"frames_per_job": 0}})
    jobs.check_window_split({"analysis": {"frames_per_job": 3}})


def test_configuration_files_merge_over_the_base(tmp_path, monkeypatch):
    from jampy.pipeline import run_config

    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError, match="config.yaml: no such file here"):
        run_config.merged([], None, False)
    with pytest.raises(ConfigError, match="config.yaml: no such file here; give the files"):
        run_config.validate_files([])
    shutil.copy(ROOT / "config.yaml", "config.yaml")
    tiny = ROOT / "tests/config/tiny.yaml"
    assert str(run_config.base_file([tiny], None, False)) == "config.yaml"
    assert run_config.base_file([tiny], None, True) is None
    assert run_config.base_file(["config.yaml"], None, False) is None  # not merged under itself
    line = run_config.validate_files([str(tiny)], resolved="resolved.yaml")
    assert line.startswith(f"config.yaml + {tiny}: valid (hash ") and (tmp_path / "resolved.yaml").exists()
    assert run_config.merged([str(tiny)], None, False)["run_name"] == "tiny"
    with pytest.raises(ConfigError, match="no-such: no such run folder"):
        run_config.run_folder("no-such")


def test_status_of_a_run_folder_without_its_configuration(tmp_path):
    from jampy.pipeline.status import status_text

    for s in (2, 7):
        (tmp_path / f"seed{s}").mkdir()
    (tmp_path / "seed7" / "initial.data").write_text("")
    rows = [line.split() for line in status_text(tmp_path).splitlines()[1:3]]
    assert [r[0] for r in rows] == ["2", "7"] and rows[1][1] == "prepared"  # the seeds of its seed<K> folders
    assert status_text(tmp_path, summary=True).startswith(f"run {tmp_path.name}: 2 systems: 2 waiting")


def test_report_formats_checked_first():
    from jampy.report.build import check_formats_option

    assert check_formats_option(None) is None
    assert "png" in check_formats_option(["png", "pdf"])
    with pytest.raises(SystemExit, match="jampy report: --formats: "):
        check_formats_option(["pdf"])


def test_records_refuse_a_folder_without_records_and_options_that_clash(tmp_path):
    from jampy.pipeline.record import flow_check
    from jampy.pipeline.stride import stride_study
    from jampy.report.records import records, update_records_markdown

    with pytest.raises(ConfigError, match="no records"):
        records(tmp_path)
    with pytest.raises(ConfigError, match="no seed\\*/analysis.nc"):
        stride_study(tmp_path)
    with pytest.raises(ConfigError, match="no such record: .*absent.nc"):
        flow_check([tmp_path / "absent.nc"])
    with pytest.raises(ConfigError, match="--update .*page.md: no such file"):
        update_records_markdown(tmp_path / "page.md", {}, tmp_path)
    shutil.copy(ROOT / "reproduction/seed1.nc", tmp_path)
    with pytest.raises(ConfigError, match="--by-flow .* takes no --against, --section"):
        records(tmp_path, by_flow=True, against=tmp_path, section=["systems"])
    with pytest.raises(ConfigError, match="--against other: no records"):
        records(tmp_path, against="other")
