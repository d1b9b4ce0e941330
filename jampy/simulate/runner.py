"""Run the LAMMPS scripts of ``lammps_inputs/`` for one system.

Each function maps the validated configuration onto the ``-var`` variables of
one script, runs the ``lmp`` binary of the ``lammps[mpi]`` wheel, streams its
``jampy:`` progress lines (with wall time) to the job's log, keeps LAMMPS' own
log, and turns a failed or unconverged minimisation into :class:`LammpsError`
naming the system, step and force reached.
"""

from __future__ import annotations

import contextlib
import functools
import os
import subprocess
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from jampy import config as jconfig
from jampy.log import as_logger, eta_text
from jampy.simulate import lammps_env
from jampy.simulate.checkpoint import Checkpoint, cost_line
from jampy.simulate.table import TableSpec, write_table

INPUTS = Path(__file__).resolve().parent / "lammps_inputs"  # package data; ./lammps_inputs links here


class LammpsError(RuntimeError):
    """LAMMPS stopped with an error or a minimisation did not converge.

    ``predictor_step`` is the step k whose extrapolated start (predict.lmp) stopped LAMMPS in the
    energy evaluation after its move, else None.
    """

    def __init__(self, message: str, predictor_step: int | None = None):
        super().__init__(message)
        self.predictor_step = predictor_step


#: what predict.lmp prints before and after the energy evaluation of an extrapolated start
PREDICT_MARK = "jampy-predict:"


def predictor_failure(lines) -> int | None:
    """The step k whose extrapolated start stopped LAMMPS, from its output ``lines``: an ``ERROR`` line
    after predict.lmp's "jampy-predict: step k moved" and before its "... evaluated"; else None."""
    pending = None
    for line in lines:
        if line.startswith(PREDICT_MARK):
            words = line.split()
            pending = int(words[2]) if words[3:4] == ["moved"] else None
        elif line.startswith("ERROR") and pending is not None:
            return pending
    return None


def inputs_dir() -> Path:
    """Directory of the LAMMPS scripts: ``$JAMPY_LAMMPS_INPUTS`` if set, else the ones shipped in the package."""
    import os

    d = Path(os.environ["JAMPY_LAMMPS_INPUTS"]) if os.environ.get("JAMPY_LAMMPS_INPUTS") else INPUTS
    if not (d / "shear.lmp").exists():
        raise FileNotFoundError(f"LAMMPS input scripts not found in {d} (JAMPY_LAMMPS_INPUTS or the package)")
    return d


def _fmt(v) -> str:
    if isinstance(v, float):
        return repr(v)
    return str(v)


def lammps_command(script: str, variables: dict, lammps_log, ranks: int = 1) -> list[str]:
    """The command line ``lmp -in <inputs>/<script> -log ... -var k v ...`` (what a job runs)."""
    # -echo none: the log keeps LAMMPS' output, not every command of every step again (tens of MB at N = 2500)
    cmd = lammps_env.lmp_command(ranks) + ["-in", str(inputs_dir() / script), "-log", str(lammps_log), "-nocite",
                                           "-echo", "none"]
    cmd += ["-var", "inputs", str(inputs_dir())]
    for k, v in variables.items():
        cmd += ["-var", k, _fmt(v)]
    return cmd


def _rate(line: str, elapsed: float, variables: dict) -> str:
    """Rate and ETA for the progress lines of shear.lmp (frame k/n) and compress.lmp (step, p)."""
    import re

    m = re.search(r"shear frame (\d+)/(\d+)", line)
    if m:
        k0 = int(variables.get("k0", 0))
        return f" [{eta_text(int(m.group(1)) - k0, int(m.group(2)) - k0, elapsed)}]"
    m = re.search(r"compression step (\d+) phi \S+ p (\S+)", line)
    if m:
        k = int(m.group(1)) - int(variables.get("k0", 0))
        p, pt = float(m.group(2)), float(variables["p_target"])
        return f" [{k / elapsed:.3g} steps/s; p/p_target {p / pt:.3g}]" if elapsed > 0 else ""
    return ""


