"""The gradient flow and its basin test (jampy.physics.gradient_flow) against independent references:
the tree-searched forces of jampy.physics.hessian, the closed-form flow of two overlapping disks, and a
real saddle-node bifurcation of an N = 32 packing under AQS (tests/fixtures/make_saddle_node.py), whose
two sides are told apart by the Hessian (a strict minimum) and by L-BFGS (the event's energy drop)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from jampy.geometry.box import Box
from jampy.physics import gradient_flow as gf
from jampy.physics.hessian import dynamical_matrix, energy, forces
from jampy.physics.minimise import lbfgs

#: forces of the pair list and of the tree search are the same sums of the same pair terms; round-off of a
#: different summation order would be ~1e-16 of the largest pair force (~1e-2 here)
SAME_FORCE = 1e-15
#: explicit Euler is first order: at a step of 0.01 / lambda_max the two-disk overlap after a flow time of
#: 30 / lambda_max is within 0.5 % of the exact one (measured 0.22 %, and 2.2 % at ten times the step)
EULER_REL = 5e-3


@pytest.mark.parametrize("key", ["n32_sheared", "n128_lowp"])
def test_pair_list_matches_tree_forces(key, request):
    """Forces and energy from the fixed pair list equal those of the tree search, also after particles moved
    past half the skin (the list is rebuilt) and with rattlers (p = 1e-3 packing)."""
    from conftest import load_packing

    p = load_packing(key)
    rng = np.random.default_rng(3)
    pl = gf.PairList(p.positions, p.diameters, p.box, skin=0.1)
    for scale in (1e-4, 1e-2, 0.08):  # the last moves some particles past skin / 2
        x = p.positions + scale * rng.standard_normal(p.positions.shape)
        builds = pl.builds
        f_ref = forces(x, p.diameters, p.box)
        np.testing.assert_allclose(pl.forces(x), f_ref, rtol=0, atol=SAME_FORCE * max(np.abs(f_ref).max(), 1e-3))
        assert pl.energy(x) == pytest.approx(energy(x, p.diameters, p.box), rel=1e-13)
        if scale == 0.08:
            assert pl.builds > builds  # rebuilt
    assert pl.builds >= 2


def test_two_disks_follow_the_exact_flow():
    """Two disks of diameter 1 overlapping by u0 = 1 - r/s in a large box: each moves at the pair force
    F = (5/2)(1 - r/s)^(3/2), so du/ds = -5 u^(3/2), whose solution is u(s) = (u0^(-1/2) + 5 s / 2)^(-2)."""
    box = Box(20.0, 20.0, 0.0)
    u0 = 0.05
    x = np.array([[10.0, 10.0], [10.0 + (1 - u0), 10.0]])
    d = np.ones(2)
    lam = gf.largest_eigenvalue(x, d, box)
    assert lam == pytest.approx(2 * 3.75 * np.sqrt(u0))  # 2 U''(r): the relative coordinate's stiffness
    s_time = 30 / lam
    exact = (u0**-0.5 + 2.5 * s_time) ** -2
    errors = []
    for factor in (0.01, 0.1):
        steps = round(30 / factor)
        res = gf.gradient_flow(x, d, box, fmax_tol=0.0, max_steps=steps, step_factor=factor)
        assert res.outcome == "undecided" and res.steps == steps
        np.testing.assert_allclose(res.positions.sum(0), x.sum(0), atol=1e-12)  # no net force
        errors.append(abs(1 - np.linalg.norm(res.positions[1] - res.positions[0]) - exact) / exact)
    assert errors[0] < EULER_REL
    assert exact < 0.05 * u0  # it moved: the comparison is not of the start with itself
    assert 5 < errors[1] / errors[0] < 20  # first order: ten times the step, ten times the error


def test_minimum_below_the_instability(saddle_node):
    """The stable side: a strict minimum (positive lowest eigenvalue above the translations, forces below
    1e-12), so the flow stays; the basin test says so without moving."""
    z = saddle_node
    box = Box(float(z["lx"]), float(z["ly"]), float(z["xy_min"]))
    w = np.linalg.eigvalsh(dynamical_matrix(z["x_min"], z["diameters"], box).toarray())
    assert abs(w[:2]).max() < 1e-12 and w[2] > 1e-5
    bt = gf.basin_test(z["x_min"], z["diameters"], box, fall=1e-6, max_steps=100_000)
    assert bt.verdict == "minimum" and bt.energy_fall < 1e-12 and bt.rms_move < 1e-9


def test_past_the_instability_is_not_a_minimum(saddle_node, monkeypatch):
    """The hard case: just past the saddle-node the flow lingers where the force is at FIRE's tolerance and
    the Hessian is positive definite (what an eigenvalue check would call a minimum), yet L-BFGS falls from
    there by the event's drop; the basin test says "not a minimum" and falls past the threshold."""
    monkeypatch.setattr(gf, "PROGRESS_EVERY", 2000)  # a line every 2 000 steps of the ~13 000
    z = saddle_node
    box = Box(float(z["lx"]), float(z["ly"]), float(z["xy_past"]))
    x, d = z["x_ghost"], z["diameters"]
    assert np.abs(forces(x, d, box)).max() < 5e-8
    w = np.linalg.eigvalsh(dynamical_matrix(x, d, box).toarray())
    assert w[2] > 0  # invisible to a negative-eigenvalue count
    drop = energy(x, d, box) - energy(lbfgs(x, d, box, gtol=1e-12), d, box)
    assert drop > 1e-4  # the independent minimiser: an event, not a relaxation
    lines = []
    bt = gf.basin_test(x, d, box, fall=1e-6, max_steps=1_000_000, progress=lines.append)
    assert bt.verdict == "not a minimum"
    assert len(lines) == bt.steps // gf.PROGRESS_EVERY
    assert 1e-6 < bt.energy_fall <= drop
    undecided = gf.basin_test(x, d, box, fall=1e-6, max_steps=10)
    assert undecided.verdict == "undecided" and undecided.steps == 10


