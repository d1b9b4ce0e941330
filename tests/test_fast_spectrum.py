"""Tests of jampy.physics.fast_spectrum against the dense path and mpmath.

The algebra of the fast path (exact low modes, polynomial on the rest, control variates of the
probing error) is tested where the probing is exact: with a colouring distance at least the
diameter of the contact graph every particle has its own colour, so the fast result must equal
the dense one up to the Chebyshev truncation. The probing itself is tested on its exact range
(polynomial degrees up to the distance) and the colouring against breadth-first distances.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import mpmath
import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.csgraph

from jampy.physics import controllability as ctl
from jampy.physics import fast_spectrum as fs
from jampy.physics import modes
from jampy.physics.hessian import dynamical_matrix
from jampy.physics.rattlers import find_rattlers
from jampy.pipeline.frame import analyse_frame
from tests._spring_network import pair_hessian, triangular_lattice

T = np.array([1.0, 2.0, 5.0, 10.0, 30.0, 100.0])

#: Relative error of c_i(T) and v_i of the fast path against the dense one where the probing is
#: exact: the Chebyshev tail is cut at CHEBYSHEV_TOL (1e-10) of max|alpha| = T + T^3/3 (3.3e5 at
#: T = 100), an absolute 3e-5 on c_i >= T ~ 1e2 (3e-7 relative), plus the low modes' residuals
#: (~1e-12); 1e-6 leaves a factor 3 and fails for any wrong term (the smallest is ~1e-3 relative).
C_REL_TOL = 1e-6

#: Vibrality: no truncation (exact sparse pinned inverse), LU round-off ~1e-13 relative.
V_REL_TOL = 1e-9

#: Chebyshev coefficients against mpmath: the interpolant's aliasing error (below the tail past
#: the node count, ~1e-16 of max|f| here) plus the DCT's round-off (~n u max|f| = 1e-13 at
#: n = 512 nodes); 1e-11 of max|f| leaves two decades.
COEF_TOL = 1e-11


def _full_distance(D):
    """A colouring distance at which every particle has its own colour (the graph's diameter)."""
    A = fs.particle_graph(D)
    dist = scipy.sparse.csgraph.shortest_path(A, unweighted=True)
    return int(np.max(dist[np.isfinite(dist)])) + 1


def _dense(D):
    w, V = modes.normal_modes(D)
    return ctl.vibrality(w, V, warn=False), ctl.average_controllability(w, V, T, warn=False), w


def _assert_matches_dense(D, k_low, ranks=True, **kw):
    v_ref, c_ref, w = _dense(D)
    r = fs.fast_predictors(scipy.sparse.csr_matrix(D), T, k_low=k_low, distance=_full_distance(D), **kw)
    np.testing.assert_allclose(r.vibrality, v_ref, rtol=V_REL_TOL)
    np.testing.assert_allclose(r.c, c_ref, rtol=C_REL_TOL)
    if ranks:  # with the project's rank function: identical (no two c_i within 1e-6 of each other there)
        assert np.array_equal(ctl.normalised_rank(r.c), ctl.normalised_rank(c_ref))
    # exact probing: both distances agree, the estimate is zero, both estimators are exact
    assert r.rank_error == 0.0
    for key in ("c_u", "c_s"):
        np.testing.assert_allclose(r.info[key], c_ref, rtol=C_REL_TOL)
    return r, w


# --------------------------------------------------------------------------- Chebyshev


def _alpha_mp(lam, T):
    """alpha(omega^2 = lam, T) in mpmath (the analytic continuation for lam < 0)."""
    lam, T = mpmath.mpf(lam), mpmath.mpf(T)
    if lam == 0:
        return T + T**3 / 3
    x = 2 * T * mpmath.sqrt(lam)  # imaginary for lam < 0: sin(x)/x, (x - sin x)/x^3 stay real
    return mpmath.re(T / 2 * (1 + mpmath.sin(x) / x) + 2 * T**3 * (x - mpmath.sin(x)) / x**3)


@pytest.mark.parametrize("Tv", [1.0, 30.0])
def test_chebyshev_coefficients_against_mpmath(Tv):
    """c_j = (2/pi) int_0^pi f(cos theta) cos(j theta) d theta (half for j = 0), by mpmath quadrature."""
    a, b = -1e-4, 4.0
    coef = fs.chebyshev_coefficients(lambda lam: ctl.alpha(lam, Tv), a, b, 512)
    mpmath.mp.dps = 30
    fmax = float(_alpha_mp(0, Tv))
    for j in (0, 1, 7, 60):
        def integrand(th, j=j):
            lam = (a + b) / 2 + (b - a) / 2 * mpmath.cos(th)
            return _alpha_mp(lam, Tv) * mpmath.cos(j * th)

        ref = 2 / mpmath.pi * mpmath.quad(integrand, mpmath.linspace(0, mpmath.pi, 41))
        if j == 0:
            ref /= 2
        assert abs(coef[j] - float(ref)) <= COEF_TOL * fmax, (j, coef[j], float(ref))


def test_chebyshev_degree_bounds_the_error():
    """The chosen degree's polynomial is within tol * max|f| of alpha everywhere on the interval."""
    a, b = -1e-4, 4.0
    lam = np.linspace(a, b, 20001)
    for Tv in (1.0, 10.0, 100.0):
        coef = fs.chebyshev_coefficients(lambda x: ctl.alpha(x, Tv), a, b, 2048)
        n = fs.chebyshev_degree(coef, 1e-10)
        p = fs._cheb_eval(coef[: n + 1], lam, a, b)
        f = ctl.alpha(lam, Tv)
        assert np.max(np.abs(p - f)) <= 1e-10 * np.abs(f).max()
        # and the degree is not wastefully high: one fewer decade of tolerance drops terms
        assert fs.chebyshev_degree(coef, 1e-6) < n


# --------------------------------------------------------------------------- probing


def test_colouring_separates_by_distance(packing_n128):
    p = packing_n128
    D = dynamical_matrix(p.positions, p.diameters, p.box)
    A = fs.particle_graph(D)
    dist = scipy.sparse.csgraph.shortest_path(A, unweighted=True)
    for d in (1, 2, 3):
        col = fs.colouring(A, d)
        same = col[:, None] == col[None, :]
        np.fill_diagonal(same, False)
        assert dist[same].min() > d
        # at most (max number of particles within distance d) colours
        assert col.max() + 1 <= int((dist <= d).sum(axis=1).max())


def test_probe_moments_exact_up_to_the_distance(packing_n128):
    """T_j(D^) couples only particles within j contacts: probing is exact for j <= distance, not beyond."""
    p = packing_n128
    D = dynamical_matrix(p.positions, p.diameters, p.box)
    a, b = -1e-3, modes.spectral_scale(D)
    d = 2
    pr = fs.Probes(fs.colouring(fs.particle_graph(D), d))
    mu = fs.probe_moments(D, pr, a, b, 6)
    Dh = (2 * D.toarray() - (a + b) * np.eye(D.shape[0])) / (b - a)
    t0, t1 = np.eye(D.shape[0]), Dh
    exact = [np.diag(t0), np.diag(t1)]
    for _ in range(5):
        t0, t1 = t1, 2 * Dh @ t1 - t0
        exact.append(np.diag(t1))
    exact = np.array(exact)
    np.testing.assert_allclose(mu[: d + 1], exact[: d + 1], atol=1e-12)
    assert np.max(np.abs(mu[d + 2:] - exact[d + 2:])) > 1e-6  # the test can fail: beyond d it is not exact


def test_low_rank_probe_error():
    """Probes.low_rank is E(v v^T) = Pi(v v^T) - diag(v v^T), checked against the explicit matrix."""
    rng = np.random.default_rng(3)
    col = rng.integers(0, 4, size=20)
    pr = fs.Probes(col)
    V = rng.standard_normal((40, 3))
    Z = pr.matrix()
    for k in range(3):
        X = np.outer(V[:, k], V[:, k])
        np.testing.assert_allclose(pr.low_rank(V)[:, k], pr.gather(X @ Z) - np.diag(X), atol=1e-13)


# --------------------------------------------------------------------------- hard cases vs dense


def test_packing_matches_dense(packing_n128):
    p = packing_n128
    rat = find_rattlers(p.positions, p.diameters, p.box)
    D = dynamical_matrix(p.positions, p.diameters, p.box, keep=~rat)
    _assert_matches_dense(D, k_low=20)


def test_rattlers_through_analyse_frame(packing_n128_lowp):
    """A low-pressure packing with rattlers: analyse_frame(spectrum="fast") removes them as the dense path
    does, and with exact probing returns the dense values (NaN on the rattlers)."""
    p = packing_n128_lowp
    rat = find_rattlers(p.positions, p.diameters, p.box)
    assert rat.any()
    D = dynamical_matrix(p.positions, p.diameters, p.box, keep=~rat)
    dense = analyse_frame(p.positions, p.diameters, p.box, T)
    fast = analyse_frame(p.positions, p.diameters, p.box, T, spectrum="fast",
                         fast={"k_low": 20, "distance": _full_distance(D), "rank_tol": 0.005})
    assert fast.spectrum == "fast" and fast.spectrum_error == 0.0 and dense.spectrum == "dense"
    assert np.array_equal(np.isnan(fast.c[:, 0]), rat) and np.array_equal(np.isnan(fast.vibrality), rat)
    np.testing.assert_allclose(fast.c[~rat], dense.c[~rat], rtol=C_REL_TOL)
    np.testing.assert_allclose(fast.vibrality[~rat], dense.vibrality[~rat], rtol=V_REL_TOL)


def test_fallback_to_dense(packing_n128):
    """A fast frame whose estimate exceeds rank_tol is redone dense, and says so."""
    p = packing_n128
    dense = analyse_frame(p.positions, p.diameters, p.box, T)
    fb = analyse_frame(p.positions, p.diameters, p.box, T, spectrum="fast",
                       fast={"k_low": 20, "distance": 2, "rank_tol": 1e-12})
    assert fb.spectrum == "fast->dense" and fb.spectrum_error > 1e-12
    np.testing.assert_array_equal(fb.c, dense.c)
    assert fb.omega2.size == dense.omega2.size
    with pytest.raises(ValueError, match="analysis.spectrum"):
        analyse_frame(p.positions, p.diameters, p.box, T, spectrum="fastest")


def _unstable(D, pair, beta):
    """D minus beta times one contact's stiffness block: translation invariant and as sparse as D;
    large enough beta makes an eigenvalue negative (a frame past an instability)."""
    D = D.tolil(copy=True)
    i, j = pair
    K = -D[2 * i: 2 * i + 2, 2 * j: 2 * j + 2].toarray()
    for (r, c, s) in ((i, i, 1), (j, j, 1), (i, j, -1), (j, i, -1)):
        D[2 * r: 2 * r + 2, 2 * c: 2 * c + 2] = D[2 * r: 2 * r + 2, 2 * c: 2 * c + 2].toarray() - beta * s * K
    D = D.tocsr()
    return ((D + D.T) * 0.5).tocsr()


def test_unstable_frame_matches_dense(packing_n128):
    p = packing_n128
    D = dynamical_matrix(p.positions, p.diameters, p.box)
    A = fs.particle_graph(D).tocoo()
    pair = (A.row[0], A.col[0])
    Du = _unstable(D, pair, 3.0)
    w = np.linalg.eigvalsh(Du.toarray())
    assert w[0] < -1e-4  # genuinely unstable
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", modes.UnstableModeWarning)
        r, wd = _assert_matches_dense(Du, k_low=20)
    assert r.info["n_unstable"] >= 1 and r.omega2[0] < 0


def test_near_degenerate_low_modes():
    """A triangular lattice (exact degeneracies) with stiffnesses perturbed by 1e-9: clusters of
    eigenvalues 1e-9 apart, and k_low cutting through one of them."""
    D0, pos, pairs = triangular_lattice(8, 8)
    rng = np.random.default_rng(5)
    L = np.array([8.0, 8.0 * np.sqrt(3) / 2])
    k = 1.0 + 1e-9 * rng.standard_normal(len(pairs))
    D = pair_hessian(pos, pairs, L, np.zeros(len(pairs)), k)
    w = np.linalg.eigvalsh(D)
    gaps = np.diff(w[2:40])
    assert np.min(gaps) < 1e-7 * w[-1]  # near-degenerate
    # a cut inside a cluster: mode k_low - 1 and k_low are near-degenerate
    k_low = 2 + int(np.argmin(gaps)) + 1
    # every site alike up to 1e-9: the ranks are those of round-off, so only the values are compared
    _assert_matches_dense(scipy.sparse.csr_matrix(D), k_low=k_low, ranks=False)


def test_single_contact_chain():
    """A ring of disks under tension, each held by a single contact on either side (one contact per link):
    a one-dimensional contact graph, doubly degenerate travelling-wave modes, transverse stiffness
    from the tension alone."""
    n = 64
    pos = np.stack([np.arange(n) * 1.0, np.zeros(n)], axis=1)
    pairs = np.stack([np.arange(n), (np.arange(n) + 1) % n], axis=1)
    L = (float(n), 50.0)
    D = pair_hessian(pos, pairs, L, 0.05 * np.ones(n), np.ones(n))  # tension U' = 0.05
    w = np.linalg.eigvalsh(D)
    assert np.sum(np.abs(w) < 1e-10) == 2
    _assert_matches_dense(scipy.sparse.csr_matrix(D), k_low=12, ranks=False)  # all sites alike


def test_estimate_flags_a_short_distance(packing_n128):
    """At a colouring distance far below the graph diameter the estimate is positive and, over T, of the
    size of the true rank error (it is the difference to the next shorter distance)."""
    p = packing_n128
    D = dynamical_matrix(p.positions, p.diameters, p.box)
    v_ref, c_ref, _ = _dense(D)
    r = fs.fast_predictors(D, T, k_low=20, distance=2)
    true = np.abs(ctl.normalised_rank(r.c) - ctl.normalised_rank(c_ref)).max(axis=0)
    assert r.rank_error > 0 and np.isfinite(r.rank_error_T).all()
    assert true.max() > 0
    np.testing.assert_allclose(r.vibrality, v_ref, rtol=V_REL_TOL)


def test_pinv_diagonal_forward(packing_n128_sheared):
    """The forward-solve diag(D^+) against the sum rule's sparse and dense pinned inverses."""
    from jampy.physics.sum_rules import pinv_diagonal

    p = packing_n128_sheared
    rat = find_rattlers(p.positions, p.diameters, p.box)
    D = dynamical_matrix(p.positions, p.diameters, p.box, keep=~rat)
    ref = pinv_diagonal(D, method="dense")
    for block in (7, 256):  # blocks that do and do not divide M - 2
        np.testing.assert_allclose(fs.pinv_diagonal_forward(D, block=block), ref, rtol=V_REL_TOL)
    np.testing.assert_allclose(fs.pinv_diagonal_forward(D, pin=5), ref, rtol=V_REL_TOL)


def test_config_selects_the_fast_path(packing_n128):
    """analysis.spectrum / analysis.fast reach analyse_frame as the per-system analysis passes them, and a
    bad value is refused by the schema with the key's name."""
    import copy
    from pathlib import Path

    from jampy import config as jconfig

    base = jconfig.load(Path(__file__).resolve().parents[1] / "config.yaml")
    assert jconfig.settings(base).analysis.spectrum == "dense"
    cfg = copy.deepcopy(base)
    cfg["analysis"]["spectrum"] = "fast"
    cfg["analysis"]["fast"] = {"k_low": 20, "distance": 30, "rank_tol": 0.005}
    a = jconfig.settings(jconfig.validate(cfg)).analysis
    p = packing_n128
    fa = analyse_frame(p.positions, p.diameters, p.box, T, a.min_contacts, spectrum=a.spectrum, fast=a.fast)
    assert fa.spectrum == "fast" and fa.omega2.size == 20
    bad = copy.deepcopy(base)
    bad["analysis"]["spectrum"] = "quick"
    with pytest.raises(jconfig.ConfigError, match="analysis.spectrum"):
        jconfig.validate(bad)


def test_window_chunk_keeps_the_error_estimate(tmp_path):
    """The frame's estimate is stored next to its results in the window chunk; a format-version-0 chunk (no
    estimate, no version) reads as NaN."""
    from jampy.io import window_chunk
    from jampy.physics import predictors

    n = 4
    vals = {p.name: np.arange(n, dtype=float) for p in predictors.spectral()}
    st = window_chunk.StoredFrame(np.ones(4), np.ones((n, 3)), np.zeros(n, bool), 0, vals, 0.0123)
    path = window_chunk.write(tmp_path / "chunk0.npz", {7: st}, "prov")
    assert window_chunk.read(path)[7].spectrum_error == 0.0123
    with np.load(path) as z:
        old = {k: z[k] for k in z.files if not k.startswith("spectrum_error") and k != "format_version"}
    np.savez(tmp_path / "old.npz", **old)
    assert np.isnan(window_chunk.read(tmp_path / "old.npz")[7].spectrum_error)


def test_window_chunk_keeps_the_path_and_the_estimate_per_T(tmp_path):
    """A fast frame's path and per-T estimate go through the window chunk; a dense frame's keys are those of a
    chunk without them (the layout of the kept chunks), and it reads back as dense with no per-T estimate."""
    from jampy.io import window_chunk
    from jampy.physics import predictors

    n, n_T = 4, 3
    vals = {p.name: np.arange(n, dtype=float) for p in predictors.spectral()}
    err_T = np.array([1e-4, 3e-3, np.nan])
    fast = window_chunk.StoredFrame(np.ones(4), np.ones((n, n_T)), np.zeros(n, bool), 0, vals, 3e-3, "fast", err_T)
    redo = window_chunk.StoredFrame(np.ones(4), np.ones((n, n_T)), np.zeros(n, bool), 0, vals, 0.2, "fast->dense",
                                    np.array([0.2, 0.1, 0.0]))
    dense = window_chunk.StoredFrame(np.ones(4), np.ones((n, n_T)), np.zeros(n, bool), 0, vals)
    path = window_chunk.write(tmp_path / "chunk0.npz", {7: fast, 8: redo, 9: dense}, "prov")
    back = window_chunk.read(path)
    assert back[7].spectrum == "fast" and back[8].spectrum == "fast->dense" and back[9].spectrum == "dense"
    np.testing.assert_array_equal(back[7].spectrum_error_T, err_T)
    np.testing.assert_array_equal(back[8].spectrum_error_T, [0.2, 0.1, 0.0])
    assert back[9].spectrum_error_T is None and np.isnan(back[9].spectrum_error)
    with np.load(path) as z:
        assert not any(k.endswith("_9") and k.startswith("spectrum_") and k != "spectrum_error_9" for k in z.files)


def test_frame_analysis_carries_the_estimate_per_T(packing_n128):
    """analyse_frame(spectrum="fast") returns the fast path's per-T estimate (its maximum the frame's estimate),
    also for a frame redone dense; the window snapshots record it with the path's code for analysis.nc, and only
    with analysis.spectrum: fast."""
    import copy
    from pathlib import Path

    from jampy import config as jconfig
    from jampy.io import analysis_nc
    from jampy.pipeline.system import _Snapshots, stored_frame

    p = packing_n128
    Tn = np.arange(1.0, 101.0)
    ok = analyse_frame(p.positions, p.diameters, p.box, Tn, spectrum="fast",
                       fast={"k_low": 20, "distance": 30, "rank_tol": 0.005})
    redo = analyse_frame(p.positions, p.diameters, p.box, Tn, spectrum="fast",
                         fast={"k_low": 20, "distance": 2, "rank_tol": 1e-12})
    dense = analyse_frame(p.positions, p.diameters, p.box, Tn)
    assert ok.spectrum == "fast" and np.array_equal(ok.spectrum_error_T, np.zeros(Tn.size))
    assert redo.spectrum == "fast->dense" and redo.spectrum_error_T.shape == Tn.shape
    assert np.nanmax(redo.spectrum_error_T) == redo.spectrum_error > 0
    assert dense.spectrum_error_T is None
    base = jconfig.load(Path(__file__).resolve().parents[1] / "config.yaml")
    cfg = copy.deepcopy(base)
    cfg["analysis"]["spectrum"] = "fast"
    a_fast = jconfig.settings(jconfig.validate(cfg)).analysis
    a_dense = jconfig.settings(base).analysis
    n = len(p.diameters)
    acc = _Snapshots.empty(3, n, a_fast, Tn)
    rearr = np.array([[0, 1, 2, 3, 4], [5, 6, 7, 8, 9]])
    positives = np.zeros(n, bool)
    positives[:5] = True
    for s, fa in enumerate((dense, ok, redo)):
        acc.record(s, stored_frame(fa, n, a_fast), rearr, positives, a_fast)
    out = acc.spectrum(a_fast)
    codes = analysis_nc.SPECTRUM_CODES
    np.testing.assert_array_equal(out["snapshot_spectrum"], [codes["dense"], codes["fast"], codes["fast->dense"]])
    assert np.isnan(out["snapshot_spectrum_error"][0]).all()
    np.testing.assert_array_equal(out["snapshot_spectrum_error"][1:], [ok.spectrum_error_T, redo.spectrum_error_T])
    assert set(out) == set(analysis_nc.EVENT_FAST) and acc.spectrum(a_dense) == {}


def test_analysis_nc_keeps_the_spectrum_variables(tmp_path):
    """analysis.nc written with the snapshot_spectrum* variables gives them back; without them (dense) it reads as
    before, without those keys."""
    from jampy.io import analysis_nc

    src = sorted(Path(__file__).resolve().parents[1].glob("reproduction/seed*[0-9].nc"))
    src = next(q for q in src if analysis_nc.read_attrs(q)["status"] == "ok")
    f = analysis_nc.read(src)
    summary = {**f["attrs"], "n_atoms": int(f["attrs"]["n_atoms"])}
    ns, n_T = np.shape(f["event"]["rank_c"])[2:]
    err = np.where(np.arange(ns)[:, None] == 0, np.nan, np.linspace(0, 0.01, ns * n_T).reshape(ns, n_T))
    path = np.zeros(ns, dtype=np.int8)
    path[1:] = 1
    path[-1] = 2
    event = {**f["event"], "snapshot_spectrum": path, "snapshot_spectrum_error": err}
    prov = f["attrs"]
    analysis_nc.write(tmp_path / "fast.nc", summary=summary, series=f["series"], event=event, provenance=prov)
    g = analysis_nc.read(tmp_path / "fast.nc")
    np.testing.assert_array_equal(g["event"]["snapshot_spectrum"], path)
    np.testing.assert_array_equal(g["event"]["snapshot_spectrum_error"], err)
    analysis_nc.write(tmp_path / "dense.nc", summary=summary, series=f["series"], event=f["event"], provenance=prov)
    h = analysis_nc.read(tmp_path / "dense.nc")
    assert not set(analysis_nc.EVENT_FAST) & set(h["event"])
    np.testing.assert_array_equal(h["event"]["rank_v"], f["event"]["rank_v"])
    doc = (Path(__file__).resolve().parents[1] / "docs/reference/outputs.md").read_text()
    assert all(f"`{name}`" in doc for name in analysis_nc.EVENT_FAST)


def test_split_estimator_matches_dense(packing_n128):
    """The split estimator (U at a longer distance for the short horizons) on the hard cases where probing is
    exact: a packing and an unstable frame give the dense values, UL kept where it applies; one of its two
    options alone is refused."""
    p = packing_n128
    D = dynamical_matrix(p.positions, p.diameters, p.box)
    full = _full_distance(D)
    r, _ = _assert_matches_dense(D, k_low=20, u_distance=full, u_horizon=5.0)
    assert set(r.info["estimator"][T <= 5.0]) <= {"U", "UL", "S", "SR"} and r.info["n_colours_ul"] > 0
    A = fs.particle_graph(D).tocoo()
    Du = _unstable(D, (A.row[0], A.col[0]), 3.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", modes.UnstableModeWarning)
        ru, _ = _assert_matches_dense(Du, k_low=20, u_distance=full, u_horizon=5.0)
    assert ru.info["n_unstable"] >= 1
    # a short U distance: UL (longer distance) is chosen over U at the short horizons where its estimate is smaller
    v_ref, c_ref, _ = _dense(D)
    short = fs.fast_predictors(D, T, k_low=20, distance=2, u_distance=full, u_horizon=5.0)
    iu = T <= 5.0
    assert (short.info["estimator"][iu] == "UL").all()
    np.testing.assert_allclose(short.c[:, iu], c_ref[:, iu], rtol=C_REL_TOL)
    with pytest.raises(ValueError, match="u_horizon"):
        fs.fast_predictors(D, T, k_low=20, distance=2, u_distance=full)
    # without the check there is no estimate: NaN (so that analyse_frame would redo such a frame dense), never 0
    nc = fs.fast_predictors(D, T, k_low=20, distance=2, u_distance=full, u_horizon=5.0, check=False)
    assert np.isnan(nc.rank_error) and np.isnan(nc.rank_error_T).all()
    assert (nc.info["estimator"][iu] == "UL").all() and (nc.info["estimator"][~iu] == "S").all()


def test_config_selects_the_split_estimator(packing_n128):
    """analysis.fast.u_distance / u_horizon reach fast_predictors through analyse_frame: with an exact long
    distance the short horizons are the dense values although the base distance is short; the schema
    accepts the keys and refuses a negative distance with the key's name."""
    import copy

    from jampy import config as jconfig

    p = packing_n128
    D = dynamical_matrix(p.positions, p.diameters, p.box)
    full = _full_distance(D)
    dense = analyse_frame(p.positions, p.diameters, p.box, T)
    base = jconfig.load(Path(__file__).resolve().parents[1] / "config.yaml")
    cfg = copy.deepcopy(base)
    cfg["analysis"]["spectrum"] = "fast"
    cfg["analysis"]["fast"] = {"k_low": 20, "distance": 2, "rank_tol": 1.0, "u_distance": full, "u_horizon": 5.0}
    a = jconfig.settings(jconfig.validate(cfg)).analysis
    fa = analyse_frame(p.positions, p.diameters, p.box, T, a.min_contacts, spectrum=a.spectrum, fast=a.fast)
    iu = T <= 5.0
    assert fa.spectrum == "fast"
    np.testing.assert_allclose(fa.c[:, iu], dense.c[:, iu], rtol=C_REL_TOL)
    plain = analyse_frame(p.positions, p.diameters, p.box, T, spectrum="fast",
                          fast={"k_low": 20, "distance": 2, "rank_tol": 1.0})
    assert np.max(np.abs(plain.c[:, iu] / dense.c[:, iu] - 1)) > 100 * C_REL_TOL  # the short distance alone is not
    bad = copy.deepcopy(cfg)
    bad["analysis"]["fast"]["u_distance"] = -1
    with pytest.raises(jconfig.ConfigError, match="u_distance"):
        jconfig.validate(bad)
