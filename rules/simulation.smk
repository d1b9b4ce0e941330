# Simulation rules: resolved config, Hertzian table -> random packing -> compression -> AQS shear (+ shear.nc).


rule run_config:
    """The resolved configuration (defaults filled in): the run's provenance."""
    output:
        f"{RES}/config.yaml",
    params:
        cfg=shlex.quote(json.dumps(CFG, sort_keys=True)),
    log:
        log_path("run_config"),
    benchmark:
        benchmark_path("run_config")
    threads: 1
    conda:
        CONDA_ENV
    shell:
        "jampy resolve-config --config-json {params.cfg} --out {output} > {log} 2>&1"


rule table:
    """Tabulated Hertzian potential shared by every system of the run."""
    output:
        f"{RES}/hertz.table",
    params:
        cfg=cfg_json(SIM_KEYS),
    log:
        log_path("table"),
    benchmark:
        benchmark_path("table")
    threads: 1
    conda:
        CONDA_ENV
    shell:
        "jampy table --config-json {params.cfg} --out {output} > {log} 2>&1"


rule prepare:
    """Random bidisperse packing at phi_initial (LAMMPS create.lmp)."""
    input:
        table=rules.table.output[0],
    output:
        data=f"{RES}/seed{{seed}}/initial.data",
    params:
        cfg=cfg_json(SIM_KEYS),
    log:
        # log: files survive a failed job (outputs do not): LAMMPS' own log is kept for the error message
        main=log_path("prepare", "seed"),
        lammps=f"{RES}/seed{{seed}}/create.lammps.log.gz",  # the whole log, gzipped when LAMMPS finishes
    benchmark:
        benchmark_path("prepare", "seed")
    threads: 1
    conda:
        CONDA_ENV
    shell:
        "jampy create --config-json {params.cfg} --seed {wildcards.seed} --table {input.table} "
        "--out {output.data} --lammps-log {log.lammps} --log {log.main}"


rule jam:
    """Isotropic compression in steps of dphi with FIRE until p > p_target (compress.lmp)."""
    # never a seed with a kept packing (records.packings/seed<K>.packing.tar.gz): rule unpack restores it
    wildcard_constraints:
        seed=not_seeds(PACKED),
    input:
        table=rules.table.output[0],
        data=rules.prepare.output.data,
    output:
        data=f"{RES}/seed{{seed}}/jammed.data",
        record=f"{RES}/seed{{seed}}/compress.tsv",
    params:
        cfg=cfg_json(SIM_KEYS),
    log:
        # log: files survive a failed job (outputs do not): LAMMPS' own log is kept for the error message
        main=log_path("jam", "seed"),
        lammps=f"{RES}/seed{{seed}}/compress.lammps.log.gz",  # the whole log, gzipped when LAMMPS finishes
    benchmark:
        benchmark_path("jam", "seed")
    priority: 10
    threads: RANKS
    conda:
        CONDA_ENV
    shell:
        "jampy compress --config-json {params.cfg} --seed {wildcards.seed} --table {input.table} "
        "--data-in {input.data} --out {output.data} --record {output.record} "
        "--lammps-log {log.lammps} --log {log.main} --ranks {threads}"


# a system's kept jammed packing (jampy.io.packing; jampy.pipeline.record.packing_path)
from jampy.pipeline import record as jrecord

PACKING_FILE = f"{jrecord.packings_dir(CFG)}/seed{{seed}}.packing.tar.gz"


if TO_PACK:

    rule pack:
        """The jammed packing of a system kept for later (records.packings/seed<K>.packing.tar.gz, meant to be
        committed): another machine goes on from it without the compression (rule unpack)."""
        input:
            data=rules.jam.output.data,
            record=rules.jam.output.record,
        output:
            PACKING_FILE,
        wildcard_constraints:
            # only seeds without a kept packing: an existing one is an input, never remade
            seed="|".join(str(s) for s in TO_PACK),
        params:
            cfg=cfg_json(SIM_KEYS),
        log:
            log_path("pack", "seed"),
        benchmark:
            benchmark_path("pack", "seed")
        priority: 40
        threads: 1
        conda:
            CONDA_ENV
        shell:
            "jampy pack --config-json {params.cfg} --seed {wildcards.seed} --run-dir {RES} --out {output} "
            "> {log} 2>&1"


if UNPACK:

    rule unpack:
        """A kept jammed packing (records.packings/seed<K>.packing.tar.gz) instead of the compression: jammed.data,
        compress.tsv and the compression's benchmarks, checked against this run's configuration."""
        input:
            # ancient: a checkout or an identity upgrade renews the archive's mtime, not its packing
            archive=ancient(PACKING_FILE),
        output:
            data=f"{RES}/seed{{seed}}/jammed.data",
            record=f"{RES}/seed{{seed}}/compress.tsv",
        wildcard_constraints:
            seed="|".join(str(s) for s in UNPACK),
        params:
            cfg=cfg_json(SIM_KEYS),
        log:
            log_path("unpack", "seed"),
        benchmark:
            benchmark_path("unpack", "seed")
        priority: 30
        threads: 1
        conda:
            CONDA_ENV
        shell:
            "jampy unpack --config-json {params.cfg} --seed {wildcards.seed} --archive {input.archive} "
            "--run-dir {RES} > {log} 2>&1"


rule shear:
    """AQS simple shear to gamma_final with FIRE after each step (shear.lmp); dump -> shear.nc."""
    input:
        table=rules.table.output[0],
        data=rules.jam.output.data,
        compress_record=rules.jam.output.record,
    output:
        # the text dump is converted to shear.nc (the kept trajectory) and then deleted (`--notemp` keeps it)
        dump=temp(f"{RES}/seed{{seed}}/shear.dump"),
        record=f"{RES}/seed{{seed}}/shear.tsv",
        nc=f"{RES}/seed{{seed}}/shear.nc",
    params:
        cfg=cfg_json(SIM_KEYS),
    log:
        # log: files survive a failed job (outputs do not): LAMMPS' own log is kept for the error message
        main=log_path("shear", "seed"),
        lammps=f"{RES}/seed{{seed}}/shear.lammps.log.gz",  # the whole log, gzipped when LAMMPS finishes
    benchmark:
        benchmark_path("shear", "seed")
    # finish a system before starting the next (depth first): a campaign's records then come one by one
    priority: 30
    threads: RANKS
    conda:
        CONDA_ENV
    shell:
        "jampy shear --config-json {params.cfg} --seed {wildcards.seed} --table {input.table} "
        "--data-in {input.data} --dump {output.dump} --record {output.record} --nc {output.nc} "
        "--compress-record {input.compress_record} "
        "--lammps-log {log.lammps} --log {log.main} --ranks {threads}"
