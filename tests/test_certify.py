"""Certified minima (jampy.physics.certify) against independent references: the gradient flow's end point
(jampy.physics.gradient_flow, no Newton step), the L-BFGS event drop of a real AQS saddle-node bifurcation
(tests/fixtures/make_saddle_node.py), the dense Hessian's spectrum, and packings with rattlers."""

from __future__ import annotations

import numpy as np
import pytest

from jampy.geometry.box import Box
from jampy.physics import certify
from jampy.physics import gradient_flow as gf
from jampy.physics.hessian import dynamical_matrix, energy, forces
from jampy.physics.rattlers import find_rattlers

#: the fixture's rearrangement threshold at N = 32 (its FALL: elastic relaxation of a 1e-4 step is ~1e-8 eps)
FALL = 1e-6
#: two routes to the same strict minimum (Newton; the flow to forces below 1e-12) agree to ~|F| / lambda_min,
#: 1e-12 / 6e-7 ~ 2e-6 d along the softest mode of the N = 32 minimum, and far closer elsewhere
SAME_MINIMUM = 1e-5
#: energies of the same minimum agree to the round-off of the pair sum plus |F|^2 / lambda_min (~1e-18)
SAME_ENERGY = 1e-12
#: FIRE-like end points: forces of order the paper's f_tol (1e-8 eps/d) in the direction of random noise
FIRE_NOISE = 1e-6


def _without_translation(d):
    return d - d.mean(axis=0)


def test_newton_reaches_the_flows_minimum(saddle_node):
    """From a perturbed minimum just below the instability (lambda_min ~ 6e-7), the certified state is the
    minimum that the gradient flow alone reaches (up to a rigid translation, which the pinning removes)."""
    s = saddle_node
    box = Box(float(s["lx"]), float(s["ly"]), float(s["xy_min"]))
    x0 = s["x_min"] + FIRE_NOISE * np.random.default_rng(0).standard_normal(s["x_min"].shape)
    c = certify.certify_minimum(x0, s["diameters"], box, fall=FALL, max_flow_steps=10**7)
    ref = gf.gradient_flow(x0, s["diameters"], box, max_steps=10**7)
    assert ref.outcome == "minimum"
    assert (c.verdict, c.method, c.n_negative) == ("minimum", "newton", 0)
    assert c.fmax < gf.FMAX_MINIMUM
    np.testing.assert_allclose(_without_translation(c.positions - ref.positions), 0.0, atol=SAME_MINIMUM)
    assert c.energy == pytest.approx(ref.energy, rel=SAME_ENERGY)
    assert c.flow_steps == 0 and c.newton_iterations <= 5  # quadratic convergence, no flow needed


def test_past_the_instability_leaves_the_basin(saddle_node):
    """The point past the saddle-node bifurcation that a force criterion takes for converged (its lowest
    eigenvalue is even positive) leaves its basin: the certified state is the post-event minimum, whose energy is
    the fixture's L-BFGS drop below it."""
    s = saddle_node
    box = Box(float(s["lx"]), float(s["ly"]), float(s["xy_past"]))
    c = certify.certify_minimum(s["x_ghost"], s["diameters"], box, fall=FALL, max_flow_steps=10**7)
    assert (c.verdict, c.method) == ("left basin", "flow+newton")
    assert c.fmax < gf.FMAX_MINIMUM and c.n_negative == 0
    assert -c.energy_change == pytest.approx(float(s["drop"]), rel=1e-9)
    assert c.flow_steps > 0


def test_undecided_at_the_step_cap(saddle_node):
    """With too few flow steps the ghost is neither a minimum nor shown to fall: undecided, never a minimum."""
    s = saddle_node
    box = Box(float(s["lx"]), float(s["ly"]), float(s["xy_past"]))
    c = certify.certify_minimum(s["x_ghost"], s["diameters"], box, fall=FALL, max_flow_steps=100)
    assert (c.verdict, c.method) == ("undecided", "none")


@pytest.mark.parametrize("key", ["n128_lowp", "n128_sheared"])
def test_rattlers_and_backbone_certified(key):
    """A packing with rattlers (p = 1e-3) and a sheared one, perturbed: every force component (rattlers
    included) below the tolerance, and the certificate's inertia (no negative pivot) agrees with the dense
    spectrum of the backbone Hessian (two translation zero modes, the rest positive)."""
    from conftest import load_packing

    p = load_packing(key)
    x0 = p.positions + FIRE_NOISE * np.random.default_rng(1).standard_normal(p.positions.shape)
    c = certify.certify_minimum(x0, p.diameters, p.box, fall=FALL, max_flow_steps=10**6)
    assert c.verdict == "minimum" and c.n_negative == 0
    assert np.abs(forces(c.positions, p.diameters, p.box)).max() < gf.FMAX_MINIMUM
    rat = find_rattlers(c.positions, p.diameters, p.box)
    w = np.linalg.eigvalsh(dynamical_matrix(c.positions, p.diameters, p.box, keep=~rat).toarray())
    scale = np.abs(w).max()
    assert np.sum(np.abs(w) < 1e-10 * scale) == 2 and w[2] > 1e-10 * scale
    assert c.energy <= energy(x0, p.diameters, p.box)


