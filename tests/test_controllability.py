"""Tests of jampy.physics.controllability: alpha, c_i(T), vibrality, subsets, ranks.

References are independent of the code under test: mpmath at 50 digits for
alpha, Van Loan's block exponential (scipy.linalg.expm) for the Gramian trace,
and the SVD-based Moore-Penrose pseudo-inverse (numpy.linalg.pinv) for the
vibrality.
"""

from __future__ import annotations

import warnings

import mpmath
import numpy as np
import pytest
from _spring_network import (
    gramian_trace,
    gramian_traces_doubling,
    random_spring_network,
    rank_one_shift,
    triangular_lattice,
)

from jampy.physics.controllability import (
    ALPHA_X_SWITCH,
    alpha,
    average_controllability,
    normalised_rank,
    vibrality,
)
from jampy.physics.modes import UnstableModeWarning, classify_modes, normal_modes
from jampy.physics.sum_rules import (
    average_controllability_sumrule,
    pinv_diagonal,
    subset_controllability,
    vibrality_sumrule,
)

# Relative tolerance of alpha against mpmath. The requirement is 1e-12; the
# error analysis of jampy.physics.controllability.alpha (docs/explanation/method.md section 10.1) bounds the error by ~200 u
# (2.2e-14) for omega^2 >= 0, and by ~ y u for omega^2 < 0 (y = 2 T sqrt(-omega^2),
# <= 40 in these grids), so 1e-12 holds with a margin of ~50x while still
# catching the naive formula, which is off by > 1e-6 on this grid.
ALPHA_RTOL = 1e-12

# Relative tolerance of c_i against the Van Loan Gramian. expm (scaling and
# squaring, Pade 13) is accurate to ~ eps * ||H T|| * cond; with ||H T|| up to
# ~ 4 * 40 and the zero-mode growth T^3/3 the observed agreement is ~1e-14 at
# T <= 40; 1e-10 leaves room for BLAS differences and still sees a wrong
# participation or a missing zero mode (O(1) and O(1/n) errors).
GRAMIAN_RTOL = 1e-10

# Regression guard of the implementation's documented error bound for
# omega^2 >= 0 (jampy.physics.controllability.alpha Notes: <= ~200 u worst case, a few
# u observed). 50 u = 1.1e-14 is far tighter than the requirement and catches a
# degraded evaluation that would still pass 1e-12 (e.g. a switch at x = 0.1,
# where the closed form loses ~ log10(6 / x^2) = 2.8 digits: 1.3e-13).
ALPHA_RTOL_IMPL = 50 * np.finfo(float).eps

T_GRID = np.arange(1, 101, dtype=float)
OMEGA_GRID = np.array(
    [0.0, 1e-12, 1e-8, 1e-6, 1e-4, 1e-2]
    + list(np.geomspace(0.03, 10.0, 14))
    + [0.5, 1.0, 1.0 + 1e-9, np.pi, 2.0 / 3.0]
)


def alpha_mp(omega2, T):
    """alpha to 50 significant digits, omega2 taken exactly as the double given.

    The closed form cancels ~log10(T / omega^2) digits at small |omega^2|, so the
    working precision is raised by that much (up to ~360 digits at 1e-300).
    """
    extra = 0 if omega2 == 0 else max(0, int(-np.log10(abs(float(omega2)))) + 10)
    with mpmath.workdps(50 + extra):
        s = mpmath.mpf(float(omega2))
        T = mpmath.mpf(float(T))
        if s == 0:
            return T + T**3 / 3
        if s > 0:
            w = mpmath.sqrt(s)
            return T * (s + 1) / (2 * s) + mpmath.sin(2 * w * T) * (s - 1) / (4 * w**3)
        # analytic continuation in omega^2: omega = i kappa
        k = mpmath.sqrt(-s)
        return T * (k * k - 1) / (2 * k * k) + mpmath.sinh(2 * k * T) * (k * k + 1) / (4 * k**3)


def _ref_grid(omega2, T):
    return np.array([[float(alpha_mp(s, t)) for t in T] for s in omega2])


# ---------------------------------------------------------------------------
# alpha
# ---------------------------------------------------------------------------


