"""The "load and plot it yourself" example of docs/reference/outputs.md runs as written, and load_ensemble stacks."""

from __future__ import annotations

import os
import re

import numpy as np
import pytest
from _tiny import ROOT

#: the export writes %.17g and shear.nc holds float64: positions agree to the wrap's round-off
ASE_POSITION_ATOL = 1e-12


def _example(name: str) -> str:
    text = (ROOT / "docs/reference/outputs.md").read_text()
    m = re.search(rf"<!-- example: {name} -->\s*```python\n(.*?)```", text, re.S)
    assert m, f"docs/reference/outputs.md has no example {name}"
    return m.group(1)


def test_docs_example_runs(tiny_run, tmp_path, capsys):
    from _tiny import TINY

    code = _example("load_ensemble").replace('"results/tiny"', repr(str(TINY)))
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        exec(compile(code, "docs/reference/outputs.md", "exec"), {})
    finally:
        os.chdir(cwd)
    assert (tmp_path / "rank_T50.png").stat().st_size > 10_000
    assert "systems," in capsys.readouterr().out


def test_load_ensemble_shares_one_dgamma_grid(tiny_run):
    from _tiny import TINY

    import jampy
    from jampy.pipeline.ensemble import load_system

    ds = jampy.load_ensemble(TINY)
    ok = [load_system(TINY / f"seed{s}/analysis.nc") for s in (1, 2, 3)]
    ok = [s for s in ok if s.ok]
    assert ds.sizes["seed"] == len(ok)
    grid = sorted({float(g) for s in ok for g in s.data["snapshot_dgamma"]})
    assert ds.sizes["dgamma"] == len(grid)  # no doubled grid from 1e-18 differences
    step = tiny_run["shear"]["dgamma"]
    np.testing.assert_array_equal(ds["dgamma"].values, np.round(ds["dgamma"].values / step) * step)
    for s in ok:  # the stacked values are the file's, at the file's own snapshots
        sub = ds["rank_v"].sel(seed=s.seed, dgamma=s.data["snapshot_dgamma"])
        np.testing.assert_array_equal(sub.values, s.data["rank_v"])


def test_load_ensemble_refuses_duplicates(tiny_run, tmp_path):
    import shutil

    from _tiny import TINY

    import jampy
    from jampy.pipeline.ensemble import MismatchError

    (tmp_path / "seed9").mkdir()
    shutil.copy(TINY / "seed2/analysis.nc", tmp_path / "seed9/analysis.nc")
    with pytest.raises(MismatchError, match="both seed 2"):
        jampy.load_ensemble([TINY / "seed2/analysis.nc", tmp_path / "seed9/analysis.nc"])


def test_export_one_multiframe_file_read_by_ase(tiny_run, tmp_path):
    from _tiny import TINY
    from ase.io import read

    from jampy.io import analysis_nc
    from jampy.io.shear_nc import ShearTrajectory

    d = TINY / "seed2"
    an = analysis_nc.read(d / "analysis.nc")
    out = tmp_path / "snapshots.extxyz"
    from jampy import cli

    assert cli.main(["export", "--nc", str(d / "shear.nc"), "--analysis", str(d / "analysis.nc"), "--snapshots",
                     "--out", str(out)]) == 0
    frames = read(out, index=":")
    sf = [int(f) for f in an["event"]["snapshot_frame"]]
    assert [int(a.info["frame"]) for a in frames] == sf
    t = int(an["attrs"]["event_frame"])
    with ShearTrajectory(d / "shear.nc") as tr:
        for a in frames:
            assert list(a.pbc) == [True, True, False]
            np.testing.assert_array_equal(a.get_masses(), 1.0)  # lj masses, not the placeholder elements'
            pos, box = tr.frame(int(a.info["frame"]))
            np.testing.assert_allclose(a.positions[:, :2], box.wrap(pos), rtol=0, atol=ASE_POSITION_ATOL)
            if int(a.info["frame"]) == t:
                np.testing.assert_allclose(a.arrays["d2min"], an["event"]["d2min_event"], rtol=1e-12, equal_nan=True)
            else:
                assert np.isnan(a.arrays["d2min"]).all()
    assert cli.main(["export", "--nc", str(d / "shear.nc"), "--out", str(out)]) == 1  # exists: needs --force


def test_readers_example_runs(tiny_run):
    """docs/reference/outputs.md's reader block on the tiny run (N = 48)."""
    from _tiny import TINY

    code = _example("readers").replace('"results/default/seed1/shear.nc"', repr(str(TINY / "seed2/shear.nc")))
    env = {}
    exec(compile(code, "docs/reference/outputs.md", "exec"), env)
    import netCDF4

    with netCDF4.Dataset(TINY / "seed2/shear.nc") as nc:
        n, nf = len(nc.dimensions["atom"]), len(nc.dimensions["frame"])
        x_last = np.asarray(nc["coordinates"][nf - 1])
    assert env["u"].atoms.n_atoms == n and len(env["u"].trajectory) == nf
    assert len(env["frames"]) == nf and all(list(a.pbc) == [True, True, False] for a in env["frames"])
    env["u"].trajectory[nf - 1]
    np.testing.assert_allclose(env["u"].atoms.positions, x_last, rtol=0, atol=1e-4)  # MDAnalysis reads float32
    assert env["r"].sizes["dgamma"] >= 2


def test_docs_league_window_decoding_runs(tiny_run):
    """docs/reference/outputs.md's plain-netCDF4 decoding of league.nc's window coordinates gives jampy's positions."""
    from _tiny import TINY

    from jampy.io import league_nc

    path = next(p for p in sorted(TINY.glob("seed*/league.nc")) if league_nc.read(p)["status"] == "ok")
    code = _example("league_window").replace('"league.nc"', repr(str(path)))
    ns = {}
    exec(compile(code, "docs/reference/outputs.md", "exec"), ns)
    lr = league_nc.read(path)
    want = league_nc.decode_positions(lr["window_position_code"], lr["window_lx"], lr["window_ly"], lr["window_xy"])
    np.testing.assert_array_equal(np.stack([ns["x"], ns["y"]], axis=-1), want)
    assert want.shape == (len(lr["dgamma"]), len(lr["species"]), 2)
