"""Tests of jampy.physics.rattlers: hand-built cases, cascades, and LAMMPS compute rattlers/atom.

LAMMPS ``compute rattlers/atom <type|radius> zmin ntries`` (EXTRA-COMPUTE)
counts, per sweep, the contacts among not-yet-flagged atoms with
``rsq < cutsq[itype][jtype]`` (``type``: the pair style's cutoff for the two
types) or ``rsq < (r_i + r_j)^2`` (``radius``: atom radii), flags atoms with
fewer than ``zmin`` contacts, and repeats for at most ``ntries`` sweeps,
stopping early when a sweep flags nothing. jampy counts ``r < s_ij``
(strict) with ``s_ij = (d_i + d_j)/2``: with a Hertzian pair style whose
per-type cutoffs are the contact distances (``type``), or with radii
``d/2`` (``radius``), the contact sets are identical, ``min_contacts`` is
``zmin``, and ``max_iter`` is ``ntries`` (``None`` = until converged; LAMMPS
warns if ``ntries`` sweeps were not enough to confirm convergence).
"""


import numpy as np
import pytest
from _lammps import f as _f
from _lammps import periodic_2d
from _lammps import quiet_lammps as _lammps

from jampy.geometry.box import Box
from jampy.geometry.neighbors import contacts
from jampy.physics.rattlers import contact_numbers, find_rattlers, rattlers_from_pairs


def triangular_lattice(nx, ny, a, tilted=False):
    """Triangular lattice of nx * ny sites (ny even), spacing a.

    Untilted: rows shifted alternately by a/2 in a rectangular box.
    Tilted: every row shifted by a/2 relative to the one below, in a
    Lees-Edwards box with tilt xy = ny a / 2 - lx (mod lx, within LAMMPS'
    |xy| <= lx/2), so nearest neighbours of the top and bottom rows touch
    only through the tilted boundary.
    """
    lx, ly = nx * a, ny * a * np.sqrt(3) / 2
    k, m = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    k, m = k.ravel(), m.ravel()
    if tilted:
        xy = (ny * a / 2) % lx
        if xy > lx / 2:
            xy -= lx
        x = (k + 0.5 * m) * a
    else:
        xy = 0.0
        x = (k + 0.5 * (m % 2)) * a
    box = Box(lx, ly, xy)
    pos = box.wrap(np.column_stack([x, m * a * np.sqrt(3) / 2]))
    return pos, box


@pytest.mark.parametrize("tilted", [False, True])
def test_compressed_lattice_has_no_rattlers(tilted):
    x, box = triangular_lattice(8, 6, 0.95, tilted)
    if tilted:
        assert box.xy != 0.0
    d = np.ones(len(x))
    i, j, *_ = contacts(x, d, box)
    np.testing.assert_array_equal(contact_numbers(i, j, len(x)), 6)
    assert not find_rattlers(x, d, box).any()


def test_particle_in_vacancy_is_a_rattler():
    x, box = triangular_lattice(8, 6, 0.95, tilted=True)
    d = np.ones(len(x))
    d[20] = 0.5  # contact distance 0.75 < spacing 0.95: no contacts
    r = find_rattlers(x, d, box)
    np.testing.assert_array_equal(np.flatnonzero(r), [20])


def test_contact_is_strict_overlap():
    box = Box(10.0, 10.0, 0.0)
    d = np.array([1.0, 1.5])  # s = 1.25, and 5.0 + 1.25 is exact in binary
    for r, expect in [(1.25, 0), (1.25 - 2**-40, 1), (1.25 + 2**-40, 0)]:
        x = np.array([[5.0, 5.0], [5.0 + r, 5.0]])
        assert (x[1, 0] - x[0, 0]) == r
        assert len(contacts(x, d, box)[0]) == expect


def star(center, arm, n_arms=3):
    """A disk with n_arms one-contact neighbours (overlap 2 %)."""
    ang = 2 * np.pi * np.arange(n_arms) / n_arms + 0.3
    pts = center + 0.98 * arm * np.column_stack([np.cos(ang), np.sin(ang)])
    return np.vstack([center, pts])