def test_alpha_matches_mpmath_on_grid():
    omega2 = OMEGA_GRID**2
    got = alpha(omega2[:, None], T_GRID[None, :])
    ref = _ref_grid(omega2, T_GRID)
    np.testing.assert_allclose(got, ref, rtol=ALPHA_RTOL, atol=0)
    np.testing.assert_allclose(got, ref, rtol=ALPHA_RTOL_IMPL, atol=0)


def test_alpha_dense_sweep_within_implementation_bound():
    """z = 4 omega^2 T^2 from 1e-4 to 1e4 (both branches, the switch at z = 4)."""
    z = np.geomspace(1e-4, 1e4, 400)
    for T in (1.0, 10.0, 100.0):
        omega2 = z / (4 * T * T)
        ref = np.array([float(alpha_mp(s, T)) for s in omega2])
        np.testing.assert_allclose(alpha(omega2, T), ref, rtol=ALPHA_RTOL_IMPL, atol=0)


def test_alpha_mpmath_reference_is_sane_and_naive_formula_fails():
    # the reference itself: integral definition at omega = 1.3, T = 2.7
    with mpmath.workdps(30):
        w, T = mpmath.sqrt(mpmath.mpf(1.69)), mpmath.mpf(2.7)
        integral = mpmath.quad(lambda t: mpmath.sin(w * t) ** 2 / w**2 + mpmath.cos(w * t) ** 2, [0, T])
        assert abs(alpha_mp(1.69, 2.7) - integral) < 1e-25 * integral
    # the grid is sharp enough to reject the formula as written
    omega2 = OMEGA_GRID[1:] ** 2
    w = np.sqrt(omega2)[:, None]
    T = T_GRID[None, :]
    naive = T * (w**2 + 1) / (2 * w**2) + np.sin(2 * w * T) * (w**2 - 1) / (4 * w**3)
    ref = _ref_grid(omega2, T_GRID)
    assert np.max(np.abs(naive / ref - 1)) > 1e-6


def test_alpha_switch_point_both_sides():
    # points just below / at / above |x| = ALPHA_X_SWITCH, x = 2 omega T, both signs of omega^2
    x = ALPHA_X_SWITCH * np.concatenate(
        [1 + np.array([-1e-3, -1e-9, -1e-15, 0.0, 1e-15, 1e-9, 1e-3]), np.linspace(0.5, 1.5, 21)]
    )
    for T in (1.0, 7.0, 100.0):
        for sign in (1.0, -1.0):
            omega2 = sign * (x / (2 * T)) ** 2
            got = alpha(omega2, T)
            ref = np.array([float(alpha_mp(s, T)) for s in omega2])
            np.testing.assert_allclose(got, ref, rtol=ALPHA_RTOL, atol=0)


def test_alpha_negative_omega2_roundoff_and_continuation():
    omega2 = -np.array([1e-300, 1e-30, 1e-20, 1e-16, 1e-14, 1e-12, 1e-8, 1e-6, 1e-4, 1e-2, 0.04])
    got = alpha(omega2[:, None], T_GRID[None, :])
    ref = _ref_grid(omega2, T_GRID)
    np.testing.assert_allclose(got, ref, rtol=ALPHA_RTOL, atol=0)
    # analytic through 0: alpha(s) + alpha(-s) = 2 alpha(0) + O(s^2 T^9)
    for s in (1e-16, 1e-12):
        np.testing.assert_allclose(
            0.5 * (alpha(-s, T_GRID) + alpha(s, T_GRID)), T_GRID + T_GRID**3 / 3, rtol=1e-15
        )


def test_alpha_limits_and_broadcasting():
    np.testing.assert_allclose(alpha(0.0, T_GRID), T_GRID + T_GRID**3 / 3, rtol=1e-15)
    assert alpha(2.0, 0.0) == 0.0
    assert np.isnan(alpha(np.nan, 1.0))
    assert np.ndim(alpha(1.0, 2.0)) == 0
    assert alpha(np.ones((3, 1)), np.ones((1, 5))).shape == (3, 5)
    # high-frequency asymptote alpha -> T/2 (1 + 1/omega^2) + O(1/omega)
    w = 1e4
    assert abs(alpha(w * w, 50.0) - 25.0 * (1 + 1 / w**2)) <= 0.25 / w
    # odd in T
    np.testing.assert_allclose(alpha(0.3, -T_GRID), -alpha(0.3, T_GRID), rtol=1e-15)


