"""The paper's main-text statements on its N = 2500 ensemble, set against an ensemble of analysed systems.

Teich, Kim & Bassett state in their main text (method.md, sections 6-7; figures 3 and 4): the top critical-mode
particle ranks above 0.875 by c_i(T = 50) at every dgamma <= 0.002, and vibrality ranks it nearly the same; the
top D2min particle ranks between 0.75 and 0.85 by c_i(T = 50); c_i(T = 10) ranks the rearranger below
vibrality for dgamma < 0.0015 and at or above it beyond; <T_opt> falls with dgamma for both definitions; every
one of their 100 systems has a selected event. :func:`headline` gives our number beside each statement, from
the same rank curves as ranks.csv (:func:`jampy.pipeline.ensemble.rank_curves`, rearranger 1) and, where two
predictors are compared on the same systems, from each system's paired difference (mean ± SEM over systems).
"""

from __future__ import annotations

import numpy as np

from jampy.pipeline.ensemble import rank_curves
from jampy.pipeline.paired import CROSSOVER_DGAMMA, DGAMMA_DIGITS, paired, system_window_mean, wilson_interval
from jampy.vocabulary import DEFINITIONS, TIE_RULES

#: the dgamma splitting the window into its near (dgamma < it) and far half for the trend of <T_opt>
WINDOW_HALF = 0.001
#: the paper's main-text statements, by key of :func:`headline`'s rows
PAPER = {
    "cm_c50": "> 0.875 at every dgamma <= 0.002",
    "cm_c50_minus_v": "nearly the same as by c_i(T = 50)",
    "d2_c50": "between 0.75 and 0.85",
    "c10_minus_v_near": "below vibrality (< 0) for dgamma < 0.0015",
    "c10_minus_v_far": "at or above vibrality (>= 0) for dgamma >= 0.0015",
    "topt_trend": "falls with dgamma (< 0)",
    "selected": "100 of 100 systems",
}

#: the paper's statements in full, for the short table (:func:`headline`'s ``brief``; README.md)
STATEMENTS = {
    "cm_c50": "the top critical-mode particle ranks > 0.875 by c_i(T = 50) at every dgamma <= 0.002",
    "cm_c50_minus_v": "vibrality ranks it nearly the same",
    "d2_c50": "the top D2min particle ranks between 0.75 and 0.85 by c_i(T = 50)",
    "c10_minus_v_near": "c_i(T = 10) ranks the rearranger below vibrality for dgamma < 0.0015",
    "c10_minus_v_far": "and at or above it beyond",
    "topt_trend": "<T_opt> falls with dgamma for both definitions",
    "selected": "a selected event in 100 of 100 systems",
}

_LABEL = {"critical_mode": "top critical-mode particle", "d2min": "top D2min particle"}


def _ms(m, e, n=1, fmt=".3f") -> str:
    """``0.966 ± 0.0082``: the mean in ``fmt``, its SEM to 2 significant digits; the mean alone where the SEM is
    undefined (one system), "n/a" for n = 0."""
    if not n:
        return "n/a"
    return f"{m:{fmt}} ± {e:.2g}" if np.isfinite(e) else f"{m:{fmt}}"


