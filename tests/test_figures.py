"""Figures and report: every file exists, figure CSVs equal the ensemble tables, skipped systems are listed.

Two sources: a synthetic ensemble built here (fast; analysed, skipped and
missing-shear.nc systems, plus the no-event and no-system edge cases) and the
tiny workflow's real outputs (results/tiny/report if it exists, else the
``tiny_run`` fixture of test_simulation.py runs the workflow). The layout tests build every
figure and check its width (journal columns), fonts, panel letters and titles, and that the markdown
holds no TeX.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import netCDF4
import numpy as np
import pytest
from _docs import generator
from _tiny import TINY  # the tiny_run fixture lives in conftest.py

from jampy import vocabulary
from jampy.geometry.box import Box
from jampy.io import tables
from jampy.pipeline import ensemble
from jampy.pipeline.ensemble import SystemResult
from jampy.report import figures
from jampy.report import markdown as report
from jampy.report.figs import style
from jampy.vocabulary import DEFINITIONS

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


def synthetic_system(seed, n, n_frames, ok, rng, event_frame=None, negative_start=False, n_r=5):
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
                     event_frames=np.array([3, t]), event_dstrain=np.array([np.nan, g[t] - g[3]]),
                     event_spearman=np.zeros(0), n_events_qualifying=2 if ok else 0,  # no per-event series
                     first_event_strain=float(g[3]), n_unconverged_frames=0, compression_unconverged_steps=0)
    if not ok:
        return r
    T = np.arange(1, 101, dtype=float)
    win = np.arange(t, max(-1, t - 21), -1)
    ns, nm = len(win), 2 * n
    w2 = np.sort(np.concatenate([[-1e-15, 1e-15], rng.uniform(1e-3, 3.0, nm - 2)]))
    rank_c = rng.uniform(0, 1, (2, n_r, ns, 100)).astype(np.float32)
    rank_c[0, 0, -1] = np.nan  # a rattler rearranger in one snapshot
    t_opt = np.argmax(np.nan_to_num(rank_c, nan=-1), axis=-1).astype(float) + 1
    t_opt[0, 0, -1] = np.nan
    part = rng.dirichlet(np.ones(n))
    rat = np.zeros(n, dtype=np.int8)
    rat[0] = 1
    part[0] = 0.0
    r.data = {
        "T": T, "T_report": np.array([10, 50]), "participation": part, "rattler_event": rat,
        "d2min_event": 10 ** rng.uniform(-4, 0, n), "rearrangers": np.vstack([np.argsort(-part)[:n_r],
                                                                             rng.permutation(n)[:n_r]]),
        "omega2_event": w2, "extreme_participation": rng.dirichlet(np.ones(nm), (2, 2)),
        "snapshot_frame": win, "snapshot_dgamma": g[t] - g[win], "rank_c": rank_c,
        "rank_v": rng.uniform(0, 1, (2, n_r, ns)), "t_opt": t_opt,
        "rank_c_opt": np.where(np.isnan(t_opt), np.nan, np.nanmax(np.nan_to_num(rank_c, nan=-1), axis=-1)),
        "c_report": 10 ** rng.uniform(1, 4, (ns, 2, n)), "vibrality": rng.uniform(1, 10, (ns, n)),
        "n_rattlers": np.ones(ns, dtype=int), "n_unstable": np.zeros(ns, dtype=int),
    }
    r.event = ensemble.EventSummary(omega_c=float(np.sqrt(w2[2])), omega2_c=float(w2[2]),
                                    spearman=float(rng.uniform(-1, 1)), critical_overlap=0.5,
                                    strain_to_previous_event=float(g[t] - g[3]), max_overlap_mode=0,
                                    d2min_top_rattler=0, n_unstable_excluded=0, t_opt_ties="first",
                                    frame_t_flow="not tested", frame_t_flow_steps=-1)
    from jampy.pipeline import events as jev

    opt = [jev.optimal_horizon(rank_c, T, ties=rule) for rule in vocabulary.TIE_RULES]
    r.data.update(t_opt_rules=np.stack([o[0] for o in opt]), t_opt_tied=opt[0][2], t_opt=opt[0][0],
                  rank_c_opt=opt[0][1], mode_overlap=rng.uniform(0, 1, 4))
    r.data["c_report"][:, :, 0] = np.nan
    r.data["snapshot_dgamma"][np.abs(r.data["snapshot_dgamma"]) < 1e-15] = 0.0
    # the every-event variables of the selected event alone (analysis.every_event off)
    d = r.data
    d.update(all_event_frame=np.array([t]), all_event_selected=np.ones(1, np.int8),
             all_event_dgamma=d["snapshot_dgamma"][None], all_event_snapshot_frame=d["snapshot_frame"][None],
             all_event_rearrangers=d["rearrangers"][None], all_event_rank_c=d["rank_c"][None],
             all_event_rank_v=d["rank_v"][None], all_event_rank_c_opt=d["rank_c_opt"][None],
             all_event_t_opt=d["t_opt"][None], all_event_flow=np.full(1, -2, np.int8),
             all_event_flow_steps=np.full(1, -1), all_event_flow_fall=np.full(1, np.nan))
    return r


def synthetic_summary(out_dir, systems):
    """What ensemble.summarise returns, from SystemResults (writes ranks.csv, t_opt.csv, systems.csv)."""
    rows, trows = ensemble.rank_curves(systems)
    tables.write_csv(out_dir / "ranks.csv", rows, ensemble.RANKS_COLUMNS)
    tables.write_csv(out_dir / "t_opt.csv", trows, ensemble.TOPT_COLUMNS)
    tables.write_csv(out_dir / "systems.csv", ensemble.system_rows(systems))
    good = [s for s in systems if s.ok]
    between = np.concatenate([s.event_dstrain[np.isfinite(s.event_dstrain)] for s in systems] or [np.zeros(0)])
    none = (np.nan, np.nan, 0)
    stats = {
        "n_systems": len(systems), "n_ok": len(good),
        "skipped": [(s.seed, s.reason) for s in systems if not s.ok],
        "omega_c": ensemble.mean_sem(np.array([s.event.omega_c for s in good])) if good else none,
        "strain_between_events": ensemble.mean_sem(between) if len(between) else none,
        "spearman": ensemble.mean_sem(np.array([s.event.spearman for s in good])) if good else none,
    }
    return {"systems": systems, "stats": stats, "ranks": rows, "t_opt": trows}


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def rank_subset(ranks, rearrangers, metrics):
    return [r for r in ranks if int(r["rearranger"]) in rearrangers and r["metric"] in metrics]


def canon(rows):
    return sorted(tuple(sorted(r.items())) for r in rows)


def check_outputs(out, names, formats=style.FORMATS):
    assert names == [f.name for f in figures.REGISTRY]
    for name in names:
        for ext in formats:
            p = out / f"{name}.{ext}"
            assert p.exists() and p.stat().st_size > 1000, p
        assert sorted(p.suffix[1:] for p in out.glob(f"{name}.*")) == sorted(formats), name
        assert list(out.glob(f"{name}_*.csv")), f"no CSV behind {name}"


def family(what: str) -> dict:
    """rearranger -> the name of the registry's figure drawing ``what`` ("figure 3") for it."""
    return {f.build.rearranger: f.name for f in figures.REGISTRY if getattr(f.build, "what", None) == what}


