# Analysis rules: per-system analysis (events, modes, controllability) -> ensemble report.

from jampy.report.figures import REGISTRY, SECTIONS


rule certify:
    """Every frame the analysis uses taken to a certified local minimum, or shown past an instability -> minima.nc
    (analysis.minima: certified)."""
    input:
        nc=rules.shear.output.nc,
    output:
        f"{RES}/seed{{seed}}/minima.nc",
    params:
        cfg=cfg_json(),
    log:
        log_path("certify", "seed"),
    benchmark:
        benchmark_path("certify", "seed")
    priority: 20
    resources:
        analysis_jobs=1,
    threads: 1
    conda:
        CONDA_ENV
    shell:
        with_blas_threads("jampy certify --config-json {params.cfg} --nc {input.nc} --out {output} --log {log}")


# the trajectory the analysis reads: the certified minima, or FIRE's frames as they stop (analysis.minima: fire)
ANALYSED_NC = rules.certify.output[0] if CFG["analysis"]["minima"] == "certified" else rules.shear.output.nc


rule analyse_window:
    """One chunk of a system's window frames diagonalised (analysis.frames_per_job > 0) -> .npz."""
    input:
        nc=ANALYSED_NC,
    output:
        temp(f"{RES}/seed{{seed}}/window/chunk{{chunk}}.npz"),
    params:
        cfg=cfg_json(),
    log:
        log_path("analyse_window", "seed", "chunk"),
    benchmark:
        benchmark_path("analyse_window", "seed", "chunk")
    # the analysis' priority: a sheared system's chunks run before the next compression starts
    priority: 20
    # `--resources analysis_jobs=1` keeps one core on the analysis (chunks included), the others on simulations
    resources:
        analysis_jobs=1,
    threads: 1
    conda:
        CONDA_ENV
    shell:
        with_blas_threads("jampy analyse-window --config-json {params.cfg} --nc {input.nc} --chunk {wildcards.chunk} "
                          "--out {output} --log {log}")


rule analyse_system:
    """Events, critical mode, D2min, window snapshots with vibrality and c_i(T) -> analysis.nc."""
    input:
        nc=ANALYSED_NC,
        chunks=expand(f"{RES}/seed{{{{seed}}}}/window/chunk{{chunk}}.npz", chunk=range(N_CHUNKS)),
    output:
        f"{RES}/seed{{seed}}/analysis.nc",
    params:
        cfg=cfg_json(),
    log:
        log_path("analyse_system", "seed"),
    benchmark:
        benchmark_path("analyse_system", "seed")
    priority: 20
    # `--resources analysis_jobs=1` keeps one core on the analysis and the others on simulations
    resources:
        analysis_jobs=1,
    threads: 1
    conda:
        CONDA_ENV
    shell:
        with_blas_threads("jampy analyse --config-json {params.cfg} --nc {input.nc} --out {output} --log {log}"
                          + (" --frames {input.chunks}" if N_CHUNKS else ""))


REC_DIR = CFG["records"]["dir"]


if CFG["records"]["enabled"] and TO_COMPUTE:

    rule record:
        """The compact record of one analysed system, meant to be committed (records.dir/seed<K>.nc)."""
        input:
            nc=rules.shear.output.nc,
            analysis=rules.analyse_system.output,
            compress_record=rules.jam.output.record,
        output:
            f"{REC_DIR}/seed{{seed}}.nc",
        wildcard_constraints:
            # only seeds without an analysed record: an existing one is an input, never remade
            seed="|".join(str(s) for s in TO_COMPUTE),
        params:
            cfg=cfg_json(),
            benchmarks=lambda w: record_benchmarks(w.seed, analysed=True),
        log:
            log_path("record", "seed"),
        benchmark:
            benchmark_path("record", "seed")
        priority: 40
        threads: 1
        conda:
            CONDA_ENV
        shell:
            "jampy record --config-json {params.cfg} --nc {input.nc} --analysis {input.analysis} "
            "--compress-record {input.compress_record} --benchmark {params.benchmarks} --out {output} --log {log}"


if CFG["records"]["enabled"] and TO_COMPUTE:

    rule record_simulation:
        """The simulation-stage record of a sheared system (records.dir/seed<K>.simulation.nc): its
        stress-strain series and event plan, committed before the long analysis runs."""
        input:
            nc=rules.shear.output.nc,
            compress_record=rules.jam.output.record,
        output:
            f"{REC_DIR}/seed{{seed}}.simulation.nc",
        wildcard_constraints:
            seed="|".join(str(s) for s in TO_COMPUTE),
        params:
            cfg=cfg_json(),
            benchmarks=lambda w: record_benchmarks(w.seed, analysed=False),
        log:
            log_path("record_simulation", "seed"),
        benchmark:
            benchmark_path("record_simulation", "seed")
        priority: 40
        threads: 1
        conda:
            CONDA_ENV
        shell:
            "jampy record --config-json {params.cfg} --nc {input.nc} --compress-record {input.compress_record} "
            "--benchmark {params.benchmarks} --out {output} --force --log {log}"


