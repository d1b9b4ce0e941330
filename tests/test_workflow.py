"""The workflow's shape: the paper configuration on the SLURM profile, as a dry run."""

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_slurm_profile_dry_run_of_paper_config():
    r = subprocess.run(
        ["snakemake", "-n", "--nolock", "--profile", "profiles/slurm", "--configfile", "config/paper.yaml"],
        cwd=ROOT, capture_output=True, text=True,
    )
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-3000:]
    # 100 systems, each prepare -> jam -> shear -> analyse_system, then one report
    for rule, count in [("prepare", 100), ("jam", 100), ("shear", 100), ("analyse_system", 100), ("report", 1)]:
        assert any(line.split()[:2] == [rule, str(count)] for line in out.splitlines()), (rule, out[-3000:])
    assert not (ROOT / "results" / "paper").exists(), "a dry run must not write results"


def test_every_rule_has_log_and_benchmark():
    import re

    text = "".join(p.read_text() for p in sorted((ROOT / "rules").glob("*.smk")))
    rules = re.split(r"\nrule (\w+):", "\n" + text)[1:]
    names, bodies = rules[0::2], rules[1::2]
    assert {"table", "prepare", "jam", "shear", "analyse_system", "report"} <= set(names)
    for name, body in zip(names, bodies):
        for key in ("log:", "benchmark:", "threads:"):
            assert key in body, f"rule {name} lacks {key}"
