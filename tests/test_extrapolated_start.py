"""A failed extrapolated start (compression.extrapolate, shear.extrapolate) is rerun from the affine start.

predict.lmp adds the previous step's non-affine displacement to step k's affine start. After a
system-spanning rearrangement in step k - 1 that move can put two disks closer than the pair table's inner
distance, and LAMMPS stops in the energy evaluation that predict.lmp's energy test needs
("Pair distance < table inner cutoff"; the N = 2500 campaign's seed 17 at compression step 2920,
docs/results/reproduction.md). jampy's runner then reruns the stage from the checkpoint of step k - 1 with step k's
move off: the affine start, the one the energy test keeps for a move that raises the energy.
"""

from __future__ import annotations

import io
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from _tiny import ROOT

from jampy import config as jconfig
from jampy.io.shear_nc import affine_starts, read_record
from jampy.simulate import lammps_env, runner
from jampy.simulate.checkpoint import AFFINE_TAG, Checkpoint


def test_predictor_failure_is_an_error_between_the_move_and_its_evaluation():
    """Only an ERROR after "step k moved" and before "step k evaluated" is the move's failure."""
    moved = ["jampy-predict: step 7 moved", "jampy-predict: step 7 evaluated", "jampy-predict: step 8 moved"]
    err = "ERROR on proc 0: Pair distance < table inner cutoff: ijtype 1 1 dist 0.0369 (src/pair_table.cpp:117)"
    assert runner.predictor_failure([*moved, err]) == 8
    assert runner.predictor_failure([*moved, "jampy-predict: step 8 evaluated", err]) is None  # in FIRE, not the move
    assert runner.predictor_failure([err]) is None  # no predictor
    assert runner.predictor_failure(moved) is None  # no error


def _fake_checkpoint(directory: Path, step: int, variables: dict) -> Checkpoint:
    """A checkpoint of the job ``variables`` whose last step is ``step`` (restart slots that only need to
    exist here)."""
    ck = Checkpoint(directory, variables, inputs=("data_in", "table_file"))
    ck.start()
    (directory / f"restart.{step % 2}").write_text("binary restart\n")
    (directory / f"restart.xy.{step % 2}").write_text("ITEM: TIMESTEP\n0\nITEM: ATOMS id x y ix iy\n1 0.5 0.5 0 0\n")
    (directory / "record.tsv").write_text("# step value\n" + "".join(f"{k} 1.0\n" for k in range(step + 1)))
    (directory / "restart.done").write_text(f"{step}\n")
    return ck


@pytest.mark.parametrize("failing, step, calls", [(5, 4, 2), (7, 4, 1), (None, 4, 1)],
                         ids=["same-step-again", "no-checkpoint-before-it", "not-the-predictor"])
def test_rerun_only_once_and_only_from_the_step_before(tmp_path, monkeypatch, failing, step, calls):
    """A failed move of step k is rerun once, from the checkpoint of k - 1, with predict_skip = k; a second
    failure of the same step, a failure without a checkpoint of step k - 1, or any other LAMMPS error is raised."""
    seen = []

    def run_lammps(script, v, *args, **kwargs):
        seen.append(dict(v))
        raise runner.LammpsError("LAMMPS stopped", predictor_step=failing)

    monkeypatch.setattr(runner, "run_lammps", run_lammps)
    for f in ("i.data", "t.table"):
        (tmp_path / f).write_text(f"{f}\n")
    v = {"dphi": 1e-3, "data_in": str(tmp_path / "i.data"), "table_file": str(tmp_path / "t.table")}
    _fake_checkpoint(tmp_path / "j.partial", step, {**v, "ranks": 1})
    stage = runner.CheckpointedStage("compress.lmp", "step", outputs=(), in_checkpoint={"record": "record.tsv"},
                                     resume=lambda ck, m, variables: True)
    with pytest.raises(runner.LammpsError, match="LAMMPS stopped"):
        runner.run_checkpointed(stage, v, tmp_path / "j.partial", {"record": tmp_path / "r.tsv"},
                                tmp_path / "lammps.log", io.StringIO(), 1, "test")
    assert len(seen) == calls
    assert [s["predict_skip"] for s in seen] == [0, 5][:calls]
    assert all(s["k0"] == step + 1 and s["resume"] == 1 for s in seen)
    assert affine_starts(tmp_path / "j.partial" / "record.tsv") == ([5] if calls == 2 else [])


