"""How far a run is (``jampy status results/<run>``): per system the stage reached, what is running with
its latest rate and ETA, skipped systems with their reason, failures with the log to read."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from jampy.io import analysis_nc, benchmark

#: a job log written to within this many seconds counts as running (the jobs log at least every ~minute)
RUNNING_S = 300.0

#: stage -> the file whose existence marks it done, in workflow order
STAGES = (("prepared", "initial.data"), ("jammed", "jammed.data"), ("sheared", "shear.nc"),
          ("analysed", "analysis.nc"))
#: the rule whose log describes the work towards each next stage
RULE_OF = {"": "prepare", "prepared": "jam", "jammed": "shear", "sheared": "analyse_system"}


@dataclass
class SystemStatus:
    """One system of a run: ``stage`` reached, ``state`` (done, running, waiting, failed, skipped)."""

    seed: int
    stage: str
    state: str
    detail: str = ""
    log: str = ""


def _last_line(path: Path) -> str:
    try:
        with path.open("rb") as fh:
            fh.seek(0, 2)
            fh.seek(max(0, fh.tell() - 4096))
            lines = [ln for ln in fh.read().decode(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    return lines[-1] if lines else ""


def _analysis_attrs(path: Path) -> dict:
    try:
        at = analysis_nc.read_attrs(path)
    except ValueError:
        return {"status": "unreadable", "reason": f"{path} cannot be read: delete it to recompute"}
    return {k: at[k] for k in ("status", "reason") if k in at}


def compression_progress(partial: Path, expected_steps: float) -> str:
    """``step k of ~n expected (x %)`` from a running compression's checkpoint record."""
    rec = partial / "record.tsv"
    try:
        rows = [ln.split() for ln in rec.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    except OSError:
        return ""
    if not rows:
        return ""
    k, p = int(rows[-1][0]), float(rows[-1][2])
    return f"compression step {k} of ~{expected_steps:.0f} expected ({100 * k / expected_steps:.0f} %), p {p:.3g}"


def window_progress(run_dir: Path, seed: int, n_chunks: int | None, now: float) -> tuple[str, bool]:
    """``(detail, running)`` of a system's window chunks (``analysis.frames_per_job > 0``): how many are done
    (``seed<K>/window/chunk<i>.npz``), and the latest line of each running one (a chunk log written to within
    :data:`RUNNING_S`); ``("", False)`` when no chunk has started."""
    d = run_dir / f"seed{seed}" / "window"
    done = {p.stem for p in d.glob("chunk*.npz")}
    logs = sorted(run_dir.glob(f"logs/analyse_window/seed{seed}_chunk*.log"))
    running = [lg for lg in logs if lg.stem.split("_", 1)[1] not in done and now - lg.stat().st_mtime < RUNNING_S]
    if not done and not logs:
        return "", False
    total = f" of {n_chunks}" if n_chunks else ""
    parts = [f"window chunks: {len(done)}{total} done"]
    if running:
        parts.append(f"{len(running)} running (" + "; ".join(_last_line(lg).split("] ", 1)[-1] for lg in running) + ")")
    return ", ".join(parts), bool(running)


def system_status(run_dir: Path, seed: int, expected_steps: float | None = None, now: float | None = None,
                  n_chunks: int | None = None) -> SystemStatus:
    """The status of ``run_dir/seed<K>`` from its files and job logs (``n_chunks``: the run's window chunks per
    system, for the progress of a chunked analysis)."""
    now = time.time() if now is None else now
    d = run_dir / f"seed{seed}"
    stage = ""
    for name, f in STAGES:
        if (d / f).exists():
            stage = name
    if stage == "analysed":
        at = _analysis_attrs(d / "analysis.nc")
        if at.get("status") == "ok":
            return SystemStatus(seed, stage, "done")
        state = "failed" if at.get("status") == "unreadable" else "skipped"
        return SystemStatus(seed, stage, state, str(at.get("reason", "")), str(d / "analysis.nc"))
    rule = RULE_OF[stage]
    log = run_dir / "logs" / rule / f"seed{seed}.log"
    if stage == "sheared" and not log.exists():  # a chunked analysis: its window chunks come first
        detail, running = window_progress(run_dir, seed, n_chunks, now)
        return SystemStatus(seed, stage, "running" if running else "waiting", f"analyse_window: {detail}"[:300]
                            if detail else "")
    if not log.exists():
        return SystemStatus(seed, stage or "not started", "waiting")
    last = _last_line(log)
    # the job log is written every ~100 steps; LAMMPS' own log and the checkpoint at every step
    touched = [log, *d.glob("*.lammps.log"), *d.glob("*.partial/*")]
    age = now - max(p.stat().st_mtime for p in touched if p.exists())
    if "error" in last.lower() or "Traceback" in last or "exited with status" in last:
        return SystemStatus(seed, stage or "not started", "failed", last[-200:], str(log))
    if age < RUNNING_S:
        detail = last.split("] ", 1)[-1]
        if rule == "jam" and expected_steps and (d / "jammed.partial").exists():
            detail = compression_progress(d / "jammed.partial", expected_steps) + "; " + detail
        return SystemStatus(seed, stage or "not started", "running", f"{rule}: {detail}"[:300], str(log))
    return SystemStatus(seed, stage or "not started", "stopped",
                        f"{rule} log idle for {age / 60:.0f} min (killed? rerun snakemake: it resumes)", str(log))


def run_status(run_dir, seeds, expected_steps: float | None = None, n_chunks: int | None = None
               ) -> list[SystemStatus]:
    """:func:`system_status` of every seed."""
    run_dir = Path(run_dir)
    return [system_status(run_dir, s, expected_steps, n_chunks=n_chunks) for s in seeds]


def benchmark_wall(run_dir) -> float:
    """Sum of the wall seconds of every job of the run (Snakemake benchmark files), with the runs killed before a
    resumed compression or shear (the ``# earlier_runs`` line of its compress.tsv or shear.tsv), which a job's
    benchmark, holding its last run only, leaves out."""
    total = 0.0
    for p in Path(run_dir).glob("benchmarks/**/*.tsv"):
        try:
            row = benchmark.last_row(p)
            total += benchmark.wall_seconds(row) if row else 0.0
        except (OSError, KeyError, ValueError):
            continue
    for p in (*Path(run_dir).glob("seed*/compress.tsv"), *Path(run_dir).glob("seed*/shear.tsv")):
        try:
            total += (benchmark.earlier_runs(p) or {}).get("wall_s", 0.0)
        except (OSError, ValueError, IndexError):
            continue
    return total


def summary_line(run_dir, statuses) -> str:
    """``run <name>: K analysed, S skipped, F failed, R running, W waiting; job time T``."""
    counts = {}
    for st in statuses:
        key = {"done": "analysed"}.get(st.state, st.state)
        counts[key] = counts.get(key, 0) + 1
    order = ("analysed", "skipped", "failed", "running", "stopped", "waiting")
    parts = [f"{counts[k]} {k}" for k in order if counts.get(k)]
    wall = benchmark_wall(run_dir)
    return (f"run {Path(run_dir).name}: {len(statuses)} systems: " + ", ".join(parts)
            + f"; job time {wall / 3600:.2f} h summed over jobs")


def end_of_run_line(run_dir, seeds) -> str | None:
    """The line Snakemake's onsuccess / onerror print (:func:`summary_line` with a pointer to ``jampy status``),
    or None where the run's folder does not exist: an invocation for another target (``snakemake test``) that
    touched no system of the run has nothing to say about it."""
    if not Path(run_dir).is_dir():
        return None
    return summary_line(run_dir, run_status(run_dir, seeds)) + f" (details: jampy status {run_dir})"


def format_status(run_dir, statuses) -> str:
    """The table printed by ``jampy status``."""
    lines = [f"{'seed':>5}  {'stage':<12} {'state':<8} detail"]
    for st in statuses:
        extra = st.detail + (f"  [log: {st.log}]" if st.state in ("failed", "stopped") and st.log else "")
        lines.append(f"{st.seed:>5}  {st.stage:<12} {st.state:<8} {extra}")
    lines.append(summary_line(run_dir, statuses))
    return "\n".join(lines)


def status_text(run=None, summary: bool = False) -> str:
    """What ``jampy status [RUN] [--summary]`` prints for the run folder ``run`` (default: the run of
    ./config.yaml, :func:`jampy.pipeline.run_config.run_folder`): per system the stage, running jobs with rate
    and ETA, skipped and failed ones (:func:`format_status`), or with ``summary`` the one line of
    :func:`summary_line`. The seeds, expected compression steps and window chunks come from the run's saved
    config.yaml; without one, the seeds are those of its ``seed<K>`` folders."""
    import yaml

    from jampy import config as jconfig
    from jampy.pipeline.run_config import run_folder

    run_dir = run_folder(run)
    saved = run_dir / "config.yaml"
    expected, seeds, chunks = None, None, None
    if saved.exists():
        cfg = jconfig.validate(yaml.safe_load(saved.read_text()), ensemble=True)
        seeds = jconfig.seeds(cfg)
        from jampy.pipeline.estimate import estimate

        expected = estimate(cfg)["compression_steps"]
        chunks = jconfig.n_window_chunks(cfg) or None
    if seeds is None:
        from jampy.io.paths import seed_of

        seeds = sorted(k for p in run_dir.glob("seed*") if (k := seed_of(p.name)) is not None)
    statuses = run_status(run_dir, seeds, expected, chunks)
    return summary_line(run_dir, statuses) if summary else format_status(run_dir, statuses)