def test_unstable_step_is_taken_back(saddle_node, monkeypatch):
    """A step above explicit Euler's bound (here from a lambda_max underestimated threefold) makes the energy
    rise between two checks: the flow goes back to the last check with a stable step and ends where the
    stable flow ends."""
    z = saddle_node
    box = Box(float(z["lx"]), float(z["ly"]), float(z["xy_min"]))
    d = z["diameters"]
    x = z["x_min"] + 1e-5 * np.random.default_rng(1).standard_normal(z["x_min"].shape)
    stable = gf.gradient_flow(x, d, box, max_steps=200_000)
    true = gf.largest_eigenvalue(x, d, box)
    exact = gf.largest_eigenvalue
    calls = []

    def first_underestimated(*args):
        calls.append(args)
        return true / 3 if len(calls) == 1 else exact(*args)

    monkeypatch.setattr(gf, "largest_eigenvalue", first_underestimated)
    res = gf.gradient_flow(x, d, box, max_steps=200_000)
    assert len(calls) >= 2  # the rise was seen and lambda_max computed again
    assert res.step <= gf.STEP_FACTOR / true * (1 + 1e-9)
    assert stable.outcome == res.outcome == "minimum"
    np.testing.assert_allclose(res.positions, stable.positions, rtol=0, atol=1e-9)


def test_no_contact_is_a_minimum_and_a_diagonal_move_rebuilds_the_list():
    """Disks apart (no force, lambda_max = 0) are a minimum without a step; a move of 0.045 d along both axes
    (0.064 d, past half the 0.1 skin, though each component is below it) rebuilds the list, so that two disks
    1.12 d apart (not listed) closing the gap by such moves are seen in contact."""
    box = Box(10.0, 10.0, 0.0)
    d = np.ones(2)
    x = np.array([[2.0, 2.0], [2.0 + 1.12 / np.sqrt(2), 2.0 + 1.12 / np.sqrt(2)]])
    res = gf.gradient_flow(x, d, box, max_steps=10)
    assert (res.outcome, res.steps, res.energy) == ("minimum", 0, 0.0)
    bt = gf.basin_test(x, d, box, fall=1e-6, max_steps=10)
    assert bt.verdict == "minimum" and bt.energy_fall == 0.0
    pl = gf.PairList(x, d, box, skin=0.1)
    assert len(pl.i) == 0
    moved = x + np.array([[0.045, 0.045], [-0.045, -0.045]])  # 1.12 - 0.127 < 1: they overlap
    np.testing.assert_allclose(pl.forces(moved), forces(moved, d, box), rtol=0, atol=1e-15)
    assert np.abs(pl.forces(moved)).max() > 0 and pl.builds == 2


