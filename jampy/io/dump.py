"""Reader for LAMMPS text dump files (``dump custom`` / ``write_dump custom``).

Handles orthogonal and triclinic (``xy xz yz``) boxes, any column order, and
files with many frames. The box of a frame is rebuilt exactly from LAMMPS'
bounding-box header: ``xlo = xlo_bound - min(0, xy)`` and
``xhi = xhi_bound - max(0, xy)`` in 2D.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from jampy.geometry.box import Box


@dataclass
class Frame:
    """One dump frame, atoms sorted by id."""

    timestep: int
    box: Box
    origin: np.ndarray  # (xlo, ylo)
    ids: np.ndarray
    types: np.ndarray
    positions: np.ndarray  # (n, 2) Cartesian
    columns: dict = field(default_factory=dict)


def _parse_box(lines):
    head = lines[0].split()
    triclinic = "xy" in head
    b = [np.array(line.split(), dtype=float) for line in lines[1:4]]
    if triclinic:
        xy = b[0][2]
        xlo = b[0][0] - min(0.0, xy, b[1][2], xy + b[1][2])
        xhi = b[0][1] - max(0.0, xy, b[1][2], xy + b[1][2])
        ylo = b[1][0] - min(0.0, b[2][2])
        yhi = b[1][1] - max(0.0, b[2][2])
    else:
        xy = 0.0
        xlo, xhi = b[0][:2]
        ylo, yhi = b[1][:2]
    return Box(xhi - xlo, yhi - ylo, xy), np.array([xlo, ylo])


class DumpError(ValueError):
    """A dump that cannot be used: the message names the file, the frame and the atom line."""


def iter_frames(path):
    """Yield :class:`Frame` objects from a LAMMPS text dump, in file order."""
    path = Path(path)
    if not path.exists():
        raise DumpError(f"{path}: no such file")
    k = -1
    with path.open() as fh:
        while True:
            line = fh.readline()
            if not line:
                return
            if not line.startswith("ITEM: TIMESTEP"):
                continue
            k += 1
            where = f"{path}: frame {k}"
            try:
                timestep = int(fh.readline())
                if not fh.readline().startswith("ITEM: NUMBER OF ATOMS"):
                    raise DumpError(f"{where}: malformed header (no 'ITEM: NUMBER OF ATOMS')")
                n = int(fh.readline())
                box_lines = [fh.readline() for _ in range(4)]
                box, origin = _parse_box(box_lines)
            except (ValueError, IndexError) as exc:
                if isinstance(exc, DumpError):
                    raise
                raise DumpError(f"{where}: malformed or truncated header ({exc})") from None
            where = f"{path}: frame {k} (timestep {timestep})"
            head = fh.readline()
            if not head.startswith("ITEM: ATOMS"):
                raise DumpError(f"{where}: expected 'ITEM: ATOMS', file truncated or malformed")
            names = head.split()[2:]
            rows = [fh.readline() for _ in range(n)]
            short = [i for i, r in enumerate(rows) if len(r.split()) != len(names)]
            if short:
                raise DumpError(f"{where}: atom line {short[0] + 1} of {n} has "
                                f"{len(rows[short[0]].split())} of {len(names)} columns (truncated file?)")
            try:
                data = np.array("".join(rows).split(), dtype=float).reshape(n, len(names)) if n else \
                    np.zeros((0, len(names)))
            except ValueError as exc:
                raise DumpError(f"{where}: unreadable number ({exc})") from None
            bad = np.flatnonzero(~np.isfinite(data).all(axis=1))
            if len(bad):
                raise DumpError(f"{where}: atom line {bad[0] + 1} has non-finite values {data[bad[0]].tolist()}")
            cols = {name: data[:, k] for k, name in enumerate(names)}
            if "id" in cols:
                order = np.argsort(cols["id"], kind="stable")
                cols = {k: v[order] for k, v in cols.items()}
            ids = cols["id"].astype(np.int64) if "id" in cols else np.arange(1, n + 1)
            types = cols["type"].astype(np.int64) if "type" in cols else np.ones(n, dtype=np.int64)
            if "x" in cols:
                pos = np.column_stack([cols["x"], cols["y"]])
            elif "xu" in cols:
                pos = np.column_stack([cols["xu"], cols["yu"]])
            elif "xs" in cols:
                pos = box.to_cartesian(np.column_stack([cols["xs"], cols["ys"]])) + origin
            else:
                raise ValueError(f"{path}: no position columns (x y, xu yu or xs ys) in {names}")
            yield Frame(timestep, box, origin, ids, types, pos, cols)


def read_frames(path, frames=None):
    """List of frames; ``frames`` (iterable of indices) selects some."""
    want = None if frames is None else {int(f) for f in frames}
    out = []
    for k, fr in enumerate(iter_frames(path)):
        if want is None or k in want:
            out.append(fr)
    return out
