"""A jammed packing kept for later: one system's compression outputs in a small committed archive.

``records.packings/seed<K>.packing.tar.gz`` (``records.dir`` unless set) holds what the workflow needs
to go on from a jammed packing on another machine, without the compression (the costliest simulation stage at
N = 2500): the LAMMPS data file ``seed<K>/jammed.data``, the per-step record
``seed<K>/compress.tsv`` and the Snakemake benchmarks of ``prepare`` and ``jam`` (the cost
columns of the system's record), each under its path in the run folder, plus
``identity.json`` (``format_version``, :data:`FORMAT`; seed, simulation configuration hash, packing configuration
hash, jampy version, SHA-256 of each member). The packing configuration (:func:`jampy.config.packing_hash`: the simulation
sections but the shear) is what a run must agree on to use the packing, so that a study of other shear
settings (strain step, FIRE tolerances of the shear) goes on from the same packings without compressing
again.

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

from jampy.io import formats

IDENTITY = "identity.json"


def _upgrade_v0_to_v1(c: formats.Content) -> None:
    """Format version 0 -> 1: the same keys (version 1 adds only ``format_version``); an archive without a
    ``packing_hash`` keeps lacking it (it is computed from a configuration, :func:`add_packing_hash`)."""


#: the format of a packing archive's ``identity.json`` (:mod:`jampy.io.formats`)
FORMAT = formats.register("packing", 1, {0: _upgrade_v0_to_v1})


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
    run_dir = Path(run_dir)
    files = {}
    for name in members(seed):
        path = run_dir / name
        if path.exists():
            files[name] = path.read_bytes()
        elif not name.startswith("benchmarks/"):
            raise PackingError(f"{path}: missing; the packing of seed {seed} needs it")
    ident = {**identity, "seed": int(seed), formats.ATTRIBUTE: FORMAT.current,
             "sha256": {n: _sha256(d) for n, d in files.items()}}
    return _write_archive(out, ident, files)


def _write_archive(out, ident: dict, files: dict[str, bytes]) -> Path:
    """The archive of ``files`` (name -> bytes) with identity.json ``ident``, reproducibly, atomically."""
    from jampy.io.paths import atomic

    out = Path(out)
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


def add_packing_hash(path, *, simulation_hash: str, packing_hash: str) -> bool:
    """Give an archive without a ``packing_hash`` one, in place: only where
    its simulation configuration is ``simulation_hash`` (so that ``packing_hash``, computed from that
    configuration, is its own). The members are not touched (checked by their SHA-256 before and after).
    Returns False if the archive already has one (nothing written); raises PackingError for an archive of
    another simulation configuration."""
    path = Path(path)
    ident, data = read(path)
    if "packing_hash" in ident:
        if str(ident["packing_hash"]) != str(packing_hash):
            raise PackingError(f"{path}: has packing_hash {ident['packing_hash']}, not {packing_hash}")
        return False
    if str(ident.get("config_hash")) != str(simulation_hash):
        raise PackingError(f"{path}: a packing of simulation configuration {ident.get('config_hash')}, not "
                           f"{simulation_hash}: its packing hash cannot be computed from that configuration")
    _write_archive(path, {**ident, "packing_hash": str(packing_hash)}, data)
    again, data2 = read(path)
    if data2 != data or again["packing_hash"] != packing_hash:
        raise PackingError(f"{path}: rewritten archive differs from the original")
    return True


def upgrade_archive(path) -> bool:
    """Rewrite the archive ``path`` with its ``identity.json`` at the current format version (atomically,
    reproducibly); False where it is at it already. Refused (:class:`PackingError`, the archive left as it was)
    unless the rewritten archive has the same members, byte for byte, and the same identity but for
    ``format_version``."""
    path = Path(path)
    with tarfile.open(path, mode="r:gz") as tar:
        raw = json.loads(tar.extractfile(IDENTITY).read())
    if formats.version_of(path, raw, FORMAT) == FORMAT.current:
        return False
    ident, data = read(path)
    tmp = path.with_name(path.name + ".upgrade.part")
    try:
        _write_archive(tmp, ident, data)
        again, data2 = read(tmp)
        same = {k: v for k, v in again.items() if k != formats.ATTRIBUTE} == \
            {k: v for k, v in raw.items() if k != formats.ATTRIBUTE}
        if data2 != data or not same:
            raise PackingError(f"{path}: the upgraded archive would differ from the original beyond its "
                               "format_version; left as it was")
        tmp.replace(path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return True


def read(path) -> tuple[dict, dict[str, bytes]]:
    """identity.json and the members (name -> bytes) of an archive, each checked against its SHA-256."""
    path = Path(path)
    try:
        with tarfile.open(path, mode="r:gz") as tar:
            odd = [m for m in tar.getmembers() if not m.isfile()]
            if odd:
                kind = "a symbolic link" if odd[0].issym() else "a hard link" if odd[0].islnk() else \
                    "a folder" if odd[0].isdir() else "not a regular file"
                raise PackingError(f"{path}: member {odd[0].name} is {kind}; a jampy packing archive holds regular "
                                   "files only (it is not one jampy wrote): delete it, or restore the committed one "
                                   "(git checkout)")
            data = {m.name: tar.extractfile(m).read() for m in tar.getmembers()}
    except (OSError, tarfile.TarError, EOFError) as e:
        raise PackingError(f"{path}: cannot be read as a packing archive ({e})") from None
    if IDENTITY not in data:
        raise PackingError(f"{path}: no {IDENTITY}; not a jampy packing archive")
    ident = formats.upgrade(FORMAT, formats.Content(path, json.loads(data.pop(IDENTITY)))).attrs
    for name, digest in ident.get("sha256", {}).items():
        if name not in data or _sha256(data[name]) != digest:
            raise PackingError(f"{path}: member {name} is missing or damaged (SHA-256 differs)")
    unknown = set(data) - set(members(int(ident["seed"])))
    if unknown:
        raise PackingError(f"{path}: unexpected members {sorted(unknown)}")
    absent = [m for m in members(int(ident["seed"]))[:2] if m not in data]
    if absent:
        raise PackingError(f"{path}: no member {absent[0]}; a packing archive holds jammed.data and compress.tsv")
    return ident, data


def restored(ident: dict, run_dir, seed: int) -> bool | None:
    """Whether ``run_dir`` holds the packing of ``seed`` of an archive with identity.json ``ident`` (from
    :func:`read`): None where its ``jammed.data`` is missing (nothing restored yet), True where ``jammed.data``
    and ``compress.tsv`` are the archive's byte for byte (SHA-256 against ``ident``), False where either differs
    or ``compress.tsv`` is missing (the seed was compressed again, or the files differ from the archive)."""
    run_dir = Path(run_dir)
    if not (run_dir / f"seed{seed}/jammed.data").exists():
        return None
    for name in members(seed)[:2]:
        f = run_dir / name
        if not f.exists() or _sha256(f.read_bytes()) != ident.get("sha256", {}).get(name):
            return False
    return True


def extract(path, run_dir, *, seed: int, simulation_hash: str, packing_hash: str | None = None) -> list[Path]:
    """Write an archive's members under ``run_dir`` after checking that it is ``seed``'s packing of
    this run: made under its packing configuration ``packing_hash`` (:func:`jampy.config.packing_hash`),
    or, for an archive without that hash, under its whole simulation configuration
    ``simulation_hash``.

    An existing ``jammed.data`` or ``compress.tsv`` is never overwritten (PackingError); an existing
    benchmark file is (it is that of a compression that did not finish, not of the kept packing's).
    """
    from jampy.io.paths import atomic

    ident, data = read(path)
    check_identity(path, ident, seed=seed, simulation_hash=simulation_hash, packing_hash=packing_hash)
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


def check_identity(path, ident: dict, *, seed: int, simulation_hash: str, packing_hash: str | None = None) -> None:
    """Raise PackingError unless the archive ``path`` (identity.json ``ident``) is ``seed``'s packing of this
    run: its packing configuration ``packing_hash``, or, for an archive without one, its whole simulation
    configuration ``simulation_hash``."""
    if int(ident["seed"]) != int(seed):
        raise PackingError(f"{path}: the packing of seed {ident['seed']}, not {seed}")
    same_run = str(ident.get("config_hash")) == str(simulation_hash)
    if not same_run and packing_hash is not None and "packing_hash" in ident:
        if str(ident["packing_hash"]) != str(packing_hash):
            raise PackingError(f"{path}: a packing of packing configuration {ident['packing_hash']} (system, "
                               f"compression, fire, table), this run's is {packing_hash}: give records.packings (or "
                               "records.dir) another folder or restore those sections")
    elif not same_run:
        raise PackingError(f"{path}: a packing of simulation configuration {ident.get('config_hash')}, this run's "
                           f"is {simulation_hash}"
                           + ("" if "packing_hash" in ident or packing_hash is None else
                              " (the archive predates its packing_hash, so a run with other shear keys cannot be "
                              "checked against it)")
                           + ": give records.packings (or records.dir) another folder or restore the configuration")
