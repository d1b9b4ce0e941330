"""report.md: a one-page summary of an ensemble run with its figures.

:func:`write_report` states the ensemble (systems, analysed, every skipped
system with its reason), the run parameters, provenance (configuration hash,
software versions), the headline statistics (<omega_C>, strain between
events, Spearman) and the ranks of the first rearranger at dgamma = 0 and at
the largest dgamma, and shows every figure with a caption and links to the
CSVs behind its panels.
"""

from __future__ import annotations

import importlib.metadata as md
import platform
from pathlib import Path

import netCDF4
import numpy as np

from jampy.report import figures as jfig
from jampy.report.figs import fig1, fig2, figS1, figS2, figS3, ranks, style
from jampy.vocabulary import DEFINITIONS
from jampy.config import config_hash, simulation_hash

PACKAGES = ("jampy", "lammps", "numpy", "scipy", "matplotlib", "netCDF4")


def _version(pkg):
    try:
        return md.version(pkg)
    except md.PackageNotFoundError:
        return "not installed"


def _num(x, digits=4):
    x = float(x)
    if not np.isfinite(x):
        return "n/a"
    return f"{x:.{digits}g}"


def _msn(m, s, n, digits=4):
    """'mean ± sem (n = n)'; the SEM is undefined for n < 2."""
    n = int(np.asarray(n))
    if n == 0:
        return "n/a (n = 0)"
    m, s = float(np.asarray(m)), float(np.asarray(s))
    if np.isfinite(s):
        return f"{_num(m, digits)} ± {_num(s, 2)} (n = {n})"
    return f"{_num(m, digits)} (n = {n})"  # one system: no SEM (the report says so once, in the ensemble section)


def _recorded(systems):
    """Distinct provenance attributes recorded in the analysis files."""
    out = {"config_hash": set(), "jampy_version": set(), "lammps_version": set()}
    for s in systems:
        try:
            with netCDF4.Dataset(s.path) as nc:
                for k in out:
                    if k in nc.ncattrs():
                        out[k].add(str(nc.getncattr(k)))
        except (OSError, AttributeError):
            continue
    return {k: sorted(v) for k, v in out.items()}


def _rank_table(summary, t_rep):
    rows = [r for r in summary.get("ranks", []) if int(r["rearranger"]) == 1]
    trows = [r for r in summary.get("t_opt", []) if int(r["rearranger"]) == 1]
    if not rows:
        return [f"_{jfig.NO_EVENT}: no rank curves._"]
    grid = sorted({float(r["dgamma"]) for r in rows})
    g0, g1 = grid[0], grid[-1]
    metrics = [(f"c_T{T}", f"r_c(T = {T})") for T in t_rep] + [
        ("c_Topt", "r_c(T_opt)"), ("c_Topt_heldout", "r_c(T_opt held out)"), ("vibrality", "r_v")]

    def cell(rs, g):
        hit = [r for r in rs if abs(float(r["dgamma"]) - g) <= 1e-12]
        return _msn(hit[0]["mean"], hit[0]["sem"], hit[0]["n_systems"], 3) if hit else "n/a"

    lines = [f"| rearranger 1 | quantity | dgamma = {_num(g0)} | dgamma = {_num(g1)} |",
             "| --- | --- | --- | --- |"]
    for d in DEFINITIONS:
        dl = "top critical-mode particle" if d == "critical_mode" else "top D2min particle"
        for metric, label in metrics:
            rs = [r for r in rows if r["definition"] == d and r["metric"] == metric]
            if rs:
                lines.append(f"| {dl} | <{label}> | {cell(rs, g0)} | {cell(rs, g1)} |")
        for rule in sorted({r.get("tie_rule", "first") for r in trows}, key=lambda x: "0" if x == "first" else x):
            rs = [r for r in trows if r["definition"] == d and r.get("tie_rule", "first") == rule]
            sel = " (selected)" if rs and int(rs[0].get("selected", 1)) else ""
            if rs:
                lines.append(f"| {dl} | <T_opt> (tau), ties: {rule}{sel} | {cell(rs, g0)} | {cell(rs, g1)} |")
    return lines


