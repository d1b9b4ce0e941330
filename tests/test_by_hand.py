"""Running LAMMPS by hand (docs/howto/lammps_by_hand.md): the commands `jampy lammps-command` prints run as
printed, and every command block of that page runs on the tiny system."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from _tiny import ROOT, tiny_config
from jampy import config as jconfig
from jampy.simulate import runner

PAGE = ROOT / "docs/howto/lammps_by_hand.md"
INPUTS = ROOT / "jampy/simulate/lammps_inputs"


def _script_names(script: str) -> tuple[set, set]:
    """(variables a stage script and the scripts it includes use, variables they define themselves)."""
    used, defined, todo, seen = set(), set(), [script], set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        text = (INPUTS / name).read_text()
        used |= set(re.findall(r"\$\{(\w+)\}", text)) | set(re.findall(r"\bv_(\w+)", text))
        used |= set(re.findall(r"\$([a-zA-Z])\b", text))  # $k: a one-letter variable
        defined |= set(re.findall(r"^\s*(?:if .*then\s+)?\"?variable\s+(\w+)", text, flags=re.M))
        defined |= set(re.findall(r"\"variable\s+(\w+)", text))
        todo += re.findall(r"include\s+\$\{inputs\}/(\w+\.lmp)", text)
    return used, defined


@pytest.mark.parametrize("stage", sorted(runner.BY_HAND_SCRIPTS))
def test_lammps_command_sets_every_variable(stage):
    """Every variable a stage's script (with its includes) substitutes is either defined in the scripts or
    given by a -var of the printed command: none is left for LAMMPS to stop on ("Substitution for illegal
    variable")."""
    cfg = tiny_config()
    cmd = runner.by_hand_command(stage, cfg, 1, "hertz.table")
    given = {cmd[i + 1] for i, w in enumerate(cmd) if w == "-var"}
    used, defined = _script_names(runner.BY_HAND_SCRIPTS[stage])
    # compute-, fix- and thermo-style names LAMMPS itself provides are not variables: only ${...} and v_ count
    assert not (used - defined - given), f"{stage}: variables without a value: {sorted(used - defined - given)}"


def test_by_hand_stages_read_what_the_stage_before_wrote():
    """compress reads create's output, shear reads compress's output (one folder)."""
    f = runner.BY_HAND_FILES
    assert f["compress"]["data_in"] == f["create"]["out"] and f["shear"]["data_in"] == f["compress"]["data_out"]


def doc_blocks(path=PAGE) -> list[str]:
    """The ```bash code blocks of a Markdown page, in order."""
    return re.findall(r"^```bash\n(.*?)^```", path.read_text(), flags=re.M | re.S)


def test_page_has_every_stage():
    text = "\n".join(doc_blocks())
    for stage in runner.BY_HAND_SCRIPTS:
        assert f"jampy lammps-command {stage}" in text


@pytest.mark.slow
def test_every_command_of_the_page_runs(tmp_path):
    """Each ```bash block of docs/howto/lammps_by_hand.md, run as written (bash -e) in a folder whose config.yaml
    is the tiny configuration: LAMMPS finishes every stage and writes its outputs (the blocks test them)."""
    jconfig.write_resolved(tiny_config(), tmp_path / "config.yaml")
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    assert shutil.which("jampy", path=env["PATH"]), "the jampy command is not installed next to this Python"
    blocks = doc_blocks()
    assert len(blocks) >= 4
    for block in blocks:
        r = subprocess.run(["bash", "-euo", "pipefail", "-c", block], cwd=tmp_path, env=env, capture_output=True,
                           text=True, timeout=600)
        assert r.returncode == 0, f"block failed:\n{block}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
    run = tmp_path / "results/by_hand"
    for name in ("initial.data", "jammed.data", "compress.tsv", "shear.dump", "shear.tsv", "last_frame.npz",
                 "create.lammps.log", "compress.lammps.log", "shear.lammps.log"):
        assert (run / name).stat().st_size > 0, name
    # the shear ran to the configuration's last frame
    rows = [ln for ln in (run / "shear.tsv").read_text().splitlines() if ln and not ln.startswith("#")]
    assert len(rows) == runner.n_frames(tiny_config())
    assert "Total wall time" in (run / "shear.lammps.log").read_text()
