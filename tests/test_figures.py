"""Figures and report: every file exists, figure CSVs equal the ensemble tables, skipped systems are listed.

Two sources: a synthetic ensemble built here (fast; analysed, skipped and
missing-shear.nc systems, plus the no-event and no-system edge cases) and the
tiny workflow's real outputs (results/tiny/report if it exists, else the
``tiny_run`` fixture of test_simulation.py runs the workflow).
"""

from __future__ import annotations

import csv
from pathlib import Path

import netCDF4
import numpy as np
import pytest

from jampy.pipeline import ensemble

from jampy.report import figures

from jampy.report import markdown as report
from jampy.io.analysis_nc import DEFINITIONS
from jampy.geometry.box import Box
from jampy.pipeline.ensemble import SystemResult

from _tiny import TINY  # the tiny_run fixture lives in conftest.py

CFG = {
    "run_name": "synthetic",
    "system": {"n_particles": 40, "diameters": [1.0, 1.4]},
    "shear": {"dgamma": 1e-4, "gamma_final": 0.01},
    "analysis": {"T_max": 100, "T_report": [10, 50], "window": 0.002, "window_stride": 1, "n_rearrangers": 5,
                 "event_threshold": 1.1e-5, "n_lowest": 4, "n_extreme": 10, "spearman_top_fraction": 0.05},
}


# ---------------------------------------------------------------------------
# synthetic ensemble
# ---------------------------------------------------------------------------


