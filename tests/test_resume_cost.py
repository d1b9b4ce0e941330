"""The cost of killed and resumed jobs: each run notes its wall and CPU seconds in the checkpoint, and a resumed
job's record carries the earlier runs' total, which the record adds to the Snakemake benchmark of its last run
(jampy.simulate.checkpoint, runner.run_lammps, io.benchmark.earlier_runs, pipeline.record.with_earlier_runs)."""

from __future__ import annotations

import itertools
import math
import os
import subprocess
import sys
import time

import pytest

from jampy.io import benchmark, shear_nc
from jampy.pipeline import record as rec
from jampy.simulate import runner
from jampy.simulate.checkpoint import COST_TAG, Checkpoint, cost_line

#: CPU seconds: /proc counts whole clock ticks (1/100 s) per process and field, and the process tree has
#: at most two processes with four fields each; 0.1 s leaves room for the tick rounding of all of them
CPU_TICKS_S = 0.1

#: seconds a child burns: long enough that a tick-rounding error is a small fraction of it
BURN_S = 0.6

BURN = f"import time\nt = time.process_time()\nwhile time.process_time() - t < {BURN_S}: pass\n"


def _wait4(p):
    """Reap ``p``; its CPU seconds from the kernel's rusage of the waited process (and its waited children)."""
    _, status, ru = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    return ru.ru_utime + ru.ru_stime


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="process_tree_cpu_s reads Linux /proc")
def test_process_tree_cpu_counts_the_process_and_its_descendants(tmp_path):
    """A child that burns CPU and then a grandchild that does too: the tree's CPU seen while both idle equals the
    kernel's rusage of the child once it is reaped (which includes the grandchild it waited for)."""
    flag = tmp_path / "burnt"
    grandchild = BURN + f"open({str(flag)!r}, 'w').close()\ntime.sleep(60)\n"
    child = (BURN + "import os, subprocess, sys\n"
             f"g = subprocess.Popen([sys.executable, '-c', {grandchild!r}])\n"
             f"while not os.path.exists({str(flag)!r}): time.sleep(0.01)\n"
             "sys.stdin.read()\ng.kill()\ng.wait()\n")
    p = subprocess.Popen([sys.executable, "-c", child], stdin=subprocess.PIPE)
    deadline = time.monotonic() + 120  # a loaded machine runs the two burns slowly
    while not flag.exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    time.sleep(0.2)  # the child sees the flag and blocks on its stdin
    seen = runner.process_tree_cpu_s(p.pid)
    p.stdin.close()
    total = _wait4(p)
    assert flag.exists(), "the grandchild must have burnt its share"
    assert seen >= 2 * BURN_S * 0.9, "the grandchild's CPU must be counted"
    assert seen == pytest.approx(total, abs=CPU_TICKS_S)
    assert math.isnan(runner.process_tree_cpu_s(p.pid)), "a process that is gone has no CPU"


def test_checkpoint_notes_runs_and_the_record_carries_the_earlier_ones(tmp_path):
    ck = Checkpoint(tmp_path / "j.partial", {"a": 1})
    ck.start()
    assert ck.runs() == []
    ck.note_run(0, 0.0, 0.0)
    ck.note_run(0, 12.5, 11.0)  # the same run, later
    ck.note_run(1, 3.0, 2.5)
    assert ck.runs() == [{"wall_s": 12.5, "cpu_s": 11.0}, {"wall_s": 3.0, "cpu_s": 2.5}]
    ck.note_run(1, 4.0, 3.5)  # a third run resumed from the same checkpoint replaces nothing before it
    assert ck.runs()[0] == {"wall_s": 12.5, "cpu_s": 11.0} and len(ck.runs()) == 2
    # a record without earlier runs is unchanged; with them it gets one comment line, also when finishing twice
    rows = "# step phi\n0 0.6\n1 0.61\n"
    (ck.dir / "record.tsv").write_text(rows)
    ck.note_earlier_runs("record.tsv", [])
    assert (ck.dir / "record.tsv").read_text() == rows
    ck.note_earlier_runs("record.tsv", ck.runs())
    ck.note_earlier_runs("record.tsv", ck.runs())
    text = (ck.dir / "record.tsv").read_text()
    assert text.startswith(rows) and text.count(COST_TAG) == 1
    assert COST_TAG == benchmark.COST_TAG  # the writer (simulate) and the reader (io) name the same line
    e = benchmark.earlier_runs(ck.dir / "record.tsv")
    assert e["runs"] == 2 and e["cpu_s"] == pytest.approx(14.5) and e["wall_s"] == pytest.approx(16.5)
    # the record's rows are still what read_record gives
    assert list(shear_nc.read_record(ck.dir / "record.tsv")["phi"]) == [0.6, 0.61]
    assert benchmark.earlier_runs(tmp_path / "j.partial" / "identity.json") is None


def test_record_cost_adds_the_earlier_runs_to_the_benchmark(tmp_path):
    tsv = tmp_path / "compress.tsv"
    tsv.write_text("# step phi\n0 0.6\n" + cost_line([{"wall_s": 100.0, "cpu_s": 90.0}, {"wall_s": 50.0, "cpu_s": 40.0}]))
    cost = {"cpu_s_jam": 10.0, "wall_s_jam": 11.0, "cpu_s_shear": 5.0, "wall_s_shear": 6.0, "cpu_s_analyse": math.nan}
    shear_attrs = {"shear_earlier_runs": 1, "shear_earlier_cpu_s": 2.0, "shear_earlier_wall_s": 3.0}
    out = rec.with_earlier_runs(cost, tsv, shear_attrs)
    assert out["cpu_s_jam"] == 140.0 and out["wall_s_jam"] == 161.0
    assert out["cpu_s_shear"] == 7.0 and out["wall_s_shear"] == 9.0
    assert math.isnan(out["cpu_s_analyse"])
    # an uninterrupted job: the benchmark alone
    tsv.write_text("# step phi\n0 0.6\n")
    assert rec.with_earlier_runs(cost, tsv, {}) == cost


def test_run_lammps_notes_its_cost_at_start_while_running_and_at_the_end(tmp_path, monkeypatch):
    """run_lammps on a stand-in binary that burns CPU: a note at the start (0, 0), notes while it runs, and a final
    note whose CPU is the kernel's account of the process (within the tick rounding)."""
    script = tmp_path / "fake_lmp.py"
    script.write_text(BURN + "print('jampy: done', flush=True)\n")
    monkeypatch.setattr(runner, "lammps_command", lambda *a, **k: [sys.executable, str(script)])
    monkeypatch.setattr(runner, "compress_log", lambda path: None)
    monkeypatch.setenv("JAMPY_COST_INTERVAL_S", "0.1")
    notes = []
    wall = runner.run_lammps("compress.lmp", {}, tmp_path / "l.log", on_cost=lambda w, c: notes.append((w, c)))
    assert notes[0] == (0.0, 0.0)
    assert len(notes) >= 3, "notes while the run goes on"
    w_end, c_end = notes[-1]
    assert w_end == wall and c_end == pytest.approx(BURN_S, abs=CPU_TICKS_S + 0.15)  # + interpreter start-up
    assert all(a[0] <= b[0] for a, b in itertools.pairwise(notes))
