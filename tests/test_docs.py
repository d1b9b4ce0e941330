"""The documentation: the site builds warning-free, the tutorial runs as written, one version everywhere.

The tutorial's code blocks are read from its pages (docs/tutorial/*.md) and run, so that a page cannot
drift from what jampy does. A block is marked by the comment on the line before its fence:

- ``<!-- tutorial: run -->``: bash blocks run as one script, python blocks are executed (the blocks of
  one page in one namespace), all in the tiny run's scratch directory, next to ``results/tiny``;
- ``<!-- tutorial: dry-run -->``: a command that takes longer than the test suite may (the default
  ensemble): its ``snakemake`` lines run with ``-n`` (Snakemake's dry run: the configuration is
  validated and every job planned);
- ``<!-- tutorial: installed -->``: the install command, which is how the test environment itself was
  made (``.ci/run`` runs it, checked below).

Every fenced block of the tutorial carries one of these marks (checked below), so none is left untested.
The ``snakemake`` lines of run blocks get ``--notemp``: the tiny run's temporary files (``shear.dump``)
are read by other tests.
"""

from __future__ import annotations

import importlib.metadata
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from _docs import generator
from _tiny import ROOT, WORK

TUTORIAL = sorted((ROOT / "docs/tutorial").glob("*.md"))
#: a fenced block and the mark on the line before it (None when unmarked)
_FENCE = re.compile(r"(?:<!-- tutorial: ([\w-]+) -->\n)?```(\w*)\n(.*?)```", re.S)
MARKS = ("run", "dry-run", "installed")
#: what the tutorial links to from its files and folders, placed next to results/ in the scratch directory
REPOSITORY_ENTRIES = ("Snakefile", "rules", "config.yaml", "config", "tests", "lammps_inputs", "profiles", "envs")


def blocks(page: Path) -> list[tuple[str | None, str, str]]:
    """``(mark, language, code)`` of every fenced code block of a Markdown page, in page order."""
    return [(m.group(1), m.group(2), m.group(3)) for m in _FENCE.finditer(page.read_text())]


def test_every_tutorial_block_is_marked():
    assert TUTORIAL, "docs/tutorial has no pages"
    for page in TUTORIAL:
        for mark, lang, code in blocks(page):
            assert mark in MARKS, f"{page.relative_to(ROOT)}: a {lang or 'plain'} block is not marked " \
                                  f"<!-- tutorial: run|dry-run|installed -->: {code.splitlines()[0]!r}"
            assert lang in ("bash", "python"), f"{page.relative_to(ROOT)}: a marked block in {lang!r}"


def test_the_install_command_is_what_ci_runs():
    ci = (ROOT / ".ci/run").read_text()
    for page in TUTORIAL:
        for mark, _, code in blocks(page):
            if mark == "installed":
                assert code.strip().split("pip install")[0] in ci, f"{page.name}: {code.strip()!r} is not CI's"


def _scratch() -> Path:
    """The tiny run's scratch directory, with the repository's files the tutorial names linked into it."""
    for name in REPOSITORY_ENTRIES:
        link = WORK / name
        if not link.exists():
            link.symlink_to(ROOT / name)
    return WORK


def _bash(code: str, mark: str) -> str:
    extra = "-n" if mark == "dry-run" else "--notemp"
    return re.sub(r"^(snakemake .*)$", rf"\1 {extra}", code, flags=re.M)


@pytest.mark.parametrize("page", TUTORIAL, ids=lambda p: p.stem)
def test_tutorial_runs_as_written(page, tiny_run):
    cwd = _scratch()
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    namespace: dict = {}
    here = os.getcwd()
    try:
        for k, (mark, lang, code) in enumerate(blocks(page)):
            if mark not in ("run", "dry-run"):
                continue
            if lang == "bash":
                r = subprocess.run(["bash", "-euo", "pipefail", "-c", _bash(code, mark)], cwd=cwd, env=env,
                                   capture_output=True, text=True)
                assert r.returncode == 0, f"{page.name} block {k}:\n{code}\n{r.stdout[-2000:]}\n{r.stderr[-3000:]}"
            else:
                os.chdir(cwd)
                exec(compile(code, f"{page.name} block {k}", "exec"), namespace)
    finally:
        os.chdir(here)


@pytest.mark.slow
def test_docs_build_without_warnings(tmp_path):
    """``python -m sphinx -W`` (warnings, broken cross-references included, are errors) into a scratch folder."""
    pytest.importorskip("sphinx", reason="the docs build needs the [docs] extra: pip install -e '.[docs]'")
    r = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", "-d",
                        str(tmp_path / "doctrees"), str(ROOT / "docs"), str(tmp_path / "html")],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-5000:]
    for page in ("index", "tutorial/first_run", "reference/configuration", "reference/command_line",
                 "reference/file_layouts", "reference/api", "changelog"):
        assert (tmp_path / "html" / f"{page}.html").stat().st_size > 5_000, page


def _first_cells(table: str) -> list[str]:
    """The first cell of every body row of a generated Markdown table."""
    return [line.split(" | ")[0].removeprefix("| ") for line in table.splitlines()[2:]]


