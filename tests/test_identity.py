"""Every file knows what it is and every command checks what it is given.

Each case below is refused before any work, in one line that names the file (or key) and what
differs, instead of finishing with exit 0 and a wrong or lost result.
"""

from __future__ import annotations

import json
import shutil
import subprocess

import netCDF4
import pytest
import yaml
from _tiny import ROOT, TINY, snakemake

from jampy import cli
from jampy import config as jconfig
from jampy.io import run_guard
from jampy.io.paths import OutputError, atomic, check_output
from jampy.pipeline import ensemble
from jampy.simulate.runner import P_OVERSHOOT_FACTOR, report_overshoot


def _cfg_over(text: str) -> dict:
    base = yaml.safe_load((ROOT / "config.yaml").read_text())
    return jconfig.merge(base, yaml.safe_load(text))


def _run(argv, capsys):
    rc = cli.main(argv)
    err = capsys.readouterr().err.strip()
    return rc, err


# ---------------------------------------------------------------- configuration: names and numbers


@pytest.mark.parametrize("name", ["..", ".", ".hidden", "-x", "a/b", ""])
def test_run_name_stays_inside_results(name):
    with pytest.raises(jconfig.ConfigError, match="run_name"):
        jconfig.validate(_cfg_over(f"run_name: '{name}'"), ensemble=True)


@pytest.mark.parametrize("key", ["shear.gamma_final", "shear.dgamma", "analysis.window", "compression.p_target",
                                 "compression.f_tol", "fire.timestep", "shear.e_tol", "system.phi_initial"])
@pytest.mark.parametrize("value", [".nan", ".inf", "-.inf"])
def test_non_finite_numbers_are_refused_naming_the_key(key, value):
    sec, k = key.split(".")
    with pytest.raises(jconfig.ConfigError, match=rf"'{key}': .*finite"):
        jconfig.validate(_cfg_over(f"{sec}: {{{k}: {value}}}"), ensemble=True)


def test_every_number_key_of_the_schema_rejects_nan():
    """Checked on every float key of the schema."""
    base = yaml.safe_load((ROOT / "config.yaml").read_text())
    n = 0

    def walk(sch, path):
        nonlocal n
        for name, sub in sch.get("properties", {}).items():
            if sub.get("type") == "object" and "properties" in sub:
                walk(sub, path + [name])
            elif sub.get("type") == "number":
                over = {}
                d = over
                for p in path:
                    d = d.setdefault(p, {})
                d[name] = float("nan")
                with pytest.raises(jconfig.ConfigError, match=rf"'{'.'.join(path + [name])}': nan"):
                    jconfig.validate(jconfig.merge(base, over), ensemble=True)
                n += 1

    walk(jconfig.schema(), [])
    assert n >= 20


def test_unquoted_exponent_gets_a_hint():
    with pytest.raises(jconfig.ConfigError, match=r"'shear.f_tol': '1e-8' was read as a string.*write 1.0e-8"):
        jconfig.validate(_cfg_over("shear: {f_tol: 1e-8}"), ensemble=True)


def test_duplicate_horizons_are_refused():
    with pytest.raises(jconfig.ConfigError, match=r"'analysis.T_report': \[50, 10, 50\] lists an entry twice"):
        jconfig.validate(_cfg_over("analysis: {T_report: [50, 10, 50]}"), ensemble=True)


# ---------------------------------------------------------------- outputs


def test_output_equal_to_an_input_is_refused(tmp_path):
    f = tmp_path / "shear.nc"
    f.write_bytes(b"x")
    (tmp_path / "link.nc").symlink_to(f)
    for out in (f, tmp_path / "link.nc", tmp_path / "." / "shear.nc"):
        with pytest.raises(OutputError, match="also an input"):
            check_output(out, [f])
    assert f.read_bytes() == b"x"


def test_existing_output_needs_force_and_folder_is_refused(tmp_path):
    f = tmp_path / "a.nc"
    f.write_bytes(b"x")
    with pytest.raises(OutputError, match="exists: pass --force"):
        check_output(f)
    assert check_output(f, force=True) == f
    with pytest.raises(OutputError, match="is a folder"):
        check_output(tmp_path)


def test_unwritable_output_is_refused_before_work(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if subprocess.run(["touch", str(ro / "probe")]).returncode == 0:
            pytest.skip("running as a user who can write into a read-only folder (root)")
        with pytest.raises(OutputError, match="cannot write"):
            check_output(ro / "x.nc")
    finally:
        ro.chmod(0o700)
    with pytest.raises(OutputError, match="cannot write"):
        check_output("/proc/jampy/x.nc")


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    out = tmp_path / "a.nc"
    with pytest.raises(RuntimeError):
        with atomic(out) as tmp:
            tmp.write_text("half")
            raise RuntimeError("killed")
    assert list(tmp_path.iterdir()) == []
    with atomic(out) as tmp:
        assert tmp.suffix == ".nc"
        tmp.write_text("whole")
    assert out.read_text() == "whole" and list(tmp_path.iterdir()) == [out]


def test_overshoot_of_the_target_pressure_is_reported(tmp_path, caplog):
    import logging

    rec = tmp_path / "compress.tsv"
    rec.write_text("# step phi pressure pe fire_iterations rms_force energy_change converged\n"
                   "0 0.84 0.001 1 10 1e-8 1e-12 1\n1 0.85 0.05 1 10 1e-8 1e-12 1\n")
    lg = logging.getLogger("jampy.test.overshoot")
    with caplog.at_level(logging.WARNING, logger="jampy.test.overshoot"):
        assert report_overshoot(rec, 0.02, lg) == pytest.approx(2.5)
    assert "overshoots" in caplog.text and f"{P_OVERSHOOT_FACTOR:.1f}" in caplog.text
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="jampy.test.overshoot"):
        assert report_overshoot(rec, 0.04, lg) == pytest.approx(1.25)
    assert caplog.text == ""


