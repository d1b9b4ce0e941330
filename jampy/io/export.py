"""Extended-XYZ snapshots for visualisation (OVITO, ASE): positions, the 2D cell and per-particle columns.

One frame per file (or one file per window snapshot), with the in-plane periodic cell, a
dummy thickness along z and ``pbc="T T F"``, and the per-particle columns a user colours by:
``radius``, ``type``, ``rattler``, ``c_T<T>`` (average controllability at horizon T),
``vibrality``, and at the event frame t ``participation`` (critical mode) and ``d2min``
(over t, t+1). Values a frame does not have (rattlers, or no event) are NaN. Species are
placeholder elements, H for the small and He for the large disks (ASE needs element symbols),
as every frame's header says (``species_map``); the sizes are in ``radius``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from jampy.geometry.box import Box


#: the placeholder element of each LAMMPS type, written into every frame's header as ``species_map``: a reader
#: (OVITO, ASE) maps them back by it, or by the ``type`` and ``radius`` columns
SPECIES = {1: "H", 2: "He"}
SPECIES_MAP = "H=type 1 (small disk), He=type 2 (large disk); sizes in radius"


def cell_matrix(box: Box) -> np.ndarray:
    """ASE/OVITO cell rows a = (lx, 0, 0), b = (xy, ly, 0), c = (0, 0, max(lx, |b|)) (dummy thickness)."""
    c = max(box.lx, float(np.hypot(box.xy, box.ly)))
    return np.array([[box.lx, 0.0, 0.0], [box.xy, box.ly, 0.0], [0.0, 0.0, c]])


def write_extxyz(path, positions, box: Box, columns: dict, info: dict | None = None) -> Path:
    """Write one frame as extended XYZ at full precision (``%.17g``); ``columns`` maps name -> (N,) array.

    The header follows the extended-XYZ convention read by ASE and OVITO: ``Lattice`` (the three
    cell vectors), ``Properties`` (species, pos and every column: integer columns as I, the rest
    as R) and ``pbc="T T F"``; ``info`` entries become further key=value pairs.
    """
    from jampy.io.paths import write_text

    return write_text(path, "\n".join(_frame_lines(positions, box, columns, info)) + "\n")


def _frame_lines(positions, box: Box, columns: dict, info: dict | None = None) -> list[str]:
    pos = np.zeros((len(positions), 3))
    pos[:, :2] = box.wrap(np.asarray(positions, dtype=float))
    n = len(pos)
    types = np.asarray(columns.get("type", np.ones(n, int)), dtype=int)
    species = np.where(types == 1, SPECIES[1], SPECIES[2])  # placeholder elements (ASE needs real symbols)
    cols = {k: np.asarray(v) for k, v in columns.items()}
    props = ["species:S:1", "pos:R:3"] + [f"{k}:{'I' if v.dtype.kind in 'iub' else 'R'}:1" for k, v in cols.items()]
    lattice = " ".join(f"{x:.17g}" for x in cell_matrix(box).ravel())
    info = {"species_map": SPECIES_MAP, **(info or {})}  # the file says what its placeholder elements stand for
    extra = " ".join(f"{k}={v:.17g}" if isinstance(v, float) else f'{k}="{v}"' for k, v in info.items())
    lines = [str(n), f'Lattice="{lattice}" Properties={":".join(props)} pbc="T T F" {extra}'.rstrip()]
    for i in range(n):
        vals = [species[i], *(f"{x:.17g}" for x in pos[i])]
        vals += [str(int(v[i])) if v.dtype.kind in "iub" else f"{float(v[i]):.17g}" for v in cols.values()]
        lines.append(" ".join(vals))
    return lines


def frames_to_atoms(frames):
    """ASE ``Atoms`` of exported frames: masses 1 (lj), pbc (T, T, F), the 2D cell with a dummy
    thickness, one per-atom array per column and the frame's ``info``.

    ``frames``: iterable of dicts with ``positions`` (N, 2), ``box`` (:class:`Box`), ``columns``
    (name -> (N,) array; ``type`` chooses the placeholder element, H small and He large) and ``info``.
    Every frame gets the union of the columns (NaN where a frame has none, e.g. ``d2min`` away from
    the event), so that readers of the multi-frame file see one set of properties.
    """
    from ase import Atoms

    frames = list(frames)
    names = []
    for fr in frames:
        names += [k for k in fr["columns"] if k not in names and k != "type"]
    out = []
    for fr in frames:
        box, n = fr["box"], len(fr["positions"])
        pos = np.zeros((n, 3))
        pos[:, :2] = box.wrap(np.asarray(fr["positions"], dtype=float))
        types = np.asarray(fr["columns"].get("type", np.ones(n, int)), dtype=int)
        at = Atoms(symbols=np.where(types == 1, SPECIES[1], SPECIES[2]), positions=pos, cell=cell_matrix(box),
                   pbc=(True, True, False))
        at.set_masses(np.ones(n))
        at.new_array("type", types)
        for k in names:
            v = fr["columns"].get(k)
            at.new_array(k, np.asarray(v) if v is not None else np.full(n, np.nan))
        at.info.update(fr.get("info", {}))
        out.append(at)
    return out


def write_extxyz_frames(path, frames) -> Path:
    """Write exported frames as one multi-frame extended-XYZ file, atomically: ``ase.io.read(path,
    index=":")`` gives every frame (masses 1, pbc T T F, every column), OVITO reads it as a trajectory.

    The frames are those of :func:`frames_to_atoms` (one set of columns, NaN where a frame has none,
    a ``masses`` column of 1), written at full precision (``%.17g``) rather than by ``ase.io.write``,
    whose extxyz writer fixes every float at ``%16.8f``: a critical-mode participation of 1e-5 would
    keep one digit (tests/test_outputs_example.py reads the file back through ASE).
    """
    from jampy.io.paths import atomic

    path = Path(path)
    lines = []
    for at in frames_to_atoms(frames):
        cols = {"masses": at.get_masses(), "type": at.arrays["type"],
                **{k: v for k, v in at.arrays.items() if k not in ("numbers", "positions", "masses", "type")}}
        box = Box(float(at.cell[0, 0]), float(at.cell[1, 1]), float(at.cell[1, 0]))
        lines += _frame_lines(at.positions[:, :2], box, cols, dict(at.info))
    with atomic(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return path
