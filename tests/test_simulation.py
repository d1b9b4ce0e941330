"""End-to-end checks of the LAMMPS simulations on the tiny CI ensemble.

The tiny workflow (tests/config/tiny.yaml, outputs under results/tiny/) runs
once per session; every check recomputes from the saved files with an
independent all-pairs numpy oracle (not LAMMPS' own reports).
"""

import filecmp
from pathlib import Path

import numpy as np
import pytest
import yaml
from _tiny import TINY

from jampy import config as jconfig
from jampy.io.dump import iter_frames
from jampy.io.shear_nc import ShearTrajectory, read_record
from jampy.physics import potential
from jampy.simulate import runner as simulation

# numpy virial vs LAMMPS: the spline table's bulk force error is ~1e-15 relative and
# near-contact errors are <= 2e-9 absolute (test_table.py); summed over O(100)
# contacts and divided by the area this is < 1e-9 of p ~ 0.02.
VIRIAL_RTOL = 1e-7
VIRIAL_ATOL = 1e-10


def all_pairs(pos, diam, box):
    """Brute-force O(N^2) contacts with Lees-Edwards minimum images."""
    n = len(pos)
    i, j = np.triu_indices(n, 1)
    dr = pos[i] - pos[j]
    # independent minimum image: search the 3x3 images in fractional coordinates
    best = None
    for a in (-1, 0, 1):
        for b in (-1, 0, 1):
            cand = dr + a * np.array([box.lx, 0.0]) + b * np.array([box.xy, box.ly])
            best = cand if best is None else np.where(
                (np.linalg.norm(cand, axis=1) < np.linalg.norm(best, axis=1))[:, None], cand, best
            )
    r = np.linalg.norm(best, axis=1)
    s = 0.5 * (diam[i] + diam[j])
    m = r < s
    return i[m], j[m], best[m], r[m], s[m]


def numpy_forces_and_virial(pos, diam, box):
    i, j, dr, r, s = all_pairs(pos, diam, box)
    f = potential.force(r, s)  # > 0: repulsive, along dr = r_i - r_j
    fv = (f / r)[:, None] * dr  # force on i due to j
    F = np.zeros_like(pos)
    np.add.at(F, i, fv)
    np.add.at(F, j, -fv)
    p = np.sum(fv * dr) / (2 * box.area)
    sxy = -np.sum(dr[:, 0] * fv[:, 1]) / box.area
    pe = potential.energy(r, s).sum()
    return F, p, sxy, pe


def systems(cfg):
    return [TINY / f"seed{s}" for s in jconfig.seeds(cfg)]


def test_outputs_exist(tiny_run):
    for d in systems(tiny_run):
        for name in ["initial.data", "jammed.data", "compress.tsv", "shear.dump", "shear.tsv", "shear.nc",
                     "create.lammps.log.gz", "compress.lammps.log.gz", "shear.lammps.log.gz"]:
            assert (d / name).exists(), d / name
        # one LAMMPS log per finished stage: the whole log, gzipped
        assert not list(d.glob("*.lammps.log")), sorted(d.glob("*.lammps.log"))
    assert (TINY / "config.yaml").exists()
    for rule in ["prepare", "jam", "shear"]:
        assert (TINY / "benchmarks" / rule / "seed1.tsv").exists()
        assert "done in" in (TINY / "logs" / rule / "seed1.log").read_text()


def test_saved_states_meet_rms_force_criterion(tiny_run):
    """Forces recomputed in numpy from the dumped positions and box meet f_tol."""
    f_tol = tiny_run["shear"]["f_tol"]
    for d in systems(tiny_run):
        with ShearTrajectory(d / "shear.nc") as tr:
            assert tr.n_frames == simulation.n_frames(tiny_run)
            for k in range(tr.n_frames):
                pos, box = tr.frame(k)
                F, *_ = numpy_forces_and_virial(pos, tr.diameters, box)
                rms = np.sqrt(np.sum(F**2) / (2 * len(pos)))
                assert rms < f_tol, (d.name, k, rms)
            assert np.all(tr.series("converged") == 1)
            assert np.all(tr.series("rms_force") < f_tol)
            assert np.all(tr.series("energy_change") < tiny_run["shear"]["e_tol"])