# ---------------------------------------------------------------- files that do not belong together (tiny run)


@pytest.fixture(scope="module")
def run_copy(tiny_run, tmp_path_factory):
    """A private copy of the tiny run (tests here may break it)."""
    dst = tmp_path_factory.mktemp("run") / "results" / "tiny"
    shutil.copytree(TINY, dst)
    return tiny_run, dst


def test_analyse_refuses_its_own_input_as_output(run_copy, capsys):
    cfg, d = run_copy
    nc = d / "seed1/shear.nc"
    before = nc.read_bytes()
    rc, err = _run(["analyse", "--config", str(d / "config.yaml"), "--nc", str(nc), "--out", str(nc)], capsys)
    assert rc == 1 and "also an input" in err and "\n" not in err
    assert nc.read_bytes() == before


def test_analyse_refuses_existing_output_without_force(run_copy, capsys):
    cfg, d = run_copy
    rc, err = _run(["analyse", "--config", str(d / "config.yaml"), "--nc", str(d / "seed1/shear.nc"),
                    "--out", str(d / "seed1/analysis.nc")], capsys)
    assert rc == 1 and "--force" in err


def test_copied_trajectory_is_refused_by_analyse_and_report(run_copy, tmp_path, capsys):
    cfg, d = run_copy
    (tmp_path / "seed3").mkdir()
    shutil.copy(d / "seed2/shear.nc", tmp_path / "seed3/shear.nc")
    rc, err = _run(["analyse", "--config", str(d / "config.yaml"), "--nc", str(tmp_path / "seed3/shear.nc"),
                    "--out", str(tmp_path / "seed3/analysis.nc")], capsys)
    assert rc == 2 and "holds the trajectory of seed 2, not of seed3" in err
    assert not (tmp_path / "seed3/analysis.nc").exists()
    shutil.copy(d / "seed2/analysis.nc", tmp_path / "seed3/analysis.nc")  # a copy under another seed's name
    with pytest.raises(ensemble.MismatchError, match="both seed 2"):
        ensemble.summarise([d / "seed2/analysis.nc", tmp_path / "seed3/analysis.nc"], tmp_path / "rep")
    assert not (tmp_path / "rep").exists()


def test_report_refuses_a_system_analysed_with_other_keys(run_copy, tmp_path):
    cfg, d = run_copy
    other = {**cfg, "analysis": {**cfg["analysis"], "n_rearrangers": 3}}
    from jampy.pipeline.system import analyse_system

    analyse_system(d / "seed2/shear.nc", other, tmp_path / "analysis.nc")
    paths = [d / "seed1/analysis.nc", tmp_path / "analysis.nc", d / "seed3/analysis.nc"]
    with pytest.raises(ensemble.MismatchError, match=r"different analysis configurations.*analysis.n_rearrangers: 5 -> 3"):
        ensemble.summarise(paths, tmp_path / "rep")
    with pytest.raises(ensemble.MismatchError, match=r"analysis.nc: analysis configuration .*n_rearrangers: 3 -> 5"):
        ensemble.summarise(paths[1:2], tmp_path / "rep", cfg=cfg)
    summary = ensemble.summarise([d / f"seed{s}/analysis.nc" for s in (1, 2, 3)], tmp_path / "rep", cfg=cfg,
                                 shear_paths=[d / f"seed{s}/shear.nc" for s in (1, 2, 3)])
    assert summary["stats"]["n_systems"] == 3


def test_report_refuses_a_trajectory_of_another_seed(run_copy, tmp_path):
    cfg, d = run_copy
    (tmp_path / "seed1").mkdir()
    shutil.copy(d / "seed2/shear.nc", tmp_path / "seed1/shear.nc")
    with pytest.raises(ensemble.MismatchError, match="is not the trajectory of"):
        ensemble.summarise([d / "seed1/analysis.nc"], tmp_path / "rep", cfg=cfg,
                           shear_paths=[tmp_path / "seed1/shear.nc"])


