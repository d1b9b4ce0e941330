"""``jampy frame`` output: the analysis of one frame, one layout for writing and reading.

:data:`VARIABLES` lists every array (name -> dimensions, units, description);
:func:`write` stores them as a numpy ``.npz`` archive or, for a ``.nc`` path, as
a netCDF4 file (CF-1.8, dimensions ``atom``, ``mode``, ``T``, ``xy``, ``box``;
``units`` and ``long_name`` on every variable); :func:`read` reads either back
into the same dictionary. Units: lj (d, eps, m, tau), as every jampy file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: name -> (dimensions, units, description), in file order
VARIABLES = {
    "rattlers": (("atom",), "1", "1 for a rattler"),
    "omega2": (("mode",), "eps/(m d^2)", "eigenvalues of the dynamical matrix (rattlers removed)"),
    "c": (("atom", "T"), "tau*(1+tau^2)", "average controllability c_i(T); NaN for rattlers"),
    "vibrality": (("atom",), "m d^2/eps", "vibrality v_i; NaN for rattlers"),
    "T": (("T",), "tau", "horizon"),
    "positions": (("atom", "xy"), "d", "positions"),
    "diameters": (("atom",), "d", "diameters"),
    "box": (("box",), "d", "box lx, ly, xy"),
}


def is_netcdf(path) -> bool:
    """True when ``path`` is written as netCDF4 (a ``.nc`` name), else ``.npz``."""
    return str(path).endswith(".nc")


def write(path, data: dict, title: str = "jampy frame analysis") -> Path:
    """Write the :data:`VARIABLES` of ``data`` to ``path`` (``.nc``: netCDF4, otherwise ``.npz``).

    Parameters
    ----------
    path : path-like
    data : dict
        Every name of :data:`VARIABLES` -> array (``rattlers`` as int8).
    title : str
        The netCDF ``title`` attribute (what was analysed).

    Returns
    -------
    Path
        The file written.
    """
    from jampy.io.paths import atomic

    path = Path(path)
    arrays = {k: np.asarray(data[k]) for k in VARIABLES}
    with atomic(path) as tmp:
        if not is_netcdf(path):
            with open(tmp, "wb") as fh:  # a file object: np.savez would add .npz to a name without it
                np.savez_compressed(fh, **arrays)
        else:
            _write_netcdf(tmp, arrays, title)
    return path


def _write_netcdf(path, arrays: dict, title: str) -> None:
    import netCDF4

    sizes = {"atom": len(arrays["positions"]), "mode": len(arrays["omega2"]), "T": len(arrays["T"]), "xy": 2,
             "box": 3}
    with netCDF4.Dataset(path, "w") as nc:
        nc.Conventions = "CF-1.8"
        nc.title = title
        for dim, n in sizes.items():
            nc.createDimension(dim, n)
        for k, (dims, units, long_name) in VARIABLES.items():
            v = nc.createVariable(k, arrays[k].dtype if arrays[k].dtype != bool else "i1", dims)
            v.units, v.long_name = units, long_name
            v[:] = arrays[k]


def read(path) -> dict:
    """Read a file of :func:`write` (either format): name -> array, as written."""
    path = Path(path)
    if not is_netcdf(path):
        with np.load(path) as f:
            return {k: f[k] for k in VARIABLES}
    import netCDF4

    with netCDF4.Dataset(path) as nc:
        return {k: np.ma.filled(nc[k][:], np.nan) if nc[k].dtype.kind == "f" else np.asarray(nc[k][:])
                for k in VARIABLES}
