"""Trust: bad input stops before any job with a message naming the key or file; no config change
silently recomputes or overwrites results."""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import yaml
from _dump import DUMP
from _tiny import ROOT, snakemake, tiny_config

from jampy import config as jconfig
from jampy.io import benchmark, run_guard

SIM = ("run_name", *jconfig.SIMULATION_SECTIONS)


def leaf_keys(sch=None, prefix=""):
    """(dotted key, schema) of every leaf key of the configuration schema."""
    sch = sch or jconfig.schema()
    for name, sub in sch.get("properties", {}).items():
        key = f"{prefix}{name}"
        if sub.get("type") == "object" and "properties" in sub:
            yield from leaf_keys(sub, key + ".")
        else:
            yield key, sub


def changed_values(value, sub):
    """Valid-looking changes of a value (tried in turn until one validates)."""
    if "enum" in sub:
        return [v for v in sub["enum"] if v != value]
    t = sub.get("type")
    if t == "boolean":
        return [not value]
    if t == "integer":
        return [value + 1, value * 2, max(value - 1, 0)]
    if t == "number" or (isinstance(t, list) and "number" in t):
        v = 0.05 if value is None else value
        return [v * 1.25, v * 0.8, v * 2]
    if t == "string" or (isinstance(t, list) and "string" in t):  # a nullable string (records.packings): set it
        return ["changed" if value is None else value + "_x"]
    if t == "array" and sub.get("items", {}).get("type") == "string":  # report.formats: one format more, one fewer
        return [value + ["svg"], value[:-1]]
    if t == "array":
        return [[x * 1.1 if isinstance(x, float) else x + 1 for x in value], value[:-1] + [value[-1] + 1]]
    raise AssertionError(f"no mutation for schema {sub}")


def _get(cfg, key):
    for part in key.split("."):
        cfg = cfg[part]
    return cfg


def _set(cfg, key, value):
    out = copy.deepcopy(cfg)
    *head, last = key.split(".")
    d = out
    for part in head:
        d = d[part]
    d[last] = value
    return out


def _computed_run(tmp_path, cfg):
    """A results directory as a finished run leaves it (config.yaml, an analysis file, a report)."""
    run = tmp_path / "results" / cfg["run_name"]
    jconfig.write_resolved(cfg, run / "config.yaml")
    (run / "seed1").mkdir(parents=True)
    (run / "seed1" / "analysis.nc").write_text("computed")
    (run / "report").mkdir()
    return run


KEYS = [k for k, _ in leaf_keys()]


@pytest.mark.parametrize("key", KEYS)
def test_every_key_is_refused_or_reruns_nothing(key, tmp_path):
    """A config change leaves computed results untouched (no job's params
    change, so Snakemake reruns nothing) or is refused before any job, naming the key."""
    base = tiny_config()
    base["system"]["n_systems"] = 3
    _computed_run(tmp_path, base)
    sub = dict(leaf_keys())[key]
    new = None
    for v in changed_values(_get(base, key), sub):
        try:
            new = jconfig.validate(_set(base, key, v), ensemble=True)
            break
        except jconfig.ConfigError:
            continue
    assert new is not None, f"no valid change of {key} found"
    if key == "run_name":  # a new name is a new results directory: nothing computed is touched
        assert not (tmp_path / "results" / new["run_name"]).exists()
        return
    try:
        run_guard.check_run_directory(new, results_root=tmp_path / "results")
    except jconfig.ConfigError as exc:
        assert key in str(exc), f"refused without naming {key}: {exc}"
        return
    # not refused: no job may see a different configuration
    assert key in jconfig.NON_RESULT_KEYS, f"{key} changed neither refused nor free of reruns"
    for sections in (SIM, jconfig.JOB_SECTIONS):
        assert jconfig.job_config(base, sections) == jconfig.job_config(new, sections), key