def _curve(rows, metric: str, definition: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(dgamma, mean, SEM, n) of rearranger 1's curve ``metric`` (ranks.csv rows), ascending in dgamma, the
    points without a value left out."""
    pts = sorted((float(r["dgamma"]), float(r["mean"]), float(r["sem"]), int(r["n_systems"])) for r in rows
                 if r["metric"] == metric and r["definition"] == definition and int(r["rearranger"]) == 1)
    a = np.array([p for p in pts if p[3] > 0], dtype=float).reshape(-1, 4)
    return a[:, 0], a[:, 1], a[:, 2], a[:, 3].astype(int)


def _paired(good, fn, lo: float, hi: float):
    """(mean, SEM, n) over systems of each system's window mean of ``fn(system)`` (per snapshot) over
    lo <= dgamma < hi (:func:`jampy.pipeline.paired.paired`)."""
    st = paired([system_window_mean(fn(s), s.data["snapshot_dgamma"], lo, hi) for s in good])
    return st.mean, st.sem, st.n


def _n_range(n) -> str:
    lo, hi = int(np.min(n)), int(np.max(n))
    return f"n = {lo}" if lo == hi else f"n = {lo}-{hi}"


def headline(systems, *, n_selected: int | None = None, n_systems: int | None = None) -> list[dict]:
    """Our value beside each of the paper's main-text statements (:data:`PAPER`).

    Parameters
    ----------
    systems : list of jampy.pipeline.ensemble.SystemResult
        The analysed systems (those without a selected event are left out of the ranks).
    n_selected, n_systems : int, keyword, optional
        Systems with a selected event and systems sheared (default: counted in ``systems``); the records give
        them from every record, analysed or not.

    Returns
    -------
    list of dict
        One row per statement: ``key``, ``quantity``, ``paper`` (the statement), ``ours`` (text: mean ± SEM
        over systems, n systems), ``brief`` (the same in short, :func:`brief_table`) and, for the paired
        comparisons, ``stats`` (definition -> (mean, SEM, n)); the selected-event row alone where no system has a
        selected event.
    """
    good = [s for s in systems if s.ok]
    if n_systems is None:
        n_systems = len(systems)
    if n_selected is None:
        n_selected = len(good)
    lo, hi = wilson_interval(n_selected, n_systems)
    selected = {"key": "selected", "quantity": "systems with a selected event", "paper": PAPER["selected"],
                "ours": f"{n_selected} of {n_systems} ({n_selected / n_systems:.2f}, 95 % Wilson interval "
                        f"[{lo:.2f}, {hi:.2f}])", "brief": f"{n_selected} of {n_systems} (95 % interval [{lo:.2f}, {hi:.2f}])"}
    if not good:
        return [selected]
    rows, trows = rank_curves(good)
    span = max(float(np.max(s.data["snapshot_dgamma"])) for s in good) + 10.0 ** -DGAMMA_DIGITS
    T10, T50 = 10, 50  # the paper's two horizons (analysis.T_report)
    c = {T: (lambda s, t=T: s.data["rank_c"][:, 0, :, t - 1]) for T in (T10, T50)}  # (definition, snapshot)

    def v(s):
        return s.data["rank_v"][:, 0, :]

    out = []
    g, m, e, n = _curve(rows, f"c_T{T50}", "critical_mode")
    k = int(np.argmin(m))
    ends = f"{_ms(m[0], e[0])} at dgamma = {g[0]:g}, {_ms(m[-1], e[-1])} at {g[-1]:g}"
    low = "lowest at the far end" if k == len(m) - 1 else f"lowest {_ms(m[k], e[k])} at dgamma = {g[k]:g}"
    out.append({"key": "cm_c50", "quantity": "rank of the top critical-mode particle by c_i(T = 50)",
                "ours": f"{ends} ({low}; {_n_range(n)})",
                "brief": ends + ("" if k == len(m) - 1 else f"; lowest {m[k]:.3f}")})
    d = _paired(good, lambda s: c[T50](s)[0] - v(s)[0], 0.0, span)
    gv, mv, _, _ = _curve(rows, "vibrality", "critical_mode")
    worst = float(np.max(np.abs(np.interp(g, gv, mv) - m))) if len(gv) else float("nan")
    out.append({"key": "cm_c50_minus_v", "quantity": "the same particle by vibrality: r_c(T = 50) - r_v",
                "ours": f"{_ms(*d[:2], d[2], '+.4f')} (window mean, paired, n = {d[2]}); the mean curves differ by "
                        f"at most {worst:.4f} at any dgamma", "stats": {"critical_mode": d},
                "brief": f"r_c(T = 50) - r_v = {_ms(*d[:2], d[2], '+.4f')} (paired); the mean curves at most {worst:.4f} "
                         "apart"})
    g, m, e, n = _curve(rows, f"c_T{T50}", "d2min")
    w = _paired(good, lambda s: c[T50](s)[1], 0.0, span)
    out.append({"key": "d2_c50", "quantity": "rank of the top D2min particle by c_i(T = 50)",
                "ours": f"{np.min(m):.3f} to {np.max(m):.3f} over dgamma; {_ms(m[0], e[0])} at dgamma = {g[0]:g}, "
                        f"{_ms(m[-1], e[-1])} at {g[-1]:g}; window mean {_ms(*w[:2], w[2])} ({_n_range(n)})",
                "brief": f"{np.min(m):.3f} to {np.max(m):.3f} across the window"})
    for key, lo, hi, where in (("c10_minus_v_near", 0.0, CROSSOVER_DGAMMA, f"dgamma < {CROSSOVER_DGAMMA:g}"),
                               ("c10_minus_v_far", CROSSOVER_DGAMMA, span, f"dgamma >= {CROSSOVER_DGAMMA:g}")):
        cells, stats, brief = [], {}, []
        for di, dname in enumerate(DEFINITIONS):
            p = stats[dname] = _paired(good, lambda s, di=di: c[T10](s)[di] - v(s)[di], lo, hi)
            cells.append(f"{_LABEL[dname]} {_ms(*p[:2], p[2], '+.4f')} (n = {p[2]})")
            brief.append(f"{_ms(*p[:2], p[2], '+.4f')} ({_LABEL[dname].removeprefix('top ')})")
        out.append({"key": key, "quantity": f"r_c(T = 10) - r_v, paired, mean over {where}", "ours": "; ".join(cells),
                    "stats": stats, "brief": f"r_c(T = 10) - r_v over {where}: " + ", ".join(brief)})
    out.append(_topt_row(good, trows, span))
    for r in out:
        r["paper"] = PAPER[r["key"]]
    return [*out, selected]


def _topt_row(good, trows, span: float) -> dict:
    """:func:`headline`'s row of the <T_opt> trend: per definition the far window half minus the near one,
    paired over systems, and the mean curve's ends (t_opt.csv rows ``trows``)."""
    cells, stats, brief = [], {}, []
    for di, dname in enumerate(DEFINITIONS):
        def topt(s, di=di):
            return s.data["t_opt_rules"][TIE_RULES.index(s.event.t_opt_ties)][di, 0]

        near = np.array([system_window_mean(topt(s), s.data["snapshot_dgamma"], 0.0, WINDOW_HALF) for s in good])
        far = np.array([system_window_mean(topt(s), s.data["snapshot_dgamma"], WINDOW_HALF, span) for s in good])
        st = paired(far - near)
        dm, de, dn = st.mean, st.sem, st.n
        stats[dname] = (float(dm), float(de), int(dn))
        tg = sorted((float(r["dgamma"]), float(r["mean"]), float(r["sem"])) for r in trows
                    if r["definition"] == dname and int(r["rearranger"]) == 1 and int(r["selected"])
                    and np.isfinite(float(r["mean"])))
        ends = (f": {_ms(tg[0][1], tg[0][2], 1, '.0f')} tau at dgamma = {tg[0][0]:g}, {_ms(tg[-1][1], tg[-1][2], 1, '.0f')} "
                f"at {tg[-1][0]:g}") if tg else ""
        if tg:
            brief.append(f"{_LABEL[dname].removeprefix('top ')} {_ms(tg[0][1], tg[0][2], 1, '.0f')} -> "
                         f"{_ms(tg[-1][1], tg[-1][2], 1, '.0f')} tau")
        cells.append(f"{_LABEL[dname]}{ends}; far half - near half {_ms(float(dm), float(de), int(dn), '+.1f')} tau "
                     f"(n = {int(dn)})")
    return {"key": "topt_trend", "quantity": f"<T_opt> (tie rule {good[0].event.t_opt_ties}): window half "
            f"dgamma >= {WINDOW_HALF:g} minus dgamma < {WINDOW_HALF:g}, paired", "ours": "; ".join(cells),
            "stats": stats, "brief": ", ".join(brief) + f" from dgamma = {tg[0][0]:g} to {tg[-1][0]:g}"}


def brief_table(rows) -> list[str]:
    """The short Markdown table of :func:`headline`'s rows: the paper's statement in full beside our number in
    brief (README.md's table: ``jampy records DIR --section brief``)."""
    if not rows:
        return []
    return (["| the paper's statement (main text, N = 2500) | ours (mean ± SEM over systems) |", "| --- | --- |"]
            + [f"| {STATEMENTS[r['key']]} | {r['brief']} |" for r in rows])
