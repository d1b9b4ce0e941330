"""The window-stride study: subsets of a stride-1 analysis (jampy.pipeline.stride)."""

from __future__ import annotations

import numpy as np
import pytest

from jampy.pipeline import stride
from jampy.pipeline.ensemble import SystemResult


def _system(seed, curve, dg):
    """A synthetic analysed system: every rank curve equals ``curve`` (definition, rearranger, dgamma)."""
    n = len(dg)
    rank = np.broadcast_to(curve[..., None], curve.shape + (100,)).copy()
    data = {"T": np.arange(1.0, 101.0), "T_report": np.array([10, 50]), "rank_c": rank, "rank_c_opt": curve,
            "rank_v": curve, "t_opt": np.ones_like(curve), "rearrangers": np.zeros((2, curve.shape[1]), int),
            "snapshot_dgamma": dg}
    z = np.zeros(3)
    return SystemResult(path=None, seed=seed, status="ok", reason="", event_frame=n, strain=z, shear_stress=z,
                        potential_energy=z, dpe=z, d2min_mean=z, lowest_omega2=z, event_frames=z, event_dstrain=z,
                        event_spearman=z, n_events_qualifying=1, first_event_strain=0.0, n_unconverged_frames=0,
                        compression_unconverged_steps=0, data=data)


def test_a_linear_curve_loses_nothing_between_points():
    dg = np.arange(21) * 1e-5
    rng = np.random.default_rng(3)
    systems = [_system(s, 0.5 + 100.0 * dg[None, None, :] * np.ones((2, 5, 1)) + 0.01 * rng.normal(size=(2, 5, 1)),
                       dg) for s in range(1, 5)]  # offsets per system: a finite SEM, the same slope
    rows = {(r["metric"], r["stride"]): r for r in stride.stride_errors(systems, strides=(2, 5), dgamma_step=1e-5)}
    assert rows[("c_T50", 5)]["n_kept"] == 5 and rows[("c_T50", 5)]["n_dropped"] == 16
    assert rows[("c_T50", 5)]["max_interp_sem"] == pytest.approx(0.0, abs=1e-9)


def test_a_kink_between_kept_points_is_measured_in_sem():
    dg = np.arange(11) * 1e-5
    base = np.full(11, 0.5)
    base[3] = 0.6  # a spike at dgamma index 3, dropped by stride 2 and 5
    offsets = np.array([-0.01, 0.0, 0.01, 0.02])
    systems = [_system(s + 1, (base + o)[None, None, :] * np.ones((2, 5, 1)), dg) for s, o in enumerate(offsets)]
    rows = {(r["metric"], r["stride"]): r for r in stride.stride_errors(systems, strides=(2, 5), dgamma_step=1e-5)}
    sem = np.std(offsets, ddof=1) / 2  # the same at every dgamma
    assert rows[("vibrality", 2)]["max_interp_sem"] == pytest.approx(0.1 / sem, rel=1e-9)
    assert rows[("vibrality", 2)]["max_interp_abs"] == pytest.approx(0.1, rel=1e-9)
    # the window mean moves by the spike's share: stride 2 keeps 0, 2, 4, 6, 8, 10 (not 3)
    assert rows[("vibrality", 2)]["max_window_mean_sem"] == pytest.approx((0.1 / 11) / sem, rel=1e-9)


def test_needs_two_systems():
    dg = np.arange(5) * 1e-5
    with pytest.raises(ValueError, match="at least 2"):
        stride.stride_errors([_system(1, np.zeros((2, 5, 5)), dg)])


def test_median_sem_is_robust_where_two_systems_agree():
    """With two systems the local SEM is |a - b| / 2: where they cross it vanishes and the local column
    explodes; the median-SEM column divides by the curve's typical SEM instead."""
    dg = np.arange(11) * 1e-5
    spread = np.full(11, 0.02)
    spread[3] = 1e-6  # the two systems nearly agree at the spike's dgamma
    base = np.full(11, 0.5)
    base[3] = 0.6
    systems = [_system(s + 1, (base + sign * spread)[None, None, :] * np.ones((2, 5, 1)), dg)
               for s, sign in enumerate((-1.0, 1.0))]
    rows = {(r["metric"], r["stride"]): r for r in stride.stride_errors(systems, strides=(2,), dgamma_step=1e-5)}
    r = rows[("c_T10", 2)]
    local = np.std([-1e-6, 1e-6], ddof=1) / np.sqrt(2)  # the SEM at the spike
    median = np.std([-0.02, 0.02], ddof=1) / np.sqrt(2)  # the SEM at the other 10 points
    assert r["max_interp_abs"] == pytest.approx(0.1, rel=1e-9)
    assert r["max_interp_sem"] == pytest.approx(0.1 / local, rel=1e-6)
    assert r["max_interp_median_sem"] == pytest.approx(0.1 / median, rel=1e-9)
    assert r["max_interp_median_sem"] < 1e-3 * r["max_interp_sem"]