def _children_cpu_s() -> float:
    """CPU seconds (user + system) of this process's terminated and waited-for children."""
    import resource

    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def process_tree_cpu_s(pid: int) -> float:
    """CPU seconds so far of the running process ``pid`` and its descendants (an MPI launcher's ranks),
    including their waited-for children, from Linux ``/proc``; NaN where ``/proc`` is not there."""
    tick = os.sysconf("SC_CLK_TCK")
    parent, cpu = {}, {}
    try:
        names = [d for d in os.listdir("/proc") if d.isdigit()]
    except OSError:
        return float("nan")
    for d in names:
        try:
            with open(f"/proc/{d}/stat") as fh:
                f = fh.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        parent[int(d)] = int(f[1])
        cpu[int(d)] = sum(int(x) for x in f[11:15]) / tick  # utime stime cutime cstime
    if pid not in cpu:
        return float("nan")
    total, todo = 0.0, [pid]
    while todo:
        p = todo.pop()
        total += cpu.get(p, 0.0)
        todo += [c for c, pp in parent.items() if pp == p]
    return total


def run_lammps(script: str, variables: dict, lammps_log, log=None, ranks: int = 1, label: str = "",
               on_cost: Callable[[float, float], None] | None = None) -> float:
    """Run ``lmp -in lammps_inputs/<script> -var k v ...``; return wall seconds.

    ``log`` is a text stream (or logger) receiving time-stamped progress lines;
    LAMMPS' full output goes to ``lammps_log``. ``on_cost(wall_s, cpu_s)``, if given, is called
    with the run's cost so far at its start, every :data:`jampy.simulate.checkpoint.COST_INTERVAL_S`
    seconds while it runs (environment variable ``JAMPY_COST_INTERVAL_S`` overrides it; CPU from
    :func:`process_tree_cpu_s`) and at its end (CPU from the operating system's account of the
    waited-for process, also after a failure).
    """
    from jampy.simulate.checkpoint import COST_INTERVAL_S

    lammps_log = plain_log(lammps_log)
    lg = as_logger(log, label)
    cmd = lammps_command(script, variables, lammps_log, ranks)
    t0 = time.perf_counter()
    cpu0 = _children_cpu_s()
    lg.info("start: %s", " ".join(cmd))
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=lammps_env.lmp_environment()
    )
    stop = threading.Event()
    if on_cost:
        on_cost(0.0, 0.0)
        interval = float(os.environ.get("JAMPY_COST_INTERVAL_S", COST_INTERVAL_S))

        def note():
            while not stop.wait(interval):
                on_cost(time.perf_counter() - t0, process_tree_cpu_s(proc.pid))

        noter = threading.Thread(target=note, daemon=True)
        noter.start()
    tail, messages, marks = [], [], []
    for line in proc.stdout:
        tail = (tail + [line.rstrip()])[-40:]
        if line.startswith(PREDICT_MARK):
            marks = [line.strip()]  # only the last one matters (predictor_failure)
        elif line.startswith("jampy:") or line.startswith("ERROR") or "WARNING" in line:
            messages.append(line.strip())
            if line.startswith("ERROR"):
                marks.append(line.strip())
            lg.info("%s%s", line.rstrip(), _rate(line, time.perf_counter() - t0, variables))
    rc = proc.wait()
    wall = time.perf_counter() - t0
    if on_cost:
        stop.set()
        noter.join()
        on_cost(wall, _children_cpu_s() - cpu0)
    if rc != 0:
        reason = next((m for m in messages if "NOT CONVERGED" in m or "ERROR" in m), None)
        detail = reason or "\n".join(tail[-15:])
        raise LammpsError(f"{label}: LAMMPS {script} exited with status {rc}: {detail} (full log: {lammps_log})",
                          predictor_step=predictor_failure(marks) if rc > 0 else None)
    lg.info("done in %.1f s", wall)
    compress_log(lammps_log)
    return wall


