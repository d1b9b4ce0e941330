"""Event selection, windows and T_opt on synthetic series with known answers."""

import numpy as np
import pytest

from jampy import vocabulary
from jampy.pipeline import events


def test_select_event_largest_drop_with_positive_stress():
    pe = np.array([1.0, 1.1, 0.5, 0.6, 0.7, 0.1, 0.2])
    #  dPE:         +.1  -.6  +.1  +.1  -.6  +.1
    sig = np.array([0.1, -0.2, 0.3, 0.3, 0.2, 0.1, 0.1])
    # t = 1 has the same drop but sigma(1) < 0: t = 4 is selected
    assert events.select_event(pe, sig) == 4
    assert events.select_event(pe, sig, require_positive_stress=False) == 1
    assert events.select_event(pe, -np.abs(sig)) is None
    assert events.select_event(np.arange(5.0), np.ones(5)) is None  # no drop at all


def test_select_event_zero_stress_qualifies():
    """The paper's rule is sigma_xy(t) >= 0: a drop starting at exactly zero stress counts."""
    pe = np.array([1.0, 0.4, 0.5, 0.45])
    sig = np.array([0.0, -1.0, 0.2, 0.1])
    assert events.select_event(pe, sig) == 0
    sig[0] = -1e-300  # the smallest negative stress does not
    assert events.select_event(pe, sig) == 2


def test_significant_events_stress_filter():
    pe = np.array([0.0, -1e-4, -2e-4, -3e-4])  # three drops of 1e-4
    sig = np.array([-1e-3, 0.0, 2e-3, 1.0])
    np.testing.assert_array_equal(events.significant_events(pe), [0, 1, 2])
    np.testing.assert_array_equal(events.significant_events(pe, shear_stress=sig), [1, 2])
    np.testing.assert_array_equal(events.significant_events(pe, threshold=2e-4, shear_stress=sig), [])


def test_significant_events_and_intervals():
    strain = np.arange(10) * 1e-5
    pe = np.cumsum(np.r_[0, np.full(9, 1e-6)])
    pe[4:] -= 2e-5  # drop at t = 3
    pe[8:] -= 1.0e-5  # below threshold (1.1e-5): not an event
    pe[9:] -= 5e-5  # drop at t = 8
    ev = events.significant_events(pe)
    np.testing.assert_array_equal(ev, [3, 8])
    np.testing.assert_allclose(events.strain_since_previous(ev, strain), [np.nan, 5e-5], equal_nan=True)


#: an N = 2500 box (d^2), the paper's strain step and a start at sigma_xy(0) = -4.35e-4 (the campaign's seed 23):
#: its elastic unloading, A |sigma_xy| dgamma = 1.35e-5 eps per step, exceeds the threshold 1.1e-5
UNLOADING = {"area": 3100.0, "dgamma": 1e-5, "sigma_0": -4.35e-4, "modulus": 0.05}


def _unloading_series(drops):
    """sigma_xy = sigma_0 + G gamma and the PE of its elastic branch (the exact integral of A sigma_xy dgamma),
    with a PE drop of ``d`` after each frame t of ``drops`` {t: d}."""
    u = UNLOADING
    strain = np.arange(1001) * u["dgamma"]
    sigma = u["sigma_0"] + u["modulus"] * strain
    pe = u["area"] * (u["sigma_0"] * strain + u["modulus"] * strain**2 / 2)
    for t, d in drops.items():
        pe[t + 1:] -= d
    return strain, sigma, pe


