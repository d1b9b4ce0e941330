"""Two folders of records compared seed by seed (jampy.pipeline.compare, ``jampy records A --against B``).

Oracles: a brute-force maximum bipartite matching (scipy's linear_sum_assignment) for the event
matching; for the paired statistics, synthetic records whose differences are set by hand, the
paired t statistic written out from its definition and scipy's Student t distribution.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize
import scipy.stats

from jampy import cli
from jampy.io import record as rec_io
from jampy import config as jconfig
from jampy.pipeline import compare

from _records import write_record


@pytest.mark.parametrize("seed", range(20))
def test_match_events_is_a_maximum_matching(seed):
    rng = np.random.default_rng(seed)
    a = np.sort(rng.choice(60, size=rng.integers(0, 12), replace=False))
    b = np.sort(rng.choice(60, size=rng.integers(0, 12), replace=False))
    tol = int(rng.integers(0, 4))
    got = compare.match_events(a, b, tol)
    assert all(abs(x - y) <= tol for x, y in got)
    assert len({x for x, _ in got}) == len(got) == len({y for _, y in got})
    # brute force: the maximum matching of the bipartite graph |a_i - b_j| <= tol
    if len(a) and len(b):
        w = (np.abs(a[:, None] - b[None, :]) <= tol).astype(float)
        r, c = scipy.optimize.linear_sum_assignment(-w)
        best = int(w[r, c].sum())
    else:
        best = 0
    assert len(got) == best


def _folders(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    phi_a = {1: 0.9390, 2: 0.9400, 3: 0.9395}
    shift = {1: 1e-4, 2: -2e-4, 3: 4e-4}
    ev_a = {1: [100, 400, 700], 2: [250, 600], 3: [300]}
    # seed 1: every event one frame later; seed 2: the later event lost, one new far away; seed 3: same
    ev_b = {1: [101, 401, 701], 2: [250, 900], 3: [300]}
    for s in (1, 2, 3):
        write_record(a / f"seed{s}.simulation.nc", s, events=ev_a[s], phi=phi_a[s], iterations=2000)
        write_record(b / f"seed{s}.simulation.nc", s, events=ev_b[s], phi=phi_a[s] + shift[s], extrapolate=False,
                iterations=2000 * (2 + s))
    write_record(b / "seed4.simulation.nc", 4, events=[500], phi=0.94, extrapolate=False)
    return a, b, phi_a, shift


def test_paired_differences_events_and_costs(tmp_path):
    a, b, phi_a, shift = _folders(tmp_path)
    files = sorted(a.glob("*.nc")), sorted(b.glob("*.nc"))
    out = compare.compare_records(*files, frame_tolerance=1)
    d = np.array([shift[s] for s in (1, 2, 3)])
    st = out["paired"]["phi"]
    assert st["n"] == 3
    assert st["mean"] == pytest.approx(d.mean(), rel=1e-9)
    assert st["sem"] == pytest.approx(d.std(ddof=1) / math.sqrt(3), rel=1e-9)
    t = d.mean() / (d.std(ddof=1) / math.sqrt(3))
    assert st["p"] == pytest.approx(2 * scipy.stats.t.sf(abs(t), 2), rel=1e-9)
    assert st["in_sd_a"] == pytest.approx(d.mean() / np.std(list(phi_a.values()), ddof=1), rel=1e-9)
    # z = 5 + phi in the synthetic records: the same paired differences
    assert out["paired"]["contact_number"]["mean"] == pytest.approx(d.mean(), rel=1e-6)
    assert out["paired"]["n_events_qualifying"]["mean"] == 0
    # events planned again from each record's own series: 6 in A, 6 in B, matched 3 + 1 + 1
    assert out["events"] == {"a": 6, "b": 6, "matched": 5, "same_selected": 2, "n": 3}
    assert [p["same_selected"] for p in out["pairs"]] == [True, False, True]
    # within tolerance 0, seed 1's shifted events are all different
    assert compare.compare_records(*files, frame_tolerance=0)["events"]["matched"] == 2
    assert out["costs"]["compression_fire_iterations"][:3] == (4.0, 3.0, 5.0)
    assert out["config_differences"] == {"compression.extrapolate": (True, False)}
    assert out["only_a"] == [] and out["only_b"] == [4]


def test_a_key_left_out_at_its_default_compares_at_the_default():
    """job_config leaves compression.extrapolate out at its default (false): the record of such a run reads
    False, not None, and two runs that differ only by naming the default do not differ."""
    assert jconfig.omitted_at_default()["compression.extrapolate"] is False
    a = {"compression": {"extrapolate": True, "dphi": 1e-4}}
    b = {"compression": {"dphi": 1e-4}}
    assert compare.config_differences(a, b) == {"compression.extrapolate": (True, False)}
    assert compare.config_differences(b, {"compression": {"extrapolate": False, "dphi": 1e-4}}) == {}
    assert compare.config_differences(b, {"compression": {"dphi": 2e-4}}) == {"compression.dphi": (1e-4, 2e-4)}


def test_records_of_different_sizes_or_no_common_seed_are_refused(tmp_path):
    a = write_record(tmp_path / "a" / "seed1.simulation.nc", 1, events=[10], phi=0.94)
    b = write_record(tmp_path / "b" / "seed1.simulation.nc", 1, events=[10], phi=0.94, n_atoms=128)
    c = write_record(tmp_path / "c" / "seed2.simulation.nc", 2, events=[10], phi=0.94)
    with pytest.raises(rec_io.RecordError, match="different system sizes"):
        compare.compare_records([a], [b])
    with pytest.raises(rec_io.RecordError, match="no seed in both"):
        compare.compare_records([a], [c])


def test_cli_records_against(tmp_path, capsys):
    a, b, _, _ = _folders(tmp_path)
    cli.main(["records", str(a), "--against", str(b), "--frame-tolerance", "1", "--format", "markdown"])
    text = capsys.readouterr().out
    assert "configuration differences: compression.extrapolate: True -> False" in text
    assert "6 in " in text and "5 the same within 1 frames" in text
    assert "| 2 | 250 600 | 250 900 | 600, 900 |" in text
