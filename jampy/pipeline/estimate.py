"""Cost of a configuration before running it: CPU time per stage and disk use (``jampy estimate``).

A power-law model fitted to runs measured on the project's 2-core machine (docs/benchmarks/index.md,
"Cost model"): per system, compression CPU = a_c (N / 256)^b_c x (steps / 3400) x f_dt,
shear CPU = a_s (N / 256)^b_s x (frames / 1001) x f_dt, analysis = window snapshots x t_eigh(N)
+ frames x t_frame(N) + the gradient flow from frame t (:func:`flow_seconds`). The FIRE-step factors f_dt are the measured iteration ratios of the
paper's step 0.005 to 0.05 (compression 17x, shear 32x), interpolated in log(dt). Compression
steps below jamming (phi < 0.84) and above it are counted apart, so that larger steps below jamming
(``compression.dphi_unjammed``) and the extrapolated starts (``*.extrapolate``) take their measured
factors. Errors of
the model on measured configurations are in docs/benchmarks/index.md; treat it as +-50 %.
"""

from __future__ import annotations

import math

import numpy as np

from jampy import config as jconfig

#: measured anchors (CPU seconds on the project machine, one core per job)
COMPRESS_S_256 = 48.9  # default FIRE, dphi 1e-4 from 0.6 to p = 0.02 (3400 steps), N = 256
COMPRESS_EXP = 1.29  # from 48.9 s, 116 s, 292 s at N = 256, 512, 1024
SHEAR_S_256 = 8.6  # 1001 AQS frames, N = 256
SHEAR_EXP = 1.06  # 8.6 s, 17.0 s, 37 s at N = 256, 512, 1024
STEPS_REF = 3400  # compression steps of the reference protocol
DT_REF = 0.05
DT_FACTOR = {"compression": 17.0, "shear": 32.0}  # cost ratio of dt 0.005 to dt 0.05 at N = 256 ...
DT_FACTOR_EXP = {"compression": 0.09, "shear": 0.17}  # ... growing as N^x (21x and 47x measured at N = 2500)
#: compression.dphi_unjammed: a step below jamming of dphi_unjammed costs (dphi_unjammed / dphi)^0.66
#: steps of dphi (fitted to dphi10's measured 1.62x and 1.63x less compression CPU at N = 256 and 512,
#: where step counting alone predicts 2.7x)
UNJAMMED_STEP_EXP = 0.66
#: compression.extrapolate: CPU ratio of the affine to the extrapolated start, below and above jamming
#: (fitted to the measured 2.08x for extrap and 3.2x for extrap + dphi10 at N = 256; the model then gives
#: 2.08x and 3.2x at every N, measured 2.09x and 2.7x at N = 512, 2.06x for extrap at N = 1024, 1.93x
#: and 1.8x at N = 2500 (1 seed));
#: shear.extrapolate: 1.94x at N = 1024 (8 packings), 1.55x at N = 2500 (1); docs/benchmarks/index.md,
#: "Extrapolated starts"
EXTRAPOLATE_FACTOR = {"unjammed": 2.27, "jammed": 1.73, "shear": 1.7}
OVERHEAD_S = 8.0  # per system: start-up of 4 jobs (Python, LAMMPS, table read), measured on the tiny run
REPORT_S = 15.0  # the report job (figures), small ensembles
#: one full analysed frame (rattlers, Hessian, dense spectrum, vibrality, c_i for T = 1..100), seconds
EIGH_S = {256: 0.047, 512: 0.203, 1024: 1.56, 2500: 22.4}
PER_FRAME_S_256 = 1.6e-3  # <D2min>(t, t+1) and the lowest modes of one frame, N = 256 (linear in N)
#: league table per window snapshot at N = 512 (linear in N): the per-system scores (Voronoi, local
#: stresses, 7 predictors) and the ensemble's softness evaluation (structure functions); measured
#: 18 + 11 CPU-s over 6 x 201 snapshots of the default ensemble (docs/benchmarks/index.md, "Every event and the league table on the default ensemble")
LEAGUE_SNAPSHOT_S_512 = 0.024
#: analysis.every_event: windows per analysed system (10 events in 6 systems of the default N = 512
#: ensemble; the windows hardly overlap), a measured factor on the window work
EVERY_EVENT_WINDOWS = 1.67
#: analysis.flow_check_steps: the gradient flow from the selected frame t (jampy.physics.gradient_flow), CPU
#: seconds per step at N = 2500 (pair list; linear in N), and the steps it took on the twenty analysed
#: N = 2500 records with an event (measured 2026-12-24; 10**6 is the one undecided at that cap): the model
#: takes the mean of min(steps, cap) over them, at every N (step counts at other N are not measured)
FLOW_STEP_S_2500 = 2.9e-4
#: analysis.minima: certified: CPU seconds to certify one frame at N = 2500 (two Newton iterations on the sparse
#: Hessian; 217 frames of seed 1 of the committed ensemble, 2026-12-24), scaled as N^1.5 (the sparse factorisation
#: of a 2D contact network by nested dissection; measured at N = 2500 only), for every AQS frame of each window
#: plus CERTIFY_MARGIN_FRAMES per system (three before each of ~4 PE drops and their frames t + 1)
CERTIFY_FRAME_S_2500 = 0.2
CERTIFY_MARGIN_FRAMES = 16
FLOW_STEPS_2500 = (66_799, 13_000, 632_141, 274_334, 148_600, 1_400, 49_000, 5_400, 110_788, 13_200, 293_600,
                   71_200, 40_200, 115_077, 63_806, 84_711, 19_400, 157_800, 1_000_000, 5_000)