def plain_log(path) -> Path:
    """The file LAMMPS writes its log to while it runs: ``path`` itself, or ``path`` without ``.gz`` where the
    caller names the gzipped log a finished run leaves (:func:`compress_log`; the rules declare that one)."""
    path = Path(path)
    return path.with_name(path.name[:-3]) if path.name.endswith(".gz") else path


def compress_log(path) -> Path | None:
    """Gzip a finished LAMMPS log to ``<log>.gz`` and remove the plain one: one log per stage.

    A compression or shear at N = 2500 writes about 90 lines per minimisation (tens of MB of text); read it
    with ``zcat <log>.gz | less``. The per-step numbers are in the stage's record (.tsv) and the progress in
    the job log anyway. A failed run keeps its log whole and plain, where the error message points.
    """
    import gzip
    import shutil

    path = Path(path)
    if not path.exists():
        return None
    gz = path.with_name(path.name + ".gz")
    tmp = gz.with_name(gz.name + ".tmp")
    with path.open("rb") as src, gzip.open(tmp, "wb", compresslevel=6) as dst:
        shutil.copyfileobj(src, dst)
    tmp.replace(gz)
    path.unlink()
    return gz


@dataclass(frozen=True)
class CheckpointedStage:
    """A LAMMPS stage that checkpoints every step (compress.lmp, shear.lmp; :mod:`jampy.simulate.checkpoint`).

    Attributes
    ----------
    script : str
        The LAMMPS script.
    unit : str
        What one checkpointed step is called in the log ("step", "frame").
    outputs : tuple of str
        The variables that name output paths (left out of the job's identity).
    in_checkpoint : dict
        Variable -> file name: outputs that LAMMPS writes inside the checkpoint directory,
        moved to their final path when the stage is finished.
    fresh : dict
        Further variables of a run from the start (overwritten by ``resume``).
    resume : callable
        ``resume(checkpoint, m, variables) -> bool``: cut the checkpoint's files back to step
        ``m``, set the stage's own resume variables, and say whether LAMMPS still has to run.
    """

    script: str
    unit: str
    outputs: tuple
    in_checkpoint: dict
    resume: Callable[[Checkpoint, int, dict], bool]
    fresh: dict = field(default_factory=dict)


