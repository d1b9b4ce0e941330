"""Paired statistics (jampy.pipeline.paired) against independent references: the mean and SEM by hand, the
exact sign-flip distribution by enumeration, the binomial sign test by hand, and the committed records read
with netCDF4."""

from __future__ import annotations

import itertools
import math
import shutil
from pathlib import Path

import netCDF4
import numpy as np
import pytest

from jampy.pipeline import paired

ROOT = Path(__file__).resolve().parent.parent
#: the permutation p value of n <= 13 systems is exact (all 2^n sign patterns); the float mean of a pattern
#: equal to the observed one may differ by round-off, so patterns within this of it count as "as extreme"
P_EXACT = 1e-12


def _exact_sign_flip_p(d) -> float:
    d = np.asarray(d, float)
    obs = abs(d.mean())
    hits = total = 0
    for signs in itertools.product((1, -1), repeat=len(d)):
        total += 1
        hits += abs((d * signs).mean()) >= obs - 1e-12
    return hits / total


def _sign_test_p(k: int, n: int) -> float:
    """Two-sided binomial test at 1/2 by the doubling rule, computed from math.comb."""
    tail = sum(math.comb(n, i) for i in range(0, min(k, n - k) + 1)) / 2 ** n
    return min(1.0, 2 * tail)


def test_paired_matches_references():
    d = np.array([0.3, -0.1, 0.25, 0.4, 0.05, -0.02, 0.18, 0.22, np.nan])
    st = paired.paired(d)
    f = d[np.isfinite(d)]
    assert st.n == 8 and (st.n_pos, st.n_neg) == (6, 2)
    assert st.mean == pytest.approx(f.mean(), rel=1e-15)
    assert st.sem == pytest.approx(math.sqrt(((f - f.mean()) ** 2).sum() / 7 / 8), rel=1e-12)
    assert st.p_perm == pytest.approx(_exact_sign_flip_p(f), abs=P_EXACT)
    assert st.p_sign == pytest.approx(_sign_test_p(2, 8), rel=1e-12)


def test_paired_degenerate_inputs():
    assert paired.paired([]).n == 0 and math.isnan(paired.paired([]).mean)
    one = paired.paired([0.5])
    assert one.n == 1 and one.mean == 0.5 and math.isnan(one.sem) and math.isnan(one.p_perm)
    zero = paired.paired([0.0, 0.0, 0.0])
    assert zero.mean == 0 and zero.p_perm == 1.0 and zero.p_sign == 1.0


def test_paired_beats_unpaired_on_correlated_systems():
    """Two predictors that share each system's luck: the paired SEM is far below hypot(SEM_a, SEM_b)."""
    rng = np.random.default_rng(5)
    luck = rng.normal(0, 0.1, 23)
    a, b = 0.8 + luck + rng.normal(0, 0.005, 23), 0.79 + luck + rng.normal(0, 0.005, 23)
    st = paired.paired(a - b)
    unpaired = math.hypot(a.std(ddof=1), b.std(ddof=1)) / math.sqrt(23)
    assert st.sem < unpaired / 5
    assert st.p_perm < 0.01 < paired.ALPHA * 2


def test_claims_numbers_are_the_records(tmp_path):
    """The claims' numbers are those the committed records hold: the window mean of the top critical-mode
    particle's rank by c_i(T = 50), read with netCDF4, and the count of systems with a selected event."""
    rows = paired.claims(ROOT / "reproduction")
    by = {r.claim: r for r in rows}
    ok, total, wm = 0, 0, []
    for f in sorted((ROOT / "reproduction").glob("seed*.nc")):
        if not f.name[4:-3].isdigit():
            continue
        with netCDF4.Dataset(f) as nc:
            total += 1
            if nc.status != "ok":
                continue
            ok += 1
            T = list(np.asarray(nc["T"][:]))
            r = np.ma.filled(nc["rank_c"][0, 0, :, T.index(50)], np.nan)
            wm.append(np.nanmean(r))
    assert by["a selected event in 100 of 100 systems"].result.startswith(f"{ok} of {total}")
    top = by["the top critical-mode particle ranks > 0.875 by c_i(T = 50) for every dgamma <= 0.002"]
    assert f"window mean {np.mean(wm):.3f}" in top.result
    assert all(r.verdict in ("supported", "not supported", "consistent") for r in rows)
    assert len(rows) == 9


