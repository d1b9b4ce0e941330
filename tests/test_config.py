"""Config validation: bad values fail before any LAMMPS run, naming the key."""

import copy
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from jampy import config as jconfig
from jampy.io import run_guard

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def cfg():
    return yaml.safe_load((ROOT / "config.yaml").read_text())


def test_shipped_configs_are_valid(cfg):
    out = jconfig.validate(cfg)
    assert out["system"]["n_particles"] == cfg["system"]["n_particles"]
    for extra in ["tests/config/tiny.yaml", "config/paper.yaml"]:
        merged = copy.deepcopy(cfg)
        for sec, val in yaml.safe_load((ROOT / extra).read_text()).items():
            if isinstance(val, dict):
                merged.setdefault(sec, {}).update(val)
            else:
                merged[sec] = val
        jconfig.validate(merged)


def test_paper_config_has_paper_parameters():
    p = yaml.safe_load((ROOT / "config/paper.yaml").read_text())
    assert p["system"]["n_particles"] == 2500 and p["system"]["n_systems"] == 100
    assert p["fire"]["timestep"] == 0.005 and p["compression"]["dphi"] == 1e-4
    assert p["shear"]["dgamma"] == 1e-5 and p["shear"]["gamma_final"] == 0.01
    assert p["compression"]["f_tol"] == 1e-7 and p["shear"]["f_tol"] == 1e-8
    # the paper's affine start of every step, although config.yaml (merged under it) extrapolates
    merged = jconfig.load(ROOT / "config.yaml", ROOT / "config/paper.yaml")
    assert not merged["compression"]["extrapolate"] and not merged["shear"]["extrapolate"]


@pytest.mark.parametrize("files, predictor", [(["config.yaml"], "1"), (["config.yaml", "config/paper.yaml"], "0"),
                                              (["config.yaml", "tests/config/tiny.yaml"], "0")])
def test_compression_start_reaches_lammps(files, predictor, capsys):
    """compression.extrapolate as the shipped configurations set it is what the compression's LAMMPS
    command gets (-var predictor): on in config.yaml, the affine start in the paper's and the tiny one."""
    import json

    from jampy import cli

    cfg = jconfig.load(*(ROOT / f for f in files))
    cli.main(["lammps-command", "compress", "--config-json", json.dumps(cfg)])
    words = capsys.readouterr().out.split()
    assert words[words.index("predictor") + 1] == predictor


def test_affine_comparison_config_is_the_campaign_but_the_compression_start():
    """config/reproduction_affine.yaml (docs/results/reproduction.md, "The extrapolated compression start") differs from the campaign
    in compression.extrapolate alone, whether or not it is merged over config/reproduction.yaml."""
    camp = jconfig.load(ROOT / "config.yaml", ROOT / "config/reproduction.yaml")
    alone = jconfig.load(ROOT / "config.yaml", ROOT / "config/reproduction_affine.yaml")
    merged = jconfig.load(ROOT / "config.yaml", ROOT / "config/reproduction.yaml", ROOT / "config/reproduction_affine.yaml")
    assert jconfig.job_config(alone) == jconfig.job_config(merged)
    diffs = jconfig.leaf_diffs(jconfig.job_config(camp), jconfig.job_config(alone), jconfig.JOB_SECTIONS)
    assert diffs == ["run_name: 'reproduction' -> 'reproduction_affine'", "compression.extrapolate: True -> None"]
    assert camp["compression"]["extrapolate"] and not alone["compression"]["extrapolate"]
    assert set(jconfig.seeds(alone)) <= set(jconfig.seeds(camp))
    assert alone["records"]["enabled"] and alone["records"]["dir"] != camp["records"]["dir"]


