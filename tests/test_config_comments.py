"""Numbers in the shipped configuration's comments that a command recomputes cheaply (`jampy estimate`)."""

import re

import pytest

from _tiny import ROOT
from jampy import config as jconfig
from jampy.pipeline.estimate import estimate

#: a comment's "~1.5x" is read as rounded to one decimal with 10 % slack: the claim is the estimate's own ratio
COMMENT_RATIO_RTOL = 0.10


def test_every_event_cost_in_config_comment_is_the_estimates():
    """config.yaml: analysis.every_event costs "~X x the analysis CPU of this run" (jampy estimate's ratio)."""
    text = (ROOT / "config.yaml").read_text()
    said = re.search(r"every_event: true.*?~([\d.]+)x the analysis CPU", text, flags=re.S)
    assert said, "config.yaml's comment on analysis.every_event does not state its cost"
    cfg = jconfig.load(ROOT / "config.yaml", ensemble=True)
    on = estimate(cfg)["per_system_s"]["analysis"]
    cfg["analysis"]["every_event"] = False
    off = estimate(cfg)["per_system_s"]["analysis"]
    assert on / off == pytest.approx(float(said[1]), rel=COMMENT_RATIO_RTOL)
