"""Kept jammed packings (jampy.io.packing; rules pack and unpack): a later machine goes on without
the compression, and its shear is the one the compressed packing gives.

Oracle: the tiny run itself. The shear of a packing restored from its archive must equal, byte
for byte, the shear the tiny run did right after its own compression.
"""

from __future__ import annotations

import copy
import filecmp
import io
import json
import subprocess
import tarfile

import pytest
import yaml

from jampy import config as jconfig
from jampy.io import packing


def _cfg(tiny_run, records_dir):
    cfg = copy.deepcopy(tiny_run)
    cfg["records"] = {**cfg["records"], "enabled": True, "dir": str(records_dir)}
    return cfg


def _pack(cfg, seed, out):
    from _tiny import TINY

    return packing.write(out, TINY, seed, {"config_hash": jconfig.simulation_hash(cfg)})


def _cli_pack(cfg, out):
    """`jampy pack` of the tiny run's seed 1 under ``cfg`` (the workflow's own packer: identity with packing_hash)."""
    from _tiny import TINY

    from jampy import cli

    out.parent.mkdir(parents=True, exist_ok=True)
    return cli.main(["pack", "--config-json", json.dumps(cfg), "--seed", "1", "--run-dir", str(TINY),
                     "--out", str(out)]) == 0


def test_archive_is_reproducible_and_checked(tiny_run, tmp_path):
    from _tiny import TINY

    cfg = _cfg(tiny_run, tmp_path)
    a, b = _pack(cfg, 1, tmp_path / "a.tar.gz"), _pack(cfg, 1, tmp_path / "b.tar.gz")
    assert a.read_bytes() == b.read_bytes()  # no timestamps, owners or order in the bytes
    ident, data = packing.read(a)
    assert ident["seed"] == 1 and set(data) == set(packing.members(1))
    assert data["seed1/jammed.data"] == (TINY / "seed1/jammed.data").read_bytes()

    # restored files equal the originals; an existing jammed.data is not overwritten
    run = tmp_path / "run"
    written = packing.extract(a, run, seed=1, simulation_hash=jconfig.simulation_hash(cfg))
    assert len(written) == 4
    for name in packing.members(1):
        assert filecmp.cmp(run / name, TINY / name, shallow=False), name
    with pytest.raises(packing.PackingError, match="exists; it is not overwritten"):
        packing.extract(a, run, seed=1, simulation_hash=jconfig.simulation_hash(cfg))

    # another seed's or another configuration's packing is refused, naming the archive
    with pytest.raises(packing.PackingError, match="packing of seed 1, not 2"):
        packing.extract(a, tmp_path / "r2", seed=2, simulation_hash=jconfig.simulation_hash(cfg))
    with pytest.raises(packing.PackingError, match="simulation configuration"):
        packing.extract(a, tmp_path / "r3", seed=1, simulation_hash="0" * 16)

    # a damaged member is found by its SHA-256
    with tarfile.open(a) as tar:
        members = {m.name: tar.extractfile(m).read() for m in tar.getmembers()}
    members["seed1/jammed.data"] = members["seed1/jammed.data"].replace(b"Atoms", b"Atomz", 1)
    bad = tmp_path / "bad.tar.gz"
    with tarfile.open(bad, "w:gz") as tar:
        for name, blob in members.items():
            info = tarfile.TarInfo(name)
            info.size = len(blob)
            tar.addfile(info, io.BytesIO(blob))
    with pytest.raises(packing.PackingError, match="damaged"):
        packing.read(bad)
    assert json.loads(members["identity.json"])["sha256"]["seed1/jammed.data"]