if LEAGUE and PLAN.league_to_record:

    rule record_league:
        """A system's league file kept beside its record (records.dir/seed<K>.league.nc, meant to be committed):
        the league table is then built from the records (records.league)."""
        input:
            f"{RES}/seed{{seed}}/league.nc",
        output:
            f"{REC_DIR}/seed{{seed}}.league.nc",
        wildcard_constraints:
            # only seeds without a kept league file: an existing one is an input, never remade
            seed="|".join(str(s) for s in PLAN.league_to_record),
        log:
            log_path("record_league", "seed"),
        benchmark:
            benchmark_path("record_league", "seed")
        priority: 40
        threads: 1
        shell:
            "cp {input} {output} > {log} 2>&1"


rule report:
    """Ensemble curves (ranks.csv, t_opt.csv, ranks_all_events.csv), figures 1-4 and S1-S12, the every-event figure, report.md."""
    input:
        # the run's recorded configuration is refreshed whenever ensemble results are (the run guard reads it)
        run_config=rules.run_config.output,
        analysis=SYSTEM_FILES,
        shear=SHEAR_FILES,
    output:
        report=f"{RES}/report/report.md",
        # report(): `snakemake --report report.html` embeds every figure and table with its caption
        ranks=report(f"{RES}/report/ranks.csv", caption="captions/table.rst", category="Tables"),
        t_opt=report(f"{RES}/report/t_opt.csv", caption="captions/table.rst", category="Tables"),
        systems=report(f"{RES}/report/systems.csv", caption="captions/table.rst", category="Tables"),
        # every figure of the registry with its caption, the run's values filled in (jampy.report.html), in the
        # registry's order, under its section (the paper's numbered: the report sorts by the first label)
        figures=[report(f"{RES}/report/{fig.name}.png", caption=os.path.abspath(f"{RES}/report/captions/{fig.name}.rst"),
                        category=SECTIONS[fig.section], labels=fig.report_labels) for fig in REGISTRY],
        ranks_all_events=report(f"{RES}/report/ranks_all_events.csv", caption="captions/table.rst",
                                category="Tables"),
        # report.md as a page of the HTML report (the headline numbers), and the captions above
        page=report(f"{RES}/report/report.html", caption="captions/report_page.rst", category="Summary",
                    labels={"no.": "1", "page": "report.md: ensemble, results, rank table, configuration"}),
        captions=[f"{RES}/report/captions/{fig.name}.rst" for fig in REGISTRY],
    params:
        cfg=cfg_json(),
        out_dir=lambda wildcards, output: os.path.dirname(output.report),
        # the league table (rule league), linked from report.md when the workflow builds it
        league=f"--league-md {RES}/league/league.md" if LEAGUE else "",
        formats=report_formats_option(),
    log:
        log_path("report"),
    benchmark:
        benchmark_path("report")
    threads: 1
    conda:
        CONDA_ENV
    shell:
        "jampy report --config-json {params.cfg} --analysis {input.analysis} --shear {input.shear} "
        "--out-dir {params.out_dir} {params.league} {params.formats} --log {log}"


rule league_system:
    """League table, one system: every predictor scored on the window snapshots -> league.nc."""
    input:
        nc=ANALYSED_NC,
        analysis=rules.analyse_system.output,
    output:
        f"{RES}/seed{{seed}}/league.nc",
    params:
        cfg=cfg_json(),
    log:
        log_path("league_system", "seed"),
    benchmark:
        benchmark_path("league_system", "seed")
    threads: 1
    conda:
        CONDA_ENV
    shell:
        with_blas_threads("jampy league-system --config-json {params.cfg} --nc {input.nc} --analysis {input.analysis} "
                          "--out {output} --log {log}")


rule league:
    """League table of rearrangement predictors over the ensemble (softness trained here)."""
    input:
        run_config=rules.run_config.output,
        # a records run (records.league): the records and their league files; a league file keeps its window
        # snapshots' coordinates (the softness is evaluated on them); for one without them the system's
        # shear.nc is an input (re-sheared from its packing where results/ lacks it)
        analysis=SYSTEM_FILES,
        league=LEAGUE_FILES,
        shear=PLAN.league_shear,
    output:
        table=report(f"{RES}/league/league.csv", caption="captions/league_table.rst", category="League table"),
        curves=f"{RES}/league/league_curves.csv",
        by_T=f"{RES}/league/league_by_T.csv",
        per_system=f"{RES}/league/league_systems.csv",
        paired=f"{RES}/league/league_paired.csv",
        figure=report(f"{RES}/league/league.png", caption="captions/league.rst", category="League table"),
        md=f"{RES}/league/league.md",
        page=report(f"{RES}/league/league.html", caption="captions/league_page.rst", category="Summary",
                    labels={"no.": "2", "page": "league.md: the league table of predictors"}),
    params:
        cfg=cfg_json(),
        out_dir=lambda wildcards, output: os.path.dirname(output.table),
    log:
        log_path("league"),
    benchmark:
        benchmark_path("league")
    threads: 1
    conda:
        CONDA_ENV
    shell:
        with_blas_threads("jampy league --config-json {params.cfg} --analysis {input.analysis} --league {input.league} "
                          "--shear {input.shear} --out-dir {params.out_dir} --log {log}")