def cascade_config():
    """Structures that only an iterated removal finds, inside a rigid lattice.

    Background: a periodic triangular lattice (spacing 0.95, 6 contacts per
    disk) in a strongly tilted box (xy / lx = -0.42), with a circular hole
    of radius 6.5. Inside the hole, > 1.5 away from everything else:

    * a star: centre with 3 contacts, each arm with 1;
    * a triangle of mutually touching disks, each with one extra leaf, so
      the triangle members start with 3 contacts;
    * a chain star: a centre whose 3 arms each carry a further leaf (arms
      have 2 contacts, the centre 3).

    A single sweep leaves the three 3-contact centres / the triangle; the
    second sweep removes them. Returns x, d, box, number of lattice disks and
    the indices of the 3-contact disks that need the cascade.
    """
    lat, box = triangular_lattice(24, 28, 0.95, tilted=True)
    c = box.to_cartesian(np.array([0.5, 0.5]))
    dist = np.linalg.norm(box.minimum_image(lat - c), axis=1)
    lat = lat[dist > 6.5]
    parts = [lat, star(c + [-3.0, -2.5], 1.0)]                      # 4 disks
    ang = np.pi / 2 + 2 * np.pi * np.arange(3) / 3
    u = np.column_stack([np.cos(ang), np.sin(ang)])
    tri_c = c + [3.0, -2.5]
    parts += [tri_c + (0.98 / np.sqrt(3)) * u,                       # 3 disks
              tri_c + (0.98 / np.sqrt(3) + 0.98) * u]                # 3 leaves
    ch = c + [0.0, 2.5]
    u2 = np.column_stack([np.cos(ang + 0.2), np.sin(ang + 0.2)])
    parts += [ch[None], ch + 0.98 * u2, ch + 1.96 * u2]              # 7 disks
    x = box.wrap(np.vstack(parts))
    n_lat = len(lat)
    centres = np.r_[n_lat, n_lat + 4 + np.arange(3), n_lat + 10]
    return x, np.ones(len(x)), box, n_lat, centres


def test_cascade_needs_iteration():
    x, d, box, n_lat, centres = cascade_config()
    i, j, *_ = contacts(x, d, box)
    z = contact_numbers(i, j, len(x))
    np.testing.assert_array_equal(z[centres], 3)
    assert np.sum(z[:n_lat] == 6) > 0.8 * n_lat
    # one sweep (LAMMPS ntries = 1) flags only the initially under-coordinated
    one = find_rattlers(x, d, box, max_iter=1)
    assert not one[centres].any()
    assert one[n_lat:].sum() == len(x) - n_lat - len(centres)
    full, info = find_rattlers(x, d, box, return_info=True)
    assert full[n_lat:].all()               # every structure in the hole goes
    assert full[:n_lat].sum() < 0.05 * n_lat  # the lattice stays (hole rim at most)
    assert info["converged"] and info["sweeps"] >= 2
    # the result is the 3-core: survivors have >= 3 contacts among survivors
    zs = contact_numbers(i, j, len(x), alive=~full)
    assert np.all(zs[~full] >= 3)
    np.testing.assert_array_equal(zs[~full], info["contacts"][~full])


def test_path_graph_peels_two_per_sweep():
    """A chain with min_contacts=2 loses its two ends each sweep (LAMMPS doc example)."""
    n = 11
    i, j = np.arange(n - 1), np.arange(1, n)
    r, info = rattlers_from_pairs(i, j, n, min_contacts=2, return_info=True)
    assert r.all() and info["sweeps"] == (n + 1) // 2 and info["converged"]
    r3, info3 = rattlers_from_pairs(i, j, n, min_contacts=2, max_iter=3, return_info=True)
    np.testing.assert_array_equal(np.flatnonzero(r3), [0, 1, 2, 8, 9, 10])
    assert not info3["converged"]
    # a ring has no ends: nobody is a rattler at min_contacts=2, all at 3
    ring_j = (np.arange(n) + 1) % n
    assert not rattlers_from_pairs(np.arange(n), ring_j, n, min_contacts=2).any()
    assert rattlers_from_pairs(np.arange(n), ring_j, n, min_contacts=3).all()


def test_removal_order_does_not_matter():
    """Sequential one-at-a-time removal gives the same set (the k-core is unique)."""
    rng = np.random.default_rng(3)
    n = 300
    i, j = rng.integers(0, n, (2, 700))
    keep = i != j
    i, j = np.minimum(i, j)[keep], np.maximum(i, j)[keep]
    ij = np.unique(np.column_stack([i, j]), axis=0)
    i, j = ij[:, 0], ij[:, 1]
    fast = rattlers_from_pairs(i, j, n, 3)
    alive = np.ones(n, bool)
    while True:
        z = contact_numbers(i, j, n, alive)
        low = np.flatnonzero(alive & (z < 3))
        if len(low) == 0:
            break
        alive[rng.choice(low)] = False   # remove one random under-coordinated
    np.testing.assert_array_equal(fast, ~alive)
    assert 0 < fast.sum() < n


