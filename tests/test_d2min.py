"""Tests of jampy.physics.d2min (Falk-Langer D2min) against brute force, affine maps and LAMMPS.

LAMMPS ``fix nonaffine/displacement N d2min custom rmax fixed 0`` (EXTRA-FIX)
conventions, compared with jampy's:

* neighbours: LAMMPS selects them in the **current** frame (``|r| <= rmax``
  in its first loop); method.md / jampy's default select them in the
  **reference** frame. ``neighbor_frame="current"`` reproduces LAMMPS.
* normalisation: LAMMPS divides the residual sum by the neighbour count
  (as the paper and jampy do), and reports ``sqrt(D2min)``: we compare
  the square of its first per-atom column.
* reference vectors: LAMMPS takes the minimum image in the saved reference
  box; current vectors come from its ghost atoms (current minimum image).
  jampy uses the same image in both frames (per-particle unwrapping), which
  coincides for these small steps.
* degenerate Y: LAMMPS sets ``Y^-1 = 0`` (so ``D2min = mean |r|^2``) and 0
  for atoms without neighbours; jampy returns NaN. The test system has no
  such atoms.
"""

import ctypes
import itertools

import numpy as np
import pytest
from _lammps import f as _f
from _lammps import periodic_2d
from _lammps import quiet_lammps as _lammps

from jampy.geometry.box import Box
from jampy.geometry.neighbors import pairs
from jampy.physics.d2min import d2min

# D2min is a mean of squared residuals (length^2). For an affine map the
# residual vectors are pure round-off: components ~ 1e-16 * |coordinates|
# (~10 here), so squares ~ 1e-30; 1e-24 is six orders above that and
# far below any physical non-affinity (the random displacements below
# give D2min ~ 1e-3).
D2_ZERO_ATOL = 1e-24
# brute force vs vectorised: same maths, different summation order
D2_RTOL = 1e-10


def random_system(n, L, gamma0, seed):
    rng = np.random.default_rng(seed)
    box = Box(L, L, gamma0 * L)
    x0 = box.wrap(rng.random((n, 2)) * L)
    return rng, x0, box


def deform(x0, box0, F, u=None, shift=(0.0, 0.0)):
    """Affine map F (upper triangular: keeps LAMMPS' box form) + displacements.

    Returns the unwrapped current positions, the wrapped ones and the box.
    """
    F = np.asarray(F, float)
    H1 = F @ box0.h
    assert H1[1, 0] == 0.0
    box1 = Box(H1[0, 0], H1[1, 1], H1[0, 1])
    x1u = x0 @ F.T + np.asarray(shift)
    if u is not None:
        x1u = x1u + u
    return x1u, box1.wrap(x1u), box1


def brute_force(x0, x1u, box0, box1, cutoff, frame):
    """Per-particle lstsq fit over explicit periodic images (known unwrapped motion)."""
    n = len(x0)
    a0, b0 = box0.h[:, 0], box0.h[:, 1]
    a1, b1 = box1.h[:, 0], box1.h[:, 1]
    out = np.full(n, np.nan)
    cnt = np.zeros(n, int)
    for i in range(n):
        D0, D1 = [], []
        for j in range(n):
            for na, nb in itertools.product(range(-2, 3), repeat=2):
                if i == j and na == nb == 0:
                    continue
                r0 = x0[j] + na * a0 + nb * b0 - x0[i]
                r1 = x1u[j] + na * a1 + nb * b1 - x1u[i]
                sel = r0 if frame == "reference" else r1
                if sel @ sel < cutoff**2:
                    D0.append(r0)
                    D1.append(r1)
        D0, D1 = np.array(D0), np.array(D1)
        cnt[i] = len(D0)
        if cnt[i] >= 2:
            JT, *_ = np.linalg.lstsq(D0, D1, rcond=None)
            out[i] = np.sum((D1 - D0 @ JT) ** 2) / cnt[i]
    return out, cnt


