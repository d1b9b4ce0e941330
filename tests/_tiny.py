"""The tiny CI ensemble (tests/config/tiny.yaml): where the tests run it, and its configuration.

Tests never write into the repository: the tiny workflow runs in a per-session
scratch directory (``$JAMPY_TEST_WORKDIR`` if set, else a fresh temporary one),
``snakemake -s <repo>/Snakefile -d <scratch>``, so its outputs are
``<scratch>/results/tiny``.
"""

import os
import tempfile
from pathlib import Path

import yaml

from jampy import config as jconfig

ROOT = Path(__file__).resolve().parent.parent
WORK = Path(os.environ.get("JAMPY_TEST_WORKDIR") or tempfile.mkdtemp(prefix="jampy-tests-"))
TINY = WORK / "results" / "tiny"


def snakemake(*args, workdir=WORK) -> list[str]:
    """The command line of a Snakemake run of this repository's workflow in ``workdir``."""
    return ["snakemake", "-s", str(ROOT / "Snakefile"), "-d", str(workdir), *[str(a) for a in args]]


def tiny_config():
    """config.yaml with tests/config/tiny.yaml merged over it, validated."""
    base = yaml.safe_load((ROOT / "config.yaml").read_text())
    for sec, val in yaml.safe_load((ROOT / "tests/config/tiny.yaml").read_text()).items():
        if isinstance(val, dict):
            base.setdefault(sec, {}).update(val)
        else:
            base[sec] = val
    return jconfig.validate(base)