FIG3_NAMES, FIG4_NAMES = family("figure 3"), family("figure 4")


def check_rank_csvs(out, t_report):
    """Figure CSVs for the rank curves are exactly the ranks.csv / t_opt.csv rows they plot."""
    ranks, topt = read_csv(out / "ranks.csv"), read_csv(out / "t_opt.csv")
    topt = [r for r in topt if r["selected"] == "1"]  # the figures show T_opt of the configured tie rule
    t2 = [50, 10] if {50, 10} <= set(t_report) else list(t_report[:2])
    n_r = max([int(r["rearranger"]) for r in ranks] or [0])
    assert sorted(FIG3_NAMES) == sorted(FIG4_NAMES) == [1, 2, 3, 4, 5]  # the paper: rearrangers 1..5
    for rr in sorted(FIG3_NAMES):
        present = rr <= n_r or rr == 1
        letters = iter("abcd")
        for d in DEFINITIONS:  # figure 3: rows by definition, columns by horizon
            for T in t2:
                want = [r for r in rank_subset(ranks, {rr}, {f"c_T{T}", "vibrality"}) if r["definition"] == d]
                got = read_csv(out / f"{FIG3_NAMES[rr]}_{next(letters)}_T{T}_{d}.csv")
                assert canon(got) == canon(want if present else []), (rr, d, T)
        for lt, d in zip("ab", DEFINITIONS):
            want = [r for r in rank_subset(ranks, {rr}, {"c_Topt", "vibrality"}) if r["definition"] == d]
            assert canon(read_csv(out / f"{FIG4_NAMES[rr]}_{lt}_{d}.csv")) == canon(want if present else [])
        for lt, d in zip("cd", DEFINITIONS):
            want = [r for r in topt if int(r["rearranger"]) == rr and r["definition"] == d]
            got = read_csv(out / f"{FIG4_NAMES[rr]}_{lt}_t_opt_{d}.csv")
            assert canon(got) == canon(want if present else [])
    # and numerically (the fig3 numbers are what the ensemble computed)
    got = read_csv(out / f"fig3_a_T{t2[0]}_critical_mode.csv")
    for r in got:
        match = [q for q in ranks if all(q[k] == r[k] for k in ("definition", "rearranger", "metric", "dgamma"))]
        assert len(match) == 1
        for k in ("mean", "sem"):
            a, b = float(r[k]), float(match[0][k])
            assert (np.isnan(a) and np.isnan(b)) or a == b


#: dgamma indices where the fixture puts every system's T_opt (critical mode, rearranger 1) at 1 / at T_max
AT_ONE, AT_TMAX = 0, 5


def _event_spearman(s, rng):
    rho = rng.uniform(-1, 1, len(s.event_frames))
    rho[0] = np.nan  # not computed
    return rho


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("figs")
    rng = np.random.default_rng(7)
    n, nf = CFG["system"]["n_particles"], 60
    systems = [synthetic_system(1, n, nf, True, rng), synthetic_system(2, n, nf, True, rng, event_frame=40),
               synthetic_system(3, n, nf, False, rng, negative_start=True), synthetic_system(4, n, nf, True, rng)]
    for s in systems[:3]:  # the per-event Spearman series (seed 4 has none: read defensively)
        s.event_spearman = _event_spearman(s, rng)
    ok = [s for s in systems if s.ok]
    for s in ok:  # T_opt at the limits of 1..T_max: all systems at 1 at one dgamma, 2 of 3 at T_max at another
        s.data["t_opt_rules"][:, 0, 0, AT_ONE] = 1.0
    for s in ok[:2]:
        s.data["t_opt_rules"][:, 0, 0, AT_TMAX] = 100.0
    shear = {}
    for seed in (1, 2):  # seed 4 has no shear.nc: its snapshot panels must say so
        shear[seed] = tmp / f"shear{seed}.nc"
        write_fake_shear(shear[seed], n, nf, seed)
    out = tmp / "report"
    out.mkdir()
    summary = synthetic_summary(out, systems)
    (out / "fig1_z_stale.csv").write_text("x\n1\n")  # an earlier layout's panel: make_all removes it
    # PNG alone (CI time: the PDFs doubled this fixture's drawing); the default formats: test_default_formats_...
    with capture_saves() as built:  # kept for the layout tests (built_figures), which need not render them again
        names = figures.make_all(summary, CFG, shear, out, strict=True, formats=("png",))
    SYNTHETIC_FIGURES[:] = built
    report.write_report(summary, CFG, names, out)
    return out, names, summary


#: the Figure objects the synthetic ensemble's report saved (filled by the ``synthetic`` fixture)
SYNTHETIC_FIGURES: list = []


@contextlib.contextmanager
def capture_saves():
    """Collect (name, Figure) of every figure ``style.save`` writes inside the block."""
    built = []
    save = style.save
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(style, "save", lambda fig, out_dir, name: (built.append((name, fig)), save(fig, out_dir, name)))
        yield built


def test_synthetic_files(synthetic):
    out, names, _ = synthetic
    check_outputs(out, names, formats=("png",))
    assert not (out / figures.ERRORS_FILE).exists()
    assert not (out / "fig1_z_stale.csv").exists()