# ---------------------------------------------------------------------------
# c_i(T) against the Gramian
# ---------------------------------------------------------------------------

T_GRAM = np.array([0.5, 1.0, 3.0, 10.0, 40.0])


def _gramian_all(D, T_values, direction=None):
    n = D.shape[0] // 2
    out = np.empty((n, len(T_values)))
    for i in range(n):
        cols = {None: [2 * i, 2 * i + 1], "x": [2 * i], "y": [2 * i + 1]}[direction]
        for j, T in enumerate(T_values):
            out[i, j] = gramian_trace(D, cols, T)
    return out


@pytest.fixture(scope="module")
def springs():
    D, pos, pairs = random_spring_network(n=12, seed=0)
    w, V = normal_modes(D)
    return D, w, V


def test_average_controllability_equals_gramian_trace_springs(springs):
    D, w, V = springs
    c = average_controllability(w, V, T_GRAM)
    assert c.shape == (12, len(T_GRAM))
    np.testing.assert_allclose(c, _gramian_all(D, T_GRAM), rtol=GRAMIAN_RTOL, atol=0)
    # the zero modes matter: dropping them is visibly wrong
    cls = classify_modes(w, V)
    c_nozero = average_controllability(w[cls.nontrivial], V[:, cls.nontrivial], T_GRAM, n_trivial=0)
    assert np.min(np.abs(c_nozero / c - 1)[:, -1]) > 1e-2


def test_roundoff_translation_eigenvalues_do_not_leak(springs):
    """Translations enter with omega^2 = 0 exactly, whatever round-off the solver gave.

    d alpha / d omega^2 = -T^5/15 at 0, so a round-off 3e-14 would shift c_i by
    ~ |omega^2| T^2 / 5 ~ 1e-10 relative at T = 100 if used as is.
    """
    D, w, V = springs
    T = np.array([1.0, 100.0])
    cls = classify_modes(w, V)
    w2 = w.copy()
    w2[cls.trivial] = [5e-14, 4e-14]  # within the zero tolerance (1e-11 * ||D|| = 1e-10)
    c = average_controllability(w, V, T)
    np.testing.assert_allclose(average_controllability(w2, V, T), c, rtol=1e-14)
    np.testing.assert_allclose(subset_controllability(w2, V, T, [0, 1]), c[:2].sum(0), rtol=1e-14)
    # with n_trivial=0 the eigenvalues are used as given: the shift is visible
    c_raw = average_controllability(w2, V, T, n_trivial=0)
    assert np.max(np.abs(c_raw[:, 1] / c[:, 1] - 1)) > 1e-11  # ~ 9e-14 * T^2 / 5 * (share of c)


def test_direction_x_y_against_gramian(springs):
    D, w, V = springs
    T = T_GRAM[[1, 3]]
    cx = average_controllability(w, V, T, direction="x")
    cy = average_controllability(w, V, T, direction="y")
    np.testing.assert_allclose(cx, _gramian_all(D, T, "x"), rtol=GRAMIAN_RTOL, atol=0)
    np.testing.assert_allclose(cy, _gramian_all(D, T, "y"), rtol=GRAMIAN_RTOL, atol=0)
    np.testing.assert_allclose(cx + cy, average_controllability(w, V, T), rtol=1e-14)


def test_subset_controllability(springs):
    D, w, V = springs
    T = np.array([2.0, 20.0])
    S = [0, 3, 7]
    ref = gramian_trace(D, [2 * i + a for i in S for a in (0, 1)], 2.0)
    cS = subset_controllability(w, V, T, S)
    assert cS.shape == (2,)
    np.testing.assert_allclose(cS[0], ref, rtol=GRAMIAN_RTOL)
    mask = np.zeros(12, bool)
    mask[S] = True
    np.testing.assert_allclose(subset_controllability(w, V, T, mask), cS, rtol=1e-14)
    many = subset_controllability(w, V, T, [S, [1], np.arange(12), [3, 3, 0, 7]])
    c = average_controllability(w, V, T)
    assert many.shape == (4, 2)
    np.testing.assert_allclose(many[0], c[S].sum(0), rtol=1e-13)
    np.testing.assert_allclose(many[1], c[1], rtol=1e-14)
    np.testing.assert_allclose(many[2], c.sum(0), rtol=1e-13)
    np.testing.assert_allclose(many[3], cS, rtol=1e-13)  # a set: duplicates count once
    cSx = subset_controllability(w, V, 2.0, S, direction="x")
    np.testing.assert_allclose(cSx, gramian_trace(D, [2 * i for i in S], 2.0), rtol=GRAMIAN_RTOL)