def _nearest_pair_move(xy_file: Path, scale: float) -> tuple[float, float]:
    """d_ux, d_uy of atom 1 that moves it 98 % of the way onto its nearest neighbour (minimum image) when
    predict.lmp multiplies them by ``scale`` (compression: dphi times the box scale, which also scales the
    separation): it ends at 2 % of the separation from it, inside the inner distance 5 % of the table."""
    lines = xy_file.read_text().splitlines()
    b = next(i for i, ln in enumerate(lines) if ln.startswith("ITEM: BOX"))
    lo, hi = np.array([[float(w) for w in lines[b + 1 + a].split()[:2]] for a in range(2)]).T
    h = next(i for i, ln in enumerate(lines) if ln.startswith("ITEM: ATOMS"))
    xy = np.array([[float(w) for w in ln.split()[1:3]] for ln in lines[h + 1:]])
    length = hi - lo
    dx = xy[1:] - xy[0]
    dx -= length * np.round(dx / length)
    sep = dx[np.argmin(np.hypot(*dx.T))]
    return float(0.98 * sep[0] / scale), float(0.98 * sep[1] / scale)


def _rewrite_restart(cfg: dict, table: Path, restart: Path, d_u: tuple[float, float] | None, log: Path) -> None:
    """Read and write a checkpoint's restart through LAMMPS, setting atom 1's non-affine displacement to
    ``d_u`` (None: unchanged)."""
    script = log.with_suffix(".lmp")
    set_cmd = f"set atom 1 d_ux {d_u[0]!r} d_uy {d_u[1]!r}" if d_u else ""
    script.write_text("\n".join([
        "units lj", "dimension 2", "atom_style atomic", "boundary p p p", "atom_modify map array sort 0 0.0",
        f"read_restart {restart}", "include ${inputs}/hertz.lmp",
        "fix nonaffine all property/atom d_ux d_uy ghost no", set_cmd, f"write_restart {restart}", ""]))
    cmd = lammps_env.lmp_command(1) + ["-in", str(script), "-log", str(log), "-nocite", "-screen", "none",
                                       "-var", "inputs", str(runner.inputs_dir())]
    for k, v in runner._table_vars(cfg, table).items():
        cmd += ["-var", k, str(v)]
    subprocess.run(cmd, check=True, env=lammps_env.lmp_environment())


# the same minimum from the affine and the extrapolated start of a step: as in test_simulation.py, FIRE's
# force criterion (rms force < 1e-7 per dof) leaves positions ~1e-7..1e-6 from the minimum, so the energy
# agrees to < 1e-12 per particle (quadratic; measured 5e-13 here) and the pressure to ~1e-7 (linear; measured
# 1.4e-7 on 64 disks)
SAME_MINIMUM_PE_ATOL = 1e-12
SAME_MINIMUM_P_ATOL = 5e-7


