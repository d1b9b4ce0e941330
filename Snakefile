# jampy workflow: jammed 2D Hertzian packings -> AQS shear -> rearrangement prediction.
#   snakemake --cores 2                                   # default config.yaml
#   snakemake --cores 2 --configfile tests/config/tiny.yaml
#   snakemake --profile profiles/slurm --configfile config/paper.yaml
import os
import sys

from jampy import config as jconfig

# config.yaml next to this Snakefile, so that `snakemake -s <repo>/Snakefile -d <elsewhere>` works.
# Parsed by jampy first: a YAML error then names the file, line and column (Snakemake's does not).
# (A broken --configfile is read by Snakemake before this file; `jampy validate FILE` names its line.)
# Each --configfile is read again by jampy: a key given twice there stops the run (Snakemake keeps the last).
jconfig.read_yaml(os.path.join(workflow.basedir, "config.yaml"))
for _overlay in getattr(workflow, "overwrite_configfiles", None) or ():
    jconfig.read_yaml(_overlay)
configfile: os.path.join(workflow.basedir, "config.yaml")

# Validate before anything runs: every error names its key.
CFG = jconfig.validate(config, ensemble=True)
RUN = CFG["run_name"]
RES = f"results/{RUN}"
# no configuration change recomputes or overwrites what the run holds (jampy.io.run_guard)
from jampy.io.run_guard import check_run_directory

check_run_directory(CFG)
# the run's folder must be writable before any job starts (one line, not a failed job later)
from jampy.io.paths import check_output

check_output(RES, option=f"results folder of run {RUN!r}", directory=True, create=False)
# which systems are computed, recorded, unpacked, packed, sheared again for the league; the files the report
# and the league read (jampy.pipeline.run_plan)
from jampy.pipeline.run_plan import league_note, run_plan

PLAN = run_plan(CFG, RES)
if league_note(CFG):
    print(league_note(CFG), file=sys.stderr)
SEEDS, TO_COMPUTE, LEAGUE = PLAN.seeds, PLAN.to_compute, PLAN.league
PACKED, UNPACK, TO_PACK = PLAN.packed, PLAN.unpack, PLAN.to_pack
SYSTEM_FILES, SHEAR_FILES, LEAGUE_FILES = PLAN.system_files, PLAN.shear_files, PLAN.league_files

report: "rules/captions/workflow.rst"

wildcard_constraints:
    seed=r"\d+",
    chunk=r"\d+",

include: "rules/common.smk"
include: "rules/simulation.smk"
include: "rules/analysis.smk"
include: "rules/test.smk"


rule all:
    default_target: True
    input:
        f"{RES}/config.yaml",
        expand(f"{RES}/seed{{seed}}/shear.nc", seed=TO_COMPUTE),
        # every per-system result is a target: a deleted intermediate is remade, and the report after it
        SYSTEM_FILES,
        # records.enabled: each sheared system's simulation record, written before its analysis
        PLAN.simulation_records,
        # ... and its jammed packing, written right after the compression
        expand(PACKING_FILE, seed=TO_PACK),
        f"{RES}/report/report.md",
        f"{RES}/report/report.html",  # with the filled captions: what snakemake --report shows
        [f"{RES}/league/league.md", f"{RES}/league/league.html"] if LEAGUE else [],
        LEAGUE_FILES if LEAGUE else [],


onsuccess:
    run_summary()


onerror:
    run_summary()