def test_newton_refuses_an_indefinite_start():
    """At a saddle (two disks pushed together along y between two fixed walls of disks would do; here the
    simplest: a compressed chain of three collinear disks, whose middle one is unstable sideways) Newton stops
    at once with a negative pivot rather than converging to the saddle."""
    box = Box(2.85, 40.0, 0.0)  # three unit disks in a periodic row, each overlapping its neighbours
    x = np.array([[0.0, 20.0], [0.95, 20.0], [1.90, 20.0]])
    d = np.ones(3)
    _, outcome, its, neg = certify.newton_polish(x, d, box, min_contacts=1)
    assert outcome == "indefinite" and neg > 0 and its == 0


def test_bad_arguments_refused(saddle_node):
    s = saddle_node
    box = Box(float(s["lx"]), float(s["ly"]), float(s["xy_min"]))
    with pytest.raises(ValueError, match="fall"):
        certify.certify_minimum(s["x_min"], s["diameters"], box, fall=0.0, max_flow_steps=10)
    with pytest.raises(ValueError, match="max_flow_steps"):
        certify.certify_minimum(s["x_min"], s["diameters"], box, fall=FALL, max_flow_steps=-1)


def test_certified_trajectory_of_the_tiny_run(tiny_run, tmp_path):
    """``jampy certify`` on every tiny system's shear.nc: each certified frame's verdict agrees with the gradient
    flow's basin test from FIRE's frame (an independent route, no Newton step); minima have forces below the
    tolerance there; the certified series hold the certified states' energies; frames not certified keep
    FIRE's states; and the certified event starts at the last certified minimum before the drop."""
    import subprocess

    import netCDF4
    import yaml
    from _tiny import TINY

    from jampy import config as jconfig
    from jampy.io.shear_nc import ShearTrajectory
    from jampy.pipeline import certify as pc

    cfg = dict(tiny_run)
    cfg["analysis"] = {**cfg["analysis"], "minima": "certified"}
    cfile = tmp_path / "certified.yaml"
    cfile.write_text(yaml.safe_dump(cfg))
    a = cfg["analysis"]
    checked = 0
    for shear in sorted(TINY.glob("seed*/shear.nc")):
        out = tmp_path / shear.parent.name / "minima.nc"  # not in the shared tiny run, which other tests read
        out.parent.mkdir()
        r = subprocess.run(["jampy", "certify", "--config", str(cfile), "--nc", str(shear), "--out", str(out),
                            "--force"], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr[-2000:]
        cert = pc.read_certificates(out)
        with ShearTrajectory(shear) as fire, ShearTrajectory(out) as tr, netCDF4.Dataset(out) as nc:
            assert nc.minima == "certified"
            diam = tr.diameters
            done = np.flatnonzero(cert["certificate"] != certify.VERDICTS["not certified"])  # none without events
            for f in done:
                pos0, box = fire.frame(int(f))
                pos, _ = tr.frame(int(f))
                bt = gf.basin_test(pos0, diam, box, fall=a["event_threshold"], max_steps=a["flow_check_steps"])
                code = int(cert["certificate"][f])
                want = {"minimum": "minimum", "not a minimum": "left basin", "undecided": "undecided"}[bt.verdict]
                assert code == certify.VERDICTS[want], (shear, f, bt)
                if code in (1, 0):
                    assert np.abs(forces(pos, diam, box)).max() < gf.FMAX_MINIMUM
                    assert float(tr.series("potential_energy")[f]) == pytest.approx(energy(pos, diam, box), rel=1e-12)
                checked += 1
            from jampy.pipeline.system import _series, plan_events

            plan = plan_events(*_series(tr), jconfig.settings(cfg).analysis)
            if plan["t_ev"] is not None:
                assert cert["certificate"][plan["t_ev"]] == certify.VERDICTS["minimum"]
                assert cert["certificate"][plan["t_ev"] + 1] in (certify.VERDICTS["minimum"], certify.VERDICTS["left basin"])
            rest = np.setdiff1d(np.arange(tr.n_frames), done)
            for f in rest[:: max(1, len(rest) // 5)]:
                np.testing.assert_array_equal(tr.positions(int(f)), fire.positions(int(f)))
    assert checked