# ---------------------------------------------------------------------------
# vibrality
# ---------------------------------------------------------------------------


def _pinv_trace(D):
    Dp = np.linalg.pinv(D)  # SVD based, independent of eigh
    d = np.diag(Dp)
    return d[0::2] + d[1::2], d


def test_vibrality_equals_pseudoinverse_trace(springs):
    D, w, V = springs
    v = vibrality(w, V)
    ref, d = _pinv_trace(D)
    np.testing.assert_allclose(v, ref, rtol=1e-12)
    np.testing.assert_allclose(vibrality(w, V, direction="x"), d[0::2], rtol=1e-12)
    # without eigenvectors (sum rule), dense Cholesky and sparse LU
    np.testing.assert_allclose(vibrality_sumrule(D), ref, rtol=1e-12)
    import scipy.sparse

    Ds = scipy.sparse.csr_matrix(D)
    np.testing.assert_allclose(pinv_diagonal(Ds, method="sparse", block=5), d, rtol=1e-12)
    np.testing.assert_allclose(pinv_diagonal(D, pin=5), d, rtol=1e-12)


def test_vibrality_finds_translations_not_by_position(springs):
    """Permuting the modes must not change v: translations found by content."""
    D, w, V = springs
    perm = np.random.default_rng(3).permutation(len(w))
    np.testing.assert_allclose(vibrality(w[perm], V[:, perm]), vibrality(w, V), rtol=1e-14)


# ---------------------------------------------------------------------------
# hard cases
# ---------------------------------------------------------------------------


def test_critical_mode_one_step_before_instability():
    D0, _, _ = random_spring_network(n=12, seed=1)
    D, e = rank_one_shift(D0, 1e-8)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no spurious instability / translation warnings
        w, V = normal_modes(D)
        cls = classify_modes(w, V)
        c = average_controllability(w, V, T_GRAM)
        v = vibrality(w, V)
    crit = np.flatnonzero(cls.nontrivial)[np.argmin(w[cls.nontrivial])]
    assert abs(w[crit] - 1e-8) < 1e-13
    assert not cls.zero[crit] and not cls.unstable.any()
    assert abs(abs(V[:, crit] @ e) - 1) < 1e-12
    np.testing.assert_allclose(c, _gramian_all(D, T_GRAM), rtol=GRAMIAN_RTOL, atol=0)
    # v is dominated by |e_ic|^2 / 1e-8; the eigenvalue is known to ~ eps ||D||
    # (~1e-15), so v is determined to ~ 1e-15 / 1e-8 = 1e-7 relative: 1e-6.
    ref, _ = _pinv_trace(D)
    np.testing.assert_allclose(v, ref, rtol=1e-6)
    np.testing.assert_allclose(vibrality_sumrule(D), ref, rtol=1e-6)
    assert np.max(v) > 1e6  # the critical mode really dominates


def test_negative_eigenvalue_reported_and_gramian_continuation():
    D0, _, _ = random_spring_network(n=12, seed=2)
    D, e = rank_one_shift(D0, -1e-3)
    w, V = normal_modes(D)
    assert w[0] < -9e-4  # reported as is, first in ascending order
    np.testing.assert_allclose(w[0], -1e-3, rtol=1e-10)
    with pytest.warns(UnstableModeWarning):
        cls = classify_modes(w, V)
    assert cls.n_unstable == 1 and cls.unstable[0]
    assert set(cls.trivial_indices) == {1, 2}  # translations are not "the first two"
    T = T_GRAM[:4]
    with pytest.warns(UnstableModeWarning):
        c = average_controllability(w, V, T)
    # the analytic continuation is the Gramian of the unstable linear system
    np.testing.assert_allclose(c, _gramian_all(D, T), rtol=GRAMIAN_RTOL, atol=0)
    with pytest.warns(UnstableModeWarning):
        v = vibrality(w, V)
    ref, _ = _pinv_trace(D)
    np.testing.assert_allclose(v, ref, rtol=1e-9)


