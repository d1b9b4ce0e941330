"""Identity is required: every reader refuses a file without its identity and provenance fields, or with values
outside their vocabulary or range (jampy.io.identity), naming the file and the field; every series a reader
uses is finite, or the message names the file, the variable and the index."""

from __future__ import annotations

import json
import shutil

import netCDF4
import numpy as np
import pytest
from _records import record_config, record_identity, write_record
from _tiny import tiny_config
from test_write_rule import small_shear_nc

from jampy import cli
from jampy import config as jconfig
from jampy.io import analysis_nc, identity
from jampy.io import record as rec_io
from jampy.pipeline import ensemble
from jampy.pipeline import record as rec


def _run(argv, capsys):
    rc = cli.main([str(a) for a in argv])
    return rc, capsys.readouterr().err.strip()


def _attrs(path, **change):
    """Set (value) or delete (None) global attributes of a netCDF file in place."""
    with netCDF4.Dataset(path, "a") as nc:
        for k, v in change.items():
            if v is None:
                nc.delncattr(k)
            else:
                setattr(nc, k, v)


@pytest.fixture
def cfg_file(tmp_path):
    cfg = tiny_config()
    path = tmp_path / "config.yaml"
    jconfig.write_resolved(cfg, path)
    return cfg, path


def _trajectory(tmp_path, cfg, seed=1, folder="seed1"):
    return small_shear_nc(tmp_path / folder / "shear.nc", seed=seed, config_hash=jconfig.simulation_hash(cfg))


# ---------------------------------------------------------------- shear.nc


def test_a_trajectory_without_its_seed_copied_to_another_folder_is_refused(tmp_path, cfg_file, capsys):
    cfg, path = cfg_file
    nc = _trajectory(tmp_path, cfg, seed=2, folder="seed3")
    _attrs(nc, seed=None)
    rc, err = _run(["analyse", "--config", path, "--nc", nc, "--out", tmp_path / "seed3/analysis.nc"], capsys)
    assert rc == 2 and f"{nc}: no global attribute 'seed'" in err and "\n" not in err
    assert not (tmp_path / "seed3/analysis.nc").exists()


@pytest.mark.parametrize("change,message", [({"config_hash": None}, "no global attribute 'config_hash'"),
                                            ({"seed": 0}, "'seed' is 0, it must be >= 1"),
                                            ({"seed": "two"}, "'seed' is 'two', not an integer")])
def test_a_trajectory_with_a_bad_identity_is_refused(change, message, tmp_path, cfg_file, capsys):
    cfg, path = cfg_file
    nc = _trajectory(tmp_path, cfg)
    _attrs(nc, **change)
    rc, err = _run(["analyse", "--config", path, "--nc", nc, "--out", tmp_path / "a.nc"], capsys)
    assert rc == 2 and message in err and str(nc) in err


@pytest.mark.parametrize("variable,index,value", [("potential_energy", 1, np.nan), ("shear_stress", 0, np.inf),
                                                  ("strain", 1, np.nan)])
def test_a_non_finite_series_of_shear_nc_is_named(variable, index, value, tmp_path, cfg_file, capsys):
    """A NaN energy is an error naming file, variable and frame, not a system 'skipped: no PE drop'."""
    cfg, path = cfg_file
    nc = _trajectory(tmp_path, cfg)
    with netCDF4.Dataset(nc, "a") as ds:
        ds[variable][index] = value
    out = tmp_path / "seed1/analysis.nc"
    rc, err = _run(["analyse", "--config", path, "--nc", nc, "--out", out], capsys)
    assert rc == 1 and str(nc) in err and f"{variable}" in err and f"frame {index}" in err, err
    assert not out.exists()


def test_a_non_finite_pressure_is_named_by_the_records_reader(tmp_path, cfg_file):
    """The pressure is read by the record (not by the analysis): its reader names the frame."""
    from jampy.io.shear_nc import ShearTrajectory, TrajectoryError

    cfg, path = cfg_file
    nc = _trajectory(tmp_path, cfg)
    with netCDF4.Dataset(nc, "a") as ds:
        ds["pressure"][0] = -np.inf
    with ShearTrajectory(nc) as tr, pytest.raises(TrajectoryError, match="variable 'pressure' is -inf at frame 0"):
        rec._shear_series(tr)


