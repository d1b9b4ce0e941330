"""Every-event analysis: which events and windows, the per-event ranks against an
independent recomputation, and the ensemble averaging (per system first, SEM over systems)."""

from __future__ import annotations

import numpy as np
import pytest

from jampy import config as jconfig
from jampy.io import analysis_nc
from jampy.physics import controllability as ctl
from jampy.pipeline import ensemble
from jampy.pipeline.frame import analyse_frame
from jampy.pipeline.system import any_sign_events, events_to_analyse

#: rank_c is stored as float32
F32_RTOL = 1e-6
#: box area of the synthetic series (d^2): the elastic part A sigma dgamma = 1e-4 eps is far below their drops
AREA = 0.1


def _cfg(**kw):
    from dataclasses import replace

    from _tiny import tiny_config

    a = jconfig.settings(tiny_config()).analysis
    return replace(a, **{"every_event": True, "event_threshold": 1e-3, "window": 0.004, "window_stride": 1,
                         "window_stops_at_previous_event": False, "min_window_snapshots": 2, **kw})


def _sig(pe, sigma, strain):
    """The series' non-negligible events of either sign of sigma_xy, as plan_events gives them to events_to_analyse."""
    return any_sign_events(pe, sigma, strain, AREA, _cfg())


def _series():
    nf = 21
    strain = np.arange(nf) * 1e-3
    pe = np.linspace(0, 1, nf)
    # drops at t = 5 (sigma < 0), 9, 14 (largest), 17 (tiny, below threshold)
    for t, d in ((5, 0.01), (9, 0.02), (14, 0.05), (17, 1e-4)):
        pe[t + 1:] -= d + (pe[t + 1] - pe[t])
    sigma = np.where(np.arange(nf) < 7, -1.0, 1.0)
    return strain, pe, sigma


def test_events_to_analyse_every_qualifying_event_with_its_window():
    strain, pe, sigma = _series()
    conv = np.ones(len(strain), bool)
    out = events_to_analyse(14, pe, sigma, strain, conv, _sig(pe, sigma, strain), _cfg())
    assert [t for t, _ in out] == [9, 14]  # 5 starts at sigma < 0, 17 is negligible
    for t, w in out:
        np.testing.assert_array_equal(w, np.arange(t, t - 5, -1))  # dgamma = 0 first
    # stopped after the previous non-negligible event (t = 9 before 14; t = 5 before 9)
    out = dict(events_to_analyse(14, pe, sigma, strain, conv, _sig(pe, sigma, strain), _cfg(window_stops_at_previous_event=True)))
    np.testing.assert_array_equal(out[14], np.arange(14, 9, -1))
    np.testing.assert_array_equal(out[9], np.arange(9, 5, -1))
    # an unconverged event frame is left out; unconverged window frames are dropped
    conv[9] = False
    conv[12] = False
    out = dict(events_to_analyse(14, pe, sigma, strain, conv, _sig(pe, sigma, strain), _cfg()))
    assert list(out) == [14] and 12 not in out[14]
    # every_event off: the selected event alone
    assert [t for t, _ in events_to_analyse(14, pe, sigma, strain, np.ones(21, bool), _sig(pe, sigma, strain), _cfg(every_event=False))] == [14]


def _system(seed, events):
    """A SystemResult with given per-event rank_v curves: events = list of (dgamma array, values)."""
    width = max(len(g) for g, _ in events)
    dg = np.full((len(events), width), np.nan)
    rv = np.full((len(events), 2, 1, width), np.nan)
    for e, (g, v) in enumerate(events):
        dg[e, : len(g)] = g
        rv[e, :, 0, : len(g)] = v
    data = {"T_report": np.array([10]), "all_event_frame": np.arange(len(events)), "all_event_dgamma": dg,
            "all_event_rank_v": rv, "all_event_rank_c_opt": rv, "all_event_rank_c": rv[..., None].repeat(10, -1)}
    z = np.zeros(3)
    return ensemble.SystemResult(path=None, seed=seed, status="ok", reason="", event_frame=1, strain=z,
                                 shear_stress=z, potential_energy=z, dpe=z[:2], d2min_mean=z[:2],
                                 lowest_omega2=np.zeros((3, 1)), event_frames=np.zeros(0, int),
                                 event_dstrain=np.zeros(0), event_spearman=np.zeros(0), n_events_qualifying=1,
                                 first_event_strain=0.0, n_unconverged_frames=0, compression_unconverged_steps=0,
                                 data=data)