def run_checkpointed(stage: CheckpointedStage, v: dict, directory, final: dict, lammps_log, log, ranks: int,
                     label: str) -> float:
    """Run a checkpointed stage: resume from a matching checkpoint, run, move the outputs, finish.

    ``v`` are the stage's ``-var`` variables (completed here with ``restart``, ``resume``, ``k0``
    and the checkpoint paths of ``stage.in_checkpoint``), ``directory`` the checkpoint
    (``<output>.partial``) and ``final`` the final path of each ``in_checkpoint`` variable.
    A resumed run continues at step ``m + 1`` of the checkpoint's last step ``m`` from its exact
    state, bit-identical to an uninterrupted run. Returns LAMMPS' wall seconds (0 when the
    checkpoint had finished).

    A run that LAMMPS stopped in the energy evaluation of step k's extrapolated start
    (:attr:`LammpsError.predictor_step`: the move put two disks closer than the pair table's
    inner distance, so predict.lmp's energy test could not take it back) is rerun from the
    checkpoint of step k - 1 with ``predict_skip = k``: step k starts from the affine start, the
    one that test keeps for a move that raises the energy. The record (``in_checkpoint["record"]``)
    gets a :data:`jampy.simulate.checkpoint.AFFINE_TAG` line for step k and the job log a
    warning; a run that never fails this way is unchanged, bit for bit. A second failure at the
    same step, or one with no checkpoint of step k - 1, is raised.
    """
    lammps_log = plain_log(lammps_log)
    ck = Checkpoint(directory, {**v, "ranks": ranks}, inputs=("data_in", "table_file"), outputs=stage.outputs)
    lg = as_logger(log, label)
    record = stage.in_checkpoint["record"]
    while True:
        m = ck.last_step()
        v.update({k: str(ck.path(name)) for k, name in stage.in_checkpoint.items()})
        v.update(restart=str(ck.restart), resume=0, k0=0, predict_skip=0, **stage.fresh)
        run = True
        if m is not None:
            run = stage.resume(ck, m, v)
            # a step noted as an affine start by an earlier run of this job that was killed before finishing it
            v.update(resume=1, k0=m + 1, predict_skip=m + 1 if m + 1 in ck.affine_starts(record) else 0)
            ck.write_set_commands(m)
            lg.info("resuming from the checkpoint of %s %d in %s", stage.unit, m, ck.dir)
        earlier = ck.runs()
        if not run:
            wall = 0.0
            break
        try:
            wall = run_lammps(stage.script, v, lammps_log, log, ranks=ranks, label=label,
                              on_cost=functools.partial(ck.note_run, len(earlier)))
            break
        except LammpsError as err:
            k = err.predictor_step
            if k is None or k == v["predict_skip"] or ck.last_step() != k - 1:
                if m is None:
                    raise
                raise LammpsError(f"{err} (this run resumed from the checkpoint of {stage.unit} {m} in {ck.dir}: if "
                                  f"that checkpoint is damaged, e.g. by a full disk or a killed copy, delete {ck.dir} "
                                  "and rerun; the stage then starts afresh)", predictor_step=k) from None
            ck.note_affine_start(record, k)
            failed_log = Path(lammps_log).with_name(f"{Path(lammps_log).name}.{stage.unit}{k}.failed")
            if Path(lammps_log).exists():
                Path(lammps_log).replace(failed_log)  # the rerun writes lammps_log afresh
            lg.warning("WARNING: %s %d: the extrapolated start stopped LAMMPS in its energy evaluation (%s; its log "
                       "kept as %s); rerunning %s %d from the affine start, from the checkpoint of %s %d",
                       stage.unit, k, err, failed_log.name, stage.unit, k, stage.unit, k - 1)
    if earlier:
        as_logger(log, label).info("%s", cost_line(earlier).strip())
    ck.note_earlier_runs(stage.in_checkpoint["record"], earlier)
    ck.finish({name: final[k] for k, name in stage.in_checkpoint.items()})
    return wall


def _table_vars(cfg: dict, table_file) -> dict:
    t = cfg["table"]
    d1, d2 = cfg["system"]["diameters"]
    return {"table_file": str(table_file), "table_style": t["style"], "table_n": t["n_points"], "d1": float(d1), "d2": float(d2)}


def fire_timestep(cfg: dict, section: str) -> float:
    """Maximum FIRE time step of a stage: ``<section>.fire_timestep``, else ``fire.timestep``."""
    dt = cfg[section].get("fire_timestep")
    return float(cfg["fire"]["timestep"] if dt is None else dt)


def _yes(flag: bool) -> str:
    return "yes" if flag else "no"


def _fire_vars(cfg: dict, section: str) -> dict:
    f = cfg["fire"]
    return {
        "fire_dt": fire_timestep(cfg, section),
        "fire_integrator": f["integrator"],
        "fire_halfstepback": _yes(f["halfstepback"]),
        "fire_initialdelay": _yes(f["initialdelay"]),
        "fire_delaystep": f["delaystep"],
        "fire_dtgrow": float(f["dtgrow"]),
        "fire_dtshrink": float(f["dtshrink"]),
        "fire_alpha0": float(f["alpha0"]),
        "fire_alphashrink": float(f["alphashrink"]),
        "fire_dmax": float(f["dmax"]),
        "fire_tmax": float(f["tmax"]),
        "fire_tmin": float(f["tmin"]),
        "fire_vdfmax": f["vdfmax"],
        "fire_check": f["check_interval"],
        "fire_maxiter": f["max_iterations"],
        "fire_rounds": f["rounds"],
        "fire_strict": 1 if f["on_unconverged"] == "fail" else 0,
        "f_tol": float(cfg[section]["f_tol"]),
        "e_tol": float(cfg[section]["e_tol"]),
    }