def test_dump_frames_match_netcdf(tiny_run):
    d = systems(tiny_run)[0]
    with ShearTrajectory(d / "shear.nc") as tr:
        for k, fr in enumerate(iter_frames(d / "shear.dump")):
            np.testing.assert_array_equal(fr.positions, tr.positions(k))
            assert fr.box.xy == pytest.approx(tr.box(k).xy, rel=0, abs=1e-13)


def test_pressure_and_shear_stress_match_numpy_virial(tiny_run):
    for d in systems(tiny_run):
        with ShearTrajectory(d / "shear.nc") as tr:
            for k in range(0, tr.n_frames, 5):
                pos, box = tr.frame(k)
                _, p, sxy, pe = numpy_forces_and_virial(pos, tr.diameters, box)
                np.testing.assert_allclose(tr.series("pressure")[k], p, rtol=VIRIAL_RTOL, atol=VIRIAL_ATOL)
                np.testing.assert_allclose(tr.series("shear_stress")[k], sxy, rtol=VIRIAL_RTOL, atol=VIRIAL_ATOL)
                np.testing.assert_allclose(tr.series("potential_energy")[k], pe, rtol=VIRIAL_RTOL, atol=VIRIAL_ATOL)


def test_shear_stress_sign_under_positive_shear(tiny_run):
    """sigma_xy rises with strain on the elastic branch (positive shear modulus)."""
    for d in systems(tiny_run):
        rec = read_record(d / "shear.tsv")
        s = rec["shear_stress"]
        # at least most steps are elastic loading: stress increases
        assert np.mean(np.diff(s) > 0) > 0.5


def test_compression_stops_just_past_p_target(tiny_run):
    p_target = tiny_run["compression"]["p_target"]
    for d in systems(tiny_run):
        rec = read_record(d / "compress.tsv")
        p = rec["pressure"]
        assert p[-1] > p_target
        assert p[-2] <= p_target
        assert np.all(p[:-1] <= p_target)
        assert np.all(rec["converged"] == 1)
        assert np.all(rec["rms_force"] < tiny_run["compression"]["f_tol"])
        dphi = np.diff(rec["phi"])
        np.testing.assert_allclose(dphi, tiny_run["compression"]["dphi"], rtol=1e-9)


def test_tilt_equals_strain_times_ly(tiny_run):
    dgamma = tiny_run["shear"]["dgamma"]
    for d in systems(tiny_run):
        with ShearTrajectory(d / "shear.nc") as tr:
            k = np.arange(tr.n_frames)
            ly = tr.series("box_ly")
            np.testing.assert_allclose(tr.series("strain"), k * dgamma, rtol=1e-15, atol=0)
            np.testing.assert_allclose(tr.series("box_xy"), k * dgamma * ly, rtol=1e-14, atol=1e-300)
            assert np.all(ly == ly[0]) and np.all(tr.series("box_lx") == tr.series("box_lx")[0])
        for k, fr in enumerate(iter_frames(d / "shear.dump")):  # the dump's own header agrees
            assert fr.box.xy == pytest.approx(k * dgamma * fr.box.ly, rel=1e-13, abs=1e-15)


def test_same_seed_identical_output(tiny_run, tmp_path):
    """Re-running create + compress for seed 1 reproduces the files bit for bit."""
    seed = jconfig.seeds(tiny_run)[0]
    src = TINY / f"seed{seed}"
    table = TINY / "hertz.table"
    log = open(tmp_path / "log.txt", "w")
    simulation.create(tiny_run, seed, table, tmp_path / "initial.data", tmp_path / "c.log", log)
    simulation.compress(tiny_run, seed, table, tmp_path / "initial.data", tmp_path / "jammed.data",
                        tmp_path / "compress.tsv", tmp_path / "p.log", log)
    assert filecmp.cmp(tmp_path / "initial.data", src / "initial.data", shallow=False)
    assert filecmp.cmp(tmp_path / "jammed.data", src / "jammed.data", shallow=False)
    assert filecmp.cmp(tmp_path / "compress.tsv", src / "compress.tsv", shallow=False)
    # and a different seed gives a different packing
    other = jconfig.seeds(tiny_run)[1]
    assert not filecmp.cmp(TINY / f"seed{other}" / "initial.data", src / "initial.data", shallow=False)