def test_analysis_change_allowed_once_analysis_results_are_deleted(tmp_path):
    base = tiny_config()
    run = _computed_run(tmp_path, base)
    new = jconfig.validate(_set(base, "analysis.window", 0.001))
    with pytest.raises(jconfig.ConfigError, match=r"analysis\.window"):
        run_guard.check_run_directory(new, results_root=tmp_path / "results")
    (run / "seed1" / "analysis.nc").unlink()
    (run / "report").rmdir()
    run_guard.check_run_directory(new, results_root=tmp_path / "results")  # the simulations are kept


# ---------------------------------------------------------------------------------------------
# Bad configurations: each error names the key (validated before anything runs)
# ---------------------------------------------------------------------------------------------
BAD_CONFIGS = [
    ("system.n_particles", 48.0, "integer"),
    ("system.n_particles", 47, "odd"),
    ("system.n_particles", 2, "minimum"),
    ("system.n_particles", "many", "integer"),
    ("system.n_systems", 0, "minimum"),
    ("system.seed_start", -1, "minimum"),
    ("system.phi_initial", 1.2, "maximum"),
    ("system.diameters", [1.4, 1.0], "small diameter first"),
    ("system.diameters", [1.0], "too short"),
    ("system.min_separation", 0.01, "inner distance"),
    ("compression.dphi", 0.5, "reaches area fraction 1"),
    ("compression.dphi_unjammed", 1e-5, "smaller than compression.dphi"),
    ("compression.p_target", -0.02, "minimum"),
    ("compression.f_tol", 0.0, "minimum"),
    ("compression.fire_timestep", -0.005, "minimum"),
    ("shear.dgamma", -1e-5, "minimum"),
    ("shear.gamma_final", 1e-6, "smaller than shear.dgamma"),
    ("shear.gamma_final", 0.0100005, "whole number"),
    ("fire.timestep", "fast", "number"),
    ("fire.tmin", 1.5, "must be < 1"),
    ("fire.integrator", "rk4", "is not one of"),
    ("fire.check_interval", 0, "minimum"),
    ("fire.on_unconverged", "ignore", "is not one of"),
    ("fire.dtshrink", 1.5, "maximum"),
    ("table.style", "cubic", "is not one of"),
    ("table.n_points", 10, "minimum"),
    ("analysis.window", 0.05, "exceeds shear.gamma_final"),
    ("analysis.T_report", [10, 500], "outside 1 .. analysis.T_max"),
    ("analysis.n_rearrangers", 1000, "exceeds N"),
    ("analysis.n_extreme", 30, "exceeds N"),
    ("analysis.min_window_snapshots", 500, "every system would be skipped"),
    ("analysis.d2min_cutoff", 1.2, "must exceed the largest contact distance"),
    ("analysis.spearman_top_fraction", 1.5, "maximum"),
    ("analysis.unknown_key", 1, "unknown key"),
    ("lammps.mpi_ranks", 0, "minimum"),
    ("report.formats", ["pdf"], "must include png"),
    ("report.formats", ["png", "docx"], "not formats matplotlib writes"),
    ("report.formats", [], "should be non-empty"),
]


@pytest.mark.parametrize(("key", "value", "message"), BAD_CONFIGS, ids=[f"{k}={v!r}" for k, v, _ in BAD_CONFIGS])
def test_bad_config_names_the_key(key, value, message):
    raw = yaml.safe_load((ROOT / "config.yaml").read_text())
    raw = jconfig.merge(raw, yaml.safe_load((ROOT / "tests/config/tiny.yaml").read_text()))
    sec, _, k = key.partition(".")
    raw.setdefault(sec, {})[k] = value
    with pytest.raises(jconfig.ConfigError) as exc:
        jconfig.validate(raw, ensemble=True)
    text = str(exc.value)
    assert key in text and message in text, text


