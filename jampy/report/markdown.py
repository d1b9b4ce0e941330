"""report.md: a one-page summary of an ensemble run with its figures.

:func:`write_report` states the ensemble (systems, analysed, every skipped
system with its reason), the run parameters, provenance (configuration hash,
software versions), the headline statistics (<omega_C>, strain between
events, Spearman) and the ranks of the first rearranger at dgamma = 0 and at
the largest dgamma, and shows every figure of :data:`jampy.report.figures.REGISTRY`
with its heading, its caption (the figure's caption file, its slots filled for
this run) and links to the CSVs behind its panels.
"""

from __future__ import annotations

import importlib.metadata as md
import os
import platform
from pathlib import Path

import numpy as np

from jampy.config import config_hash, settings, simulation_hash
from jampy.io.analysis_nc import read_attrs
from jampy.io.paths import write_text
from jampy.physics import predictors as pr
from jampy.pipeline.ensemble import mean_sem
from jampy.report import figures as jfig
from jampy.report.figs import style
from jampy.report.figs.league import plain_label
from jampy.vocabulary import DEFINITIONS

PACKAGES = ("jampy", "lammps", "numpy", "scipy", "matplotlib", "netCDF4")
SI_NOTE = ("Supplementary figures S1-S12: our numbering follows method.md's list (initial shear-stress "
           "distribution; <D2min> vs dPE; Spearman distribution; the 2nd..5th rearrangers for figures 3 and 4), "
           "with S12 added; the paper's own SI was not available to check.")
_num = style.num


def _version(pkg):
    try:
        return md.version(pkg)
    except md.PackageNotFoundError:
        return "not installed"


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
            at = read_attrs(s.path)
        except ValueError:
            continue
        for k in out:
            if k in at:
                out[k].add(str(at[k]))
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


def _warnings(out_dir):
    """The heading's warning block of failed figures (``figure_errors.txt``), or nothing."""
    err = out_dir / jfig.ERRORS_FILE
    if not err.exists():
        return []
    return (["> **Warning: some figures failed and are placeholders:**", ">"]
            + [f"> - {line}" for line in err.read_text().splitlines() if line.strip()] + [""])


def _ensemble(systems, S, t_rep):
    """The run: systems analysed and skipped, particles, strain step, window, threshold, horizons."""
    ok = [s for s in systems if s.ok]
    seeds = ("seed " if len(systems) == 1 else "seeds ") + ", ".join(str(s.seed) for s in systems)
    seeds = seeds if systems else "none"
    a, d = S.analysis, S.system.diameters
    return ["## Ensemble", "",
            f"- Systems: **{len(systems)}** ({seeds}); analysed: **{len(ok)}**; skipped: "
            f"**{len(systems) - len(ok)}**.",
            "- Values are mean ± SEM over systems (n = systems with a value); a single system has no SEM.",
            f"- N = {S.system.n_particles} particles per system (half of diameter {d[0]}, half {d[-1]}); strain "
            f"step dgamma = {_num(S.shear.dgamma)}, final strain {_num(S.shear.gamma_final)}.",
            f"- Analysis window dgamma in [0, {_num(a.window)}] (window_stride = {a.window_stride}), event threshold "
            f"{_num(a.event_threshold)} eps, reported horizons T = {', '.join(str(t) for t in t_rep)}, T_opt over "
            f"T = 1..{a.T_max}.",
            ""]


