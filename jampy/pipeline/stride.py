"""What ``analysis.window_stride`` costs in accuracy, measured on stride-1 analyses.

A stride-k analysis diagonalises the window frames t, t - k, t - 2k, ...; every quantity of one
snapshot (ranks, T_opt) depends on that snapshot only, and the held-out T* is chosen per dgamma, so
the stride-k curves are the stride-1 curves at every k-th dgamma, exactly. What a stride loses is
(1) the curve between its points: the stride-1 value at each dropped dgamma against the linear
interpolation of the kept ones, in the curve's own units, in units of the SEM over systems at that
dgamma, and in units of the curve's median SEM over the window (the robust one for a small ensemble:
with two systems the local SEM is |a - b| / 2 and vanishes wherever they happen to agree); (2) every average over the
window (a system's window-mean rank, the T_opt distribution of figure 4 (c, d)): the stride-k
window mean against the stride-1 one, in units of the stride-1 SEM over systems.
"""

from __future__ import annotations

import numpy as np

from jampy.pipeline.ensemble import mean_sem, rank_metrics, stack_by_dgamma


def _kept(grid, step: float, k: int) -> np.ndarray:
    """Grid points at a multiple of k AQS steps from the event (dgamma = 0)."""
    n = np.rint(np.asarray(grid) / step).astype(int)
    return n % k == 0


def stride_errors(systems, strides=(2, 5, 10, 20), dgamma_step: float | None = None) -> list[dict]:
    """Rows ``{metric, stride, n_kept, n_dropped, max_interp_abs, max_interp_sem, max_interp_median_sem,
    max_window_mean_sem}`` per rank curve (largest over definitions and rearrangers) and for ``t_opt``.

    Parameters
    ----------
    systems : list of SystemResult
        Loaded stride-1 analyses (:func:`jampy.pipeline.ensemble.load_system`); those with status ok
        are used (at least 2).
    strides : tuple of int
        The strides k to measure.
    dgamma_step : float, optional
        The AQS strain step (the window grid's spacing); the smallest grid spacing when omitted.

    Returns
    -------
    list of dict
        ``max_interp_abs``: the largest deviation between kept points in the curve's own units (rank
        in [0, 1]; T_opt in AQS steps); ``max_interp_sem``: the same over the local SEM over systems;
        ``max_interp_median_sem``: over the curve's median SEM over the window; ``max_window_mean_sem``:
        the largest change of the per-system window mean, averaged over systems, in units of its SEM.
    """
    good = [s for s in systems if s.ok]
    if len(good) < 2:
        raise ValueError(f"{len(good)} analysed systems: the SEM over systems needs at least 2")
    metrics, n_r = rank_metrics(good)
    metrics["t_opt"] = lambda s: s.data["t_opt"]
    if dgamma_step is None:
        g = np.unique(np.concatenate([s.data["snapshot_dgamma"] for s in good]))
        dgamma_step = float(np.min(np.diff(g))) if len(g) > 1 else 1.0
    rows = []
    for name, fn in metrics.items():
        grid, st = stack_by_dgamma(good, name, lambda s, fn=fn: fn(s)[:, :n_r])  # (sys, def, r, dgamma)
        m, e, _ = mean_sem(st, axis=0)
        w1, we1, _ = mean_sem(np.nanmean(st, axis=-1), axis=0)  # per-system window mean, then over systems
        for k in strides:
            keep = _kept(grid, dgamma_step, k)
            drop = ~keep
            worst = worst_abs = worst_med = 0.0
            if drop.any() and keep.sum() >= 2:
                for d in range(m.shape[0]):
                    for r in range(m.shape[1]):
                        ok = keep & np.isfinite(m[d, r])
                        if ok.sum() < 2:
                            continue
                        dev = np.abs(np.interp(grid[drop], grid[ok], m[d, r, ok]) - m[d, r, drop])
                        fin = np.isfinite(dev)
                        if not fin.any():
                            continue
                        top = float(dev[fin].max())
                        worst_abs = max(worst_abs, top)
                        with np.errstate(invalid="ignore", divide="ignore"):  # SEM 0: a constant curve
                            z = dev / e[d, r, drop]
                        z = z[np.isfinite(z)]
                        worst = max(worst, float(z.max()) if len(z) else 0.0)
                        sem = e[d, r][np.isfinite(e[d, r]) & (e[d, r] > 0)]
                        if len(sem):
                            worst_med = max(worst_med, top / float(np.median(sem)))
            wk, _, _ = mean_sem(np.nanmean(st[..., keep], axis=-1), axis=0)
            with np.errstate(invalid="ignore", divide="ignore"):
                zw = np.abs(wk - w1) / we1
            rows.append({"metric": name, "stride": k, "n_kept": int(keep.sum()), "n_dropped": int(drop.sum()),
                         "max_interp_abs": worst_abs, "max_interp_sem": worst, "max_interp_median_sem": worst_med,
                         "max_window_mean_sem": float(np.nanmax(zw)) if np.isfinite(zw).any() else float("nan")})
    return rows


def format_stride_errors(rows) -> str:
    """Markdown table of :func:`stride_errors`."""
    out = ["| curve | stride | snapshots kept | max deviation between kept points | (local SEM) | "
           "(median SEM) | window mean (SEM) |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['metric']} | {r['stride']} | {r['n_kept']} | {r['max_interp_abs']:.3g} | "
                   f"{r['max_interp_sem']:.2f} | {r['max_interp_median_sem']:.2f} | {r['max_window_mean_sem']:.2f} |")
    return "\n".join(out)


def stride_study(path, strides=(2, 5, 10, 20)) -> str:
    """What ``jampy stride-study PATH`` prints: the stride-1 analyses of ``path`` (a run folder's
    ``seed*/analysis.nc`` or a folder of analysed records) subsampled at each of ``strides``
    (:func:`stride_errors`, :func:`format_stride_errors`). Raises ``ConfigError`` where there are none."""
    from jampy import config as jconfig
    from jampy.pipeline.ensemble import load_system, system_files

    files = system_files(path)
    if not files:
        raise jconfig.ConfigError(f"{path}: no seed*/analysis.nc or analysed records seed*.nc")
    return format_stride_errors(stride_errors([load_system(f) for f in files], strides=strides))