def test_every_event_curves_average_per_system_then_over_systems():
    g = np.array([0.0, 1e-4])
    s1 = _system(1, [(g, np.array([0.2, 0.4])), (g, np.array([0.6, 0.8])), (g[:1], np.array([1.0]))])
    s2 = _system(2, [(g, np.array([0.9, 0.1]))])
    rows = ensemble.every_event_curves([s1, s2])
    r0 = [r for r in rows if r["metric"] == "vibrality" and r["definition"] == "d2min" and r["dgamma"] == 0.0][0]
    per_sys = [np.mean([0.2, 0.6, 1.0]), 0.9]
    assert r0["mean"] == pytest.approx(np.mean(per_sys))
    assert r0["sem"] == pytest.approx(np.std(per_sys, ddof=1) / np.sqrt(2))
    assert r0["n_systems"] == 2 and r0["n_events"] == 4
    r1 = [r for r in rows if r["metric"] == "vibrality" and r["definition"] == "d2min" and r["dgamma"] == 1e-4][0]
    assert r1["mean"] == pytest.approx(np.mean([0.6, 0.1])) and r1["n_events"] == 3


def test_tiny_every_event_matches_the_selected_event_and_a_recomputation(tiny_run):
    from _tiny import TINY

    from jampy.io.shear_nc import ShearTrajectory

    cfg = tiny_run
    a = cfg["analysis"]
    assert a["every_event"] and not a["window_stops_at_previous_event"]
    T = np.arange(1, a["T_max"] + 1, dtype=float)
    checked_other = 0
    n_ok = 0
    for p in sorted(TINY.glob("seed*/analysis.nc")):
        f = analysis_nc.read(p)
        if f["attrs"]["status"] != "ok":
            continue
        n_ok += 1
        ev = f["event"]
        sel = np.flatnonzero(ev["all_event_selected"])
        assert len(sel) == 1 and ev["all_event_frame"][sel[0]] == f["attrs"]["event_frame"]
        i = sel[0]
        ns = len(ev["snapshot_frame"])
        # the every-event path gives the selected event exactly what the main analysis gives
        np.testing.assert_allclose(ev["all_event_rank_c"][i][..., :ns, :], ev["rank_c"], rtol=F32_RTOL,
                                   equal_nan=True)
        np.testing.assert_allclose(ev["all_event_rank_v"][i][..., :ns], ev["rank_v"], rtol=1e-12, equal_nan=True)
        np.testing.assert_allclose(ev["all_event_t_opt"][i][..., :ns], ev["t_opt"], rtol=0, equal_nan=True)
        np.testing.assert_array_equal(ev["all_event_rearrangers"][i], ev["rearrangers"])
        np.testing.assert_allclose(ev["all_event_dgamma"][i][:ns], ev["snapshot_dgamma"], rtol=1e-12)
        # another event: recompute two of its window snapshots from scratch
        tr = ShearTrajectory(p.parent / "shear.nc")
        try:
            diam = tr.diameters
            strain = tr.series("strain")
            for e in np.flatnonzero(ev["all_event_selected"] == 0):
                t = int(ev["all_event_frame"][e])
                rr = ev["all_event_rearrangers"][e]
                frames = ev["all_event_snapshot_frame"][e]
                frames = frames[frames >= 0]
                np.testing.assert_allclose(ev["all_event_dgamma"][e, : len(frames)], strain[t] - strain[frames],
                                           rtol=1e-12)
                for q in (0, len(frames) - 1):
                    pos, box = tr.frame(int(frames[q]))
                    fr = analyse_frame(pos, diam, box, T, a["min_contacts"])
                    if a["exclude_unstable"] and fr.n_unstable:
                        continue
                    rc = ctl.normalised_rank(fr.c, axis=0)
                    rv = ctl.normalised_rank(fr.vibrality)
                    for d in range(2):
                        np.testing.assert_allclose(ev["all_event_rank_c"][e, d, :, q], rc[rr[d]], rtol=F32_RTOL,
                                                   equal_nan=True)
                        np.testing.assert_allclose(ev["all_event_rank_v"][e, d, :, q], rv[rr[d]], rtol=1e-12,
                                                   equal_nan=True)
                    checked_other += 1
        finally:
            tr.close()
    assert n_ok >= 1
    assert checked_other >= 1, "the tiny run has no second event to check"
    rows = (TINY / "report" / "ranks_all_events.csv").read_text().splitlines()
    assert rows[0] == ",".join(ensemble.ALL_EVENTS_COLUMNS) and len(rows) > 1
    assert (TINY / "report" / "every_event.png").stat().st_size > 10_000