def _event_rate(st, S):
    """How often the systems rearrange (``stats["event_rate"]``), against the paper's ensemble."""
    er = st.get("event_rate")
    if not (er and er["n_systems"]):
        return []
    return ["### How often the systems rearrange", "",
            f"- Non-negligible events (PE drop > {_num(S.analysis.event_threshold)} eps with "
            f"sigma_xy(t) >= 0) per system in gamma <= {_num(S.shear.gamma_final)}: "
            f"{_msn(*er['events_per_system'])}; {100 * er['fraction_without']:.0f} % of the systems have none, "
            f"{100 * er['fraction_two_or_more']:.0f} % two or more; rate {_num(er['events_per_strain'], 3)} "
            "per unit strain.",
            f"- Strain of the first such event: {_msn(*er['first_event_strain'])} (systems with one); "
            f"{100 * er['fraction_negative_start']:.0f} % of the systems start with sigma_xy < 0.",
            "- The paper (N = 2500, 100 systems) selects an event in every system, and its window 0.002 is "
            "the typical strain between the selected event and the previous non-negligible one, so most of "
            "its systems rearrange at least twice in gamma <= 0.01. Fewer events here mean more stable "
            "packings than the paper's or a smaller N (see the benchmarks, docs/benchmarks/index.md, 'Rearrangement statistics').",
            "- Per system: `n_events_qualifying`, `first_event_strain`, `strain_sigma_nonnegative` and the "
            "reason of a skip in [systems.csv](systems.csv); every stress-strain curve with its events in "
            "figure S1.", ""]


def _unconverged_and_skipped(systems):
    """The systems with unconverged states, and the skipped systems with their reasons."""
    unconv = [s for s in systems if s.n_unconverged_frames or s.compression_unconverged_steps]
    skipped = [s for s in systems if not s.ok]
    if unconv:
        L = ["**Unconverged states** (fire.on_unconverged: flag): these systems kept states that miss the FIRE "
             "criteria; unconverged shear frames are never an event or a window snapshot.", "",
             "| seed | unconverged compression steps | unconverged shear frames |", "| --- | --- | --- |"]
        L += [f"| {s.seed} | {s.compression_unconverged_steps} | {s.n_unconverged_frames} |" for s in unconv] + [""]
    else:
        L = ["Every saved state met the FIRE criteria (no unconverged compression step or shear frame).", ""]
    if not skipped:
        return L + ["Skipped systems: none.", ""]
    L += ["Skipped systems (not in the event statistics, the rank curves or the snapshots; still in figures "
          "S1 and S2 and in the strain between events):", "",
          "| seed | initial sigma_xy (eps/d^2) | reason |", "| --- | --- | --- |"]
    return L + [f"| {s.seed} | {_num(s.shear_stress[0])} | {s.reason or s.status} |" for s in skipped] + [""]


def _provenance(systems, cfg):
    """Configuration and simulation hashes, the software of this report and of the analysis files."""
    rec = _recorded(systems)
    vers = ", ".join(f"{p} {_version(p)}" for p in PACKAGES) + f", Python {platform.python_version()}"
    return ["## Provenance", "",
            f"- Configuration hash: `{config_hash(cfg)}` (full validated configuration of this report); "
            f"simulation hash `{simulation_hash(cfg)}` (simulation sections without n_systems/seed_start), "
            f"recorded in the trajectories: {', '.join(f'`{h}`' for h in rec['config_hash']) or 'n/a'}.",
            f"- Software (this report): {vers}.",
            f"- Recorded in the analysis files: jampy {', '.join(rec['jampy_version']) or 'n/a'}, "
            f"LAMMPS {', '.join(rec['lammps_version']) or 'n/a'}.",
            "- Units: small diameter d, energy eps, mass m, time tau = sqrt(m d^2 / eps).", ""]