def test_netcdf_opens_in_ase_with_provenance(tiny_run):
    from ase.io.netcdftrajectory import NetCDFTrajectory

    d = systems(tiny_run)[0]
    t = NetCDFTrajectory(str(d / "shear.nc"), "r")
    try:
        atoms = t[3]
        with ShearTrajectory(d / "shear.nc") as tr:
            pos, box = tr.frame(3)
            attrs = tr.attrs()
        np.testing.assert_allclose(atoms.positions[:, :2], pos, rtol=0, atol=1e-12)
        np.testing.assert_allclose(atoms.cell[1, :2], [box.xy, box.ly], rtol=1e-12)
        assert len(t) == simulation.n_frames(tiny_run)
    finally:
        t.close()
    assert attrs["Conventions"] == "AMBER"
    assert attrs["seed"] == 1 and attrs["config_hash"] == jconfig.simulation_hash(tiny_run)
    assert yaml.safe_load(attrs["config"])["shear"]["dgamma"] == tiny_run["shear"]["dgamma"]


def test_unconverged_minimisation_fails_loudly(tiny_run, tmp_path):
    """An iteration cap too small to converge stops the job with system, step and force."""
    cfg = jconfig.validate({**tiny_run, "fire": {**tiny_run["fire"], "max_iterations": 5, "rounds": 1}})
    seed = jconfig.seeds(cfg)[0]
    with pytest.raises(simulation.LammpsError) as exc:
        simulation.shear(cfg, seed, TINY / "hertz.table", TINY / f"seed{seed}" / "jammed.data",
                         tmp_path / "s.dump", tmp_path / "s.tsv", tmp_path / "s.log", open(tmp_path / "l", "w"))
    msg = str(exc.value)
    assert "NOT CONVERGED" in msg and f"seed{seed} shear frame 0" in msg and "rms force per dof" in msg


def test_unconverged_can_be_flagged(tiny_run, tmp_path):
    cfg = jconfig.validate({**tiny_run,
                            "fire": {**tiny_run["fire"], "max_iterations": 5, "rounds": 1, "on_unconverged": "flag"},
                            "shear": {**tiny_run["shear"], "gamma_final": 2 * tiny_run["shear"]["dgamma"]},
                            "analysis": {**tiny_run["analysis"], "window": 2 * tiny_run["shear"]["dgamma"]}})
    seed = jconfig.seeds(cfg)[0]
    simulation.shear(cfg, seed, TINY / "hertz.table", TINY / f"seed{seed}" / "jammed.data",
                     tmp_path / "s.dump", tmp_path / "s.tsv", tmp_path / "s.log", open(tmp_path / "l", "w"))
    rec = read_record(tmp_path / "s.tsv")
    assert np.any(rec["converged"] == 0)
    assert np.all(rec["rms_force"][rec["converged"] == 0] >= cfg["shear"]["f_tol"]) or np.any(
        rec["energy_change"][rec["converged"] == 0] >= cfg["shear"]["e_tol"])


