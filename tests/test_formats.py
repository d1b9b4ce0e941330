"""File format versions (jampy.io.formats): every older version reads through its format's upgrade, a newer one is
refused, a missing field is an error naming file and field, and an in-place upgrade changes nothing but what the
upgrade adds.

The fixtures (tests/fixtures/formats/, written by tests/fixtures/make_format_fixtures.py) are tiny files of format
version 0: the current writer's output cut back to the layout of the files written before formats carried a
version.
"""

from __future__ import annotations

import json
import math
import re
import shutil
import tarfile
from pathlib import Path

import netCDF4
import numpy as np
import pytest

from jampy.io import analysis_nc, formats, league_nc, packing, shear_nc, upgrade, window_chunk
from jampy.io import record as rec_io

ROOT = Path(__file__).resolve().parents[1]
FIX = ROOT / "tests/fixtures/formats"
#: the netCDF fixtures of format version 0 and their format
NETCDF = {"analysis_v0.nc": "analysis", "record_v0/seed1.nc": "record", "shear_v0.nc": "shear",
          "league_v0.nc": "league"}


def _copy(tmp_path, name) -> Path:
    out = tmp_path / name
    out.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(FIX / name, out)
    return out


def _raw_attrs(path) -> dict:
    with netCDF4.Dataset(path) as nc:
        return {k: nc.getncattr(k) for k in nc.ncattrs()}


def test_every_format_is_registered_with_a_whole_upgrade_chain():
    assert set(formats.FORMATS) == {"shear", "analysis", "record", "league", "window_chunk", "packing"}
    for fmt in formats.FORMATS.values():
        assert fmt.supported == tuple(range(fmt.oldest, fmt.current + 1)) and fmt.current >= 1
        assert set(fmt.upgrades) == set(range(fmt.oldest, fmt.current))
    with pytest.raises(ValueError, match="format toy: no upgrade step from version 1"):
        formats.Format("toy", 3, {0: lambda c: None, 2: lambda c: None})


def test_the_fixtures_are_version_0():
    for name in NETCDF:
        assert formats.ATTRIBUTE not in _raw_attrs(FIX / name), name
    with np.load(FIX / "chunk_v0.npz") as z:
        assert formats.ATTRIBUTE not in z.files and not [k for k in z.files if k.startswith("spectrum_error")]
    with tarfile.open(FIX / "seed1.packing_v0.tar.gz") as tar:
        assert formats.ATTRIBUTE not in json.loads(tar.extractfile("identity.json").read())


def test_an_analysis_of_version_0_reads_upgraded():
    """The attributes version 0 may lack at the values that stand for them; the per-event verdicts 'not recorded',
    which the ensemble table reports as -1 (not recorded), not as a count of 0."""
    path = FIX / "analysis_v0.nc"
    raw = _raw_attrs(path)
    assert "critical_overlap" not in raw and "frame_t_flow" not in raw and "n_unconverged_frames" not in raw
    f = analysis_nc.read(path)
    at, ev = f["attrs"], f["event"]
    assert at["format_version"] == analysis_nc.FORMAT.current == 1
    assert math.isnan(at["critical_overlap"]) and at["n_unconverged_frames"] == 0
    assert at["frame_t_flow"] == "not tested" and at["frame_t_flow_steps"] == -1
    assert at["spearman"] == raw["spearman"]  # what the file has is kept
    np.testing.assert_array_equal(ev["all_event_flow"], [analysis_nc.FLOW_CODES["not recorded"]])
    np.testing.assert_array_equal(ev["all_event_flow_steps"], [-1])
    assert np.isnan(ev["all_event_flow_fall"]).all()
    from jampy.pipeline import ensemble

    s = ensemble.load_system(path)
    assert s.event.frame_t_flow == "not tested" and math.isnan(s.event.critical_overlap)
    row = ensemble.system_rows([s])[0]
    assert (row["events_analysed_minima"], row["events_analysed_not_minima"]) == (-1, -1)
    ds = analysis_nc.open_dataset(path)
    assert ds.attrs["format_version"] == 1 and int(ds["all_event_flow"][0]) == analysis_nc.FLOW_CODES["not recorded"]