def _flow_line(ok) -> list[str]:
    """The gradient flow's verdicts on the analysed systems' frames t (and every analysed event's), one line."""
    from jampy.io.analysis_nc import FLOW_CODES

    verdicts = [s.event.frame_t_flow for s in ok]
    if not ok or all(v == "not tested" for v in verdicts):
        return []
    counts = ", ".join(f"{v} {verdicts.count(v)}" for v in FLOW_CODES if verdicts.count(v))
    line = (f"- Is frame t a minimum? The gradient flow from it (analysis.flow_check_steps; 'not a minimum': it "
            f"falls by more than event_threshold, frame t was past the instability though FIRE met its criteria): "
            f"{counts} (of {len(ok)} analysed systems; systems.csv frame_t_flow)")
    codes = [c for c in (np.asarray(s.data["all_event_flow"]) for s in ok) if not (c == FLOW_CODES["not recorded"]).all()]
    if codes and sum(len(c) for c in codes) > len(codes):  # more events than the selected ones
        allc = np.concatenate(codes)
        line += "; of the " + str(len(allc)) + " analysed events: " + ", ".join(
            f"{v} {int((allc == k).sum())}" for v, k in FLOW_CODES.items() if (allc == k).any())
    return [line + "."]


def _results(summary, S):
    """The headline statistics of the analysed systems, one line each."""
    st, a = summary.get("stats", {}), S.analysis
    ok = [s for s in summary.get("systems", []) if s.ok]

    def col(key):
        return np.array([getattr(s.event, key) for s in ok], dtype=float)

    mom = np.array([s.event.max_overlap_mode for s in ok])
    n_rat_top = sum(s.event.d2min_top_rattler == 1 for s in ok)
    n_unst = sum(s.event.n_unstable_excluded for s in ok)
    tied = np.array([np.nanmean(s.data["t_opt_tied"]) for s in ok if "t_opt_tied" in s.data])
    none = (np.nan, np.nan, 0)
    return ["## Results", "",
            f"- Critical-mode frequency <omega_C> = {_msn(*st.get('omega_c', none))} tau^-1 (analysed systems; "
            "mean ± SEM).",
            f"- <dgamma> from the selected event back to the previous non-negligible event (the paper's definition, "
            f"which sets its window 0.002) = {_msn(*mean_sem(col('strain_to_previous_event')))} (analysed systems "
            "with an earlier event).",
            f"- Strain between any two consecutive non-negligible events (PE drop > "
            f"{_num(a.event_threshold)} eps, whatever the sign of sigma_xy, where a drop at sigma_xy < 0 counts only "
            f"beyond its elastic part A sigma_xy dgamma; not the paper's definition) = {_msn(*st.get('strain_between_events', none))} (all intervals of all systems).",
            f"- The critical mode (lowest non-trivial at t) overlaps the event's non-affine displacement by "
            f"{_msn(*mean_sem(col('critical_overlap')), 3)}; another of the {a.overlap_modes} lowest modes overlaps "
            f"more in {int((mom > 0).sum())} of {len(ok)} analysed systems.",
            f"- The top D2min particle of the event was a rattler in {n_rat_top} of {len(ok)} systems (rearrangers by "
            "D2min are taken among the non-rattlers).",
            f"- Window snapshots with a negative eigenvalue: {n_unst} "
            + ("excluded from the rank curves (analysis.exclude_unstable)." if a.exclude_unstable
               else "kept in the rank curves (analysis.exclude_unstable: false)."),
            f"- T_opt ties (analysis.t_opt_ties = {a.t_opt_ties}): on average "
            f"{_msn(*mean_sem(tied), 3)} of the horizons share the highest rank; <T_opt> under every rule is in the "
            "table below and in t_opt.csv (r_c(T_opt) does not depend on the rule). r_c(T_opt held out) takes T_opt "
            "from the other half of the systems (split by seed parity) at the same dgamma.",
            *_flow_line(ok),
            f"- Spearman correlation of critical-mode participation and D2min (top "
            f"{100 * a.spearman_top_fraction:g} % by D2min) = {_msn(*st.get('spearman', none), 3)} (analysed "
            "systems).",
            "",
            "Normalised ranks of the first rearranger (mean ± SEM over systems, n = systems with a value; "
            "1 = highest in the packing):", ""]


