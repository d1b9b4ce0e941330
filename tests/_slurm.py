"""A one-node SLURM cluster on this machine, started and stopped by a test (tests/test_slurm.py).

Everything lives in one temporary folder: the munge key and socket, ``slurm.conf``, the
controller's state, the node's spool, the logs and the pid files. Nothing is written under
``/etc``, ``/var`` or ``/run``; :meth:`LocalSlurm.stop` ends the three daemons and removes the
folder. Needs Debian's ``slurmctld slurmd slurm-client munge`` (SLURM 22.05 or later).

The controller keeps finished jobs for ``MinJobAge`` = 3600 s, so that Snakemake's SLURM
executor can read their final state with ``squeue`` (no accounting database is started, so
``sacct`` has nothing to say).
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from pathlib import Path

#: the programs the cluster needs, and the Debian packages that have them
PROGRAMS = {"munged": "munge", "mungekey": "munge", "slurmctld": "slurmctld", "slurmd": "slurmd",
            "sbatch": "slurm-client", "squeue": "slurm-client", "scancel": "slurm-client", "sinfo": "slurm-client"}
#: how long the node may take to register with the controller (s)
NODE_UP_TIMEOUT_S = 60
#: fraction of the machine's memory offered to jobs (SLURM drains a node that has less than it claims)
MEMORY_FRACTION = 0.9
PARTITION = "test"
#: how long the controller lists a finished job (s): longer than the test's run, so that every job's
#: final state can be read with squeue
MIN_JOB_AGE_S = 3600


def missing_programs() -> list[str]:
    """The programs of :data:`PROGRAMS` that are not on ``PATH`` (or in /usr/sbin)."""
    return [p for p in PROGRAMS if _which(p) is None]


def install_hint() -> str:
    pkgs = " ".join(sorted(set(PROGRAMS.values())))
    return f"apt-get install {pkgs}"


def _which(prog: str) -> str | None:
    """``prog`` on PATH, or in /usr/sbin (where Debian puts the daemons)."""
    return shutil.which(prog, path=os.environ.get("PATH", "") + os.pathsep + "/usr/sbin")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _node_hardware() -> dict:
    """``slurmd -C``: the node line SLURM itself detects (CPUs, sockets, cores, memory in MB)."""
    out = subprocess.run([_which("slurmd"), "-C"], capture_output=True, text=True, check=True).stdout
    return dict(re.findall(r"(\w+)=(\S+)", out.splitlines()[0]))


class LocalSlurm:
    """Start munged, slurmctld and slurmd in a temporary folder; :meth:`env` is what clients need."""

    def __init__(self):
        self.dir = Path(tempfile.mkdtemp(prefix="jampy-slurm-"))
        self.procs: list[Path] = []  # pid files of the started daemons
        self.conf = self.dir / "slurm.conf"
        self.socket = self.dir / "munge" / "munge.socket"

    # -- set-up --------------------------------------------------------------------------------
    def _write_conf(self) -> None:
        hw = _node_hardware()
        host = socket.gethostname().split(".")[0]
        d = self.dir
        for sub in ("state", "spool", "log", "munge", "bin"):
            (d / sub).mkdir()
        mem = int(int(hw["RealMemory"]) * MEMORY_FRACTION)
        self.conf.write_text("\n".join([
            "ClusterName=jampytest",
            f"SlurmctldHost={host}(127.0.0.1)",
            f"SlurmctldPort={_free_port()}",
            f"SlurmdPort={_free_port()}",
            "SlurmUser=root", "SlurmdUser=root",
            "AuthType=auth/munge", "CredType=cred/munge", f"AuthInfo=socket={self.socket}",
            f"StateSaveLocation={d / 'state'}", f"SlurmdSpoolDir={d / 'spool'}",
            f"SlurmctldPidFile={d / 'slurmctld.pid'}", f"SlurmdPidFile={d / 'slurmd.pid'}",
            f"SlurmctldLogFile={d / 'log/slurmctld.log'}", f"SlurmdLogFile={d / 'log/slurmd.log'}",
            "ProctrackType=proctrack/linuxproc", "TaskPlugin=task/none",
            "JobAcctGatherType=jobacct_gather/linux", "AccountingStorageType=accounting_storage/none",
            "JobCompType=jobcomp/none", "MpiDefault=none", "SwitchType=switch/none",
            "SelectType=select/cons_tres", "SelectTypeParameters=CR_Core_Memory",
            "SchedulerType=sched/backfill", f"MinJobAge={MIN_JOB_AGE_S}", "ReturnToService=2", "KillWait=5",
            f"NodeName={host} NodeAddr=127.0.0.1 CPUs={hw['CPUs']} Boards={hw.get('Boards', 1)} "
            f"SocketsPerBoard={hw.get('SocketsPerBoard', 1)} CoresPerSocket={hw.get('CoresPerSocket', hw['CPUs'])} "
            f"ThreadsPerCore={hw.get('ThreadsPerCore', 1)} RealMemory={mem} State=UNKNOWN",
            f"PartitionName={PARTITION} Nodes={host} Default=YES MaxTime=INFINITE State=UP",
            "",
        ]))
        # Snakemake's SLURM jobstep plugin removes every SLURM_* variable (SLURM_CONF too) before the
        # srun it runs inside a job; a cluster whose slurm.conf is not at /etc/slurm needs it back.
        srun = d / "bin" / "srun"
        srun.write_text(f'#!/bin/sh\nexport SLURM_CONF="{self.conf}"\nexec "{_which("srun")}" "$@"\n')
        srun.chmod(0o755)

    def env(self) -> dict:
        """The environment for SLURM clients (sbatch, squeue, Snakemake's executor) of this cluster."""
        e = dict(os.environ)
        e["SLURM_CONF"] = str(self.conf)
        e["PATH"] = f"{self.dir / 'bin'}{os.pathsep}{e.get('PATH', '')}"
        return e

    def _start(self, args: list[str], pid_file: Path) -> None:
        subprocess.run(args, check=True, env=self.env(), capture_output=True, text=True)
        self.procs.append(pid_file)

    def start(self) -> LocalSlurm:
        self._write_conf()
        m = self.dir / "munge"
        key = m / "munge.key"
        subprocess.run([_which("mungekey"), "-c", "-k", str(key), "-b", "1024"], check=True, capture_output=True)
        key.chmod(0o600)
        self._start([_which("munged"), f"--key-file={key}", f"--socket={self.socket}",
                     f"--pid-file={m / 'munged.pid'}", f"--log-file={m / 'munged.log'}",
                     f"--seed-file={m / 'munged.seed'}", "--force"], m / "munged.pid")
        self._start([_which("slurmctld"), "-f", str(self.conf)], self.dir / "slurmctld.pid")
        self._start([_which("slurmd"), "-f", str(self.conf)], self.dir / "slurmd.pid")
        t0 = time.monotonic()
        while time.monotonic() - t0 < NODE_UP_TIMEOUT_S:
            r = subprocess.run(["sinfo", "-h", "-o", "%T"], env=self.env(), capture_output=True, text=True)
            if r.returncode == 0 and r.stdout.strip() in ("idle", "mixed", "allocated"):
                return self
            time.sleep(0.5)
        raise RuntimeError(f"the SLURM node did not come up in {NODE_UP_TIMEOUT_S} s: "
                           + (self.dir / "log/slurmctld.log").read_text()[-2000:])

    # -- use -----------------------------------------------------------------------------------
    def jobs(self) -> list[dict]:
        """Jobs the controller knows (running and finished in the last MinJobAge): id, comment, state."""
        r = subprocess.run(["squeue", "-h", "-t", "all", "-o", "%i|%k|%T"], env=self.env(),
                           capture_output=True, text=True, check=True)
        return [dict(zip(("id", "comment", "state"), line.split("|"))) for line in r.stdout.splitlines() if line]

    def cancel(self, job_id: str) -> None:
        subprocess.run(["scancel", job_id], env=self.env(), check=True)

    # -- tear-down -----------------------------------------------------------------------------
    def stop(self) -> None:
        """Cancel every job, end the daemons (slurmd, slurmctld, munged) and remove the folder.

        A second Ctrl-C while it runs is held back until the daemons are gone."""
        held = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            self._stop()
        finally:
            signal.signal(signal.SIGINT, held)

    def _stop(self) -> None:
        if self.conf.exists():
            subprocess.run(["scancel", "--full", "-u", "root"], env=self.env(), capture_output=True)
        for pid_file in reversed(self.procs):
            try:
                pid = int(pid_file.read_text().split()[0])
            except (OSError, ValueError, IndexError):
                continue
            try:
                os.kill(pid, 15)
            except ProcessLookupError:
                continue
            for _ in range(100):  # up to 10 s, then SIGKILL
                try:
                    os.kill(pid, 0)
                except ProcessLookupError:
                    break
                time.sleep(0.1)
            else:
                os.kill(pid, 9)
        shutil.rmtree(self.dir, ignore_errors=True)

    def __enter__(self) -> LocalSlurm:
        try:
            return self.start()
        except BaseException:
            self.stop()
            raise

    def __exit__(self, *exc) -> None:
        self.stop()