def test_yaml_syntax_error_names_file_and_line(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("run_name: x\nsystem:\n  n_particles: 48\n   n_systems: 2\n")
    r = subprocess.run([sys.executable, "-m", "jampy.cli", "validate", str(p), "--no-base"], capture_output=True,
                       text=True)
    assert r.returncode == 2 and f"{p}:4:" in r.stderr, r.stderr


def test_validate_merges_overrides_over_config_yaml():
    r = subprocess.run([sys.executable, "-m", "jampy.cli", "validate", "tests/config/tiny.yaml"], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 0 and "config.yaml + tests/config/tiny.yaml: valid" in r.stdout, r.stderr
    assert "N = 48" in r.stdout


@pytest.mark.slow
@pytest.mark.parametrize(("key", "value"), [("system.n_particles", 48.0), ("analysis.window", 0.05),
                                            ("fire.integrator", "rk4")])
def test_snakemake_stops_before_any_job(key, value, tmp_path):
    raw = yaml.safe_load((ROOT / "tests/config/tiny.yaml").read_text())
    sec, _, k = key.partition(".")
    raw.setdefault(sec, {})[k] = value
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(raw))
    work = tmp_path / "work"
    r = subprocess.run(snakemake("--cores", "1", "--configfile", p, workdir=work), cwd=ROOT, capture_output=True,
                       text=True)
    assert r.returncode != 0 and key in r.stdout + r.stderr
    assert not (work / "results").exists(), "no job may run"


# ---------------------------------------------------------------------------------------------
# Bad files: one line naming the file and, where it applies, the frame and the atom
# ---------------------------------------------------------------------------------------------
def _run_frame(path, *extra):
    return subprocess.run([sys.executable, "-m", "jampy.cli", "frame", str(path), "--frame", "1", "--out",
                           str(path) + ".npz", *extra], capture_output=True, text=True)


def _one_line_error(r, *needles):
    assert r.returncode in (1, 2), r.stdout + r.stderr  # 1: bad input file, 2: bad argument or configuration
    lines = [x for x in r.stderr.strip().splitlines() if x.strip()]
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    for n in needles:
        assert n in lines[0], (n, lines[0])


def test_truncated_dump(tmp_path):
    p = tmp_path / "t.dump"
    p.write_text(DUMP + DUMP.rsplit("\n", 3)[0])  # second frame loses its last two atom lines
    _one_line_error(_run_frame(p), str(p), "frame 1", "atom line")


def test_dump_with_nan_coordinates(tmp_path):
    p = tmp_path / "n.dump"
    p.write_text(DUMP + DUMP.replace("2 2 2.0 2.0", "2 2 nan 2.0"))
    _one_line_error(_run_frame(p), str(p), "frame 1", "atom line 2", "non-finite")


def test_dump_with_a_bad_number(tmp_path):
    p = tmp_path / "b.dump"
    p.write_text(DUMP + DUMP.replace("3 1 4.0 1.0", "3 1 4.0 1.0e"))
    _one_line_error(_run_frame(p), str(p), "frame 1")


def test_dump_needs_explicit_diameters(tmp_path):
    p = tmp_path / "ok.dump"
    p.write_text(DUMP + DUMP)
    _one_line_error(_run_frame(p), "--diameters", str(p))  # the success path: test_simulation's frame test


def test_cli_version_and_help():
    r = subprocess.run([sys.executable, "-m", "jampy.cli", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.startswith("jampy ")
    r = subprocess.run([sys.executable, "-m", "jampy.cli", "--help"], capture_output=True, text=True)
    assert "``" not in r.stdout
    from jampy.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name, parser in sub.choices.items():
        for act in parser._actions:
            if act.dest != "help":
                assert act.help, f"jampy {name} {act.option_strings or act.dest}: no help text"


def test_missing_input_file(tmp_path):
    _one_line_error(_run_frame(tmp_path / "absent.nc"), "absent.nc", "no such file")


def test_corrupt_shear_nc(tmp_path):
    p = tmp_path / "shear.nc"
    p.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(range(256)) * 8)
    _one_line_error(_run_frame(p), str(p), "not a readable netCDF file")


def _small_nc(path, tmp_path):
    from jampy.io.shear_nc import write_shear_netcdf

    rec = tmp_path / "r.tsv"
    rec.write_text("# frame strain shear_stress potential_energy pressure fire_iterations rms_force energy_change "
                   "converged box_lx box_ly box_xy\n0 0 0 0 0 0 0 0 1 5 5 0\n0 0 0 0 0 0 0 0 1 5 5 0\n")
    d = tmp_path / "s.dump"
    d.write_text(DUMP + DUMP)
    write_shear_netcdf(path, d, rec, [1.0, 1.4])


def test_truncated_shear_nc(tmp_path):
    p = tmp_path / "shear.nc"
    _small_nc(p, tmp_path)
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])
    _one_line_error(_run_frame(p), str(p))