def test_a_truncated_shear_nc_says_truncated(tmp_path, cfg_file, capsys):
    cfg, path = cfg_file
    nc = _trajectory(tmp_path, cfg)
    data = nc.read_bytes()
    nc.write_bytes(data[: int(len(data) * 0.9)])
    rc, err = _run(["frame", nc, "--frame", "1", "--out", tmp_path / "f.npz"], capsys)
    assert rc == 1 and f"{nc}: truncated" in err and "invalid box" not in err and "\n" not in err, err


# ---------------------------------------------------------------- analysis.nc


@pytest.fixture
def analysed(tmp_path, cfg_file, capsys):
    """A real analysis.nc (the two-frame trajectory: skipped, no PE drop) and its configuration."""
    cfg, path = cfg_file
    nc = _trajectory(tmp_path, cfg)
    out = tmp_path / "seed1/analysis.nc"
    assert _run(["analyse", "--config", path, "--nc", nc, "--out", out], capsys)[0] == 0
    return cfg, out


def test_the_analysis_reads_with_its_identity(analysed):
    cfg, out = analysed
    s = ensemble.load_system(out)
    assert s.seed == 1 and s.status == "skipped" and s.n_events_qualifying == 0


@pytest.mark.parametrize("change,message", [
    ({"analysis_hash": None}, "no global attribute 'analysis_hash'"),
    ({"seed": None}, "no global attribute 'seed'"),
    ({"status": None}, "no global attribute 'status'"),
    ({"status": "fine"}, "'status' is 'fine', not one of ok, skipped"),
    ({"n_events_qualifying": -2}, "'n_events_qualifying' is -2, it must be >= 0"),
    ({"event_frame": 7}, "'event_frame' is 7, it must be in -1 .. -1"),
    ({"analysis_hash": "0123456789ab"}, "is not the hash of its analysis_config"),
])
def test_an_analysis_without_its_identity_is_refused(change, message, analysed, tmp_path):
    """A hand re-analysis without its analysis_hash is not merged; nor one with a bogus outcome."""
    cfg, out = analysed
    _attrs(out, **change)
    with pytest.raises(identity.IdentityError, match=message):
        ensemble.load_system(out)
    with pytest.raises(ValueError, match=message):
        ensemble.summarise([out], tmp_path / "report", cfg=cfg)


def test_an_ok_analysis_with_its_event_frame_out_of_range_is_refused(analysed):
    cfg, out = analysed
    _attrs(out, status="ok", event_frame=5)
    with pytest.raises(identity.IdentityError, match=r"'event_frame' is 5, it must be in 0 \.\. 0"):
        identity.check_analysis(out, analysis_nc.read_attrs(out), n_frames=2)


def test_non_finite_values_of_an_analysis_are_named(analysed):
    cfg, out = analysed
    with netCDF4.Dataset(out, "a") as nc:
        nc["potential_energy"][1] = np.nan
    with pytest.raises(ValueError, match=r"analysis.nc: variable 'potential_energy' is nan at index 1"):
        analysis_nc.read(out)


def test_an_ok_analysis_needs_a_finite_critical_mode_and_ranks():
    attrs = {"status": "ok", "omega_c": np.inf, "omega2_c": 1.0}
    with pytest.raises(ValueError, match="'omega_c' is inf"):
        analysis_nc.check_finite("a.nc", attrs, {}, {})
    ranks = np.full((2, 3, 4), np.nan)
    with pytest.raises(ValueError, match="'rank_c' is NaN everywhere"):
        analysis_nc.check_finite("a.nc", {"status": "ok", "omega_c": 0.1, "omega2_c": 0.01}, {},
                                 {"rank_c": ranks, "rank_v": ranks[..., 0]})


# ---------------------------------------------------------------- records


def _records(tmp_path, n=3):
    d = tmp_path / "recs"
    for s in range(1, n + 1):
        write_record(d / f"seed{s}.simulation.nc", s, events=[100 * s], phi=0.84)
    return d