@pytest.mark.parametrize("frame", ["reference", "current"])
@pytest.mark.parametrize("gamma0", [0.0, 0.05])
def test_matches_brute_force_lstsq(frame, gamma0):
    rng, x0, box0 = random_system(70, 9.0, gamma0, seed=1)
    F = [[1.004, 0.02], [0.0, 0.997]]
    u = 0.03 * rng.standard_normal(x0.shape)
    x1u, x1, box1 = deform(x0, box0, F, u, shift=(0.4, 2.7))
    ours, cnt = d2min(x0, x1, box0, box1, 2.0, neighbor_frame=frame, return_counts=True)
    ref, ref_cnt = brute_force(x0, x1u, box0, box1, 2.0, frame)
    np.testing.assert_array_equal(cnt, ref_cnt)
    assert np.all(cnt >= 3) and np.all(np.isfinite(ours))
    np.testing.assert_allclose(ours, ref, rtol=D2_RTOL, atol=0)
    assert 1e-4 < np.mean(ours) < 1e-2  # O(|u|^2): the test has something to measure


@pytest.mark.parametrize(
    "L, gamma0, F, shift",
    [
        (10.0, 0.05, [[1.0, 0.01], [0.0, 1.0]], (0.0, 0.0)),        # AQS-like step
        (10.0, 0.05, [[1.0, 0.40], [0.0, 1.0]], (0.0, 0.0)),        # large strain step
        (10.0, 0.05, [[1.01, -0.03], [0.0, 0.98]], (0.37, 3.81)),   # general affine + translation
        (10.0, -0.2, [[0.99, 0.25], [0.0, 1.02]], (-4.1, -2.2)),
        # strain -0.45 -> +0.45 in a small box: some sheared neighbour vectors
        # exceed half the current cell width, so the minimum image in the
        # current box is a different image; the consistent image is not.
        (4.6, -0.45, [[1.0, 0.90], [0.0, 1.0]], (0.2, 1.1)),
    ],
)
def test_zero_for_affine_deformation(L, gamma0, F, shift):
    _, x0, box0 = random_system(int(1.2 * L * L), L, gamma0, seed=2)
    x1u, x1, box1 = deform(x0, box0, F, shift=shift)
    # particles really were re-wrapped (across the tilted y boundary when shifted)
    s0, s1 = box0.to_fractional(x0), box1.to_fractional(x1)
    if shift[1] != 0.0:
        assert np.any(np.rint(s1 - s0)[:, 1] != 0)
    for frame in ("reference", "current"):
        d2, J = d2min(x0, x1, box0, box1, 2.0, neighbor_frame=frame, return_J=True)
        assert np.all(np.isfinite(d2))
        np.testing.assert_allclose(d2, 0.0, rtol=0, atol=D2_ZERO_ATOL)
        np.testing.assert_allclose(J, np.broadcast_to(F, J.shape), rtol=0, atol=1e-12)


def test_single_displaced_particle():
    """Moving one particle by delta in an otherwise rigid frame is non-affine only near it."""
    _, x0, box0 = random_system(120, 10.0, 0.05, seed=3)
    x1 = x0.copy()
    x1[7] += [0.05, -0.02]
    d2, cnt = d2min(x0, x1, box0, box0, 2.0, return_counts=True)
    near = np.linalg.norm(box0.minimum_image(x0 - x0[7]), axis=1) < 2.0
    assert np.all(d2[~near] < D2_ZERO_ATOL)
    assert np.all(d2[near] > 1e-6)
    # a neighbour k of 7 sees one vector off by delta: D2 <= |delta|^2 / n_k
    k = np.flatnonzero(near & (np.arange(120) != 7))
    assert np.all(d2[k] <= 0.05**2 + 0.02**2)


def test_degenerate_neighbourhoods_give_nan():
    box = Box(30.0, 30.0, 0.0)
    x0 = np.array([
        [5.0, 5.0], [6.0, 5.0], [4.0, 5.0], [6.5, 5.0],   # collinear (|x2 - x1| = 2: not < 2)
        [20.0, 20.0], [21.0, 20.0],                        # an isolated pair: one neighbour each
        [10.0, 25.0],                                      # alone
        [20.0, 5.0], [21.0, 5.0], [20.0, 6.2],             # 7: two non-collinear neighbours
        [10.0, 10.0], [11.0, 10.0], [9.0, 10.0 + 1e-7],    # 10: nearly collinear (l2/l1 ~ 1e-14)
    ])
    rng = np.random.default_rng(4)
    x1 = x0 + 0.05 * rng.standard_normal(x0.shape)
    d2, cnt = d2min(x0, x1, box, box, 2.0, return_counts=True)
    np.testing.assert_array_equal(cnt, [3, 2, 1, 2, 1, 1, 0, 2, 2, 2, 2, 1, 1])
    assert np.isnan(d2[[0, 1, 2, 3, 4, 5, 6, 10, 11, 12]]).all()
    # two non-collinear vectors fix J exactly: zero residual
    np.testing.assert_allclose(d2[7:10], 0.0, atol=1e-28)