def table_spec(cfg: dict) -> TableSpec:
    t = cfg["table"]
    return TableSpec(n_points=t["n_points"], style=t["style"], spacing=t["spacing"], r_min_fraction=t["r_min_fraction"])


def make_table(cfg: dict, out) -> None:
    """Write the Hertzian table of the run."""
    write_table(out, table_spec(cfg), diameters=cfg["system"]["diameters"])


def system_name(seed: int) -> str:
    return f"seed{seed}"


def create_variables(cfg: dict, seed: int, table_file, out) -> dict:
    """The ``-var`` variables of create.lmp for one system."""
    s_pos, s_type = jconfig.lammps_seeds(seed)
    sysc = cfg["system"]
    v = {
        "N": sysc["n_particles"],
        "phi": float(sysc["phi_initial"]),
        "seed_pos": s_pos,
        "seed_type": s_type,
        "min_sep": float(sysc["min_separation"]),
        "out": str(out),
        **_table_vars(cfg, table_file),
    }
    return v


@contextlib.contextmanager
def _written_whole(out):
    """Yield the temporary name ``.<name>.part`` beside ``out`` for LAMMPS to write; renamed onto ``out`` when the
    block succeeds, removed when it fails (a data file is then either whole or absent)."""
    out = Path(out)
    part = out.with_name(f".{out.name}.part")
    try:
        yield part
        os.replace(part, out)
    finally:
        part.unlink(missing_ok=True)


def create(cfg: dict, seed: int, table_file, out, lammps_log, log=None) -> float:
    """Random initial packing at phi_initial (LAMMPS data file ``out``, written whole or not at all)."""
    with _written_whole(out) as part:
        v = create_variables(cfg, seed, table_file, part)
        return run_lammps("create.lmp", v, lammps_log, log, ranks=1, label=f"{system_name(seed)} create")


def compress_variables(cfg: dict, seed: int, table_file, data_in, data_out, record) -> dict:
    """The ``-var`` variables of compress.lmp for one system."""
    c = cfg["compression"]
    v = {
        "data_in": str(data_in),
        "data_out": str(data_out),
        "record": str(record),
        "dphi": float(c["dphi"]),
        "dphi_unjammed": float(c["dphi_unjammed"] if c.get("dphi_unjammed") is not None else c["dphi"]),
        "p_unjammed": float(c["p_unjammed"]),
        "p_last": 0.0,
        "predictor": int(c["extrapolate"]),
        "p_target": float(c["p_target"]),
        "max_steps": c["max_steps"],
        "system": system_name(seed),
        **_table_vars(cfg, table_file),
        **_fire_vars(cfg, "compression"),
    }
    return v