#: bytes per atom and frame of shear.nc (3 float64 coordinates); shear.dump (text, %.17g, ~75 B) is a
#: temp() output, deleted once shear.nc is written
NC_BYTES = 24
#: bytes per value of league.nc's window_position_code (int32 differences, shuffle + zlib level 4): 1.4 on the
#: N = 2500 windows of the reproduction (1.4 MB for 201 snapshots x 2500 atoms x 2)
WINDOW_CODE_BYTES = 1.4
#: measured on the tiny run (N = 48): the gzipped LAMMPS logs (run with -echo none) per compression step
#: and per shear frame (390 and 320 B, independent of N: minimisation summaries), the per-step records (.tsv)
LOG_GZ_STEP, LOG_GZ_FRAME, TSV_ROW = 390, 320, 150
#: bytes per line of hertz.table (index, r, U, F as %.17g): 19,952,993 B for 3 x 100,000 lines (tiny run,
#: 2026-12-24); plus its header
TABLE_LINE_BYTES, TABLE_HEADER_BYTES = 66.5, 600
#: the report folder: its PNGs (17 figures, 4.28 MB at N = 48, tiny run 2026-12-24; raster, so nearly independent of
#: N), its PDFs (0.62 MB at N = 48, `jampy report --formats png pdf` on the tiny run; vector snapshots grow with
#: N: not measured at N = 2500), the CSVs on fixed grids (0.83 MB) and per system and frame (figure S1, ~45 B)
REPORT_PNG_BYTES, REPORT_PDF_BYTES, REPORT_CSV_BYTES, REPORT_CSV_FRAME_BYTES = 4.28e6, 0.62e6, 0.83e6, 45
#: the league folder (league.png 0.27 MB, league.pdf 0.04 MB, CSVs 0.08 MB, league.md/.html; tiny run)
LEAGUE_DIR_BYTES, LEAGUE_PDF_BYTES = 0.38e6, 0.04e6
#: job logs and Snakemake benchmark files per system (14 KB at N = 48, tiny run: progress lines, not N-dependent)
JOB_LOG_BYTES = 14e3
#: bytes per atom of a LAMMPS data file (initial.data, jammed.data)
DATA_ATOM = 100


def _dt_factor(stage: str, dt: float, n: int) -> float:
    """Cost factor of a FIRE maximum step dt relative to 0.05 (log-linear in dt through the measurements)."""
    ratio = DT_FACTOR[stage] * (n / 256) ** DT_FACTOR_EXP[stage]
    slope = math.log(ratio) / math.log(10.0)  # per decade of dt
    return math.exp(slope * math.log(DT_REF / dt))


def _eigh_seconds(n: int) -> float:
    ns = np.array(sorted(EIGH_S))
    ts = np.array([EIGH_S[k] for k in ns])
    if n >= ns[-1]:
        return float(ts[-1] * (n / ns[-1]) ** 3)
    return float(np.exp(np.interp(np.log(n), np.log(ns), np.log(ts))))


def flow_seconds(n: int, cap: int) -> float:
    """CPU seconds of the frame-t basin test at N = ``n`` with a step cap ``cap`` (0: not run)."""
    if cap <= 0:
        return 0.0
    return FLOW_STEP_S_2500 * n / 2500 * float(np.mean(np.minimum(FLOW_STEPS_2500, cap)))


