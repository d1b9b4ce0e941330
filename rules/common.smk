# Helpers shared by the rules: the configuration passed to the jampy CLI.
import json
import shlex

SIM_KEYS = ("run_name", "system", "compression", "shear", "fire", "table", "lammps")


def cfg_json(keys=None):
    """The validated configuration (or some of its sections), shell-quoted JSON.

    Passed as params so that Snakemake reruns a rule when its part changes.
    The ensemble keys (n_systems, seed_start) are left out: growing the
    ensemble must not rerun the systems already computed.
    """
    part = jconfig.per_system(CFG if keys is None else {k: CFG[k] for k in keys})
    return shlex.quote(json.dumps(part, sort_keys=True))


RANKS = CFG["lammps"]["mpi_ranks"]


rule run_config:
    """The resolved configuration (defaults filled in): the run's provenance."""
    output:
        f"{RES}/config.yaml",
    params:
        cfg=shlex.quote(json.dumps(CFG, sort_keys=True)),
    log:
        f"{RES}/logs/run_config.log",
    benchmark:
        f"{RES}/benchmarks/run_config.tsv"
    threads: 1
    shell:
        "python -c 'import json,sys; from jampy import config as c; "
        "c.write_resolved(c.validate(json.loads(sys.argv[1])), sys.argv[2])' {params.cfg} {output} > {log} 2>&1"