def test_every_figure_has_one_caption_file_that_both_reports_read():
    """Every registry figure has a title and one caption file; with its slots at their defaults (Snakemake's
    Jinja2 rendering) it is clean reStructuredText, and so is it filled in (jampy.report.html.caption_rst), the
    file rule report points its caption= at (written by jampy report into the run's report folder)."""
    import io

    from _tiny import ROOT
    from docutils.core import publish_parts
    from jinja2 import Environment

    rules = (ROOT / "rules" / "analysis.smk").read_text()
    # rule report hands Snakemake the caption that jampy report filled for the run (jampy.report.html)
    assert 'caption=os.path.abspath(f"{RES}/report/captions/{fig.name}.rst")' in rules
    # every figure through the registry: the rules name none (figures are fig<k>, figS<k> and every_event)
    assert not re.findall(r"\bfig(?:S?\d+)\b|every_event\.", rules) and "for fig in REGISTRY" in rules
    assert not list((ROOT / "rules" / "captions").glob("fig*.rst"))  # written once, in the package
    # one caption file per registry entry and none besides
    assert sorted(p.stem for p in figures.CAPTIONS.glob("*.rst")) == sorted(f.name for f in figures.REGISTRY)
    for fig in figures.REGISTRY:
        assert fig.title and fig.caption_file.exists(), fig.name
        assert (ROOT / "rules" / "../jampy/report/captions" / f"{fig.name}.rst").resolve() == fig.caption_file
        raw = fig.caption_file.read_text()
        rendered = Environment().from_string(raw).render(snakemake=None)
        assert rendered.strip() == figures.caption(fig.name), fig.name  # our slots = Jinja2's defaults
        warnings = io.StringIO()
        publish_parts(rendered, writer="html", settings_overrides={"warning_stream": warnings})
        assert not warnings.getvalue(), (fig.name, warnings.getvalue())
    caps = {f.name: figures.caption(f.name, {"systems": [], "ranks": [], "t_opt": [], "stats": {"n_ok": 0}}, CFG)
            for f in figures.REGISTRY}
    assert all(caps.values()) and not any("{{" in c for c in caps.values())
    from jampy.report.html import caption_rst

    for name, c in caps.items():  # the filled caption, as rule report hands it to Snakemake: clean too
        warnings = io.StringIO()
        publish_parts(caption_rst(c), writer="html", settings_overrides={"warning_stream": warnings})
        assert not warnings.getvalue(), (name, warnings.getvalue())
    paper = [f.name for f in figures.REGISTRY if f.section == "paper"]
    beyond = [f.name for f in figures.REGISTRY if f.section == "beyond"]
    assert figures.paper() == paper and paper[:16] == ["fig1", "fig2", "fig3", "fig4", *(f"figS{k}" for k in range(1, 13))]
    assert [f.name for f in figures.REGISTRY] == [*paper, *beyond] and "every_event" in beyond  # the paper's first


def test_synthetic_rank_csvs_equal_ranks_csv(synthetic):
    check_rank_csvs(synthetic[0], [50, 10])


def test_synthetic_series_and_snapshot_csvs(synthetic):
    out, _, summary = synthetic
    best, worst = figures.best_worst(summary)
    rho = [s.event.spearman for s in summary["systems"] if s.ok]
    assert best.event.spearman == max(rho) and worst.event.spearman == min(rho)
    assert best is not worst
    ser = read_csv(out / "fig1_a_shear_stress.csv")
    assert {int(r["seed"]) for r in ser} == {best.seed}
    assert np.allclose([float(r["shear_stress"]) for r in ser], best.shear_stress, rtol=1e-9)
    zoom = read_csv(out / "fig1_e_zoom.csv")
    frames = [int(r["frame"]) for r in zoom]
    assert best.event_frame in frames and best.event_frame + 1 in frames and len(frames) < len(best.strain)
    assert np.allclose([float(r["potential_energy"]) for r in zoom], best.potential_energy[frames], rtol=1e-9)
    for slug in ("f_snapshot_best_participation", "g_snapshot_best_d2min", "h_snapshot_worst_participation",
                 "i_snapshot_worst_d2min"):  # two systems analysed with shear.nc or not: two rows of snapshots
        assert (out / f"fig1_{slug}.csv").exists(), slug
    for sysm, slug in ((best, "f_snapshot_best_participation"), (worst, "h_snapshot_worst_participation")):
        snap = read_csv(out / f"fig1_{slug}.csv")
        if sysm.seed not in (1, 2):
            assert snap == []
            continue
        assert len(snap) == CFG["system"]["n_particles"]
        part = np.array([float(r["participation"]) for r in snap])
        rat = np.array([int(r["rattler"]) for r in snap], dtype=bool)
        assert np.isnan(part[rat]).all()
        assert np.allclose(part[~rat], sysm.data["participation"][~rat], rtol=1e-9)
        # positions wrapped into the sheared cell (fractional coordinates in [0, 1))
        with netCDF4.Dataset(out.parent / f"shear{sysm.seed}.nc") as nc:
            k = sysm.event_frame
            box = Box(float(nc["box_lx"][k]), float(nc["box_ly"][k]), float(nc["box_xy"][k]))
        s = box.to_fractional(np.array([[float(r["x"]), float(r["y"])] for r in snap]))
        assert (s > -1e-9).all() and (s < 1 + 1e-9).all()
    low = read_csv(out / "fig1_d_frequencies.csv")
    neg = [r for r in low if r["negative"] == "1"]
    assert neg and all(r["omega"] == "nan" for r in neg)
    dos = read_csv(out / "fig2_b_dos.csv")
    n_modes = sum(len(s.data["omega2_event"]) - 2 for s in summary["systems"] if s.ok)
    assert sum(int(r["count"]) for r in dos) == n_modes
    assert len(dos) == 100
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


def _bin_of(om, bins):
    """Brute force: the bin [lo, hi) holding omega (the last bin closed)."""
    for k in range(len(bins) - 1):
        if bins[k] <= om < bins[k + 1] or (k == len(bins) - 2 and om == bins[-1]):
            return k
    raise AssertionError(om)


def _extreme_by_bin(summary, bins, T, g):
    """Brute force: per bin, the list of (seed, value) of every kept mode of every analysed system."""
    per = [[] for _ in range(len(bins) - 1)]
    for s in summary["systems"]:
        if not s.ok:
            continue
        w2 = np.asarray(s.data["omega2_event"], dtype=float)
        trivial = set(np.argsort(np.abs(w2), kind="stable")[:2].tolist())
        q = [int(t) for t in s.data["T_report"]].index(T)
        for k, x in enumerate(w2):
            ep = float(s.data["extreme_participation"][q, g, k])
            if k in trivial or x < 0 or not np.isfinite(ep):
                continue
            per[_bin_of(np.sqrt(x), bins)].append((s.seed, ep))
    return per