def test_degenerate_modes_invariance():
    """Exact degeneracies: any basis of a cluster gives the same c_i, v_i."""
    D, pos, _ = triangular_lattice(4, 4)
    T = np.array([1.0, 10.0, 100.0])
    w, V = normal_modes(D, driver="evd")
    c, v = average_controllability(w, V, T), vibrality(w, V)
    # random rotation inside every cluster of equal eigenvalues
    rng = np.random.default_rng(0)
    V2 = V.copy()
    edges = np.flatnonzero(np.diff(w) > 1e-9) + 1
    clusters = [cl for cl in np.split(np.arange(len(w)), edges) if len(cl) > 1]
    assert len(clusters) >= 5 and max(len(cl) for cl in clusters) >= 3
    for cl in clusters:
        Q, _ = np.linalg.qr(rng.standard_normal((len(cl), len(cl))))
        V2[:, cl] = V[:, cl] @ Q
    # the individual participations really change ...
    from jampy.physics.modes import participation

    assert np.max(np.abs(participation(V2) - participation(V))) > 1e-2
    # ... the per-particle sums do not
    np.testing.assert_allclose(average_controllability(w, V2, T), c, rtol=1e-12)
    np.testing.assert_allclose(vibrality(w, V2), v, rtol=1e-12)
    # other drivers return other bases: same results
    for drv in ("evr", "ev"):
        w3, V3 = normal_modes(D, driver=drv)
        np.testing.assert_allclose(average_controllability(w3, V3, T), c, rtol=1e-12)
        np.testing.assert_allclose(vibrality(w3, V3), v, rtol=1e-12)
    # all particles of a perfect lattice are equivalent
    np.testing.assert_allclose(c, np.broadcast_to(c[0], c.shape), rtol=1e-12)


def test_near_degenerate_modes_continuity():
    """Split the degeneracies by 1e-10: eigenvectors rotate by O(1), c_i, v_i move by O(1e-10)."""
    D, pos, pairs = triangular_lattice(4, 4)
    from _spring_network import pair_hessian

    L = np.array([4.0, 4.0 * np.sqrt(3) / 2])
    k = 1.0 + 1e-10 * np.random.default_rng(1).standard_normal(len(pairs))
    Dp = pair_hessian(pos, pairs, L, np.zeros(len(pairs)), k)
    T = np.array([1.0, 10.0, 100.0])
    w, V = normal_modes(D)
    wp, Vp = normal_modes(Dp)
    cls, clsp = classify_modes(w, V), classify_modes(wp, Vp)
    nt, ntp = cls.nontrivial, clsp.nontrivial
    overlap = np.abs(np.sum(V[:, nt] * Vp[:, ntp], axis=0))  # |<e_k, e'_k>| mode by mode
    assert np.min(overlap) < 0.9  # some eigenvectors rotated a lot inside their cluster
    np.testing.assert_allclose(
        average_controllability(wp, Vp, T), average_controllability(w, V, T), rtol=1e-8
    )
    np.testing.assert_allclose(vibrality(wp, Vp), vibrality(w, V), rtol=1e-8)


# ---------------------------------------------------------------------------
# sum-rule approximation
# ---------------------------------------------------------------------------


def test_sumrule_controllability_exact_with_full_spectrum_and_error_is_dropped_osc(springs):
    D, w, V = springs
    T = np.arange(1.0, 101.0)
    d = pinv_diagonal(D)
    c = average_controllability(w, V, T)
    np.testing.assert_allclose(average_controllability_sumrule(w, V, T, d), c, rtol=1e-12)
    for direction in ("x", "y"):
        np.testing.assert_allclose(
            average_controllability_sumrule(w, V, T, d, direction=direction),
            average_controllability(w, V, T, direction=direction),
            rtol=1e-12,
        )
    k = 8
    approx = average_controllability_sumrule(w[:k], V[:, :k], T, d)
    wh = w[k:][:, None]
    osc = (wh - 1) * np.sin(2 * np.sqrt(wh) * T) / (4 * wh**1.5)
    from jampy.physics.modes import participation

    dropped = participation(V[:, k:]) @ osc
    np.testing.assert_allclose(approx, c - dropped, rtol=1e-12, atol=1e-12 * np.abs(c).max())


