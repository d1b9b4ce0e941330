"""Ensemble statistics: means and SEMs against hand computations, dgamma alignment."""

import numpy as np
import pytest

from jampy.io import tables
from jampy.pipeline import ensemble


def test_mean_sem_matches_hand_computation():
    x = np.array([[1.0, 2.0], [3.0, np.nan], [5.0, 4.0]])
    m, s, n = ensemble.mean_sem(x, axis=0)
    np.testing.assert_allclose(m, [3.0, 3.0])
    np.testing.assert_allclose(s, [np.std([1, 3, 5], ddof=1) / np.sqrt(3), np.std([2, 4], ddof=1) / np.sqrt(2)])
    np.testing.assert_array_equal(n, [3, 2])
    m, s, n = ensemble.mean_sem(np.array([[1.0], [np.nan]]), axis=0)
    assert m[0] == 1.0 and np.isnan(s[0]) and n[0] == 1  # one system: no SEM


class _Fake:
    def __init__(self, dg, vals):
        self.data = {"snapshot_dgamma": np.asarray(dg)}
        self.vals = np.asarray(vals, dtype=float)
        self.ok = True


def test_stack_by_dgamma_aligns_short_windows():
    a = _Fake([0.0, 1e-5, 2e-5], [[1.0, 2.0, 3.0]])
    b = _Fake([0.0, 1e-5], [[10.0, 20.0]])  # a system whose window is shorter
    grid, st = ensemble.stack_by_dgamma([a, b], "x", lambda s: s.vals)
    np.testing.assert_allclose(grid, [0.0, 1e-5, 2e-5])
    np.testing.assert_array_equal(st[:, 0], [[1, 2, 3], [10, 20, np.nan]])
    m, s, n = ensemble.mean_sem(st, axis=0)
    np.testing.assert_allclose(m[0], [5.5, 11.0, 3.0])
    np.testing.assert_array_equal(n[0], [2, 2, 1])


def test_write_csv_roundtrip(tmp_path):
    rows = [{"definition": "d2min", "rearranger": 1, "metric": "c_T10", "dgamma": 1e-5, "mean": 0.5, "sem": np.nan,
             "n_systems": 1}]
    tables.write_csv(tmp_path / "r.csv", rows, ensemble.RANKS_COLUMNS)
    text = (tmp_path / "r.csv").read_text().splitlines()
    assert text[0] == ",".join(ensemble.RANKS_COLUMNS)
    assert text[1].startswith("d2min,1,c_T10,1e-05,0.5,nan,1")


@pytest.mark.parametrize("bad", [{"window_stride": 0}, {"T_report": [0]}, {"spectrum_method": "lanczos"},
                                 {"T_report": [200]}, {"nonsense": 1}])
def test_analysis_config_errors_name_key(bad):
    import yaml

    from jampy import config as jconfig

    cfg = yaml.safe_load(open(jconfig.Path(__file__).resolve().parent.parent / "config.yaml"))
    cfg["analysis"] = bad
    with pytest.raises(jconfig.ConfigError, match=r"analysis\." + list(bad)[0]):
        jconfig.validate(cfg)


def test_heldout_topt_uses_the_other_half():
    """Even seeds rank best at T = 10, odd seeds at T = 50: each half is scored at the other's T*."""
    from types import SimpleNamespace

    T = np.arange(1, 101)
    systems = []
    for seed in range(1, 7):
        peak = 50 if seed % 2 else 10
        rc = np.full((2, 1, 3, 100), 0.2)
        rc[..., peak - 1] = 0.9
        rc[..., 10 - 1 if peak == 50 else 50 - 1] = 0.4 + 0.01 * seed  # its rank at the other half's T*
        systems.append(SimpleNamespace(seed=seed, data={"rank_c": rc, "snapshot_dgamma": np.array([0.0, 1e-4, 2e-4]),
                                                          "T": T}))
    held = ensemble.heldout_topt_ranks(systems, 1)
    for s in systems:
        np.testing.assert_allclose(held[s.seed], 0.4 + 0.01 * s.seed, rtol=0, atol=1e-15)


def test_critical_mode_overlap_finds_the_moving_mode(packing_n128):
    """A displacement along mode k (plus affine shear and a translation) overlaps 1 with k, 0 with the others."""
    from jampy.pipeline.frame import analyse_frame
    from jampy.pipeline.system import critical_mode_overlaps

    p = packing_n128
    fa = analyse_frame(p.positions, p.diameters, p.box)
    from jampy.physics import modes

    cls = modes.classify_modes(fa.omega2, fa.evecs, warn=False)
    cand = np.flatnonzero(cls.nontrivial)
    low = cand[np.argsort(fa.omega2[cand])][:4]
    dgamma = 1e-5
    for which in (0, 2):
        move = np.zeros_like(p.positions)
        move[fa.kept] = 1e-6 * fa.evecs[:, low[which]].reshape(-1, 2)
        pos1 = p.positions + move + np.array([3e-7, -2e-7])
        pos1[:, 0] += dgamma * p.positions[:, 1]
        ov = critical_mode_overlaps(fa, p.positions, pos1, p.box, p.box.sheared(dgamma), 4)
        # tolerance: the mode's own translation content (removed with the mean) and round-off, ~1e-8 here
        assert ov[which] == pytest.approx(1.0, abs=1e-6)
        assert np.delete(ov, which).max() < 1e-6


