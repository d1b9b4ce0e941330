"""League table of predictors: each predictor against an independent oracle, the scores against
brute force and scikit-learn, the softness on a case with a known answer, and the tiny run."""

from __future__ import annotations

import numpy as np
import pytest
from _lammps import periodic_2d, quiet_lammps

from jampy import vocabulary
from jampy.geometry.box import Box
from jampy.io import analysis_nc, league_nc
from jampy.physics import hessian, modes, predictors
from jampy.physics.structure import CUT_WIDTHS, radial_structure_functions, species_of
from jampy.pipeline import league, scores
from jampy.vocabulary import METRICS

#: sums of O(N) terms of size ~1 in double precision
SUM_RTOL = 1e-12
#: per-atom agreement with LAMMPS (the same double-precision formula, different summation order)
LAMMPS_RTOL = 1e-9
#: Voronoi vertices come from Qhull in double precision
VORONOI_RTOL = 1e-9


def overlapping_packing(n=40, phi=0.92, gamma=0.02, seed=3):
    rng = np.random.default_rng(seed)
    d = np.r_[np.full(n // 2, 1.0), np.full(n - n // 2, 1.4)]
    L = np.sqrt(np.sum(np.pi * d**2 / 4) / phi)
    box = Box(L, 1.1 * L, gamma * 1.1 * L)
    x = box.wrap(rng.random((n, 2)) * [L, 1.1 * L])
    return x, d, box


def _min_image_all(x, box):
    dr = x[:, None, :] - x[None, :, :]
    return box.minimum_image(dr)


# --------------------------------------------------------------------------- predictors


def test_local_energy_and_stress_sum_to_global():
    x, d, box = overlapping_packing()
    e = predictors.local_energy(x, d, box)
    assert np.sum(e) == pytest.approx(hessian.energy(x, d, box), rel=SUM_RTOL)
    st = predictors.local_stress(x, d, box)
    g = hessian.virial_stress(x, d, box)
    assert np.sum(st["pressure"]) / box.area == pytest.approx(g["pressure"], rel=SUM_RTOL)
    assert np.sum(st["shear_stress"]) / box.area == pytest.approx(g["sigma_xy"], rel=1e-10, abs=1e-14)
    # one shared pair search gives the same values
    from jampy.geometry.neighbors import contacts

    pairs = contacts(x, d, box)
    np.testing.assert_array_equal(predictors.local_energy(x, d, box, pairs=pairs), e)
    np.testing.assert_array_equal(predictors.local_stress(x, d, box, pairs=pairs)["pressure"], st["pressure"])
    np.testing.assert_array_equal(predictors.contact_number(x, d, box, pairs=pairs),
                                  predictors.contact_number(x, d, box))


def test_local_energy_two_disks_analytic():
    box = Box(10.0, 10.0)
    x = np.array([[1.0, 1.0], [1.9, 1.0]])
    d = np.array([1.0, 1.0])
    e = predictors.local_energy(x, d, box)
    np.testing.assert_allclose(e, 0.5 * (1 - 0.9) ** 2.5, rtol=SUM_RTOL)
    st = predictors.local_stress(x, d, box)
    f = 2.5 * (1 - 0.9) ** 1.5  # |U'(r)| with s = 1
    np.testing.assert_allclose(st["pressure"], 0.5 * 0.5 * 0.9 * f, rtol=SUM_RTOL)  # tr(W_i)/2, W split in 2
    np.testing.assert_allclose(st["shear_stress"], 0.0, atol=1e-15)  # the pair lies along x


def test_contact_number_brute_force():
    x, d, box = overlapping_packing(seed=5)
    dr = _min_image_all(x, box)
    r = np.linalg.norm(dr, axis=-1)
    s = 0.5 * (d[:, None] + d[None, :])
    z = ((r < s) & ~np.eye(len(x), dtype=bool)).sum(axis=1)
    np.testing.assert_array_equal(predictors.contact_number(x, d, box), z)


def test_voronoi_areas_tile_the_sheared_box():
    x, d, box = overlapping_packing(n=60, gamma=0.07, seed=11)
    a = predictors.voronoi_areas(x, box)
    assert np.isfinite(a).all() and (a > 0).all()
    assert a.sum() == pytest.approx(box.area, rel=VORONOI_RTOL)
    fa = predictors.free_area(x, d, box)
    np.testing.assert_allclose(fa, a - np.pi * d**2 / 4, rtol=0, atol=1e-12)


def test_voronoi_margin_equals_the_full_tiling_and_falls_back_when_dilute():
    x, d, box = overlapping_packing(n=200, gamma=0.05, seed=12)
    near = predictors.voronoi_areas(x, box)  # images within VORONOI_MARGIN only
    full = predictors.voronoi_areas(x, box, margin=1e9)  # all eight neighbouring images
    np.testing.assert_allclose(near, full, rtol=VORONOI_RTOL, atol=1e-12)
    # a dilute gas: cells reach past the margin; the area check switches to the full tiling
    rng = np.random.default_rng(3)
    big = Box(60.0, 60.0, 3.0)
    pts = rng.random((12, 2)) * 60.0
    a = predictors.voronoi_areas(pts, big, margin=2.0)
    assert a.sum() == pytest.approx(big.area, rel=VORONOI_RTOL)
    np.testing.assert_allclose(a, predictors.voronoi_areas(pts, big, margin=1e9), rtol=VORONOI_RTOL)


def test_voronoi_triangular_lattice_analytic():
    a0, nx, ny = 1.3, 6, 4  # 6 x 8 lattice rows: ny pairs of rows
    rows = []
    for j in range(2 * ny):
        for i in range(nx):
            rows.append([(i + 0.5 * (j % 2)) * a0, j * a0 * np.sqrt(3) / 2])
    box = Box(nx * a0, 2 * ny * a0 * np.sqrt(3) / 2)
    area = predictors.voronoi_areas(np.array(rows) + 0.01, box)
    np.testing.assert_allclose(area, np.sqrt(3) / 2 * a0**2, rtol=VORONOI_RTOL)


def test_soft_spots_sum_rules(packing_n32):
    pk = packing_n32
    D = hessian.dynamical_matrix(pk.positions, pk.diameters, pk.box)
    w2, V = modes.normal_modes(D)
    n = len(pk.positions)
    kept = np.arange(n)
    p5 = predictors.soft_spot_participation(w2, V, kept, n, 5)
    assert p5.sum() == pytest.approx(5.0, rel=1e-12)
    # all non-trivial modes: completeness minus the two translations (each 1/n per particle)
    p_all = predictors.soft_spot_participation(w2, V, kept, n, 2 * n)
    np.testing.assert_allclose(p_all, 2.0 - 2.0 / n, rtol=1e-10)
    # only the kept particles get values
    p_some = predictors.soft_spot_participation(w2[:], V, kept, n + 3, 5)
    assert np.isnan(p_some[n:]).all()


def test_radial_structure_functions_brute_force():
    x, d, box = overlapping_packing(n=60, seed=2)
    mu = np.arange(0.5, 2.51, 0.25)
    L = 0.15
    G = radial_structure_functions(x, d, box, mu, L)
    sp = species_of(d)
    r = np.linalg.norm(_min_image_all(x, box), axis=-1)
    ref = np.zeros((len(x), 2, len(mu)))
    for i in range(len(x)):
        for j in range(len(x)):
            if i != j and r[i, j] < mu.max() + CUT_WIDTHS * L:  # the documented cut
                ref[i, sp[j]] += np.exp(-((r[i, j] - mu) ** 2) / (2 * L**2))
    np.testing.assert_allclose(G, ref.reshape(len(x), -1), rtol=1e-12, atol=1e-12)


# --------------------------------------------------------------------------- LAMMPS oracle


@pytest.mark.slow
def test_local_energy_and_stress_match_lammps_per_atom():
    """compute pe/atom and stress/atom of LAMMPS (lepton Hertzian pair style) against ours."""
    from lammps import LMP_STYLE_ATOM, LMP_TYPE_ARRAY, LMP_TYPE_VECTOR

    x, d, box = overlapping_packing(n=36, seed=8)
    types = np.searchsorted([1.0, 1.4], d) + 1
    lmp = quiet_lammps()
    try:
        n = len(x)
        periodic_2d(lmp, box, x, types, 2)
        lmp.command("pair_style lepton 1.4")
        for a, sa in enumerate((1.0, 1.4), 1):
            for b, sb in enumerate((1.0, 1.4), 1):
                if b >= a:
                    s = 0.5 * (sa + sb)
                    lmp.command(f'pair_coeff {a} {b} "(1-r/{s!r})^2.5" {s!r}')
        lmp.commands_string("""
            mass * 1.0
            neighbor 0.3 bin
            compute pe all pe/atom
            compute st all stress/atom NULL virial
            thermo_style custom step pe
            run 0
        """)
        ids = np.asarray(lmp.numpy.extract_atom("id")[:n]) - 1
        pe = np.empty(n)
        pe[ids] = lmp.numpy.extract_compute("pe", LMP_STYLE_ATOM, LMP_TYPE_VECTOR)[:n]
        st = np.empty((n, 6))
        st[ids] = lmp.numpy.extract_compute("st", LMP_STYLE_ATOM, LMP_TYPE_ARRAY)[:n]
    finally:
        lmp.close()
    np.testing.assert_allclose(predictors.local_energy(x, d, box), pe, rtol=LAMMPS_RTOL, atol=1e-15)
    ours = predictors.local_stress(x, d, box)
    # LAMMPS stress/atom = -W_i (pressure x volume units); 2D: p_i = -(s_xx + s_yy)/2
    np.testing.assert_allclose(ours["pressure"], -(st[:, 0] + st[:, 1]) / 2, rtol=LAMMPS_RTOL, atol=1e-15)
    np.testing.assert_allclose(ours["shear_stress"], st[:, 3], rtol=LAMMPS_RTOL, atol=1e-15)


# --------------------------------------------------------------------------- scores


def _brute_auc(v, y):
    pos, neg = v[y], v[~y]
    diff = pos[:, None] - neg[None, :]
    return (np.sum(diff > 0) + 0.5 * np.sum(diff == 0)) / diff.size


def test_score_against_brute_force_and_sklearn():
    from sklearn.metrics import roc_auc_score

    rng = np.random.default_rng(7)
    n = 200
    d2 = rng.exponential(size=n)
    rat = np.zeros(n, bool)
    rat[rng.choice(n, 8, replace=False)] = True
    pos = scores.positives_from_d2min(d2, rat, 0.05)
    assert pos.sum() == round(0.05 * (~rat).sum()) and not (pos & rat).any()
    assert set(np.flatnonzero(pos)) == set(np.flatnonzero(~rat)[np.argsort(-d2[~rat])[:pos.sum()]])
    # a noisy predictor with ties (rounded), NaN for the rattlers
    v = np.round(d2 + rng.normal(scale=1.0, size=n), 1)
    v[rat] = np.nan
    rearr = np.vstack([rng.choice(np.flatnonzero(~rat), 5, replace=False), np.argsort(-np.where(rat, -1, d2))[:5]])
    sc = scores.score(v, rearr, pos, 0.05)
    ok = ~rat
    assert sc["auc"] == pytest.approx(_brute_auc(v[ok], pos[ok]), rel=1e-12)
    assert sc["auc"] == pytest.approx(roc_auc_score(pos[ok], v[ok]), rel=1e-12)
    # rank of a particle: fraction of the others it beats (ties one half), as normalised_rank's definition
    vo = v[ok]
    idx = {p: k for k, p in enumerate(np.flatnonzero(ok))}
    for dd, name in enumerate(("critical_mode", "d2min")):
        r = []
        for p in rearr[dd]:
            others = np.delete(vo, idx[p])
            r.append((np.sum(others < v[p]) + 0.5 * np.sum(others == v[p])) / len(others))
        assert sc[f"rank_top1_{name}"] == pytest.approx(r[0], rel=1e-12)
        assert sc[f"rank_topk_{name}"] == pytest.approx(np.mean(r), rel=1e-12)
    k = round(0.05 * ok.sum())
    kth = np.sort(vo)[::-1][k - 1]
    po = pos[ok]
    expect = (po[vo > kth].sum() + (k - (vo > kth).sum()) * po[vo == kth].mean()) / k
    assert sc["precision"] == pytest.approx(expect)


def test_score_perfect_and_random_predictors():
    rng = np.random.default_rng(1)
    n = 400
    d2 = rng.random(n)
    rat = np.zeros(n, bool)
    pos = scores.positives_from_d2min(d2, rat, 0.05)
    rearr = np.vstack([np.argsort(-d2)[:5]] * 2)
    perfect = scores.score(d2, rearr, pos, 0.05)
    assert perfect["auc"] == 1.0 and perfect["precision"] == 1.0 and perfect["rank_top1_d2min"] == 1.0
    worst = scores.score(-d2, rearr, pos, 0.05)
    assert worst["auc"] == 0.0 and worst["precision"] == 0.0 and worst["rank_top1_d2min"] == 0.0
    # a random predictor: AUC within 4 standard errors of 0.5 (Hanley-McNeil SE ~ 0.04 here) for 50 draws
    aucs = [scores.score(rng.random(n), rearr, pos, 0.05)["auc"] for _ in range(50)]
    assert abs(np.mean(aucs) - 0.5) < 4 * 0.04 / np.sqrt(50)
    # several predictors at once = one at a time
    V = rng.random((n, 3))
    many = scores.score(V, rearr, pos, 0.05)
    for c in range(3):
        one = scores.score(V[:, c], rearr, pos, 0.05)
        for m in METRICS:
            assert many[m][c] == pytest.approx(one[m])


# --------------------------------------------------------------------------- softness


def _synthetic_league(seed, n=300, informative=True):
    rng = np.random.default_rng(seed)
    F = 12
    feats = rng.normal(size=(n, F))
    d2 = rng.exponential(size=n)
    pos = scores.positives_from_d2min(d2, np.zeros(n, bool), 0.1)
    if informative:
        feats[pos, 3] += 3.0  # the rearranging particles have a distinctive local structure
    return {"features_event": feats.astype(np.float32), "species": rng.integers(0, 2, n), "positive": pos,
            "rattler_event": np.zeros(n, np.int8), "d2min_event": d2, "mu": np.arange(F // 2)}


def test_softness_learns_a_known_signal_and_not_noise():
    from sklearn.metrics import roc_auc_score

    clf = league.train_softness([_synthetic_league(s) for s in (1, 2, 3)], C=1.0)
    test = _synthetic_league(9)
    s = clf.decision_function(np.column_stack([test["features_event"], test["species"]]))
    assert roc_auc_score(test["positive"], s) > 0.9
    clf0 = league.train_softness([_synthetic_league(s, informative=False) for s in (1, 2, 3)], C=1.0)
    test0 = _synthetic_league(9, informative=False)
    s0 = clf0.decision_function(np.column_stack([test0["features_event"], test0["species"]]))
    assert abs(roc_auc_score(test0["positive"], s0) - 0.5) < 0.2


def test_softness_uses_the_radii_every_system_has():
    """Each league.nc cuts its radii to its own box: training takes the common first radii of both species."""
    a, b = _synthetic_league(1), _synthetic_league(2)
    f = b["features_event"].reshape(len(b["features_event"]), 2, 6)
    b = {**b, "features_event": np.concatenate([f, f[:, :, -1:]], axis=2).reshape(len(f), 14), "mu": np.arange(7)}
    assert league._n_mu([a, b]) == 6
    np.testing.assert_array_equal(league._features(b, 6), _synthetic_league(2)["features_event"])
    assert league.train_softness([a, b], C=1.0) is not None


def test_precision_ties_do_not_depend_on_particle_order():
    """A tie group at the cut counts with the share that fits: the mean over every tie-breaking order."""
    from itertools import permutations

    v = np.array([5.0, 3.0, 3.0, 3.0, 1.0, 0.0])
    y = np.array([0, 1, 0, 1, 1, 0])
    k = 3  # 5 and two of the three 3's
    got = scores._precision_at(v, y, k)
    tied = [1, 2, 3]
    brute = np.mean([(y[0] + y[list(p)[0]] + y[list(p)[1]]) / k for p in permutations(tied)])
    assert got == pytest.approx(brute)
    assert got == pytest.approx((0 + 2 * (2 / 3)) / 3)


def test_free_area_per_species_standardised():
    x, d, box = overlapping_packing(n=60, seed=4)
    raw = predictors.free_area(x, d, box)
    z = predictors.free_area(x, d, box, per_species=True)
    for size in (1.0, 1.4):
        m = d == size
        assert abs(z[m].mean()) < 1e-12 and z[m].std() == pytest.approx(1.0)
        # a monotone map within a species: the order of the particles is kept
        np.testing.assert_array_equal(np.argsort(z[m], kind="stable"), np.argsort(raw[m], kind="stable"))


def test_mu_grid_fits_the_box():
    lg = {"softness_mu_max": 3.5, "softness_dmu": 0.1, "softness_width": 0.1}
    mu = league.mu_grid(lg)
    assert mu[0] == pytest.approx(0.5) and mu[-1] == pytest.approx(3.5) and len(mu) == 31
    small = league.mu_grid(lg, Box(7.0, 7.0, 0.0))
    assert small.max() + 5 * 0.1 < 3.5 and len(small) < len(mu)


# --------------------------------------------------------------------------- the tiny run


def test_tiny_league(tiny_run):
    from jampy import config as jconfig
    from jampy.io.shear_nc import ShearTrajectory
    from jampy.pipeline.frame import lowest_omega2
    from jampy.pipeline.system import event_spearman

    cfg = tiny_run
    root = _tiny_root()
    a = cfg["analysis"]
    table = (root / "league" / "league.csv").read_text().splitlines()
    names = {row.split(",")[0] for row in table[1:]}
    assert set(predictors.names()) <= names and "c_Tbest_heldout" in names
    assert (root / "league" / "league.png").stat().st_size > 10_000
    by_T = (root / "league" / "league_by_T.csv").read_text().splitlines()
    assert by_T[0] == ",".join(league.BY_T_COLUMNS) and len(by_T) == 1 + len(METRICS) * a["T_max"]
    import csv

    tab = {(r["predictor"], r["metric"]): r for r in csv.DictReader(open(root / "league" / "league.csv"))}
    for r in csv.DictReader(open(root / "league" / "league_by_T.csv")):
        if int(r["T"]) in a["T_report"]:  # the same number through the table's path
            ref = tab[(f"c_T{r['T']}", r["metric"])]["window_mean"]
            assert float(r["window_mean"]) == pytest.approx(float(ref), rel=1e-8, nan_ok=True)
    assert (root / "benchmarks" / "league_system").is_dir() and (root / "logs" / "league.log").exists()
    n_ok = 0
    for p in sorted(root.glob("seed*/analysis.nc")):
        f = analysis_nc.read(p)
        se = f["series"]
        assert se["event_spearman"].shape == se["event_frames"].shape
        if f["attrs"]["status"] != "ok":
            continue
        n_ok += 1
        ev = f["event"]
        # c_i(T) scores stored by the analysis agree with its own rank_c (two code paths)
        for dd, name in enumerate(vocabulary.DEFINITIONS):
            sc = ev["scores_c"][METRICS.index(f"rank_top1_{name}")]
            np.testing.assert_allclose(sc, ev["rank_c"][dd, 0], rtol=1e-6, equal_nan=True)  # rank_c is f4
        tr = ShearTrajectory(p.parent / "shear.nc")
        try:
            diam = tr.diameters
            t = int(f["attrs"]["event_frame"])
            rho = event_spearman(tr.frame(t), tr.frame(t + 1), diam, jconfig.settings(cfg).analysis)
            k = int(ev["snapshot_frame"][-1 if ev["snapshot_frame"][-1] != t else 0])
            low = lowest_omega2(*tr.frame(k)[:1], diam, tr.frame(k)[1], a["n_lowest"], "dense", a["min_contacts"])
        finally:
            tr.close()
        # the selected event's Spearman from the separate (lowest-modes) code path
        assert rho == pytest.approx(float(f["attrs"]["spearman"]), abs=1e-9)
        q = list(se["event_frames"]).index(t) if t in se["event_frames"] else None
        if q is not None:
            assert se["event_spearman"][q] == pytest.approx(rho, abs=1e-9)
        # a window frame's lowest eigenvalues come from its full spectrum, equal to a fresh solve
        np.testing.assert_allclose(se["lowest_omega2"][k], low, rtol=1e-8, atol=1e-12)
        lr = league_nc.read(p.parent / "league.nc")
        assert lr["scores"].shape == (len(predictors.per_system()), len(METRICS), len(ev["snapshot_frame"]))
    assert n_ok >= 1


def _tiny_root():
    from _tiny import TINY

    return TINY


# --------------------------------------------------------------------------- window coordinates


#: ``window_position_code`` keeps fractional coordinates to half a step of 2**-32 (rounded), i.e. positions to
#: half of max(lx, ly) / 2**32 per axis, plus the double rounding of the Cartesian <-> fractional transform
def _position_atol(box):
    return 0.5 * max(box.lx, box.ly) / league_nc.POSITION_SCALE * 1.5 + 1e-13 * max(box.lx, box.ly)


def _window_snapshots(n=60, n_snap=12, seed=5):
    """AQS-like snapshots: affine shear with the box tilt plus small non-affine steps, some particles put
    in other periodic images, one crossing the boundary between snapshots, one at a fractional coordinate
    a rounding below 1."""
    rng = np.random.default_rng(seed)
    L = 9.0
    s0 = rng.random((n, 2))
    s0[0] = [1 - 1e-17, 0.5]  # wraps to 0 on encoding
    xs, boxes = [], []
    s = s0.copy()
    for k in range(n_snap):
        box = Box(L, 1.05 * L, 1.05 * L * 1e-3 * k)
        s = s + rng.normal(scale=1e-6, size=s.shape)
        s[1, 0] = 1 - 2e-7 + 1e-7 * k  # crosses x = 1 -> 0 on the way
        x = box.to_cartesian(s)
        x[2] += [box.lx, 0.0]  # another periodic image
        x[3] -= [box.xy, box.ly]
        xs.append(x)
        boxes.append(box)
    return np.array(xs), boxes


def test_window_positions_round_trip_to_their_quantum():
    x, boxes = _window_snapshots()
    code = league_nc.encode_positions(x, boxes)
    assert code.dtype == np.int32 and code.shape == x.shape
    back = league_nc.decode_positions(code, [b.lx for b in boxes], [b.ly for b in boxes], [b.xy for b in boxes])
    for xk, bk, box in zip(x, back, boxes):
        d = box.minimum_image(bk - xk)  # the same point, maybe in another image
        assert np.abs(d).max() <= _position_atol(box)
        s = box.to_fractional(bk)
        assert (s > -1e-12).all() and (s < 1 + 1e-12).all()  # decoded into the primary cell
    # affine motion moves the box, not the code: after the first snapshot the differences are small
    # (non-affine steps of 1e-6 in fractional units, ~4300 quanta; a boundary crossing stays small too)
    assert np.abs(code[1:].astype(np.int64)).max() < 1e-5 * league_nc.POSITION_SCALE
    with pytest.raises(ValueError, match="want"):
        league_nc.encode_positions(x[:, :, :1], boxes)


def test_structure_functions_of_the_decoded_window():
    """The softness sees the decoded coordinates: its features agree with those of the exact positions."""
    x, d, box = overlapping_packing(n=60)
    code = league_nc.encode_positions(x[None], [box])
    back = league_nc.decode_positions(code, [box.lx], [box.ly], [box.xy])[0]
    mu = np.arange(0.5, 2.0, 0.1)
    G = radial_structure_functions(x, d, box, mu, 0.1)
    Gb = radial_structure_functions(back, d, box, mu, 0.1)
    # dG/G ~ |r - mu| dr / L^2 ~ 10 dr per unit: at dr ~ 1e-9, 1e-8 relative
    np.testing.assert_allclose(Gb, G, rtol=1e-7, atol=1e-7 * np.abs(G).max())


def test_league_nc_keeps_the_window(tmp_path):
    """Written and read back exactly, also a code equal to netCDF's default int32 fill value (not masked)."""
    import netCDF4

    x, boxes = _window_snapshots(n=8, n_snap=3)
    n, ns = x.shape[1], x.shape[0]
    rng = np.random.default_rng(1)
    data = {"scores": rng.random((len(predictors.per_system()), len(METRICS), ns)), "snapshot_frame": np.arange(ns),
            "snapshot_dgamma": np.linspace(0, 1e-3, ns), "features_event": rng.random((n, 4)).astype("f4"),
            "mu": np.linspace(0.5, 2.0, 2), "species": np.r_[np.zeros(4), np.ones(4)].astype("i1"),
            "positive": np.eye(1, n, 2, dtype="i1")[0], "rattler_event": np.zeros(n, "i1"),
            "d2min_event": rng.random(n), "scored": np.ones((ns, n), "i1"), "n_atoms": n,
            "window_positions": x, "window_boxes": boxes, "diameter": np.r_[np.ones(4), 1.4 * np.ones(4)]}
    fill = netCDF4.default_fillvals["i4"]
    x[0, 5] = boxes[0].to_cartesian(np.array([(fill % 2**32) / 2**32, 0.25]))  # code[0, 5, 0] == fill
    assert league_nc.encode_positions(x, boxes)[0, 5, 0] == fill
    path = league_nc.write(tmp_path / "w.nc", {"status": "ok", "reason": "", "seed": 4, "config_hash": "h", "analysis_hash": "a"}, data, predictors.names(predictors.per_system()))
    lr = league_nc.read(path)
    assert league_nc.keeps_window(lr) and not league_nc.needs_shear(path)
    np.testing.assert_array_equal(lr["window_position_code"], league_nc.encode_positions(x, boxes))
    diam, frames = league_nc.window_frames(lr)
    np.testing.assert_array_equal(diam, data["diameter"])
    for (pos, box), xk, bk in zip(frames, x, boxes):
        assert box == bk
        assert np.abs(bk.minimum_image(pos - xk)).max() <= _position_atol(bk)
    old = {k: v for k, v in data.items() if k not in ("window_positions", "window_boxes", "diameter")}
    league_nc.write(tmp_path / "old.nc", {"status": "ok", "reason": "", "seed": 4, "config_hash": "h", "analysis_hash": "a"}, old, predictors.names(predictors.per_system()))
    assert league_nc.needs_shear(tmp_path / "old.nc") and not league_nc.keeps_window(league_nc.read(tmp_path / "old.nc"))
    assert not league_nc.needs_shear(tmp_path / "missing.nc")


def _without_window(src, dst):
    """A copy of a league file as jampy wrote it before it kept the window coordinates."""
    lr = league_nc.read(src)
    attrs = {k: lr[k] for k in ("status", "reason", "seed", "config_hash", "analysis_hash") if k in lr}
    data = {("snapshot_dgamma" if k == "dgamma" else k): lr[k] for k in league_nc.VARIABLES}
    league_nc.write(dst, attrs, {**data, "n_atoms": len(lr["species"])}, lr["predictors"].split())
    return dst


#: league table from the window coordinates against the one from shear.nc: the positions differ by < 1e-8
#: (the 32-bit quantum), the softness decision values by ~1e-9 relative, so a score changes only where two
#: particles' softness nearly tie (at N = 2500, 7 systems: one snapshot's rank by 1.3e-5, window means by
#: 6e-8); the tiny run has no such tie (it agrees byte for byte), the bound leaves room for one elsewhere
WINDOW_LEAGUE_ATOL = 1e-6


def test_league_from_window_coordinates_equals_the_one_from_shear(tiny_run, tmp_path):
    """The league table from league files alone (their window coordinates) is the one from shear.nc
    (:data:`WINDOW_LEAGUE_ATOL`); a league file without them and no shear.nc is refused before any training, naming the file; jampy
    league-window adds them back from the shear, exactly, and refuses another system's shear."""
    import csv

    from jampy.pipeline.ensemble import MismatchError

    cfg = tiny_run
    root = _tiny_root()
    seeds = [int(p.parent.name[4:]) for p in sorted(root.glob("seed*/league.nc"))]
    ok = [s for s in seeds if league_nc.read(root / f"seed{s}/league.nc")["status"] == "ok"]
    assert len({s % 2 for s in ok}) == 2, "the tiny run has analysed systems of both seed parities"
    an = [root / f"seed{s}/analysis.nc" for s in seeds]
    lg = [root / f"seed{s}/league.nc" for s in seeds]
    assert all(league_nc.keeps_window(league_nc.read(p)) for p in lg if league_nc.read(p)["status"] == "ok")
    old = [_without_window(p, tmp_path / f"seed{s}.league.nc") if s in ok else p for s, p in zip(seeds, lg)]
    sh = [root / f"seed{s}/shear.nc" for s in seeds]
    res = league.league_table(an, lg, [], cfg, tmp_path / "window")
    league.league_table(an, old, sh, cfg, tmp_path / "shear")
    assert "softness scored on" in res["softness"]
    for name in ("league.csv", "league_curves.csv", "league_by_T.csv"):
        a, b = (list(csv.DictReader(open(tmp_path / d / name))) for d in ("window", "shear"))
        assert [list(r) for r in a] == [list(r) for r in b] and len(a) == len(b) > 0, name
        for ra, rb in zip(a, b):
            for k in ra:
                try:
                    va, vb = float(ra[k]), float(rb[k])
                except ValueError:
                    assert ra[k] == rb[k], (name, k)
                    continue
                assert va == pytest.approx(vb, abs=WINDOW_LEAGUE_ATOL, nan_ok=True), (name, ra, k)
    with pytest.raises(MismatchError, match=rf"seed{ok[0]}\.league\.nc.*no window coordinates.*league-window"):
        league.league_table(an, old, [], cfg, tmp_path / "none")
    assert not (tmp_path / "none" / "league.csv").exists()
    s = ok[0]
    out = league.add_window(old[seeds.index(s)], root / f"seed{s}/shear.nc", cfg, tmp_path / "added.nc")
    assert out["window_source"].startswith("shear.nc ")
    a, b = league_nc.read(tmp_path / "added.nc"), league_nc.read(root / f"seed{s}/league.nc")
    for k in (*league_nc.VARIABLES, *league_nc.WINDOW_VARIABLES):
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    other = next(t for t in seeds if t != s)
    with pytest.raises(MismatchError, match=r"not its trajectory|other particles|structure functions differ"):
        league.add_window(old[seeds.index(s)], root / f"seed{other}/shear.nc", cfg, tmp_path / "wrong.nc")
    # the right seed's trajectory with the particles of one window frame in the middle moved: refused
    import shutil

    import netCDF4

    bad = shutil.copy(root / f"seed{s}/shear.nc", tmp_path / "moved.nc")
    lo = league_nc.read(old[seeds.index(s)])
    q = next(q for q in range(len(lo["dgamma"]) // 2, len(lo["dgamma"])) if np.isfinite(lo["scores"][:, :, q]).any())
    with netCDF4.Dataset(bad, "a") as nc:
        k = int(lo["snapshot_frame"][q])
        nc["coordinates"][k, :, :2] = nc["coordinates"][k, :, :2] + 0.3 * np.random.default_rng(0).normal(
            size=(nc.dimensions["atom"].size, 2))
    with pytest.raises(MismatchError, match=rf"snapshot {q} .*not the trajectory"):
        league.add_window(old[seeds.index(s)], bad, cfg, tmp_path / "moved_league.nc")
    with pytest.raises(ValueError, match="already keeps"):
        league.add_window(root / f"seed{s}/league.nc", root / f"seed{s}/shear.nc", cfg, tmp_path / "again.nc")
