"""A jammed packing kept for later: one system's compression outputs in a small committed archive.

``records.dir/seed<K>.packing.tar.gz`` holds what the workflow needs to go on from a jammed
packing on another machine, without the compression (the costliest simulation stage at
N = 2500): the LAMMPS data file ``seed<K>/jammed.data``, the per-step record
``seed<K>/compress.tsv`` and the Snakemake benchmarks of ``prepare`` and ``jam`` (the cost
columns of the system's record), each under its path in the run folder, plus
``identity.json`` (seed, simulation configuration hash, jampy version, SHA-256 of each member).

The archive is reproducible (sorted members, zero mtimes and owners, gzip without a
timestamp): packing the same files twice gives the same bytes. ``jammed.data`` is LAMMPS'
own ``write_data`` output, readable by LAMMPS (``read_data``), ASE (``lammps-data``) and
OVITO after extraction (``tar xzf``).
"""

from __future__ import annotations

import gzip
import hashlib
import io
import json
import tarfile
from pathlib import Path

IDENTITY = "identity.json"


class PackingError(ValueError):
    """An archive that cannot be used for this run: the message names the file and what is wrong."""


def members(seed: int) -> tuple[str, ...]:
    """The run-folder paths an archive of ``seed`` holds (besides identity.json), in order."""
    return (f"seed{seed}/jammed.data", f"seed{seed}/compress.tsv",
            f"benchmarks/prepare/seed{seed}.tsv", f"benchmarks/jam/seed{seed}.tsv")


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _add(tar: tarfile.TarFile, name: str, data: bytes) -> None:
    info = tarfile.TarInfo(name)
    info.size, info.mtime, info.mode = len(data), 0, 0o644
    info.uid = info.gid = 0
    info.uname = info.gname = ""
    tar.addfile(info, io.BytesIO(data))


def write(out, run_dir, seed: int, identity: dict) -> Path:
    """Pack ``members(seed)`` of ``run_dir`` into the archive ``out`` (written whole or not at all).

    ``identity`` (seed and simulation configuration hash at least) goes into identity.json with
    each member's SHA-256. A benchmark file that is missing (a run outside Snakemake) is left out.
    """
    from jampy.io.paths import atomic

    out, run_dir = Path(out), Path(run_dir)
    files = {}
    for name in members(seed):
        path = run_dir / name
        if path.exists():
            files[name] = path.read_bytes()
        elif not name.startswith("benchmarks/"):
            raise PackingError(f"{path}: missing; the packing of seed {seed} needs it")
    ident = {**identity, "seed": int(seed), "sha256": {n: _sha256(d) for n, d in files.items()}}
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w", format=tarfile.PAX_FORMAT) as tar:
        _add(tar, IDENTITY, json.dumps(ident, indent=1, sort_keys=True).encode())
        for name in sorted(files):
            _add(tar, name, files[name])
    with atomic(out) as tmp:
        with open(tmp, "wb") as fh, gzip.GzipFile(fileobj=fh, mode="wb", mtime=0, compresslevel=9,
                                                  filename="") as gz:
            gz.write(buf.getvalue())
    return out


def read(path) -> tuple[dict, dict[str, bytes]]:
    """identity.json and the members (name -> bytes) of an archive, each checked against its SHA-256."""
    path = Path(path)
    try:
        with tarfile.open(path, mode="r:gz") as tar:
            data = {m.name: tar.extractfile(m).read() for m in tar.getmembers() if m.isfile()}
    except (OSError, tarfile.TarError, EOFError) as e:
        raise PackingError(f"{path}: cannot be read as a packing archive ({e})") from None
    if IDENTITY not in data:
        raise PackingError(f"{path}: no {IDENTITY}; not a jampy packing archive")
    ident = json.loads(data.pop(IDENTITY))
    for name, digest in ident.get("sha256", {}).items():
        if name not in data or _sha256(data[name]) != digest:
            raise PackingError(f"{path}: member {name} is missing or damaged (SHA-256 differs)")
    unknown = set(data) - set(members(int(ident["seed"])))
    if unknown:
        raise PackingError(f"{path}: unexpected members {sorted(unknown)}")
    return ident, data


def extract(path, run_dir, *, seed: int, simulation_hash: str) -> list[Path]:
    """Write an archive's members under ``run_dir`` after checking that it is ``seed``'s packing of
    the simulation configuration ``simulation_hash``.

    An existing ``jammed.data`` or ``compress.tsv`` is never overwritten (PackingError); an existing
    benchmark file is (it is that of a compression that did not finish, not of the kept packing's).
    """
    from jampy.io.paths import atomic

    ident, data = read(path)
    if int(ident["seed"]) != int(seed):
        raise PackingError(f"{path}: the packing of seed {ident['seed']}, not {seed}")
    if str(ident.get("config_hash")) != str(simulation_hash):
        raise PackingError(f"{path}: a packing of simulation configuration {ident.get('config_hash')}, this run's "
                           f"is {simulation_hash}: give records.dir another folder or restore the configuration")
    run_dir = Path(run_dir)
    written = []
    for name in members(seed):
        if name not in data:
            continue
        dest = run_dir / name
        if dest.exists() and not name.startswith("benchmarks/"):
            raise PackingError(f"{dest}: exists; it is not overwritten with the archive's copy ({path})")
        dest.parent.mkdir(parents=True, exist_ok=True)
        with atomic(dest) as tmp:
            Path(tmp).write_bytes(data[name])
        written.append(dest)
    return written
