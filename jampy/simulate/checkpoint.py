"""Checkpoints of the long LAMMPS stages, so that a killed job resumes where it stopped.

compress.lmp and shear.lmp write, after every step, the exact LAMMPS state as a binary restart
file into one of two slots (``restart.0``/``restart.1``, written under a temporary name and
renamed) and then the step number into ``restart.done`` (also renamed into place). A kill at
any instant leaves ``restart.done = m`` and an intact ``restart.<m % 2>``: the state after step
m. Record and dump rows beyond m are cut off, and the script continues at step m + 1. Restart
files hold positions, image flags, box and step counter bit for bit, and every FIRE minimisation
rebuilds its neighbour list and restarts from rest, so the resumed run is bit-identical to an
uninterrupted one (tested by killing jobs with SIGKILL).

read_restart remaps every atom into the box, which for a triclinic box changes coordinates in the last
bit; the exact positions and image flags are therefore also saved as text (``restart.xy.<slot>``,
``%.17g``) and set back with LAMMPS ``set`` commands after read_restart.

The checkpoint lives in ``<output>.partial/`` beside the outputs, not among a Snakemake rule's
declared outputs, so Snakemake does not delete it when it reruns the failed job. It holds the
job's identity (every LAMMPS variable that is not a path, and the SHA-256 of the input files);
a checkpoint of a different job is discarded, never resumed.

Each run of the job notes its own wall and CPU seconds in ``runs.json`` (at its start, every
:data:`COST_INTERVAL_S` seconds and at its end), so that a killed run's cost is not lost with it:
Snakemake's benchmark of the job holds its last run only. A finished job that was resumed
appends the earlier runs' total to its per-step record as one comment line
(:func:`cost_line`, read back by :func:`jampy.io.benchmark.earlier_runs`); an uninterrupted
job's record is unchanged.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path


#: a running job notes its cost at most this often (a kill loses at most this much of it)
COST_INTERVAL_S = 30.0

#: the comment that starts the line of the earlier runs' cost in a resumed job's record; the same as
#: :data:`jampy.io.benchmark.COST_TAG`, which reads it (io and simulate are one layer and do not import each other)
COST_TAG = "# earlier_runs"


#: the comment that starts the line of a step whose extrapolated start failed and which started from the
#: affine start (:meth:`Checkpoint.note_affine_start`; read back by :func:`jampy.io.shear_nc.affine_starts`)
AFFINE_TAG = "# affine_start"


def affine_line(step: int) -> str:
    """The record's comment line for ``step``, started from the affine start after its extrapolated start failed."""
    return (f"{AFFINE_TAG} {int(step)} (its extrapolated start stopped LAMMPS' energy evaluation, e.g. two disks "
            "closer than the pair table's inner distance; this step started from the affine start)\n")


def cost_line(earlier: list[dict]) -> str:
    """The record's comment line for the ``earlier`` runs (dicts with ``wall_s`` and ``cpu_s``, NaN if unknown)."""
    wall = sum(float(r["wall_s"]) for r in earlier)
    cpu = sum(float(r["cpu_s"]) for r in earlier)
    return (f"{COST_TAG} {len(earlier)} cpu_s {cpu:.3f} wall_s {wall:.3f} (runs of this job killed and resumed "
            "from a checkpoint; not in its Snakemake benchmark)\n")


