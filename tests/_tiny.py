"""The tiny CI ensemble (tests/config/tiny.yaml): paths and its validated configuration."""

from pathlib import Path

import yaml

from jampy import config as jconfig

ROOT = Path(__file__).resolve().parent.parent
TINY = ROOT / "results" / "tiny"


def tiny_config():
    """config.yaml with tests/config/tiny.yaml merged over it, validated."""
    base = yaml.safe_load((ROOT / "config.yaml").read_text())
    for sec, val in yaml.safe_load((ROOT / "tests/config/tiny.yaml").read_text()).items():
        if isinstance(val, dict):
            base.setdefault(sec, {}).update(val)
        else:
            base[sec] = val
    return jconfig.validate(base)