def test_shear_nc_with_nan_coordinates(tmp_path):
    import netCDF4

    p = tmp_path / "shear.nc"
    _small_nc(p, tmp_path)
    with netCDF4.Dataset(p, "a") as nc:
        nc["coordinates"][1, 2, 0] = np.nan
    _one_line_error(_run_frame(p), str(p), "frame 1", "atom 2")


def test_analyse_refuses_a_corrupt_trajectory(tmp_path):
    p = tmp_path / "shear.nc"
    p.write_bytes(b"not a netcdf file at all")
    cfg = tmp_path / "c.yaml"
    jconfig.write_resolved(tiny_config(), cfg)
    r = subprocess.run([sys.executable, "-m", "jampy.cli", "analyse", "--config", str(cfg), "--nc", str(p),
                        "--out", str(tmp_path / "a.nc")], capture_output=True, text=True)
    _one_line_error(r, str(p))
    assert not (tmp_path / "a.nc").exists()


# ---------------------------------------------------------------------------------------------
# Unconverged states (fire.on_unconverged: flag) are visible, excluded, and never the jammed packing
# ---------------------------------------------------------------------------------------------
def test_select_event_skips_unconverged_frames():
    from jampy.pipeline import events

    pe = np.array([1.0, 0.2, 0.3, 0.1, 0.15])
    sig = np.ones(5)
    assert events.select_event(pe, sig) == 0
    valid = np.array([True, False, True, True, True])  # frame 1 unconverged: pairs (0,1) and (1,2) excluded
    assert events.select_event(pe, sig, valid=valid) == 2
    assert events.select_event(pe, sig, valid=np.zeros(5, bool)) is None


@pytest.mark.slow
def test_flagged_compression_never_ends_unconverged(tmp_path):
    import io

    from jampy.simulate import runner

    raw = jconfig.merge(yaml.safe_load((ROOT / "config.yaml").read_text()),
                        {"system": {"n_particles": 32}, "compression": {"dphi": 5e-3},
                         "fire": {"on_unconverged": "flag", "max_iterations": 5, "check_interval": 5, "rounds": 1}})
    cfg = jconfig.validate(raw)
    runner.make_table(cfg, tmp_path / "t.table")
    runner.create(cfg, 1, tmp_path / "t.table", tmp_path / "i.data", tmp_path / "c.log", log=io.StringIO())
    with pytest.raises(runner.LammpsError, match="jammed packing"):
        runner.compress(cfg, 1, tmp_path / "t.table", tmp_path / "i.data", tmp_path / "j.data", tmp_path / "c.tsv",
                        tmp_path / "p.log", log=io.StringIO())
    assert not (tmp_path / "j.data").exists() and not (tmp_path / "c.tsv").exists()
    # the record of the failed job stays in its checkpoint (Snakemake never deletes it)
    rec = np.loadtxt(tmp_path / "j.partial" / "record.tsv", ndmin=2)
    assert (rec[:, -1] == 0).any(), "the test must produce flagged steps"


@pytest.mark.slow
def test_create_refuses_fewer_particles(tmp_path):
    import io

    from jampy.simulate import runner

    raw = jconfig.merge(yaml.safe_load((ROOT / "config.yaml").read_text()),
                        {"system": {"n_particles": 48, "min_separation": 1.3}})
    cfg = jconfig.validate(raw)
    runner.make_table(cfg, tmp_path / "t.table")
    with pytest.raises(runner.LammpsError, match=r"placed \d+ of N = 48"):
        runner.create(cfg, 1, tmp_path / "t.table", tmp_path / "i.data", tmp_path / "c.log", log=io.StringIO())
    assert not (tmp_path / "i.data").exists()


