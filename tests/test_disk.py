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
    from _tiny import TINY

    d = TINY / "seed1"
    for stage in ("create", "compress", "shear"):
        with gzip.open(d / f"{stage}.lammps.log.gz", "rt") as fh:
            whole = fh.read().splitlines()
        kept = (d / f"{stage}.lammps.log").read_text().splitlines()
        assert whole[0] == kept[0] and whole[-1] == kept[-1]
        assert len(kept) <= 161 and "Loop time" in "\n".join(whole)


def test_estimate_counts_every_file(tiny_run):
    from _tiny import TINY

    est = estimate(tiny_run)["disk_per_system"]
    measured = [sum(_folder(TINY / f"seed{s}").values()) for s in (1, 2, 3)]
    mean = sum(measured) / len(measured)
    assert sum(est.values()) == pytest.approx(mean, rel=DISK_RTOL), (est, measured)
    names = set(_folder(TINY / "seed1"))
    covered = {n for n in names if any(part in key for key in est for part in (n.split(".")[0], n))}
    assert names <= covered | {n for n in names if n.endswith((".log", ".log.gz"))}, names - covered