def test_ftol_study_config_is_the_campaign_but_the_shear_tolerance():
    """config/reproduction_ftol.yaml (docs/results/reproduction.md, "Open questions") merged over the campaign differs from it in
    shear.f_tol alone (and run_name), shares its packing configuration, so it reads the campaign's kept packings
    (records.packings), and keeps its own records."""
    from jampy.pipeline import record as rec

    camp = jconfig.load(ROOT / "config.yaml", ROOT / "config/reproduction.yaml")
    study = jconfig.load(ROOT / "config.yaml", ROOT / "config/reproduction.yaml", ROOT / "config/reproduction_ftol.yaml")
    diffs = jconfig.leaf_diffs(jconfig.job_config(camp), jconfig.job_config(study), jconfig.JOB_SECTIONS)
    assert diffs == ["run_name: 'reproduction' -> 'reproduction_ftol'", "shear.f_tol: 1e-08 -> 1e-10"]
    assert jconfig.packing_hash(study) == jconfig.packing_hash(camp)
    assert jconfig.simulation_hash(study) != jconfig.simulation_hash(camp)
    assert rec.packing_path(study, 1) == rec.packing_path(camp, 1) == Path("reproduction/seed1.packing.tar.gz")
    assert rec.record_path(study, 1) != rec.record_path(camp, 1)


def test_defaults_filled(cfg):
    del cfg["fire"]["vdfmax"]
    out = jconfig.validate(cfg)
    assert out["fire"]["vdfmax"] == 2000
    assert out["lammps"]["mpi_ranks"] == 1


@pytest.mark.parametrize(
    "edit, key, words",
    [
        (lambda c: c["system"].__setitem__("n_particles", 255), "system.n_particles", "odd"),
        (lambda c: c["shear"].__setitem__("dgamma", 0.0), "shear.dgamma", "minimum of 0"),
        (lambda c: c["shear"].__setitem__("dgamma", -1e-5), "shear.dgamma", "minimum of 0"),
        (lambda c: c["system"].__setitem__("phi_initial", 1.2), "system.phi_initial", "maximum of 1"),
        (lambda c: c["system"].__setitem__("phi_initial", 0.0), "system.phi_initial", "minimum of 0"),
        (lambda c: c["system"].__setitem__("n_particels", 10), "system.n_particels", "unknown key"),
        (lambda c: c.__setitem__("colour", "red"), "colour", "unknown key"),
        (lambda c: c["system"].__setitem__("n_particles", "256"), "system.n_particles", "not of type"),
        (lambda c: c["fire"].__setitem__("timestep", "fast"), "fire.timestep", "not of type"),
        (lambda c: c["fire"].__setitem__("on_unconverged", "ignore"), "fire.on_unconverged", "is not one of"),
        (lambda c: c["shear"].__setitem__("gamma_final", 0.010005), "shear.gamma_final", "whole number"),
        (lambda c: c["table"].__setitem__("spacing", "log"), "table.spacing", "is not one of"),
    ],
)
def test_bad_values_name_the_key(cfg, edit, key, words):
    edit(cfg)
    with pytest.raises(jconfig.ConfigError) as exc:
        jconfig.validate(cfg)
    msg = str(exc.value)
    assert f"'{key}'" in msg, msg
    assert words in msg, msg


def test_cli_validate_reports_key(tmp_path, cfg):
    cfg["system"]["n_particles"] = 33
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(cfg))
    r = subprocess.run([sys.executable, "-m", "jampy.cli", "validate", str(p)], capture_output=True, text=True)
    assert r.returncode == 2
    assert "system.n_particles" in r.stderr and "odd" in r.stderr


