"""The generated reference pages: configuration keys, command line, file layouts.

Called from ``conf.py`` at every build (``builder-inited``); writes Markdown into
``docs/reference/generated/`` (git-ignored), which the reference pages include. Every table is
made from the definition the code itself uses, so the reference cannot drift from the code:

- configuration keys: :func:`jampy.config.markdown_table` (the same table as ``jampy config-doc
  --reference``), from ``jampy/schema/config.schema.yaml``;
- command line: the argparse parser of :func:`jampy.cli.build_parser`;
- file layouts: the layout tables of ``jampy.io`` (``analysis_nc.SERIES`` ...), which the writers and
  readers use;
- the league's predictors: :data:`jampy.physics.predictors.REGISTRY`;
- the report's figures: :data:`jampy.report.figures.REGISTRY` and their caption files.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

#: where the generated Markdown goes (relative to docs/)
OUT = Path(__file__).resolve().parent / "reference" / "generated"


def _cell(text) -> str:
    """One Markdown table cell: on one line, pipes escaped."""
    return " ".join(str(text).split()).replace("|", "\\|")


def _table(header, rows) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    lines += ["| " + " | ".join(_cell(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def configuration() -> str:
    """Every configuration key: key, type, default, unit, meaning."""
    from jampy import config as jconfig

    return jconfig.markdown_table(reference=True) + "\n"


def _action_row(a: argparse.Action):
    if a.option_strings:
        name = ", ".join(f"`{o}`" for o in a.option_strings)
    else:
        name = f"`{a.dest}`"
    if a.nargs == 0:
        value = "(flag)"
    else:
        meta = a.metavar or (a.dest.upper() if a.option_strings else a.dest)
        value = {None: f"`{meta}`", "?": f"`[{meta}]`", "*": f"`[{meta} ...]`", "+": f"`{meta} [...]`"}.get(
            a.nargs, f"`{meta}` x {a.nargs}")
        if a.choices:
            value += " (one of " + ", ".join(f"`{c}`" for c in a.choices) + ")"
    required = a.nargs not in ("?", "*") if not a.option_strings else a.required
    if required:
        default = "required"
    elif a.nargs == 0 or a.default is None or a.default == argparse.SUPPRESS:
        default = ""
    else:
        default = f"`{a.default}`"
    return name, value, default, (a.help or "").replace("%%", "%")


def command_line() -> str:
    """Every ``jampy`` command and option, from :func:`jampy.cli.build_parser`."""
    from jampy import cli

    p = cli.build_parser()
    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    helps = {a.dest: a.help for a in sub._choices_actions}
    out = ["`jampy --version` prints the version; `jampy --debug COMMAND ...` shows the Python traceback of an error.",
           "`jampy COMMAND --help` prints what this page shows for one command.", ""]
    groups = (("Commands for you", [n for n in cli.USER_COMMANDS if n in sub.choices]),
              ("Commands the Snakemake rules call", [n for n in sub.choices if n not in cli.USER_COMMANDS]))
    for title, names in groups:
        out.append(f"## {title}\n")
        for name in names:
            q = sub.choices[name]
            out.append(f"### `jampy {name}`\n")
            out.append(_cell(helps.get(name) or "") + "\n")
            usage = " ".join(q.format_usage().replace("usage: ", "", 1).replace(p.usage, "jampy", 1).split())
            out.append(f"```text\n{usage}\n```\n")
            rows = [_action_row(a) for a in q._actions if not isinstance(a, argparse._HelpAction)]
            if rows:
                out.append(_table(("argument", "value", "default", "meaning"), rows))
    return "\n".join(out)


def _variables(layout: dict, with_type: bool = True) -> str:
    rows = []
    for name, spec in layout.items():
        if with_type:
            typ, dims, units, desc = spec
            rows.append((f"`{name}`", typ, ", ".join(dims), units, desc))
        else:
            dims, units, desc = spec
            rows.append((f"`{name}`", ", ".join(dims), units, desc))
    header = ("variable", "type", "dimensions", "units", "meaning") if with_type else (
        "variable", "dimensions", "units", "meaning")
    return _table(header, rows)


def _module_doc(module: str) -> str:
    return f"```{{eval-rst}}\n.. automodule:: {module}\n   :no-index:\n   :no-members:\n```\n"


def file_layouts() -> str:
    """Every output file's variables and attributes, from the layout tables of ``jampy.io``."""
    from jampy.io import analysis_nc, frame, league_nc, record, shear_nc

    out = ["## `seed<S>/shear.nc`: the AQS trajectory\n", _module_doc("jampy.io.shear_nc"),
           "Per-frame record variables (dimension `frame`; from `jampy.io.shear_nc.RECORD_COLUMNS`):\n",
           _table(("variable", "units", "meaning"),
                  [(f"`{c}`", shear_nc._UNITS.get(c, ""), shear_nc.LONG_NAMES.get(c, "frame index"))
                   for c in shear_nc.RECORD_COLUMNS if c != "frame"]),
           "## `seed<S>/analysis.nc`: the per-system analysis\n", _module_doc("jampy.io.analysis_nc"),
           "Variables of every file (`analysis_nc.SERIES`):\n", _variables(analysis_nc.SERIES),
           "Variables of a system with a selected event, `status = ok` (`analysis_nc.EVENT`):\n",
           _variables(analysis_nc.EVENT),
           "Variables of a system with a selected event that format version 0 may lack (its upgrade gives every "
           "event the code \"not recorded\"; `analysis_nc.EVENT_OPTIONAL`):\n", _variables(analysis_nc.EVENT_OPTIONAL),
           "Variables of a system with a selected event analysed with `analysis.spectrum: fast` "
           "(`analysis_nc.EVENT_FAST`; codes `analysis_nc.SPECTRUM_CODES`):\n", _variables(analysis_nc.EVENT_FAST),
           "Global attributes (`analysis_nc.ATTRIBUTES`; those marked (event) only when `status = ok`):\n",
           _table(("attribute", "meaning"), [(f"`{k}`", v) for k, v in analysis_nc.ATTRIBUTES.items()]),
           "Provenance attributes: " + ", ".join(f"`{k}`" for k in analysis_nc._PROVENANCE) + ".\n",
           "## `seed<S>/league.nc`: the league-table scores of one system\n", _module_doc("jampy.io.league_nc"),
           "Variables of a system with a selected event (`league_nc.VARIABLES`):\n", _variables(league_nc.VARIABLES),
           "The window snapshots' coordinates (`league_nc.WINDOW_VARIABLES`):\n",
           _variables(league_nc.WINDOW_VARIABLES),
           "## `<dir>/seed<K>.nc`: the committed record of one system\n", _module_doc("jampy.io.record"),
           "Per-frame shear series (`record.SHEAR_SERIES`):\n",
           _table(("variable", "units"), [(f"`{k}`", u) for k, u in record.SHEAR_SERIES.items()]),
           "Packing attributes (`record.PACKING`):\n",
           _table(("attribute", "units", "meaning"), [(f"`{k}`", u, m) for k, (m, u) in record.PACKING.items()]),
           "Cost attributes (`record.COST`, seconds): " + ", ".join(f"`{k}`" for k in record.COST) + ".\n",
           "## `jampy frame` output (`.npz` or `.nc`)\n", _module_doc("jampy.io.frame"),
           _variables(frame.VARIABLES, with_type=False),
           "## Format versions\n", _module_doc("jampy.io.formats"),
           "Every format, its current version, the versions its reader reads and what each upgrade step adds "
           "(`jampy.io.formats.FORMATS`):\n", format_versions()]
    return "\n".join(out)


