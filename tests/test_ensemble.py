"""Ensemble statistics: means and SEMs against hand computations, dgamma alignment."""

import numpy as np
import pytest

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
    grid, st = ensemble._stack_by_dgamma([a, b], "x", lambda s: s.vals)
    np.testing.assert_allclose(grid, [0.0, 1e-5, 2e-5])
    np.testing.assert_array_equal(st[:, 0], [[1, 2, 3], [10, 20, np.nan]])
    m, s, n = ensemble.mean_sem(st, axis=0)
    np.testing.assert_allclose(m[0], [5.5, 11.0, 3.0])
    np.testing.assert_array_equal(n[0], [2, 2, 1])


def test_write_csv_roundtrip(tmp_path):
    rows = [{"definition": "d2min", "rearranger": 1, "metric": "c_T10", "dgamma": 1e-5, "mean": 0.5, "sem": np.nan,
             "n_systems": 1}]
    ensemble.write_csv(tmp_path / "r.csv", rows, ensemble.RANKS_COLUMNS)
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
