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

:func:`jampy.io.upgrade.upgrade_file` rewrites one file in place at the current version (a copy is changed and
renamed over it), refusing if the rewrite would change any of the file's variables or attributes beyond what the
upgrade adds.

:data:`FORMATS` is the registry: format name -> :class:`Format`; the readers register their chains below.
"""

from __future__ import annotations

import math
import numbers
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
    #: run after the chain on every read (a format that holds another's content, the record holding an
    #: analysis, upgrades that part by the other format's chain here)
    then: Callable | None = None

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


def register(name: str, current: int, upgrades: dict, oldest: int = 0, then: Callable | None = None) -> Format:
    """Register format ``name`` (its current version, upgrade chain and :attr:`Format.then`) and return it."""
    FORMATS[name] = Format(name, current, dict(upgrades), oldest, then)
    return FORMATS[name]


def version_of(path, attrs: dict, fmt: Format, attribute: str = ATTRIBUTE) -> int:
    """The format version a file says it has (0 without ``format_version``, or the ``attribute`` that holds the
    version of a part of the file), refused unless ``fmt`` reads it."""
    value = attrs.get(attribute, 0)
    ok = isinstance(value, (numbers.Integral, numbers.Real, np.integer, np.floating)) and not isinstance(value, bool) \
        and math.isfinite(float(value)) and float(value) == int(value)
    supported = ", ".join(str(v) for v in fmt.supported)
    if not ok:
        raise FormatError(f"{path}: {attribute} {value!r} is not an integer; this jampy reads {fmt.name} files of "
                          f"format version {supported}")
    v = int(value)
    if v not in fmt.supported:
        newer = " (a later format than this jampy knows: update jampy to read it)" if v > fmt.current else ""
        raise FormatError(f"{path}: {fmt.name} file of format version {v}{newer}; this jampy reads format version "
                          f"{supported}")
    return v


def upgrade(fmt: Format | str, content: Content, attribute: str = ATTRIBUTE) -> Content:
    """``content`` brought from the version it says it has (its ``attribute``) to ``fmt``'s current one (in place;
    returned), by the chain of upgrade steps and then :attr:`Format.then`; its ``attribute`` is then the current
    version."""
    fmt = FORMATS[fmt] if isinstance(fmt, str) else fmt
    for v in range(version_of(content.path, content.attrs, fmt, attribute), fmt.current):
        fmt.upgrades[v](content)
    content.attrs[attribute] = fmt.current
    if fmt.then is not None:
        fmt.then(content)
    return content


def netcdf_content(nc, path) -> Content:
    """The :class:`Content` of an open netCDF dataset ``nc`` (attributes, dimensions, variable names, a reader)."""
    def read(name):
        v = nc[name]
        return np.ma.filled(v[:], np.nan) if v.dtype != str and v.dtype.kind == "f" else np.asarray(v[:])

    return Content(Path(path), {k: nc.getncattr(k) for k in nc.ncattrs()},
                   {k: len(d) for k, d in nc.dimensions.items()}, tuple(nc.variables), read=read)
