"""Sphinx configuration of the jampy documentation.

Build: ``python -m sphinx -W -b html docs docs/_build/html`` (after ``pip install -e '.[docs]'``).
The reference pages under ``reference/generated/`` are written at every build by ``_generate.py``
from the schema, the argparse parser and the file layouts; they are not kept in git.
"""

import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import jampy  # noqa: E402

project = "jampy"
author = "jampy contributors"
copyright = "jampy contributors, MIT licence"
release = jampy.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax shipped with the pages: the math renders without the network
    "sphinx.ext.viewcode",
    "numpydoc",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "reference/generated/*.md"]
templates_path = ["_templates"]

myst_enable_extensions = ["colon_fence", "deflist"]
myst_heading_anchors = 3
# option names keep their two hyphens (docutils would turn "--configfile" into an en dash)
smartquotes = False

# The API from the docstrings: one page per module (autosummary :recursive:, stubs written at build time)
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "undoc-members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks = set()

# Broken cross-references fail the build (-W); no network at build time (no intersphinx)
nitpicky = True
nitpick_ignore_regex = [
    # Python built-ins and the scientific stack are not linked (no intersphinx inventories offline)
    (r"py:.*", r"(logging|lammps\.lammps)"),
    # module constants (``:data:`DPI```) are described where they are defined but autodoc documents only
    # those with a doc comment; the reference still shows the name
    (r"py:(data|attr|obj)", r"(.*\.)?[A-Z][A-Z0-9_]*"),
    (r"py:attr", r"LammpsError\.\w+"),
    # private helpers named in a docstring are not part of the documented API
    (r"py:.*", r"(.*\.)?_[A-Za-z]\w*"),
    (r"py:.*", r"(numpy|np|scipy|netCDF4|xarray|argparse|pathlib|collections|typing|dataclasses|pandas|matplotlib"
               r"|sklearn|logging|ase|yaml|jsonschema|mpmath)\..*"),
]

# numpydoc renames the References of a docstring; a module's list of references need not be cited inline
suppress_warnings = ["ref.citation"]

html_theme = "furo"
html_title = f"jampy {release}"
html_static_path = ["_static"]
html_css_files = ["jampy.css"]
html_show_sourcelink = False


def _relative_reference(app, env, node, contnode):
    """Resolve a docstring's short name (``:func:`write```, ``:mod:`dump```) in its module, then its parents.

    Docstrings name objects of their own module or package without the package path; Sphinx resolves
    such names only inside a class. This tries ``<module>.<name>`` for the module of the docstring and
    each package above it; a name found nowhere stays a broken reference (and fails the -W build).
    """
    if node.get("refdomain") != "py" or node.get("reftype") not in ("mod", "func", "class", "data", "obj", "meth",
                                                                      "attr", "exc", "const"):
        return None
    module, target = node.get("py:module"), node.get("reftarget", "")
    if not module or target.startswith("jampy."):
        return None
    domain = env.get_domain("py")
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        name = ".".join(parts[:k]) + "." + target
        if name in domain.objects or name in domain.modules:
            node["reftarget"] = name
            return domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], name, node, contnode)
    # a name the module imported (``Box`` in jampy.geometry): the one documented object of that name
    found = [n for n in (*domain.objects, *domain.modules) if n.endswith("." + target) and n.startswith("jampy.")]
    if len(found) == 1:
        node["reftarget"] = found[0]
        return domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], found[0], node, contnode)
    return None


_LITERAL = re.compile(r"(``.*?``|:\w+:`[^`]*`)")


def _plain_bars(app, what, name, obj, options, lines):
    """Docstrings write absolute values as ``|x|``; outside literals, reStructuredText would read a substitution.

    Literals, roles (``:math:`...```) and the body of a ``.. math::`` directive are left as written.
    """
    math_indent = None
    for k, line in enumerate(lines):
        indent = len(line) - len(line.lstrip())
        if math_indent is not None and (not line.strip() or indent > math_indent):
            continue
        math_indent = indent if line.lstrip().startswith(".. math::") else None
        if "|" in line and math_indent is None and not line.lstrip().startswith(("| ", "+-")):
            parts = _LITERAL.split(line)
            lines[k] = "".join(p if i % 2 else p.replace("|", "\\|") for i, p in enumerate(parts))


def _generate(app):
    import _generate as gen

    gen.write_all()


def setup(app):
    app.connect("builder-inited", _generate)
    app.connect("missing-reference", _relative_reference)
    app.connect("autodoc-process-docstring", _plain_bars, priority=100)