def predictors() -> str:
    """Every predictor of the league table, in its order: name, orientation, kind, units, meaning, where it is stored."""
    from jampy.physics import predictors as pr

    def stored(p):
        if p.kind == "spectral":
            return f"analysis.nc `{p.variable}` (dgamma, atom); window chunks `{p.chunk_key}_<frame>`"
        return "league.nc `scores`" if p.kind == "local" else "trained by the rule `league`"

    rows = [(f"`{p.name}`", "+1" if p.orientation > 0 else "-1 (negated)", p.kind, p.units, p.description, stored(p))
            for p in pr.REGISTRY]
    return _table(("predictor", "orientation", "kind", "units", "meaning", "stored"), rows)


def figures() -> str:
    """Every figure of the report, in report.md's order: name, heading, section, caption (its default text)."""
    from jampy.report import figures as jfig

    rows = [(f"`{f.name}`", f.title, jfig.SECTIONS[f.section], jfig.caption(f.name)) for f in jfig.REGISTRY]
    return _table(("figure", "report.md heading", "section", "what it shows (its caption)"), rows)


def format_versions() -> str:
    """The table of :data:`jampy.io.formats.FORMATS`: format, current version, versions read, upgrade steps."""
    from jampy.io import analysis_nc, formats, league_nc, packing, record, shear_nc, window_chunk  # noqa: F401

    def step(f):  # the step's docstring after its "Format version v -> v + 1:", RST roles as code
        text = " ".join((f.__doc__ or "").split()).split(": ", 1)[-1]
        return re.sub(r":\w+:`~?([^`]+)`", r"`\1`", text).replace("``", "`")

    rows = [(f"`{f.name}`", str(f.current), ", ".join(map(str, f.supported)),
             "; ".join(f"{v} -> {v + 1}: {step(f.upgrades[v])}" for v in sorted(f.upgrades)))
            for f in formats.FORMATS.values()]
    return _table(("format", "current", "read", "upgrade steps"), rows)


PAGES = {"configuration.md": configuration, "command_line.md": command_line, "file_layouts.md": file_layouts,
         "predictors.md": predictors, "figures.md": figures}


def write_all(out: Path = OUT) -> list[Path]:
    """Write every generated page into ``out`` (only where its text changed, so Sphinx rebuilds what changed)."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, make in PAGES.items():
        path = out / name
        text = make()
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
        written.append(path)
    return written
