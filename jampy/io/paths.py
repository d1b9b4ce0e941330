"""Paths of a run: the seed a ``seed<K>`` name stands for (:func:`seed_of`), and output paths that are
safe: never an input, never silently over an existing file, checked writable before any work starts,
and written under a temporary name that is renamed at the end."""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
from pathlib import Path


def seed_of(name: str, suffix: str = "") -> int | None:
    """The seed K of a name ``seed<K><suffix>``: a system folder (``seed3``) or a file (``seed3.nc`` with
    ``suffix=".nc"``); None for any other name.

    Examples
    --------
    >>> seed_of("seed12"), seed_of("seed12.simulation.nc", ".simulation.nc"), seed_of("seedling")
    (12, 12, None)
    """
    m = re.fullmatch(r"seed([0-9]+)" + re.escape(suffix), str(name))
    return int(m.group(1)) if m else None


def seed_of_folder(path) -> int | None:
    """The seed of the system folder ``.../seed<K>/`` holding the file ``path`` (None if it is not one)."""
    return seed_of(Path(path).parent.name)


class OutputError(ValueError):
    """An output path that cannot or must not be written; the message names it and the remedy."""


def _same(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))
    except OSError:
        return False


def check_output(out, inputs=(), *, force: bool = False, option: str = "--out", directory: bool = False,
                 create: bool = True) -> Path:
    """Refuse, before any work, an output that would destroy an input or an earlier result, or cannot be written.

    Parameters
    ----------
    out : path-like
        The output file (or, with ``directory=True``, the output folder).
    inputs : iterable of path-like
        Every input of the command: ``out`` must be none of them (nor, for a folder, contain one
        that it would overwrite).
    force : bool
        Allow replacing an existing output file.
    option : str
        The option's name, for the message.
    directory : bool
        ``out`` is a folder that is created if needed.
    create : bool
        With ``directory``: False only checks that the folder (or its nearest existing parent) is
        writable, and creates nothing.

    Returns
    -------
    Path
    """
    out = Path(out)
    for p in inputs:
        if p is not None and _same(out, Path(p)):
            raise OutputError(f"{option} {out} is also an input of this command: give another output path")
    if directory:
        if out.exists() and not out.is_dir():
            raise OutputError(f"{option} {out} exists and is not a folder")
        if not create:  # check, create nothing (a dry run must leave no trace)
            anc = out
            while not anc.exists() and anc != anc.parent:
                anc = anc.parent
            if not os.access(anc, os.W_OK | os.X_OK):
                raise OutputError(f"{option} {out}: cannot write into {anc} (permission denied)")
            return out
        target = out
    else:
        if out.is_dir():
            raise OutputError(f"{option} {out} is a folder: give a file name")
        if out.exists() and not force:
            raise OutputError(f"{option} {out} exists: pass --force to replace it, or give another path")
        target = out.parent
    try:
        target.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=target, prefix=".jampy-write-test-"):
            pass
    except OSError as exc:
        raise OutputError(f"{option} {out}: cannot write into {target} ({exc.strerror or exc})") from None
    return out


def write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` whole or not at all (:func:`atomic`)."""
    path = Path(path)
    with atomic(path) as tmp:
        tmp.write_text(text)
    return path


@contextlib.contextmanager
def atomic(out):
    """Yield a temporary path next to ``out``; rename it to ``out`` only if the block succeeds.

    The temporary name keeps the suffix of ``out`` (writers that choose the format by it still do).
    """
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.stem}.", suffix=f".part{out.suffix}")
    os.close(fd)
    tmp = Path(tmp)
    # mkstemp makes the file private (0600); the result gets the mode of any new file (0666 less the umask)
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o666 & ~umask)
    try:
        yield tmp
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