def test_export_refuses_another_systems_analysis_and_bad_horizons(run_copy, tmp_path, capsys):
    cfg, d = run_copy
    rc, err = _run(["export", "--nc", str(d / "seed1/shear.nc"), "--analysis", str(d / "seed2/analysis.nc"),
                    "--out", str(tmp_path / "x")], capsys)
    assert rc == 2 and "is not the analysis of" in err and "seed 2" in err
    with pytest.raises(SystemExit) as exc:  # checked by the argument parser (jampy.config.positive_int)
        _run(["export", "--nc", str(d / "seed1/shear.nc"), "--T", "0", "-5", "--out", str(tmp_path / "x")], capsys)
    assert exc.value.code == 2 and "argument --T: 0 must be > 0" in capsys.readouterr().err
    rc, err = _run(["export", "--nc", str(d / "seed1/shear.nc"), "--T", "10", "10", "--out", str(tmp_path / "x")],
                   capsys)
    assert rc == 2 and "horizons must be distinct integers >= 1" in err
    assert not (tmp_path / "x").exists()


def test_truncated_analysis_is_named_in_one_line(run_copy, tmp_path, capsys):
    cfg, d = run_copy
    bad = tmp_path / "seed1" / "analysis.nc"
    bad.parent.mkdir()
    data = (d / "seed1/analysis.nc").read_bytes()
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=rf"{bad}: cannot be read.*delete it and rerun"):
        ensemble.load_system(bad)
    rc, err = _run(["report", "--config", str(d / "config.yaml"), "--analysis", str(bad),
                    "--out-dir", str(tmp_path / "rep")], capsys)
    assert rc == 1 and str(bad) in err and "\n" not in err and "Traceback" not in err


def test_league_refuses_a_league_file_of_another_analysis(run_copy, tmp_path):
    cfg, d = run_copy
    from jampy.pipeline import league

    lg = tmp_path / "league.nc"
    shutil.copy(d / "seed1/league.nc", lg)
    with netCDF4.Dataset(lg, "a") as nc:
        nc.analysis_hash = "000000000000"
    with pytest.raises(ensemble.MismatchError, match="scored from another analysis"):
        league.league_table([d / f"seed{s}/analysis.nc" for s in (1, 2, 3)],
                            [lg, d / "seed2/league.nc", d / "seed3/league.nc"],
                            [d / f"seed{s}/shear.nc" for s in (1, 2, 3)], cfg, tmp_path / "out")


def test_files_record_what_they_are(run_copy):
    cfg, d = run_copy
    with netCDF4.Dataset(d / "seed1/analysis.nc") as nc:
        assert nc.analysis_hash == jconfig.analysis_hash(cfg)
        assert json.loads(nc.analysis_config) == jconfig.analysis_identity(cfg)
        assert nc.config_hash == jconfig.simulation_hash(cfg) and int(nc.seed) == 1
    from jampy.io.record import file_identity

    with netCDF4.Dataset(d / "seed1/analysis.nc") as nc:
        assert nc.source_shear == file_identity(d / "seed1/shear.nc")  # name, size, SHA-256 of the input
    with netCDF4.Dataset(d / "seed1/league.nc") as nc:
        assert nc.analysis_hash == jconfig.analysis_hash(cfg) and int(nc.seed) == 1
        assert nc.source_analysis == file_identity(d / "seed1/analysis.nc")


# ---------------------------------------------------------------- the run guard without results/<run>/config.yaml


def test_run_guard_reads_the_files_when_config_yaml_is_gone(run_copy, tmp_path):
    cfg, d = run_copy
    root = tmp_path / "results"
    shutil.copytree(d, root / "tiny")
    (root / "tiny/config.yaml").unlink()
    run_guard.check_run_directory(cfg, results_root=root)  # the same configuration: fine
    sim = {**cfg, "shear": {**cfg["shear"], "f_tol": 2e-8}}
    with pytest.raises(jconfig.ConfigError, match=r"shear.nc was computed with simulation configuration"):
        run_guard.check_run_directory(sim, results_root=root)
    ana = {**cfg, "analysis": {**cfg["analysis"], "n_rearrangers": 3}}
    with pytest.raises(jconfig.ConfigError, match=r"analysis.nc was computed with analysis configuration"):
        run_guard.check_run_directory(ana, results_root=root)
    split = {**cfg, "analysis": {**cfg["analysis"], "frames_per_job": 5}}
    run_guard.check_run_directory(split, results_root=root)  # how the work is split changes no result
    capped = {**cfg, "analysis": {**cfg["analysis"], "flow_check_steps": 10}}
    run_guard.check_run_directory(capped, results_root=root)  # the frame t flow's cap is written with its verdict
    assert jconfig.analysis_hash(capped) == jconfig.analysis_hash(cfg) != jconfig.analysis_hash(ana)


def test_deleted_intermediate_is_remade(run_copy, tmp_path):
    cfg, d = run_copy
    work = tmp_path / "w"
    shutil.copytree(d, work / "results" / "tiny")
    (work / "results/tiny/seed2/analysis.nc").unlink()
    r = subprocess.run(snakemake("-n", "--rerun-triggers", "mtime", "--configfile", ROOT / "tests/config/tiny.yaml",
                                 workdir=work), cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    planned = r.stdout
    assert "rule analyse_system" in planned and "seed2/analysis.nc" in planned
    assert "rule report" in planned
    assert "seed1/analysis.nc" not in planned.split("rule analyse_system")[1].split("rule")[0]
