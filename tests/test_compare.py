"""Two folders of records compared seed by seed (jampy.pipeline.compare, ``jampy records A --against B``).

Oracles: a brute-force maximum bipartite matching (scipy's linear_sum_assignment) for the event
matching; for the paired statistics, synthetic records whose differences are set by hand, the
paired t statistic written out from its definition and scipy's Student t distribution.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.optimize
import scipy.stats

from jampy import cli
from jampy.io import record as rec_io
from jampy.pipeline import compare

#: frames of a synthetic shear (gamma = 0 .. 0.01 in steps of 1e-5, as the paper's)
N_FRAMES = 1001
#: PE drop of every synthetic event (eps): far above the default event_threshold (1.1e-5)
DROP = 1e-3


def _shear(events):
    """A stress-strain series with PE drops of DROP after each frame t in ``events``, sigma_xy > 0."""
    strain = np.linspace(0.0, 0.01, N_FRAMES)
    pe = 0.5 * strain**2 * 1e3
    for t in events:
        pe[t + 1:] -= DROP
    return {"strain": strain, "shear_stress": 1e-4 + 0.05 * strain, "potential_energy": pe,
            "pressure": np.full(N_FRAMES, 0.02), "fire_iterations": np.full(N_FRAMES, 100),
            "converged": np.ones(N_FRAMES, dtype="i1")}


def _record(path, seed, *, events, phi, n_atoms=64, extrapolate=True, iterations=1000, config_hash="h1"):
    sel = max(events) if events else -1
    attrs = {"record_stage": "simulation", "seed": seed, "n_atoms": n_atoms, "run_name": "synthetic",
             "config": json.dumps({"compression": {"extrapolate": extrapolate}}), "config_hash": config_hash,
             "status": "ok", "reason": "", "event_frame": sel, "n_events_qualifying": len(events),
             "first_event_strain": 1e-5 * min(events) if events else math.nan,
             "phi": phi, "pressure_0": 0.02, "shear_stress_0": 1e-4, "contact_number": 5.0 + phi,
             "rattler_fraction": 0.0, "shear_modulus": 0.05, "compression_steps": 10,
             "compression_fire_iterations": iterations, "shear_fire_iterations": 500,
             **dict.fromkeys(rec_io.COST, 1.0), "event_dpe": -DROP if events else math.nan}
    return rec_io.write(path, attrs=attrs, shear=_shear(events))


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
        _record(a / f"seed{s}.simulation.nc", s, events=ev_a[s], phi=phi_a[s], iterations=2000)
        _record(b / f"seed{s}.simulation.nc", s, events=ev_b[s], phi=phi_a[s] + shift[s], extrapolate=False,
                iterations=2000 * (2 + s), config_hash="h2")
    _record(b / "seed4.simulation.nc", 4, events=[500], phi=0.94, extrapolate=False, config_hash="h2")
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


def test_records_of_different_sizes_or_no_common_seed_are_refused(tmp_path):
    a = _record(tmp_path / "a" / "seed1.simulation.nc", 1, events=[10], phi=0.94)
    b = _record(tmp_path / "b" / "seed1.simulation.nc", 1, events=[10], phi=0.94, n_atoms=128)
    c = _record(tmp_path / "c" / "seed2.simulation.nc", 2, events=[10], phi=0.94)
    with pytest.raises(rec_io.RecordError, match="different system sizes"):
        compare.compare_records([a], [b])
    with pytest.raises(rec_io.RecordError, match="no seed in both"):
        compare.compare_records([a], [c])


def test_cli_records_against(tmp_path, capsys):
    a, b, _, _ = _folders(tmp_path)
    cli.main(["records", str(a), "--against", str(b), "--frame-tolerance", "1"])
    text = capsys.readouterr().out
    assert "configuration differences: compression.extrapolate: True -> False" in text
    assert "6 in " in text and "5 the same within 1 frames" in text
    assert "| 2 | 250 600 | 250 900 | 600, 900 |" in text
