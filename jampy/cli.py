"""jampy: jammed 2D packings, AQS shear in LAMMPS, rearrangement prediction (run a subcommand with --help).

Simulation subcommands are what the Snakemake rules call; each takes the
validated configuration either as a file (``--config``) or as the JSON string
the rules pass (``--config-json``), and explicit input and output paths.

This module parses and dispatches: each group of subcommands is a module of :mod:`jampy.commands` (its
arguments, its write-rule entries, short handlers calling the modules that hold the logic), listed in
:data:`COMMAND_MODULES`; :func:`main` applies the write rule (:func:`jampy.io.outputs.enforce`) and turns every
error into one line and an exit status.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import sys
import time

from jampy import config as jconfig
from jampy.commands import analysis, configs, files, league, records, simulation
from jampy.io.outputs import CommandFiles

#: the groups of subcommands, in the order of ``jampy --help``: each module's ``add(sub)`` adds its subcommands
#: and its ``FILES`` says what each reads and writes
COMMAND_MODULES = (configs, simulation, analysis, records, league, files)


def build_parser() -> argparse.ArgumentParser:
    """The ``jampy`` command line: every subcommand, the user commands listed first in ``--help``."""
    from jampy import __version__

    p = argparse.ArgumentParser(prog="jampy", description=__doc__.splitlines()[0],
                                usage="jampy [-h] [--version] [--debug] COMMAND ...")
    p.add_argument("--version", action="version", version=f"jampy {__version__}")
    p.add_argument("--debug", action="store_true", help="show the Python traceback of an error")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMAND_MODULES:
        module.add(sub)
    _group_help(p, sub)
    return p


#: the commands a user types; the others are what the Snakemake rules call (one per rule)
USER_COMMANDS = ("validate", "estimate", "status", "records", "stride-study", "config-doc", "lammps-command", "report",
                 "export", "frame", "upgrade")

#: what every subcommand reads and writes, by the names of its arguments: the write rule
#: (:func:`jampy.io.outputs.enforce`) is applied from this table before any command runs, and
#: tests/test_write_rule.py checks that it classifies every argument of every subcommand
COMMAND_FILES = {name: entry for module in COMMAND_MODULES for name, entry in module.FILES.items()}


def subcommands(parser: argparse.ArgumentParser) -> dict:
    """name -> parser of every subcommand of ``parser`` (:func:`build_parser`): the CLI's registry."""
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def option_names(parser: argparse.ArgumentParser) -> dict:
    """dest -> the option that sets it (``"data_in" -> "--data-in"``; a positional: its name)."""
    return {a.dest: (a.option_strings[-1] if a.option_strings else a.dest) for a in parser._actions}


def _group_help(p, sub) -> None:
    """``jampy --help``: the user commands first, the commands the rules call apart."""
    helps = {a.dest: a.help for a in sub._choices_actions}
    sub.help = argparse.SUPPRESS

    def block(names):
        return "\n".join(f"  {n:<16}{helps.get(n, '')}" for n in names)

    rules = [n for n in sub.choices if n not in USER_COMMANDS]
    p.epilog = ("commands for you:\n" + block([n for n in USER_COMMANDS if n in sub.choices])
                + "\n\ncommands the Snakemake rules call (by hand too, each with explicit paths):\n" + block(rules)
                + "\n\n`jampy COMMAND --help` describes one.")
    p.formatter_class = argparse.RawDescriptionHelpFormatter


def main(argv=None):
    try:
        return _main(argv)
    except BrokenPipeError:  # `jampy ... | head`: the reader has gone; stop quietly, as cat and ls do
        return _stdout_gone()


def _stdout_gone() -> int:
    """Point stdout at /dev/null (its flush at exit would fail again) and return 141, a shell's status after
    SIGPIPE (128 + 13)."""
    import os

    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    return 141


def _main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        from jampy.io.outputs import enforce

        enforce(args, COMMAND_FILES[args.command], option_names(subcommands(parser)[args.command]))
        args.write_rule_passed = True  # its --log is then no input: a failure may be noted there
        args.func(args)
    except BrokenPipeError:
        raise
    except jconfig.ConfigError as exc:
        _note_failure(args, f"jampy: error: {' '.join(str(exc).split())}")
        if args.debug:
            raise
        print(f"jampy: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        _note_failure(args, "jampy: error: interrupted")
        print("jampy: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # LammpsError, I/O, HDF, bad files: one clear line, non-zero status
        text = _disk_full(args, exc) or _one_line(exc)
        _note_failure(args, f"jampy: error: {text}")
        if args.debug:
            raise
        print(f"jampy: error: {text}", file=sys.stderr)
        return 1
    return 0


def _disk_full(args, exc) -> str | None:
    """For an error of a full disk, the line naming what the command was writing (an error of netCDF or HDF5
    does not name the file), else None."""
    from jampy.io.outputs import written_paths

    outs = written_paths(args, COMMAND_FILES.get(getattr(args, "command", ""), CommandFiles()))
    if getattr(exc, "errno", None) != errno.ENOSPC and "No space left" not in str(exc):
        import shutil

        try:  # netCDF/HDF5 report a full disk as their own error: look at the free space where the outputs go
            if not outs or shutil.disk_usage(outs[0].parent if outs[0].parent.exists() else ".").free > DISK_FULL_BYTES:
                return None
        except OSError:
            return None
    names = ", ".join(str(p) for p in outs) or "its output"
    return (f"{names}: disk full (no space left on the device; {' '.join(str(exc).split())[:120]}): free space "
            "and rerun (a file written under a temporary name is not left behind)")


#: free bytes below which an error while writing is reported as a full disk
DISK_FULL_BYTES = 1 << 20


def _note_failure(args, line: str) -> None:
    """The error line, also appended to the command's progress log (``--log``): the job's log then ends with it,
    and ``jampy status`` reports the system as failed (not running)."""
    log = getattr(args, "log", None)
    if not log or not getattr(args, "write_rule_passed", False):
        return
    try:
        with open(log, "a") as fh:
            fh.write(f"[{time.strftime('%H:%M:%S')}] {line}\n")
    except OSError:
        pass  # the log cannot be written: stderr still has the line


def _one_line(exc) -> str:
    """An exception as one line that names the file where Python knows it (OSError), with a remedy."""
    if isinstance(exc, OSError) and getattr(exc, "filename", None):
        hint = {PermissionError: "check the permissions of the file or folder",
                IsADirectoryError: "give a file name, not a folder",
                FileNotFoundError: "check the path"}.get(type(exc), "check the file")
        return f"{exc.filename}: {exc.strerror or exc} ({hint}; --debug shows the traceback)"
    text = " ".join(str(exc).split()) or type(exc).__name__
    if isinstance(exc, (ValueError, OSError)):
        return text
    return f"{type(exc).__name__}: {text} (--debug shows the traceback)"


if __name__ == "__main__":
    sys.exit(main())
