"""Tests of jampy.physics.modes: eigensolvers, mode classification, critical mode."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg
from _spring_network import random_spring_network, rank_one_shift, triangular_lattice

from jampy.physics.controllability import average_controllability, vibrality
from jampy.physics.modes import (
    TranslationModeWarning,
    UnstableModeWarning,
    classify_modes,
    count_below,
    lowest_nontrivial,
    lowest_nontrivial_indices,
    lowest_nontrivial_values,
    normal_modes,
    participation,
    spectral_scale,
    translation_vectors,
)

# Backward-stable symmetric eigensolvers: eigenvalue errors and residuals are
# O(p(M) eps ||D||); for M <= 120 and the ~1e-15 ||D|| errors seen in practice,
# 1e-13 ||D|| is a safe bound that a wrong eigenpair (O(1) error) cannot meet.
EIG_ATOL_REL = 1e-13


@pytest.fixture(scope="module")
def net60():
    D, pos, pairs = random_spring_network(n=60, box=6.5, rc=1.45, seed=4)
    return D


def _check_eigenpairs(D, w, V):
    scale = np.abs(w).max() if len(w) > 0.5 * D.shape[0] else spectral_scale(D)
    assert np.all(np.diff(w) >= 0)
    np.testing.assert_allclose(V.T @ V, np.eye(V.shape[1]), atol=1e-12)
    assert np.max(np.abs(D @ V - V * w)) <= EIG_ATOL_REL * scale


@pytest.mark.parametrize("driver", ["evd", "evr", "ev", "evx"])
def test_dense_drivers(net60, driver):
    w, V = normal_modes(net60, driver=driver)
    assert V.shape == (120, 120)
    _check_eigenpairs(net60, w, V)
    np.testing.assert_allclose(w, np.linalg.eigvalsh(net60), atol=EIG_ATOL_REL * np.abs(w).max())


def test_sparse_input_same_as_dense(net60):
    w1, V1 = normal_modes(net60)
    w2, V2 = normal_modes(scipy.sparse.csr_matrix(net60))
    np.testing.assert_allclose(w2, w1, atol=EIG_ATOL_REL * w1[-1])
    T = np.array([1.0, 30.0])
    np.testing.assert_allclose(average_controllability(w2, V2, T), average_controllability(w1, V1, T), rtol=1e-12)


def _subspace_distance(A, B):
    """Largest sine of the principal angles between span(A) and span(B) (orthonormal columns)."""
    return np.linalg.norm(B - A @ (A.T @ B), 2)


def _k_with_gap(w, lo=8, hi=16):
    """A k in [lo, hi] with a clear gap between eigenvalue k-1 and k."""
    gaps = w[lo:hi + 1] - w[lo - 1:hi]
    return lo + int(np.argmax(gaps))


@pytest.mark.parametrize("method", ["sparse", "subset"])
def test_partial_spectrum_matches_dense(net60, method):
    w, V = normal_modes(net60)
    k = _k_with_gap(w)
    wk, Vk = normal_modes(scipy.sparse.csr_matrix(net60), method=method, k=k)
    assert wk.shape == (k,) and Vk.shape == (120, k)
    _check_eigenpairs(net60, wk, Vk)
    np.testing.assert_allclose(wk, w[:k], atol=1e-12 * w[-1])
    # same invariant subspace (the two translations are degenerate: compare spaces, not vectors)
    gap = w[k] - w[k - 1]
    assert _subspace_distance(V[:, :k], Vk) < 1e-10 * w[-1] / gap
    # classification works on a partial spectrum with an explicit scale
    cls = classify_modes(wk, Vk, scale=spectral_scale(net60))
    assert np.count_nonzero(cls.trivial & cls.zero) == 2 and not cls.unstable.any()


def test_subset_by_index(net60):
    w, V = normal_modes(net60)
    ws, Vs = normal_modes(net60, method="subset", subset_by_index=(5, 9))
    np.testing.assert_allclose(ws, w[5:10], atol=1e-13 * w[-1])
    assert _subspace_distance(V[:, 5:10], Vs) < 1e-9


def test_argument_errors(net60):
    with pytest.raises(ValueError):
        normal_modes(net60, method="sparse")
    with pytest.raises(ValueError):
        normal_modes(net60, method="dense", k=3)
    with pytest.raises(ValueError):
        normal_modes(net60, method="nope")
    A = net60.copy()
    A[0, 3] += 1e-6
    with pytest.raises(ValueError, match="symmetric"):
        normal_modes(A)


# ---------------------------------------------------------------------------
# classification
# ---------------------------------------------------------------------------


def test_classify_stable_network_no_warnings(net60):
    w, V = normal_modes(net60)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cls = classify_modes(w, V)
    assert np.count_nonzero(cls.trivial) == 2
    assert np.all(cls.zero == cls.trivial)
    assert not cls.unstable.any()
    np.testing.assert_allclose(cls.translation_weight[cls.trivial], 1.0, atol=1e-12)
    np.testing.assert_allclose(cls.translation_weight.sum(), 2.0, atol=1e-12)
    # the translation subspace is exactly the span of the uniform translations
    t = translation_vectors(60)
    assert _subspace_distance(t, V[:, cls.trivial]) < 1e-12


def test_classify_translations_by_content_not_order(net60):
    """Translations sorted anywhere, rotated within their eigenspace: still found."""
    w, V = normal_modes(net60)
    cls0 = classify_modes(w, V)
    tr = cls0.trivial_indices
    V2 = V.copy()
    c, s = np.cos(0.7), np.sin(0.7)
    V2[:, tr] = V[:, tr] @ np.array([[c, -s], [s, c]])
    perm = np.random.default_rng(0).permutation(len(w))
    cls = classify_modes(w[perm], V2[:, perm])
    assert set(perm[cls.trivial_indices]) == set(tr)
    # an eigenvalue list where a physical mode has smaller |omega^2| than the
    # translations' round-off: content decides, |omega^2| would pick wrongly
    w3 = w.copy()
    w3[tr] = [3e-15, -4e-15]
    w3[5] = 1e-16  # pretend
    cls3 = classify_modes(w3, V, warn=False)
    assert set(cls3.trivial_indices) == set(tr)
    assert set(classify_modes(w3, None, warn=False).trivial_indices) != set(tr)


def test_classify_negative_mode_flagged_not_hidden():
    D0, _, _ = random_spring_network(n=12, seed=2)
    D, e = rank_one_shift(D0, -2e-6)
    for method, kw in (("dense", {}), ("sparse", {"k": 6}), ("subset", {"k": 6})):
        w, V = normal_modes(scipy.sparse.csr_matrix(D), method=method, **kw)
        np.testing.assert_allclose(w[0], -2e-6, rtol=1e-8)  # returned as is
        with pytest.warns(UnstableModeWarning, match="past an instability"):
            cls = classify_modes(w, V, scale=spectral_scale(D))
        assert cls.n_unstable == 1 and cls.unstable[0] and not cls.trivial[0]
        assert set(cls.trivial_indices) == {1, 2}
        j, w_c, e_c = lowest_nontrivial(w, V, warn=False)
        assert j == 0 and w_c == w[0] and abs(abs(e_c @ e) - 1) < 1e-10


def test_count_below_is_the_inertia():
    """count_below against the dense eigenvalues: shifts between, below and above the eigenvalues of
    stable and unstable dynamical matrices (zero modes included)."""
    D0, _, _ = random_spring_network(n=60, box=6.5, rc=1.45, seed=4)
    for target in (3e-4, -2e-6, -0.3):
        D, _ = rank_one_shift(D0, target)
        w = np.linalg.eigvalsh(D)
        # shifts at least 1e-9 ||D|| from every eigenvalue (inside a round-off pair, such as the two
        # translations, the count is round-off itself)
        mids = ((w[:-1] + w[1:]) / 2)[np.diff(w) > 2e-9 * spectral_scale(D)]
        shifts = [w[0] - 1.0, -1e-6 * spectral_scale(D), *mids[:: len(mids) // 9], w[-1] + 1.0]
        for s in shifts:
            assert count_below(scipy.sparse.csr_matrix(D), s) == np.count_nonzero(w < s), (target, s)


def test_sparse_finds_a_strongly_negative_mode(net60):
    """A frame past an instability whose negative eigenvalue lies further below the default shift
    than the k lowest positive ones above it: the k modes nearest the shift leave it out, and
    method='sparse' must still return the k lowest (as the dense spectrum has them)."""
    w0 = np.linalg.eigvalsh(net60)
    k = 4
    target = -3 * w0[k + 2]  # further from sigma ~ 0 than the k + 2 lowest positive eigenvalues
    D, e = rank_one_shift(net60, target)
    w, V = normal_modes(D)
    ws, Vs = normal_modes(scipy.sparse.csr_matrix(D), method="sparse", k=k)
    np.testing.assert_allclose(ws, w[:k], atol=EIG_ATOL_REL * np.abs(w).max())
    assert abs(abs(Vs[:, 0] @ e) - 1) < 1e-10
    # the case really is one that the nearest-to-sigma modes miss
    near, _ = scipy.sparse.linalg.eigsh(scipy.sparse.csc_matrix(D), k=k, sigma=-1e-6 * spectral_scale(D))
    assert near.min() > target / 2


def test_roundoff_negative_translations_not_flagged(net60):
    w, V = normal_modes(net60)
    w = w.copy()
    w[classify_modes(w, V).trivial] = [-5e-15, -1e-15]  # typical round-off of either sign
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cls = classify_modes(w, V)
    assert not cls.unstable.any() and np.count_nonzero(cls.trivial) == 2


def test_critical_mode_is_not_a_zero_mode():
    D0, _, _ = random_spring_network(n=12, seed=1)
    D, e = rank_one_shift(D0, 1e-8)
    w, V = normal_modes(D)
    cls = classify_modes(w, V)
    j, w_c, e_c = lowest_nontrivial(w, V)
    assert j == 2 and abs(w_c - 1e-8) < 1e-13
    assert not cls.zero[j] and not cls.trivial[j]
    p = participation(e_c)[:, 0]
    np.testing.assert_allclose(p, participation(e)[:, 0], atol=1e-10)
    # the sparse solver resolves it too
    ws, Vs = normal_modes(scipy.sparse.csr_matrix(D), method="sparse", k=4)
    j2, w_c2, e_c2 = lowest_nontrivial(ws, Vs, scale=spectral_scale(D))
    assert abs(w_c2 - 1e-8) < 1e-13 and abs(abs(e_c2 @ e) - 1) < 1e-10


def test_extra_zero_modes_warn():
    """A rattler left in D: 4 zero modes, translations mixed with its modes."""
    D0, _, _ = random_spring_network(n=12, seed=0)
    D = np.zeros((26, 26))
    D[:24, :24] = D0  # particle 12 has no interactions at all
    w, V = normal_modes(D)
    zero = np.flatnonzero(np.abs(w) < 1e-12)
    assert len(zero) == 4
    Q, _ = np.linalg.qr(np.random.default_rng(1).standard_normal((4, 4)))
    V[:, zero] = V[:, zero] @ Q  # any basis of the null space is a valid answer
    with pytest.warns(TranslationModeWarning, match="spread over more than 2"):
        cls = classify_modes(w, V)
    assert np.count_nonzero(cls.extra_zero) == 2
    with pytest.warns(RuntimeWarning):
        vibrality(w, V)


def test_participation_sum_rules(net60):
    w, V = normal_modes(net60)
    P = participation(V)
    assert P.shape == (60, 120)
    np.testing.assert_allclose(P.sum(axis=1), 2.0, rtol=1e-13)  # 2 dofs per particle
    np.testing.assert_allclose(P.sum(axis=0), 1.0, rtol=1e-13)  # unit eigenvectors
    np.testing.assert_allclose(participation(V, "x") + participation(V, "y"), P, rtol=1e-14)
    np.testing.assert_allclose(participation(V, "x").sum(axis=1), 1.0, rtol=1e-13)
    with pytest.raises(ValueError):
        participation(V, "z")


def test_triangular_lattice_spectrum_known():
    """Perfect triangular lattice: omega^2 at the zone-boundary M point is 2, 3... (exact checks)."""
    D, _, _ = triangular_lattice(4, 4)
    w, V = normal_modes(D)
    # k = 0: two translations; maximal eigenvalue of unit-spring triangular lattice is 6 (q at M)
    assert abs(w[0]) < 1e-14 and abs(w[1]) < 1e-14
    np.testing.assert_allclose(w[-1], 6.0, rtol=1e-14)
    np.testing.assert_allclose(np.trace(D), w.sum(), rtol=1e-14)
    np.testing.assert_allclose(np.trace(D), 2 * 16 * 3.0, rtol=1e-14)  # 6 bonds, tr(n n^T)=1, 1/2 each


def test_lowest_nontrivial_indices_skip_translations_in_any_order(net60):
    """The k lowest physical modes: translations left out by content, ascending, padded when short."""
    w, V = normal_modes(net60)
    tr = set(classify_modes(w, V).trivial_indices)
    perm = np.random.default_rng(3).permutation(len(w))
    idx = lowest_nontrivial_indices(w[perm], V[:, perm], 5)
    assert not set(perm[idx]) & tr
    np.testing.assert_array_equal(w[perm][idx], np.sort(w[[k for k in range(len(w)) if k not in tr]])[:5])
    vals = lowest_nontrivial_values(w[perm], V[:, perm], len(w))  # more than the physical modes
    assert np.isnan(vals[-2:]).all() and np.isfinite(vals[:-2]).all() and np.all(np.diff(vals[:-2]) >= 0)