def test_fig2_pooled_curve_is_the_pooled_mean_per_bin(synthetic):
    out, _, summary = synthetic
    for letter, T in (("c", 50), ("d", 10)):
        rows = read_csv(out / f"fig2_{letter}_extreme_T{T}.csv")
        bins = np.array([float(r["omega_lo"]) for r in rows if r["group"] == "high"]
                        + [float(rows[-1]["omega_hi"])])
        assert len(bins) == 101
        for g, gname in enumerate(("high", "low")):
            got = [r for r in rows if r["group"] == gname]
            assert len(got) == 100
            per = _extreme_by_bin(summary, bins, T, g)
            assert sum(len(p) for p in per) > 0
            for r, p in zip(got, per):
                assert int(r["n_modes"]) == len(p)
                assert int(r["n_systems"]) == len({seed for seed, _ in p})
                want = np.mean([v for _, v in p]) if p else np.nan
                a = float(r["mean"])
                assert (np.isnan(a) and np.isnan(want)) or np.isclose(a, want, rtol=1e-8), (T, gname, r)
    # S12: per-system bin means first, then the mean over the systems with modes in the bin
    rows = read_csv(out / "figS12_a_extreme_T50.csv")
    bins = np.array([float(r["omega_lo"]) for r in rows if r["group"] == "high"] + [float(rows[-1]["omega_hi"])])
    per = _extreme_by_bin(summary, bins, 50, 0)
    diff_seen = False
    for r, p in zip([r for r in rows if r["group"] == "high"], per):
        seeds = sorted({seed for seed, _ in p})
        means = [np.mean([v for sd, v in p if sd == seed]) for seed in seeds]
        want = np.mean(means) if means else np.nan
        a = float(r["mean"])
        assert (np.isnan(a) and np.isnan(want)) or np.isclose(a, want, rtol=1e-8)
        assert int(r["n_systems"]) == len(seeds)
        if p and not np.isclose(want, np.mean([v for _, v in p])):
            diff_seen = True
    assert diff_seen, "the fixture does not tell the pooled mean from the per-system mean"


