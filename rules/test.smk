# `snakemake test --cores 2`: the tiny ensemble (tests/config/tiny.yaml) end to end,
# checked by the tests that own results/tiny/ (they run the tiny workflow themselves).


rule test:
    """Run the tiny-ensemble tests: simulation checks, analysis and report plumbing."""
    output:
        touch("results/tiny_tests.passed"),
    log:
        "results/tiny_tests.log",
    benchmark:
        "results/tiny_tests_benchmark.tsv"
    threads: 2
    conda:
        CONDA_ENV
    shell:
        "python -m pytest -q -p no:cacheprovider tests/test_simulation.py > {log} 2>&1"
