"""The cluster path, run for real: the tiny ensemble through a one-node SLURM cluster.

The cluster (munged, slurmctld, slurmd; tests/_slurm.py) starts and stops inside the test.
The workflow is submitted with ``snakemake --profile <profiles/slurm with the site keys of
this test cluster>``, with ``analysis.frames_per_job`` set so that the window chunks are
separate SLURM jobs. While it runs, one ``shear`` job is cancelled with ``scancel`` half-way;
the profile's ``retries: 1`` resubmits it, and the new job resumes from the checkpoint the
cancelled one left. The outputs must equal those of the local run (``tiny_run``), exactly.

It takes ~20 min on a 2-core machine, beyond what CI allows, so it runs only when asked::

    apt-get install slurmctld slurmd slurm-client munge
    JAMPY_SLURM_TEST=1 python -m pytest -p no:cacheprovider tests/test_slurm.py -v
"""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import pytest
import yaml
from _slurm import PARTITION, LocalSlurm, install_hint, missing_programs
from _tiny import ROOT, snakemake

#: the test is opt-in: set this variable to 1
ENV_FLAG = "JAMPY_SLURM_TEST"
#: frames per analyse_window job: 3 chunk jobs per tiny system (tests/config/tiny.yaml)
FRAMES_PER_JOB = 60
#: shear frames done before the job is cancelled (of 151): a checkpoint exists and work is left
CANCEL_AFTER_FRAMES = 20
#: the whole SLURM run may take this long (s) before the test gives up
RUN_TIMEOUT_S = 45 * 60
#: how Snakemake's SLURM executor names a shear job (``--comment``), followed by the seed
SHEAR_COMMENT = "rule_shear_wildcards_"
#: seconds between looks at the queue while waiting for a shear job to cancel
POLL_S = 0.2

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(os.environ.get(ENV_FLAG) != "1",
                       reason=f"the SLURM test runs only with {ENV_FLAG}=1 (~20 min on 2 cores; see tests/test_slurm.py)"),
    pytest.mark.skipif(bool(missing_programs()),
                       reason=f"SLURM is not installed ({', '.join(missing_programs())} missing): {install_hint()}"),
]


def site_profile(folder: Path) -> Path:
    """profiles/slurm with the site keys of the test cluster: its partition, no account, squeue for status
    (no accounting database), short waits (one machine, no shared file system latency)."""
    prof = yaml.safe_load((ROOT / "profiles/slurm/config.yaml").read_text())
    prof["default-resources"]["slurm_partition"] = PARTITION
    prof["default-resources"].pop("slurm_account", None)
    prof.update({
        "slurm-no-account": True,
        "slurm-status-command": "squeue",
        "slurm-init-seconds-before-status-checks": 2,
        "seconds-between-status-checks": 3,
        "latency-wait": 5,
        "slurm-keep-successful-logs": True,
    })
    folder.mkdir(parents=True)
    (folder / "config.yaml").write_text(yaml.safe_dump(prof))
    return folder


def _shear_lines(work: Path, seed: str) -> int:
    rec = work / "results/tiny" / f"seed{seed}" / "shear.partial" / "record.tsv"
    try:
        return sum(1 for line in rec.read_text().splitlines() if line and not line.startswith("#"))
    except OSError:
        return 0


def cancel_one_shear(cluster: LocalSlurm, work: Path, proc: subprocess.Popen) -> tuple[str, int]:
    """Wait for a running shear job with CANCEL_AFTER_FRAMES frames checkpointed, scancel it.

    Returns (seed, frames recorded at the cancel). Fails if the workflow ends first."""
    while proc.poll() is None:
        for job in cluster.jobs():
            # the executor's comment names the rule and the wildcard values: rule_shear_wildcards_<seed>
            if job["state"] == "RUNNING" and job["comment"].startswith(SHEAR_COMMENT):
                seed = job["comment"][len(SHEAR_COMMENT):]
                if _shear_lines(work, seed) >= CANCEL_AFTER_FRAMES:
                    cluster.cancel(job["id"])
                    return seed, _shear_lines(work, seed)
        time.sleep(POLL_S)
    raise AssertionError("the workflow ended before a shear job could be cancelled")


def test_tiny_ensemble_through_slurm_matches_the_local_run(tiny_run, tmp_path):
    from _fingerprint import compare, fingerprint
    from _tiny import TINY

    from jampy import config as jconfig

    profile = site_profile(tmp_path / "profile")
    extra = tmp_path / "chunks.yaml"
    extra.write_text(yaml.safe_dump({"analysis": {"frames_per_job": FRAMES_PER_JOB}}))
    cfg = jconfig.validate({**tiny_run, "analysis": {**tiny_run["analysis"], "frames_per_job": FRAMES_PER_JOB}})
    n_chunks = jconfig.n_window_chunks(cfg)
    assert n_chunks >= 2  # the window really is split over jobs
    work = tmp_path / "work"
    cmd = snakemake("all", "--profile", profile, "--configfile", ROOT / "tests/config/tiny.yaml", extra,
                    workdir=work)
    with LocalSlurm() as cluster:
        log = (tmp_path / "snakemake.log").open("w")
        proc = subprocess.Popen(cmd, cwd=ROOT, env=cluster.env(), stdout=log, stderr=subprocess.STDOUT)
        try:
            seed, frames = cancel_one_shear(cluster, work, proc)
            rc = proc.wait(timeout=RUN_TIMEOUT_S)
        finally:
            if proc.poll() is None:
                proc.kill()
            log.close()
        out = (tmp_path / "snakemake.log").read_text()
        assert rc == 0, out[-4000:]
        jobs = cluster.jobs()
    # the cluster left nothing behind: its folder (conf, state, spool, logs, munge key and socket) is gone
    assert not cluster.dir.exists()

    res = work / "results/tiny"
    # the cancelled job is in the controller's list, and its rule ran again
    shear_jobs = [j for j in jobs if j["comment"] == f"{SHEAR_COMMENT}{seed}"]
    assert [j["state"] for j in shear_jobs].count("CANCELLED") == 1, shear_jobs
    assert [j["state"] for j in shear_jobs].count("COMPLETED") == 1, shear_jobs
    # ... and the resubmitted job resumed from the cancelled one's checkpoint, inside the job
    shear_log = (res / "logs/shear" / f"seed{seed}.log").read_text()
    assert "resuming from the checkpoint of frame" in shear_log, shear_log[-2000:]
    resumed_at = int(shear_log.split("resuming from the checkpoint of frame")[1].split()[0])
    assert 0 < resumed_at < frames + 5  # it did not start over, and not past what the cancel left
    # the window chunks were SLURM jobs of their own
    chunk_jobs = [j for j in jobs if j["comment"].startswith("rule_analyse_window_")]
    assert len(chunk_jobs) == n_chunks * len(jconfig.seeds(cfg)) and all(j["state"] == "COMPLETED" for j in chunk_jobs)
    # every result equals the local run's, exactly
    diffs = compare(fingerprint(TINY), fingerprint(res), rtol=0, atol=0)
    assert not diffs, diffs[:10]
