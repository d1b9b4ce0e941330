"""The version of every file format jampy writes, and the one path that brings an older file to the current one.

Every file jampy writes carries an integer global attribute ``format_version`` (a netCDF global attribute; a key
of ``identity.json`` in a packing archive; an entry of a window chunk) next to ``jampy_version``: the version of
its *format*, which changes only when the layout does (a variable or attribute added, renamed or given another
meaning), not with every release. A file without one is version 0: the layouts written before files carried a
version, which differ among themselves only by what they lack.

Each format is a :class:`Format`: its :attr:`~Format.current` version and its chain of upgrade steps
``upgrades[v]`` (from version ``v`` to ``v + 1``), each a small function of the file's :class:`Content` that adds
what version ``v + 1`` has and ``v`` lacks (an attribute at the value that stands for it, a variable computed
from the file's own content). The format's one reader (:mod:`jampy.io.shear_nc`, :mod:`~jampy.io.analysis_nc`,
:mod:`~jampy.io.record`, :mod:`~jampy.io.league_nc`, :mod:`~jampy.io.window_chunk`, :mod:`~jampy.io.packing`)
calls :func:`upgrade` on what it read, so that every module past the reader sees the current layout only and no
module outside :mod:`jampy.io` asks how old a file is. A version newer than the current one, or not an integer,
is refused (:class:`FormatError`, one line naming the file, its version and the versions this jampy reads).

:func:`upgrade_file` rewrites one netCDF file in place at the current version (a copy is changed and renamed over
it), refusing if the rewrite would change any of the file's variables or attributes beyond what the upgrade adds.

:data:`FORMATS` is the registry: format name -> :class:`Format`; the readers register their chains below.
"""

from __future__ import annotations

import math
import numbers
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

#: the global attribute (or identity key) that holds a file's format version
ATTRIBUTE = "format_version"


class FormatError(ValueError):
    """A file of a format version this jampy cannot read (newer, or not an integer); one line naming the file,
    its version and the supported ones."""


@dataclass
class Variable:
    """A variable an upgrade step adds: its values, netCDF type, dimensions (existing ones of the file),
    units and description."""

    values: np.ndarray
    dtype: str
    dims: tuple
    units: str = "1"
    long_name: str = ""


@dataclass
class Content:
    """What an upgrade step sees and changes: the file's global attributes, its dimensions (name -> length),
    the names of its variables, and the variables the upgrade adds (name -> :class:`Variable`)."""

    path: Path
    attrs: dict
    dims: dict = field(default_factory=dict)
    variables: tuple = ()
    added: dict = field(default_factory=dict)
    #: reads a variable of the file (name -> array, float NaN-filled), for a step that computes from the content
    read: Callable | None = None

    def has(self, name: str) -> bool:
        """Whether the content (the file or the upgrade so far) has variable ``name``."""
        return name in self.variables or name in self.added

    def add(self, name: str, values, dtype: str, dims: tuple, units: str = "1", long_name: str = "") -> None:
        """Add variable ``name`` (an upgrade step's result)."""
        self.added[name] = Variable(np.asarray(values), dtype, tuple(dims), units, long_name)

    def default(self, name: str, value) -> None:
        """Set global attribute ``name`` to ``value`` where the content lacks it."""
        if name not in self.attrs:
            self.attrs[name] = value


@dataclass(frozen=True)
class Format:
    """One file format: its name (what the refusal calls it), current version and upgrade chain
    (``upgrades[v]``: version ``v`` -> ``v + 1``, for every ``v`` in ``oldest .. current - 1``)."""

    name: str
    current: int
    upgrades: dict
    oldest: int = 0

    def __post_init__(self):
        missing = [v for v in range(self.oldest, self.current) if v not in self.upgrades]
        if missing:
            raise ValueError(f"format {self.name}: no upgrade step from version {missing[0]}")

    @property
    def supported(self) -> tuple[int, ...]:
        """The versions this jampy reads."""
        return tuple(range(self.oldest, self.current + 1))


#: format name -> :class:`Format`, filled by :func:`register` (each reader module registers its own)
FORMATS: dict[str, Format] = {}


def register(name: str, current: int, upgrades: dict, oldest: int = 0) -> Format:
    """Register format ``name`` (its current version and upgrade chain) and return it."""
    FORMATS[name] = Format(name, current, dict(upgrades), oldest)
    return FORMATS[name]


def version_of(path, attrs: dict, fmt: Format) -> int:
    """The format version a file says it has (0 without ``format_version``), refused unless ``fmt`` reads it."""
    value = attrs.get(ATTRIBUTE, 0)
    ok = isinstance(value, (numbers.Integral, numbers.Real, np.integer, np.floating)) and not isinstance(value, bool) \
        and math.isfinite(float(value)) and float(value) == int(value)
    supported = ", ".join(str(v) for v in fmt.supported)
    if not ok:
        raise FormatError(f"{path}: {ATTRIBUTE} {value!r} is not an integer; this jampy reads {fmt.name} files of "
                          f"format version {supported}")
    v = int(value)
    if v not in fmt.supported:
        newer = " (a later format than this jampy knows: update jampy to read it)" if v > fmt.current else ""
        raise FormatError(f"{path}: {fmt.name} file of format version {v}{newer}; this jampy reads format version "
                          f"{supported}")
    return v


def upgrade(fmt: Format | str, content: Content) -> Content:
    """``content`` brought from the version it says it has to ``fmt``'s current one (in place; returned), by the
    chain of upgrade steps; its ``format_version`` is then the current one."""
    fmt = FORMATS[fmt] if isinstance(fmt, str) else fmt
    for v in range(version_of(content.path, content.attrs, fmt), fmt.current):
        fmt.upgrades[v](content)
    content.attrs[ATTRIBUTE] = fmt.current
    return content


def netcdf_content(nc, path) -> Content:
    """The :class:`Content` of an open netCDF dataset ``nc`` (attributes, dimensions, variable names, a reader)."""
    def read(name):
        v = nc[name]
        return np.ma.filled(v[:], np.nan) if v.dtype != str and v.dtype.kind == "f" else np.asarray(v[:])

    return Content(Path(path), {k: nc.getncattr(k) for k in nc.ncattrs()},
                   {k: len(d) for k, d in nc.dimensions.items()}, tuple(nc.variables), read=read)


class UpgradeError(ValueError):
    """An in-place upgrade that cannot be done or would change the file beyond the upgrade; names the file."""


def format_of(path) -> str:
    """The format of a netCDF file jampy wrote, by its ``program`` attribute and layout: ``record``, ``analysis``,
    ``league`` or ``shear`` (``minima.nc`` is a ``shear`` file with the certificates)."""
    import netCDF4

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
    import netCDF4

    path = Path(path)
    if path.name.endswith(".tar.gz"):
        from jampy.io import packing

        return packing.upgrade_archive(path)
    fmt = FORMATS[_reader_format(format_of(path))]
    with netCDF4.Dataset(path) as nc:
        content = netcdf_content(nc, path)
        before = dict(content.attrs)
        if version_of(path, before, fmt) == fmt.current:
            return False
        upgrade(fmt, content)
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


def _reader_format(name: str) -> str:
    # importing the reader module registers its format
    import importlib

    importlib.import_module({"record": "jampy.io.record", "analysis": "jampy.io.analysis_nc",
                             "league": "jampy.io.league_nc", "shear": "jampy.io.shear_nc"}[name])
    return name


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
            same = not _differs(old, new) or (key == "@" + ATTRIBUTE)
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