def test_input_validation():
    box = Box(10.0, 10.0)
    x = np.zeros((4, 2))
    with pytest.raises(ValueError):
        d2min(x, np.zeros((3, 2)), box, box)
    with pytest.raises(ValueError):
        d2min(x, x, box, box, neighbor_frame="both")


# ------------------------------------------------------------------ LAMMPS



def lammps_d2min(x0, box0, x1, box1, cutoff):
    """sqrt(D2min) per atom from fix nonaffine/displacement (input order)."""
    from lammps import LMP_STYLE_ATOM, LMP_TYPE_ARRAY

    lmp = _lammps()
    try:
        if "EXTRA-FIX" not in lmp.installed_packages:
            pytest.skip("LAMMPS lacks EXTRA-FIX")
        n = len(x0)
        periodic_2d(lmp, box0, x0, [1] * n, 1)
        lmp.commands_string(f"""
            mass 1 1.0
            pair_style zero {_f(cutoff)}
            pair_coeff * *
            neighbor 0.3 bin
        """)
        # The reference is saved in the setup of the first run (timestep 0);
        # a second run starts at timestep 1, so its setup does not overwrite it.
        lmp.commands_string(f"""
            fix nad all nonaffine/displacement 1 d2min custom {_f(cutoff)} fixed 0
            run 1
        """)
        lmp.command(f"change_box all x final 0 {_f(box1.lx)} y final 0 {_f(box1.ly)} "
                    f"xy final {_f(box1.xy)} units box")  # no remap: positions set next
        flat = np.column_stack([x1, np.zeros(n)]).ravel()
        lmp.scatter_atoms("x", 1, 3, (ctypes.c_double * (3 * n))(*flat))
        lmp.command("run 1")
        arr = lmp.numpy.extract_fix("nad", LMP_STYLE_ATOM, LMP_TYPE_ARRAY)
        ids = lmp.numpy.extract_atom("id")
        nloc = lmp.extract_global("nlocal")
        out = np.empty(n)
        out[np.asarray(ids[:nloc]) - 1] = np.asarray(arr[:nloc, 0])
        return out
    finally:
        lmp.close()


def neighbour_sets(x, box, cutoff=2.0):
    """Per particle, the set of neighbours (cutoff < half box: one image each)."""
    i, j, _ = pairs(x, box, cutoff)
    sets = [set() for _ in range(len(x))]
    for a, b in zip(i.tolist(), j.tolist()):
        sets[a].add(b)
        sets[b].add(a)
    return np.array([frozenset(s) for s in sets], dtype=object)


@pytest.mark.slow
@pytest.mark.parametrize("gamma0", [0.0, 0.05])
def test_matches_lammps_nonaffine_displacement(gamma0):
    rng, x0, box0 = random_system(100, 10.0, gamma0, seed=5)
    u = 0.03 * rng.standard_normal(x0.shape)
    _, x1, box1 = deform(x0, box0, [[1.0, 0.01], [0.0, 1.0]], u)  # AQS-like step + noise
    sq = lammps_d2min(x0, box0, x1, box1, 2.0)
    lmp_d2 = sq**2  # LAMMPS reports sqrt(mean residual)
    cur, cnt_cur = d2min(x0, x1, box0, box1, 2.0, neighbor_frame="current", return_counts=True)
    ref, cnt_ref = d2min(x0, x1, box0, box1, 2.0, neighbor_frame="reference", return_counts=True)
    assert np.all(np.isfinite(cur)) and np.all(cnt_cur >= 3)
    # same neighbour convention: agreement to round-off
    np.testing.assert_allclose(lmp_d2, cur, rtol=1e-9, atol=1e-15)
    # the method's reference-frame selection differs exactly where the
    # neighbour set changed between the frames (a pair crossed the cutoff)
    same = neighbour_sets(x0, box0) == neighbour_sets(x1, box1)
    assert 0 < np.sum(~same) < len(x0) // 2
    np.testing.assert_allclose(lmp_d2[same], ref[same], rtol=1e-9, atol=1e-15)
    assert np.all(np.abs(lmp_d2[~same] - ref[~same]) > 1e-12)
