"""Paired statistics over systems: two quantities measured on the same systems, compared by their difference.

Two predictors (or two settings) evaluated on the same systems share each system's luck: which particle
rearranges, how soft the packing is. Their comparison is the per-system difference, its mean over systems and
the standard error of that mean (the paired SEM, often several times below ``hypot(SEM_1, SEM_2)``), with two
paired tests that assume no normality: the sign test (binomial, ties dropped) and the sign-flip permutation
test of the mean difference (:func:`scipy.stats.permutation_test`, ``permutation_type="samples"``; exact
where ``2^n`` is at most :data:`PERMUTATIONS`). Unpaired statistics are for disjoint groups only.

:func:`claims` tests the paper's main-text claims on an ensemble of analysed records, each as a stated rule;
:func:`compare_minima` pairs two analyses of the same systems (FIRE's frames and the certified minima,
:mod:`jampy.pipeline.certify`) system by system.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.stats

from jampy.pipeline.ensemble import load_system, mean_sem, rank_metrics, stack_by_dgamma, system_files
from jampy.vocabulary import DEFINITIONS, TIE_RULES

__all__ = ["PairedStat", "claims", "compare_minima", "format_claims", "format_minima", "paired", "wilson_interval"]

#: sign-flip resamples of the permutation test (seeded: the p value is reproducible); with n <= 13 systems
#: scipy enumerates all 2^n sign patterns instead
PERMUTATIONS = 9999
#: the permutation test's seed
PERMUTATION_SEED = 20261224
#: two-sided significance level of the verdicts
ALPHA = 0.05
#: "nearly the same rank": the equivalence margin of a paired rank difference, 0.02 (1/50 of the rank range:
#: the rank of the top particle among ~2400 moves by 0.02 when ~50 particles pass it); the claim holds where the
#: 95 % confidence interval of the paired difference lies inside +-this
EQUIVALENCE_MARGIN = 0.02
#: the paper's dgamma at which c_i(T = 10) crosses vibrality for the critical-mode rearranger
CROSSOVER_DGAMMA = 0.0015
#: normal quantile of the two-sided 95 % interval
Z95 = 1.959964


@dataclass
class PairedStat:
    """A paired difference over systems.

    Attributes
    ----------
    mean, sem : float
        Mean of the per-system differences and its standard error (NaN for n < 2).
    n : int
        Systems with both values.
    n_pos, n_neg : int
        Systems whose difference is > 0 and < 0.
    p_sign, p_perm : float
        Two-sided p values of the sign test and of the sign-flip permutation test (NaN for n < 2).
    """

    mean: float
    sem: float
    n: int
    n_pos: int
    n_neg: int
    p_sign: float
    p_perm: float

    @property
    def ci95(self) -> tuple[float, float]:
        """Normal-approximation 95 % interval of the mean difference."""
        return self.mean - Z95 * self.sem, self.mean + Z95 * self.sem

    def text(self, fmt: str = ".3f") -> str:
        """``+0.012 +- 0.004 (n 23; sign 17:6 p 0.035; permutation p 0.006)``."""
        if self.n == 0:
            return "no system"
        sem = "" if math.isnan(self.sem) else f" +- {self.sem:{fmt}}"
        p = "" if math.isnan(self.p_perm) else f"; sign {self.n_pos}:{self.n_neg} p {self.p_sign:.2g}; " \
                                                f"permutation p {self.p_perm:.2g}"
        return f"{self.mean:+{fmt}}{sem} (n {self.n}{p})"


def paired(diff) -> PairedStat:
    """:class:`PairedStat` of per-system differences (NaN entries, systems without both values, dropped)."""
    d = np.asarray(diff, dtype=float).ravel()
    d = d[np.isfinite(d)]
    n = len(d)
    n_pos, n_neg = int((d > 0).sum()), int((d < 0).sum())
    if n == 0:
        return PairedStat(math.nan, math.nan, 0, 0, 0, math.nan, math.nan)
    m = float(d.mean())
    if n < 2:
        return PairedStat(m, math.nan, n, n_pos, n_neg, math.nan, math.nan)
    sem = float(d.std(ddof=1) / math.sqrt(n))
    p_sign = float(scipy.stats.binomtest(n_pos, n_pos + n_neg, 0.5).pvalue) if n_pos + n_neg else 1.0
    if np.all(d == 0):
        p_perm = 1.0
    else:
        res = scipy.stats.permutation_test((d,), np.mean, permutation_type="samples", n_resamples=PERMUTATIONS,
                                           alternative="two-sided", rng=np.random.default_rng(PERMUTATION_SEED))
        p_perm = float(res.pvalue)
    return PairedStat(m, sem, n, n_pos, n_neg, p_sign, p_perm)


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k/n (95 % for the default z; Wilson 1927)."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    den = 1 + z**2 / n
    c = (p + z**2 / (2 * n)) / den
    h = z * math.sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / den
    return (max(0.0, c - h), min(1.0, c + h))


#: decimals to which a system's snapshot dgamma is rounded before it is compared with a window's bounds (the
#: window grid is step count x shear.dgamma: values equal to this precision are one grid point)
DGAMMA_DIGITS = 12


def system_window_mean(values, dgamma, lo: float, hi: float) -> float:
    """NaN-mean of one system's per-snapshot ``values`` over lo <= dgamma < hi, dgamma rounded to
    :data:`DGAMMA_DIGITS` (NaN where the system has no value there)."""
    dg = np.round(np.asarray(dgamma, dtype=float), DGAMMA_DIGITS)
    v = np.asarray(values, dtype=float)[(dg >= lo) & (dg < hi)]
    v = v[np.isfinite(v)]
    return float(v.mean()) if v.size else math.nan


def window_mean(st, grid, lo: float = -math.inf, hi: float = math.inf) -> np.ndarray:
    """Per system (axis 0 of ``st``, last axis dgamma on ``grid``), the mean over the cells with lo <= dgamma < hi
    (NaN-aware; a system with no value there is NaN)."""
    sel = (np.asarray(grid) >= lo) & (np.asarray(grid) < hi)
    x = st[..., sel]
    with np.errstate(invalid="ignore"):
        n = np.isfinite(x).sum(-1)
        s = np.where(np.isfinite(x), x, 0.0).sum(-1)
        return np.where(n > 0, s / np.maximum(n, 1), np.nan)


def _load(paths_or_folder):
    paths = system_files(paths_or_folder) if not isinstance(paths_or_folder, (list, tuple)) else paths_or_folder
    return [load_system(p) for p in paths]


def _curves(good):
    """name -> (grid, (system, definition, rearranger, dgamma)) of the rank metrics, plus T_opt."""
    metrics, n_r = rank_metrics(good)
    out = {name: stack_by_dgamma(good, name, lambda s, fn=fn: fn(s)[:, :n_r]) for name, fn in metrics.items()}
    out["t_opt"] = stack_by_dgamma(good, "t_opt", lambda s: s.data["t_opt"][:, :n_r])
    for q, rule in enumerate(TIE_RULES):
        out[f"t_opt_{rule}"] = stack_by_dgamma(good, "t_opt", lambda s, q=q: s.data["t_opt_rules"][q][:, :n_r])
    return out, n_r


@dataclass
class Claim:
    """One claim of the paper and what the ensemble says about it."""

    claim: str
    rule: str
    result: str
    verdict: str


def _slopes(grid, st) -> np.ndarray:
    """Per system, the least-squares slope of its values against dgamma (NaN with fewer than 3 values)."""
    out = np.full(st.shape[0], np.nan)
    for k in range(st.shape[0]):
        y = st[k]
        ok = np.isfinite(y)
        if ok.sum() >= 3:
            out[k] = np.polyfit(np.asarray(grid)[ok], y[ok], 1)[0]
    return out


def _topt_claims(cur, rule_of: str) -> list[Claim]:
    """The T_opt trend claim under the configured tie rule ``rule_of``, and the same test under the other rules."""
    out = []

    def trend(rule):
        gt, tt = cur[f"t_opt_{rule}"]
        st = [paired(_slopes(gt, tt[:, d, 0])) for d in range(len(DEFINITIONS))]
        return st, all(x.mean < 0 and x.p_perm < ALPHA for x in st)

    st, ok = trend(rule_of)
    out.append(Claim("<T_opt> falls with dgamma for both definitions",
                     f"per system, the least-squares slope of T_opt (top particle) against dgamma; mean slope "
                     f"significantly < 0 for each definition (ties in T_opt: {rule_of})",
                     "; ".join(f"{name}: {x.text('.3g')}" for name, x in zip(DEFINITIONS, st)),
                     "supported" if ok else "not supported"))
    others = {rule: trend(rule) for rule in TIE_RULES if rule != rule_of}
    out.append(Claim("<T_opt> falls with dgamma, whatever rule breaks ties in T_opt",
                     f"the same test with T_opt the {', '.join(others)} of the tied horizons",
                     "; ".join(f"{rule}: " + ", ".join(f"{x.mean:.3g} (p {x.p_perm:.2g})" for x in st_r)
                               for rule, (st_r, _) in others.items()),
                     "supported" if all(o for _, o in others.values()) else
                     "not under " + ", ".join(r for r, (_, o) in others.items() if not o)))
    return out


def claims(paths_or_folder) -> list[Claim]:
    """The paper's main-text claims, each tested on the analysed systems (module docstring) by a stated rule.

    ``paths_or_folder``: a records folder (``seed<K>.nc``), a run folder, or a list of analysis files.
    """
    systems = _load(paths_or_folder)
    good = [s for s in systems if s.ok]
    out = []
    k, n = len(good), len(systems)
    p_event = float(scipy.stats.fisher_exact([[k, n - k], [100, 0]])[1])
    out.append(Claim("a selected event in 100 of 100 systems",
                     "Fisher's exact test of k of n against 100 of 100",
                     f"{k} of {n}; p {p_event:.2g}", "consistent" if p_event >= ALPHA else "not supported"))
    if not good:
        return out
    cur, _ = _curves(good)
    crit, d2 = DEFINITIONS.index("critical_mode"), DEFINITIONS.index("d2min")
    grid, c50 = cur["c_T50"]
    _, c10 = cur["c_T10"]
    _, vib = cur["vibrality"]
    _, held = cur["c_Topt_heldout"]
    top = c50[:, crit, 0]
    m, e, _ = mean_sem(top, axis=0)
    wm = paired(window_mean(top, grid))
    above = int(np.sum(m > 0.875))
    out.append(Claim("the top critical-mode particle ranks > 0.875 by c_i(T = 50) for every dgamma <= 0.002",
                     "the mean over systems above 0.875 at every dgamma, and the window mean's 95 % interval above it",
                     f"{above} of {len(m)} dgamma above; lowest mean {np.nanmin(m):.3f}; window mean "
                     f"{wm.mean:.3f} +- {wm.sem:.3f}",
                     "supported" if above == len(m) and wm.ci95[0] > 0.875 else "not supported"))
    diff = paired(window_mean(top - vib[:, crit, 0], grid))
    lo, hi = diff.ci95
    out.append(Claim("vibrality ranks the top critical-mode particle nearly the same as c_i(T = 50)",
                     f"paired c_i(T = 50) - vibrality, window mean; 95 % interval within +-{EQUIVALENCE_MARGIN}",
                     diff.text(), "supported" if -EQUIVALENCE_MARGIN < lo and hi < EQUIVALENCE_MARGIN
                     else "not supported"))
    dm = paired(window_mean(c50[:, d2, 0], grid))
    out.append(Claim("the top D2min particle ranks between 0.75 and 0.85 by c_i(T = 50)",
                     "window mean over systems inside [0.75, 0.85]",
                     f"{dm.mean:.3f} +- {dm.sem:.3f} (n {dm.n})",
                     "supported" if 0.75 <= dm.mean <= 0.85 else "not supported"))
    below = paired(window_mean(c10[:, crit, 0] - vib[:, crit, 0], grid, hi=CROSSOVER_DGAMMA))
    beyond = paired(window_mean(c10[:, crit, 0] - vib[:, crit, 0], grid, lo=CROSSOVER_DGAMMA))
    ok = below.mean < 0 and below.p_perm < ALPHA and not (beyond.mean < 0 and beyond.p_perm < ALPHA)
    out.append(Claim("c_i(T = 10) ranks the top critical-mode particle below vibrality for dgamma < 0.0015 and "
                     "at or above it beyond",
                     "paired c_i(T = 10) - vibrality: window mean below 0.0015 significantly < 0, beyond not "
                     "significantly < 0",
                     f"below: {below.text()}; beyond: {beyond.text()}", "supported" if ok else "not supported"))
    out += _topt_claims(cur, good[0].event.t_opt_ties)
    parts, ok = [], True
    for d, name in enumerate(DEFINITIONS):
        h = paired(window_mean(held[:, d, 0] - vib[:, d, 0], grid))
        parts.append(f"{name}: {h.text()}")
        ok &= h.mean > 0 and h.p_perm < ALPHA
    out.append(Claim("c_i at the optimal horizon ranks the rearranger above vibrality",
                     "paired c_i(T*) - vibrality, window mean, T* chosen on the other half of the systems (held out)",
                     "; ".join(parts), "supported" if ok else "not supported"))
    cd = paired(window_mean(c50[:, crit, 0] - c50[:, d2, 0], grid))
    out.append(Claim("controllability predicts D2min rearrangers as well as critical-mode ones",
                     "paired c_i(T = 50) rank of the top critical-mode minus the top D2min particle, window mean; "
                     "not significantly > 0", cd.text(),
                     "supported" if not (cd.mean > 0 and cd.p_perm < ALPHA) else "not supported"))
    return out


def format_claims(rows: list[Claim], fmt: str = "text") -> str:
    """The claims as a Markdown table (``fmt="markdown"``) or plain lines."""
    if fmt == "markdown":
        lines = ["| Claim of the paper | Test | N = 2500 ensemble | Verdict |", "|---|---|---|---|"]
        lines += [f"| {c.claim} | {c.rule} | {c.result} | {c.verdict} |" for c in rows]
        return "\n".join(lines)
    return "\n".join(f"{c.claim}\n  test: {c.rule}\n  result: {c.result}\n  verdict: {c.verdict}" for c in rows)


#: event-frame numbers of the paired comparison of two analyses: attribute -> label
EVENT_NUMBERS = {"event_frame": "selected frame t", "omega_c": "omega_C", "spearman": "Spearman rho",
                 "critical_overlap": "critical-mode overlap"}


def compare_minima(paths_a, paths_b) -> dict:
    """Two analyses of the same systems paired by seed (e.g. A = FIRE's frames, B = certified minima).

    Returns ``seeds`` (those analysed ok in both), ``event`` (label -> :class:`PairedStat` of B - A), ``per_system``
    (seed -> label -> (A, B); for the rearranger sets (NaN, the fraction of A's top 5 that B shares)),
    ``rearrangers`` (definition -> mean, SEM and n of that fraction: B's event is A's rearrangement where it is 1)
    and ``curves`` (metric -> definition -> rearranger -> dict of the window-mean
    :class:`PairedStat`, the median and largest |mean difference| / SEM over the dgamma cells, the fraction of
    cells beyond 2 SEM, and ``max_shift_sem``: the largest |mean difference| over the cells in units of the SEM of
    A's curve there, its error bar in figures 3-4; NaN where A's curve has a single system or no spread).
    """
    a = {s.seed: s for s in _load(paths_a) if s.ok}
    b = {s.seed: s for s in _load(paths_b) if s.ok}
    seeds = sorted(set(a) & set(b))
    out = {"seeds": seeds, "only_a": sorted(set(a) - set(b)), "only_b": sorted(set(b) - set(a)), "event": {},
           "per_system": {}, "curves": {}, "rearrangers": {}}
    if not seeds:
        return out
    for key, label in EVENT_NUMBERS.items():
        va = np.array([float(a[s].event_frame if key == "event_frame" else getattr(a[s].event, key)) for s in seeds])
        vb = np.array([float(b[s].event_frame if key == "event_frame" else getattr(b[s].event, key)) for s in seeds])
        out["event"][label] = paired(vb - va)
        for s, x, y in zip(seeds, va, vb):
            out["per_system"].setdefault(s, {})[label] = (x, y)
    for di, dname in enumerate(DEFINITIONS):
        label = f"same top-5 {dname} particles"
        frac = []
        for s in seeds:
            ra, rb = a[s].data["rearrangers"][di], b[s].data["rearrangers"][di]
            k = min(len(ra), len(rb))
            frac.append(len(set(ra[:k].tolist()) & set(rb[:k].tolist())) / k if k else math.nan)
            out["per_system"][s][label] = (math.nan, frac[-1])
        out["rearrangers"][dname] = mean_sem(np.array(frac))
    ca, n_ra = _curves([a[s] for s in seeds])
    cb, n_rb = _curves([b[s] for s in seeds])
    for name in ca:
        ga, sa = ca[name]
        gb, sb = cb[name]
        ra, rb = np.round(ga, DGAMMA_DIGITS), np.round(gb, DGAMMA_DIGITS)
        common = np.intersect1d(ra, rb)
        n_r = min(n_ra, n_rb)
        cells_a = sa[..., np.searchsorted(ra, common)][:, :, :n_r]
        d = sb[..., np.searchsorted(rb, common)][:, :, :n_r] - cells_a
        m, e, _ = mean_sem(d, axis=0)
        _, e_a, _ = mean_sem(cells_a, axis=0)  # the SEM of A's curve (its error bar)
        with np.errstate(invalid="ignore", divide="ignore"):
            z = np.abs(m) / e
            shift = np.abs(m) / e_a
        out["curves"][name] = {
            dname: {r + 1: {"window": paired(window_mean(d[:, di, r], common)),
                            "median_z": float(np.nanmedian(z[di, r])) if np.isfinite(z[di, r]).any() else math.nan,
                            "max_z": float(np.nanmax(z[di, r])) if np.isfinite(z[di, r]).any() else math.nan,
                            "beyond_2sem": float(np.mean(z[di, r][np.isfinite(z[di, r])] > 2))
                            if np.isfinite(z[di, r]).any() else math.nan,
                            "cells": int(np.isfinite(z[di, r]).sum()),
                            "max_shift_sem": float(np.nanmax(shift[di, r])) if np.isfinite(shift[di, r]).any()
                            else math.nan}
                    for r in range(d.shape[2])}
            for di, dname in enumerate(DEFINITIONS)}
    return out


def format_minima(cmp: dict, fmt: str = "text", label_a: str = "A", label_b: str = "B") -> str:
    """:func:`compare_minima` as Markdown tables (``fmt="markdown"``) or text with the same rows."""
    md = fmt == "markdown"
    lines = [f"{'### ' if md else ''}Paired differences {label_b} - {label_a} over {len(cmp['seeds'])} systems "
             f"(seeds {', '.join(map(str, cmp['seeds']))})", ""]
    if cmp["only_a"] or cmp["only_b"]:
        lines += [f"Analysed in {label_a} only: seeds {cmp['only_a'] or 'none'}; in {label_b} only: seeds "
                  f"{cmp['only_b'] or 'none'}.", ""]
    if not cmp["seeds"]:
        return "\n".join(lines)
    lines += ["| Event-frame number | Mean difference +- paired SEM (tests) |", "|---|---|"] if md else []
    for label, st in cmp["event"].items():
        lines.append(f"| {label} | {st.text('.4g')} |" if md else f"{label}: {st.text('.4g')}")
    for dname, (m, e, n) in cmp["rearrangers"].items():
        row = f"fraction of the top-5 {dname} particles shared | {float(m):.2f} +- {float(e):.2f} (n {int(n)})"
        lines.append(f"| {row} |" if md else row.replace(" | ", ": "))
    lines += ["", "| Metric | Definition | Rearranger | Window-mean difference | median / max cell z | "
                  "cells beyond 2 SEM |", "|---|---|---|---|---|---|"] if md else [""]
    for name, by_def in cmp["curves"].items():
        for dname, by_r in by_def.items():
            for r, c in by_r.items():
                row = (f"{name} | {dname} | {r} | {c['window'].text()} | {c['median_z']:.2f} / {c['max_z']:.2f} | "
                       f"{100 * c['beyond_2sem']:.0f} % of {c['cells']}")
                lines.append(f"| {row} |" if md else row.replace(" | ", "  "))
    heads = [*(f"{label} {label_a} -> {label_b}" for label in EVENT_NUMBERS.values()),
             *(f"top-5 {d} shared" for d in DEFINITIONS)]
    lines += ["", "| Seed | " + " | ".join(heads) + " |", "|---" * (1 + len(heads)) + "|"] if md else [""]
    for s, row in cmp["per_system"].items():
        cells = [f"{y:.2f}" if math.isnan(x) else f"{x:.4g} -> {y:.4g}" for x, y in row.values()]
        lines.append(f"| {s} | " + " | ".join(cells) + " |" if md else f"seed {s}: " + "; ".join(cells))
    return "\n".join(lines)