def test_cli_frame_from_dump_equals_netcdf(tiny_run, tmp_path):
    """`jampy frame` on the LAMMPS dump and on shear.nc analyse the same state."""
    import subprocess
    import sys

    d = systems(tiny_run)[1]
    outs = []
    for src in (d / "shear.dump", d / "shear.nc"):
        out = tmp_path / f"{src.suffix[1:]}.npz"
        extra = ["--diameters", "1.0", "1.4"] if src.suffix == ".dump" else []
        r = subprocess.run([sys.executable, "-m", "jampy.cli", "frame", str(src), "--frame", "3", "--T-max", "20",
                            "--out", str(out), *extra], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        outs.append(np.load(out))
    a, b = outs
    np.testing.assert_array_equal(a["rattlers"], b["rattlers"])
    np.testing.assert_allclose(a["omega2"], b["omega2"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(a["c"], b["c"], rtol=1e-9, equal_nan=True)
    assert a["c"].shape == (tiny_run["system"]["n_particles"], 20)
    # a frame index past the end is a clear error, not a traceback
    r = subprocess.run([sys.executable, "-m", "jampy.cli", "frame", str(d / "shear.nc"), "--frame", "9999",
                        "--out", str(tmp_path / "x.npz")], capture_output=True, text=True)
    assert r.returncode == 2 and "--frame 9999" in r.stderr


def test_analysis_outputs(tiny_run):
    """Every system has analysis.nc with a status; ok systems carry their window and ranks."""
    import netCDF4

    n_ok = 0
    for d in systems(tiny_run):
        with netCDF4.Dataset(d / "analysis.nc") as nc:
            assert nc.status in ("ok", "skipped")
            if nc.status == "ok":
                n_ok += 1
                rc = np.asarray(nc["rank_c"][:])
                assert np.nanmin(rc) >= 0 and np.nanmax(rc) <= 1
                assert nc["snapshot_dgamma"][0] == 0.0
                assert np.all(np.diff(nc["snapshot_dgamma"][:]) > 0)
                assert nc["snapshot_dgamma"][-1] <= tiny_run["analysis"]["window"] * (1 + 1e-9)
            else:
                assert nc.reason
    assert n_ok >= 1, "the tiny ensemble must exercise the event analysis"


@pytest.mark.slow
def test_compression_dphi_unjammed_two_step_sizes(tmp_path):
    """compression.dphi_unjammed: the larger step after every step below p_unjammed, dphi after the others,
    and the same jammed end (p > p_target) with fewer steps."""
    import io

    import yaml

    from jampy import config as jconfig
    from jampy.simulate import runner

    root = Path(__file__).resolve().parents[1]
    base = {"system": {"n_particles": 32}, "compression": {"dphi": 1e-3}}
    recs = {}
    for name, extra in (("plain", {}), ("two", {"dphi_unjammed": 5e-3, "p_unjammed": 1e-6})):
        raw = jconfig.merge(yaml.safe_load((root / "config.yaml").read_text()),
                            {**base, "compression": {**base["compression"], **extra}})
        cfg = jconfig.validate(raw)
        d = tmp_path / name
        d.mkdir()
        runner.make_table(cfg, d / "t.table")
        runner.create(cfg, 1, d / "t.table", d / "i.data", d / "c.log", log=io.StringIO())
        runner.compress(cfg, 1, d / "t.table", d / "i.data", d / "j.data", d / "c.tsv", d / "p.log", log=io.StringIO())
        recs[name] = np.loadtxt(d / "c.tsv", ndmin=2)
    two = recs["two"]
    step = np.diff(two[:, 1])
    expect = np.where(two[:-1, 2] < 1e-6, 5e-3, 1e-3)
    np.testing.assert_allclose(step, expect, rtol=1e-9)
    assert (step > 2e-3).any() and (step < 2e-3).any(), "both regimes must occur"
    assert two[-1, 2] > 0.02 and recs["plain"][-1, 2] > 0.02
    assert len(two) < len(recs["plain"])


# same minimum with and without compression.extrapolate: FIRE stops at rms force < 1e-7 per dof, which on
# contact stiffnesses ~0.1-1 leaves positions ~1e-7..1e-6 from the minimum. The energy is quadratic there
# (< 1e-12 per particle; measured 5e-14) and the pressure linear: force errors ~1e-7 on ~100 contacts over
# an area ~60 give ~2e-7 (measured 4e-8 on the tiny packing)
SAME_MINIMUM_PE_ATOL = 1e-12
SAME_MINIMUM_P_ATOL = 5e-7


@pytest.mark.slow
def test_compression_extrapolate_same_minima_fewer_iterations(tiny_run, tmp_path):
    """compression.extrapolate changes only where FIRE starts: compressing a jammed packing further (far
    above jamming, small steps) with and without it reaches the same minimum at every step, to the precision
    of the force criterion, and the extrapolated starts (steps >= 2, which have a previous step to
    extrapolate) need fewer FIRE iterations."""
    import io

    seed = jconfig.seeds(tiny_run)[0]
    n = tiny_run["system"]["n_particles"]
    recs = {}
    for name, ex in (("affine", False), ("extrapolated", True)):
        cfg = jconfig.validate({**tiny_run, "compression": {
            **tiny_run["compression"], "dphi": 2e-4, "p_target": 1.05 * tiny_run["compression"]["p_target"],
            "extrapolate": ex}})
        d = tmp_path / name
        d.mkdir()
        simulation.compress(cfg, seed, TINY / "hertz.table", TINY / f"seed{seed}" / "jammed.data", d / "j.data",
                            d / "c.tsv", d / "c.log", log=io.StringIO())
        recs[name] = np.loadtxt(d / "c.tsv", ndmin=2)
    a, e = recs["affine"], recs["extrapolated"]
    assert len(a) == len(e) >= 6, "the same steps must be taken"
    assert (a[:, -1] == 1).all() and (e[:, -1] == 1).all()
    np.testing.assert_allclose(e[:, 3] / n, a[:, 3] / n, rtol=0, atol=SAME_MINIMUM_PE_ATOL)
    np.testing.assert_allclose(e[:, 2], a[:, 2], rtol=0, atol=SAME_MINIMUM_P_ATOL)
    # measured: 324 FIRE iterations per affine step, 101 (the energy test alone) per extrapolated one
    assert e[2:, 4].sum() < 0.8 * a[2:, 4].sum(), (e[:, 4], a[:, 4])


# same AQS trajectory with and without shear.extrapolate: FIRE stops at rms force < 1e-8 per dof, i.e.
# positions ~1e-8..1e-7 from the minimum; sigma_xy is linear in that (measured 4.7e-8 on the 151 frames of
# the tiny 48-particle packing, against |sigma_xy| ~ 1e-4), the energy quadratic (measured 8e-15 per particle)
SAME_TRAJECTORY_SIGMA_ATOL = 2e-7
SAME_TRAJECTORY_PE_ATOL = 1e-12


@pytest.mark.slow
def test_shear_extrapolate_same_trajectory_fewer_iterations(tiny_run, tmp_path):
    """shear.extrapolate changes only where FIRE starts: the AQS shear of a tiny packing with and without
    it gives the same stress and energy at every frame, to the precision of the force criterion, the same
    rearrangements, and fewer FIRE iterations from frame 2 on (the first with a previous frame to
    extrapolate)."""
    import io

    seed = jconfig.seeds(tiny_run)[0]
    n = tiny_run["system"]["n_particles"]
    recs = {}
    for name, ex in (("affine", False), ("extrapolated", True)):
        cfg = jconfig.validate({**tiny_run, "shear": {**tiny_run["shear"], "extrapolate": ex}})
        d = tmp_path / name
        d.mkdir()
        simulation.shear(cfg, seed, TINY / "hertz.table", TINY / f"seed{seed}" / "jammed.data", d / "s.dump",
                         d / "s.tsv", d / "s.log", log=io.StringIO())
        recs[name] = read_record(d / "s.tsv")
    a, e = recs["affine"], recs["extrapolated"]
    assert len(a["strain"]) == len(e["strain"]) >= 10
    assert (a["converged"] == 1).all() and (e["converged"] == 1).all()
    np.testing.assert_allclose(e["shear_stress"], a["shear_stress"], rtol=0, atol=SAME_TRAJECTORY_SIGMA_ATOL)
    np.testing.assert_allclose(e["potential_energy"] / n, a["potential_energy"] / n, rtol=0,
                               atol=SAME_TRAJECTORY_PE_ATOL)
    assert e["fire_iterations"][2:].sum() < 0.8 * a["fire_iterations"][2:].sum()
