# Shared helpers of the rules (no rules here): the configuration passed to the jampy CLI, the paths of
# a job's log and benchmark files, and the thread limits of numerical jobs.
import json
import shlex

# what a per-system simulation job depends on; one list, owned by jampy.config
SIM_KEYS = ("run_name", *jconfig.SIMULATION_SECTIONS)
RANKS = CFG["lammps"]["mpi_ranks"]
CONDA_ENV = "../envs/jampy.yaml"
# shell prefix of a numerical (numpy/scipy) job: as many BLAS/OpenMP threads as the rule's threads
BLAS_THREADS = "OMP_NUM_THREADS={threads} OPENBLAS_NUM_THREADS={threads} "
# analysis.frames_per_job > 0: the window frames of a system are diagonalised in this many jobs (rule analyse_window)
N_CHUNKS = jconfig.n_window_chunks(CFG)


def with_blas_threads(cmd):
    """The shell command ``cmd`` of a numerical job, prefixed with :data:`BLAS_THREADS`."""
    return f"{BLAS_THREADS}{cmd}"


def _job_stem(rule, wildcards):
    """``<rule>`` for a one-job rule, ``<rule>/seed{seed}_chunk{chunk}`` (the wildcards named) otherwise."""
    return f"{rule}/" + "_".join(f"{w}{{{w}}}" for w in wildcards) if wildcards else rule


def not_seeds(seeds):
    """A ``seed`` wildcard constraint matching every seed but ``seeds``."""
    if not seeds:
        return r"\d+"
    # the lookahead ends at the first non-digit, not at the end of the string: the constraint sits inside a path
    return r"(?!(?:" + "|".join(str(int(s)) for s in seeds) + r")(?!\d))\d+"


def log_path(rule, *wildcards):
    """A job's log: ``{RES}/logs/<rule>.log``, or ``{RES}/logs/<rule>/seed{seed}.log`` with wildcards ("seed")."""
    return f"{RES}/logs/{_job_stem(rule, wildcards)}.log"


def benchmark_path(rule, *wildcards):
    """A job's benchmark file: ``{RES}/benchmarks/<rule>.tsv``, or ``.../<rule>/seed{seed}.tsv`` with wildcards.

    ``benchmark_path(rule, "seed").format(seed=s)`` names one system's file (rule record reads them).
    """
    return f"{RES}/benchmarks/{_job_stem(rule, wildcards)}.tsv"


def cfg_json(keys=None):
    """The validated configuration a job needs (or some of its sections), shell-quoted JSON.

    Passed as params so that Snakemake reruns a rule when its part changes. Keys
    that do not change computed results are left out (jampy.config.job_config):
    growing the ensemble or changing the MPI rank count must not rerun the systems
    already computed.
    """
    return shlex.quote(json.dumps(jconfig.job_config(CFG, keys), sort_keys=True))


def report_formats_option():
    """``--formats ...`` of rule report from report.formats; empty at the default (jampy report's own), so that a
    run made before the key existed reruns no report."""
    formats = CFG["report"]["formats"]
    return "" if formats == jconfig.omitted_at_default()["report.formats"] else "--formats " + " ".join(formats)


def run_summary():
    """The end-of-run line (Snakemake's onsuccess / onerror): systems analysed, skipped, failed; job time."""
    from jampy.pipeline import status

    line = status.end_of_run_line(RES, SEEDS)
    if line:
        print(line)


def record_benchmarks(seed, analysed):
    """``jampy record --benchmark``: ``prepare=<tsv> jam=<tsv> shear=<tsv>`` of one system, and with ``analysed``
    ``analyse=<analyse_system tsv>,<analyse_window chunk tsvs>``."""
    files = [f"{rule}={benchmark_path(rule, 'seed').format(seed=seed)}" for rule in ("prepare", "jam", "shear")]
    if analysed:
        files.append("analyse=" + ",".join(
            [benchmark_path("analyse_system", "seed").format(seed=seed)]
            + [benchmark_path("analyse_window", "seed", "chunk").format(seed=seed, chunk=c) for c in range(N_CHUNKS)]))
    return " ".join(files)