def test_fig2_extreme_panel_floors_its_log_axis_and_marks_the_bins_below():
    """Panels (c, d): a bin mean far below the rest (one mode without weight, 1e-25 at N = 2500) sits on the
    lower limit, EXTREME_DECADES below the largest, as a triangle; without one the limit is matplotlib's."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from jampy.report.figs import fig2

    bins = np.linspace(0.0, 2.0, 6)
    high = {"group": "high", "color": "red", "mean": np.array([3e-2, 1e-3, 1e-4, 2e-4, 1e-25]),
            "n_modes": np.array([2, 9, 9, 9, 1]), "n_systems": np.array([2, 3, 3, 3, 1])}
    low = {"group": "low", "color": "blue", "mean": np.array([1e-4, 1e-4, np.nan, 2e-4, 3e-5]),
           "n_modes": np.array([2, 9, 0, 9, 1]), "n_systems": np.array([2, 3, 0, 3, 1])}
    fig, (ax, ax2) = plt.subplots(1, 2)
    rows = fig2.panel_extreme(ax, {"bins": bins, "T": 50, "kind": "pooled", "groups": [high, low]}, 10)
    floor = 3e-2 * 10.0 ** -fig2.EXTREME_DECADES
    assert np.isclose(ax.get_ylim()[0], floor, rtol=1e-12)
    tri = [ln for ln in ax.get_lines() if ln.get_marker() == "v"]
    assert len(tri) == 1 and tri[0].get_color() == "red"
    assert np.allclose(tri[0].get_xdata(), [1.8]) and np.allclose(tri[0].get_ydata(), [floor])
    assert [r["mean"] for r in rows if r["group"] == "high"][-1] == 1e-25, "the CSV keeps the true value"
    high["mean"] = np.array([*high["mean"][:4], 1e-6])
    fig2.panel_extreme(ax2, {"bins": bins, "T": 10, "kind": "pooled", "groups": [high, low]}, 10)
    assert not [ln for ln in ax2.get_lines() if ln.get_marker() == "v"]
    assert ax2.get_ylim()[0] < 1e-6
    plt.close(fig)
    # the captions state the constant as a literal (snakemake --report renders them without slot values)
    for name in ("fig2", "figS12"):
        assert f"is {fig2.EXTREME_DECADES} decades below" in (figures.CAPTIONS / f"{name}.rst").read_text(), name


def test_topt_limit_flags_exactly_at_the_limits(synthetic):
    from jampy.report.figs import fig4

    rows = [{"definition": "d2min", "rearranger": 1, "dgamma": 1e-4 * k, "mean": m, "sem": np.nan, "n_systems": 3}
            for k, m in enumerate([1.0, 2.0, 50.0, 99.0, 100.0, 1.0 + 1e-12])]
    flags = fig4.limit_flags(rows, None, 100)
    assert [(round(f["dgamma"], 12), f["limit"]) for f in flags] == [(0.0, "1"), (4e-4, "T_max"), (5e-4, "1")]
    per = {round(1e-4 * k, 12): np.array(v) for k, v in enumerate([[1, 1, 30, 40], [1, 30, 40, 50], [100, 100, 2],
                                                                   [100, np.nan, np.nan, 5]])}
    flags = fig4.limit_flags(rows[:4], per, 100)  # shares: 1/2 at 1; 1/4 at 1; 2/3 at T_max; 1/2 at T_max
    assert [(round(f["dgamma"], 12), f["limit"], f["n_values"]) for f in flags] == [
        (0.0, "1", 4), (2e-4, "T_max", 3), (3e-4, "T_max", 2)]
    # the figure: the fixture's T_opt at 1 (every system) and at T_max (2 of 3 systems) are flagged, and a
    # brute-force count over the systems finds no other flagged dgamma
    out, _, summary = synthetic
    got = read_csv(out / "fig4_c_t_opt_critical_mode_limits.csv")
    ok = [s for s in summary["systems"] if s.ok]
    grid = ok[0].data["snapshot_dgamma"]
    expect = {}
    for k, g in enumerate(grid):
        v = np.array([s.data["t_opt_rules"][0, 0, 0, k] for s in ok])
        v = v[np.isfinite(v)]
        lim = [name for name, x in (("1", 1.0), ("T_max", 100.0))
               if len(v) and (np.isclose(v.mean(), x) or np.mean(v == x) >= 0.5)]
        if lim:
            expect[round(float(g), 12)] = ", ".join(lim)
    assert {round(float(r["dgamma"]), 12): r["limit"] for r in got} == expect
    assert expect[round(float(grid[AT_ONE]), 12)] == "1" and expect[round(float(grid[AT_TMAX]), 12)] == "T_max"
    topt = read_csv(out / "fig4_c_t_opt_critical_mode.csv")
    assert {r["dgamma"] for r in got} <= {r["dgamma"] for r in topt}


def test_figS3_all_events(synthetic):
    out, _, summary = synthetic
    ev = read_csv(out / "figS3_b_event_spearman.csv")
    carrying = [s for s in summary["systems"] if len(getattr(s, "event_spearman", ())) == len(s.event_frames)]
    assert len(carrying) == 3  # seed 4 has none (an empty series, or no attribute at all)
    assert len(ev) == sum(len(s.event_frames) for s in carrying)
    assert {int(r["seed"]) for r in ev} == {s.seed for s in carrying}
    hist = read_csv(out / "figS3_b_histogram.csv")
    n_fin = sum(int(np.isfinite(s.event_spearman).sum()) for s in carrying)
    assert sum(int(r["count_all"]) for r in hist) == n_fin
    assert np.isclose(sum(float(r["fraction_all"]) for r in hist), 1.0)
    assert sum(int(r["count_selected"]) for r in hist) == sum(1 for s in summary["systems"] if s.ok)


def test_figS3_says_when_all_event_spearman_is_absent():
    import matplotlib.pyplot as plt

    from jampy.report.figs import figS3

    fig, ax = plt.subplots()
    assert figS3.panel_compare(ax, [{"seed": 1, "spearman": 0.3}], None) == []
    assert any(figS3.ABSENT in t.get_text() for t in ax.texts)
    plt.close(fig)
    assert figS3.all_event_rows({"systems": []}) is None


def test_log_colour_bars_have_more_than_two_ticks():
    from jampy.report.figs import style

    for lo, hi in ((12.0, 80.0), (3e-3, 0.4), (1e-6, 1.0), (1.0, 1.5)):
        t = style.log_ticks(lo, hi)
        assert len(t) >= 3 and t.min() >= lo * (1 - 1e-9) and t.max() <= hi * (1 + 1e-9), (lo, hi, t)


def test_synthetic_report(synthetic):
    out, names, summary = synthetic
    text = (out / "report.md").read_text()
    for name in names:
        assert f"({name}.png)" in text
    assert "skipped: **1**" in text
    assert "| 3 |" in text and "no PE drop with sigma_xy(t) >= 0" in text
    assert figures.NO_EVENT not in text.split("## Figures")[0]
    assert "paper's own SI was not available to check" in text
    assert "SEM undefined" not in text
    from jampy.config import config_hash

    assert config_hash(CFG) in text
    assert "League table of predictors" not in text  # no league.md given: no section pointing nowhere


def test_report_links_the_league_table_it_is_given(synthetic, tmp_path):
    out, names, summary = synthetic
    other = tmp_path / "elsewhere"
    other.mkdir()
    text = report.write_report(summary, CFG, names, other, league_md=out.parent / "lg" / "league.md").read_text()
    rel = Path(os.path.relpath(out.parent / "lg" / "league.md", other)).as_posix()
    assert "### League table of predictors" in text and f"[{rel}]({rel})" in text


def test_one_system_one_snapshot_row_and_missing_rearrangers(tmp_path):
    """One analysed system with 2 rearrangers: one row of fig1 snapshots; S5-S7, S9-S11 are text panels."""
    rng = np.random.default_rng(3)
    n, nf = 30, 40
    systems = [synthetic_system(8, n, nf, True, rng, n_r=2), synthetic_system(9, n, nf, False, rng, n_r=2)]
    shear = {8: tmp_path / "shear8.nc"}
    write_fake_shear(shear[8], n, nf, 8)
    out = tmp_path / "report"
    out.mkdir()
    summary = synthetic_summary(out, systems)
    for stale in ("fig1_h_snapshot_worst_participation.csv", "fig1_i_snapshot_worst_d2min.csv"):
        (out / stale).write_text("seed\n")
    (out / "fig1.pdf").write_bytes(b"%PDF stale")  # a format this report does not write: removed
    with capture_saves() as built:  # PNG only: the synthetic and tiny reports write the PDFs
        names = figures.make_all(summary, CFG, shear, out, strict=True, formats=("png",))
    check_page_layout(built)  # the text panels of the missing rearrangers too
    check_fonts(built)
    check_outputs(out, names, formats=("png",))
    best, worst = figures.best_worst(summary)
    assert best is worst and best.seed == 8
    assert len(read_csv(out / "fig1_f_snapshot_best_participation.csv")) == n
    assert (out / "fig1_g_snapshot_best_d2min.csv").exists()
    assert not list(out.glob("fig1_h_*.csv")) and not list(out.glob("fig1_i_*.csv"))
    check_rank_csvs(out, [50, 10])
    for name in ("figS4", "figS8"):  # rearranger 2 exists
        assert any(read_csv(p) for p in out.glob(f"{name}_*.csv")), name
    for name in ("figS5", "figS6", "figS7", "figS9", "figS10", "figS11"):
        csvs = list(out.glob(f"{name}_*.csv"))
        assert csvs and not any(read_csv(p) for p in csvs), name
    report.write_report(summary, CFG, names, out)
    text = (out / "report.md").read_text()
    assert "only one row of snapshots" in text
    assert "(n = 1)" in text and "SEM undefined" not in text
    assert text.count("a single system has no SEM") == 1


def test_no_event_and_no_system(tmp_path):
    """Every figure and the report are written when no system (or none at all) has an event."""
    rng = np.random.default_rng(1)
    for label, systems in (("none_ok", [synthetic_system(s, 30, 20, False, rng) for s in (5, 6)]), ("empty", [])):
        out = tmp_path / label
        out.mkdir()
        summary = synthetic_summary(out, systems)
        # no PDF (the synthetic and tiny reports write it); the empty report in SVG too, which report.md links
        formats = ("png", "svg") if label == "empty" else ("png",)
        with capture_saves() as built:
            names = figures.make_all(summary, CFG, {}, out, strict=True, formats=formats)
        check_page_layout(built)  # the "no data" panels too
        check_fonts(built)
        check_outputs(out, names, formats=formats)
        report.write_report(summary, CFG, names, out)
        text = (out / "report.md").read_text()
        assert ("[fig1.svg](fig1.svg); data: " in text) == (label == "empty") and ".pdf" not in text
        assert f"skipped: **{len(systems)}**" in text
        for s in systems:
            assert f"| {s.seed} |" in text
        if systems:
            assert figures.NO_EVENT in text
        assert read_csv(out / "figS3_b_event_spearman.csv") == []


def test_a_figure_added_to_the_registry_alone_reaches_every_output(tmp_path, monkeypatch):
    """A toy figure S13, one registry entry plus its caption file (a monkeypatched registry and caption folder,
    nothing else edited): make_all draws it with its panel CSV, report.md shows it in its place with its heading
    and filled caption, the filled caption for snakemake --report is written, and it is numbered among the
    paper's figures there and listed by the generated docs table."""
    import shutil

    caps = tmp_path / "captions"
    shutil.copytree(figures.CAPTIONS, caps)
    (caps / "figS13.rst").write_text('Analysed systems of the ensemble.{{ count | default(" The count: report.md.") }}\n')
    monkeypatch.setattr(figures, "CAPTIONS", caps)

    @style.styled
    def build(summary, cfg, shear_paths, out_dir, cache):
        fig, ax = style.subplots(1, 1, style.SINGLE_COLUMN_IN, 2.0)
        style.letter(ax, "a")
        n = summary["stats"]["n_ok"]
        ax.bar([0], [n])
        style.panel_csv(out_dir, "figS13", "a_count", [{"n_ok": n}], ["n_ok"])
        style.save(fig, out_dir, "figS13")

    def caption_values(summary, cfg):
        return {"count": f" {style.pl(summary['stats']['n_ok'], 'analysed system')}."}

    toy = figures.Figure("figS13", "Figure S13: a toy", build, caption_values)
    at = figures.paper().index("figS12") + 1
    monkeypatch.setattr(figures, "REGISTRY", (*figures.REGISTRY[:at], toy, *figures.REGISTRY[at:]))
    out = tmp_path / "report"
    out.mkdir()
    summary = synthetic_summary(out, [])
    names = figures.make_all(summary, CFG, {}, out, strict=True, formats=("png",))
    assert names[at] == "figS13" and figures.paper()[-1] == "figS13"
    assert read_csv(out / "figS13_a_count.csv") == [{"n_ok": "0"}] and (out / "figS13.png").stat().st_size > 1000
    report.write_report(summary, CFG, names, out)
    text = (out / "report.md").read_text()
    block = "### Figure S13: a toy\n\n![figS13](figS13.png)\n\nAnalysed systems of the ensemble. 0 analysed systems."
    assert block in text and text.index("### Figure S12") < text.index(block) < text.index("## Beyond the paper")
    assert "[figS13_a_count.csv](figS13_a_count.csv)" in text
    assert "0 analysed systems." in (out / "captions" / "figS13.rst").read_text()
    assert toy.report_labels == {"no.": f"{at + 1:02d}", "figure": "Figure S13: a toy"}
    assert "| `figS13` | Figure S13: a toy | Figures | Analysed systems of the ensemble. The count: report.md. |" \
        in generator().figures()


