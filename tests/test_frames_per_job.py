"""analysis.frames_per_job: a system's window frames split over analyse_window jobs give the same
analysis.nc, bit for bit, as one job; the chunks partition the frames; the cluster dry run shows them."""

from __future__ import annotations

import copy
import subprocess

import netCDF4
import numpy as np

from jampy import config as jconfig
from jampy.pipeline.system import analyse_system, analyse_window_chunk, chunk_frames, plan_events


def _plan_series():
    nf = 301
    strain = np.arange(nf) * 1e-5
    pe = np.linspace(0, 1e-3, nf)
    for t, dpe in ((120, 2e-4), (200, 3e-4), (260, 5e-5)):
        pe[t + 1:] -= dpe + (pe[t + 1] - pe[t])
    return strain, np.ones(nf), pe, np.ones(nf, bool), 1.0  # sigma_xy > 0: the box area (d^2) does not matter


def test_chunks_partition_the_window_frames():
    from _tiny import tiny_config

    base = tiny_config()
    for every in (False, True):
        cfg = copy.deepcopy(base)
        cfg["analysis"].update(every_event=every, frames_per_job=7, window=0.0008)
        cfg["shear"].update(dgamma=1e-5, gamma_final=0.003)
        a = jconfig.settings(cfg).analysis
        plan = plan_events(*_plan_series(), a)
        assert plan["status"] == "ok"
        n_chunks = jconfig.n_window_chunks(cfg)
        got = [f for c in range(n_chunks) for f in chunk_frames(plan, 7, c)]
        want = [f for f in plan["todo"] if f not in plan["event_frames"]]
        assert got == want and len(set(got)) == len(got)  # every frame once, in order
        assert not chunk_frames(plan, 7, n_chunks)  # the bound is never short
        assert plan["event_frames"] == ({120, 200, 260} if every else {200})
    cfg["analysis"]["frames_per_job"] = 0
    assert jconfig.n_window_chunks(cfg) == 0


def test_chunked_analysis_is_identical(tiny_run, tmp_path):
    from _tiny import TINY

    cfg = copy.deepcopy(tiny_run)
    cfg["analysis"]["frames_per_job"] = 3
    n_chunks = jconfig.n_window_chunks(cfg)
    checked = 0
    for seed_dir in sorted(TINY.glob("seed*")):
        nc = seed_dir / "shear.nc"
        files = []
        for c in range(n_chunks):
            out = tmp_path / f"{seed_dir.name}_chunk{c}.npz"
            analyse_window_chunk(nc, cfg, c, out)
            files.append(out)
        new = tmp_path / f"{seed_dir.name}.nc"
        analyse_system(nc, cfg, new, frame_files=files)
        with netCDF4.Dataset(seed_dir / "analysis.nc") as ref, netCDF4.Dataset(new) as got:
            assert set(ref.variables) == set(got.variables)
            for name in ref.variables:
                a, b = ref[name][:], got[name][:]
                if getattr(a, "dtype", None) is not None and a.dtype.kind in "fiu":
                    np.testing.assert_array_equal(np.ma.filled(a, np.nan), np.ma.filled(b, np.nan), err_msg=name)
            assert ref.status == got.status
        checked += ref_ok(seed_dir)
    assert checked >= 1


def ref_ok(seed_dir) -> int:
    with netCDF4.Dataset(seed_dir / "analysis.nc") as nc:
        return int(nc.status == "ok")


def test_slurm_dry_run_splits_the_window(tmp_path):
    from _tiny import ROOT, snakemake

    over = tmp_path / "split.yaml"
    over.write_text("analysis:\n  frames_per_job: 20\n")
    r = subprocess.run(
        snakemake("-n", "--nolock", "--profile", ROOT / "profiles/slurm", "--configfile", ROOT / "config/paper.yaml",
                  over, workdir=tmp_path),
        cwd=ROOT, capture_output=True, text=True)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-3000:]
    # 201 window frames per system in chunks of 20: 11 analyse_window jobs per system, 100 systems
    assert any(line.split()[:2] == ["analyse_window", "1100"] for line in out.splitlines()), out[-3000:]
    assert any(line.split()[:2] == ["analyse_system", "100"] for line in out.splitlines())


def test_a_chunk_of_another_system_or_configuration_is_refused(tmp_path):
    import pytest
    from _tiny import tiny_config

    from jampy.io import window_chunk
    from jampy.pipeline.system import chunk_provenance

    cfg = tiny_config()
    mine = chunk_provenance({"seed": 1, "config_hash": "abc"}, cfg)
    p = tmp_path / "c.npz"
    np.savez(p, frames=np.zeros(0, np.int64), provenance=np.asarray(mine))
    assert window_chunk.read(p, expect=mine) == {}
    other_seed = chunk_provenance({"seed": 2, "config_hash": "abc"}, cfg)
    cfg2 = copy.deepcopy(cfg)
    cfg2["analysis"]["min_contacts"] = 4
    for expect in (other_seed, chunk_provenance({"seed": 1, "config_hash": "abc"}, cfg2)):
        with pytest.raises(ValueError, match="another system or analysis configuration"):
            window_chunk.read(p, expect=expect)
    # frames_per_job itself is not part of it: splitting differently reuses nothing wrongly
    cfg3 = copy.deepcopy(cfg)
    cfg3["analysis"]["frames_per_job"] = 99
    assert chunk_provenance({"seed": 1, "config_hash": "abc"}, cfg3) == mine
    # nor the frame t flow's cap, which changes no chunk ...
    cfg3["analysis"]["flow_check_steps"] = 7
    assert chunk_provenance({"seed": 1, "config_hash": "abc"}, cfg3) == mine
    # ... and a chunk written while it (or frames_per_job) was part of the provenance, or one without the key, is read as one of this configuration; a changed result key still is not
    import json

    from jampy.pipeline.system import canonical_chunk_provenance

    def written(analysis):
        q = tmp_path / "old.npz"
        text = json.dumps({"seed": 1, "config_hash": "abc", "analysis": analysis}, sort_keys=True)
        np.savez(q, frames=np.zeros(0, np.int64), provenance=np.asarray(text))
        return q

    with_keys = {**cfg["analysis"], "flow_check_steps": 123, "frames_per_job": 5}
    without = {k: v for k, v in cfg["analysis"].items() if k not in ("flow_check_steps", "frames_per_job")}
    for analysis in (with_keys, without):
        assert window_chunk.read(written(analysis), expect=mine, canonical=canonical_chunk_provenance) == {}
    with pytest.raises(ValueError, match="another system or analysis configuration"):
        window_chunk.read(written({**without, "min_contacts": 4}), expect=mine, canonical=canonical_chunk_provenance)
    with pytest.raises(ValueError, match="another system or analysis configuration"):  # not JSON: refused, named
        np.savez(tmp_path / "bad.npz", frames=np.zeros(0, np.int64), provenance=np.asarray("not json"))
        window_chunk.read(tmp_path / "bad.npz", expect=mine, canonical=canonical_chunk_provenance)