# ---------------------------------------------------------------------------------------------
# Faults: a job killed with SIGKILL resumes from its checkpoint, bit-identical
# ---------------------------------------------------------------------------------------------
def _cli(stage, cfg_json, d, extra):
    return [sys.executable, "-m", "jampy.cli", stage, "--config-json", cfg_json, "--seed", "1", "--table",
            str(d.parent / "t.table"), "--lammps-log", str(d / f"{stage}.lammps.log"), "--log", str(d / f"{stage}.log"),
            *extra]


@pytest.mark.slow
@pytest.mark.parametrize("extrapolate", [False, True], ids=["affine", "extrapolated"])
def test_killed_compression_and_shear_resume_bit_identical(tmp_path, extrapolate):
    """SIGKILL each stage twice at random instants, rerun it: every output equals an uninterrupted run's, byte for
    byte, and the resumed runs really resumed (their logs say so); with the paper's affine starts and with the
    extrapolated ones (a resume must restore the previous non-affine step and the exact positions)."""
    import filecmp
    import io
    import json
    import os
    import random
    import signal
    import time

    from jampy.simulate import runner

    rng = random.Random(int(os.environ.get("JAMPY_FAULT_SEED", "14")))
    raw = jconfig.merge(yaml.safe_load((ROOT / "config.yaml").read_text()),
                        {"system": {"n_particles": 64},
                         # two step sizes: a resume must take the step size of the state it resumes from
                         "compression": {"dphi": 1e-3, "dphi_unjammed": 3e-3, "extrapolate": extrapolate},
                         # 400 AQS steps: enough for two kills after the first checkpoint
                         "shear": {"gamma_final": 0.004, "extrapolate": extrapolate}, "analysis": {"window": 0.001}})
    cfg = jconfig.validate(raw)
    cj = json.dumps(cfg)
    runner.make_table(cfg, tmp_path / "t.table")
    runner.create(cfg, 1, tmp_path / "t.table", tmp_path / "i.data", tmp_path / "c.log", log=io.StringIO())
    A, B = tmp_path / "A", tmp_path / "B"
    A.mkdir()
    B.mkdir()
    stages = [("compress", lambda d: ["--data-in", str(tmp_path / "i.data"), "--out", str(d / "j.data"), "--record",
                                      str(d / "c.tsv")]),
              ("shear", lambda d: ["--data-in", str(A / "j.data"), "--dump", str(d / "s.dump"), "--record",
                                   str(d / "s.tsv"), "--nc", str(d / "s.nc")])]
    env_b = {**os.environ, "JAMPY_COST_INTERVAL_S": "0.05"}  # B's runs note their cost often: kills come in seconds
    killed, killed_wall = {}, {}

    def checkpointed():
        """The last checkpointed step of B's running stage, or None."""
        try:
            return next(B.glob("*.partial/restart.done")).read_text().strip() or None
        except (StopIteration, OSError):
            return None

    for stage, extra in stages:
        t0 = time.perf_counter()
        subprocess.run(_cli(stage, cj, A, extra(A)), check=True)
        ta = time.perf_counter() - t0
        # kill B twice in a row at random instants after a checkpoint exists (waiting for it, not for a fraction of
        # run A's time, keeps the kill inside the job on a loaded machine, where B can run slower than A did); a run
        # that finished before its kill came starts the count again, since the next run then starts afresh
        killed[stage], killed_wall[stage], attempts = 0, 0.0, 0
        while killed[stage] < 2 and attempts < 8:
            attempts += 1
            tb = time.perf_counter()
            before = checkpointed()
            p = subprocess.Popen(_cli(stage, cj, B, extra(B)), start_new_session=True, env=env_b)
            deadline = time.perf_counter() + 20 * ta + 60
            # this run's own first checkpoint: a step beyond the one it resumed from
            while checkpointed() in (None, before) and p.poll() is None and time.perf_counter() < deadline:
                time.sleep(0.02)
            time.sleep(rng.uniform(0.0, 0.25) * ta)
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            p.wait()
            if p.returncode == -signal.SIGKILL and any(B.glob("*.partial/restart.done")):
                killed[stage] += 1
                killed_wall[stage] += time.perf_counter() - tb
            else:
                killed[stage], killed_wall[stage] = 0, 0.0
                for f in {"compress": ("j.data", "c.tsv"), "shear": ("s.dump", "s.tsv", "s.nc")}[stage]:
                    (B / f).unlink(missing_ok=True)
        assert killed[stage] == 2, f"two kills in a row must hit the running {stage} job ({attempts} attempts)"
        subprocess.run(_cli(stage, cj, B, extra(B)), check=True, env=env_b)
        assert "resuming from the checkpoint" in (B / f"{stage}.log").read_text()
        assert not list(B.glob("*.partial")), "the checkpoint is removed once the job finished"
    for f in ("j.data", "s.dump"):
        assert filecmp.cmp(A / f, B / f, shallow=False), f"{f} differs after kill and resume"
    # the records: every row byte for byte; the resumed one adds one comment line, the cost of its killed runs
    for f, stage in (("c.tsv", "compress"), ("s.tsv", "shear")):
        assert _rows(B / f) == (A / f).read_bytes(), f"{f}'s rows differ after kill and resume"
        assert benchmark.earlier_runs(A / f) is None, "an uninterrupted job notes no earlier runs"
        e = benchmark.earlier_runs(B / f)
        assert e is not None and e["runs"] == killed[stage] == 2, (f, e)
        # a killed run ran at least until its first checkpoint; it cannot have taken more than the test's clock
        # saw of it, nor more CPU than its wall time (one LAMMPS process, one thread)
        assert 0 < e["wall_s"] <= killed_wall[stage] and 0 < e["cpu_s"] <= 1.05 * e["wall_s"] + 0.1, (f, e)
    with netCDF4.Dataset(B / "s.nc") as nc:
        assert int(nc.shear_earlier_runs) == benchmark.earlier_runs(B / "s.tsv")["runs"]
    with netCDF4.Dataset(A / "s.nc") as nc:
        assert "shear_earlier_runs" not in nc.ncattrs()