def test_generated_registries_list_every_entry_in_order(monkeypatch):
    """The predictor and figure tables of docs/reference/outputs.md are generated from the registries: one row per
    entry, in the registry's order, also for an entry a test adds; outputs.md includes both pages."""
    import dataclasses

    from jampy.physics import predictors as pr
    from jampy.report import figures

    gen = generator()
    assert _first_cells(gen.predictors()) == [f"`{p.name}`" for p in pr.REGISTRY]
    assert _first_cells(gen.figures()) == [f"`{f.name}`" for f in figures.REGISTRY]
    toy = pr.Predictor("toy", -1, "a toy predictor", "1", "local", lambda frame: None)
    monkeypatch.setattr(pr, "REGISTRY", (*pr.REGISTRY, toy))
    assert "| `toy` | -1 (negated) | local | 1 | a toy predictor |" in gen.predictors()
    shown = dataclasses.replace(figures.REGISTRY[0], title="Figure 1 again")
    monkeypatch.setattr(figures, "REGISTRY", (*figures.REGISTRY, shown))
    assert _first_cells(gen.figures())[-1] == "`fig1`" and "| Figure 1 again |" in gen.figures()
    doc = (ROOT / "docs/reference/outputs.md").read_text()
    for page in ("predictors", "figures"):
        assert f"```{{include}} generated/{page}.md\n```" in doc, page
        assert page + ".md" in gen.PAGES


def _contributing_block(name: str) -> str:
    """The Python block after ``<!-- contributing: NAME -->`` in CONTRIBUTING.md, dedented."""
    import textwrap

    text = (ROOT / "CONTRIBUTING.md").read_text()
    m = re.search(rf"<!-- contributing: {name} -->\n[ ]*```python\n(.*?)\n[ ]*```", text, re.S)
    assert m, f"CONTRIBUTING.md has no block {name!r}"
    return textwrap.dedent(m.group(1))


def test_contributing_predictor_example_runs(monkeypatch):
    """CONTRIBUTING.md's worked example as it stands there: its module, its registry line added after free_area
    (nothing else edited), and its brute-force test, which passes."""
    import types
    import warnings

    import test_league

    from jampy.physics import predictors as pr

    overlap = types.ModuleType("overlap")
    exec(_contributing_block("predictor module"), overlap.__dict__)
    entry = eval(_contributing_block("predictor entry").strip().rstrip(","), {"Predictor": pr.Predictor,
                                                                              "overlap": overlap})
    at = pr.names().index("free_area") + 1
    monkeypatch.setattr(pr, "REGISTRY", (*pr.REGISTRY[:at], entry, *pr.REGISTRY[at:]))
    assert pr.names(pr.per_system())[-1] == "mean_overlap" and entry.orientation == -1
    ns = {**vars(test_league), "warnings": warnings}
    exec(_contributing_block("predictor test"), ns)
    ns["test_mean_overlap_brute_force"]()


def test_generated_reference_covers_schema_parser_and_layouts():
    """Every key, command and analysis.nc variable is in the generated pages (docs/_generate.py)."""
    gen = generator()
    from jampy import cli
    from jampy import config as jconfig
    from jampy.io import analysis_nc

    conf = gen.configuration()
    for row in jconfig.key_rows():
        assert f"| `{row['key']}` |" in conf
    assert conf.count("\n| `") == len(jconfig.key_rows())
    commands = gen.command_line()
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, q in sub.choices.items():
        assert f"### `jampy {name}`" in commands
        for a in q._actions:
            for opt in a.option_strings:
                assert opt in ("-h", "--help") or f"`{opt}`" in commands, f"jampy {name} {opt}"
    layouts = gen.file_layouts()
    for name in (*analysis_nc.SERIES, *analysis_nc.EVENT, *analysis_nc.EVENT_OPTIONAL, *analysis_nc.ATTRIBUTES):
        assert f"`{name}`" in layouts, name


def test_every_number_key_has_a_unit():
    from jampy import config as jconfig

    missing = [r["key"] for r in jconfig.key_rows() if r["type"].startswith("number") and not r["unit"]]
    assert not missing, f"config.schema.yaml: number keys without x-unit: {missing}"


def test_one_version_everywhere():
    """jampy --version, the package metadata, CITATION.cff and CHANGELOG.md's latest release agree."""
    import jampy

    out = subprocess.run([Path(sys.executable).parent / "jampy", "--version"], capture_output=True, text=True)
    version = jampy.__version__
    assert re.fullmatch(r"\d+\.\d+\.\d+", version)
    assert importlib.metadata.version("jampy") == version, "reinstall: pip install -e ."
    assert yaml.safe_load((ROOT / "CITATION.cff").read_text())["version"] == version
    releases = re.findall(r"^## \[(\d+\.\d+\.\d+)\]", (ROOT / "CHANGELOG.md").read_text(), re.M)
    assert releases and releases[0] == version, f"CHANGELOG.md's latest release {releases[:1]} is not {version}"
    assert "## [Unreleased]" in (ROOT / "CHANGELOG.md").read_text()
    assert out.stdout.strip() == f"jampy {version}", out.stderr


def test_files_record_the_version(tiny_run):
    """The provenance attribute jampy_version of the files the run wrote is the package's version."""
    import netCDF4
    from _tiny import TINY

    import jampy

    with netCDF4.Dataset(TINY / "seed1/analysis.nc") as nc:
        assert nc.jampy_version == jampy.__version__
    with netCDF4.Dataset(TINY / "seed1/shear.nc") as nc:
        assert nc.programVersion == jampy.__version__