def _fig1_facts(summary, n_ok):
    """The data-dependent sentences of figure 1's caption: the systems shown, the frames of the zoom and snapshots."""
    f = fig1.caption_facts(summary)
    shown, zoom = f["series"], f["zoom"]
    if shown is None:
        return f"No systems, so every panel says so (\"no systems\", \"{jfig.NO_EVENT}\")."
    best = f["rows"][0][1]
    if best is None:
        why = f" (not analysed: {shown.reason})" if shown.reason else ""
        return (f"No system has a selected event, so the event-dependent panels say \"{jfig.NO_EVENT}\". "
                f"Panels (a)-(e) show the series of seed {shown.seed}{why} instead.")
    t = shown.event_frame
    highest = "" if f["same"] else ", the highest of the analysed systems"
    out = (f"Shown in (a)-(e): seed {shown.seed} (Spearman rho = {_num(shown.data['spearman'], 3)}{highest}), its "
           f"selected event at frames t = {t}, t+1 (gamma_t = {_num(shown.strain[t])}); the zoom (e) covers frames "
           f"{zoom[0]}..{zoom[-1]} (sigma_xy: circles, PE: squares). ")
    if f["same"]:
        why = "only one system was analysed" if n_ok == 1 else "no analysed system has a finite Spearman correlation"
        return out + (f"Snapshots (f, g): seed {best.seed} at frame t = {best.event_frame}; {why}, so the best and "
                      "worst Spearman systems are the same and only one row of snapshots (f, g) is drawn.")
    worst = f["rows"][1][1]
    return out + (f"Snapshots (f, g): seed {best.seed} (best Spearman) at frame t = {best.event_frame}; (h, i): "
                  f"seed {worst.seed} (the lowest, rho = {_num(worst.data['spearman'], 3)}) at frame t = "
                  f"{worst.event_frame}.")


def _fig2_facts(summary):
    """Figure 2's counts: systems and modes in the density of states, negative omega^2 left out, the snapshot."""
    ok = [s for s in summary.get("systems", []) if s.ok]
    bins = fig2.omega_bins(ok) if ok else None
    if bins is None:
        return f"No analysed spectrum: panels (b)-(g) say \"{jfig.NO_EVENT}\"."
    d = fig2.dos_data(ok, bins)
    neg = f"; {d['n_negative']} modes with omega^2 < 0 left out" if d["n_negative"] else ""
    best, _ = jfig.best_worst(summary)
    return (f"Panels (b)-(d): {d['n_modes']} non-trivial modes of {style.pl(d['n_systems'], 'analysed system')} at "
            f"their frame t{neg}. Snapshots (e-g): seed {best.seed} at frame t = {best.event_frame}.")


def _ensemble_size(summary, rearranger):
    n = ranks.n_systems_text(summary, rearranger)
    return f" Systems per point: {n}." if n else ""


