"""`jampy status`: the stage of every system, running jobs with their progress, skipped and failed ones."""

from __future__ import annotations

import os
import time

from jampy import cli
from jampy.pipeline import status


def test_status_of_the_tiny_run(tiny_run, capsys):
    import netCDF4
    from _tiny import TINY

    sts = status.run_status(TINY, [1, 2, 3])
    for st in sts:
        with netCDF4.Dataset(TINY / f"seed{st.seed}/analysis.nc") as nc:
            assert st.state == ("done" if nc.status == "ok" else "skipped")
            if nc.status != "ok":
                assert st.detail == nc.reason
    line = status.summary_line(TINY, sts)
    n_ok = sum(st.state == "done" for st in sts)
    assert line.startswith(f"run tiny: 3 systems: {n_ok} analysed") and "job time" in line
    assert cli.main(["status", str(TINY)]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 5 and "seed" in out.splitlines()[0]


def test_running_waiting_failed_and_stopped(tmp_path):
    run = tmp_path / "results" / "r"
    for seed in (1, 2, 3, 4):
        (run / f"seed{seed}").mkdir(parents=True)
        (run / f"seed{seed}/initial.data").write_text("x")
    (run / "logs/jam").mkdir(parents=True)
    # seed 1 compressing: step 1200 of its checkpoint record
    part = run / "seed1/jammed.partial"
    part.mkdir()
    (part / "record.tsv").write_text("# step phi pressure pe fire_iterations rms_force energy_change converged\n"
                                     "1200 0.72 1e-7 1e-8 300 1e-8 1e-12 1\n")
    (run / "logs/jam/seed1.log").write_text("[12:00:00 +  60.0s] seed1 compress: jampy: seed1 compression step 1200 "
                                            "[13.3 steps/s; ETA 120 s]\n")
    # seed 2 failed
    (run / "logs/jam/seed2.log").write_text("jampy: error: seed2 compress: LAMMPS compress.lmp exited with status 1\n")
    # seed 3 killed long ago
    (run / "logs/jam/seed3.log").write_text("[12:00:00 +  60.0s] seed3 compress: step 100\n")
    old = time.time() - 2 * status.RUNNING_S
    os.utime(run / "logs/jam/seed3.log", (old, old))
    sts = {st.seed: st for st in status.run_status(run, [1, 2, 3, 4], expected_steps=3400)}
    assert sts[1].state == "running" and "compression step 1200 of ~3400 expected (35 %)" in sts[1].detail
    assert "ETA 120 s" in sts[1].detail
    assert sts[2].state == "failed" and sts[2].log.endswith("logs/jam/seed2.log")
    assert sts[3].state == "stopped" and "resumes" in sts[3].detail
    assert sts[4].state == "waiting"
    line = status.summary_line(run, list(sts.values()))
    assert "1 failed, 1 running, 1 stopped, 1 waiting" in line


def test_progress_logs_every_tenth_and_at_least_every_minute():
    from jampy.log import Progress

    p = Progress(201, every_s=1e9)
    assert [k for k in range(1, 202) if p.due(k)] == [*range(20, 201, 20), 201]
    q = Progress(201, every_s=0.0)  # a slow loop: every unit is past the time bound
    assert all(q.due(k) for k in range(1, 202))
    assert q.text(50).startswith("50/201 (") and "ETA" in q.text(50)


def test_job_time_counts_the_killed_runs_of_resumed_jobs(tmp_path):
    """Two benchmarks (10 s and 20 s) and one resumed compression whose two killed runs took 300 s of wall time."""
    from jampy.simulate.checkpoint import cost_line

    run = tmp_path / "r"
    (run / "benchmarks/jam").mkdir(parents=True)
    (run / "seed1").mkdir()
    head = "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"
    for seed, wall in ((1, 10.0), (2, 20.0)):
        (run / f"benchmarks/jam/seed{seed}.tsv").write_text(head + f"{wall}\t0:00:10\t1\t1\t1\t1\t0\t0\t90\t{wall}\n")
    assert status.benchmark_wall(run) == 30.0
    (run / "seed1/compress.tsv").write_text("# step phi\n0 0.6\n" + cost_line([{"wall_s": 100.0, "cpu_s": 90.0},
                                                                                 {"wall_s": 200.0, "cpu_s": 150.0}]))
    assert status.benchmark_wall(run) == 330.0


def test_chunked_analysis_shows_its_window_chunks(tmp_path):
    """A sheared system whose window is diagonalised in chunk jobs (analysis.frames_per_job): chunks done (their
    .npz) out of the run's number, and the latest line of each running chunk; none running: waiting."""
    run = tmp_path / "r"
    (run / "logs/analyse_window").mkdir(parents=True)
    for seed, done, running in ((5, (0, 1), (2,)), (6, (0, 1, 2), ())):
        (run / f"seed{seed}/window").mkdir(parents=True)
        (run / f"seed{seed}/shear.nc").write_text("x")
        old = time.time() - 2 * status.RUNNING_S
        for c in done:
            (run / f"seed{seed}/window/chunk{c}.npz").write_text("x")
            log = run / f"logs/analyse_window/seed{seed}_chunk{c}.log"
            log.write_text(f"[12:00:00 +  9.0s] seed{seed}: window chunk {c}: frame 10/10\n")
            os.utime(log, (old, old))
        for c in running:
            (run / f"logs/analyse_window/seed{seed}_chunk{c}.log").write_text(
                f"[12:00:00 +  9.0s] seed{seed}: window chunk {c}: frame 4/10 (90 s; ETA 135 s)\n")
    sts = {st.seed: st for st in status.run_status(run, [5, 6, 7], n_chunks=21)}
    assert sts[5].state == "running" and sts[5].stage == "sheared"
    assert sts[5].detail == ("analyse_window: window chunks: 2 of 21 done, 1 running (seed5: window chunk 2: frame "
                             "4/10 (90 s; ETA 135 s))")
    assert sts[6].state == "waiting" and sts[6].detail == "analyse_window: window chunks: 3 of 21 done"
    assert sts[7].state == "waiting" and sts[7].stage == "not started"


def test_end_of_run_line_says_nothing_of_a_run_that_has_no_folder(tmp_path):
    """`snakemake test` (a target outside the run) ends without "run default: 10 systems: 10 waiting"."""
    from jampy.pipeline.status import end_of_run_line

    assert end_of_run_line(tmp_path / "results/default", list(range(1, 11))) is None
    (tmp_path / "results/default").mkdir(parents=True)
    line = end_of_run_line(tmp_path / "results/default", [1, 2])
    assert line.startswith("run default: 2 systems: 2 waiting") and "jampy status" in line