def _rows(path) -> bytes:
    """A per-step record without its line of earlier runs' cost (jampy.simulate.checkpoint.cost_line)."""
    from jampy.simulate.checkpoint import COST_TAG

    return b"".join(ln for ln in Path(path).read_bytes().splitlines(keepends=True)
                    if not ln.startswith(COST_TAG.encode()))


@pytest.mark.slow
def test_killed_workflow_reruns_to_identical_outputs(tiny_run, tmp_path):
    """SIGKILL the tiny workflow at a random instant (in its simulations), rerun it: every simulation output is
    byte-identical to the uninterrupted run's, and every analysis.nc agrees exactly. The targets stop at the
    analyses: what runs after them (league, every event, report) reads only files that were never killed."""
    import filecmp
    import os
    import random
    import signal
    import time

    from _fingerprint import compare, fingerprint
    from _tiny import TINY

    rng = random.Random(int(os.environ.get("JAMPY_FAULT_SEED", "9")))
    work = tmp_path / "work"
    seeds = jconfig.seeds(tiny_run)
    targets = [f"results/tiny/seed{s}/analysis.nc" for s in seeds]
    cmd = snakemake(*targets, "--cores", "2", "--nolock", "--notemp", "--configfile", ROOT / "tests/config/tiny.yaml",
                    workdir=work)
    p = subprocess.Popen(cmd, cwd=ROOT, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(rng.uniform(4.0, 14.0))
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    r = subprocess.run([*cmd, "--rerun-incomplete"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    new = work / "results" / "tiny"
    for seed in seeds:
        for name in ("initial.data", "jammed.data", "shear.dump"):
            assert filecmp.cmp(TINY / f"seed{seed}" / name, new / f"seed{seed}" / name, shallow=False), (seed, name)
        for name in ("compress.tsv", "shear.tsv"):  # a resumed job's record adds the line of its killed runs' cost
            assert _rows(new / f"seed{seed}" / name) == (TINY / f"seed{seed}" / name).read_bytes(), (seed, name)
    kept = ("shear.nc", "analysis.nc")
    ref = fingerprint(TINY, files=kept)
    assert len(ref) > 20 * len(seeds), "the fingerprint must cover every shear.nc and analysis.nc"
    assert not compare(ref, fingerprint(new, files=kept), rtol=0, atol=0)


def test_progress_lines_carry_rate_and_eta():
    from jampy.log import eta_text
    from jampy.simulate.runner import _rate

    assert eta_text(25, 100, 5.0) == "5/s, ETA 15 s"
    assert "ETA 15 s" in _rate("jampy: seed1 shear frame 25/100 strain 0.00025 FIRE 300 it", 5.0, {"k0": 0})
    assert "ETA 10 s" in _rate("jampy: seed1 shear frame 50/100 strain 5e-4 FIRE 3 it", 5.0, {"k0": 25})  # resumed
    line = "jampy: seed1 compression step 200 phi 0.800000 p 0.01 FIRE 3 it"
    assert "p/p_target 0.5" in _rate(line, 10.0, {"p_target": 0.02, "k0": 0})


def test_analysis_nc_of_another_version_is_named(tmp_path):
    """An analysis.nc without the variables this version reads: one line naming the file and the fix."""
    import netCDF4

    p = tmp_path / "analysis.nc"
    with netCDF4.Dataset(p, "w") as nc:
        nc.status, nc.reason, nc.event_frame, nc.jampy_version = "ok", "", 3, "0.0-old"
        nc.createDimension("frame", 2)
        nc.createVariable("strain", "f8", ("frame",))[:] = [0.0, 1e-5]
    cfg = tmp_path / "c.yaml"
    jconfig.write_resolved(tiny_config(), cfg)
    r = subprocess.run([sys.executable, "-m", "jampy.cli", "league-system", "--config", str(cfg), "--nc",
                        str(tmp_path / "shear.nc"), "--analysis", str(p), "--out", str(tmp_path / "l.nc")],
                       capture_output=True, text=True)
    _one_line_error(r, str(p), "another jampy version", "0.0-old", "rerun the analysis")
    assert not (tmp_path / "l.nc").exists()


def test_upgrading_jampy_reruns_nothing(tmp_path):
    """A run saved before a key existed (schema x-omit-at-default, default = the old behaviour) is neither
    refused nor rerun: the key at its default is not in the jobs' params."""
    base = tiny_config()
    old = copy.deepcopy(base)
    for key in jconfig.omitted_at_default():
        *head, last = key.split(".")
        d = old
        for part in head:
            d = d[part]
        del d[last]
    assert jconfig.omitted_at_default(), "the test needs such keys"
    run = tmp_path / "results" / base["run_name"]
    run.mkdir(parents=True)
    (run / "config.yaml").write_text(yaml.safe_dump(old))
    (run / "seed1").mkdir()
    (run / "seed1" / "analysis.nc").write_text("computed")
    run_guard.check_run_directory(base, results_root=tmp_path / "results")
    for sections in (SIM, jconfig.JOB_SECTIONS):
        assert jconfig.job_config(base, sections) == jconfig.job_config(old, sections)
    # a job given those params validates back to the full configuration
    back = jconfig.validate(jconfig.job_config(base))
    assert back["compression"] == base["compression"] and back["analysis"] == base["analysis"]
    # a non-default value is a change like any other
    new = copy.deepcopy(base)
    new["compression"]["dphi_unjammed"] = 10 * new["compression"]["dphi"]
    with pytest.raises(jconfig.ConfigError, match=r"compression\.dphi_unjammed"):
        run_guard.check_run_directory(jconfig.validate(new), results_root=tmp_path / "results")
