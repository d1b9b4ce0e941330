"""Window chunks (``seed<K>/window/chunk<J>.npz``): decomposed window frames, one layout for writing and reading.

The rule ``analyse_window`` (:func:`jampy.pipeline.system.analyse_window_chunk`) decomposes a
share of a system's window frames (``analysis.frames_per_job``); the system job reads them back
instead of diagonalising those frames again. A chunk is an ``.npz`` file with

- ``format_version``: the chunk format's version (:data:`FORMAT`, :mod:`jampy.io.formats`; a chunk without it is
  version 0);
- ``frames``: (F,) int64, the frames it holds;
- ``provenance``: a JSON string (:func:`jampy.pipeline.system.chunk_provenance`) that the system
  job compares with its own, so that a chunk of another system or configuration is refused;
- per frame ``f``: ``lowest_<f>``, ``c_<f>``, ``rattlers_<f>``, ``n_unstable_<f>``, for every
  spectral predictor of :data:`jampy.physics.predictors.REGISTRY`, ``<chunk_key>_<f>``
  (:class:`StoredFrame`), ``spectrum_error_<f>`` (NaN for a dense frame; a version-0 chunk without it
  is upgraded to NaN, not estimated: :func:`_upgrade_v0_to_v1`), and, only for a frame the fast path
  tried (``analysis.spectrum: fast``), ``spectrum_<f>`` (which path gave it: ``"fast"`` or
  ``"fast->dense"``) and ``spectrum_error_T_<f>`` (its estimate per T); a frame without them is dense.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from jampy.io import formats
from jampy.physics import predictors as pr


@dataclass
class StoredFrame:
    """What the window loop needs from a decomposed frame (no eigenvectors).

    Attributes
    ----------
    lowest : (n_lowest,) ndarray
        The lowest non-translation eigenvalues omega^2 (eps/(m d^2)).
    c : (N, T_max) ndarray
        Average controllability c_i(T) at T = 1..T_max (tau (1 + tau^2)); NaN for rattlers.
    rattlers : (N,) bool ndarray
    n_unstable : int
        Negative eigenvalues of the frame.
    values : dict
        Spectral predictor name -> (N,) raw values (:func:`jampy.physics.predictors.spectral`).
    spectrum_error : float
        The a-posteriori normalised-rank error estimate of ``analysis.spectrum: fast``
        (:attr:`jampy.pipeline.frame.FrameAnalysis.spectrum_error`); NaN for a dense frame.
    spectrum : str
        Which path computed the frame: ``"dense"``, ``"fast"``, or ``"fast->dense"`` (a fast frame whose
        estimate exceeded ``analysis.fast.rank_tol``, redone dense).
    spectrum_error_T : ndarray or None
        The fast path's estimate per horizon T = 1..T_max; None for a frame it did not try.
    """

    lowest: np.ndarray
    c: np.ndarray
    rattlers: np.ndarray
    n_unstable: int
    values: dict
    spectrum_error: float = float("nan")
    spectrum: str = "dense"
    spectrum_error_T: np.ndarray | None = None

    @property
    def vibrality(self) -> np.ndarray:
        """Vibrality v_i (m d^2/eps), NaN for rattlers."""
        return self.values["vibrality"]


#: the per-frame keys besides the spectral predictors, in the order they are written
_CORE = ("lowest", "c", "rattlers", "n_unstable")


def _keys(st: StoredFrame) -> dict:
    """key prefix -> array of one frame, in the written order (lowest, c, vibrality, rattlers, ...)."""
    spec = {p.chunk_key: np.asarray(st.values[p.name]) for p in pr.spectral()}
    out = {"lowest": np.asarray(st.lowest), "c": np.asarray(st.c)}
    if "vibrality" in spec:
        out["vibrality"] = spec.pop("vibrality")
    out.update(rattlers=np.asarray(st.rattlers), n_unstable=np.asarray(st.n_unstable), **spec)
    out["spectrum_error"] = np.asarray(float(st.spectrum_error))
    if st.spectrum != "dense":
        out["spectrum"] = np.asarray(st.spectrum)
        out["spectrum_error_T"] = np.asarray(st.spectrum_error_T, dtype=float)
    return out


def _upgrade_v0_to_v1(c: formats.Content) -> None:
    """Format version 0 -> 1: ``spectrum_error_<f>`` = NaN (not estimated) for every frame ``f`` without one."""
    for f in c.read("frames"):
        if not c.has(f"spectrum_error_{f}"):
            c.add(f"spectrum_error_{f}", np.asarray(np.nan), "f8", ())


#: the format of a window chunk (:mod:`jampy.io.formats`)
FORMAT = formats.register("window_chunk", 1, {0: _upgrade_v0_to_v1})


def write(path, frames: dict, provenance: str) -> Path:
    """Write a chunk: ``frames`` maps frame -> :class:`StoredFrame`; renamed into place at the end."""
    data = {"format_version": np.asarray(FORMAT.current, dtype=np.int64),
            "frames": np.asarray(list(frames), dtype=np.int64), "provenance": np.asarray(provenance)}
    for f, st in frames.items():
        data.update({f"{k}_{f}": v for k, v in _keys(st).items()})
    tmp = Path(str(path) + ".part.npz")
    np.savez(tmp, **data)
    tmp.replace(path)
    return Path(path)


def read(path, expect: str | None = None, canonical=None) -> dict:
    """frame -> :class:`StoredFrame` of one chunk; ``expect``: the provenance it must have (else ``ValueError``),
    compared with the chunk's own after ``canonical`` (a function of the stored text, if given)."""
    with np.load(path) as z:
        attrs = {formats.ATTRIBUTE: z[formats.ATTRIBUTE][()]} if formats.ATTRIBUTE in z.files else {}
        c = formats.upgrade(FORMAT, formats.Content(Path(path), attrs, variables=tuple(z.files),
                                                    read=lambda name: z[name]))

        def get(name):
            return c.added[name].values if name in c.added else z[name]

        stored = str(z["provenance"])
        if expect is not None and canonical is not None:
            try:
                stored = canonical(stored)
            except ValueError:
                pass  # not comparable: refused below with the stored text
        if expect is not None and stored != expect:
            raise ValueError(f"{path}: window chunk of another system or analysis configuration "
                             f"({str(z['provenance'])[:120]}...); delete it to recompute")
        return {int(f): StoredFrame(z[f"lowest_{f}"], z[f"c_{f}"], z[f"rattlers_{f}"], int(z[f"n_unstable_{f}"]),
                                    {p.name: z[f"{p.chunk_key}_{f}"] for p in pr.spectral()},
                                    float(get(f"spectrum_error_{f}")),
                                    # written only for a frame the fast path tried: absent means dense
                                    str(z[f"spectrum_{f}"]) if f"spectrum_{f}" in z.files else "dense",
                                    z[f"spectrum_error_T_{f}"] if f"spectrum_error_T_{f}" in z.files else None)
                for f in z["frames"]}
