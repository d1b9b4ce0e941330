"""Tests of jampy.geometry.neighbors and jampy.physics.hessian (forces, stress, dynamical matrix)."""

import itertools

import numpy as np
import pytest

from jampy.geometry.box import Box
from jampy.geometry.neighbors import contacts, min_width, pairs
from jampy.physics import hessian
from jampy.physics.potential import contact_distance
from jampy.physics.rattlers import find_rattlers

# Finite-difference step (length units). Central differences have truncation
# error ~ h^2 |f'''| / 6 and round-off ~ eps |f| / h. The configurations used
# keep every pair at least ONSET_MARGIN (relative) away from contact onset,
# where the Hertzian derivatives are singular, so with h = 1e-6:
# h^2 |U''''| ~ 1e-12 * (1e-3)^-1.5 * O(1) ~ 3e-8 at worst and round-off
# ~ 1e-16 / 1e-6 * O(1) = 1e-10.
FD_STEP = 1e-6
ONSET_MARGIN = 1e-3
# Force vs FD(energy) and Hessian vs FD(forces), relative to the largest
# entry: ~100x above the error budget above, ~1e5x below what a wrong factor
# (2, sign, a dropped stress term or periodic image) produces (O(1) relative).
FD_RTOL = 1e-6
# Zero modes of a jammed packing: eigenvalues are ~1e-15 (round-off of a
# matrix with entries O(1)); nonzero ones are > 1e-4 in all fixtures.
ZERO_EIG_TOL = 1e-10
MIN_NONZERO_EIG = 1e-4

GAMMAS = [0.0, 0.05, 0.45]  # strain xy/ly; 0.45 is a large tilt (xy = 0.45 lx here)