def estimate(cfg: dict) -> dict:
    """CPU seconds per system and stage, totals, and disk bytes, for a validated configuration."""
    from jampy.simulate.runner import fire_timestep, n_frames

    n = cfg["system"]["n_particles"]
    S = jconfig.settings(cfg)
    n_sys = S.system.n_systems or 1  # a per-system job's configuration (no n_systems) is one system
    c = cfg["compression"]
    phi_end = 0.94  # phi at p = 0.02 (measured 0.939-0.941); scaled with p_target as phi_J + (phi - phi_J)
    phi_j = 0.84
    phi_end = phi_j + (phi_end - phi_j) * (c["p_target"] / 0.02) ** (2 / 3)
    phi0 = cfg["system"]["phi_initial"]
    dphi_u = c["dphi"] if c.get("dphi_unjammed") is None else c["dphi_unjammed"]  # steps up to jamming (phi_J)
    steps_u = max(phi_j - phi0, 0.0) / dphi_u
    steps_j = max(phi_end - max(phi_j, phi0), 0.0) / c["dphi"]
    steps = max(1.0, steps_u + steps_j)
    ex = c["extrapolate"]
    # compression work in units of one paper step (dphi) from the affine start
    work = max(1.0, steps_u * (dphi_u / c["dphi"]) ** UNJAMMED_STEP_EXP / (EXTRAPOLATE_FACTOR["unjammed"] if ex else 1.0)
               + steps_j / (EXTRAPOLATE_FACTOR["jammed"] if ex else 1.0))
    frames = n_frames(cfg)
    a = cfg["analysis"]
    window = int(a["window"] / (cfg["shear"]["dgamma"] * a["window_stride"])) + 1
    comp = (COMPRESS_S_256 * (n / 256) ** COMPRESS_EXP * work / STEPS_REF
            * _dt_factor("compression", fire_timestep(cfg, "compression"), n) + OVERHEAD_S / 2)
    shear = (SHEAR_S_256 * (n / 256) ** SHEAR_EXP * frames / 1001 * _dt_factor("shear", fire_timestep(cfg, "shear"), n)
             / (EXTRAPOLATE_FACTOR["shear"] if cfg["shear"]["extrapolate"] else 1.0) + OVERHEAD_S / 4)
    frames_spec = frames / a["spectrum_stride"]
    windows = EVERY_EVENT_WINDOWS if S.analysis.every_event else 1.0
    # the gradient flow runs where a frame t may be past its instability: from FIRE's frame t in the analysis
    # (minima: fire), or in the certification, from the frames Newton refuses (then the analysis' frame t is a
    # certified minimum, which the flow confirms in no step)
    flow = windows * flow_seconds(n, int(a["flow_check_steps"]))
    certified = a["minima"] == "certified"
    analysis = (windows * window * _eigh_seconds(n) + (frames + frames_spec) / 2 * PER_FRAME_S_256 * n / 256
                + (0.0 if certified else flow) + OVERHEAD_S / 4)
    per = {"compression": comp, "shear": shear, "analysis": analysis}
    if certified:
        full_window = int(a["window"] / cfg["shear"]["dgamma"]) + 1
        per["certify"] = ((windows * full_window + CERTIFY_MARGIN_FRAMES) * CERTIFY_FRAME_S_2500 * (n / 2500) ** 1.5
                          + flow + OVERHEAD_S / 4)
    if jconfig.builds_league(cfg):
        per["league"] = window * LEAGUE_SNAPSHOT_S_512 * n / 512 + OVERHEAD_S / 4
    files = disk_per_system(cfg, n, frames, steps, window)
    run_files = disk_per_run(cfg, frames)
    disk = n_sys * sum(files.values()) + sum(run_files.values())
    return {"per_system_s": per, "total_cpu_h": {k: v * n_sys / 3600 for k, v in per.items()},
            "all_cpu_h": (sum(per.values()) * n_sys + REPORT_S) / 3600, "disk_bytes": disk, "n_systems": n_sys,
            "disk_per_system": files, "disk_per_run": run_files,
            "window_snapshots": window, "frames": frames, "compression_steps": steps}