def _captions(summary, cfg, t_rep):
    a = cfg.get("analysis", {})
    systems = summary.get("systems", [])
    n_ok = sum(1 for s in systems if s.ok)
    shown = _fig1_facts(summary, n_ok)
    s1 = figS1.caption_facts(summary, cfg)
    s1_text = (f" {style.pl(s1['n'], 'system')}, curves offset by {_num(s1['offset'], 2)} eps/d^2; "
               f"{s1['n_negative']} of {s1['n']} start with sigma_xy < 0." if s1["n"] else " No systems.")
    pairs = figS2.pairs_data(systems, float(a.get("event_threshold", 1.1e-5)))
    s3 = figS3.caption_facts(summary)
    s3_text = (f" Panel (b): {s3['n_events']} events with a finite Spearman correlation in "
               f"{style.pl(s3['n_systems'], 'system')}, against the selected events of {n_ok}."
               if s3 else "")
    T2 = jfig.fig2_T(t_rep)
    T2s = " and ".join(f"T = {T}" for T in T2)
    n_r = a.get("n_rearrangers", 5)
    t_max = a.get("T_max", 100)

    def later(fig, r):
        miss = f" The analysis has {n_r} rearrangers per definition (analysis.n_rearrangers), so this figure is " \
               "a text panel saying so." if r > n_r else ""
        return (f"Figure {fig} for the rearranger ranked {r} by each definition (panels as in figure {fig})."
                f"{miss or _ensemble_size(summary, r)}")

    caps = {
        "fig1": ("Strain series of one system: (a) shear stress sigma_xy, (b) potential energy, "
                 "(c) <D2min>(t, t+1) over all particles (plotted at gamma_t) and (d) the lowest "
                 f"{a.get('n_lowest', 4)} non-trivial eigenfrequencies omega = sqrt(omega^2) of the dynamical "
                 "matrix (rattlers removed; red triangles: frames with omega^2 < 0, omega left out; legend outside "
                 "the axes). The dashed red line (and the shaded step, one strain step wide) marks the selected "
                 "event (t, t+1), the largest PE drop with sigma_xy(t) >= 0; (e) zoom on sigma_xy (left axis) "
                 "and PE (right axis) over the frames around it. (f-i) The packing at frame t, disks at true size "
                 "in the periodic sheared cell, coloured by the participation |e_i,C|^2 in the critical mode and "
                 "by D2min over the event (log colour scale; high values dark red); rattlers grey; the top "
                 f"{n_r} particles of the matching definition ringed black and white. " + shown),
        "fig2": ("(a) The controllability weight alpha(omega, T) of a mode for T = 1..50: T + T^3/3 at low "
                 "omega, T (1 + 1/omega^2)/2 at high omega, so soft modes dominate c_i(T) and do so more strongly "
                 "at long horizons. (b) Density of states at frame t, over all analysed systems, the two "
                 "translations left out, 100 linear omega bins. (c, d) Mean |e_i,omega|^2 over the "
                 f"{a.get('n_extreme', 10)} highest- (red) and lowest- (blue) controllability particles ({T2s}) "
                 "on the bins of (b), pooling the modes of all analysed systems per bin as the paper does (the "
                 "per-system mean +- SEM is figure S12). (e-g) The shown system of figure 1 at frame t coloured "
                 f"by critical-mode participation and by c_i(T) at {T2s} (log colour scale, high c red, low c "
                 "blue); the top critical-mode particles are ringed. " + _fig2_facts(summary)),
        "fig3": ("Mean normalised rank (1 = highest in the packing, 0 = lowest; 0.5 = chance, dotted) of the "
                 f"rearranging particle by average controllability c_i(T) at {T2s} (one colour per horizon) and "
                 "by vibrality (black dashed, open squares), versus the strain dgamma before the event: (a, b) "
                 "the top critical-mode particle, (c, d) the top D2min particle; bands: SEM over systems."
                 + _ensemble_size(summary, 1)),
        "fig4": ("(a, b) Rank of the rearranging particle at its optimal horizon T_opt (the T in 1.."
                 f"{t_max} that ranks it highest, chosen per system and snapshot; purple) and its vibrality rank "
                 "(black dashed, drawn on top) for the top critical-mode and the top D2min particle; (c, d) the "
                 f"mean optimal horizon <T_opt> (tie rule analysis.t_opt_ties = {a.get('t_opt_ties', 'first')}) "
                 f"for each definition, the search range 1..{t_max} dashed; red crosses flag a dgamma where "
                 "<T_opt> is at 1 or T_max or at least half of the systems' T_opt are (the range cuts the "
                 "estimate there; listed in the *_limits.csv). Bands: SEM over systems." + _ensemble_size(summary, 1)),
        "figS1": ("(a) Shear stress sigma_xy versus strain of every system (offset by 4 median |sigma_xy| "
                  "per system, seed at the right; analysed systems in colour, skipped in grey), with its "
                  "non-negligible events (PE drop > event threshold at sigma_xy(t) >= 0; dots) and the selected "
                  "event (star). (b) Distribution of the initial shear stress sigma_xy(gamma = 0) over all "
                  "systems; isotropically prepared finite packings start with either sign." + s1_text),
        "figS2": ("<D2min>(t, t+1) versus |dPE(t, t+1)| over every frame pair of every system (filled: PE "
                  "drops, open: rises); the dashed line is the event threshold "
                  f"{_num(a.get('event_threshold', 1.1e-5), 3)} eps, stars the selected events. "
                  f"{figS2.n_pairs(pairs)} frame pairs of {style.pl(len(systems), 'system')}."),
        "figS3": ("(a) Distribution over analysed systems of the Spearman correlation between critical-mode "
                  f"participation and D2min over the top {100 * a.get('spearman_top_fraction', 0.05):g} % of "
                  "particles by D2min, at the selected event. (b) The same as a fraction of events, against "
                  "every non-negligible event of every system (the per-event event_spearman series, when the "
                  "analysis stores it; otherwise the panel says so)." + s3_text),
        "figS12": ("Figure 2 (c, d) averaged per system first: per-system bin means of |e_i,omega|^2 of the "
                   f"{a.get('n_extreme', 10)} highest- and lowest-controllability particles ({T2s}), then mean "
                   f"+- SEM over the systems with modes in the bin (the same 100 bins; "
                   f"{style.pl(n_ok, 'analysed system')})."),
    }
    caps.update({f"figS{3 + r}": later(3, r + 1) for r in range(1, 5)})
    caps.update({f"figS{7 + r}": later(4, r + 1) for r in range(1, 5)})
    return caps