def test_snakemake_fails_before_any_job(tmp_path, cfg):
    """A bad config stops Snakemake at parse time: no job, no results directory."""
    cfg["run_name"] = "badcfg_test"
    cfg["shear"]["dgamma"] = -1.0
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(cfg))
    from _tiny import snakemake

    r = subprocess.run(snakemake("--cores", "1", "--configfile", p, workdir=tmp_path / "work"), cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode != 0
    assert "shear.dgamma" in r.stdout + r.stderr
    assert not (tmp_path / "work" / "results" / "badcfg_test").exists()


def test_changed_simulation_config_refuses_existing_run(tmp_path, cfg):
    full = jconfig.validate(cfg)
    jconfig.write_resolved(full, tmp_path / full["run_name"] / "config.yaml")
    run_guard.check_run_directory(full, results_root=tmp_path)  # same config: fine
    changed = copy.deepcopy(full)
    changed["shear"]["dgamma"] = 2e-5
    with pytest.raises(jconfig.ConfigError, match=r"shear\.dgamma"):
        run_guard.check_run_directory(changed, results_root=tmp_path)


def test_lammps_seeds_independent():
    a = [jconfig.lammps_seeds(s) for s in range(1, 200)]
    flat = [x for pair in a for x in pair]
    assert len(set(flat)) == len(flat)
    assert all(1 <= x <= 900_000_000 for x in flat)
    assert jconfig.lammps_seeds(7) == jconfig.lammps_seeds(7)


def test_settings_are_the_validated_configuration():
    """settings(cfg): every key of the validated configuration as a frozen attribute, defaults from the schema."""
    import dataclasses

    cfg = jconfig.load(ROOT / "config.yaml")
    s = jconfig.settings(cfg)
    assert s.as_dict() == cfg  # nothing lost or added: lists come back as lists
    assert s.analysis.T_max == cfg["analysis"]["T_max"] and s.analysis.league.enabled is cfg["analysis"]["league"]["enabled"]
    assert s.analysis.T_report == tuple(cfg["analysis"]["T_report"])  # hashable, immutable
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.analysis.T_max = 3
    assert jconfig.settings(s) is s
    # a per-system job's configuration lacks the ensemble keys and may lack whole sections: schema defaults
    job = jconfig.validate(jconfig.job_config(cfg, ("run_name", *jconfig.SIMULATION_SECTIONS)))
    sj = jconfig.settings(job)
    assert sj.system.n_systems is None and sj.system.n_particles == cfg["system"]["n_particles"]
    schema_default = jconfig.schema()["properties"]["analysis"]["properties"]["window"]["default"]
    assert sj.analysis.window == schema_default


@pytest.mark.parametrize("records, records_league, league_enabled, built", [
    (False, False, True, True), (False, True, False, False),  # no records: analysis.league.enabled decides
    (True, False, True, False), (True, True, False, True),  # records: records.league decides
])
def test_builds_league(cfg, records, records_league, league_enabled, built):
    cfg = copy.deepcopy(cfg)
    cfg.setdefault("records", {}).update(enabled=records, league=records_league)
    cfg.setdefault("analysis", {}).setdefault("league", {})["enabled"] = league_enabled
    full = jconfig.validate(cfg)
    assert jconfig.builds_league(full) is built
    # the records' switch never enters a job's parameters or a hash (records.* are not result keys)
    off = copy.deepcopy(full)
    off["records"]["league"] = not records_league
    assert jconfig.job_config(off) == jconfig.job_config(full)
    assert jconfig.analysis_hash(off) == jconfig.analysis_hash(full)


def test_builds_league_of_a_partial_configuration():
    """A job's or a test's configuration may leave sections out: the schema defaults answer."""
    assert jconfig.builds_league({}) is True  # analysis.league.enabled defaults to true, records to off
    assert jconfig.builds_league({"records": {"enabled": True}}) is False  # records.league defaults to false


def test_a_stored_configuration_without_minima_is_the_paper_protocol():
    """A configuration stored by a jampy without ``analysis.minima`` analysed FIRE's frames: read back it has
    ``minima: fire`` and the analysis hash the record was written with; a current default configuration is
    certified and hashes otherwise."""
    import json

    import netCDF4

    with netCDF4.Dataset(ROOT / "reproduction" / "seed1.nc") as nc:
        stored, want = json.loads(nc.config), nc.analysis_hash
    assert "minima" not in stored.get("analysis", {})
    cfg = jconfig.validate(jconfig.with_implicit(stored))
    assert cfg["analysis"]["minima"] == "fire" and jconfig.analysis_hash(cfg) == want
    assert jconfig.validate(stored)["analysis"]["minima"] == "certified"
    assert jconfig.analysis_hash(jconfig.validate(stored)) != want