def test_a_record_of_version_0_reads_upgraded():
    """box_area from phi and the configuration's diameters (half of the disks of each), computed here from the
    record's own config; the attributes it lacks at their 'not recorded' values; the analysis part as an
    analysis.nc of version 0."""
    path = FIX / "record_v0/seed1.nc"
    raw = _raw_attrs(path)
    assert "box_area" not in raw and "cpu_model" not in raw
    r = rec_io.read(path)
    at = r["attrs"]
    d1, d2 = json.loads(raw["config"])["system"]["diameters"]
    want = np.pi / 4 * (raw["n_atoms"] / 2 * d1**2 + raw["n_atoms"] / 2 * d2**2) / raw["phi"]
    assert at["box_area"] == pytest.approx(want, rel=1e-14)  # one formula, two roundings
    assert (at["cpu_model"], at["minima"], at["compression_affine_starts"]) == ("", "fire", -1)
    assert at["format_version"] == rec_io.FORMAT.current and at["frame_t_flow"] == "not tested"
    f = analysis_nc.read(path)  # a record reads as an analysis.nc, through the record's upgrade
    np.testing.assert_array_equal(f["event"]["all_event_flow"], [analysis_nc.FLOW_CODES["not recorded"]])
    from jampy.pipeline import record as rec

    row = rec.read_summary(path)
    assert row["box_area"] == at["box_area"] and row["frame_t_flow"] == "not tested"


def test_a_shear_nc_of_version_0_reads_upgraded():
    path = FIX / "shear_v0.nc"
    with netCDF4.Dataset(path) as nc:
        assert "converged" not in nc.variables
    with shear_nc.ShearTrajectory(path) as tr:
        at = tr.attrs()
        assert at["format_version"] == 1 and at["compression_unconverged_steps"] == 0 and at["cpu_model"] == ""
        assert tr.converged().all() and len(tr.converged()) == tr.n_frames and "converged" in tr.variables


def test_a_league_chunk_and_packing_of_version_0_read_upgraded():
    lr = league_nc.read(FIX / "league_v0.nc")
    assert lr["format_version"] == 1 and lr["status"] == "skipped"
    st = window_chunk.read(FIX / "chunk_v0.npz", expect="fixture")[7]
    assert math.isnan(st.spectrum_error) and st.n_unstable == 0
    ident, files = packing.read(FIX / "seed1.packing_v0.tar.gz")
    assert ident["format_version"] == 1 and set(files) == {"seed1/jammed.data", "seed1/compress.tsv"}


def _same(a, b) -> None:
    """Two reader results (nested dicts of arrays and scalars) equal, NaN equal to NaN."""
    assert set(a) == set(b)
    for k in a:
        if isinstance(a[k], dict):
            _same(a[k], b[k])
        elif isinstance(a[k], (np.ndarray, tuple, list)):
            _same(dict(enumerate(a[k])), dict(enumerate(b[k]))) if isinstance(a[k], (tuple, list)) else \
                np.testing.assert_array_equal(a[k], b[k])
        elif isinstance(a[k], float) and math.isnan(a[k]):
            assert math.isnan(b[k]), k
        else:
            assert a[k] == b[k], k


READERS = {"analysis": analysis_nc.read, "record": rec_io.read, "league": league_nc.read,
           "shear": lambda p: shear_nc.ShearTrajectory(p).attrs()}


@pytest.mark.parametrize("name", sorted(NETCDF))
def test_an_in_place_upgrade_reads_back_identically(name, tmp_path):
    """upgrade_file: the file at the current version, its variables untouched, read back as the reader read it
    before; a second call does nothing."""
    path = _copy(tmp_path, name)
    before = READERS[NETCDF[name]](path)
    with netCDF4.Dataset(path) as nc:
        nc.set_auto_mask(False)
        old = {k: np.asarray(v[:]) for k, v in nc.variables.items()}
    assert upgrade.format_of(path) == NETCDF[name]
    assert upgrade.upgrade_file(path) is True
    assert _raw_attrs(path)["format_version"] == formats.FORMATS[NETCDF[name]].current
    with netCDF4.Dataset(path) as nc:
        nc.set_auto_mask(False)
        for k, v in old.items():
            np.testing.assert_array_equal(np.asarray(nc[k][:]), v)
    _same(before, READERS[NETCDF[name]](path))
    assert upgrade.upgrade_file(path) is False
    assert not list(path.parent.glob("*.part"))


def test_a_packing_upgrade_keeps_every_member(tmp_path):
    path = _copy(tmp_path, "seed1.packing_v0.tar.gz")
    ident, files = packing.read(path)
    assert upgrade.upgrade_file(path) is True
    again, files2 = packing.read(path)
    assert files2 == files and again == ident
    with tarfile.open(path) as tar:
        assert json.loads(tar.extractfile("identity.json").read())["format_version"] == 1
    assert upgrade.upgrade_file(path) is False