FIGURE_TITLES = {
    "fig1": "Figure 1: one system through its event", "fig2": "Figure 2: controllability and modes",
    "fig3": "Figure 3: predictive power at fixed horizons", "fig4": "Figure 4: optimal horizon",
    "figS1": "Figure S1: stress-strain curves and initial shear stress",
    "figS2": "Figure S2: <D2min> versus dPE", "figS3": "Figure S3: Spearman correlation, selected and all events",
    **{f"figS{3 + r}": f"Figure S{3 + r}: figure 3 for rearranger {r + 1}" for r in range(1, 5)},
    **{f"figS{7 + r}": f"Figure S{7 + r}: figure 4 for rearranger {r + 1}" for r in range(1, 5)},
    "figS12": "Figure S12: figure 2 (c, d) as per-system mean ± SEM",
}
SI_NOTE = ("Supplementary figures S1-S12: our numbering follows method.md's list (initial shear-stress "
           "distribution; <D2min> vs dPE; Spearman distribution; the 2nd..5th rearrangers for figures 3 and 4), "
           "with S12 added; the paper's own SI was not available to check.")


def write_report(summary, cfg, figures, out_dir):
    """Write ``out_dir/report.md`` (returns its path)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    systems = summary.get("systems", [])
    st = summary.get("stats", {})
    ok = [s for s in systems if s.ok]
    skipped = [s for s in systems if not s.ok]
    t_rep = jfig.t_report(summary, cfg)
    sysc, shear, a = cfg.get("system", {}), cfg.get("shear", {}), cfg.get("analysis", {})
    L = [f"# jampy report: run `{cfg.get('run_name', '?')}`", ""]
    err = out_dir / jfig.ERRORS_FILE
    if err.exists():
        L += ["> **Warning: some figures failed and are placeholders:**", ">"]
        L += [f"> - {line}" for line in err.read_text().splitlines() if line.strip()]
        L += [""]
    # --- ensemble
    seeds = ("seed " if len(systems) == 1 else "seeds ") + ", ".join(str(s.seed) for s in systems)
    seeds = seeds if systems else "none"
    L += ["## Ensemble", "",
          f"- Systems: **{len(systems)}** ({seeds}); analysed: **{len(ok)}**; skipped: **{len(skipped)}**.",
          "- Values are mean ± SEM over systems (n = systems with a value); a single system has no SEM.",
          f"- N = {sysc.get('n_particles', '?')} particles per system (half of diameter "
          f"{(sysc.get('diameters') or ['?'])[0]}, half {(sysc.get('diameters') or ['?', '?'])[-1]}); strain step "
          f"dgamma = {_num(shear.get('dgamma', np.nan))}, final strain {_num(shear.get('gamma_final', np.nan))}.",
          f"- Analysis window dgamma in [0, {_num(a.get('window', np.nan))}] "
          f"(window_stride = {a.get('window_stride', 1)}), event threshold "
          f"{_num(a.get('event_threshold', np.nan))} eps, reported horizons T = "
          f"{', '.join(str(t) for t in t_rep)}, T_opt over T = 1..{a.get('T_max', '?')}.",
          ""]
    er = st.get("event_rate")
    if er and er["n_systems"]:
        eps_ = er["events_per_system"]
        fe = er["first_event_strain"]
        L += ["### How often the systems rearrange", "",
              f"- Non-negligible events (PE drop > {_num(a.get('event_threshold', np.nan))} eps with "
              f"sigma_xy(t) >= 0) per system in gamma <= {_num(shear.get('gamma_final', np.nan))}: "
              f"{_msn(*eps_)}; {100 * er['fraction_without']:.0f} % of the systems have none, "
              f"{100 * er['fraction_two_or_more']:.0f} % two or more; rate {_num(er['events_per_strain'], 3)} "
              "per unit strain.",
              f"- Strain of the first such event: {_msn(*fe)} (systems with one); "
              f"{100 * er['fraction_negative_start']:.0f} % of the systems start with sigma_xy < 0.",
              "- The paper (N = 2500, 100 systems) selects an event in every system, and its window 0.002 is "
              "the typical strain between the selected event and the previous non-negligible one, so most of "
              "its systems rearrange at least twice in gamma <= 0.01. Fewer events here mean more stable "
              "packings than the paper's or a smaller N (see BENCHMARKS.md, rearrangement statistics).",
              "- Per system: `n_events_qualifying`, `first_event_strain`, `strain_sigma_nonnegative` and the "
              "reason of a skip in [systems.csv](systems.csv); every stress-strain curve with its events in "
              "figure S1.", ""]
    unconv = [s for s in systems if s.n_unconverged_frames or s.compression_unconverged_steps]
    if unconv:
        L += ["**Unconverged states** (fire.on_unconverged: flag): these systems kept states that miss the FIRE "
              "criteria; unconverged shear frames are never an event or a window snapshot.", "",
              "| seed | unconverged compression steps | unconverged shear frames |", "| --- | --- | --- |"]
        L += [f"| {s.seed} | {s.compression_unconverged_steps} | {s.n_unconverged_frames} |" for s in unconv]
        L += [""]
    else:
        L += ["Every saved state met the FIRE criteria (no unconverged compression step or shear frame).", ""]
    if skipped:
        L += ["Skipped systems (not in the event statistics, the rank curves or the snapshots; still in figures "
              "S1 and S2 and in the strain between events):", "",
              "| seed | initial sigma_xy (eps/d^2) | reason |", "| --- | --- | --- |"]
        L += [f"| {s.seed} | {_num(s.shear_stress[0])} | {s.reason or s.status} |" for s in skipped]
        L += [""]
    else:
        L += ["Skipped systems: none.", ""]
    # --- provenance
    rec = _recorded(systems)
    vers = ", ".join(f"{p} {_version(p)}" for p in PACKAGES) + f", Python {platform.python_version()}"
    L += ["## Provenance", "",
          f"- Configuration hash: `{config_hash(cfg)}` (full validated configuration of this report); "
          f"simulation hash `{simulation_hash(cfg)}` (simulation sections without n_systems/seed_start), "
          f"recorded in the trajectories: {', '.join(f'`{h}`' for h in rec['config_hash']) or 'n/a'}.",
          f"- Software (this report): {vers}.",
          f"- Recorded in the analysis files: jampy {', '.join(rec['jampy_version']) or 'n/a'}, "
          f"LAMMPS {', '.join(rec['lammps_version']) or 'n/a'}.",
          "- Units: small diameter d, energy eps, mass m, time tau = sqrt(m d^2 / eps).", ""]
    # --- results
    oc = st.get("omega_c", (np.nan, np.nan, 0))
    sb = st.get("strain_between_events", (np.nan, np.nan, 0))
    sp = st.get("spearman", (np.nan, np.nan, 0))
    from jampy.pipeline.ensemble import mean_sem

    def col(key):
        return np.array([s.data.get(key, np.nan) for s in ok], dtype=float)

    prev = col("strain_to_previous_event")
    ovl = col("critical_overlap")
    mom = np.array([s.data.get("max_overlap_mode", -1) for s in ok])
    n_rat_top = sum(int(s.data.get("d2min_top_rattler", 0)) == 1 for s in ok)
    n_unst = sum(int(s.data.get("n_unstable_excluded", 0)) for s in ok)
    tied = np.array([np.nanmean(s.data["t_opt_tied"]) for s in ok if "t_opt_tied" in s.data])
    L += ["## Results", "",
          f"- Critical-mode frequency <omega_C> = {_msn(*oc)} tau^-1 (analysed systems; mean ± SEM).",
          f"- <dgamma> from the selected event back to the previous non-negligible event (the paper's definition, "
          f"which sets its window 0.002) = {_msn(*mean_sem(prev))} (analysed systems with an earlier event).",
          f"- Strain between any two consecutive non-negligible events (PE drop > "
          f"{_num(a.get('event_threshold', np.nan))} eps, whatever the sign of sigma_xy; not the paper's "
          f"definition) = {_msn(*sb)} (all intervals of all systems).",
          f"- The critical mode (lowest non-trivial at t) overlaps the event's non-affine displacement by "
          f"{_msn(*mean_sem(ovl), 3)}; another of the {a.get('overlap_modes', 4)} lowest modes overlaps more in "
          f"{int((mom > 0).sum())} of {len(ok)} analysed systems.",
          f"- The top D2min particle of the event was a rattler in {n_rat_top} of {len(ok)} systems (rearrangers by "
          "D2min are taken among the non-rattlers).",
          f"- Window snapshots with a negative eigenvalue: {n_unst} "
          + ("excluded from the rank curves (analysis.exclude_unstable)." if a.get("exclude_unstable", True)
             else "kept in the rank curves (analysis.exclude_unstable: false)."),
          f"- T_opt ties (analysis.t_opt_ties = {a.get('t_opt_ties', 'first')}): on average "
          f"{_msn(*mean_sem(tied), 3)} of the horizons share the highest rank; <T_opt> under every rule is in the "
          "table below and in t_opt.csv (r_c(T_opt) does not depend on the rule). r_c(T_opt held out) takes T_opt "
          "from the other half of the systems (split by seed parity) at the same dgamma.",
          f"- Spearman correlation of critical-mode participation and D2min (top "
          f"{100 * a.get('spearman_top_fraction', 0.05):g} % by D2min) = {_msn(*sp, 3)} (analysed systems).",
          "",
          "Normalised ranks of the first rearranger (mean ± SEM over systems, n = systems with a value; "
          "1 = highest in the packing):", ""]
    L += _rank_table(summary, t_rep) + [""]
    # --- figures
    caps = _captions(summary, cfg, t_rep)
    titles = FIGURE_TITLES
    L += ["## Figures", "", SI_NOTE, ""]
    for name in figures:
        csvs = sorted(p.name for p in out_dir.glob(f"{name}_*.csv"))
        L += [f"### {titles.get(name, name)}", "", f"![{name}]({name}.png)", "",
              caps.get(name, ""), "",
              f"[{name}.pdf]({name}.pdf); data: " + (", ".join(f"[{c}]({c})" for c in csvs) or "none"), ""]
    # --- beyond the paper
    a = cfg.get("analysis", {})
    n_ev = summary["stats"].get("events_analysed", 0)
    L += ["## Beyond the paper", ""]
    if (out_dir / "every_event.png").exists():
        how = ("every non-negligible event with sigma_xy(t) >= 0 (analysis.every_event: true), each with its own "
               "window" + (", stopped after the previous event" if a.get("window_stops_at_previous_event") else "")
               if a.get("every_event") else
               "the selected event only (analysis.every_event: false; set it true to analyse every event)")
        L += ["### Every event", "", "![every_event](every_event.png)", "",
              f"Events analysed: {n_ev} in {summary['stats']['n_ok']} systems ({how}). Dashed: the rank curves "
              "averaged over every analysed event (per system first, then mean and SEM over systems, since the "
              "events of one system are not independent); solid: the selected event. Numbers: "
              "[ranks_all_events.csv](ranks_all_events.csv) (column n_events: events behind each point).", ""]
    if a.get("league", {}).get("enabled", True):
        L += ["### League table of predictors", "",
              "Every predictor (c_i(T), vibrality, soft spots, local energy, pressure and shear stress, contact "
              "number, free area, learned softness) scored on the same events, snapshots and particles: "
              "[../league/league.md](../league/league.md) (rule `league`).", ""]
    L += ["Tables: [ranks.csv](ranks.csv) (rank curves, all rearrangers and metrics), [t_opt.csv](t_opt.csv), "
          "[systems.csv](systems.csv) (one row per system, with status and reason), "
          "[ranks_all_events.csv](ranks_all_events.csv).", ""]
    path = out_dir / "report.md"
    path.write_text("\n".join(L))
    return path