def test_significant_events_leave_out_elastic_unloading():
    """Sheared against a negative stress the PE falls smoothly by A sigma_xy dgamma per step: no event. A drop
    counts at sigma_xy < 0 only beyond that, and at sigma_xy >= 0 the paper's rule is unchanged."""
    thr = events.EVENT_THRESHOLD
    # t = 100 (sigma = -3.85e-4): 3e-5 beyond the unloading, an event; t = 200 (sigma = -3.35e-4): 5e-6 beyond it,
    # 1.5e-5 in all, not one; t = 950 (sigma = +4e-5): 1.5e-5 less the elastic rise 1.2e-6 = 1.38e-5 > thr, an
    # event as before
    strain, sigma, pe = _unloading_series({100: 3e-5, 200: 5e-6, 950: 1.5e-5})
    el = events.elastic_energy_changes(sigma, strain, UNLOADING["area"])
    raw = events.significant_events(pe, thr)
    assert 100 in raw and 200 in raw and 950 in raw
    n_unloading = int(np.sum(-el > thr))  # steps whose elastic unloading alone exceeds the threshold
    assert n_unloading > 100 and len(raw) >= n_unloading  # the artefact the elastic part removes
    np.testing.assert_array_equal(events.significant_events(pe, thr, elastic=el), [100, 950])
    np.testing.assert_array_equal(events.significant_events(pe, thr, shear_stress=sigma, elastic=el), [950])
    np.testing.assert_array_equal(events.significant_events(pe, thr, shear_stress=sigma),
                                  events.significant_events(pe, thr, shear_stress=sigma, elastic=el))
    # at sigma_xy >= 0 everywhere the elastic part changes nothing, even where it is large
    strain, sigma, pe = _unloading_series({100: 1.2e-5, 500: 5e-5})
    sigma, pe = -sigma, -pe + 2 * pe[0]  # a positive stress, loading: the PE rises by A sigma dgamma
    el = events.elastic_energy_changes(sigma, strain, UNLOADING["area"])
    assert (el > thr).any()
    np.testing.assert_array_equal(events.significant_events(pe, thr, elastic=el), events.significant_events(pe, thr))
    with pytest.raises(ValueError, match="shape"):
        events.significant_events(pe, thr, elastic=el[:-1])


def test_event_plan_leaves_out_elastic_unloading():
    """plan_events' any-sign events (analysis.nc's event_frames, the records' count) take the elastic part."""
    from dataclasses import replace

    from _tiny import tiny_config

    from jampy import config as jconfig
    from jampy.pipeline.system import plan_events

    a = replace(jconfig.settings(tiny_config()).analysis, every_event=False, window=0.002, window_stride=1)
    strain, sigma, pe = _unloading_series({100: 3e-5, 200: 5e-6, 950: 1.5e-5})
    plan = plan_events(strain, sigma, pe, np.ones(len(strain), bool), UNLOADING["area"], a)
    np.testing.assert_array_equal(plan["sig_events"], [100, 950])
    np.testing.assert_array_equal(plan["qual_events"], [950])
    assert plan["t_ev"] == 950 and plan["status"] == "ok"


#: LAMMPS' PE change over a step of rising stress against the trapezoid A (sigma(t) + sigma(t+1)) dgamma / 2:
#: the trapezoid is exact to O(dgamma^3) on an elastic branch; measured on the tiny run (N = 48, dgamma = 2e-4)
#: the median relative difference is 7e-6 to 1.5e-5 and the 90th percentile <= 1.6e-4 (steps of rising stress
#: can hold small plastic events, hence the percentile, not the maximum). A wrong sign gives 2, a wrong area its
#: relative error.
ELASTIC_MEDIAN_RTOL = 1e-3
ELASTIC_P90_RTOL = 1e-2


