"""Two folders of records compared seed by seed: what a change of setting does to the same systems.

``jampy records A --against B`` pairs the records (either stage) of two runs by seed, for
example the campaign's extrapolated compression start against the paper's affine start on the
same random starts (docs/results/reproduction.md, "The extrapolated compression start"). For
each packing quantity it gives the paired difference B - A (mean, SEM over seeds, the two-sided
paired t-test's p) and that mean in units of A's standard deviation over systems (how large
the change is against the ensemble's own spread); for the events, how many of A's
non-negligible events B has within ``frame_tolerance`` AQS frames (a one-to-one matching) and
whether the selected event is the same; for the cost, the median over seeds of the FIRE
iteration ratios, which unlike CPU seconds do not depend on the machine's load.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.stats

from jampy import config as jconfig
from jampy.io import record as rec_io
from jampy.pipeline import ensemble
from jampy.pipeline import record as rec

#: two events of the same system are the same event if their frames differ by at most this many
#: AQS steps: docs/benchmarks/index.md ("Extrapolated starts") finds the same event one or two frames apart
#: under a changed FIRE start, and distinct events of one N = 2500 system are >= 10 frames apart
FRAME_TOLERANCE = 2

#: paired packing quantities (record attribute -> label)
QUANTITIES = {"phi": "phi", "contact_number": "z (non-rattlers)", "rattler_fraction": "rattler fraction",
              "shear_modulus": "G (eps/d^2)", "shear_stress_0": "sigma_xy(0) (eps/d^2)",
              "pressure_0": "p(0) (eps/d^2)", "n_events_qualifying": "non-negligible events",
              "first_event_strain": "first event strain", "event_drop": "selected PE drop (eps)"}

#: cost ratios B / A per seed (record attribute -> label)
COSTS = {"compression_fire_iterations": "compression FIRE iterations",
         "shear_fire_iterations": "shear FIRE iterations", "cpu_s_jam": "compression CPU s",
         "cpu_s_shear": "shear CPU s"}


def match_events(a, b, tolerance: int = FRAME_TOLERANCE) -> list[tuple[int, int]]:
    """The largest one-to-one matching of two sorted lists of event frames within ``tolerance``.

    Greedy from the left on sorted frames, which is optimal for matching points on a line
    within a fixed distance (an exchange argument: the leftmost unmatched event of ``a`` loses
    nothing by taking the leftmost partner it can reach).

    Returns
    -------
    list of (frame in a, frame in b)
    """
    a, b = sorted(int(x) for x in a), sorted(int(x) for x in b)
    out, j = [], 0
    for x in a:
        while j < len(b) and b[j] < x - tolerance:
            j += 1
        if j < len(b) and b[j] <= x + tolerance:
            out.append((x, b[j]))
            j += 1
    return out


def config_differences(cfg_a: dict, cfg_b: dict) -> dict[str, tuple]:
    """``{dotted key: (value in a, value in b)}`` of every job-configuration key that differs.

    A record's configuration leaves out the keys that are at their schema default and marked to
    be omitted there (:func:`jampy.config.omitted_at_default`, e.g. ``compression.extrapolate:
    false``); such a key counts at its default, so that the difference reads ``True -> False``."""
    def flat(d, prefix=""):
        out = {}
        for k, v in d.items():
            if isinstance(v, dict):
                out.update(flat(v, f"{prefix}{k}."))
            else:
                out[f"{prefix}{k}"] = v
        return out

    def with_defaults(f, cfg):
        for key, default in jconfig.omitted_at_default().items():
            if key.split(".")[0] in cfg:
                f.setdefault(key, default)
        return f

    fa, fb = with_defaults(flat(cfg_a), cfg_a), with_defaults(flat(cfg_b), cfg_b)
    return {k: (fa.get(k), fb.get(k)) for k in sorted(fa.keys() | fb.keys()) if fa.get(k) != fb.get(k)}


def _row(path) -> dict:
    """:func:`jampy.pipeline.record.read_summary` with its non-negligible events (planned from the record's own
    shear series and analysis settings, either stage) as ``event_frames`` and the selected drop as positive."""
    r = rec.read_summary(path)
    r["event_frames"] = r["qualifying_event_frames"]
    r["event_drop"] = -r["event_dpe"]
    return r


def compare_records(paths_a, paths_b, *, frame_tolerance: int = FRAME_TOLERANCE) -> dict:
    """Pair two runs' records by seed and compare them (module docstring).

    Each side must be one run (:func:`jampy.pipeline.record.check_same_run`), and the two of the
    same N. Seeds in only one of them are listed, not compared.

    Returns
    -------
    dict
        ``pairs`` (per seed: both rows, the matched events), ``paired`` (per quantity: mean and SEM
        of B - A, n, paired-t p, mean / SD of A), ``costs`` (per cost: median and range of B / A),
        ``events`` (totals), ``config_differences``, ``only_a`` / ``only_b`` (seeds).
    """
    rows_a = {int(r["seed"]): r for r in map(_row, paths_a)}
    rows_b = {int(r["seed"]): r for r in map(_row, paths_b)}
    for rows in (rows_a, rows_b):
        rec.check_same_run(list(rows.values()))
    common = sorted(rows_a.keys() & rows_b.keys())
    if not common:
        raise rec_io.RecordError(f"no seed in both: {sorted(rows_a)} against {sorted(rows_b)}")
    ra, rb = rows_a[common[0]], rows_b[common[0]]
    if int(ra["n_atoms"]) != int(rb["n_atoms"]):
        raise rec_io.RecordError(f"{ra['path']} has N = {ra['n_atoms']}, {rb['path']} N = {rb['n_atoms']}: "
                                 "records of different system sizes are not paired")
    pairs = []
    for s in common:
        a, b = rows_a[s], rows_b[s]
        matched = match_events(a["event_frames"], b["event_frames"], frame_tolerance)
        same_selected = (int(a["event_frame"]) >= 0 and int(b["event_frame"]) >= 0
                         and abs(int(a["event_frame"]) - int(b["event_frame"])) <= frame_tolerance)
        pairs.append({"seed": s, "a": a, "b": b, "matched": matched, "same_selected": same_selected})
    paired = {}
    all_a = list(rows_a.values())
    for q in QUANTITIES:
        d = np.array([float(p["b"][q]) - float(p["a"][q]) for p in pairs])
        d = d[np.isfinite(d)]
        sd_a = np.std([float(r[q]) for r in all_a if np.isfinite(float(r[q]))], ddof=1) if len(all_a) > 1 else math.nan
        n = len(d)
        mean = float(d.mean()) if n else math.nan
        sem = float(d.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan
        p = (float(scipy.stats.ttest_rel(d, np.zeros(n)).pvalue) if n > 1 and np.any(d != 0)
             else (1.0 if n > 1 else math.nan))
        paired[q] = {"mean": mean, "sem": sem, "n": n, "p": p,
                     "in_sd_a": mean / sd_a if sd_a and np.isfinite(sd_a) else math.nan}
    costs = {}
    for c in COSTS:
        ratio = np.array([float(p["b"][c]) / float(p["a"][c]) for p in pairs
                          if float(p["a"][c]) > 0 and np.isfinite(float(p["b"][c]))])
        costs[c] = ((float(np.median(ratio)), float(ratio.min()), float(ratio.max()), len(ratio)) if len(ratio)
                    else (math.nan, math.nan, math.nan, 0))
    events = {"a": sum(len(p["a"]["event_frames"]) for p in pairs),
              "b": sum(len(p["b"]["event_frames"]) for p in pairs),
              "matched": sum(len(p["matched"]) for p in pairs),
              "same_selected": sum(p["same_selected"] for p in pairs), "n": len(pairs)}
    return {"pairs": pairs, "paired": paired, "costs": costs, "events": events, "frame_tolerance": frame_tolerance,
            "config_differences": config_differences(ra["config"], rb["config"]),
            "only_a": sorted(rows_a.keys() - rows_b.keys()), "only_b": sorted(rows_b.keys() - rows_a.keys())}


def format_comparison(cmp: dict, label_a: str = "A", label_b: str = "B") -> str:
    """The Markdown of :func:`compare_records`."""
    diff = ", ".join(f"{k}: {a!r} -> {b!r}" for k, (a, b) in cmp["config_differences"].items()) or "none"
    ev = cmp["events"]
    out = [f"## {label_b} against {label_a}, seed by seed", "",
           f"A = {label_a} against B = {label_b}, {ev['n']} seeds paired "
           f"({', '.join(str(p['seed']) for p in cmp['pairs'])}); configuration differences: {diff}.", ""]
    if cmp["only_a"] or cmp["only_b"]:
        out += [f"Not paired: seeds {cmp['only_a']} only in {label_a}, {cmp['only_b']} only in {label_b}.", ""]
    out += ["### Paired differences", "",
            "| quantity | mean B - A | SEM | n | paired-t p | mean / SD of A over systems |",
            "| --- | --- | --- | --- | --- | --- |"]
    for q, label in QUANTITIES.items():
        s = cmp["paired"][q]
        out.append(f"| {label} | {s['mean']:.3g} | {_num(s['sem'], '.2g')} | {s['n']} | {_num(s['p'], '.2g')} | "
                   f"{_num(s['in_sd_a'], '.2f')} |")
    out += ["", f"Non-negligible events: {ev['a']} in {label_a}, {ev['b']} in {label_b}, {ev['matched']} the same "
                f"within {cmp['frame_tolerance']} frames; the selected event the same in {ev['same_selected']} of "
                f"{ev['n']} systems.", "", "### Cost", "", "| cost | median B / A | range | n |",
            "| --- | --- | --- | --- |"]
    for c, label in COSTS.items():
        m, lo, hi, n = cmp["costs"][c]
        out.append(f"| {label} | {m:.3g} | {lo:.3g}-{hi:.3g} | {n} |")
    out += ["", "### Systems", "", "| seed | event frames A | event frames B | selected A, B | phi A, B | z A, B | G A, B | "
                "sigma_xy(0) A, B |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for p in cmp["pairs"]:
        a, b = p["a"], p["b"]
        out.append(f"| {p['seed']} | {' '.join(map(str, a['event_frames']))} | {' '.join(map(str, b['event_frames']))} "
                   f"| {a['event_frame']}, {b['event_frame']} | {a['phi']:.5f}, {b['phi']:.5f} | "
                   f"{a['contact_number']:.4f}, {b['contact_number']:.4f} | {a['shear_modulus']:.4g}, "
                   f"{b['shear_modulus']:.4g} | {a['shear_stress_0']:.3g}, {b['shear_stress_0']:.3g} |")
    return "\n".join(out)


#: per-system event-frame quantities compared between the two kinds of frame t (read_summary key -> label)
FLOW_GROUP_QUANTITIES = {"omega_c": "omega_C (tau^-1)", "spearman": "Spearman rho (participation, D2min; top fraction)",
                         "critical_overlap": "critical-mode overlap with the non-affine displacement",
                         "event_drop": "PE drop of the event (eps)", "n_events_qualifying": "non-negligible events"}
#: rank-curve cells left out of the cell-by-cell comparison: the held-out T* is trained within each group
FLOW_GROUP_SKIP_METRICS = ("c_Topt_heldout",)
#: a cell whose two groups differ by more than this many combined SEMs counts as "beyond"
FLOW_GROUP_Z = 2.0
#: label permutations of the null distribution of the cell statistics (seeded: the same p on every run)
FLOW_GROUP_PERMUTATIONS = 1000


def _group_stat(x) -> dict:
    """Mean, SEM and count of a group's finite values (:func:`jampy.pipeline.ensemble.mean_sem`), and the values."""
    x = np.asarray([v for v in x if np.isfinite(v)], float)
    m, e, n = ensemble.mean_sem(x)
    return {"mean": float(m), "sem": float(e), "n": int(n), "values": x}


