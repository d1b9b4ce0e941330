"""docs/_generate.py, the generator of the reference pages, imported for the tests that check what it writes."""

import sys

from _tiny import ROOT


def generator():
    """The module docs/_generate.py."""
    sys.path.insert(0, str(ROOT / "docs"))
    try:
        import _generate
    finally:
        sys.path.remove(str(ROOT / "docs"))
    return _generate
