# Shared helpers of the rules (no rules here): the configuration passed to the jampy CLI.
import json
import shlex

# what a per-system simulation job depends on; one list, owned by jampy.config
SIM_KEYS = ("run_name", *jconfig.SIMULATION_SECTIONS)
RANKS = CFG["lammps"]["mpi_ranks"]
CONDA_ENV = "../envs/jampy.yaml"


def cfg_json(keys=None):
    """The validated configuration a job needs (or some of its sections), shell-quoted JSON.

    Passed as params so that Snakemake reruns a rule when its part changes. Keys
    that do not change computed results are left out (jampy.config.job_config):
    growing the ensemble or changing the MPI rank count must not rerun the systems
    already computed.
    """
    return shlex.quote(json.dumps(jconfig.job_config(CFG, keys), sort_keys=True))


def run_summary():
    """The end-of-run line (Snakemake's onsuccess / onerror): systems analysed, skipped, failed; job time."""
    from jampy.pipeline import status

    print(status.summary_line(RES, status.run_status(RES, SEEDS)) + f" (details: jampy status {RES})")
