"""Refusals at the weak spots: each a clear line before any work (docs/howto/when_things_go_wrong.md)."""

from __future__ import annotations

import errno
import io
import json
import subprocess
import tarfile
import time

import pytest
import yaml
from _tiny import ROOT, snakemake, tiny_config
from test_write_rule import small_shear_nc

from jampy import cli
from jampy import config as jconfig
from jampy.io import packing, run_guard


def _run(argv, capsys):
    rc = cli.main([str(a) for a in argv])
    return rc, capsys.readouterr().err.strip()


def _overlay(tmp_path, text):
    p = tmp_path / "over.yaml"
    p.write_text(text)
    return p


def test_a_long_run_name_is_refused_by_validate(tmp_path, capsys):
    p = _overlay(tmp_path, f"run_name: {'r' * 300}\n")
    rc, err = _run(["validate", p, "--base", ROOT / "config.yaml"], capsys)
    assert rc == 2 and "config key 'run_name': 300 characters, at most 100" in err


def test_a_key_given_twice_is_refused_naming_key_and_line(tmp_path, capsys):
    p = _overlay(tmp_path, "run_name: a\nshear:\n  dgamma: 1.0e-4\n  dgamma: 2.0e-4\n")
    with pytest.raises(jconfig.ConfigError, match=r"over.yaml:4:3: not valid YAML: duplicate key 'dgamma' \(first "
                                                   r"given on line 3"):
        jconfig.read_yaml(p)
    rc, err = _run(["validate", p, "--base", ROOT / "config.yaml"], capsys)
    assert rc == 2 and "duplicate key 'dgamma'" in err and "\n" not in err


