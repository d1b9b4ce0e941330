"""Committed per-system records (jampy.io.record, jampy.pipeline.record): the report from records alone.

Oracles: the ensemble tables built from the tiny run's analysis.nc files (the records must
reproduce them byte for byte), the analysis' own event selection (the simulation-stage
record's event plan), scipy's Wilson interval, an analytic stress-strain line.
"""

from __future__ import annotations

import json
import subprocess
import math
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import scipy.stats

from jampy import config as jconfig
from jampy.io import record as rec_io
from jampy.pipeline import ensemble
from jampy.pipeline import record as rec

#: the shear modulus of an exact line is recovered to round-off (least squares on 11 points)
LINE_RTOL = 1e-10


@pytest.fixture(scope="module")
def tiny_records(tiny_run, tmp_path_factory):
    from _tiny import TINY

    cfg = tiny_run
    out = tmp_path_factory.mktemp("records")
    paths = {}
    for seed in (1, 2, 3):
        d = TINY / f"seed{seed}"
        paths[seed] = {
            "analysis": rec.make_record(cfg, d / "shear.nc", out / f"seed{seed}.nc", analysis_path=d / "analysis.nc",
                                        compress_tsv=d / "compress.tsv",
                                        benchmarks={"jam": TINY / f"benchmarks/jam/seed{seed}.tsv"}),
            "simulation": rec.make_record(cfg, d / "shear.nc", out / f"sim{seed}.nc", compress_tsv=d / "compress.tsv"),
        }
    return cfg, paths, out


def test_report_tables_from_records_equal_those_from_analysis(tiny_records, tmp_path):
    from _tiny import TINY

    _, paths, _ = tiny_records
    ensemble.summarise([paths[s]["analysis"] for s in (1, 2, 3)], tmp_path / "rec")
    ensemble.summarise([TINY / f"seed{s}/analysis.nc" for s in (1, 2, 3)], tmp_path / "nc")
    for name in ("ranks.csv", "t_opt.csv", "ranks_all_events.csv", "systems.csv"):
        assert (tmp_path / "rec" / name).read_bytes() == (tmp_path / "nc" / name).read_bytes(), name


def test_record_keeps_event_snapshot_and_drops_the_others(tiny_records):
    from _tiny import TINY

    _, paths, _ = tiny_records
    for seed in (1, 2, 3):
        with netCDF4.Dataset(TINY / f"seed{seed}/analysis.nc") as a, netCDF4.Dataset(paths[seed]["analysis"]) as r:
            if a.status != "ok":
                assert "event_positions" not in r.variables
                continue
            sf = a["snapshot_frame"][:]
            s0 = int(np.flatnonzero(sf == a.event_frame)[0])
            for name in rec_io.THINNED:
                full, thin = np.ma.filled(a[name][:], np.nan), np.ma.filled(r[name][:], np.nan)
                np.testing.assert_array_equal(thin[s0], full[s0].astype(np.float32))
                others = np.delete(thin, s0, axis=0)
                assert np.isnan(others).all(), name
            with netCDF4.Dataset(TINY / f"seed{seed}/shear.nc") as sh:
                np.testing.assert_array_equal(r["event_positions"][:], sh["coordinates"][a.event_frame, :, :2])


def test_simulation_record_event_plan_matches_the_analysis(tiny_records):
    from _tiny import TINY

    _, paths, _ = tiny_records
    for seed in (1, 2, 3):
        s = ensemble.load_system(TINY / f"seed{seed}/analysis.nc")
        row = rec.read_summary(paths[seed]["simulation"])
        assert row["record_stage"] == "simulation"
        assert row["status"] == s.status and row["event_frame"] == s.event_frame
        assert row["n_events_qualifying"] == s.n_events_qualifying
        assert row["n_events_all"] == len(s.event_frames)  # analysis.nc: every drop > event_threshold
        assert row["abs_shear_stress_0"] == abs(s.shear_stress[0])
        # the tiny run analyses every event: the frames it decomposed are the union of its events' windows
        with netCDF4.Dataset(TINY / f"seed{seed}/analysis.nc") as nc:
            snap = np.asarray(nc["all_event_snapshot_frame"][:]) if "all_event_snapshot_frame" in nc.variables \
                else np.zeros(0, dtype=int)
        assert row["frames_every_event"] == len(set(snap[snap >= 0].tolist()))
        assert row["frames_selected_event"] <= row["frames_every_event"]
        assert (math.isnan(row["first_event_strain"]) and math.isnan(s.first_event_strain)) or \
            row["first_event_strain"] == s.first_event_strain


def test_packing_area_fraction_from_the_trajectory(tiny_records):
    from _tiny import TINY

    _, paths, _ = tiny_records
    with netCDF4.Dataset(TINY / "seed1/shear.nc") as sh:
        d = sh["diameter"][:]
        area = float(sh["box_lx"][0]) * float(sh["box_ly"][0])
    row = rec.read_summary(paths[1]["analysis"])
    assert row["phi"] == pytest.approx(np.pi / 4 * np.sum(d**2) / area, rel=1e-14)
    assert row["box_area"] == pytest.approx(area, rel=1e-14)
    # a record written before box_area was recorded: the area from phi and half of the disks of each diameter
    # (format version 0): its upgrade computes it
    from jampy.io import formats

    at = rec_io.read(paths[1]["simulation"])["attrs"]
    old = {k: v for k, v in at.items() if k not in ("box_area", "format_version")}
    up = formats.upgrade(rec_io.FORMAT, formats.Content(Path(paths[1]["simulation"]), old))
    assert up.attrs["box_area"] == pytest.approx(area, rel=1e-13) and up.attrs["format_version"] == 1
    assert row["cpu_s_jam"] > 0 and math.isnan(row["cpu_s_analyse"])