def _figure(fig, summary, cfg, out_dir):
    """One figure's block: heading, image, caption; a paper figure also links its other formats (PDF) and its
    panel CSVs."""
    L = [f"### {fig.title}", "", f"![{fig.name}]({fig.name}.png)", "", jfig.caption(fig.name, summary, cfg), ""]
    if fig.section == "paper":
        csvs = sorted(p.name for p in out_dir.glob(f"{fig.name}_*.csv"))
        other = [f"[{p.name}]({p.name})" for p in sorted(out_dir.glob(f"{fig.name}.*"))
                 if p.suffix != ".png" and p.suffix[1:] in style.WRITABLE_FORMATS]
        L += ["; ".join([*other, "data: " + (", ".join(f"[{c}]({c})" for c in csvs) or "none")]), ""]
    return L


def _figures(summary, cfg, names, out_dir, section):
    """The blocks of the figures ``names`` of report.md section ``section`` ("paper" or "beyond")."""
    return [line for name in names if jfig.by_name(name).section == section
            for line in _figure(jfig.by_name(name), summary, cfg, out_dir)]


def _beyond(summary, cfg, names, out_dir, league_md):
    """Beyond the paper: the every-event figure, the league table (linked when ``league_md`` is given),
    the ensemble tables."""
    L = [f"## {jfig.SECTIONS['beyond']}", "", *_figures(summary, cfg, names, out_dir, "beyond")]
    if league_md is not None:
        rel = Path(os.path.relpath(Path(league_md).resolve(), Path(out_dir).resolve())).as_posix()
        L += ["### League table of predictors", "",
              f"Every predictor (c_i(T), {', '.join(plain_label(name) for name in pr.names())}) scored on the "
              "same events, snapshots and particles: "
              f"[{rel}]({rel}) (rule `league`).", ""]
    return L + ["Tables: [ranks.csv](ranks.csv) (rank curves, all rearrangers and metrics), [t_opt.csv](t_opt.csv), "
                "[systems.csv](systems.csv) (one row per system, with status and reason), "
                "[ranks_all_events.csv](ranks_all_events.csv).", ""]


