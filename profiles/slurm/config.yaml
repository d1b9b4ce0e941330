# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm).
#   snakemake --profile profiles/slurm --configfile config/paper.yaml
# Site keys: set slurm_partition and slurm_account (or add `slurm-no-account: true`).
# Without a SLURM accounting database (sacct), add `slurm-status-command: squeue` and make sure
# the site's MinJobAge is >= 120 s. docs/howto/slurm.md, "Time and memory per job", has the measured time and memory
# per job; tests/test_slurm.py runs this profile on a one-node cluster.
# Each system's LAMMPS jobs are serial by default (lammps.mpi_ranks: 1): the ensemble is the
# parallelism. A job that is cancelled, pre-empted or runs out of time is resubmitted once
# (retries) and resumes from its checkpoint (compression step or shear frame) inside the new job.
executor: slurm
jobs: 100
latency-wait: 60
retries: 1
rerun-incomplete: true
printshellcmds: true
default-resources:
  slurm_partition: "compute"
  slurm_account: "myaccount"
  runtime: 720        # minutes per job: compression, shear (~10x the estimate at N = 2500)
  mem_mb: 2000        # measured <= 140 MB for every LAMMPS and bookkeeping job up to N = 2500
  cpus_per_task: 1
set-resources:
  analyse_system:
    runtime: 600
    mem_mb: 8000
  analyse_window:
    runtime: 60       # 20 frames at ~21-95 s per dense frame at N = 2500
    mem_mb: 4000      # measured 730 MB at N = 2500
