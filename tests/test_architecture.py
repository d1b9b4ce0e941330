"""The package's shape: imports only go down the pipeline, scripts ship in the wheel, outputs unchanged.

Layers (``jampy/__init__.py``): config, geometry < physics < io, simulate < pipeline
< report < commands < cli. A module may import from a lower layer or from its own subpackage;
nothing imports upward and there is no import cycle, including imports inside
functions (which would otherwise hide a cycle). The root package is the facade: it holds
the version and re-exports ``load_ensemble`` lazily (``__getattr__``).
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from _fingerprint import compare, fingerprint
from _tiny import ROOT, TINY

PKG = ROOT / "jampy"
LAYER = {"config": 0, "vocabulary": 0, "log": 0, "geometry": 0, "physics": 1, "io": 2, "simulate": 2, "pipeline": 3, "report": 4, "commands": 5, "cli": 6}


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def import_graph() -> dict[str, set[str]]:
    """jampy module -> the jampy modules it imports (anywhere in the file)."""
    mods = {_module_name(p): p for p in PKG.rglob("*.py")}
    graph = {}
    for name, path in mods.items():
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                deps |= {a.name for a in node.names if a.name.startswith("jampy")}
            elif isinstance(node, ast.ImportFrom):
                assert node.level == 0, f"{path}: relative import (use absolute jampy.* imports)"
                if node.module and node.module.startswith("jampy"):
                    for a in node.names:  # `from jampy.physics import modes` imports the module jampy.physics.modes
                        full = f"{node.module}.{a.name}"
                        deps.add(full if full in mods else node.module)
        graph[name] = {d for d in deps if d != name}
    return graph


def _stage(mod: str) -> str | None:
    parts = mod.split(".")
    return parts[1] if len(parts) > 1 else None  # None: the root package (version only)


def test_every_module_has_a_layer():
    for mod in import_graph():
        st = _stage(mod)
        assert st is None or st in LAYER, f"{mod}: not in a known layer {sorted(LAYER)}"


def test_imports_only_go_down():
    bad = []
    for mod, deps in import_graph().items():
        for d in deps:
            a, b = _stage(mod), _stage(d)
            if b is None or a == b or a is None:  # the root package: version and the lazy facade (load_ensemble)
                continue
            if LAYER[b] >= LAYER[a]:
                bad.append(f"{mod} imports {d} ({b} is not below {a})")
    assert not bad, "\n".join(bad)


def test_no_import_cycles():
    graph = import_graph()
    graph["jampy"] = set()  # the root's only imports are inside __getattr__ (lazy): they run after every module
    state, stack = {}, []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for d in graph.get(m, ()):
            if state.get(d) == 1:
                raise AssertionError("import cycle: " + " -> ".join([*stack[stack.index(d):], d]))
            if d in graph and d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m)


def test_the_graph_sees_imports(tmp_path):
    """The checker is not vacuous: it finds the known downward edges."""
    g = import_graph()
    assert "jampy.geometry.box" in g["jampy.physics.hessian"]
    assert "jampy.io.analysis_nc" in g["jampy.pipeline.ensemble"]
    assert "jampy.pipeline.frame" in g["jampy.pipeline.system"]


def test_no_import_hidden_behind_except():
    for p in PKG.rglob("*.py"):
        tree = ast.parse(p.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Try):
                for h in node.handlers:
                    names = ast.unparse(h.type) if h.type else ""
                    body_imports = [n for n in ast.walk(ast.Module(body=node.body, type_ignores=[]))
                                    if isinstance(n, (ast.Import, ast.ImportFrom))]
                    jampy_imports = [n for n in body_imports if "jampy" in ast.unparse(n)]
                    assert not ("ImportError" in names and jampy_imports), f"{p}: jampy import under except ImportError"


def test_every_subpackage_says_what_it_is():
    for init in PKG.rglob("__init__.py"):
        doc = ast.get_docstring(ast.parse(init.read_text()))
        assert doc and len(doc) > 80, f"{init}: needs a paragraph saying what the stage does"


@pytest.mark.slow
def test_non_editable_install_runs_a_compression(tmp_path):
    """``pip install .`` (not editable) ships the LAMMPS scripts: a tiny create + compression runs from it."""
    target = tmp_path / "site"
    r = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                        "--target", str(target), str(ROOT)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    script = r"""
