"""The workflow's shape: the paper configuration on the SLURM profile, as a dry run."""

import subprocess

from _tiny import ROOT, snakemake


def test_slurm_profile_dry_run_of_paper_config(tmp_path):
    r = subprocess.run(
        snakemake("-n", "--nolock", "--profile", ROOT / "profiles/slurm", "--configfile", ROOT / "config/paper.yaml",
                  workdir=tmp_path),
        cwd=ROOT, capture_output=True, text=True,
    )
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-3000:]
    # 100 systems, each prepare -> jam -> shear -> analyse_system, then one report
    for rule, count in [("prepare", 100), ("jam", 100), ("shear", 100), ("analyse_system", 100), ("report", 1)]:
        assert any(line.split()[:2] == [rule, str(count)] for line in out.splitlines()), (rule, out[-3000:])
    assert not (tmp_path / "results" / "paper").exists(), "a dry run must not write results"


def test_every_rule_has_log_and_benchmark():
    import re

    text = "".join(p.read_text() for p in sorted((ROOT / "rules").glob("*.smk")))
    rules = re.split(r"\nrule (\w+):", "\n" + text)[1:]
    names, bodies = rules[0::2], rules[1::2]
    assert {"table", "prepare", "jam", "shear", "analyse_system", "report"} <= set(names)
    for name, body in zip(names, bodies):
        for key in ("log:", "benchmark:", "threads:"):
            assert key in body, f"rule {name} lacks {key}"


def test_growing_the_ensemble_reruns_only_new_systems(tiny_run, tmp_path):
    """Adding systems to an existing run schedules only their jobs (plus the report)."""
    import yaml
    from _tiny import tiny_config

    cfg = yaml.safe_load((ROOT / "tests/config/tiny.yaml").read_text())
    n = tiny_config()["system"]["n_systems"]
    cfg["system"]["n_systems"] = n + 1
    p = tmp_path / "grown.yaml"
    p.write_text(yaml.safe_dump(cfg))
    r = subprocess.run(snakemake("-n", "--nolock", "--configfile", ROOT / "tests/config/tiny.yaml", p),
                       cwd=ROOT, capture_output=True, text=True)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-3000:]
    counts = {line.split()[0]: line.split()[1] for line in out.splitlines()
              if len(line.split()) == 2 and line.split()[1].isdigit()}
    assert counts.get("prepare") == "1" and counts.get("shear") == "1" and counts.get("analyse_system") == "1", out
    assert counts.get("report") == "1"
    assert f"seed={n + 1}" in out and "seed=1," not in out and "seed=1\n" not in out