def _two_copies(tmp_path):
    """Two folders, a and b, each a copy of the committed records of seeds 1, 2 and 4."""
    src = sorted(f for f in (ROOT / "reproduction").glob("seed*.nc") if f.name[4:-3] in ("1", "2", "4"))
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    for f in src:
        shutil.copy(f, a / f.name)
        shutil.copy(f, b / f.name)
    return a, b


def test_compare_minima_pairs_by_seed(tmp_path):
    """The same records against themselves: every paired difference is 0; a copy with the Spearman rho raised by
    1e-3 in one of three systems: the event-frame difference is 1e-3 / 3, the others stay 0."""
    a, b = _two_copies(tmp_path)
    same = paired.compare_minima(a, a)
    assert same["seeds"] == [1, 2, 4]
    assert all(st.mean == 0 for st in same["event"].values())
    assert all(c["window"].mean == 0 for m in same["curves"].values() for d in m.values() for c in d.values())
    with netCDF4.Dataset(b / "seed2.nc", "a") as nc:
        nc.spearman = float(nc.spearman) + 1e-3
    cmp = paired.compare_minima(a, b)
    assert cmp["event"]["Spearman rho"].mean == pytest.approx(1e-3 / 3, rel=1e-9)
    assert cmp["event"]["omega_C"].mean == 0
    text = paired.format_minima(cmp, "markdown")
    assert "| omega_C |" in text and "| 2 |" in text
    assert all(c["max_shift_sem"] == 0 for m in same["curves"].values() for d in m.values() for c in d.values()
               if np.isfinite(c["max_shift_sem"]))


def test_curve_shift_in_units_of_the_curves_sem(tmp_path):
    """max_shift_sem: one system's rank curve raised by 0.01 at every cell (of three) moves the mean by 0.01 / 3;
    in units of A's SEM at each cell (std over the three systems / sqrt(3), by hand) its largest value."""
    a, b = _two_copies(tmp_path)
    with netCDF4.Dataset(b / "seed2.nc", "a") as nc:
        v = nc["rank_v"]
        v[:] = v[:] + np.float32(0.01)
    cmp = paired.compare_minima(a, b)
    got = cmp["curves"]["vibrality"]["critical_mode"][1]
    sys_a = sorted(paired._load(a), key=lambda s: s.seed)
    cur, _ = paired._curves(sys_a)
    _, st = cur["vibrality"]
    sem = np.nanstd(st[:, 0, 0], axis=0, ddof=1) / np.sqrt(np.isfinite(st[:, 0, 0]).sum(0))
    diff = np.where(np.isfinite(st[1, 0, 0]), 0.01 / 3, np.nan)  # seed 2 is the second system
    want = np.nanmax(np.abs(diff) / sem)
    assert got["max_shift_sem"] == pytest.approx(want, rel=1e-3)  # float32 ranks: 0.01 added at 1e-7 precision


def test_league_compares_every_predictor_with_the_leading_prediction():
    """league_paired.csv: per metric the leader is the best prediction (an in-sample horizon is never the leader)
    and each row is the paired difference of the per-system window means (by hand here)."""
    from jampy.pipeline.league import IN_SAMPLE, paired_against_leader
    from jampy.vocabulary import METRICS

    met = METRICS[0]
    seeds = [1, 2, 3, 4, 5]
    win = {("c_Topt", met): dict(zip(seeds, [0.99, 0.98, 0.97, 0.99, 0.98])),
           ("vibrality", met): dict(zip(seeds, [0.90, 0.85, 0.95, 0.80, 0.92])),
           ("c_T50", met): dict(zip(seeds, [0.91, 0.86, 0.97, 0.82, 0.91]))}
    table = [{"predictor": p, "metric": m, "window_mean": float(np.mean(list(v.values())))} for (p, m), v in win.items()]
    rows = paired_against_leader(table, win)
    assert {r["leader"] for r in rows} == {"c_T50"} and "c_Topt" in IN_SAMPLE
    by = {r["predictor"]: r for r in rows}
    d = np.array([win[("vibrality", met)][s] - win[("c_T50", met)][s] for s in seeds])
    assert by["vibrality"]["difference"] == pytest.approx(d.mean(), rel=1e-12)
    assert by["vibrality"]["paired_sem"] == pytest.approx(d.std(ddof=1) / math.sqrt(5), rel=1e-12)
    assert by["c_Topt"]["difference"] > 0