import io, sys, yaml
import jampy
from jampy import config
from jampy.simulate import runner
assert jampy.__file__.startswith(sys.argv[1]), jampy.__file__
cfg = config.validate({**yaml.safe_load(open(sys.argv[2])), "system": {"n_particles": 32}, "compression": {"dphi": 5e-3}})
runner.make_table(cfg, "t.table")
runner.create(cfg, 1, "t.table", "i.data", "c.log", log=io.StringIO())
runner.compress(cfg, 1, "t.table", "i.data", "j.data", "c.tsv", "p.log", log=io.StringIO())
print("inputs", runner.inputs_dir())
"""
    env = {k: v for k, v in os.environ.items() if k != "JAMPY_LAMMPS_INPUTS"}
    env["PYTHONPATH"] = str(target)
    run = tmp_path / "run"
    run.mkdir()
    r = subprocess.run([sys.executable, "-c", script, str(target), str(ROOT / "config.yaml")], cwd=run, env=env,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert str(target) in r.stdout
    assert (run / "j.data").exists() and (run / "c.tsv").read_text().count("\n") > 2


@pytest.mark.slow
def test_tiny_outputs_match_the_recorded_fingerprint(tiny_run):
    """The tiny ensemble's outputs equal the recorded ones (tests/fixtures/tiny_fingerprint.json).

    The fingerprint (``tests/_fingerprint.py``) summarises every numeric variable of every shear.nc,
    analysis.nc and league.nc and every numeric column of the report CSVs. A refactor leaves it
    unchanged; re-record it (``python tests/_fingerprint.py <run dir>``) only for an intended change
    of the numbers, and say so in the commit. LAMMPS is deterministic for a fixed build and rank count,
    so the numbers agree to round-off; rtol 1e-9 leaves room for summation-order differences in numpy,
    while any changed event, rank, packing or frame changes them at O(1).
    """
    ref = json.loads((ROOT / "tests/fixtures/tiny_fingerprint.json").read_text())
    diffs = compare(ref, fingerprint(TINY), rtol=1e-9, atol=1e-12)
    assert not diffs, "\n".join(diffs[:30])


def test_analysis_nc_layout_is_documented():
    """docs/reference/outputs.md names every variable and attribute of the one analysis.nc layout; a spectral
    predictor's variable is named by the predictors table generated from the registry (docs/_generate.py), which
    outputs.md includes."""
    from _docs import generator

    from jampy.io import analysis_nc
    from jampy.physics import predictors

    doc = (ROOT / "docs/reference/outputs.md").read_text()
    spectral = {p.variable for p in predictors.spectral()}
    table = generator().predictors()
    for name in [*analysis_nc.SERIES, *analysis_nc.EVENT, *analysis_nc.EVENT_OPTIONAL, *analysis_nc.ATTRIBUTES]:
        where = table if name in spectral else doc
        assert f"`{name}`" in where, f"docs/reference/outputs.md does not document analysis.nc's {name}"
    assert "```{include} generated/predictors.md" in doc


@pytest.mark.slow
def test_snakemake_lint_is_clean(tmp_path):
    from _tiny import snakemake

    r = subprocess.run(snakemake("--lint", workdir=tmp_path), cwd=ROOT, capture_output=True, text=True)
    out = r.stdout + r.stderr
    assert r.returncode == 0 and "Lints for" not in out, out[-3000:]


def _schema_keys() -> set[str]:
    from jampy import config

    keys = set()

    def walk(sch):
        for name, sub in sch.get("properties", {}).items():
            keys.add(name)
            walk(sub)

    walk(config.schema())
    return keys


def _is_literal(node) -> bool:
    try:
        ast.literal_eval(node)
    except ValueError:
        return False
    return True


def schema_defaults_repeated(tree, keys) -> list[tuple[int, str]]:
    """``(line, call)`` of every ``<x>.get("<schema key>", <literal>)`` in ``tree``: a default restated."""
    out = []
    for node in ast.walk(tree):
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "get"
                and len(node.args) == 2 and isinstance(node.args[0], ast.Constant) and node.args[0].value in keys
                and _is_literal(node.args[1])):
            out.append((node.lineno, ast.unparse(node)))
    return out


def test_defaults_only_in_the_schema():
    """No ``.get(<schema key>, <literal>)`` outside jampy/config.py: a validated configuration has every key
    (its settings object, :func:`jampy.config.settings`, too), so a literal there is a second default."""
    keys = _schema_keys()
    planted = ast.parse('a = cfg["analysis"].get("T_max", 100)\nb = cfg.get("analysis", {})\nc = d.get("seed")')
    assert [line for line, _ in schema_defaults_repeated(planted, keys)] == [1, 2]  # the check can fail
    bad = [f"{p.relative_to(ROOT)}:{line}: {call}" for p in sorted(PKG.rglob("*.py")) if p.name != "config.py"
           for line, call in schema_defaults_repeated(ast.parse(p.read_text()), keys)]
    assert not bad, "defaults repeated outside the schema:\n" + "\n".join(bad)


#: the longest function (``def`` line to last line, docstring included) that still reads in one screen
MAX_FUNCTION_LINES = 80


def long_functions(tree, limit: int) -> list[tuple[int, str, int]]:
    """``(line, name, length)`` of every function in ``tree`` longer than ``limit`` lines."""
    return [(n.lineno, n.name, n.end_lineno - n.lineno + 1) for n in ast.walk(tree)
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.end_lineno - n.lineno + 1 > limit]


def test_functions_read_in_one_screen():
    planted = ast.parse("def f():\n" + "    x = 1\n" * MAX_FUNCTION_LINES)
    assert [name for _, name, _ in long_functions(planted, MAX_FUNCTION_LINES)] == ["f"]  # the check can fail
    bad = [f"{p.relative_to(ROOT)}:{line}: {name} has {n} lines" for p in sorted(PKG.rglob("*.py"))
           for line, name, n in long_functions(ast.parse(p.read_text()), MAX_FUNCTION_LINES)]
    assert not bad, f"functions over {MAX_FUNCTION_LINES} lines:\n" + "\n".join(bad)
