"""One file rewritten in place at its format's current version (:mod:`jampy.io.formats`).

:func:`upgrade_file` copies the file, adds to the copy what its format's upgrade adds (the attributes and variables
its version lacks), compares the copy with the original (every variable and attribute of the original unchanged,
nothing new but what the upgrade adds) and renames it over the file; :func:`format_of` tells which format a netCDF
file jampy wrote is. Importing this module registers every format (it imports every reader).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import netCDF4
import numpy as np

from jampy.io import analysis_nc, league_nc, packing, record, shear_nc  # noqa: F401  (each registers its format)
from jampy.io.formats import ATTRIBUTE, FORMATS, Content, netcdf_content, upgrade


class UpgradeError(ValueError):
    """An in-place upgrade that cannot be done or would change the file beyond the upgrade; names the file."""


def format_of(path) -> str:
    """The format of a netCDF file jampy wrote, by its ``program`` attribute and layout: ``record``, ``analysis``,
    ``league`` or ``shear`` (``minima.nc`` is a ``shear`` file with the certificates)."""
    try:
        nc = netCDF4.Dataset(path)
    except OSError as exc:
        raise UpgradeError(f"{path}: not a readable netCDF file ({' '.join(str(exc).split())})") from None
    with nc:
        program = getattr(nc, "program", None)
        variables = set(nc.variables)
        title = str(getattr(nc, "title", ""))
    if program == "jampy record":
        return "record"
    if program == "jampy analysis":
        return "analysis"
    if program == "jampy" and "coordinates" in variables:
        return "shear"
    if title.startswith("jampy league-table scores"):
        return "league"
    raise UpgradeError(f"{path}: not a netCDF file jampy writes (program {program!r})")


def upgrade_file(path) -> bool:
    """Rewrite the file ``path`` in place at its format's current version; False where it is at it already.

    A packing archive (``*.packing.tar.gz``) is rewritten by :func:`jampy.io.packing.upgrade_archive`; any other
    file must be a netCDF file jampy writes (:func:`format_of`).

    The file is copied, the upgrade's attributes and variables are added to the copy, and the copy is renamed over
    the file (``os.replace``: the file is whole, old or new, at every moment). Before the rename the copy is read
    back and compared with the original: every variable (values, type, dimensions, attributes) and every global
    attribute of the original must be in it unchanged, and what is new must be exactly what the upgrade adds;
    otherwise :class:`UpgradeError` and the file is left as it was.
    """
    path = Path(path)
    if path.name.endswith(".tar.gz"):
        return packing.upgrade_archive(path)
    fmt = FORMATS[format_of(path)]
    with netCDF4.Dataset(path) as nc:
        content = netcdf_content(nc, path)
        before = dict(content.attrs)
        upgrade(fmt, content)
        if not content.added and not [k for k in content.attrs if k not in before or _differs(before[k],
                                                                                              content.attrs[k])]:
            return False
        snapshot = _snapshot(nc)
    tmp = path.with_name(path.name + ".upgrade.part")
    try:
        shutil.copyfile(path, tmp)
        with netCDF4.Dataset(tmp, "a") as nc:
            for k, v in content.attrs.items():
                if k not in before or _differs(before[k], v):
                    setattr(nc, k, int(v) if isinstance(v, (bool, np.bool_)) else v)
            for name, var in content.added.items():
                out = nc.createVariable(name, var.dtype, var.dims, zlib=True, complevel=4, shuffle=True)
                out.units, out.long_name = var.units, var.long_name
                out[:] = var.values
        with netCDF4.Dataset(tmp) as nc:
            after = _snapshot(nc)
        _check_upgrade(path, snapshot, after, before, content)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return True


def _differs(a, b) -> bool:
    if isinstance(a, str) or isinstance(b, str):
        return str(a) != str(b) or type(a) is not type(b)
    return not np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)


def _snapshot(nc) -> dict:
    """Every global attribute and every variable (values, type, dimensions, attributes) of an open dataset."""
    out = {"@" + k: nc.getncattr(k) for k in nc.ncattrs()}
    for name, v in nc.variables.items():
        v.set_auto_mask(False)
        out[name] = (str(v.dtype), v.dimensions, {k: v.getncattr(k) for k in v.ncattrs()}, np.asarray(v[:]))
    return out


def _check_upgrade(path, before: dict, after: dict, attrs_before: dict, content: Content) -> None:
    """Refuse an upgraded copy ``after`` that changed anything of ``before`` or added more than ``content``'s
    upgrade (its new attributes and :attr:`Content.added` variables)."""
    for key, old in before.items():
        if key not in after:
            raise UpgradeError(f"{path}: the upgrade would remove {key!r}; the file is left as it was")
        new = after[key]
        if key.startswith("@"):
            same = not _differs(old, new) or (key[1:] in content.attrs and not _differs(content.attrs[key[1:]], new)
                                              and key[1:].endswith(ATTRIBUTE))
        else:
            same = old[:3] == new[:3] and _same_values(old[3], new[3])
        if not same:
            raise UpgradeError(f"{path}: the upgrade would change {key.lstrip('@')!r}; the file is left as it was")
    allowed = {"@" + k for k in content.attrs if k not in attrs_before} | set(content.added)
    extra = sorted(set(after) - set(before) - allowed)
    if extra:
        raise UpgradeError(f"{path}: the upgrade would add {extra[0].lstrip('@')!r}, which it does not define; the "
                           "file is left as it was")


def _same_values(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype.kind == "f" and b.dtype.kind == "f":
        return a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
    return a.shape == b.shape and np.array_equal(a, b)