def _z(a: dict, b: dict) -> float:
    """(mean A - mean B) / sqrt(SEM A^2 + SEM B^2); NaN where either SEM is not finite or both are 0."""
    den = math.hypot(a["sem"], b["sem"])
    return (a["mean"] - b["mean"]) / den if np.isfinite(den) and den > 0 else math.nan


def _rank_cells(systems):
    """Every rank-curve cell of ranks.csv (:func:`jampy.pipeline.ensemble.rank_metrics`, the held-out T* left
    out) as one ``(system, cell)`` array, with the cells' keys (metric, definition, rearranger, dgamma)."""
    from jampy.vocabulary import DEFINITIONS

    metrics, n_r = ensemble.rank_metrics(systems)
    blocks, keys = [], []
    for name, fn in metrics.items():
        if name in FLOW_GROUP_SKIP_METRICS:
            continue
        grid, st = ensemble.stack_by_dgamma(systems, name, lambda s, fn=fn: fn(s)[:, :n_r])  # (sys, def, r, dgamma)
        blocks.append(st.reshape(len(systems), -1))
        keys += [(name, DEFINITIONS[d], r + 1, round(float(g), 12)) for d in range(st.shape[1])
                 for r in range(n_r) for g in grid]
    return np.concatenate(blocks, axis=1), keys