def test_workflow_shears_a_kept_packing_without_compressing(tiny_run, tmp_path):
    """A records run whose records.dir holds seed 1's packing: the DAG unpacks it instead of running
    prepare and jam, and the shear equals the tiny run's byte for byte; seed 2, without a packing, is
    compressed and then packed."""
    from _tiny import ROOT, TINY, snakemake

    rec_dir = tmp_path / "records"
    cfg = _cfg(tiny_run, rec_dir)
    _pack(cfg, 1, rec_dir / "seed1.packing.tar.gz")
    over = tmp_path / "records.yaml"
    over.write_text(yaml.safe_dump({"records": {"enabled": True, "dir": str(rec_dir)},
                                    "analysis": {"league": {"enabled": False}}}))
    work = tmp_path / "work"
    base = ["--cores", "2", "--nolock", "--notemp", "--configfile", ROOT / "tests/config/tiny.yaml", over]
    dry = subprocess.run(snakemake("-n", *base, workdir=work), cwd=ROOT, capture_output=True, text=True)
    assert dry.returncode == 0, dry.stdout[-3000:] + dry.stderr[-3000:]
    jobs = [line.split()[1].rstrip(":") for line in dry.stdout.splitlines() if line.startswith("rule ")]
    assert "unpack" in jobs and jobs.count("jam") == len(jconfig.seeds(cfg)) - 1, dry.stdout[-3000:]
    assert jobs.count("pack") == len(jconfig.seeds(cfg)) - 1

    targets = [f"results/tiny/seed{s}/shear.nc" for s in (1, 2)] + [str(rec_dir / "seed2.packing.tar.gz")]
    r = subprocess.run(snakemake(*targets, *base, workdir=work), cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    new = work / "results/tiny"
    assert not (new / "seed1/initial.data").exists()  # seed 1 was never prepared nor compressed
    for s in (1, 2):
        for name in ("jammed.data", "compress.tsv", "shear.dump", "shear.tsv"):
            assert filecmp.cmp(new / f"seed{s}" / name, TINY / f"seed{s}" / name, shallow=False), (s, name)
    # seed 2's packing, written by the workflow, holds its compression
    _, data = packing.read(rec_dir / "seed2.packing.tar.gz")
    assert data["seed2/jammed.data"] == (TINY / "seed2/jammed.data").read_bytes()

    # the next invocation never compresses a restored packing again, even where the table is newer than the
    # unpacked jammed.data (jobs started in parallel) and the archives rewritten afterwards (a checkout)
    import os

    t_data = (new / "seed1/jammed.data").stat().st_mtime
    os.utime(new / "hertz.table", (t_data + 10, t_data + 10))
    for arch in rec_dir.glob("*.packing.tar.gz"):
        os.utime(arch, (t_data + 20, t_data + 20))
    shears = targets[:2]  # (seed 2's archive is a source file now: no rule writes it again)
    again = subprocess.run(snakemake("-n", *shears, *base, workdir=work), cwd=ROOT, capture_output=True, text=True)
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    planned = _planned_jobs(again.stdout)
    assert not {"prepare", "jam", "unpack", "pack"} & set(planned), again.stdout[-3000:]

    # a jammed.data or compress.tsv that is not the kept packing's stops the run before any job, naming the seed
    with (new / "seed1/compress.tsv").open("a") as fh:
        fh.write("# changed\n")
    bad = subprocess.run(snakemake("-n", *shears, *base, workdir=work), cwd=ROOT, capture_output=True, text=True)
    assert bad.returncode != 0 and "of seeds [1]: not the kept packing" in bad.stdout + bad.stderr, bad.stderr[-2000:]


def _planned_jobs(dry_stdout):
    return [line.split()[1].rstrip(":") for line in dry_stdout.splitlines() if line.startswith("rule ")]


def test_league_in_a_records_run_reshears_a_recorded_seed(tiny_run, tmp_path):
    """records.league: the league table of a records run. Seed 1 has an analysed record and a packing and
    nothing in results/: without records.league nothing of it is planned; with it, its packing is unpacked
    and sheared again (the softness reads shear.nc), its league file is made and kept beside the record,
    and the record itself is never remade. analysis.league.enabled alone builds no league in a records run."""
    from _tiny import ROOT, TINY, snakemake

    from jampy.pipeline import record as rec

    rec_dir = tmp_path / "records"
    cfg = _cfg(tiny_run, rec_dir)
    _pack(cfg, 1, rec_dir / "seed1.packing.tar.gz")
    rec.make_record(cfg, TINY / "seed1/shear.nc", rec_dir / "seed1.nc", analysis_path=TINY / "seed1/analysis.nc",
                    compress_tsv=TINY / "seed1/compress.tsv")
    n = len(jconfig.seeds(cfg))
    plans = {}
    for league_on in (False, True):
        over = tmp_path / f"records_{league_on}.yaml"
        over.write_text(yaml.safe_dump({"records": {"enabled": True, "dir": str(rec_dir), "league": league_on},
                                        "analysis": {"league": {"enabled": True}}}))
        dry = subprocess.run(snakemake("-n", "--cores", "2", "--nolock", "--configfile",
                                       ROOT / "tests/config/tiny.yaml", over, workdir=tmp_path / "work"),
                             cwd=ROOT, capture_output=True, text=True)
        assert dry.returncode == 0, dry.stdout[-3000:] + dry.stderr[-3000:]
        plans[league_on] = (_planned_jobs(dry.stdout), dry.stderr)
    jobs, err = plans[False]
    assert "records.league: true" in err  # analysis.league.enabled is ignored, and the log says so
    assert not {"league", "league_system", "record_league", "unpack"} & set(jobs)
    assert jobs.count("shear") == n - 1 and jobs.count("record") == n - 1
    jobs, _ = plans[True]
    assert jobs.count("unpack") == 1 and jobs.count("shear") == n and jobs.count("league_system") == n
    assert jobs.count("record_league") == n and jobs.count("league") == 1
    assert jobs.count("record") == n - 1  # seed 1's analysed record is an input, never remade


def test_packing_serves_runs_of_other_shear_settings(tiny_run, tmp_path):
    """`jampy pack` keeps the packing's own configuration hash (system, compression, fire, table): `jampy unpack`
    of a run with other shear keys restores it, one with another compression is refused naming the two hashes. An
    archive without the packing hash serves only its whole simulation
    configuration until add_packing_hash gives it one, which leaves every member as it was."""
    from _tiny import TINY

    from jampy import cli

    cfg = _cfg(tiny_run, tmp_path)
    other_shear = copy.deepcopy(cfg)
    other_shear["shear"]["dgamma"] = 2 * cfg["shear"]["dgamma"]
    other_shear["shear"]["f_tol"] = cfg["shear"]["f_tol"] / 100
    other_compression = copy.deepcopy(cfg)
    other_compression["compression"]["dphi"] = 2 * cfg["compression"]["dphi"]
    assert jconfig.simulation_hash(other_shear) != jconfig.simulation_hash(cfg)
    assert jconfig.packing_hash(other_shear) == jconfig.packing_hash(cfg) != jconfig.packing_hash(other_compression)

    arch = tmp_path / "seed1.packing.tar.gz"
    assert _cli_pack(cfg, arch)
    assert packing.read(arch)[0]["packing_hash"] == jconfig.packing_hash(cfg)

    def unpack(c, run):
        return cli.main(["unpack", "--config-json", json.dumps(c), "--seed", "1", "--run-dir", str(run),
                         "--archive", str(arch)])

    assert unpack(other_shear, tmp_path / "shear_study") == 0
    assert filecmp.cmp(tmp_path / "shear_study/seed1/jammed.data", TINY / "seed1/jammed.data", shallow=False)
    with pytest.raises(packing.PackingError, match="packing configuration .* this run's is "
                       + jconfig.packing_hash(other_compression)):
        packing.extract(arch, tmp_path / "r_comp", seed=1, simulation_hash=jconfig.simulation_hash(other_compression),
                        packing_hash=jconfig.packing_hash(other_compression))
    assert unpack(other_compression, tmp_path / "r_comp_cli") == 1 and not (tmp_path / "r_comp_cli/seed1").exists()

    old = _pack(cfg, 1, tmp_path / "old.tar.gz")  # identity without packing_hash
    members_before = packing.read(old)[1]
    with pytest.raises(packing.PackingError, match="predates its packing_hash"):
        packing.extract(old, tmp_path / "r_old", seed=1, simulation_hash=jconfig.simulation_hash(other_shear),
                        packing_hash=jconfig.packing_hash(other_shear))
    with pytest.raises(packing.PackingError, match="cannot be computed"):
        packing.add_packing_hash(old, simulation_hash=jconfig.simulation_hash(other_shear),
                                 packing_hash=jconfig.packing_hash(other_shear))
    assert packing.add_packing_hash(old, simulation_hash=jconfig.simulation_hash(cfg),
                                    packing_hash=jconfig.packing_hash(cfg))
    assert not packing.add_packing_hash(old, simulation_hash=jconfig.simulation_hash(cfg),
                                        packing_hash=jconfig.packing_hash(cfg))  # already there: nothing written
    assert packing.read(old)[1] == members_before
    packing.extract(old, tmp_path / "r_old", seed=1, simulation_hash=jconfig.simulation_hash(other_shear),
                    packing_hash=jconfig.packing_hash(other_shear))
    assert filecmp.cmp(tmp_path / "r_old/seed1/jammed.data", TINY / "seed1/jammed.data", shallow=False)


def test_record_refuses_a_system_compressed_again_next_to_its_kept_packing(tiny_run, tmp_path):
    """`jampy record` of a system whose run folder's compress.tsv is not the one of the kept packing in records.dir
    (the seed compressed again) is refused, naming the seed; with the kept packing's files it is written."""
    import shutil

    from _tiny import TINY

    from jampy.io.record import RecordError
    from jampy.pipeline import record as rec

    rec_dir = tmp_path / "records"
    cfg = _cfg(tiny_run, rec_dir)
    run = tmp_path / "run"
    shutil.copytree(TINY / "seed1", run / "seed1")
    _pack(cfg, 1, rec_dir / "seed1.packing.tar.gz")
    ok = rec.make_record(cfg, run / "seed1/shear.nc", tmp_path / "ok.nc", compress_tsv=run / "seed1/compress.tsv")
    assert ok.exists()
    with (run / "seed1/compress.tsv").open("a") as fh:
        fh.write("# compressed again\n")
    with pytest.raises(RecordError, match=r"of seeds \[1\]: not the kept packing"):
        rec.make_record(cfg, run / "seed1/shear.nc", tmp_path / "bad.nc", compress_tsv=run / "seed1/compress.tsv")
    assert not (tmp_path / "bad.nc").exists()


def test_study_of_other_shear_settings_reads_another_folders_packings(tiny_run, tmp_path):
    """records.packings: a study with its own run_name and records.dir and another shear.f_tol reads the campaign's
    packings where they are (no copy): seed 1, packed there, is unpacked, byte for byte the campaign's jammed.data;
    seed 2, without one, is compressed and its packing written into that folder; the study's own records.dir gets
    records only. A records.packings holding a packing of another compression stops the run before any job."""
    from _tiny import ROOT, TINY, snakemake

    camp_dir, study_dir = tmp_path / "campaign", tmp_path / "study"
    cfg = _cfg(tiny_run, camp_dir)
    assert _cli_pack(cfg, camp_dir / "seed1.packing.tar.gz")  # with its packing_hash, as the workflow writes it
    over = tmp_path / "study.yaml"
    over.write_text(yaml.safe_dump({"run_name": "study", "shear": {"f_tol": cfg["shear"]["f_tol"] / 10},
                                    "records": {"enabled": True, "dir": str(study_dir), "packings": str(camp_dir)},
                                    "analysis": {"league": {"enabled": False}}}))
    work = tmp_path / "work"
    base = ["--cores", "2", "--nolock", "--configfile", ROOT / "tests/config/tiny.yaml", over]
    dry = subprocess.run(snakemake("-n", *base, workdir=work), cwd=ROOT, capture_output=True, text=True)
    assert dry.returncode == 0, dry.stdout[-3000:] + dry.stderr[-3000:]
    jobs = _planned_jobs(dry.stdout)
    n = len(jconfig.seeds(cfg))
    assert jobs.count("unpack") == 1 and jobs.count("jam") == n - 1 and jobs.count("pack") == n - 1, dry.stdout[-3000:]
    assert f"{camp_dir}/seed2.packing.tar.gz" in dry.stdout and f"{study_dir}/seed2.packing" not in dry.stdout

    r = subprocess.run(snakemake("results/study/seed1/jammed.data", *base, workdir=work), cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert filecmp.cmp(work / "results/study/seed1/jammed.data", TINY / "seed1/jammed.data", shallow=False)
    assert not study_dir.exists() or not list(study_dir.glob("*.packing.tar.gz"))

    # the same study over a folder of packings of another compression: refused before any job, naming both hashes
    other = copy.deepcopy(cfg)
    other["compression"]["dphi"] = 2 * cfg["compression"]["dphi"]
    bad_dir = tmp_path / "other_compression"
    assert _cli_pack(other, bad_dir / "seed1.packing.tar.gz")
    over.write_text(yaml.safe_dump({"run_name": "study2", "records": {"enabled": True, "dir": str(study_dir),
                                                                      "packings": str(bad_dir)},
                                    "analysis": {"league": {"enabled": False}}}))
    bad = subprocess.run(snakemake("-n", *base, workdir=tmp_path / "work2"), cwd=ROOT, capture_output=True, text=True)
    assert bad.returncode != 0 and "packing configuration" in bad.stdout + bad.stderr, bad.stderr[-2000:]
    assert jconfig.packing_hash(other) in bad.stdout + bad.stderr