@pytest.mark.parametrize("change,message", [
    ({"analysis_hash": "0123456789ab"}, "'analysis_hash' 0123456789ab is not the hash of the record's configuration"),
    ({"config_hash": "0123456789ab"}, "'config_hash' 0123456789ab is not the hash of the record's configuration"),
    ({"status": None}, "no global attribute 'status'"),
    ({"record_stage": "bogus"}, "'record_stage' is 'bogus', not one of simulation, analysis"),
    ({"n_events_qualifying": -1}, "'n_events_qualifying' is -1, it must be >= 0"),
    ({"seed": None}, "no global attribute 'seed'"),
    ({"event_frame": 5000}, "'event_frame' is 5000, it must be in 0 .. 999"),
    ({"seed": 7}, "the record of seed 7 under the name of seed 2"),
])
def test_a_record_with_a_bad_identity_is_refused(change, message, tmp_path, capsys):
    d = _records(tmp_path)
    _attrs(d / "seed2.simulation.nc", **change)
    rc, err = _run(["records", d], capsys)
    assert rc == 1 and message in err and "seed2.simulation.nc" in err and "\n" not in err, err


def test_records_of_one_folder_share_the_analysis_configuration(tmp_path, capsys):
    d = _records(tmp_path)
    other = record_config()
    other["analysis"] = {**other["analysis"], "n_rearrangers": 3}
    _attrs(d / "seed3.simulation.nc", **record_identity(other))
    rc, err = _run(["records", d], capsys)
    assert rc == 1 and "different analysis configurations" in err


def test_a_record_with_a_non_finite_series_is_named(tmp_path, capsys):
    d = _records(tmp_path)
    with netCDF4.Dataset(d / "seed1.simulation.nc", "a") as nc:
        nc["shear_potential_energy"][40] = np.nan
    rc, err = _run(["records", d], capsys)
    assert rc == 1 and "seed1.simulation.nc: variable 'shear_potential_energy' is nan at index 40" in err


@pytest.mark.parametrize("folder", ["reproduction", "reproduction_affine", "reproduction_ftol"])
def test_the_committed_records_carry_their_identity(folder):
    from _tiny import ROOT

    paths = rec.record_files(ROOT / folder)
    assert paths
    for p in paths:
        r = rec_io.read(p)  # raises for a missing or wrong identity field
        assert r["attrs"]["seed"] >= 1
    rec.check_same_run([rec.read_summary(p) for p in paths[:2]])


def test_the_committed_analysis_records_read_as_analyses():
    from _tiny import ROOT

    paths = ensemble.system_files(ROOT / "reproduction_ftol")
    systems = [ensemble.load_system(p) for p in paths]
    assert systems and all(s.provenance["analysis_hash"] for s in systems)


def test_a_copied_record_file_is_refused(tmp_path, capsys):
    d = _records(tmp_path)
    shutil.copy(d / "seed1.simulation.nc", d / "seed4.simulation.nc")
    rc, err = _run(["records", d], capsys)
    assert rc == 1 and "seed4.simulation.nc: the record of seed 1 under the name of seed 4" in err
    json.dumps(err)


# ---------------------------------------------------------------- league.nc


@pytest.mark.parametrize("missing", ["seed", "analysis_hash", "status"])
def test_a_league_file_without_its_identity_is_refused(missing, tmp_path):
    from jampy.io import league_nc

    attrs = {"status": "skipped", "reason": "no event", "seed": 1, "config_hash": "a", "analysis_hash": "b"}
    del attrs[missing]
    p = league_nc.write(tmp_path / "league.nc", attrs, None)
    with pytest.raises(identity.IdentityError, match=f"league.nc: no global attribute '{missing}'"):
        league_nc.read(p)


@pytest.mark.parametrize("folder", ["reproduction"])
def test_the_committed_league_files_carry_their_identity(folder):
    from _tiny import ROOT

    from jampy.io import league_nc

    paths = sorted((ROOT / folder).glob("seed*.league.nc"))
    assert paths and all(league_nc.read(p)["seed"] >= 1 for p in paths)