def test_fixtures(jammed_packing):
    pk = jammed_packing
    r, info = find_rattlers(pk.positions, pk.diameters, pk.box, return_info=True)
    assert r.sum() == pk.meta["n_rattlers"] and info["converged"]


# ------------------------------------------------------------------ LAMMPS



def lammps_rattlers(x, d, box, cutstyle, zmin, ntries):
    """Run compute rattlers/atom on a 2D configuration; returns a bool mask (input order)."""
    from lammps import LMP_STYLE_ATOM, LMP_TYPE_VECTOR

    lmp = _lammps()
    try:
        if "EXTRA-COMPUTE" not in lmp.installed_packages:
            pytest.skip("LAMMPS lacks EXTRA-COMPUTE")
        sizes = np.unique(d)
        assert len(sizes) <= 2
        types = np.searchsorted(sizes, d) + 1
        if len(sizes) == 1:  # always two types (the second may be unused)
            sizes = np.r_[sizes, sizes]
        n = len(x)
        periodic_2d(lmp, box, x, types, 2, atom_style="sphere" if cutstyle == "radius" else "atomic")
        if cutstyle == "radius":
            for t, s in enumerate(sizes, 1):
                lmp.command(f"set type {t} diameter {_f(s)}")
            lmp.command(f"pair_style zero {_f(sizes.max())}")
            lmp.command("pair_coeff * *")
        else:
            # Hertzian pair style, per-type cutoff = contact distance s_ij
            lmp.command(f"pair_style lepton {_f(sizes.max())}")
            for a in range(len(sizes)):
                for b in range(a, len(sizes)):
                    s = 0.5 * (sizes[a] + sizes[b])
                    lmp.command(f'pair_coeff {a + 1} {b + 1} "(1-r/{_f(s)})^2.5" {_f(s)}')
            lmp.command("mass * 1.0")
        lmp.commands_string(f"""
            neighbor 0.3 bin
            compute ratt all rattlers/atom {cutstyle} {zmin} {ntries}
            thermo_style custom step c_ratt
            run 0
        """)
        vec = lmp.numpy.extract_compute("ratt", LMP_STYLE_ATOM, LMP_TYPE_VECTOR)
        ids = lmp.numpy.extract_atom("id")
        nloc = lmp.extract_global("nlocal")
        out = np.zeros(n, bool)
        out[np.asarray(ids[:nloc]) - 1] = np.asarray(vec[:nloc]) > 0.5
        return out
    finally:
        lmp.close()


def random_packing(n, phi, gamma, seed):
    rng = np.random.default_rng(seed)
    d = np.r_[np.full(n // 2, 1.0), np.full(n - n // 2, 1.4)]
    L = np.sqrt(np.sum(np.pi * d**2 / 4) / phi)
    box = Box(L, L, gamma * L)
    return box.wrap(rng.random((n, 2)) * L), d, box


@pytest.mark.slow
@pytest.mark.parametrize("cutstyle", ["type", "radius"])
@pytest.mark.parametrize("gamma", [0.0, 0.05])
def test_matches_lammps_compute_rattlers(cutstyle, gamma):
    # random overlapping disks at phi = 0.75: mean contact number ~ 3, so a
    # large fraction are rattlers, many only after a cascade
    x, d, box = random_packing(300, 0.75, gamma, seed=11)
    ours_full = find_rattlers(x, d, box)
    ours_one = find_rattlers(x, d, box, max_iter=1)
    assert ours_full.sum() > ours_one.sum() > 0  # there is a cascade to follow
    lmp_full = lammps_rattlers(x, d, box, cutstyle, 3, 1000)
    lmp_one = lammps_rattlers(x, d, box, cutstyle, 3, 1)
    np.testing.assert_array_equal(lmp_full, ours_full)
    np.testing.assert_array_equal(lmp_one, ours_one)


@pytest.mark.slow
def test_lammps_cascade_config():
    x, d, box, *_ = cascade_config()
    for ntries in (1, 2, 1000):
        mt = None if ntries == 1000 else ntries
        np.testing.assert_array_equal(lammps_rattlers(x, d, box, "type", 3, ntries),
                                      find_rattlers(x, d, box, max_iter=mt))