def compress(cfg: dict, seed: int, table_file, data_in, data_out, record, lammps_log, log=None, ranks=1) -> float:
    """Compress to p_target (jammed data file ``data_out`` + per-step ``record``).

    Resumes from the checkpoint ``<data_out>.partial/`` of a killed run of the same job
    (:func:`run_checkpointed`), bit-identical to an uninterrupted run.
    """
    data_out, record = Path(data_out), Path(record)
    v = compress_variables(cfg, seed, table_file, data_in, data_out, "record.tsv")
    p_target = cfg["compression"]["p_target"]

    def resume(ck: Checkpoint, m: int, variables: dict) -> bool:
        last = ck.truncate_record("record.tsv", m)[-1].split()
        done = float(last[2]) > p_target and last[-1] == "1"
        variables.update(finish=int(done), p_last=float(last[2]))
        return True  # compress.lmp writes data_out, also when the checkpoint already reached p_target

    label = f"{system_name(seed)} compress"
    with _written_whole(data_out) as part:  # data_out is not part of the checkpoint's identity
        v["data_out"] = str(part)
        wall = run_checkpointed(
            CheckpointedStage("compress.lmp", "step", outputs=("data_out", "record"),
                              in_checkpoint={"record": "record.tsv"}, fresh={"finish": 0}, resume=resume),
            v, data_out.with_suffix(".partial"), {"record": record}, lammps_log, log, ranks, label)
    report_overshoot(record, p_target, as_logger(log, label))
    return wall


#: a final pressure above this multiple of compression.p_target is reported: dphi is too coarse there
P_OVERSHOOT_FACTOR = 1.5