def test_elastic_energy_change_matches_lammps(tiny_run):
    """dPE/dgamma = A sigma_xy (the sign and the area of elastic_energy_changes) on LAMMPS' own AQS steps."""
    from _tiny import TINY

    from jampy import config as jconfig
    from jampy.io.shear_nc import ShearTrajectory

    for seed in jconfig.seeds(tiny_run):
        with ShearTrajectory(TINY / f"seed{seed}/shear.nc") as tr:
            strain, sigma, pe, area = (tr.series("strain"), tr.series("shear_stress"), tr.series("potential_energy"),
                                       tr.box(0).area)
        el = events.elastic_energy_changes(sigma, strain, area)
        trapezoid = el + area * np.diff(sigma) * np.diff(strain) / 2
        rising = np.diff(sigma) > 0
        assert rising.sum() > len(rising) / 2, seed
        rel = np.abs(np.diff(pe) - trapezoid)[rising] / np.abs(trapezoid[rising])
        assert np.median(rel) < ELASTIC_MEDIAN_RTOL and np.percentile(rel, 90) < ELASTIC_P90_RTOL, (seed, rel.max())


def test_window_frames():
    strain = np.arange(300) * 1e-5
    w = events.window_frames(250, strain, 0.002)
    assert w[0] == 250 and w[-1] == 50 and len(w) == 201
    assert events.window_frames(250, strain, 0.002, stride=10)[-1] == 50
    # an event early in the run gives a short window
    assert len(events.window_frames(30, strain, 0.002)) == 31


def test_optimal_horizon_ties_and_nan():
    T = np.arange(1, 6)
    ranks = np.array([[0.1, 0.9, 0.9, 0.2, 0.9], [np.nan] * 5, [0.5, 0.4, 0.3, 0.2, 1.0]])
    # maximisers of row 0: T = 2, 3, 5 -> first 2, last 5, mean 10/3, median 3; row 2: only T = 5
    expect = {"first": [2, np.nan, 5], "last": [5, np.nan, 5], "mean": [10 / 3, np.nan, 5], "median": [3, np.nan, 5]}
    for rule, want in expect.items():
        t_opt, r_opt, tied = events.optimal_horizon(ranks, T, ties=rule)
        np.testing.assert_allclose(t_opt, want, rtol=0, atol=1e-15, equal_nan=True)
        np.testing.assert_array_equal(r_opt, [0.9, np.nan, 1.0])  # the rank does not depend on the rule
        np.testing.assert_allclose(tied, [3 / 5, np.nan, 1 / 5], rtol=0, atol=0, equal_nan=True)
    with pytest.raises(ValueError, match="ties"):
        events.optimal_horizon(ranks, T, ties="max")


def test_optimal_horizon_median_even_count_and_brute_force():
    rng = np.random.default_rng(3)
    T = np.arange(1, 101, dtype=float)
    ranks = rng.integers(0, 4, size=(50, 100)) / 3.0  # coarse ranks: many ties
    for rule in vocabulary.TIE_RULES:
        t_opt, r_opt, tied = events.optimal_horizon(ranks, T, ties=rule)
        for row, t, r, f in zip(ranks, t_opt, r_opt, tied):
            arg = T[row == row.max()]
            ref = {"first": arg.min(), "last": arg.max(), "mean": arg.mean(), "median": np.median(arg)}[rule]
            assert t == ref and r == row.max() and f == len(arg) / 100


def test_strain_to_previous_event():
    strain = np.arange(20) * 1e-4
    assert events.strain_to_previous_event(12, [3, 7, 12, 15], strain) == pytest.approx(5e-4, rel=0, abs=1e-15)
    assert np.isnan(events.strain_to_previous_event(3, [3, 7], strain))


def test_top_k_excludes():
    v = np.array([0.1, 5.0, np.nan, 3.0, 4.0])
    np.testing.assert_array_equal(events.top_k(v, 2), [1, 4])
    np.testing.assert_array_equal(events.top_k(v, 2, exclude=[False, True, False, False, False]), [4, 3])
    assert len(events.top_k(v, 10)) == 4


@pytest.mark.parametrize("seed", range(3))
def test_select_event_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    pe = rng.normal(size=50).cumsum()
    sig = rng.normal(size=50)
    best, t_best = 0.0, None
    for t in range(49):
        d = pe[t + 1] - pe[t]
        if sig[t] >= 0 and d < best:
            best, t_best = d, t
    assert events.select_event(pe, sig) == t_best