# ---------------------------------------------------------------------------
# Hertzian packings from the fixtures (other engineer)
# ---------------------------------------------------------------------------

HERTZ_KEYS = ["n32", "n32_sheared", "n128_lowp"]  # n128_lowp: rattlers are removed first


def _hertz_matrix(request, key):
    """Dynamical matrix (rattlers removed) of a fixture packing (tests/conftest.py)."""
    hessian = pytest.importorskip("jampy.physics.hessian")
    rattlers = pytest.importorskip("jampy.physics.rattlers")
    try:
        pk = request.getfixturevalue(f"packing_{key}")
    except pytest.FixtureLookupError:
        pytest.skip(f"fixture packing_{key} (tests/conftest.py) not there")
    ratt = np.asarray(rattlers.find_rattlers(pk.positions, pk.diameters, pk.box))
    D = hessian.dynamical_matrix(pk.positions, pk.diameters, pk.box, keep=~ratt)
    return D.toarray() if hasattr(D, "toarray") else np.asarray(D), ratt


@pytest.mark.parametrize("key", HERTZ_KEYS)
def test_hertzian_fixture_against_gramian_and_pinv(request, key):
    D, ratt = _hertz_matrix(request, key)
    if key == "n128_lowp":
        assert ratt.sum() > 0  # the case exists to exercise rattler removal
    w, V = normal_modes(D)
    cls = classify_modes(w, V)
    assert cls.n_unstable == 0 and np.count_nonzero(cls.zero) == 2
    n = D.shape[0] // 2
    T0, nd = 50.0 / 64, 6  # T = 0.78, 1.56, ..., 50 from one expm (doubling)
    Ts = T0 * 2.0 ** np.arange(nd + 1)
    c = average_controllability(w, V, Ts)
    # the extremes at T = 50 and one more particle (each Gramian is a 4M x 4M expm)
    sample = np.unique(np.r_[np.argsort(c[:, -1])[[0, -1]], [n // 2]])
    if n > 64:
        sample = sample[:2]
    for i in sample:
        T_ref, ref = gramian_traces_doubling(D, [2 * i, 2 * i + 1], T0, nd)
        np.testing.assert_allclose(T_ref, Ts)
        np.testing.assert_allclose(c[i], ref, rtol=GRAMIAN_RTOL)
    ref_v, _ = _pinv_trace(D)
    np.testing.assert_allclose(vibrality(w, V), ref_v, rtol=1e-10)
    np.testing.assert_allclose(vibrality_sumrule(D), ref_v, rtol=1e-10)


# ---------------------------------------------------------------------------
# normalised rank
# ---------------------------------------------------------------------------


def test_normalised_rank():
    np.testing.assert_allclose(normalised_rank([3.0, 1.0, 2.0]), [1.0, 0.0, 0.5])
    np.testing.assert_allclose(normalised_rank([1.0, 2.0, 2.0, 5.0, 0.0]), [0.25, 0.625, 0.625, 1.0, 0.0])
    x = np.array([[1.0, 5.0], [2.0, np.nan], [3.0, 4.0], [np.nan, 1.0]])
    r = normalised_rank(x, axis=0)
    np.testing.assert_allclose(r[:, 0], [0.0, 0.5, 1.0, np.nan])
    np.testing.assert_allclose(r[:, 1], [1.0, np.nan, 0.5, 0.0])
    np.testing.assert_allclose(normalised_rank(x.T, axis=1), r.T)
    np.testing.assert_allclose(normalised_rank([7.0]), [0.5])
    np.testing.assert_allclose(normalised_rank([2.0, 2.0, 2.0]), [0.5, 0.5, 0.5])
    np.testing.assert_allclose(normalised_rank([-np.inf, 0.0, np.inf]), [0.0, 0.5, 1.0])
