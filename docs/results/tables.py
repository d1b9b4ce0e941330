"""The tables of the results page (docs/results/reproduction.md), each the output of one `jampy records` command
on the committed records, written to docs/results/_tables/NAME.txt and included in the page, and README.md's
headline table (:data:`README_TABLE`).

    python docs/results/tables.py          # rewrite every table from the records
    python docs/results/tables.py --check  # exit 1 naming each table that differs from what the command prints

tests/test_records.py checks that every committed table equals what its command prints now.
"""

from __future__ import annotations

import contextlib
import io
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TABLES_DIR = Path(__file__).resolve().parent / "_tables"

#: table file -> the arguments of `jampy` that print it (run from the repository root)
TABLES = {
    "paper.txt": ["records", "reproduction", "--format", "markdown", "--section", "paper", "--no-headings"],
    "events.txt": ["records", "reproduction", "--format", "markdown", "--section", "events", "--no-headings"],
    "systems.txt": ["records", "reproduction", "--format", "markdown", "--section", "systems", "--no-headings"],
    "analysed.txt": ["records", "reproduction", "--format", "markdown", "--section", "analysed", "--no-headings"],
    "by_flow.txt": ["records", "reproduction", "--by-flow", "--format", "markdown", "--no-headings"],
    "ftol.txt": ["records", "reproduction", "--against", "reproduction_ftol", "--format", "markdown",
                 "--no-headings"],
    "stride.txt": ["stride-study", "reproduction"],
    "affine.txt": ["records", "reproduction", "--against", "reproduction_affine", "--format", "markdown",
                   "--no-headings"],
    "claims.txt": ["claims", "reproduction", "--format", "markdown"],
    "claims_certified.txt": ["claims", "reproduction_certified", "--format", "markdown"],
    "certified.txt": ["paired", "reproduction", "reproduction_certified", "--format", "markdown"],
}


#: README.md's headline table: the arguments of `jampy` that print it; in README.md it starts at its header line
README_TABLE = ["records", "reproduction", "--format", "markdown", "--section", "brief", "--no-headings"]
README = ROOT / "README.md"


def _run(args) -> str:
    """What ``jampy ARGS`` prints (in-process, from the repository root)."""
    import os

    from jampy import cli

    buf, cwd = io.StringIO(), os.getcwd()
    os.chdir(ROOT)
    try:
        with contextlib.redirect_stdout(buf):
            rc = cli.main(args)
    finally:
        os.chdir(cwd)
    if rc not in (0, None):
        raise RuntimeError(f"jampy {' '.join(args)}: exit status {rc}")
    return buf.getvalue()


def readme_with_table(readme: str, table: str) -> str:
    """``readme`` with its headline table (from the table's header line to the first blank line) replaced by
    ``table``; ValueError when README has no such table."""
    header = table.splitlines()[0]
    lines = readme.splitlines()
    if header not in lines:
        raise ValueError(f"README.md has no table with the header {header!r}")
    i = lines.index(header)
    j = next((k for k in range(i, len(lines)) if not lines[k].strip()), len(lines))
    return "\n".join(lines[:i] + table.rstrip("\n").splitlines() + lines[j:]) + "\n"


def command(name: str) -> str:
    """The shell command of table ``name``."""
    return "jampy " + " ".join(TABLES[name])


def render(name: str) -> str:
    """What the command of table ``name`` prints now (run in-process from the repository root)."""
    return _run(TABLES[name])


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    check = "--check" in argv
    stale = []
    for name in TABLES:
        text, path = render(name), TABLES_DIR / name
        if check:
            if not path.exists() or path.read_text() != text:
                stale.append(name)
        else:
            TABLES_DIR.mkdir(exist_ok=True)
            path.write_text(text)
            print(f"{path.relative_to(ROOT)}: {command(name)}")
    text = readme_with_table(README.read_text(), _run(README_TABLE))
    if check:
        if README.read_text() != text:
            stale.append("README.md")
    else:
        README.write_text(text)
        print(f"README.md: jampy {' '.join(README_TABLE)}")
    for name in stale:
        what = "README.md's headline table" if name == "README.md" else (TABLES_DIR / name).relative_to(ROOT)
        print(f"{what} differs from what its `jampy records` command prints: run python docs/results/tables.py",
              file=sys.stderr)
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