def disk_per_system(cfg: dict, n: int, frames: int, steps: float, window: int) -> dict:
    """Bytes of every file one system's folder keeps (``results/<run>/seed<K>/``), by file.

    shear.nc: float64 coordinates and per-frame series; analysis.nc: the per-frame series, the
    window's per-particle arrays (c_i at T_report, vibrality, soft spots; float64, zlib level 1 saves
    ~10 %) and ranks/scores; league.nc: the event frame's structure functions, the scores and the window
    snapshots' coordinates (:data:`WINDOW_CODE_BYTES`); the gzipped LAMMPS
    logs; records, data files; the system's job logs and benchmarks. Checked against the tiny run
    (tests/test_disk.py).
    """
    a = cfg["analysis"]
    n_rep, T = len(a["T_report"]), a["T_max"]
    windows = EVERY_EVENT_WINDOWS if a["every_event"] else 1.0
    per_snap_atoms = window * n * (n_rep + 2) * 8 * 0.9
    ranks = window * (2 * a["n_rearrangers"] * T * 4 * (1 + windows) + 6 * T * 8 + 2 * a["n_rearrangers"] * 60)
    out = {
        "shear.nc": frames * (n * NC_BYTES + 120) + n * 40 + 10_000,
        **({"minima.nc": frames * (n * NC_BYTES + 200) + n * 40 + 10_000} if a["minima"] == "certified" else {}),
        "analysis.nc": frames * 120 + per_snap_atoms + ranks + n * 60 + 2 * n * 8 + 30_000,
        "LAMMPS logs (.gz)": steps * LOG_GZ_STEP + frames * LOG_GZ_FRAME + 2_700,
        "job logs, benchmarks": JOB_LOG_BYTES,
        "compress.tsv, shear.tsv": (steps + frames) * TSV_ROW,
        "initial.data, jammed.data": 2 * n * DATA_ATOM,
    }
    lg = a["league"]
    if jconfig.builds_league(cfg):
        n_mu = int(round((lg["softness_mu_max"] - 0.5) / lg["softness_dmu"])) + 1
        out["league.nc"] = (n * (2 * n_mu * 4 + 20) + window * (7 * 6 * 8 + 24) + window * n * 2 * WINDOW_CODE_BYTES
                            + 10_000)
    return out


def disk_per_run(cfg: dict, frames: int) -> dict:
    """Bytes of the files a run writes once, beside its system folders: hertz.table, report/ (figures in
    report.formats, CSVs) and league/ (when the workflow builds the league table). Measured on the tiny run
    (the constants above); checked against it in tests/test_disk.py."""
    S = jconfig.settings(cfg)
    n_sys = S.system.n_systems or 1
    pdf = "pdf" in S.report.formats
    out = {
        "hertz.table": 3 * cfg["table"]["n_points"] * TABLE_LINE_BYTES + TABLE_HEADER_BYTES,
        "report/": (REPORT_PNG_BYTES + (REPORT_PDF_BYTES if pdf else 0.0) + REPORT_CSV_BYTES
                    + n_sys * frames * REPORT_CSV_FRAME_BYTES),
    }
    if jconfig.builds_league(cfg):
        out["league/"] = LEAGUE_DIR_BYTES + LEAGUE_PDF_BYTES
    return out


def _wall(hours: float) -> str:
    return f"{hours * 60:.1f} min" if hours < 2 else f"{hours:.1f} h"


def format_estimate(cfg: dict, est: dict, cores: int = 2) -> str:
    """The human-readable table printed by ``jampy estimate``."""
    s = cfg["system"]
    lines = [f"jampy estimate: {est['n_systems']} systems of N = {s['n_particles']}, "
             f"{est['compression_steps']:.0f} compression steps, {est['frames']} shear frames, "
             f"{est['window_snapshots']} window snapshots (model of docs/benchmarks/index.md, about +-50 %)",
             "stage         per system      all systems",
             *(f"{k:<12}  {v / 60:8.2f} CPU-min  {est['total_cpu_h'][k]:8.3f} CPU-h"
               for k, v in est["per_system_s"].items()),
             f"total                         {est['all_cpu_h']:8.3f} CPU-h "
             f"(~{_wall(est['all_cpu_h'] / cores)} wall on {cores} cores; analysis assumes every system "
             "has an event" + (f"; analysis.every_event: {EVERY_EVENT_WINDOWS} windows per system, as measured "
                               "at N = 512" if jconfig.settings(cfg).analysis.every_event else "") + ")",
             f"disk: {est['disk_bytes'] / 1e9:.3f} GB: {sum(est['disk_per_system'].values()) / 1e6:.2f} MB per system ("
             + ", ".join(f"{k} {v / 1e6:.2f}" for k, v in est["disk_per_system"].items()) + " MB) and once per run "
             + ", ".join(f"{k} {v / 1e6:.2f}" for k, v in est["disk_per_run"].items()) + " MB"]
    return "\n".join(lines)