def random_config(n, phi, gamma, seed):
    """Bidisperse random disks, square box at packing fraction phi, strain gamma.

    Re-draws until no pair is within ONSET_MARGIN of contact onset.
    """
    rng = np.random.default_rng(seed)
    d = np.r_[np.full(n // 2, 1.0), np.full(n - n // 2, 1.4)]
    L = np.sqrt(np.sum(np.pi * d**2 / 4) / phi)
    box = Box(L, L, gamma * L)
    for _ in range(1000):
        x = rng.random((n, 2)) * L
        i, j, dr = pairs(x, box, 1.5)
        r = np.linalg.norm(dr, axis=1)
        s = contact_distance(d[i], d[j])
        if np.all(np.abs(r / s - 1) > ONSET_MARGIN):
            return x, d, box
    raise RuntimeError("no configuration away from contact onset")


def brute_force_pairs(x, box, cutoff):
    """All pairs with some periodic image closer than cutoff (explicit images)."""
    a = np.array([box.lx, 0.0])
    b = np.array([box.xy, box.ly])
    out = {}
    for i, j in itertools.combinations(range(len(x)), 2):
        best = None
        for na, nb in itertools.product(range(-3, 4), repeat=2):
            dr = x[i] - x[j] + na * a + nb * b
            if best is None or dr @ dr < best @ best:
                best = dr
        if best @ best < cutoff**2:
            out[(i, j)] = best
    return out


def fd_forces(x, d, box, h=FD_STEP):
    """-dE/dx by central differences of the total energy."""
    f = np.empty_like(x)
    for k in range(x.size):
        xp = x.copy().ravel()
        xm = x.copy().ravel()
        xp[k] += h
        xm[k] -= h
        f.flat[k] = -(hessian.energy(xp.reshape(x.shape), d, box)
                      - hessian.energy(xm.reshape(x.shape), d, box)) / (2 * h)
    return f


def fd_hessian(x, d, box, h=FD_STEP):
    """d2E/dx dx by central differences of the analytic forces (dense)."""
    n = x.size
    H = np.empty((n, n))
    for k in range(n):
        xp = x.copy().ravel()
        xm = x.copy().ravel()
        xp[k] += h
        xm[k] -= h
        H[:, k] = -(hessian.forces(xp.reshape(x.shape), d, box)
                    - hessian.forces(xm.reshape(x.shape), d, box)).ravel() / (2 * h)
    return H


def boundary_config(gamma):
    """Hand-built packing whose contacts all cross the tilted boundary.

    Three anchors sit next to a cell edge (fractional coordinates); each
    partner is placed at ``anchor - v`` and wrapped back into the cell, so
    the pair touches only through a periodic image: pair (0, 1) through the
    bottom edge (image shifted by the tilt vector b = (xy, ly)), (2, 3)
    through the top edge, (4, 5) through the corner (a + b). The groups are
    > 3 apart, so these are the only contacts. Returns positions, diameters,
    box and the expected separations ``r_i - r_j`` (= v).
    """
    L = 12.0
    box = Box(L, L, gamma * L)
    d = np.array([1.0, 1.4, 1.0, 1.0, 1.4, 1.4])
    anchors = np.array([[0.3, 0.02], [0.65, 0.98], [0.97, 0.97]])
    v = {(0, 1): np.array([0.35, 0.95]),    # |v| = 1.012 < s01 = 1.2
         (2, 3): np.array([-0.2, -0.9]),    # |v| = 0.922 < s23 = 1.0
         (4, 5): np.array([-0.8, -1.0])}    # |v| = 1.281 < s45 = 1.4
    x = np.zeros((6, 2))
    for k, ((a, b), vec) in enumerate(v.items()):
        x[a] = box.to_cartesian(anchors[k])
        x[b] = x[a] - vec
    x = box.wrap(x)
    for k in v:  # the wrap really separated every pair
        assert np.linalg.norm(x[k[0]] - x[k[1]]) > 5.0, k
    return x, d, box, v


# ----------------------------------------------------------------- neighbours

@pytest.mark.parametrize("gamma", GAMMAS)
def test_pairs_match_brute_force_images(gamma):
    x, d, box = random_config(60, 0.5, gamma, seed=1)
    cutoff = 2.0
    i, j, dr = pairs(x, box, cutoff)
    ref = brute_force_pairs(x, box, cutoff)
    assert set(zip(i.tolist(), j.tolist())) == set(ref)
    for ii, jj, v in zip(i, j, dr):
        np.testing.assert_allclose(v, ref[(ii, jj)], rtol=0, atol=1e-12)
    assert np.all(i < j)
    assert np.all(np.diff(i * len(x) + j) > 0)  # lexicographically sorted


@pytest.mark.parametrize("gamma", [0.05, 0.45])
def test_contacts_across_tilted_boundary(gamma):
    x, d, box, expected = boundary_config(gamma)
    i, j, dr, r, s = contacts(x, d, box)
    got = {(a, b): v for a, b, v in zip(i.tolist(), j.tolist(), dr)}
    assert set(got) == set(expected)
    for k, v in expected.items():
        np.testing.assert_allclose(got[k], v, rtol=0, atol=1e-12)  # sign: r_i - r_j
    np.testing.assert_array_less(r, s)
    # the explicit-image search agrees (and finds no other pair within 2.0)
    assert set(brute_force_pairs(x, box, 2.0)) == set(expected)


def test_pairs_callable_cutoff_and_validation():
    x, d, box = random_config(60, 0.8, 0.05, seed=2)
    i, j, dr = pairs(x, box, lambda a, b: contact_distance(d[a], d[b]), rmax=1.4)
    ref = {k: v for k, v in brute_force_pairs(x, box, 1.4).items()
           if v @ v < contact_distance(d[k[0]], d[k[1]]) ** 2}
    assert set(zip(i.tolist(), j.tolist())) == set(ref)
    with pytest.raises(ValueError):
        pairs(x, box, 0.5 * min_width(box) + 1e-9)
    with pytest.raises(ValueError):
        pairs(x, box, lambda a, b: np.ones(len(a)))  # callable needs rmax


# ------------------------------------------------------------ forces / energy

@pytest.mark.parametrize("gamma", GAMMAS)
def test_forces_are_minus_energy_gradient(gamma):
    x, d, box = random_config(24, 0.9, gamma, seed=3)
    f = hessian.forces(x, d, box)
    assert np.abs(f).max() > 0.1  # a dense, unrelaxed configuration
    np.testing.assert_allclose(f, fd_forces(x, d, box), rtol=0, atol=FD_RTOL * np.abs(f).max())
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-13)  # Newton's third law


@pytest.mark.parametrize("gamma", [0.05, 0.45])
def test_forces_across_tilted_boundary(gamma):
    x, d, box, _ = boundary_config(gamma)
    f = hessian.forces(x, d, box)
    np.testing.assert_allclose(f, fd_forces(x, d, box), rtol=0, atol=FD_RTOL * np.abs(f).max())


@pytest.mark.parametrize("gamma", GAMMAS)
def test_virial_stress_matches_strain_derivatives(gamma):
    """p = -dE/dA (isotropic dilation), sigma_xy = (1/A) dE/dgamma (affine shear)."""
    x, d, box = random_config(40, 0.9, gamma, seed=4)
    st = hessian.virial_stress(x, d, box)
    A = box.area
    s = box.to_fractional(x)
    h = FD_STEP

    def e_dilated(eps):
        b = Box(box.lx * (1 + eps), box.ly * (1 + eps), box.xy * (1 + eps))
        return hessian.energy(b.to_cartesian(s), d, b)

    def e_sheared(dg):
        b = box.sheared(dg)
        return hessian.energy(b.to_cartesian(s), d, b)

    dE_deps = (e_dilated(h) - e_dilated(-h)) / (2 * h)   # dA/deps = 2A
    dE_dgam = (e_sheared(h) - e_sheared(-h)) / (2 * h)
    assert st["pressure"] > 0
    np.testing.assert_allclose(st["pressure"], -dE_deps / (2 * A), rtol=FD_RTOL)
    np.testing.assert_allclose(st["sigma_xy"], dE_dgam / A, rtol=FD_RTOL,
                               atol=FD_RTOL * abs(st["pressure"]))
    np.testing.assert_allclose(st["stress"][0, 1], st["sigma_xy"])
    np.testing.assert_allclose(-np.trace(st["stress"]) / 2, st["pressure"])


# -------------------------------------------------------- dynamical matrix

@pytest.mark.parametrize("gamma", GAMMAS)
def test_hessian_matches_fd_of_forces(gamma):
    x, d, box = random_config(24, 0.9, gamma, seed=5)
    D = hessian.dynamical_matrix(x, d, box)
    assert D.shape == (48, 48)
    Dd = D.toarray()
    H = fd_hessian(x, d, box)
    np.testing.assert_allclose(Dd, H, rtol=0, atol=FD_RTOL * np.abs(Dd).max())


@pytest.mark.parametrize("gamma", [0.05, 0.45])
def test_hessian_across_tilted_boundary(gamma):
    x, d, box, _ = boundary_config(gamma)
    Dd = hessian.dynamical_matrix(x, d, box).toarray()
    np.testing.assert_allclose(Dd, fd_hessian(x, d, box), rtol=0, atol=FD_RTOL * np.abs(Dd).max())
    # every particle here has one contact, so every 2x2 diagonal block is nonzero
    for p in range(6):
        assert np.abs(Dd[2 * p:2 * p + 2, 2 * p:2 * p + 2]).max() > 0.1


@pytest.mark.parametrize("gamma", GAMMAS)
def test_hessian_symmetric_and_translation_invariant(gamma):
    x, d, box = random_config(200, 0.9, gamma, seed=6)
    D = hessian.dynamical_matrix(x, d, box)
    assert abs(D - D.T).max() == 0.0  # bitwise symmetric by construction
    n = len(x)
    scale = abs(D).max()
    for t in (np.tile([1.0, 0.0], n), np.tile([0.0, 1.0], n)):
        assert np.abs(D @ t).max() < 1e-13 * scale  # rows sum to zero per component


def test_hessian_keep_is_subpacking_hessian(packing_n128_lowp):
    pk = packing_n128_lowp
    x, d, box = pk.positions, pk.diameters, pk.box
    rng = np.random.default_rng(7)
    mask = rng.random(len(x)) < 0.8
    D_mask = hessian.dynamical_matrix(x, d, box, keep=mask)
    D_idx = hessian.dynamical_matrix(x, d, box, keep=np.flatnonzero(mask)[::-1])
    D_sub = hessian.dynamical_matrix(x[mask], d[mask], box)
    assert D_mask.shape == (2 * mask.sum(),) * 2
    np.testing.assert_allclose(D_mask.toarray(), D_sub.toarray(), rtol=0, atol=1e-13)
    np.testing.assert_array_equal(D_mask.toarray(), D_idx.toarray())


def test_jammed_fixture_has_exactly_two_zero_modes(jammed_packing):
    pk = jammed_packing
    x, d, box = pk.positions, pk.diameters, pk.box
    ratt = find_rattlers(x, d, box)
    assert ratt.sum() == pk.meta["n_rattlers"]
    D = hessian.dynamical_matrix(x, d, box, keep=~ratt).toarray()
    w, V = np.linalg.eigh(D)
    assert np.sum(np.abs(w) < ZERO_EIG_TOL) == 2
    assert w[2] > MIN_NONZERO_EIG and w[0] > -ZERO_EIG_TOL
    # the two zero modes span the rigid translations
    n = D.shape[0] // 2
    T = np.stack([np.tile([1.0, 0.0], n), np.tile([0.0, 1.0], n)], axis=1) / np.sqrt(n)
    np.testing.assert_allclose(np.linalg.svd(T.T @ V[:, :2], compute_uv=False), 1.0, atol=1e-8)
    # mechanical equilibrium: the fixture really is at an energy minimum
    assert np.abs(hessian.forces(x, d, box)).max() < 1e-12
    np.testing.assert_allclose(hessian.virial_stress(x, d, box)["pressure"], pk.meta["pressure"], rtol=1e-12)


def test_rattlers_must_be_removed_for_two_zero_modes(packing_n128_lowp):
    """Without removal every contact-free rattler adds two zero modes."""
    pk = packing_n128_lowp
    x, d, box = pk.positions, pk.diameters, pk.box
    ratt = find_rattlers(x, d, box)
    assert ratt.sum() >= 2
    w = np.linalg.eigvalsh(hessian.dynamical_matrix(x, d, box).toarray())
    assert np.sum(np.abs(w) < ZERO_EIG_TOL) == 2 + 2 * ratt.sum()


def test_fixture_pressure_is_target(jammed_packing):
    pk = jammed_packing
    p = hessian.virial_stress(pk.positions, pk.diameters, pk.box)["pressure"]
    if pk.meta["gamma"] == 0.0:  # the pressure is set at gamma = 0; shear changes it a bit
        assert abs(p / pk.meta["p_target"] - 1) < 0.02
    np.testing.assert_allclose(pk.box.strain, pk.meta["gamma"], atol=1e-14)
