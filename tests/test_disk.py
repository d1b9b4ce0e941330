"""Disk use of a run: what a system folder keeps, measured on the tiny run against `jampy estimate`."""

from __future__ import annotations

import gzip

import pytest

from jampy.pipeline.estimate import estimate

#: the disk model is a sum of per-file formulas with measured constants: the whole folder within 30 %
DISK_RTOL = 0.30
#: a system folder at most this multiple of its netCDF files (logs and text must not dominate)
FOLDER_OVER_NETCDF = 2.0


def _folder(d):
    # shear.dump is a temp() output that the test run keeps (--notemp) for its oracle tests
    return {p.name: p.stat().st_size for p in d.iterdir() if p.is_file() and p.name != "shear.dump"}


def test_system_folder_is_mostly_netcdf(tiny_run):
    from _tiny import TINY

    for seed in (1, 2, 3):
        files = _folder(TINY / f"seed{seed}")
        nc = sum(v for k, v in files.items() if k.endswith(".nc"))
        assert sum(files.values()) <= FOLDER_OVER_NETCDF * nc, files


def test_lammps_logs_are_gzipped_whole(tiny_run):
    """One LAMMPS log per finished stage, whole and gzipped (no plain copy beside it)."""
    from _tiny import TINY

    d = TINY / "seed1"
    for stage in ("create", "compress", "shear"):
        with gzip.open(d / f"{stage}.lammps.log.gz", "rt") as fh:
            whole = fh.read()
        assert not (d / f"{stage}.lammps.log").exists()
        assert whole.startswith("LAMMPS (") and "Total wall time" in whole


def test_compress_log_leaves_one_file(tmp_path):
    from jampy.simulate.runner import compress_log

    log = tmp_path / "shear.lammps.log"
    text = "".join(f"line {i}\n" for i in range(1000))
    log.write_text(text)
    gz = compress_log(log)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["shear.lammps.log.gz"]
    with gzip.open(gz, "rt") as fh:
        assert fh.read() == text


def test_estimate_counts_every_file(tiny_run):
    from _tiny import TINY

    est = estimate(tiny_run)["disk_per_system"]
    measured = [sum(_folder(TINY / f"seed{s}").values()) for s in (1, 2, 3)]
    mean = sum(measured) / len(measured)
    assert sum(est.values()) == pytest.approx(mean, rel=DISK_RTOL), (est, measured)
    names = set(_folder(TINY / "seed1"))
    covered = {n for n in names if any(part in key for key in est for part in (n.split(".")[0], n))}
    assert names <= covered | {n for n in names if n.endswith((".log", ".log.gz"))}, names - covered


#: the whole run folder (systems, hertz.table, report/, league/, logs) against `jampy estimate`'s disk figure: the
#: table is an exact formula, the rest sums constants measured on this run's files; 30 % leaves room for a
#: figure's PNG compressing differently on another matplotlib or event, not for a folder left out (the
#: report alone is 20 % of it, the table 70 %)
RUN_DISK_RTOL = 0.30


def test_estimate_counts_the_whole_run(tiny_run):
    """`jampy estimate`'s disk figure against the bytes of every file of the tiny run (du --apparent-size),
    shear.dump aside (a temp() output that the test run keeps with --notemp)."""
    from _tiny import TINY

    est = estimate(tiny_run)
    files = [p for p in TINY.rglob("*") if p.is_file() and p.name != "shear.dump"]
    measured = sum(p.stat().st_size for p in files)
    assert est["disk_bytes"] == pytest.approx(measured, rel=RUN_DISK_RTOL), (est["disk_bytes"], measured)
    assert set(est["disk_per_run"]) >= {"hertz.table", "report/", "league/"}
    assert est["disk_per_run"]["hertz.table"] == pytest.approx((TINY / "hertz.table").stat().st_size, rel=0.01)


def test_tiny_config_comment_counts_its_events(tiny_run):
    """tests/config/tiny.yaml says how many of its systems have a selected event: systems.csv of the run agrees."""
    import csv
    import re

    from _tiny import ROOT, TINY

    said = re.search(r"(\d+) of its (\d+) systems have a\s*#?\s*selected event, seed (\d+) none",
                     (ROOT / "tests/config/tiny.yaml").read_text())
    assert said, "the comment of tests/config/tiny.yaml does not state the count"
    rows = list(csv.DictReader((TINY / "report/systems.csv").open()))
    assert len(rows) == int(said[2])
    assert sum(r["status"] == "ok" for r in rows) == int(said[1])
    assert [int(r["seed"]) for r in rows if r["status"] != "ok"] == [int(said[3])]


def test_a_gz_log_name_is_the_finished_log(tmp_path):
    """--lammps-log X.gz (what the rules declare): LAMMPS writes X while it runs, X.gz is what is left."""
    from jampy.simulate.runner import plain_log

    assert plain_log(tmp_path / "shear.lammps.log.gz") == tmp_path / "shear.lammps.log"
    assert plain_log(tmp_path / "shear.lammps.log") == tmp_path / "shear.lammps.log"