def test_record_of_two_systems_is_refused(tiny_run, tmp_path):
    from _tiny import TINY

    with pytest.raises(rec_io.RecordError, match=r"seed2/analysis\.nc.*seed1/shear\.nc|not of the same system"):
        rec.make_record(tiny_run, TINY / "seed1/shear.nc", tmp_path / "x.nc", analysis_path=TINY / "seed2/analysis.nc")
    assert not (tmp_path / "x.nc").exists() and not list(tmp_path.iterdir())


def test_record_of_another_configuration_is_refused(tiny_run, tmp_path):
    from _tiny import TINY

    other = {**tiny_run, "shear": {**tiny_run["shear"], "f_tol": 2e-8}}
    with pytest.raises(rec_io.RecordError, match="configuration hash"):
        rec.make_record(other, TINY / "seed1/shear.nc", tmp_path / "x.nc")


def test_recorded_seeds_and_foreign_records(tiny_records, tmp_path):
    cfg, paths, out = tiny_records
    cfg = {**cfg, "system": {**cfg["system"], "n_systems": 3, "seed_start": 1},
           "records": {"enabled": True, "dir": str(tmp_path)}}
    assert rec.recorded_seeds(cfg) == []
    for s in (1, 3):
        (tmp_path / f"seed{s}.nc").write_bytes(paths[s]["analysis"].read_bytes())
    (tmp_path / "seed2.simulation.nc").write_bytes(paths[2]["simulation"].read_bytes())
    assert rec.recorded_seeds(cfg) == [1, 3]  # a simulation-stage record is not an analysed system
    (tmp_path / "seed2.nc").write_bytes(paths[2]["simulation"].read_bytes())
    with pytest.raises(rec_io.RecordError, match=r"rename it to seed2\.simulation\.nc"):
        rec.recorded_seeds(cfg)
    (tmp_path / "seed2.nc").write_bytes(paths[1]["analysis"].read_bytes())  # seed 1's record under seed 2's name
    with pytest.raises(rec_io.RecordError, match=r"seed2\.nc: the record of seed 1"):
        rec.recorded_seeds(cfg)
    (tmp_path / "seed2.nc").unlink()
    changed = {**cfg, "analysis": {**cfg["analysis"], "n_rearrangers": 3}}
    with pytest.raises(rec_io.RecordError, match="analysis configuration"):
        rec.recorded_seeds(changed)
    split = {**cfg, "analysis": {**cfg["analysis"], "frames_per_job": 7}}  # how the work is split: same results
    assert rec.recorded_seeds(split) == [1, 3]


def test_check_same_run_refuses_duplicates(tiny_records):
    _, paths, _ = tiny_records
    rows = [rec.read_summary(paths[1]["analysis"]), rec.read_summary(paths[1]["simulation"])]
    with pytest.raises(rec_io.RecordError, match="both seed 1"):
        rec.check_same_run(rows)


@pytest.mark.parametrize("k,n", [(0, 24), (18, 24), (24, 24), (3, 7), (50, 100)])
def test_wilson_interval_matches_scipy(k, n):
    ci = scipy.stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    lo, hi = rec.wilson_interval(k, n)
    assert lo == pytest.approx(ci.low, abs=1e-6) and hi == pytest.approx(ci.high, abs=1e-6)


def test_shear_modulus_of_a_line_and_of_a_drop():
    g = np.arange(12) * 1e-5
    s = -3e-4 + 0.137 * g
    assert rec.shear_modulus(g, s, np.ones(12)) == pytest.approx(0.137, rel=LINE_RTOL)
    s_drop = s.copy()
    s_drop[5:] -= 1e-4  # a rearrangement inside the fit range: no modulus
    assert math.isnan(rec.shear_modulus(g, s_drop, np.ones(12)))
    conv = np.ones(12)
    conv[3] = 0
    assert math.isnan(rec.shear_modulus(g, s, conv))


def test_record_files_prefer_the_analysed_record(tiny_records, tmp_path):
    _, paths, _ = tiny_records
    (tmp_path / "seed1.simulation.nc").write_bytes(paths[1]["simulation"].read_bytes())
    (tmp_path / "seed1.nc").write_bytes(paths[1]["analysis"].read_bytes())
    (tmp_path / "seed2.simulation.nc").write_bytes(paths[2]["simulation"].read_bytes())
    (tmp_path / "notes.nc").write_bytes(b"")
    assert [p.name for p in rec.record_files(tmp_path)] == ["seed1.nc", "seed2.simulation.nc"]
    s = rec.summarise_records(rec.record_files(tmp_path))
    assert s["stats"]["n_systems"] == 2 and s["stats"]["n_analysed"] == 1
    assert "| 1 | analysis |" in rec.format_records(s)


