"""The write rule of every jampy command: what it writes is never what it reads, never an earlier result
without ``--force``, and always written whole.

Each subcommand declares the files it reads and writes by the names (``dest``) of its arguments
(:class:`CommandFiles`; the table is ``jampy.cli.COMMAND_FILES``). Before the command starts,
:func:`enforce` applies one rule to all of them:

- every output path (a file, a folder's files, a log) is compared with every input path of the command,
  the configuration included, after resolving links (:func:`same_file`: equal resolved paths, or the same
  inode), and refused if equal; two outputs may not be one file either;
- an existing output file, or a folder that already holds the files the command writes into it, is
  refused unless ``--force``; logs (appended or rewritten by design) may exist;
- the nearest existing folder of each output must be writable.

The writers themselves write under a temporary name in the output's folder and rename it into place
at the end (:func:`jampy.io.paths.atomic`), so an interrupted command leaves either the old file or
the new one.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from jampy.io.paths import OutputError


@dataclass(frozen=True)
class CommandFiles:
    """The files one command reads and writes, named by the ``dest`` of its arguments.

    Attributes
    ----------
    inputs : tuple of str
        Arguments naming files or folders read (a value may be one path or a list of paths).
    outputs : tuple of str
        Arguments naming files written: refused if equal to an input, and if they exist, unless ``--force``.
    folders : mapping of str to tuple of str
        Arguments naming folders written into -> the names (glob patterns, formatted with the arguments,
        e.g. ``"seed{seed}/jammed.data"``) of the files the command writes there: refused if the folder is an
        input or holds an input of such a name, and if it holds such files already, unless ``--force``.
    logs : tuple of str
        Logs (appended, or rewritten by each run): refused if equal to an input; may exist.
    edits : tuple of str
        Files changed in place by design (``records --update``, ``flow-check``): inputs that no output may
        equal.
    other : tuple of str
        Every other argument (numbers, names, flags, ``--config-json``): no file.
    implicit_inputs : callable, optional
        ``implicit_inputs(args) -> paths``: files read that no argument names (``./config.yaml`` under
        ``validate``, the members of a packing under ``pack``).
    folder_if : callable, optional
        ``folder_if(args, dest) -> bool``: for an argument in both ``outputs`` and ``folders``, whether this
        call writes a folder (``export --out DIR``) or a file (``export --out FILE.extxyz``).
    """

    inputs: tuple = ()
    outputs: tuple = ()
    folders: Mapping[str, tuple] = field(default_factory=dict)
    logs: tuple = ()
    edits: tuple = ()
    other: tuple = ()
    implicit_inputs: Callable | None = None
    folder_if: Callable | None = None

    def dests(self) -> set:
        """Every argument this declaration classifies."""
        return {*self.inputs, *self.outputs, *self.folders, *self.logs, *self.edits, *self.other}

    def writes(self) -> bool:
        """Whether the command writes a file that an earlier run may have written (outputs or folders)."""
        return bool(self.outputs or self.folders)


def same_file(a, b) -> bool:
    """Whether paths ``a`` and ``b`` name one file: equal once resolved (links followed, ``..`` removed), or
    the same inode (a hard link)."""
    a, b = Path(a), Path(b)
    try:
        if a.resolve() == b.resolve():
            return True
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _paths(args, dest) -> list[Path]:
    value = getattr(args, dest, None)
    if value is None or value is False:
        return []
    if isinstance(value, (list, tuple)):
        return [Path(v) for v in value if v is not None]
    return [Path(value)]


def _writable(path: Path, option: str) -> None:
    """Refuse an output whose nearest existing folder cannot be written into (nothing is created)."""
    anc = path.parent if not path.is_dir() else path
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise OutputError(f"{option} {path}: {anc} is a file, not a folder")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {path}: cannot write into {anc} (permission denied)")


def _would_write(folder: Path, pattern: str, path: Path) -> bool:
    """Whether writing the files ``pattern`` (a glob relative to ``folder``) may replace ``path``."""
    from fnmatch import fnmatch

    where = folder / pattern
    return same_file(path.parent, where.parent) and fnmatch(path.name, where.name)


def enforce(args, files: CommandFiles, names: Mapping[str, str] | None = None) -> None:
    """Apply the write rule (module docstring) to one command's parsed arguments ``args``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments (``args.force``: replace existing outputs).
    files : CommandFiles
        What the command reads and writes.
    names : mapping, optional
        ``dest -> option`` (``"data_in" -> "--data-in"``) for the messages.

    Raises
    ------
    OutputError
        One line naming the option, the path and what to do.
    """
    names = dict(names or {})

    def opt(dest):
        return names.get(dest, "--" + dest.replace("_", "-"))

    force = bool(getattr(args, "force", False))
    remedy = ("pass --force to replace it, or give another path" if hasattr(args, "force") else
              "this command never replaces it: move it aside, or give another path")
    inputs = [(opt(d), p) for d in (*files.inputs, *files.edits) for p in _paths(args, d)]
    if files.implicit_inputs is not None:
        inputs += [("(read)", Path(p)) for p in files.implicit_inputs(args) if p is not None]
    folders = {d: pats for d, pats in files.folders.items()
               if d not in files.outputs or files.folder_if is None or files.folder_if(args, d)}
    file_outs = [(d, p) for d in files.outputs if d not in folders for p in _paths(args, d)]
    logs = [(d, p) for d in files.logs for p in _paths(args, d)]
    written = []  # (option, path) of every file this call may write
    for d, p in file_outs + logs:
        for o, q in inputs:
            if same_file(p, q):
                raise OutputError(f"{opt(d)} {p} is also an input of this command ({o} {q}): give another "
                                  "output path")
        for o, q in written:
            if same_file(p, q):
                raise OutputError(f"{opt(d)} {p} and {o} {q} are one file: give each output its own path")
        written.append((opt(d), p))
    for d, p in file_outs:
        if p.is_dir():
            raise OutputError(f"{opt(d)} {p} is a folder: give a file name")
        if (p.exists() or p.is_symlink()) and not force:
            raise OutputError(f"{opt(d)} {p} exists: {remedy}")
        _writable(p, opt(d))
    for d, p in logs:
        if p.is_dir():
            raise OutputError(f"{opt(d)} {p} is a folder: give a file name")
        _writable(p, opt(d))
    for d, pats in folders.items():
        for p in _paths(args, d):
            names_here = [pat.format(**vars(args)) for pat in pats]
            for o, q in inputs:
                if same_file(p, q) or any(_would_write(p, n, q) for n in names_here):
                    raise OutputError(f"{opt(d)} {p} is also an input of this command ({o} {q}): give another "
                                      "output folder")
            if p.exists() and not p.is_dir():
                raise OutputError(f"{opt(d)} {p} exists and is not a folder")
            old = _matches(p, names_here)
            if old and not force:
                more = f" and {len(old) - 1} more" if len(old) > 1 else ""
                raise OutputError(f"{opt(d)} {p} holds {old[0].relative_to(p)}{more} of an earlier run: "
                                  + remedy.replace("replace it", "replace them").replace("another path",
                                                                                         "another folder"))
            _writable(p / "x", opt(d))


def _matches(folder: Path, patterns: Iterable[str]) -> list[Path]:
    if not folder.is_dir():
        return []
    out = []
    for pat in patterns:
        out += sorted(q for q in folder.glob(pat) if q.is_file() or q.is_symlink())
    return out


def written_paths(args, files: CommandFiles) -> list[Path]:
    """The output files and folders this call of the command writes (logs left out), for messages."""
    return list(dict.fromkeys(p for d in (*files.outputs, *files.folders) for p in _paths(args, d)))