@pytest.mark.slow
def test_snakemake_refuses_a_key_given_twice_in_a_configfile(tmp_path):
    text = (ROOT / "tests/config/tiny.yaml").read_text() + "\nrun_name: twice\n"
    p = _overlay(tmp_path, text)
    work = tmp_path / "work"
    r = subprocess.run(snakemake("-n", "--cores", "1", "--configfile", p, workdir=work), cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode != 0 and "duplicate key 'run_name'" in r.stdout + r.stderr


def test_a_binary_config_is_one_line(tmp_path, capsys):
    p = tmp_path / "config.yaml"
    p.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe" + bytes(range(256)))
    rc, err = _run(["validate", p, "--no-base"], capsys)
    assert rc == 2 and f"{p}: not a text file" in err and "\n" not in err and "Traceback" not in err


@pytest.mark.parametrize("key", ["dir", "packings"])
def test_records_inside_results_are_refused(key, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    raw = yaml.safe_load((ROOT / "config.yaml").read_text())
    raw["records"] = {key: "results/campaign"}
    with pytest.raises(jconfig.ConfigError, match=f"config key 'records.{key}': results/campaign is inside results/"):
        jconfig.validate(raw)
    raw["records"] = {key: "campaign"}
    jconfig.validate(raw)


def test_a_failed_analysis_is_reported_failed(tmp_path, capsys):
    """The job log ends with the error line, so `jampy status` says failed, not running."""
    from jampy.pipeline import status

    cfg = tiny_config()
    run = tmp_path / "results" / "tiny"
    nc = small_shear_nc(run / "seed1/shear.nc", config_hash=jconfig.simulation_hash(cfg))
    for f in ("initial.data", "jammed.data"):
        (run / "seed1" / f).write_text("x\n")
    cfgfile = tmp_path / "c.yaml"
    jconfig.write_resolved(cfg, cfgfile)
    log = run / "logs/analyse_system/seed1.log"
    log.parent.mkdir(parents=True)
    log.write_text(f"[{time.strftime('%H:%M:%S')}] seed1: 2 frames of N = 32\n")
    import netCDF4

    with netCDF4.Dataset(nc, "a") as ds:
        ds["potential_energy"][1] = float("nan")
    rc, err = _run(["analyse", "--config", cfgfile, "--nc", nc, "--out", run / "seed1/analysis.nc", "--log", log],
                   capsys)
    assert rc == 1
    assert "jampy: error:" in log.read_text().splitlines()[-1]
    st = status.system_status(run, 1)
    assert st.state == "failed" and "potential_energy" in st.detail, st


def test_the_rule_never_notes_a_failure_into_an_input(tmp_path, capsys):
    src = tmp_path / "shear.nc"
    src.write_bytes(b"not touched\n")
    rc, err = _run(["analyse", "--config", tmp_path / "c.yaml", "--nc", src, "--out", tmp_path / "a.nc", "--log", src],
                   capsys)
    assert rc == 1 and "is also an input" in err
    assert src.read_bytes() == b"not touched\n"


def test_a_full_disk_names_the_file(tmp_path, capsys, monkeypatch):
    from jampy.io import frame as frame_file

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(frame_file, "write", full)
    nc = small_shear_nc(tmp_path / "seed1/shear.nc")
    out = tmp_path / "f.npz"
    rc, err = _run(["frame", nc, "--out", out, "--T-max", "2"], capsys)
    assert rc == 1 and f"{out}: disk full" in err and "\n" not in err


def test_a_damaged_checkpoint_hints_at_deleting_it(tmp_path, monkeypatch):
    from jampy.simulate import runner
    from jampy.simulate.checkpoint import Checkpoint

    data, table = tmp_path / "jammed.data", tmp_path / "hertz.table"
    data.write_text("data\n")
    table.write_text("table\n")
    monkeypatch.setattr(Checkpoint, "last_step", lambda self: 3)
    monkeypatch.setattr(Checkpoint, "write_set_commands", lambda self, m: None)
    monkeypatch.setattr(Checkpoint, "affine_starts", lambda self, record: [])
    monkeypatch.setattr(Checkpoint, "runs", lambda self: [])

    def broken(*a, **k):
        raise runner.LammpsError("shear: LAMMPS shear.lmp exited with status 1: ERROR: Invalid LAMMPS restart file")

    monkeypatch.setattr(runner, "run_lammps", broken)
    stage = runner.CheckpointedStage("shear.lmp", "frame", outputs=("dump",), in_checkpoint={"record": "record.tsv"},
                                     resume=lambda ck, m, v: True)
    part = tmp_path / "shear.partial"
    with pytest.raises(runner.LammpsError, match=f"resumed from the checkpoint of frame 3 in {part}: .* delete {part} "
                                                  "and rerun"):
        runner.run_checkpointed(stage, {"data_in": str(data), "table_file": str(table)}, part, {}, tmp_path / "l.log",
                                None, 1, "seed1 shear")


def _archive(path, seed, *, link: bool):
    ident = {"seed": seed, "config_hash": "abc", "sha256": {}}
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tar:
        for name, data in (("identity.json", json.dumps(ident).encode()),
                           (f"seed{seed}/compress.tsv", b"# step\n")):
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
        info = tarfile.TarInfo(f"seed{seed}/jammed.data")
        if link:
            info.type, info.linkname = tarfile.SYMTYPE, "/etc/passwd"
            tar.addfile(info)
    path.write_bytes(buf.getvalue())
    return path


@pytest.mark.parametrize("link", [True, False])
def test_an_archive_member_that_is_a_link_is_named(link, tmp_path):
    p = _archive(tmp_path / "seed1.packing.tar.gz", 1, link=link)
    msg = "member seed1/jammed.data is a symbolic link" if link else "no member seed1/jammed.data"
    with pytest.raises(packing.PackingError, match=msg):
        packing.read(p)
    with pytest.raises(packing.PackingError):
        packing.extract(p, tmp_path / "run", seed=1, simulation_hash="abc")
    assert not (tmp_path / "run").exists()


def test_a_changed_protocol_without_run_config_keeps_the_kept_packing(tmp_path, monkeypatch):
    """results/<run>/config.yaml deleted and the compression changed: the run folder's restored kept packing
    would be compressed again; the run guard refuses before any job."""
    monkeypatch.chdir(tmp_path)
    cfg = tiny_config()
    cfg["records"] = {**cfg["records"], "dir": "kept"}
    run = tmp_path / "results" / cfg["run_name"] / "seed1"
    run.mkdir(parents=True)
    (run / "jammed.data").write_text("jammed\n")
    (run / "compress.tsv").write_text("# step phi p\n")
    (tmp_path / "kept").mkdir()
    packing.write(tmp_path / "kept/seed1.packing.tar.gz", run.parent, 1,
                  {"config_hash": jconfig.simulation_hash(cfg), "packing_hash": jconfig.packing_hash(cfg)})
    run_guard.check_run_directory(cfg)  # the same protocol: nothing to refuse
    other = {**cfg, "compression": {**cfg["compression"], "dphi": cfg["compression"]["dphi"] / 2}}
    with pytest.raises(jconfig.ConfigError, match="is the kept packing .*seed1.packing.tar.gz"):
        run_guard.check_run_directory(other)