def test_league_table_from_records_equals_the_one_from_analysis(tiny_records, tmp_path):
    """The league reads no per-snapshot particle array of analysis.nc (a record keeps the event snapshot's
    only): from the records and the same league and shear files it writes the same tables, byte for byte."""
    from _tiny import TINY

    from jampy.pipeline import league

    cfg, paths, _ = tiny_records
    seeds = (1, 2, 3)
    lg = [TINY / f"seed{s}/league.nc" for s in seeds]
    sh = [TINY / f"seed{s}/shear.nc" for s in seeds]
    res = league.league_table([paths[s]["analysis"] for s in seeds], lg, sh, cfg, tmp_path / "rec")
    league.league_table([TINY / f"seed{s}/analysis.nc" for s in seeds], lg, sh, cfg, tmp_path / "nc")
    assert "softness scored on" in res["softness"]  # the path that read the per-snapshot particle mask
    for name in ("league.csv", "league_curves.csv", "league_by_T.csv"):
        assert (tmp_path / "rec" / name).read_bytes() == (tmp_path / "nc" / name).read_bytes(), name


def test_records_figure_draws_every_record(tmp_path, capsys):
    """``jampy records DIR --figure OUT``: figure S1 of every record, its CSVs the records' own series."""
    import csv

    from jampy import cli

    from _records import N_FRAMES, write_record

    recs = tmp_path / "recs"
    stress_0 = {1: 2e-4, 2: -1e-4, 3: 5e-5}
    events = {1: [100, 400], 2: [], 3: [300]}
    for s in (1, 2, 3):
        write_record(recs / f"seed{s}.simulation.nc", s, events=events[s], phi=0.94, stress_0=stress_0[s])
    cli.main(["records", str(recs), "--figure", str(tmp_path / "fig")])
    assert "3 systems of" in capsys.readouterr().out
    assert (tmp_path / "fig/records_stress_strain.png").stat().st_size > 0
    with open(tmp_path / "fig/records_stress_strain_a_stress_strain.csv") as f:
        rows = [r for r in csv.DictReader(f) if not r["seed"].startswith("#")]
    assert len(rows) == 3 * N_FRAMES
    for s in (1, 2, 3):
        mine = [r for r in rows if int(r["seed"]) == s]
        assert float(mine[0]["shear_stress"]) == pytest.approx(stress_0[s], rel=1e-12)
        marked = {int(r["frame"]): r["event"] for r in mine if r["event"]}
        want = dict.fromkeys(events[s], "event")
        if events[s]:
            want[max(events[s])] = "selected"
        assert marked == want
        assert {r["status"] for r in mine} == {"ok" if events[s] else "skipped"}
    with open(tmp_path / "fig/records_stress_strain_b_histogram.csv") as f:
        hist = [r for r in csv.DictReader(f) if not r["bin_lo"].startswith("#")]
    assert sum(int(r["count_analysed"]) for r in hist) == 2 and sum(int(r["count_skipped"]) for r in hist) == 1
    neg = [r for r in hist if float(r["bin_hi"]) <= 0]
    assert sum(int(r["count_skipped"]) for r in neg) == 1



#: exposures of the synthetic lines below are sums of 1e-5 steps: exact to round-off
EXPOSURE_RTOL = 1e-9


def test_eligible_event_rate_of_synthetic_lines(tmp_path):
    """The Poisson-in-strain rows of ``jampy records``: the strain at sigma_xy >= 0 of a stress line
    sigma_xy = stress_0 + 0.05 gamma is known in closed form (all 1000 steps; from gamma = 0.0041, 590 steps;
    none), and the expected number of systems without an event is the sum of Poisson P(0) at the pooled rate."""
    from _records import write_record

    for seed, (events, s0) in enumerate((([100, 300], 1e-4), ([500], -2.05e-4), ([], -1e-3)), start=1):
        write_record(tmp_path / f"seed{seed}.simulation.nc", seed, events=events, phi=0.84, stress_0=s0)
    s = rec.summarise_records(rec.record_files(tmp_path))
    x = np.array([0.01, 590e-5, 0.0])
    np.testing.assert_allclose([r["strain_at_nonnegative_stress"] for r in s["rows"]], x, rtol=EXPOSURE_RTOL)
    r = s["stats"]["event_rate"]
    rate = 3 / x.sum()
    assert r["rate"] == pytest.approx(rate, rel=EXPOSURE_RTOL) and r["events"] == 3 and r["observed_without"] == 1
    p0 = scipy.stats.poisson.pmf(0, rate * x)
    assert r["expected_without"] == pytest.approx(p0.sum(), rel=EXPOSURE_RTOL)
    assert r["p_all_reference"] == pytest.approx((1 - p0.mean()) ** 100, rel=1e-6)
    assert r["dispersion"] == pytest.approx(1.0)  # counts 2, 1, 0: variance 1, mean 1
    assert "| non-negligible events per unit strain at sigma_xy >= 0" in rec.format_records(s)