@pytest.mark.slow
def test_failed_extrapolated_start_reruns_from_the_affine_start(tmp_path):
    """A compression whose step k extrapolates onto an overlap (atom 1's stored non-affine displacement
    aimed at its nearest neighbour in the checkpoint of step k - 1) does not stop: step k is rerun from the
    affine start, noted in the record and the job log. The result is byte for byte that of the same
    checkpoint resumed with step k's affine start noted beforehand (the bad displacement has no effect at
    all), and the minimum of every step is that of an uninterrupted run."""
    raw = jconfig.merge(yaml.safe_load((ROOT / "config.yaml").read_text()),
                        {"system": {"n_particles": 64}, "compression": {"dphi": 1e-3, "extrapolate": True}})
    cfg = jconfig.validate(raw)
    table = tmp_path / "t.table"
    runner.make_table(cfg, table)
    runner.create(cfg, 1, table, tmp_path / "i.data", tmp_path / "c.log", log=io.StringIO())

    def compress(c, d: Path, log=None):
        d.mkdir(exist_ok=True)
        runner.compress(c, 1, table, tmp_path / "i.data", d / "j.data", d / "c.tsv", d / "c.lammps.log",
                        log=log or io.StringIO())

    compress(cfg, tmp_path / "A")  # uninterrupted
    n = len(np.loadtxt(tmp_path / "A" / "c.tsv", ndmin=2))
    m = n - 6  # the checkpoint of step m, a few steps before jamming; step k = m + 1 fails
    short = jconfig.validate(jconfig.merge(raw, {"compression": {"max_steps": m}}))
    for name, bad in (("B", True), ("C", False)):
        with pytest.raises(runner.LammpsError, match="max_steps"):
            compress(short, tmp_path / name)  # stops after step m, its checkpoint kept
        ck = tmp_path / name / "j.partial"
        assert (ck / "restart.done").read_text().split() == [str(m)]
        ident = json.loads((ck / "identity.json").read_text())  # the checkpoint of the full job, not max_steps'
        (ck / "identity.json").write_text(json.dumps({**ident, "max_steps": cfg["compression"]["max_steps"]},
                                                     sort_keys=True))
        d_u = _nearest_pair_move(ck / f"restart.xy.{m % 2}", cfg["compression"]["dphi"]) if bad else None
        _rewrite_restart(cfg, table, ck / f"restart.{m % 2}", d_u, tmp_path / f"rewrite_{name}.log")
    Checkpoint(tmp_path / "C" / "j.partial", {}).note_affine_start("record.tsv", m + 1)

    log_b = io.StringIO()
    compress(cfg, tmp_path / "B", log=log_b)
    compress(cfg, tmp_path / "C")
    k = m + 1
    text = log_b.getvalue()
    assert "Pair distance < table inner cutoff" in text and f"WARNING: step {k}: the extrapolated start" in text
    assert (tmp_path / "B" / f"c.lammps.log.step{k}.failed").exists()
    assert affine_starts(tmp_path / "B" / "c.tsv") == [k] and affine_starts(tmp_path / "A" / "c.tsv") == []
    lines = (tmp_path / "B" / "c.tsv").read_text().splitlines()
    at = next(i for i, ln in enumerate(lines) if ln.startswith(AFFINE_TAG))
    assert lines[at - 1].split()[0] == str(m) and lines[at + 1].split()[0] == str(k), "noted before step k's row"
    # byte for byte the run that knew beforehand: the bad displacement did nothing
    assert (tmp_path / "B" / "j.data").read_bytes() == (tmp_path / "C" / "j.data").read_bytes()
    rows = {d: [ln for ln in (tmp_path / d / "c.tsv").read_text().splitlines() if not ln.startswith("#")]
            for d in "ABC"}
    assert rows["B"] == rows["C"]
    # the same minima as the uninterrupted run, step k included; only FIRE's path from step k on differs
    a, b = read_record(tmp_path / "A" / "c.tsv"), read_record(tmp_path / "B" / "c.tsv")
    assert rows["A"][:k] == rows["B"][:k]
    assert len(a["pe"]) == len(b["pe"]) == n and (b["converged"] == 1).all()
    np.testing.assert_allclose(b["pe"] / 64, a["pe"] / 64, rtol=0, atol=SAME_MINIMUM_PE_ATOL)
    np.testing.assert_allclose(b["pressure"], a["pressure"], rtol=0, atol=SAME_MINIMUM_P_ATOL)
    assert b["fire_iterations"][k] != a["fire_iterations"][k], "step k started elsewhere than the extrapolation"


def test_the_noted_steps_reach_shear_nc_and_the_records(tmp_path):
    """The line the checkpoint writes (simulate layer) is the one io reads back: shear.nc's
    ``shear_affine_starts`` and the records' ``compression_affine_starts`` count it; a record without one has
    none, so an ordinary run's files are unchanged."""
    from jampy.io import shear_nc
    from jampy.simulate.checkpoint import affine_line, cost_line

    rec = tmp_path / "s.tsv"
    rec.write_text("# frame strain\n0 0.0\n" + affine_line(1) + "1 1e-5\n" + affine_line(7) + affine_line(7)
                   + cost_line([{"wall_s": 2.0, "cpu_s": 1.5}]))
    assert shear_nc.affine_starts(rec) == [1, 7]
    assert shear_nc._record_notes(rec) == {"shear_earlier_runs": 1, "shear_earlier_cpu_s": 1.5,
                                           "shear_earlier_wall_s": 2.0, "shear_affine_starts": "1 7"}
    assert len(read_record(rec)["frame"]) == 2  # the comment lines are not rows
    plain = tmp_path / "plain.tsv"
    plain.write_text("# frame strain\n0 0.0\n")
    assert shear_nc.affine_starts(plain) == [] and shear_nc._record_notes(plain) == {}