def test_cost_model_reproduces_its_anchors():
    """jampy estimate: the measured anchors come back (N = 256 default protocol; dt ratio 17x in compression)."""
    import yaml
    from _tiny import ROOT

    from jampy import config as jconfig
    from jampy.pipeline import estimate as est

    cfg = jconfig.validate(yaml.safe_load((ROOT / "config.yaml").read_text()), ensemble=True)
    cfg["system"]["n_particles"] = 256
    cfg["compression"]["extrapolate"] = False  # the anchors were measured from the affine start
    e = est.estimate(cfg)
    # phi from 0.6 to 0.94 in steps of 1e-4: 3400 steps, the anchor's protocol
    assert e["compression_steps"] == pytest.approx(3400, rel=1e-9)
    assert e["per_system_s"]["compression"] == pytest.approx(est.COMPRESS_S_256 + est.OVERHEAD_S / 2, rel=1e-9)
    slow = jconfig.validate({**cfg, "fire": {**cfg["fire"], "timestep": 0.005}}, ensemble=True)
    ratio = (est.estimate(slow)["per_system_s"]["compression"] - est.OVERHEAD_S / 2) / est.COMPRESS_S_256
    assert ratio == pytest.approx(est.DT_FACTOR["compression"], rel=1e-9)
    # the opt-in speed-ups come back as measured at N = 256 (docs/benchmarks/index.md, "Extrapolated starts": CPU 47.0 s
    # default, 29.1 s dphi10, 22.6 s extrap, 14.7 s extrap + dphi10, medians of 8 seeds); the model's fit
    # is within 5 %
    def compression_s(over):
        c = jconfig.validate({**cfg, "compression": {**cfg["compression"], **over}}, ensemble=True)
        return est.estimate(c)["per_system_s"]["compression"] - est.OVERHEAD_S / 2

    for over, measured in (({"dphi_unjammed": 1e-3}, 47.0 / 29.1), ({"extrapolate": True}, 47.0 / 22.6),
                           ({"extrapolate": True, "dphi_unjammed": 1e-3}, 47.0 / 14.7)):
        assert compression_s({}) / compression_s(over) == pytest.approx(measured, rel=0.05), over
    on = jconfig.validate({**cfg, "shear": {**cfg["shear"], "extrapolate": True}}, ensemble=True)
    shear_on = est.estimate(on)["per_system_s"]["shear"] - est.OVERHEAD_S / 4
    assert (e["per_system_s"]["shear"] - est.OVERHEAD_S / 4) / shear_on == pytest.approx(
        est.EXTRAPOLATE_FACTOR["shear"], rel=1e-9)
    big = jconfig.validate({**cfg, "system": {**cfg["system"], "n_particles": 1024}}, ensemble=True)
    assert est.estimate(big)["per_system_s"]["analysis"] > 10 * e["per_system_s"]["analysis"]  # ~N^3 eigensolve


def test_cost_model_counts_the_frame_t_flow():
    """jampy estimate counts analysis.flow_check_steps (in the analysis under minima: fire): its step counts are the committed N = 2500 records'
    own (each one a record's frame_t_flow_steps), a cap of 0 removes it, and a cap clips the slow flows."""
    import collections

    import yaml
    from _tiny import ROOT

    from jampy import config as jconfig
    import netCDF4

    from jampy.pipeline import estimate as est

    measured = collections.Counter()
    for path in sorted((ROOT / "reproduction").glob("seed*[0-9].nc")):
        with netCDF4.Dataset(path) as nc:
            if "frame_t_flow_steps" in nc.ncattrs():
                measured[int(nc.getncattr("frame_t_flow_steps"))] += 1
    assert not collections.Counter(est.FLOW_STEPS_2500) - measured  # every anchor is a measured record
    cfg = jconfig.validate(yaml.safe_load((ROOT / "config.yaml").read_text()), ensemble=True)
    cfg["system"]["n_particles"] = 2500

    def analysis_s(**over):
        c = jconfig.validate({**cfg, "analysis": {**cfg["analysis"], "minima": "fire", **over}}, ensemble=True)
        return est.estimate(c)["per_system_s"]["analysis"]

    cap = cfg["analysis"]["flow_check_steps"]
    assert analysis_s(every_event=False) - analysis_s(every_event=False, flow_check_steps=0) == pytest.approx(
        est.flow_seconds(2500, cap), rel=1e-9)
    # every analysed event's frame t is tested (EVERY_EVENT_WINDOWS events per system)
    assert analysis_s(every_event=True) - analysis_s(every_event=True, flow_check_steps=0) == pytest.approx(
        est.EVERY_EVENT_WINDOWS * est.flow_seconds(2500, cap), rel=1e-9)
    # by hand: 2.9e-4 s per step times the mean of the twenty counts clipped at the cap
    clipped = [min(s, cap) for s in est.FLOW_STEPS_2500]
    assert est.flow_seconds(2500, cap) == pytest.approx(est.FLOW_STEP_S_2500 * sum(clipped) / len(clipped), rel=1e-12)
    # at N = 1250 and a cap of 10^4: three flows end below it (1 400, 5 400, 5 000 steps), seventeen at it,
    # (11 800 + 170 000) / 20 = 9 090 steps of half the N = 2500 cost
    assert est.flow_seconds(1250, 10_000) == pytest.approx(9_090 * est.FLOW_STEP_S_2500 / 2, rel=1e-12)
    assert est.flow_seconds(2500, 0) == 0.0