def test_rejects_bad_parameters(saddle_node):
    z = saddle_node
    box = Box(float(z["lx"]), float(z["ly"]), float(z["xy_min"]))
    with pytest.raises(ValueError, match="step_factor"):
        gf.gradient_flow(z["x_min"], z["diameters"], box, max_steps=10, step_factor=2.0)
    with pytest.raises(ValueError, match="fall"):
        gf.basin_test(z["x_min"], z["diameters"], box, fall=0.0, max_steps=10)


def test_workflow_records_the_flow_from_frame_t(tiny_run):
    """Every analysed tiny system's analysis.nc says whether its frame t is a minimum, with the cap it had; the
    verdict is the basin test's from shear.nc's frame t, and L-BFGS from frame t (an independent minimiser)
    falls by more than event_threshold exactly where the verdict is "not a minimum"."""
    from _tiny import TINY, tiny_config

    from jampy.io import analysis_nc
    from jampy.io.shear_nc import ShearTrajectory

    cfg = tiny_config()
    a = cfg["analysis"]
    verdicts = []
    for path in sorted(TINY.glob("seed*/analysis.nc")):
        attrs = analysis_nc.read_attrs(path)
        if attrs["status"] != "ok":
            continue
        t = int(attrs["event_frame"])
        with ShearTrajectory(path.parent / "shear.nc") as tr:
            (pos, box), diam = tr.frame(t), np.asarray(tr.diameters)
        assert attrs["frame_t_flow_max_steps"] == a["flow_check_steps"] > 0
        bt = gf.basin_test(pos, diam, box, fall=a["event_threshold"], max_steps=a["flow_check_steps"])
        assert (attrs["frame_t_flow"], attrs["frame_t_flow_steps"]) == (bt.verdict, bt.steps)
        assert attrs["frame_t_flow_fall"] == pytest.approx(bt.energy_fall, rel=1e-12, abs=1e-18)
        fall = energy(pos, diam, box) - energy(lbfgs(pos, diam, box, gtol=1e-12), diam, box)
        assert attrs["frame_t_flow"] != "undecided"
        assert (attrs["frame_t_flow"] == "not a minimum") == (fall > a["event_threshold"]), (path, fall)
        verdicts.append(attrs["frame_t_flow"])
    assert verdicts


def test_workflow_records_the_flow_from_every_analysed_event(tiny_run):
    """Under ``analysis.every_event`` (the tiny run) each analysed event's frame t has its verdict
    (``all_event_flow``): the selected one's is ``frame_t_flow``, the others' the basin test's from shear.nc,
    and L-BFGS falls by more than event_threshold from exactly the events coded "not a minimum"."""
    from _tiny import TINY, tiny_config

    from jampy.io import analysis_nc
    from jampy.io.shear_nc import ShearTrajectory

    a = tiny_config()["analysis"]
    assert a["every_event"]
    code = analysis_nc.FLOW_CODES
    others = 0
    for path in sorted(TINY.glob("seed*/analysis.nc")):
        f = analysis_nc.read(path)
        if f["attrs"]["status"] != "ok":
            continue
        ev, at = f["event"], f["attrs"]
        sel = int(np.flatnonzero(ev["all_event_selected"])[0])
        assert ev["all_event_flow"][sel] == code[at["frame_t_flow"]]
        assert ev["all_event_flow_steps"][sel] == at["frame_t_flow_steps"]
        with ShearTrajectory(path.parent / "shear.nc") as tr:
            diam = np.asarray(tr.diameters)
            for e in np.flatnonzero(ev["all_event_selected"] == 0):
                pos, box = tr.frame(int(ev["all_event_frame"][e]))
                bt = gf.basin_test(pos, diam, box, fall=a["event_threshold"], max_steps=a["flow_check_steps"])
                assert (ev["all_event_flow"][e], ev["all_event_flow_steps"][e]) == (code[bt.verdict], bt.steps)
                assert ev["all_event_flow_fall"][e] == pytest.approx(bt.energy_fall, rel=1e-12, abs=1e-18)
                fall = energy(pos, diam, box) - energy(lbfgs(pos, diam, box, gtol=1e-12), diam, box)
                assert bt.verdict != "undecided"
                assert (bt.verdict == "not a minimum") == (fall > a["event_threshold"]), (path, e, fall)
                others += 1
    assert others, "the tiny run has no second analysed event"


