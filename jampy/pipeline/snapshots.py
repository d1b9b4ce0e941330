"""Frames of a trajectory analysed and written out for other programs: :func:`export_extxyz` (``jampy export``:
extended-XYZ snapshots with the per-particle columns c_i(T), vibrality, participation and D2min, for OVITO and
ASE) and :func:`analyse_frame_file` (``jampy frame``: one frame of a shear.nc or a LAMMPS dump analysed end to
end, :func:`jampy.pipeline.frame.analyse_frame`, written as .npz or .nc, :mod:`jampy.io.frame`)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from jampy.config import ConfigError
from jampy.pipeline.frame import analyse_frame
from jampy.pipeline.inputs import check_analysis_file, check_trajectory_file

__all__ = ["analyse_frame_file", "export_extxyz", "frame_state"]


def _export_frames(nf: int, frame, snapshots: bool, ev: dict, t_ev: int, nc, analysis) -> list[int]:
    """The frames ``jampy export`` writes: every window snapshot, the ``frame`` list, or the event frame
    (else 0); ``ConfigError`` for a frame out of range or snapshots the analysis lacks."""
    if snapshots:
        if not ev:
            raise ConfigError(f"--snapshots: {analysis or 'no --analysis'} has no window snapshots")
        return [int(f) for f in ev["snapshot_frame"]]
    frames = [f % nf for f in (frame or [t_ev if t_ev >= 0 else 0])]
    bad = [f for f in (frame or []) if not -nf <= f < nf]
    if bad:
        raise ConfigError(f"--frame {bad[0]}: {nc} has {nf} frames")
    return frames


def export_extxyz(nc, out, *, analysis=None, frame=None, snapshots=False, T=(10, 50)) -> None:
    """Extended-XYZ snapshots of the trajectory ``nc`` with per-particle columns (radius, type, rattler,
    vibrality, ``c_T<T>`` for each horizon of ``T``; at the event frame of ``analysis`` its critical-mode
    participation and D2min): the frames ``frame`` (negative count from the end; default the event frame,
    else 0) or, with ``snapshots``, every window snapshot of ``analysis``. ``out`` ending in .extxyz or .xyz:
    one multi-frame file; otherwise a folder of ``frameNNNNN.extxyz``. Prints a line per file."""
    from jampy.io import analysis_nc
    from jampy.io.export import write_extxyz
    from jampy.io.shear_nc import ShearTrajectory

    bad_T = [t for t in T if t < 1]
    if bad_T or len(set(T)) != len(T):
        raise ConfigError(f"--T {' '.join(map(str, T))}: horizons must be distinct integers >= 1 (tau)")
    at = check_trajectory_file(nc)
    if analysis:
        check_analysis_file(analysis, at, nc)
    with ShearTrajectory(nc) as tr:
        nf, diam, types = tr.n_frames, tr.diameters, tr.types
        strain = tr.series("strain")
        an = analysis_nc.read(analysis) if analysis else None
        ev = an["event"] if an else {}
        t_ev = int(an["attrs"]["event_frame"]) if an else -1
        frames = _export_frames(nf, frame, snapshots, ev, t_ev, nc, analysis)
        out = Path(out)
        one_file = out.suffix in (".extxyz", ".xyz")
        if not one_file:
            out.mkdir(parents=True, exist_ok=True)
        T = np.asarray(T, dtype=int)
        collected = []
        for f in frames:
            pos, box = tr.frame(f)
            fa = analyse_frame(pos, diam, box, T=T.astype(float))
            cols = {"radius": 0.5 * diam, "type": types, "rattler": fa.rattlers.astype(int),
                    "vibrality": fa.vibrality}
            for q, t in enumerate(T):
                cols[f"c_T{t}"] = fa.c[:, q]
            if f == t_ev and ev:
                cols["participation"] = np.asarray(ev["participation"])
                cols["d2min"] = np.asarray(ev["d2min_event"])
            dg = float(strain[t_ev] - strain[f]) if t_ev >= 0 else float("nan")
            info = {"frame": f, "strain": float(strain[f]), "dgamma_to_event": dg, "source": str(nc),
                    "seed": int(at["seed"]), "config_hash": str(at["config_hash"])}
            if one_file:
                collected.append({"positions": pos, "box": box, "columns": cols, "info": info})
                continue
            path = write_extxyz(out / f"frame{f:05d}.extxyz", pos, box, cols, info=info)
            print(f"wrote {path} (frame {f}, strain {strain[f]:.6g}, columns {', '.join(cols)})")
        if one_file:
            from jampy.io.export import write_extxyz_frames

            write_extxyz_frames(out, collected)
            print(f"wrote {out}: {len(collected)} frames ({', '.join(str(c['info']['frame']) for c in collected)})")


def frame_state(path, frame: int = 0, diameters=None):
    """(positions, box, diameters) of frame ``frame`` of ``path`` (shear.nc or a LAMMPS text dump, whose
    ``diameters`` per LAMMPS type must be given); ``ConfigError`` for a frame out of range or missing sizes."""
    path = Path(path)
    if path.suffix == ".nc":
        from jampy.io.shear_nc import ShearTrajectory

        with ShearTrajectory(path) as tr:
            if not -tr.n_frames <= frame < tr.n_frames:
                raise ConfigError(f"--frame {frame}: {path} has {tr.n_frames} frames")
            pos, box = tr.frame(frame)
            return pos, box, tr.diameters
    from jampy.io.dump import read_frames

    frs = read_frames(path)
    if not -len(frs) <= frame < len(frs):
        raise ConfigError(f"--frame {frame}: {path} has {len(frs)} frames")
    fr = frs[frame]
    if not diameters:
        raise ConfigError(f"--diameters: {path} is a dump, which does not hold the particle sizes; give one "
                          "diameter per LAMMPS type (e.g. --diameters 1.0 1.4)")
    d = np.asarray(diameters, dtype=float)
    if fr.types.max() > len(d):
        raise ConfigError(f"--diameters {diameters}: dump has types up to {fr.types.max()}")
    return fr.positions, fr.box, d[fr.types - 1]


def analyse_frame_file(path, out, *, frame: int = 0, diameters=None, T_max: int = 100) -> str:
    """One frame of ``path`` (:func:`frame_state`) analysed end to end (rattlers, Hessian, modes, vibrality,
    c_i(T) for T = 1..``T_max``) and written to ``out`` (:mod:`jampy.io.frame`). Returns the line
    ``jampy frame`` prints."""
    from jampy.io import frame as frame_file

    pos, box, diam = frame_state(path, frame, diameters)
    T = np.arange(1, T_max + 1, dtype=float)
    t0 = time.perf_counter()
    fa = analyse_frame(pos, diam, box, T)
    dt = time.perf_counter() - t0
    frame_file.write(out, {"rattlers": fa.rattlers.astype(np.int8), "omega2": fa.omega2, "c": fa.c,
                           "vibrality": fa.vibrality, "T": T, "positions": pos, "diameters": diam,
                           "box": np.array([box.lx, box.ly, box.xy])},
                     title=f"jampy frame analysis of {Path(path)} frame {frame}")
    nontriv = np.sort(fa.omega2)[2:4]
    return (f"{Path(path)} frame {frame}: N = {len(pos)}, {fa.rattlers.sum()} rattlers, lowest non-trivial "
            f"omega^2 {nontriv}, {fa.n_unstable} negative modes; {dt:.2f} s; wrote {out}")