def test_records_update_rewrites_only_the_generated_parts(tmp_path, capsys):
    """``jampy records DIR --update FILE``: the block between the records markers and the row of the records'
    N in the size-trend table are regenerated (the row's numbers counted by hand here); everything else of the
    file is kept, a second update changes nothing, and a file without the markers is refused by name."""
    from _records import write_record

    from jampy import cli

    recs = tmp_path / "recs"
    recs.mkdir()
    for seed, events in ((1, [100, 300]), (2, [500]), (3, [])):
        write_record(recs / f"seed{seed}.simulation.nc", seed, events=events, phi=0.84, stress_0=2e-4)
    doc = tmp_path / "R.md"
    head = "# Campaign\n\nprose kept\n\n"
    table = ("| N | systems | selectable |\n|---|---|---|\n| 32 | 8 | 3/8 |\n| 64 | 1 | 0/1 |\n")
    doc.write_text(head + "<!-- begin: records -->\nold table\n<!-- end: records -->\n\nmore prose\n\n"
                   "<!-- rows: size trend -->\n\n" + table + "\nend\n")
    cli.main(["records", str(recs), "--update", str(doc)])
    text = doc.read_text()
    assert text.startswith(head) and "old table" not in text and "more prose" in text and text.endswith("\nend\n")
    assert "| with a selectable event (PE drop at sigma_xy >= 0) | 2/3 = 0.67" in text
    row = next(ln for ln in text.splitlines() if ln.startswith("| 64 |"))
    # events 2, 1, 0: mean 1.00, SEM 1/sqrt(3); per 1000 particles 1000 x 1/64; |sigma_xy(0)| = 2e-4 exactly
    assert row.split(" | ")[:6] == ["| 64", "3", "2/3", "1.00 ± 0.58", "1.00 ± 0.58", "15.6"]
    assert "(2.0 ± 0.0)e-4" in row and "| 32 | 8 | 3/8 |" in text
    cli.main(["records", str(recs), "--update", str(doc)])
    assert doc.read_text() == text
    bare = tmp_path / "bare.md"
    bare.write_text("no markers\n")
    capsys.readouterr()
    assert cli.main(["records", str(recs), "--update", str(bare)]) == 1
    assert f"{bare}: needs one line '<!-- begin: records -->'" in capsys.readouterr().err
    assert bare.read_text() == "no markers\n"


def test_analysis_cost_leaves_out_systems_without_an_event(tmp_path):
    """The CPU analyse row is over the systems with a selected event: a skipped system's analysis has no window
    to diagonalise, and its minutes would make the mean a poor estimate of a system's cost."""
    from _records import write_record

    for seed, events, cpu in ((1, [100], 6000.0), (2, [200], 12000.0), (3, [], 60.0)):
        path = tmp_path / f"seed{seed}.simulation.nc"
        write_record(path, seed, events=events, phi=0.84)
        with netCDF4.Dataset(path, "a") as nc:
            nc.cpu_s_analyse = cpu
    s = rec.summarise_records(rec.record_files(tmp_path))
    assert s["stats"]["cpu_s_analyse"][0] == pytest.approx(9000.0) and s["stats"]["cpu_s_analyse"][2] == 2
    assert s["stats"]["cpu_s_jam"][2] == 3
    assert "| CPU analyse (min per system with a selected event) | 150.0 ± 50.0 (n = 2) |" in rec.format_records(s)


def test_analysed_systems_table_is_each_analysis_own_result(tiny_records, tmp_path):
    """The records' table of analysed systems: one row per analysis record with a selected event, its numbers
    the ones analysis.nc holds (read here with netCDF4 alone), the window's snapshots its snapshot_frame's, and
    the summary line the mean of the rows; simulation records and skipped systems have no row."""
    from _tiny import TINY

    _, paths, _ = tiny_records
    for seed in (1, 2, 3):
        (tmp_path / f"seed{seed}.nc").write_bytes(paths[seed]["analysis"].read_bytes())
    (tmp_path / "seed4.simulation.nc").write_bytes(paths[1]["simulation"].read_bytes())
    with netCDF4.Dataset(tmp_path / "seed4.simulation.nc", "a") as nc:
        nc.seed = 4
    s = rec.summarise_records(rec.record_files(tmp_path))
    text = rec.format_records(s)
    header = next(ln for ln in text.splitlines() if ln.startswith("| seed | event frame | strain |"))
    cols = [c.strip() for c in header.strip("|").split("|")]
    rows = {int(ln.split("|")[1]): dict(zip(cols, (c.strip() for c in ln.strip("|").split("|"))))
            for ln in text.splitlines()[text.splitlines().index(header) + 2:] if ln.startswith("| ")}
    expected, omega = set(), []
    for seed in (1, 2, 3):
        with netCDF4.Dataset(TINY / f"seed{seed}/analysis.nc") as a:
            if a.status != "ok":
                continue
            expected.add(seed)
            r = rows[seed]
            assert int(r["event frame"]) == a.event_frame
            assert int(r["window snapshots"]) == len(a["snapshot_frame"])
            assert float(r["omega_C (tau^-1)"]) == pytest.approx(a.omega_c, rel=5e-3)
            assert float(r["Spearman rho"]) == pytest.approx(a.spearman, abs=5e-3)
            assert float(r["critical-mode overlap"]) == pytest.approx(a.critical_overlap, abs=5e-3)
            assert int(r["mode overlapping most (0 = critical)"]) == a.max_overlap_mode
            assert int(r["unstable excluded"]) == a.n_unstable_excluded
            assert r["frame t by the gradient flow"] == f"{a.frame_t_flow} ({a.frame_t_flow_steps:,} steps)".replace(
                ",", " ")
            omega.append(float(a.omega_c))
    assert expected and set(rows) == expected
    assert s["stats"]["omega_c"][0] == pytest.approx(np.mean(omega), rel=1e-12)
    assert s["stats"]["omega_c"][2] == len(expected)
    assert f"overlaps most in {s['stats']['critical_mode_overlaps_most']} of {len(expected)}." in text
    assert sum(s["stats"]["frame_t_flow"].values()) == len(expected)