def test_an_upgrade_that_would_change_the_content_is_refused(tmp_path, monkeypatch):
    """A step that changes what the file has (not only adds) is refused and the file left byte for byte."""
    path = _copy(tmp_path, "analysis_v0.nc")
    data = path.read_bytes()

    def bad(c):
        c.attrs["spearman"] = 0.0

    monkeypatch.setitem(analysis_nc.FORMAT.upgrades, 0, bad)
    with pytest.raises(upgrade.UpgradeError, match=rf"{re.escape(str(path))}: the upgrade would change 'spearman'"):
        upgrade.upgrade_file(path)
    assert path.read_bytes() == data and not list(tmp_path.glob("*.part"))


def _set_version(path, value) -> None:
    with netCDF4.Dataset(path, "a") as nc:
        nc.format_version = value


@pytest.mark.parametrize("name", sorted(NETCDF))
def test_a_newer_version_is_refused_naming_file_and_versions(name, tmp_path):
    path = _copy(tmp_path, name)
    _set_version(path, 2)
    what = NETCDF[name]
    with pytest.raises(ValueError) as exc:
        READERS[what](path)
    msg = str(exc.value)
    assert str(path) in msg and "format version 2" in msg and "update jampy" in msg and "reads format version 0, 1" in msg
    assert "\n" not in msg
    with pytest.raises(ValueError, match="format version 2"):
        upgrade.upgrade_file(path)


def test_a_newer_chunk_or_packing_is_refused(tmp_path):
    path = tmp_path / "chunk.npz"
    with np.load(FIX / "chunk_v0.npz") as z:
        np.savez(path, **{k: z[k] for k in z.files}, format_version=np.asarray(3))
    with pytest.raises(formats.FormatError, match=rf"{re.escape(str(path))}: window_chunk file of format version 3"):
        window_chunk.read(path)
    arch = _copy(tmp_path, "seed1.packing_v0.tar.gz")
    ident, files = packing.read(arch)
    packing._write_archive(arch, {**ident, "format_version": 2}, files)
    with pytest.raises(formats.FormatError, match="packing file of format version 2 .*reads format version 0, 1"):
        packing.read(arch)


@pytest.mark.parametrize("value", [1.5, "one"])
def test_a_version_that_is_not_an_integer_is_refused(value, tmp_path):
    path = _copy(tmp_path, "analysis_v0.nc")
    _set_version(path, value)
    with pytest.raises(formats.FormatError, match="format_version .* is not an integer"):
        analysis_nc.read(path)


def test_a_current_file_missing_a_field_is_an_error_naming_file_and_field(tmp_path):
    """After the upgrade every field is required: a version-1 file without one is refused, never defaulted."""
    path = _copy(tmp_path, "analysis_v0.nc")
    upgrade.upgrade_file(path)
    with netCDF4.Dataset(path, "a") as nc:
        nc.delncattr("spearman")
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}: no global attribute 'spearman'"):
        analysis_nc.read(path)
    rec = _copy(tmp_path, "record_v0/seed1.nc")
    upgrade.upgrade_file(rec)
    with netCDF4.Dataset(rec, "a") as nc:
        nc.delncattr("box_area")
    with pytest.raises(rec_io.RecordError, match=rf"{re.escape(str(rec))}: no global attribute 'box_area'"):
        rec_io.read(rec)


def test_a_current_analysis_without_a_variable_is_an_error_naming_it(tmp_path):
    src = FIX / "analysis_v0.nc"
    path = tmp_path / "analysis.nc"
    with netCDF4.Dataset(src) as a, netCDF4.Dataset(path, "w") as b:  # version 1 without the per-event verdicts
        b.setncatts({k: a.getncattr(k) for k in a.ncattrs()} | {"format_version": 1})
        for k, v in analysis_nc.ATTRIBUTE_DEFAULTS.items():
            if k not in b.ncattrs():
                b.setncattr(k, v)
        for name, dim in a.dimensions.items():
            b.createDimension(name, len(dim))
        for name, v in a.variables.items():
            b.createVariable(name, v.dtype, v.dimensions)[:] = v[:]
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}: no variable 'all_event_flow'.*which format version 1 has"):
        analysis_nc.read(path)


def test_no_module_outside_io_asks_a_file_its_version():
    """The format version is read and acted on in jampy/io only."""
    outside = [p for p in (ROOT / "jampy").rglob("*.py") if "io" not in p.relative_to(ROOT / "jampy").parts[:1]]
    outside += [ROOT / "Snakefile", *(ROOT / "rules").glob("*.smk")]
    pattern = re.compile(r"format_version|ncattrs\(|\.ATTRIBUTE_DEFAULTS\[.*\] if .* in ")
    hits = [f"{p.relative_to(ROOT)}:{i}" for p in outside for i, line in enumerate(p.read_text().splitlines(), 1)
            if pattern.search(line)]
    assert not hits, hits