def report_overshoot(record, p_target: float, logger) -> float:
    """Warn (in the job log) when the last compression step overshoots ``p_target`` by more than
    :data:`P_OVERSHOOT_FACTOR`; returns p_final / p_target."""
    rows = [ln.split() for ln in Path(record).read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    ratio = float(rows[-1][2]) / p_target if rows else float("nan")
    if ratio > P_OVERSHOOT_FACTOR:
        logger.warning("WARNING: the last compression step overshoots: p = %.4g is %.2f x compression.p_target = %g "
                       "(more than %.1f x); a smaller compression.dphi ends closer to the target", float(rows[-1][2]),
                       ratio, p_target, P_OVERSHOOT_FACTOR)
    return ratio


def shear_variables(cfg: dict, seed: int, table_file, data_in, dump, record) -> dict:
    """The ``-var`` variables of shear.lmp for one system."""
    s = cfg["shear"]
    v = {
        "data_in": str(data_in),
        "dump": str(dump),
        "record": str(record),
        "dgamma": float(s["dgamma"]),
        "gamma_f": float(s["gamma_final"]),
        "predictor": int(s["extrapolate"]),
        "system": system_name(seed),
        **_table_vars(cfg, table_file),
        **_fire_vars(cfg, "shear"),
    }
    return v


def shear(cfg: dict, seed: int, table_file, data_in, dump, record, lammps_log, log=None, ranks=1) -> float:
    """AQS shear to gamma_final (dump + per-frame record).

    Resumes from the checkpoint ``<dump>.partial/`` of a killed run of the same job
    (:func:`run_checkpointed`), bit-identical to an uninterrupted run.
    """
    dump, record = Path(dump), Path(record)
    v = shear_variables(cfg, seed, table_file, data_in, dump, record)
    last = n_frames(cfg) - 1

    def resume(ck: Checkpoint, m: int, variables: dict) -> bool:
        ck.truncate_record("record.tsv", m)
        ck.truncate_dump("shear.dump", m + 1)
        return m < last  # a checkpoint of the last frame only needs its files moved

    return run_checkpointed(
        CheckpointedStage("shear.lmp", "frame", outputs=("dump", "record"),
                          in_checkpoint={"dump": "shear.dump", "record": "record.tsv"}, resume=resume),
        v, dump.with_suffix(".partial"), {"dump": dump, "record": record}, lammps_log, log, ranks,
        f"{system_name(seed)} shear")


#: the file names of a stage run by hand in one folder (:func:`by_hand_command`): what each stage reads comes
#: from the stage before, so the three commands run one after the other in the folder of the table
BY_HAND_FILES = {
    "create": {"out": "initial.data"},
    "compress": {"data_in": "initial.data", "data_out": "jammed.data", "record": "compress.tsv",
                 "restart": "compress.restart"},
    "shear": {"data_in": "jammed.data", "dump": "shear.dump", "record": "shear.tsv", "restart": "shear.restart"},
}
#: the stage scripts of :func:`by_hand_command`
BY_HAND_SCRIPTS = {"create": "create.lmp", "compress": "compress.lmp", "shear": "shear.lmp"}


def by_hand_variables(stage: str, cfg: dict, seed: int, table_file) -> dict:
    """Every ``-var`` variable of one stage's script for a run from the start, by hand, with the file names
    of :data:`BY_HAND_FILES`.

    What a job adds beyond the configuration's variables is set for a fresh run: ``resume = 0``, ``k0 = 0``,
    ``predict_skip = 0``, ``finish = 0`` (compress.lmp) and the checkpoint prefix ``restart`` (LAMMPS writes
    ``<restart>.0``, ``.1``, ``.xy.0``, ``.xy.1`` and ``.done`` after every step, in the current folder).
    """
    f = BY_HAND_FILES[stage]
    if stage == "create":
        return create_variables(cfg, seed, table_file, f["out"])
    if stage == "compress":
        v = compress_variables(cfg, seed, table_file, f["data_in"], f["data_out"], f["record"])
        v["finish"] = 0
    elif stage == "shear":
        v = shear_variables(cfg, seed, table_file, f["data_in"], f["dump"], f["record"])
    else:
        raise ValueError(f"stage {stage!r}: one of {', '.join(BY_HAND_SCRIPTS)}")
    v.update(restart=f["restart"], resume=0, k0=0, predict_skip=0)
    return v


def by_hand_command(stage: str, cfg: dict, seed: int, table_file, ranks: int = 1) -> list[str]:
    """The command line that runs one stage by hand in the current folder: ``[env VAR=value ...] lmp -in
    <inputs>/<script> -log <stage>.lammps.log ... -var name value ...`` (:func:`by_hand_variables`).

    ``env`` sets what the wheel's ``lmp`` needs that the caller's environment lacks
    (:func:`jampy.simulate.lammps_env.lmp_environment`).
    """
    env = lammps_env.lmp_environment()
    extra = [f"{k}={env[k]}" for k in sorted(env) if os.environ.get(k) != env[k]]
    cmd = lammps_command(BY_HAND_SCRIPTS[stage], by_hand_variables(stage, cfg, seed, table_file),
                         f"{stage}.lammps.log", ranks)
    return (["env", *extra] if extra else []) + cmd


def n_frames(cfg: dict) -> int:
    """Number of shear frames, including frame 0."""
    s = cfg["shear"]
    return int(round(s["gamma_final"] / s["dgamma"])) + 1


def provenance(cfg: dict, seed: int) -> dict:
    """Attributes recorded in every output file."""
    import importlib.metadata as md

    import yaml

    def ver(pkg):
        try:
            return md.version(pkg)
        except md.PackageNotFoundError:
            return "not installed"

    from jampy import __version__

    return {
        "jampy_version": __version__,
        "lammps_version": ver("lammps"),
        "numpy_version": ver("numpy"),
        "scipy_version": ver("scipy"),
        "seed": int(seed),
        "lammps_seeds": " ".join(str(s) for s in jconfig.lammps_seeds(seed)),
        "config_hash": jconfig.simulation_hash(cfg),
        "config": yaml.safe_dump(cfg, sort_keys=False),
        "n_particles": int(cfg["system"]["n_particles"]),
        "rms_force_definition": "sqrt(sum_i |f_i|^2 / (2 N))",
        "cpu_model": cpu_model(),
    }


def cpu_model() -> str:
    """The processor that ran the job (``model name`` of Linux /proc/cpuinfo, else the platform's words).

    Provenance only: LAMMPS' floating-point results can differ in the last bits between machines (a
    compression from a random state then diverges; docs/results/reproduction.md), so a record says where it was made.
    """
    import platform

    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return f"{line.split(':', 1)[1].strip()} ({platform.machine()})"
    except OSError:
        pass
    return f"{platform.processor() or 'unknown'} ({platform.machine()})"