def write_report(summary, cfg, figures, out_dir, league_md=None):
    """Write ``out_dir/report.md``, its HTML page ``report.html`` and the filled captions ``captions/NAME.rst``
    (:mod:`jampy.report.html`, what ``snakemake --report`` shows).

    Parameters
    ----------
    summary : dict
        :func:`jampy.pipeline.ensemble.summarise` output.
    cfg : dict
        Validated configuration.
    figures : list of str
        The figures drawn (:func:`jampy.report.figures.make_all`), each shown in its section.
    out_dir : path
        The report folder (figures and CSVs next to report.md).
    league_md : path, optional
        The league table's league.md (rule ``league``) to link; no league section without it.

    Returns
    -------
    Path
        The report written.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    S = settings(cfg)
    systems = summary.get("systems", [])
    t_rep = jfig.t_report(summary, cfg)
    L = [f"# jampy report: run `{S.run_name}`", "", *_warnings(out_dir)]
    L += _ensemble(systems, S, t_rep) + _event_rate(summary.get("stats", {}), S) + _unconverged_and_skipped(systems)
    L += _provenance(systems, cfg) + _results(summary, S) + _rank_table(summary, t_rep) + [""]
    L += [f"## {jfig.SECTIONS['paper']}", "", SI_NOTE, "", *_figures(summary, cfg, figures, out_dir, "paper")]
    L += _beyond(summary, cfg, figures, out_dir, league_md)
    path = out_dir / "report.md"
    write_text(path, "\n".join(L))
    from jampy.report import html as jhtml

    # what snakemake --report shows: report.md as HTML (each figure is an item of its own there, with its caption
    # filled in from captions/NAME.rst)
    jhtml.write_html(path, f"jampy report: run {S.run_name}", drop=f"## {jfig.SECTIONS['paper']}", cfg=cfg)
    jhtml.write_captions(summary, cfg, [f.name for f in jfig.REGISTRY], out_dir)
    return path


def replace_block(text: str, name: str, content: str, source: str = "the document") -> str:
    """``text`` with the lines between ``<!-- begin: NAME -->`` and ``<!-- end: NAME -->`` replaced by
    ``content`` (a generated part of a hand-written Markdown file, e.g. a page's generated records tables).

    Raises ``ValueError`` naming ``source`` and the marker when the pair is missing, repeated or out of order.
    """
    begin, end = f"<!-- begin: {name} -->", f"<!-- end: {name} -->"
    lines = text.splitlines()
    b = [i for i, ln in enumerate(lines) if ln.strip() == begin]
    e = [i for i, ln in enumerate(lines) if ln.strip() == end]
    if len(b) != 1 or len(e) != 1 or e[0] < b[0]:
        raise ValueError(f"{source}: needs one line '{begin}' and, after it, one line '{end}' "
                         f"(found {len(b)} and {len(e)})")
    out = lines[:b[0] + 1] + content.rstrip("\n").splitlines() + lines[e[0]:]
    return "\n".join(out) + "\n"


def replace_table_row(text: str, name: str, first_cell: str, row: str, source: str = "the document") -> str:
    """``text`` with the row whose first cell is ``first_cell``, in the table that follows the line
    ``<!-- rows: NAME -->``, replaced by ``row`` (appended to that table if it has none).

    Raises ``ValueError`` naming ``source`` when the marker is missing or no table follows it.
    """
    marker = f"<!-- rows: {name} -->"
    lines = text.splitlines()
    at = [i for i, ln in enumerate(lines) if ln.strip() == marker]
    if len(at) != 1:
        raise ValueError(f"{source}: needs one line '{marker}' before the table (found {len(at)})")
    i = at[0] + 1
    while i < len(lines) and not lines[i].startswith("|"):
        i += 1
    start = i
    while i < len(lines) and lines[i].startswith("|"):
        i += 1
    if i - start < 2:
        raise ValueError(f"{source}: no Markdown table after '{marker}'")
    hit = [k for k in range(start + 2, i) if lines[k].split("|")[1].strip() == first_cell]
    if hit:
        lines[hit[0]] = row
    else:
        lines.insert(i, row)
    return "\n".join(lines) + "\n"


def markdown_to_text(text: str) -> str:
    """Plain text of the Markdown that :func:`jampy.pipeline.record.format_records` and its kin print: a heading
    ``## Title`` becomes the title underlined (``=`` for ``#`` and ``##``, ``-`` below), a pipe table becomes
    columns aligned on two spaces (its ``| --- |`` line dropped), every other line is kept."""
    lines, out, i = text.splitlines(), [], 0
    while i < len(lines):
        ln = lines[i]
        if ln.startswith("#"):
            level = len(ln) - len(ln.lstrip("#"))
            title = ln[level:].strip()
            out += [title, ("=" if level <= 2 else "-") * len(title)]
            i += 1
            continue
        if not ln.startswith("|"):
            out.append(ln)
            i += 1
            continue
        rows = []
        while i < len(lines) and lines[i].startswith("|"):
            cells = [c.strip() for c in lines[i].strip().strip("|").split("|")]
            if not all(set(c) <= set("-: ") and c for c in cells):  # the header's separator line
                rows.append(cells)
            i += 1
        width = [max(len(r[k]) if k < len(r) else 0 for r in rows) for k in range(max(map(len, rows)))]
        out += ["  ".join(c.ljust(w) for c, w in zip(r, width)).rstrip() for r in rows]
    return "\n".join(out)


def without_headings(text: str) -> str:
    """``text`` without its Markdown heading lines (and the blank line after each): a generated part to include
    under a page's own headings."""
    lines, out = text.splitlines(), []
    skip_blank = False
    for ln in lines:
        if ln.startswith("#"):
            skip_blank = True
            continue
        if skip_blank and not ln.strip():
            skip_blank = False
            continue
        skip_blank = False
        out.append(ln)
    return "\n".join(out)