# ---------------------------------------------------------------------------
# the tiny workflow's real outputs
# ---------------------------------------------------------------------------


@pytest.mark.slow
def test_tiny_report(tiny_run):
    out = TINY / "report"
    cfg = tiny_run
    names = [f.name for f in figures.REGISTRY]  # the paper's figures, then the every-event figure
    # the formats of the configuration's report.formats (tests/config/tiny.yaml: png alone), no other
    assert tuple(cfg["report"]["formats"]) != style.FORMATS, "the tiny run checks a non-default report.formats"
    check_outputs(out, names, formats=tuple(cfg["report"]["formats"]))
    check_rank_csvs(out, sorted(cfg["analysis"]["T_report"], reverse=True))
    text = (out / "report.md").read_text()
    sysrows = read_csv(out / "systems.csv")
    skipped = [r for r in sysrows if r["status"] != "ok"]
    assert f"skipped: **{len(skipped)}**" in text
    for r in skipped:
        assert f"| {r['seed']} |" in text and r["reason"] in text
    for name in names:
        assert f"({name}.png)" in text
    # the gradient flow's verdicts on frame t, counted from systems.csv (and every analysed event's there)
    from jampy.io.analysis_nc import FLOW_CODES

    ok = [r for r in sysrows if r["status"] == "ok"]
    counts = ", ".join(f"{v} {n}" for v in FLOW_CODES if (n := sum(r["frame_t_flow"] == v for r in ok)))
    assert f"criteria): {counts} (of {len(ok)} analysed systems" in text
    n_events = sum(int(r["n_events_analysed"]) for r in ok)
    if n_events > len(ok):
        ev = {"minimum": sum(int(r["events_analysed_minima"]) for r in ok),
              "not a minimum": sum(int(r["events_analysed_not_minima"]) for r in ok)}
        assert f"of the {n_events} analysed events: " + ", ".join(f"{v} {n}" for v, n in ev.items() if n) in text
    # the workflow builds the league here, and report.md links it where it lies
    from jampy import config as jconfig

    assert jconfig.builds_league(cfg) and "[../league/league.md](../league/league.md)" in text
    assert (out / "../league/league.md").exists()


# ---------------------------------------------------------------------------
# journal layout: widths, fonts, panel letters, no titles, no TeX in the markdown
# ---------------------------------------------------------------------------

#: how far a figure (or a PNG's pixels / dpi) may be from a journal width [in]
WIDTH_TOLERANCE_IN = 0.02
#: the longest axes title (raw text, mathtext markup included): a short label telling panels apart
MAX_AXES_TITLE_CHARS = 40
#: TeX in markdown: math delimiters, commands, braced sub- and superscripts
TEX = re.compile(r"\$|\\[A-Za-z]+|[_^]\{")
LEAGUE_CFG = {"analysis": {"league": {"top_fraction": 0.05}}}


def journal_width(width_in):
    """The journal width (single or double column) ``width_in`` is, or None."""
    for w in (style.SINGLE_COLUMN_IN, style.DOUBLE_COLUMN_IN):
        if abs(width_in - w) <= WIDTH_TOLERANCE_IN:
            return w
    return None


def synthetic_league_result(rng, n_grid=6):
    """What jampy.pipeline.league.league_table returns, for the predictors of a two-horizon analysis."""
    from jampy.physics.predictors import names as predictor_names
    from jampy.vocabulary import METRICS

    names = ["c_T10", "c_T50", "c_Tbest_heldout", "c_Tbest_insample", "c_Topt", *predictor_names()]
    curves, table = [], []
    for name in names:
        for met in METRICS:
            m = rng.uniform(0.2, 1.0, n_grid) if not (name == "c_Topt" and met in ("auc", "precision")) \
                else np.full(n_grid, np.nan)
            curves += [{"predictor": name, "metric": met, "dgamma": 2e-4 * g, "mean": m[g], "sem": 0.05,
                        "n_systems": 3} for g in range(n_grid)]
            table.append({"predictor": name, "metric": met, "window_mean": float(np.mean(m)), "window_sem": 0.05,
                          "event_mean": float(m[0]), "event_sem": 0.05, "n_systems": 3, "chance": 0.5})
    return {"curves": curves, "table": table, "n_systems": 3, "softness": "softness scored on 3 of 3 systems",
            "predictors": names, "by_T": []}


@pytest.fixture(scope="module")
def built_figures(synthetic, tmp_path_factory, request):
    """Every figure builder's Figure objects (style.save captured): the synthetic ensemble, the every-event and
    league figures (with and without data), a placeholder."""
    from jampy.report.figs import every_event
    from jampy.report.figs import league as league_figure

    out, _, summary = synthetic
    built = list(SYNTHETIC_FIGURES)  # the synthetic ensemble's figures, as its report saved them
    assert built
    mp = pytest.MonkeyPatch()
    request.addfinalizer(mp.undo)
    save = style.save
    mp.setattr(style, "save", lambda fig, out_dir, name: (built.append((name, fig)), save(fig, out_dir, name)))
    base = tmp_path_factory.mktemp("layout")
    (base / "synthetic").mkdir()
    rng = np.random.default_rng(5)
    # (the one-system and no-system reports check their own figures' layout: the tests below)
    (base / "empty").mkdir()
    empty = synthetic_summary(base / "empty", [])
    every = dict(summary, ranks_all_events=[{**r, "n_events": 2} for r in summary["ranks"]  # the metrics it has
                                            if r["metric"] != "c_Topt_heldout"],
                 stats={**summary["stats"], "events_analysed": 9})
    every_event.figure(every, base / "synthetic")
    every_event.figure(dict(empty, stats={**empty["stats"], "events_analysed": 0}), base / "empty")
    league_figure.figure(synthetic_league_result(rng), LEAGUE_CFG, base / "league")
    league_figure.figure({"curves": [], "table": [], "n_systems": 0, "softness": "", "predictors": []},
                         LEAGUE_CFG, base / "league_empty")
    figures._placeholder(base / "empty", "fig1", "RuntimeError: a bug")
    return built


