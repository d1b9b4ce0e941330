"""The ``jampy`` subcommands, one module per group: each declares its subcommands' arguments (with their help),
the files each reads and writes (its :class:`jampy.io.outputs.CommandFiles` entry of the write rule, in the
module's ``FILES``) and a short handler calling into the module that holds the command's logic
(:mod:`jampy.pipeline`, :mod:`jampy.report`, :mod:`jampy.simulate`). :mod:`jampy.cli` holds the registry of
these modules (:data:`jampy.cli.COMMAND_MODULES`), parses and dispatches.

This module holds what the groups share: :func:`command` (a subcommand with the common arguments),
:func:`add_cfg` and :func:`load_cfg` (the configuration as a file or as the JSON the rules pass).
"""

from __future__ import annotations

import json

from jampy import config as jconfig

#: help of ``--nc`` (the shear.nc of one system)
NC_HELP = "shear.nc of one system"
#: help of ``--log`` (the progress log)
LOG_HELP = "progress log, appended (default: stderr)"


def load_cfg(args) -> dict:
    """The validated configuration of ``--config-json`` (what the rules pass) or ``--config FILE``."""
    if getattr(args, "config_json", None):
        return jconfig.validate(json.loads(args.config_json))
    if getattr(args, "config", None):
        return jconfig.load(args.config)
    raise SystemExit("jampy: give --config FILE or --config-json JSON")


def add_cfg(p) -> None:
    """``--config FILE`` or ``--config-json JSON`` on parser ``p`` (one of them required)."""
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--config", help="YAML configuration file")
    g.add_argument("--config-json", help="configuration as a JSON string (what the Snakemake rules pass)")


def command(sub, name, func, help, *, cfg=False, nc=False, out=None, log=False, force=False, parents=()):
    """Add subcommand ``name`` running ``func`` with the arguments most commands share.

    Parameters
    ----------
    sub : argparse subparsers action
    name, func, help
        The command, the handler it runs (given the parsed arguments), its one-line help.
    cfg : bool
        ``--config FILE`` or ``--config-json JSON`` (one of them required).
    nc : bool
        ``--nc``: the shear.nc of one system (required).
    out : str, optional
        Help of a required ``--out`` (the file written).
    log : bool
        ``--log``: the progress log, appended.
    force : bool
        ``--force``: replace an existing output file.
    parents : sequence of argparse.ArgumentParser

    Returns
    -------
    argparse.ArgumentParser
        The command's parser, for its own arguments.
    """
    q = sub.add_parser(name, help=help, parents=list(parents), prog=f"jampy {name}")
    if cfg:
        add_cfg(q)
    if nc:
        q.add_argument("--nc", required=True, help=NC_HELP)
    if out:
        q.add_argument("--out", required=True, help=out)
    if log:
        q.add_argument("--log", help=LOG_HELP)
    if force:
        q.add_argument("--force", action="store_true", help="replace an existing output file")
    q.set_defaults(func=func)
    return q