def test_files_without_the_per_event_verdicts_stay_readable(tmp_path):
    """A record of format version 0 without the per-event verdicts (all_event_flow*) reads with every event's
    verdict "not recorded" (its upgrade); the same file with them gives them back."""
    import netCDF4

    from jampy.io import analysis_nc

    src = sorted(Path(__file__).resolve().parents[1].glob("reproduction/seed*[0-9].nc"))
    src = next(p for p in src if analysis_nc.read_attrs(p)["status"] == "ok")
    old = tmp_path / "old.nc"
    with netCDF4.Dataset(src) as a, netCDF4.Dataset(old, "w") as b:  # a copy without the optional variables
        # format version 0: no version attributes (a record keeps its analysis part's version beside its own)
        versions = ("format_version", analysis_nc.RECORD_ATTRIBUTE)
        b.setncatts({k: a.getncattr(k) for k in a.ncattrs() if k not in versions})
        for name, dim in a.dimensions.items():
            b.createDimension(name, len(dim))
        for name, v in a.variables.items():
            if name not in analysis_nc.EVENT_OPTIONAL:
                b.createVariable(name, v.dtype, v.dimensions)[:] = v[:]
    f = analysis_nc.read(old)
    assert f["attrs"]["status"] == "ok" and "all_event_frame" in f["event"]
    np.testing.assert_array_equal(f["event"]["all_event_flow"], analysis_nc.FLOW_CODES["not recorded"])
    np.testing.assert_array_equal(f["event"]["all_event_flow_steps"], -1)
    assert np.isnan(f["event"]["all_event_flow_fall"]).all()
    new = shutil.copy(old, tmp_path / "with_verdicts.nc")
    n_ev = len(f["event"]["all_event_frame"])
    values = {"all_event_flow": np.arange(n_ev) % 2, "all_event_flow_steps": np.arange(n_ev) + 7,
              "all_event_flow_fall": np.linspace(0.5, 1.5, n_ev)}
    with netCDF4.Dataset(new, "a") as nc:
        for name, (dtype, dims, _units, _desc) in analysis_nc.EVENT_OPTIONAL.items():
            nc.createVariable(name, dtype, dims)[:] = values[name]
    g = analysis_nc.read(new)
    for name, v in values.items():
        np.testing.assert_array_equal(g["event"][name], v)
    np.testing.assert_array_equal(g["event"]["rank_v"], f["event"]["rank_v"])
    # and the ensemble tables: -1 (not recorded) for the old file, the counts for the new one
    from jampy.pipeline import ensemble

    rows = ensemble.system_rows([ensemble.load_system(old), ensemble.load_system(new)])
    assert (rows[0]["events_analysed_minima"], rows[0]["events_analysed_not_minima"]) == (-1, -1)
    codes = values["all_event_flow"]
    assert (rows[1]["events_analysed_minima"], rows[1]["events_analysed_not_minima"]) == (
        int((codes == 1).sum()), int((codes == 0).sum()))


def test_a_cap_of_zero_tests_nothing(saddle_node):
    """``analysis.flow_check_steps: 0`` writes "not tested" (the attributes' defaults), and a positive cap the
    basin test's verdict, with the cap."""
    import dataclasses

    from jampy import config as jconfig
    from jampy.io import analysis_nc
    from jampy.pipeline.system import frame_t_flow

    z = saddle_node
    frame = (z["x_ghost"], Box(float(z["lx"]), float(z["ly"]), float(z["xy_past"])))
    a = jconfig.settings(jconfig.load(os.path.join(os.path.dirname(__file__), "..", "config.yaml"))).analysis
    off = frame_t_flow(frame, z["diameters"], dataclasses.replace(a, flow_check_steps=0))
    assert off["frame_t_flow"] == "not tested" and off["frame_t_flow_max_steps"] == 0
    assert set(off) == set(analysis_nc.FLOW_ATTRS)
    on = frame_t_flow(frame, z["diameters"], dataclasses.replace(a, flow_check_steps=10**6, event_threshold=1e-6))
    assert (on["frame_t_flow"], on["frame_t_flow_max_steps"]) == ("not a minimum", 10**6)