def test_every_figure_at_a_journal_width_without_suptitle(built_figures):
    """3.4 in (one column) or 7 in (two columns), never wider than 7.5 in; no figure title."""
    assert len(built_figures) >= len(figures.paper()) + 4
    check_page_layout(built_figures)


def check_page_layout(built):
    for name, fig in built:
        w, _ = fig.get_size_inches()
        assert w <= style.MAX_WIDTH_IN + WIDTH_TOLERANCE_IN, (name, w)
        assert journal_width(w), (name, w)
        assert not fig.get_suptitle(), (name, fig.get_suptitle())
        assert not [t.get_text() for t in fig.texts if t.get_text().strip()], name  # no figure-level text
        for ax in fig.axes:
            for loc in ("left", "center", "right"):
                assert len(ax.get_title(loc)) <= MAX_AXES_TITLE_CHARS, (name, ax.get_title(loc))


def test_every_text_at_least_the_minimum_font_and_one_kind_of_panel_letter(built_figures):
    """Tick labels, legends, annotations, colour-bar labels, panel letters, text panels: >= style.MIN_FONT_PT."""
    assert style.MIN_FONT_PT >= 7
    check_fonts(built_figures)
    fig, ax = style.subplots(1, 1, style.SINGLE_COLUMN_IN, 1.5)  # the check can fail: a drawn 6 pt tick label
    ax.tick_params(labelsize=6)
    fig.canvas.draw()
    with pytest.raises(AssertionError, match="planted"):
        check_fonts([("planted", fig)])


def check_fonts(built):
    import matplotlib.text
    for name, fig in built:  # every one was saved (style.save), so drawn: tick labels and offsets have their text
        texts = [t for t in fig.findobj(matplotlib.text.Text) if t.get_visible() and t.get_text().strip()]
        assert texts, name
        small = [(t.get_text(), t.get_fontsize()) for t in texts if t.get_fontsize() < style.MIN_FONT_PT - 1e-9]
        assert not small, (name, small)
        letters = [t for t in texts if t.get_fontweight() == "bold" and len(t.get_text()) == 1]
        for t in letters:
            assert t.get_text() in "abcdefghi" and t.get_fontsize() == style.LETTER_PT, (name, t.get_text())
        assert not [t.get_text() for t in texts if re.fullmatch(r"\([a-z]\)", t.get_text())], name