def write_fake_shear(path, n, n_frames, seed):
    """A minimal shear.nc that ShearTrajectory reads (random positions in a sheared box)."""
    rng = np.random.default_rng(seed)
    L = np.sqrt(n * 0.9)
    with netCDF4.Dataset(path, "w") as nc:
        nc.createDimension("frame", None)
        nc.createDimension("atom", n)
        nc.createDimension("spatial", 3)
        types = np.where(np.arange(n) < n // 2, 1, 2)
        nc.createVariable("atom_types", "i4", ("atom",))[:] = types
        nc.createVariable("diameter", "f8", ("atom",))[:] = np.where(types == 1, 1.0, 1.4)
        c = nc.createVariable("coordinates", "f8", ("frame", "atom", "spatial"))
        bx = {k: nc.createVariable(k, "f8", ("frame",)) for k in ("box_lx", "box_ly", "box_xy")}
        for k in range(n_frames):
            xyz = np.zeros((n, 3))
            xyz[:, :2] = rng.uniform(-0.2 * L, 1.2 * L, (n, 2))  # partly outside the cell: must be wrapped
            c[k] = xyz
            bx["box_lx"][k], bx["box_ly"][k], bx["box_xy"][k] = L, L, 1e-4 * k * L


def synthetic_system(seed, n, n_frames, ok, rng, event_frame=None, negative_start=False):
    g = np.arange(n_frames) * 1e-4
    sigma = 1e-3 * (np.sin(40 * g + seed) + (-2 if negative_start else 0.5))
    pe = 0.05 + 1e-3 * g - 1e-4 * (g > 0.005)
    dpe = np.diff(pe)
    t = event_frame if event_frame is not None else n_frames // 2
    if ok:
        dpe[t] = -2e-4
    low = np.sort(rng.uniform(1e-4, 0.05, (n_frames, 4)), axis=1)
    low[t, 0] = -1e-6  # one unstable frame, to exercise the negative-omega marks
    r = SystemResult(path=Path(f"/nonexistent/seed{seed}/analysis.nc"), seed=seed,
                     status="ok" if ok else "skipped", reason="" if ok else "no PE drop with sigma_xy(t) >= 0",
                     event_frame=t if ok else -1, strain=g, shear_stress=sigma, potential_energy=pe, dpe=dpe,
                     d2min_mean=10 ** rng.uniform(-7, -2, n_frames - 1), lowest_omega2=low,
                     event_frames=np.array([3, t]), event_dstrain=np.array([np.nan, g[t] - g[3]]))
    if not ok:
        return r
    T = np.arange(1, 101, dtype=float)
    win = np.arange(t, max(-1, t - 21), -1)
    ns, nm = len(win), 2 * n
    w2 = np.sort(np.concatenate([[-1e-15, 1e-15], rng.uniform(1e-3, 3.0, nm - 2)]))
    rank_c = rng.uniform(0, 1, (2, 5, ns, 100)).astype(np.float32)
    rank_c[0, 0, -1] = np.nan  # a rattler rearranger in one snapshot
    t_opt = np.argmax(np.nan_to_num(rank_c, nan=-1), axis=-1).astype(float) + 1
    t_opt[0, 0, -1] = np.nan
    part = rng.dirichlet(np.ones(n))
    rat = np.zeros(n, dtype=np.int8)
    rat[0] = 1
    part[0] = 0.0
    r.data = {
        "T": T, "T_report": np.array([10, 50]), "participation": part, "rattler_event": rat,
        "d2min_event": 10 ** rng.uniform(-4, 0, n), "rearrangers": np.vstack([np.argsort(-part)[:5],
                                                                             rng.permutation(n)[:5]]),
        "omega2_event": w2, "extreme_participation": rng.dirichlet(np.ones(nm), (2, 2)),
        "snapshot_frame": win, "snapshot_dgamma": g[t] - g[win], "rank_c": rank_c,
        "rank_v": rng.uniform(0, 1, (2, 5, ns)), "t_opt": t_opt,
        "rank_c_opt": np.where(np.isnan(t_opt), np.nan, np.nanmax(np.nan_to_num(rank_c, nan=-1), axis=-1)),
        "c_report": 10 ** rng.uniform(1, 4, (ns, 2, n)), "vibrality": rng.uniform(1, 10, (ns, n)),
        "n_rattlers": np.ones(ns, dtype=int), "n_unstable": np.zeros(ns, dtype=int),
        "omega_c": float(np.sqrt(w2[2])), "omega2_c": float(w2[2]), "spearman": float(rng.uniform(-1, 1)),
    }
    from jampy.pipeline import events as jev

    opt = [jev.optimal_horizon(rank_c, T, ties=rule) for rule in jev.TIE_RULES]
    r.data.update(t_opt_rules=np.stack([o[0] for o in opt]), t_opt_tied=opt[0][2], t_opt=opt[0][0],
                  rank_c_opt=opt[0][1], mode_overlap=rng.uniform(0, 1, 4), critical_overlap=0.5,
                  max_overlap_mode=0, d2min_top_rattler=0, n_unstable_excluded=0,
                  strain_to_previous_event=float(g[t] - g[3]), t_opt_ties="first")
    r.data["c_report"][:, :, 0] = np.nan
    r.data["snapshot_dgamma"][np.abs(r.data["snapshot_dgamma"]) < 1e-15] = 0.0
    return r


def synthetic_summary(out_dir, systems):
    """What ensemble.summarise returns, from SystemResults (writes ranks.csv, t_opt.csv, systems.csv)."""
    rows, trows = ensemble.rank_curves(systems)
    ensemble.write_csv(out_dir / "ranks.csv", rows, ensemble.RANKS_COLUMNS)
    ensemble.write_csv(out_dir / "t_opt.csv", trows, ensemble.TOPT_COLUMNS)
    ensemble.write_csv(out_dir / "systems.csv", ensemble.system_rows(systems))
    good = [s for s in systems if s.ok]
    between = np.concatenate([s.event_dstrain[np.isfinite(s.event_dstrain)] for s in systems] or [np.zeros(0)])
    none = (np.nan, np.nan, 0)
    stats = {
        "n_systems": len(systems), "n_ok": len(good),
        "skipped": [(s.seed, s.reason) for s in systems if not s.ok],
        "omega_c": ensemble.mean_sem(np.array([s.data["omega_c"] for s in good])) if good else none,
        "strain_between_events": ensemble.mean_sem(between) if len(between) else none,
        "spearman": ensemble.mean_sem(np.array([s.data["spearman"] for s in good])) if good else none,
    }
    return {"systems": systems, "stats": stats, "ranks": rows, "t_opt": trows}


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def rank_subset(ranks, rearrangers, metrics):
    return [r for r in ranks if int(r["rearranger"]) in rearrangers and r["metric"] in metrics]


def canon(rows):
    return sorted(tuple(sorted(r.items())) for r in rows)


def check_outputs(out, names):
    assert names == figures.FIGURES
    for name in names:
        for ext in ("png", "pdf"):
            p = out / f"{name}.{ext}"
            assert p.exists() and p.stat().st_size > 1000, p
        assert list(out.glob(f"{name}_*.csv")), f"no CSV behind {name}"


def check_rank_csvs(out, t_report):
    """Figure CSVs for the rank curves are exactly the ranks.csv / t_opt.csv rows they plot."""
    ranks, topt = read_csv(out / "ranks.csv"), read_csv(out / "t_opt.csv")
    fig3_metrics = {f"c_T{T}" for T in t_report} | {"vibrality"}
    fig4_metrics = {"c_Topt", "vibrality"}
    for letter, d in zip("ab", DEFINITIONS):
        want3 = [r for r in rank_subset(ranks, {1}, fig3_metrics) if r["definition"] == d]
        got3 = read_csv(out / f"fig3_{letter}_{d}.csv")
        assert canon(got3) == canon(want3)
        want4 = [r for r in rank_subset(ranks, {1}, fig4_metrics) if r["definition"] == d]
        assert canon(read_csv(out / f"fig4_{letter}_{d}.csv")) == canon(want4)
    topt = [r for r in topt if r["selected"] == "1"]  # the figures show T_opt of the configured tie rule
    assert canon(read_csv(out / "fig4_c_t_opt.csv")) == canon([r for r in topt if int(r["rearranger"]) == 1])
    n_r = max([int(r["rearranger"]) for r in ranks] or [1])
    if n_r > 1:
        extra = set(range(2, n_r + 1))
        assert canon(read_csv(out / "figS4_ab_fig3.csv")) == canon(rank_subset(ranks, extra, fig3_metrics))
        assert canon(read_csv(out / "figS4_cd_fig4.csv")) == canon(rank_subset(ranks, extra, fig4_metrics))
        assert canon(read_csv(out / "figS4_e_t_opt.csv")) == canon([r for r in topt
                                                                     if int(r["rearranger"]) in extra])
    # and numerically (the fig3 numbers are what the ensemble computed)
    got = read_csv(out / "fig3_a_critical_mode.csv")
    for r in got:
        match = [q for q in ranks if all(q[k] == r[k] for k in ("definition", "rearranger", "metric", "dgamma"))]
        assert len(match) == 1
        for k in ("mean", "sem"):
            a, b = float(r[k]), float(match[0][k])
            assert (np.isnan(a) and np.isnan(b)) or a == b


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("figs")
    rng = np.random.default_rng(7)
    n, nf = CFG["system"]["n_particles"], 60
    systems = [synthetic_system(1, n, nf, True, rng), synthetic_system(2, n, nf, True, rng, event_frame=40),
               synthetic_system(3, n, nf, False, rng, negative_start=True), synthetic_system(4, n, nf, True, rng)]
    shear = {}
    for seed in (1, 2):  # seed 4 has no shear.nc: its snapshot panels must say so
        shear[seed] = tmp / f"shear{seed}.nc"
        write_fake_shear(shear[seed], n, nf, seed)
    out = tmp / "report"
    out.mkdir()
    summary = synthetic_summary(out, systems)
    names = figures.make_all(summary, CFG, shear, out, strict=True)
    report.write_report(summary, CFG, names, out)
    return out, names, summary


def test_synthetic_files(synthetic):
    out, names, _ = synthetic
    check_outputs(out, names)
    assert not (out / figures.ERRORS_FILE).exists()


def test_synthetic_rank_csvs_equal_ranks_csv(synthetic):
    check_rank_csvs(synthetic[0], [50, 10])


def test_synthetic_series_and_snapshot_csvs(synthetic):
    out, _, summary = synthetic
    best, worst = figures.best_worst(summary)
    rho = [s.data["spearman"] for s in summary["systems"] if s.ok]
    assert best.data["spearman"] == max(rho) and worst.data["spearman"] == min(rho)
    ser = read_csv(out / "fig1_a_shear_stress.csv")
    assert {int(r["seed"]) for r in ser} == {best.seed}
    assert np.allclose([float(r["shear_stress"]) for r in ser], best.shear_stress, rtol=1e-9)
    snap = read_csv(out / "fig1_e_snapshot_best_participation.csv")
    if best.seed in (1, 2):
        assert len(snap) == CFG["system"]["n_particles"]
        part = np.array([float(r["participation"]) for r in snap])
        rat = np.array([int(r["rattler"]) for r in snap], dtype=bool)
        assert np.isnan(part[rat]).all()
        assert np.allclose(part[~rat], best.data["participation"][~rat], rtol=1e-9)
        # positions wrapped into the sheared cell (fractional coordinates in [0, 1))
        with netCDF4.Dataset(out.parent / f"shear{best.seed}.nc") as nc:
            k = best.event_frame
            box = Box(float(nc["box_lx"][k]), float(nc["box_ly"][k]), float(nc["box_xy"][k]))
        s = box.to_fractional(np.array([[float(r["x"]), float(r["y"])] for r in snap]))
        assert (s > -1e-9).all() and (s < 1 + 1e-9).all()
    else:
        assert snap == []
    low = read_csv(out / "fig1_d_frequencies.csv")
    neg = [r for r in low if r["negative"] == "1"]
    assert neg and all(r["omega"] == "nan" for r in neg)
    dos = read_csv(out / "fig2_b_dos.csv")
    n_modes = sum(len(s.data["omega2_event"]) - 2 for s in summary["systems"] if s.ok)
    assert sum(int(r["count"]) for r in dos) == n_modes
    s1 = read_csv(out / "figS1_b_initial_stress.csv")
    assert len(s1) == len(summary["systems"])
    curves = read_csv(out / "figS1_a_stress_strain.csv")
    assert len(curves) == sum(len(s.strain) for s in summary["systems"])
    selected = {(int(r["seed"]), int(r["frame"])) for r in curves if r["event"] == "selected"}
    assert selected == {(s.seed, s.event_frame) for s in summary["systems"] if s.ok}
    thr = CFG["analysis"]["event_threshold"]
    for s in summary["systems"]:  # every non-negligible drop at sigma_xy >= 0 is marked, and nothing else
        marked = {int(r["frame"]) for r in curves if int(r["seed"]) == s.seed and r["event"]}
        expect = set(np.flatnonzero((-s.dpe > thr) & (s.shear_stress[:-1] >= 0)).tolist())
        if s.ok:
            expect.add(s.event_frame)
        assert marked == expect
    s2 = read_csv(out / "figS2_a_d2min_vs_dpe.csv")
    assert len(s2) == sum(len(s.dpe) for s in summary["systems"])


def test_synthetic_report(synthetic):
    out, names, summary = synthetic
    text = (out / "report.md").read_text()
    for name in names:
        assert f"({name}.png)" in text
    assert "skipped: **1**" in text
    assert "| 3 |" in text and "no PE drop with sigma_xy(t) >= 0" in text
    assert figures.NO_EVENT not in text.split("## Figures")[0]
    from jampy.config import config_hash

    assert config_hash(CFG) in text


def test_no_event_and_no_system(tmp_path):
    """Every figure and the report are written when no system (or none at all) has an event."""
    rng = np.random.default_rng(1)
    for label, systems in (("none_ok", [synthetic_system(s, 30, 20, False, rng) for s in (5, 6)]), ("empty", [])):
        out = tmp_path / label
        out.mkdir()
        summary = synthetic_summary(out, systems)
        names = figures.make_all(summary, CFG, {}, out, strict=True)
        check_outputs(out, names)
        report.write_report(summary, CFG, names, out)
        text = (out / "report.md").read_text()
        assert f"skipped: **{len(systems)}**" in text
        for s in systems:
            assert f"| {s.seed} |" in text
        if systems:
            assert figures.NO_EVENT in text


# ---------------------------------------------------------------------------
# the tiny workflow's real outputs
# ---------------------------------------------------------------------------


@pytest.mark.slow
def test_tiny_report(tiny_run):
    out = TINY / "report"
    cfg = tiny_run
    names = figures.FIGURES
    check_outputs(out, names)
    check_rank_csvs(out, sorted(cfg["analysis"]["T_report"], reverse=True))
    text = (out / "report.md").read_text()
    sysrows = read_csv(out / "systems.csv")
    skipped = [r for r in sysrows if r["status"] != "ok"]
    assert f"skipped: **{len(skipped)}**" in text
    for r in skipped:
        assert f"| {r['seed']} |" in text and r["reason"] in text
    for name in names:
        assert f"({name}.png)" in text