def test_flow_check_adds_the_verdict_to_an_older_record(tiny_records, tmp_path):
    """``jampy flow-check`` on a record without the frame t flow (as written before the analysis computed it):
    the verdict it adds is the one the analysis wrote for the same frame t; every other attribute and every
    variable are unchanged; a second run leaves the file alone, --force redoes it, a simulation record or a
    step cap of 0 is refused or left alone with a message."""
    from jampy.io import analysis_nc

    _, paths, _ = tiny_records
    seed = next(s for s in (1, 2, 3) if netCDF4.Dataset(paths[s]["analysis"]).status == "ok")
    old = tmp_path / f"seed{seed}.nc"
    old.write_bytes(paths[seed]["analysis"].read_bytes())
    with netCDF4.Dataset(old, "a") as nc:  # a record of format version 0 without the flow's verdict
        for k in (*analysis_nc.FLOW_ATTRS, "format_version", analysis_nc.RECORD_ATTRIBUTE):
            nc.delncattr(k)

    def content(path):
        with netCDF4.Dataset(path) as nc:
            return ({k: str(nc.getncattr(k)) for k in nc.ncattrs()},
                    {k: np.ma.filled(v[:], -7).tobytes() if v.dtype != str else str(list(v[:]))
                     for k, v in nc.variables.items()})

    before = content(old)
    r = subprocess.run(["jampy", "flow-check", str(old)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "frame t by the gradient flow" in r.stdout
    after = content(old)
    assert after[1] == before[1]
    added = {k: v for k, v in after[0].items() if k not in before[0]}
    assert set(added) == set(analysis_nc.FLOW_ATTRS)
    assert {k: v for k, v in after[0].items() if k in before[0]} == before[0]
    ref = content(paths[seed]["analysis"])[0]
    for k in ("frame_t_flow", "frame_t_flow_steps", "frame_t_flow_max_steps"):
        assert added[k] == ref[k], k
    assert float(added["frame_t_flow_fall"]) == pytest.approx(float(ref["frame_t_flow_fall"]), rel=1e-9, abs=1e-16)
    stamp = old.stat().st_mtime_ns
    r = subprocess.run(["jampy", "flow-check", str(old)], capture_output=True, text=True)
    assert r.returncode == 0 and "already has a verdict" in r.stdout and old.stat().st_mtime_ns == stamp
    r = subprocess.run(["jampy", "flow-check", str(old), "--force", "--max-steps", "10"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    with netCDF4.Dataset(old) as nc:
        assert (nc.frame_t_flow_max_steps, nc.frame_t_flow_steps) == (10, min(10, int(ref["frame_t_flow_steps"])))
        # the selected event's per-event verdict follows its attributes (the record has them: the tiny run's)
        sel = int(np.flatnonzero(nc["all_event_selected"][:])[0])
        assert int(nc["all_event_flow_steps"][sel]) == nc.frame_t_flow_steps
        assert int(nc["all_event_flow"][sel]) == analysis_nc.FLOW_CODES[nc.frame_t_flow]
    r = subprocess.run(["jampy", "flow-check", str(old), "--max-steps", "0"], capture_output=True, text=True)
    assert r.returncode != 0 and "--max-steps" in r.stderr
    sim = tmp_path / f"seed{seed}.simulation.nc"
    sim.write_bytes(paths[seed]["simulation"].read_bytes())
    r = subprocess.run(["jampy", "flow-check", str(sim)], capture_output=True, text=True)
    assert r.returncode == 0 and "nothing to test" in r.stdout


#: ||D||_2 of the synthetic records below (eps/d^2), as the N = 2500 packings' (~4)
SYNTHETIC_NORM = 4.0


def test_frames_not_minima_threshold_nan_padding_and_unconverged():
    """A frame counts when its lowest eigenvalue is below -rel_tol ||D|| and FIRE converged there: the boundary
    on both sides, NaN padding (fewer modes than k) ignored, an unconverged frame left out, bad input refused."""
    tol = rec.NOT_MINIMUM_REL_TOL * SYNTHETIC_NORM
    w = np.full((6, 3), 1e-3)
    w[1, 0] = -1.01 * tol  # just below: counts
    w[2, 0] = -0.99 * tol  # just above: round-off, not counted
    w[3] = [np.nan, -5e-3, 1e-3]  # padding, the negative in another column
    w[4, 2] = -1.0  # not converged: left out
    w[5] = np.nan  # no modes at all
    conv = np.array([1, 1, 1, 1, 0, 1], bool)
    assert rec.frames_not_minima(w, conv, SYNTHETIC_NORM).tolist() == [1, 3]
    assert rec.frames_not_minima(w, conv, SYNTHETIC_NORM, rel_tol=0.0).tolist() == [1, 2, 3]
    with pytest.raises(ValueError, match="positive number"):
        rec.frames_not_minima(w, conv, math.nan)
    with pytest.raises(ValueError, match="against 5 frames"):
        rec.frames_not_minima(w, conv[:5], SYNTHETIC_NORM)


def _analysis_config() -> str:
    """The ``analysis_config`` attribute of an analysis record of the synthetic records' configuration."""
    import json

    from _records import record_config

    return json.dumps(jconfig.analysis_identity(jconfig.validate(record_config())), sort_keys=True)


def test_records_count_frames_that_are_not_minima(tmp_path):
    """Synthetic analysis records with set negative eigenvalues: the records summary names exactly those frames,
    the event frames t among them (selected or not) and leaves a record without the per-frame modes out."""
    from _records import N_FRAMES, write_record

    from jampy.io import analysis_nc

    neg = {1: {300: -1e-5, 500: -1e-4, 700: -1e-7}, 2: {100: -2e-3}}  # -1e-7 is above -1e-6 ||D||: not counted
    analysis_config = _analysis_config()
    for seed, events in ((1, [100, 500]), (2, [100, 600]), (3, [200])):
        path = tmp_path / f"seed{seed}.nc"
        write_record(path, seed, events=events, phi=0.84)
        with netCDF4.Dataset(path, "a") as nc:
            nc.record_stage = "analysis"
            nc.analysis_config = analysis_config
            nc.setncatts({k: v for k, v in analysis_nc.ATTRIBUTE_DEFAULTS.items() if k not in nc.ncattrs()})
            if seed == 3:  # an analysis record without the per-frame spectrum
                continue
            nc.createDimension("lowest", 4)
            nc.createDimension("mode", 5)
            low = np.tile([1e-3, 2e-3, 3e-3, 4e-3], (N_FRAMES, 1))
            for f, v in neg[seed].items():
                low[f, 1] = v
            nc.createVariable("lowest_omega2", "f8", ("frame", "lowest"))[:] = low
            nc.createVariable("omega2_event", "f8", ("mode",))[:] = [1e-3, 0.1, 1.0, 2.0, SYNTHETIC_NORM]
    s = rec.summarise_records(rec.record_files(tmp_path))
    rows = {int(r["seed"]): r for r in s["rows"]}
    assert rows[1]["frames_not_minima"] == [300, 500] and rows[2]["frames_not_minima"] == [100]
    assert rows[3]["frames_not_minima"] is None
    assert s["stats"]["not_minima"] == {"systems": 2, "frames": 2 * N_FRAMES, "not_minima": 3, "events": 4,
                                        "events_not_minima": 2, "selected_not_minima": 1}
    text = rec.format_records(s)
    assert "| 2 (t: 500) |" in text and "| 1 (t: 100) |" in text and "| n/a |" in text
    assert "3 of 2002 in 2 analysed systems; 2 of their 4 non-negligible events" in text


def test_records_by_flow_against_the_records_themselves():
    """jampy records --by-flow: the groups are the records' frame_t_flow verdicts, the group means of omega_C and
    of the top critical-mode particle's vibrality rank at the window's far end equal those computed straight from
    the files (netCDF4), and the cell statistics cover every rank-curve cell but the held-out T*."""
    import math

    import netCDF4

    from jampy.pipeline import compare
    from jampy.pipeline.record import record_files

    from _tiny import ROOT

    paths = record_files(ROOT / "reproduction")
    cmp = compare.compare_by_flow(paths)
    verdict, omega, far = {}, {}, {}
    for p in paths:
        with netCDF4.Dataset(p) as nc:
            if nc.getncattr("record_stage") != "analysis" or int(nc.getncattr("event_frame")) < 0:
                continue
            seed = int(nc.getncattr("seed"))
            verdict[seed] = nc.getncattr("frame_t_flow") if "frame_t_flow" in nc.ncattrs() else "not tested"
            omega[seed] = float(nc.getncattr("omega_c"))
            dg = np.round(np.asarray(nc["snapshot_dgamma"][:]), 12)
            far[seed] = dict(zip(dg, np.ma.filled(nc["rank_v"][0, 0, :], np.nan)))  # critical_mode, top 1
    assert cmp["groups"]["a"] == sorted(s for s, v in verdict.items() if v == "minimum")
    assert cmp["groups"]["b"] == sorted(s for s, v in verdict.items() if v == "not a minimum")
    assert set(cmp["groups"]["neither"]) == {s for s, v in verdict.items() if v not in ("minimum", "not a minimum")}
    for g in ("a", "b"):
        x = np.array([omega[s] for s in cmp["groups"][g]])
        q = cmp["quantities"]["omega_c"][g]
        # tolerance: the same float64 numbers summed in another order
        assert q["mean"] == pytest.approx(x.mean(), rel=1e-12)
        assert q["sem"] == pytest.approx(x.std(ddof=1) / math.sqrt(len(x)), rel=1e-12)
        head = {k: c for k, *cs in cmp["headline"] for c in [cs[0 if g == "a" else 1]]}
        key = next(k for k in head if k[0] == "vibrality" and k[1] == "critical_mode" and k[3] > 0)
        # a system whose window is shorter (an event early in the shear) has no snapshot there
        v = np.array([far[s].get(key[3], np.nan) for s in cmp["groups"][g]])
        assert head[key]["mean"] == pytest.approx(np.nanmean(v), rel=1e-12)
    z = cmp["quantities"]["omega_c"]
    assert z["z"] == pytest.approx((z["a"]["mean"] - z["b"]["mean"]) / math.hypot(z["a"]["sem"], z["b"]["sem"]))
    c = cmp["cells"]
    assert c["n"] > 1000 and 0 <= c["fraction_beyond"] <= 1 and 0 < c["p_median"] <= 1 and 0 < c["p_beyond"] <= 1
    assert "c_Topt_heldout" not in {k[0] for k, *_ in cmp["headline"]}
    # the cells are ranks.csv's of each group alone (ensemble.rank_curves on that group's records)
    by_seed = {int(netCDF4.Dataset(p).getncattr("seed")): p for p in paths}
    for g, col in (("a", 1), ("b", 2)):
        rows = ensemble.rank_curves([ensemble.load_system(by_seed[s]) for s in cmp["groups"][g]])[0]
        ref = {(r["metric"], r["definition"], r["rearranger"], round(float(r["dgamma"]), 12)): r for r in rows}
        for entry in cmp["headline"]:
            r = ref[entry[0]]
            assert entry[col]["mean"] == pytest.approx(r["mean"], rel=1e-12)
            assert entry[col]["n"] == r["n_systems"]
            if np.isfinite(r["sem"]):
                assert entry[col]["sem"] == pytest.approx(r["sem"], rel=1e-9, abs=1e-15)
    out = compare.format_by_flow(cmp)
    assert "| omega_C (tau^-1) |" in out and "nan" not in out
    for s, v in cmp["groups"]["neither"].items():  # seeds named as seeds
        assert f"seed {s} ({v})" in out
    r = subprocess.run(["jampy", "records", str(ROOT / "reproduction"), "--by-flow", "--update", "X.md"],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "--update" in r.stderr


def _committed_analysed():
    """The committed N = 2500 analysed records with a selected event, read straight with netCDF4: seed ->
    (snapshot dgamma, rank_c (definition, rearranger, snapshot, T), rank_v, T_opt under the selected tie rule)."""
    from _tiny import ROOT

    from jampy.vocabulary import TIE_RULES

    out = {}
    for p in sorted((ROOT / "reproduction").glob("seed*.nc")):
        if not p.name[4:-3].isdigit():
            continue
        with netCDF4.Dataset(p) as nc:
            if nc.getncattr("record_stage") != "analysis" or int(nc.getncattr("event_frame")) < 0:
                continue
            q = TIE_RULES.index(nc.getncattr("t_opt_ties"))
            out[int(nc.getncattr("seed"))] = tuple(np.ma.filled(nc[k][:].astype(float), np.nan) for k in
                                                   ("snapshot_dgamma", "rank_c", "rank_v"))
            out[int(nc.getncattr("seed"))] += (np.ma.filled(nc["t_opt_rules"][q].astype(float), np.nan),)
    return out


def _window(values, dgamma, lo, hi):
    import warnings

    keep = (np.round(dgamma, 12) >= lo) & (np.round(dgamma, 12) < hi)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a window part without a value: NaN, left out
        return np.nanmean(values[keep]) if keep.any() else np.nan


def _mean_sem_n(x):
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return x.mean(), x.std(ddof=1) / math.sqrt(len(x)), len(x)


def test_headline_paired_numbers_against_the_records_themselves():
    """The paired comparisons beside the paper's statements (jampy.pipeline.headline) recomputed here from the
    committed records' own arrays (netCDF4, no jampy reader): r_c(T = 50) - r_v of the top critical-mode particle
    over the window, r_c(T = 10) - r_v on either side of dgamma = 0.0015 for both definitions, and <T_opt>'s far
    half minus near half."""
    from jampy.pipeline.headline import CROSSOVER_DGAMMA, WINDOW_HALF, headline
    from jampy.pipeline.record import record_files

    from _tiny import ROOT

    data = _committed_analysed()
    paths = [p for p in record_files(ROOT / "reproduction") if p.name[4:-3].isdigit()]
    rows = {r["key"]: r for r in headline([ensemble.load_system(p) for p in paths])}
    top = 1.0  # past the window's far end (dgamma <= 0.002)
    # tolerance: the same float64 numbers averaged in another order
    rel = 1e-9
    want = _mean_sem_n([_window(rc[0, 0, :, 49] - rv[0, 0], dg, 0.0, top) for dg, rc, rv, _ in data.values()])
    assert rows["cm_c50_minus_v"]["stats"]["critical_mode"] == pytest.approx(want, rel=rel)
    for key, lo, hi in (("c10_minus_v_near", 0.0, CROSSOVER_DGAMMA), ("c10_minus_v_far", CROSSOVER_DGAMMA, top)):
        for d, name in enumerate(("critical_mode", "d2min")):
            want = _mean_sem_n([_window(rc[d, 0, :, 9] - rv[d, 0], dg, lo, hi) for dg, rc, rv, _ in data.values()])
            assert rows[key]["stats"][name] == pytest.approx(want, rel=rel), (key, name)
    for d, name in enumerate(("critical_mode", "d2min")):
        want = _mean_sem_n([_window(t[d, 0], dg, WINDOW_HALF, top) - _window(t[d, 0], dg, 0.0, WINDOW_HALF)
                            for dg, _, _, t in data.values()])
        assert rows["topt_trend"]["stats"][name] == pytest.approx(want, rel=rel), name
    assert rows["selected"]["ours"].startswith(f"{len(data)} of {len(data) + 1} ")  # seed 3 has none


def test_records_face_the_paper_in_markdown_and_in_text(tmp_path, capsys):
    """``jampy records DIR``: a heading before every table, the paper's statement beside the selected-event rows;
    --format text has aligned columns and no Markdown; --section prints the chosen parts alone and --no-headings
    drops the headings."""
    from _records import write_record

    from jampy import cli

    recs = tmp_path / "recs"
    recs.mkdir()
    for seed, events in ((1, [100, 300]), (2, [500]), (3, [])):
        write_record(recs / f"seed{seed}.simulation.nc", seed, events=events, phi=0.84)
    assert cli.main(["records", str(recs), "--format", "markdown"]) in (0, None)
    md = capsys.readouterr().out
    lines = md.splitlines()
    starts = [i for i, ln in enumerate(lines) if ln.startswith("|") and (i == 0 or not lines[i - 1].startswith("|"))]
    assert len(starts) == 3  # the paper's statements (the selected-event row alone here), events, systems
    for i in starts:
        assert lines[i - 2].startswith("## ") and lines[i - 1] == "", lines[i]
    assert "| systems with a selected event | 100 of 100 systems | 2 of 3 (0.67, 95 % Wilson interval" in md
    assert "| 2/3 = 0.67, 95 % CI [0.21, 0.94] | 100 of 100 systems (N = 2500) |" in md
    assert cli.main(["records", str(recs)]) in (0, None)
    text = capsys.readouterr().out
    assert "|" not in text and "## " not in text
    assert "Events and packings\n===================" in text
    row = next(ln for ln in text.splitlines() if ln.startswith("with a selectable event"))
    assert row.split("  ")[0] == "with a selectable event (PE drop at sigma_xy >= 0)" and row.endswith("(N = 2500)")
    assert cli.main(["records", str(recs), "--format", "markdown", "--section", "systems", "--no-headings"]) in (0, None)
    part = capsys.readouterr().out
    assert part.startswith("| seed | stage |") and "#" not in part and len(part.splitlines()) == 2 + 3


def test_markdown_to_text_aligns_columns():
    from jampy.report.markdown import markdown_to_text, without_headings

    md = "## T\n\n| a | bb |\n| --- | --- |\n| ccc | d |\n\nprose"
    assert markdown_to_text(md) == "T\n=\n\na    bb\nccc  d\n\nprose"
    assert without_headings(md) == "| a | bb |\n| --- | --- |\n| ccc | d |\n\nprose"


def test_records_configuration_is_the_records_own():
    """The configuration a records folder carries (jampy.pipeline.record.records_config) has the simulation and
    analysis hashes the committed records were made with; records of two configurations are refused by name."""
    from jampy import config as jconfig
    from jampy.pipeline.record import record_files, records_config

    from _tiny import ROOT

    paths = [p for p in record_files(ROOT / "reproduction") if p.name[4:-3].isdigit()]
    cfg = records_config(paths)
    for p in paths:
        with netCDF4.Dataset(p) as nc:
            assert jconfig.simulation_hash(cfg) == nc.getncattr("config_hash")
            assert jconfig.analysis_hash(cfg) == nc.getncattr("analysis_hash")
    other = record_files(ROOT / "reproduction_ftol")
    with pytest.raises(rec_io.RecordError, match="different configurations") as exc:
        records_config([paths[0], *other])
    assert str(paths[0]) in str(exc.value) and str(other[0]) in str(exc.value)


def test_report_from_records_needs_no_configuration_file(tiny_records, tmp_path, monkeypatch):
    """``jampy records DIR --report OUT`` in a folder without config.yaml: the report's tables equal those of
    ``jampy report`` with the run's configuration (ranks.csv and the others byte for byte) and report.md is there."""
    from jampy import cli

    cfg, _, out = tiny_records
    monkeypatch.chdir(tmp_path)
    assert cli.main(["records", str(out), "--report", str(tmp_path / "rep"), "--format", "markdown"]) in (0, None)
    ensemble.summarise(ensemble.system_files(out), tmp_path / "ref", cfg=cfg)
    assert (tmp_path / "rep" / "report.md").exists() and (tmp_path / "rep" / "fig3.png").exists()
    for name in ("ranks.csv", "t_opt.csv", "systems.csv"):
        assert (tmp_path / "rep" / name).read_bytes() == (tmp_path / "ref" / name).read_bytes(), name


def test_results_page_tables_equal_what_their_commands_print():
    """Every generated table of the results page (docs/results/_tables/, each included by a page of docs/results/)
    and README.md's headline table are what their `jampy records` commands print on the committed records now,
    and the page includes each of its tables."""
    import importlib.util

    from _tiny import ROOT

    spec = importlib.util.spec_from_file_location("results_tables", ROOT / "docs/results/tables.py")
    tables = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tables)
    page = "".join(p.read_text() for p in sorted((ROOT / "docs/results").glob("*.md")))  # every results page
    for name in tables.TABLES:
        committed = (tables.TABLES_DIR / name).read_text()
        assert committed == tables.render(name), f"docs/results/_tables/{name}: rerun python docs/results/tables.py"
        assert f"_tables/{name}" in page, name
    readme = tables.README.read_text()
    assert tables.readme_with_table(readme, tables._run(tables.README_TABLE)) == readme, \
        "README.md's headline table: rerun python docs/results/tables.py"


def test_readme_ensemble_example_runs(capsys):
    """README.md's ensemble block runs as printed on the committed records and prints the number its comment
    gives: the mean vibrality rank of the top critical-mode particle at dgamma = 0.002 over the records,
    recomputed here from the files with netCDF4."""
    import re

    from _tiny import ROOT

    text = (ROOT / "README.md").read_text()
    code = re.search(r"<!-- example: ensemble -->\s*```python\n(.*?)```", text, re.S).group(1)
    import os

    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        exec(compile(code, "README.md", "exec"), {})
    finally:
        os.chdir(cwd)
    printed = float(capsys.readouterr().out.split()[-1])
    # critical_mode, top 1, at dgamma = 0.002 (a system whose window is shorter has no value there)
    v = [rv[0, 0][np.round(dg, 12) == 0.002][0] if np.any(np.round(dg, 12) == 0.002) else np.nan
         for dg, _, rv, _ in _committed_analysed().values()]
    want = float(np.nanmean(v))
    # tolerance: the same float64 numbers averaged in another order
    assert printed == pytest.approx(want, rel=1e-12)
    assert f"{want:.4f}" in code  # the comment's number