def _cell_z(x, mask):
    """Per-cell (A - B) / combined SEM; NaN where a group has fewer than two systems or an SEM of 0 (a cell at the
    rank's ceiling of 1 in every system of a group, where the ratio means nothing)."""
    ma, sa, _ = ensemble.mean_sem(x[mask], axis=0)
    mb, sb, _ = ensemble.mean_sem(x[~mask], axis=0)
    ok = (sa > 0) & (sb > 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(ok, (ma - mb) / np.hypot(sa, sb), np.nan)


def compare_by_flow(paths, *, z_beyond: float = FLOW_GROUP_Z, permutations: int = FLOW_GROUP_PERMUTATIONS,
                    seed: int = 0) -> dict:
    """The analysed records split by the gradient flow's verdict on their frame t (``frame_t_flow``):
    "minimum" (A) against "not a minimum" (B); "undecided" and "not tested" are in neither group.

    For each of :data:`FLOW_GROUP_QUANTITIES`: both groups' mean and SEM over systems, the difference in
    units of their combined SEM and Welch's two-sided p. For the rank curves of figures 3-4 (every cell
    of ranks.csv: predictor, definition, rearranger, dgamma; :data:`FLOW_GROUP_SKIP_METRICS` left out), the
    same difference per cell (cells where a group's SEM is 0, at the rank's ceiling, left out) and two
    statistics of it, the median |z| and the fraction beyond ``z_beyond``, each with its permutation p: the
    fraction of ``permutations`` random relabellings of the same systems (group sizes kept) whose statistic
    is at least as large. The cells are correlated and few systems make each SEM, so no fixed fraction
    (such as 5 % beyond 2) is the null; the permutations are.

    Returns ``{"groups": {"a": seeds, "b": seeds, "neither": {seed: verdict}}, "quantities": {...},
    "cells": {...}, "headline": [...]}``; a headline entry is ``(key, A's {mean, sem, n}, B's)``.
    """
    rows = [_row(p) for p in paths]
    rec.check_same_run(rows)
    analysed = [r for r in rows if r["record_stage"] == "analysis" and int(r["event_frame"]) >= 0]
    by = {"a": [r for r in analysed if r["frame_t_flow"] == "minimum"],
          "b": [r for r in analysed if r["frame_t_flow"] == "not a minimum"]}
    if min(len(by["a"]), len(by["b"])) < 2:
        raise rec_io.RecordError(f"{len(by['a'])} records whose frame t is a minimum and {len(by['b'])} whose frame t "
                                 "is not: each group needs at least two (records without frame_t_flow: "
                                 "jampy flow-check)")
    quantities = {}
    for q in FLOW_GROUP_QUANTITIES:
        a, b = (_group_stat([float(r[q]) for r in by[g]]) for g in ("a", "b"))
        p = (float(scipy.stats.ttest_ind(a["values"], b["values"], equal_var=False).pvalue)
             if min(a["n"], b["n"]) > 1 else math.nan)
        quantities[q] = {"a": a, "b": b, "z": _z(a, b), "p": p}
    x, keys = _rank_cells([ensemble.load_system(r["path"]) for r in by["a"] + by["b"]])
    mask = np.arange(len(x)) < len(by["a"])

    def stats(z):
        z = np.abs(z[np.isfinite(z)])
        return (float(np.median(z)), float(np.mean(z > z_beyond))) if len(z) else (math.nan, math.nan)

    z = _cell_z(x, mask)
    valid = np.flatnonzero(np.isfinite(z))
    observed = stats(z)
    rng = np.random.default_rng(seed)
    null = np.array([stats(_cell_z(x, rng.permutation(mask))) for _ in range(permutations)]).reshape(-1, 2)
    p_perm = [float((1 + np.sum(null[:, k] >= observed[k])) / (1 + len(null))) for k in range(2)]
    (ma, sa, na), (mb, sb, nb) = ensemble.mean_sem(x[mask], axis=0), ensemble.mean_sem(x[~mask], axis=0)

    def cell(i, m, s, n):
        return {"mean": float(m[i]), "sem": float(s[i]), "n": int(n[i])}

    worst = int(valid[np.argmax(np.abs(z[valid]))]) if len(valid) else None
    cells = {"n": len(valid), "median_abs_z": observed[0], "fraction_beyond": observed[1], "z_beyond": z_beyond,
             "p_median": p_perm[0], "p_beyond": p_perm[1], "permutations": permutations,
             "left_out": len(keys) - len(valid),
             "worst": None if worst is None else (float(abs(z[worst])), keys[worst], cell(worst, ma, sa, na),
                                                  cell(worst, mb, sb, nb))}
    # the headline cells: the top rearranger of both definitions at the event frame and at the window's far end
    grid = sorted({k[3] for k in keys})
    t_head = max(int(k[0][3:]) for k in keys if k[0].startswith("c_T") and k[0][3:].isdigit())
    headline = [(k, cell(i, ma, sa, na), cell(i, mb, sb, nb)) for i, k in enumerate(keys)
                if k[2] == 1 and k[3] in (grid[0], grid[-1]) and k[0] in ("vibrality", f"c_T{t_head}")]
    return {"groups": {"a": [int(r["seed"]) for r in by["a"]], "b": [int(r["seed"]) for r in by["b"]],
                       "neither": {int(r["seed"]): str(r["frame_t_flow"]) for r in analysed
                                   if r["frame_t_flow"] not in ("minimum", "not a minimum")}},
            "quantities": quantities, "cells": cells, "headline": headline}


def _zcell(z: float) -> str:
    return f"{z:+.1f}" if np.isfinite(z) else "n/a"


#: how the rank definitions read in a table
_DEF_LABEL = {"critical_mode": "critical-mode", "d2min": "D2min"}


def _metric_label(metric: str) -> str:
    """``c_i(T = 50)`` for ``c_T50``; other metric names as they are."""
    return f"c_i(T = {metric[3:]})" if metric.startswith("c_T") and metric[3:].isdigit() else metric


def _num(x: float, fmt: str) -> str:
    """``x`` in ``fmt``; "n/a" where it is NaN (an SEM or p-value of one pair)."""
    return "n/a" if not np.isfinite(x) else f"{x:{fmt}}"


def format_by_flow(cmp: dict) -> str:
    """The Markdown of :func:`compare_by_flow`."""
    g = cmp["groups"]
    lines = ["## Frame t a minimum against frame t past the instability", "",
             f"Frame t a minimum (A: seeds {', '.join(map(str, g['a']))}) against not a minimum (B: seeds "
             f"{', '.join(map(str, g['b']))}), by the gradient flow from it (frame_t_flow)"
             + (f"; in neither: {', '.join(f'seed {s} ({v})' for s, v in g['neither'].items())}" if g["neither"]
                else "")
             + ". Mean ± SEM over systems (n systems); differences in units of the combined SEM (A - B).", "",
             "### Event-frame numbers and headline ranks", "",
             "| quantity | A | B | (A - B) / SEM | Welch p |", "|---|---|---|---|---|"]
    for q, v in cmp["quantities"].items():
        lines.append(f"| {FLOW_GROUP_QUANTITIES[q]} | {v['a']['mean']:.4g} ± {v['a']['sem']:.2g} ({v['a']['n']}) | "
                     f"{v['b']['mean']:.4g} ± {v['b']['sem']:.2g} ({v['b']['n']}) | {_zcell(v['z'])} | {v['p']:.2g} |")
    for (metric, d, _r, dg), ca, cb in cmp["headline"]:
        lines.append(f"| rank of the top {_DEF_LABEL.get(d, d)} particle by {_metric_label(metric)} at dgamma = {dg:g} | "
                     f"{ca['mean']:.4g} ± "
                     f"{ca['sem']:.2g} ({ca['n']}) | {cb['mean']:.4g} ± {cb['sem']:.2g} ({cb['n']}) | "
                     f"{_zcell(_z(ca, cb))} | |")
    c = cmp["cells"]
    lines += ["", "### Rank curves, cell by cell", "", f"Rank curves, cell by cell ({c['n']} cells of ranks.csv: predictor, definition, rearranger, "
              f"dgamma; {', '.join(FLOW_GROUP_SKIP_METRICS)} left out, its T* being trained within each group, and "
              f"{c['left_out']} cells where a group's SEM is 0 or undefined): median |A - B| "
              f"{c['median_abs_z']:.2f} SEM (permutation p = {c['p_median']:.2g}), {100 * c['fraction_beyond']:.1f} % "
              f"beyond {c['z_beyond']:g} SEM (p = {c['p_beyond']:.2g}; {c['permutations']} relabellings of the same "
              "systems)"]
    if c["worst"] is not None:
        z, (metric, d, r, dg), ca, cb = c["worst"]
        lines[-1] += (f"; the largest {z:.1f} SEM ({metric}, {d} rearranger {r}, dgamma = {dg:g}: {ca['mean']:.4f} "
                      f"against {cb['mean']:.4f})")
    lines[-1] += "."
    return "\n".join(lines)