def _sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class Checkpoint:
    """The checkpoint directory of one job.

    Parameters
    ----------
    directory : path-like
        ``<output>.partial``.
    variables : dict
        The job's LAMMPS variables; path-valued ones (``paths``) are replaced by the hash of the
        file they name (inputs) or left out (outputs).
    inputs, outputs : sequences of str
        Names of the variables that are input files (hashed) and output paths (ignored).
    """

    IDENTITY = "identity.json"
    RUNS = "runs.json"

    def __init__(self, directory, variables: dict, inputs=(), outputs=()):
        self.dir = Path(directory)
        ident = {k: v for k, v in variables.items() if k not in set(inputs) | set(outputs)}
        for k in inputs:
            ident[k] = _sha256(variables[k])
        self.identity = json.loads(json.dumps(ident, sort_keys=True, default=str))

    @property
    def restart(self) -> Path:
        """Prefix of the restart slots (``.0``, ``.1``) and the marker (``.done``)."""
        return self.dir / "restart"

    def path(self, name) -> Path:
        return self.dir / name

    def last_step(self) -> int | None:
        """The last completed step m of a matching checkpoint, or None (any other is wiped)."""
        marker = self.dir / "restart.done"
        try:
            same = json.loads((self.dir / self.IDENTITY).read_text()) == self.identity
            m = int(marker.read_text().split()[0])
            ok = same and all((self.dir / f).stat().st_size > 0 for f in (f"restart.{m % 2}", f"restart.xy.{m % 2}"))
        except (OSError, ValueError, IndexError):
            ok = False
        if not ok:
            self.start()
            return None
        return m

    def start(self) -> None:
        """A fresh, empty checkpoint directory for this job."""
        if self.dir.exists():
            shutil.rmtree(self.dir)
        self.dir.mkdir(parents=True)
        (self.dir / self.IDENTITY).write_text(json.dumps(self.identity, sort_keys=True))

    def runs(self) -> list[dict]:
        """The runs of this job noted so far (``runs.json``; oldest first)."""
        try:
            return list(json.loads((self.dir / self.RUNS).read_text()))
        except (OSError, ValueError):
            return []

    def note_run(self, index: int, wall_s: float, cpu_s: float) -> None:
        """Set the cost of run ``index`` (written under a temporary name and renamed)."""
        runs = self.runs()[:index] + [{"wall_s": float(wall_s), "cpu_s": float(cpu_s)}]
        tmp = self.dir / (self.RUNS + ".tmp")
        tmp.write_text(json.dumps(runs))
        tmp.replace(self.dir / self.RUNS)

    def note_earlier_runs(self, name, earlier: list[dict]) -> None:
        """Append :func:`cost_line` of the ``earlier`` runs to the record ``name`` in the checkpoint (replacing
        a line of an earlier attempt to finish); nothing if there were none."""
        if not earlier:
            return
        p = self.dir / name
        lines = [ln for ln in p.read_text().splitlines(keepends=True) if not ln.startswith(COST_TAG)]
        p.write_text("".join(lines) + cost_line(earlier))

    def affine_starts(self, name) -> list[int]:
        """The steps noted by :meth:`note_affine_start` in the record ``name`` of the checkpoint."""
        try:
            lines = (self.dir / name).read_text().splitlines()
        except OSError:
            return []
        return sorted({int(ln.split()[2]) for ln in lines if ln.startswith(AFFINE_TAG)})

    def note_affine_start(self, name, step: int) -> None:
        """Append :func:`affine_line` of ``step`` to the record ``name`` in the checkpoint (once)."""
        if step in self.affine_starts(name):
            return
        p = self.dir / name
        tmp = p.with_name(p.name + ".tmp")
        tmp.write_text(p.read_text() + affine_line(step))
        tmp.replace(p)

    def write_set_commands(self, last: int) -> Path:
        """``restart.set``: LAMMPS ``set`` commands restoring the exact positions and image flags of step
        ``last`` (read_restart alone remaps atoms into the box, changing them in the last bit)."""
        lines = (self.dir / f"restart.xy.{last % 2}").read_text().splitlines()
        head = next(i for i, ln in enumerate(lines) if ln.startswith("ITEM: ATOMS"))
        cols = lines[head].split()[2:]
        if cols != ["id", "x", "y", "ix", "iy"]:
            raise RuntimeError(f"{self.dir}/restart.xy.{last % 2}: unexpected columns {cols}")
        out = []
        for ln in lines[head + 1:]:
            i, x, y, ix, iy = ln.split()
            out.append(f"set atom {i} x {x} y {y} image {ix} {iy} 0\n")
        p = self.dir / "restart.set"
        p.write_text("".join(out))
        return p

    def truncate_record(self, name, last: int) -> list[str]:
        """Keep the header and the rows of steps <= ``last`` of a per-step record; returns the rows."""
        p = self.dir / name
        lines = p.read_text().splitlines(keepends=True)
        keep = [ln for ln in lines if ln.startswith("#") or (ln.strip() and int(ln.split()[0]) <= last)]
        rows = [ln for ln in keep if not ln.startswith("#")]
        if len(rows) != last + 1 or not all(ln.endswith("\n") for ln in keep):
            raise RuntimeError(f"{p}: {len(rows)} complete rows up to step {last}; the checkpoint is inconsistent")
        p.write_text("".join(keep))
        return rows

    def truncate_dump(self, name, frames: int) -> None:
        """Keep the first ``frames`` frames of a text dump (a frame cut by the kill is dropped)."""
        p = self.dir / name
        with open(p, "rb+") as fh:
            data = fh.read()
            starts = list(_find_all(data, b"ITEM: TIMESTEP"))
            if len(starts) < frames:
                raise RuntimeError(f"{p}: {len(starts)} frames, the checkpoint needs {frames}")
            end = starts[frames] if len(starts) > frames else len(data)
            fh.truncate(end)

    def finish(self, moves: dict) -> None:
        """Move the finished files (name in the checkpoint -> final path) and remove the checkpoint."""
        for name, dest in moves.items():
            Path(self.dir / name).replace(dest)
        shutil.rmtree(self.dir)


def _find_all(data: bytes, token: bytes):
    i = data.find(token)
    while i >= 0:
        if i == 0 or data[i - 1:i] == b"\n":
            yield i
        i = data.find(token, i + 1)