def test_figure_formats_are_checked_before_drawing(tmp_path):
    """An unknown format or one without PNG is refused (naming it) before any figure is drawn; the CLI says which
    option."""
    for bad, what in ((("png", "docx"), "docx"), (("pdf",), "'png' is required")):
        with pytest.raises(ValueError, match=re.escape(what)):
            figures.make_all(synthetic_summary(tmp_path, []), CFG, {}, tmp_path, strict=True, formats=bad)
    assert not list(tmp_path.glob("fig*")), "nothing drawn"
    assert style.check_formats([".PNG", "pdf", "png"]) == ("png", "pdf")
    r = subprocess.run([sys.executable, "-m", "jampy.cli", "report", "--config-json", json.dumps(CFG), "--analysis",
                        str(tmp_path / "none.nc"), "--out-dir", str(tmp_path / "r"), "--formats", "png", "docx"],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "--formats" in r.stderr and "docx" in r.stderr, r.stderr
    assert not (tmp_path / "r").exists()


def test_default_formats_write_png_and_pdf(tmp_path):
    """style.save outside any formats() block writes the default formats, PNG and PDF, each a real file of its
    kind; inside one, only those named."""
    import matplotlib.pyplot as plt

    assert style.FORMATS == ("png", "pdf")
    for name, block in (("default", contextlib.nullcontext()), ("png_only", style.formats(("png",)))):
        with block:
            fig, ax = plt.subplots(figsize=(style.SINGLE_COLUMN_IN, 2.0))
            ax.plot([0, 1], [0, 1])
            style.save(fig, tmp_path, name)
    assert (tmp_path / "default.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "default.pdf").read_bytes()[:5] == b"%PDF-"
    assert sorted(p.name for p in tmp_path.glob("png_only.*")) == ["png_only.png"]


def test_report_formats_key_is_checked_as_the_report_checks_formats():
    """report.formats: validation accepts what style.check_formats accepts (every format matplotlib writes, png
    among them) and refuses the rest naming the key; its default is the report's own."""
    import yaml
    from _tiny import ROOT

    from jampy import config as jconfig

    item = jconfig.schema()["properties"]["report"]["properties"]["formats"]
    assert tuple(item["default"]) == style.FORMATS
    base = yaml.safe_load((ROOT / "config.yaml").read_text())
    for fmts in (["png"], ["png", "pdf"], sorted(style.WRITABLE_FORMATS), ["pdf"], ["png", "docx"]):
        try:
            style.check_formats(fmts)
            ok = True
        except ValueError:
            ok = False
        if ok:
            assert jconfig.validate(jconfig.merge(base, {"report": {"formats": fmts}}))["report"]["formats"] == fmts
        else:
            with pytest.raises(jconfig.ConfigError, match=re.escape("report.formats")):
                jconfig.validate(jconfig.merge(base, {"report": {"formats": fmts}}))


def test_style_is_the_one_place_of_sizes():
    """Named widths and font minimum; a figure wider than the page is refused."""
    assert (style.SINGLE_COLUMN_IN, style.DOUBLE_COLUMN_IN, style.MAX_WIDTH_IN) == (3.4, 7.0, 7.5)
    fonts = [v for k, v in style.RC.items() if k == "font.size" or k.endswith(("labelsize", "titlesize", "fontsize"))]
    assert len(fonts) >= 6 and min(fonts) >= style.MIN_FONT_PT
    with pytest.raises(ValueError):
        style.figure(11.0, 4.0)
    import inspect

    from jampy.report.figs import every_event, fig1, fig2, fig3, fig4, figS1, figS2, figS3, league, ranks, snapshot

    for mod in (every_event, fig1, fig2, fig3, fig4, figS1, figS2, figS3, league, ranks, snapshot, figures):
        src = inspect.getsource(mod)
        assert "suptitle" not in src and "figsize" not in src, mod.__name__
        assert not re.findall(r"fontsize=\d", src), mod.__name__  # sizes come from style


def test_captions_carry_what_the_figures_no_longer_say(synthetic):
    """The seeds, frames, counts that were figure titles are in report.md's captions."""
    from jampy.report.figs import fig1, figS2

    out, _, summary = synthetic
    text = (out / "report.md").read_text()
    best, worst = figures.best_worst(summary)
    zoom = fig1.zoom_frames(fig1.series_data(best))
    assert f"frames t = {best.event_frame}, t+1" in text and f"covers frames {zoom[0]}..{zoom[-1]}" in text
    assert f"seed {worst.seed} (the lowest" in text and f"at frame t = {worst.event_frame}" in text
    n_pairs = figS2.n_pairs(figS2.pairs_data(summary["systems"], CFG["analysis"]["event_threshold"]))
    assert f"{n_pairs} frame pairs of 4 systems" in text
    n_modes = sum(len(s.data["omega2_event"]) - 2 for s in summary["systems"] if s.ok)
    assert f"{n_modes} non-trivial modes of 3 analysed systems" in text
    assert "Systems per point: n = " in text and "4 systems, curves offset by" in text
    assert "Panel (b): " in text and "events with a finite Spearman correlation in 3 systems" in text


def test_markdown_without_tex(synthetic, tmp_path):
    """report.md and league.md: Unicode or plain words, never $...$ or TeX commands."""
    from jampy.report.figs import league as league_figure

    out, _, _ = synthetic
    text = (out / "report.md").read_text()
    assert not TEX.findall(text), TEX.findall(text)[:5]
    res = synthetic_league_result(np.random.default_rng(2))
    md = league_figure.markdown(res, LEAGUE_CFG, tmp_path).read_text()
    assert not TEX.findall(md), TEX.findall(md)[:5]
    assert "c_i(T_opt) (ranks only)" in md and "c_i(T*), T* held out" in md
    lead = league_figure.leaders(res)
    assert set(lead) == {m for m, _ in league_figure.PANELS} and not set(lead.values()) & set(league_figure.IN_SAMPLE)
    for met, name in lead.items():  # the highest window mean of the table's rows, as league.md says
        rows = [r for r in res["table"] if r["metric"] == met and r["predictor"] not in league_figure.IN_SAMPLE]
        assert name == max(rows, key=lambda r: r["window_mean"])["predictor"]


@pytest.mark.slow
def test_tiny_pngs_at_journal_widths_and_markdown_without_tex(tiny_run):
    """Every PNG the tiny run writes (report and league) is 3.4 or 7 in wide at its dpi; no TeX in the markdown."""
    from PIL import Image

    pngs = sorted((TINY / "report").glob("*.png")) + sorted((TINY / "league").glob("*.png"))
    assert {p.stem for p in pngs} >= {*figures.paper(), "every_event", "league"}
    for p in pngs:
        with Image.open(p) as im:
            dpi = im.info.get("dpi", (style.DPI,))[0]
            w = im.size[0] / dpi
        assert w <= style.MAX_WIDTH_IN + WIDTH_TOLERANCE_IN and journal_width(w), (p.name, w)
    for md in (TINY / "report" / "report.md", TINY / "league" / "league.md"):
        found = TEX.findall(md.read_text())
        assert not found, (md.name, found[:5])


def test_caption_counts_the_systems_of_the_drawn_curves_only():
    """Figures 3 and 4 count the systems behind the curves they draw: the held-out T_opt rank has none at
    dgamma = 0 (no other half to take T_opt from), which is not drawn there and must not make 'n = 0..2'."""
    from jampy.report.figs import fig3, fig4

    systems = [synthetic_system(1, 20, 50, True, np.random.default_rng(0))]
    n_at = {"c_T50": (2, 2), "c_T10": (2, 2), "vibrality": (1, 2), "c_Topt": (2, 2), "c_Topt_heldout": (0, 2)}
    rows = [{"definition": d, "rearranger": 1, "metric": m, "dgamma": g, "mean": 0.9, "sem": 0.01, "n_systems": n[i]}
            for d in DEFINITIONS for m, n in n_at.items() for i, g in enumerate((0.0, 1e-5))]
    summary = {"systems": systems, "ranks": rows, "t_opt": []}
    assert fig3.figure("fig3", 1)[1](summary, CFG)["systems"] == " Systems per point: n = 1..2."
    assert fig4.figure("fig4", 1)[1](summary, CFG)["systems"] == " Systems per point: n = 1..2."
    n_at["vibrality"] = (2, 2)
    rows = [dict(r, n_systems=n_at[r["metric"]][0 if r["dgamma"] == 0 else 1]) for r in rows]
    summary["ranks"] = rows
    assert fig3.figure("fig3", 1)[1](summary, CFG)["systems"] == " Systems per point: n = 2."
    assert fig4.figure("fig4", 1)[1](summary, CFG)["systems"] == " Systems per point: n = 2."


#: mean absolute RGB difference (of 255) between a figure and its web copy scaled back: measured 2.1 for the
#: plot below, against 13.6 for a blank white image in its place (the check can fail)
WEB_COPY_MEAN_DIFF = 5.0


def test_web_copy_is_smaller_and_looks_the_same(tmp_path):
    """style.web_copy: 2/3 of the size in a 256-colour palette, fewer bytes, and the same picture (the
    copy scaled back differs from the original by little in mean, line art on white)."""
    import matplotlib

    matplotlib.use("Agg")
    from PIL import Image

    from jampy.report.figs import style

    fig, ax = style.subplots(1, 1, style.SINGLE_COLUMN_IN, 2.5)
    x = np.linspace(0, 1, 200)
    for k in range(4):
        ax.plot(x, np.sin(6 * x + k), label=f"k = {k}")
    ax.legend()
    with style.formats(["png"]):
        style.save(fig, tmp_path, "f")
    out = style.web_copy(tmp_path / "f.png", tmp_path / "small.png")
    with Image.open(tmp_path / "f.png") as a, Image.open(out) as b:
        assert b.mode == "P" and b.size == (round(a.width * 2 / 3), round(a.height * 2 / 3))
        back = np.asarray(b.convert("RGB").resize(a.size), float)
        assert np.abs(back - np.asarray(a.convert("RGB"), float)).mean() < WEB_COPY_MEAN_DIFF
    assert out.stat().st_size < (tmp_path / "f.png").stat().st_size
    with pytest.raises(ValueError, match="colours 300"):
        style.web_copy(tmp_path / "f.png", tmp_path / "x.png", colours=300)
