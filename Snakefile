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
SEEDS = jconfig.seeds(CFG)
# records.enabled: a seed whose analysed record exists (committed, docs/results/reproduction.md) is not recomputed
from jampy.pipeline import record as jrecord

if CFG["records"]["enabled"]:
    RECORDED = jrecord.recorded_seeds(CFG)
else:
    RECORDED = []
TO_COMPUTE = [s for s in SEEDS if s not in RECORDED]
# the league table: in a records run with records.league, from the records and their league files
# (records.dir/seed<K>.league.nc, which keep the window coordinates; the shear.nc of a system whose league
# file keeps none); a records run ignores analysis.league.enabled
LEAGUE = jconfig.builds_league(CFG)
if CFG["records"]["enabled"] and CFG["analysis"]["league"]["enabled"] and not LEAGUE:
    print("jampy: records.enabled: the league table is built only with records.league: true", file=sys.stderr)
# records.enabled: a jammed packing kept in records.packings (records.dir unless set; seed<K>.packing.tar.gz)
# stands in for the compression of a seed whose jammed.data is not here (rule unpack); the others' packings
# are written after their jam.
# With the league, a recorded seed whose league file is missing or keeps no window coordinates needs its
# shear.nc again: it too is unpacked and sheared.
from jampy.io import league_nc

if CFG["records"]["enabled"]:
    RESHEAR = [s for s in RECORDED if LEAGUE and (not jrecord.record_path(CFG, s, "league").exists()
                                                  or league_nc.needs_shear(jrecord.record_path(CFG, s, "league")))]
    PACKED = [s for s in TO_COMPUTE + RESHEAR if jrecord.packing_path(CFG, s).exists()]
    # a packed seed's jammed.data is restored by rule unpack where it is missing; where it is here (an earlier
    # invocation's unpack) it is a source file no rule remakes, and one that is not the archive's stops the run
    UNPACK = jrecord.seeds_to_unpack(CFG, RES, PACKED)
    TO_PACK = [s for s in TO_COMPUTE if s not in PACKED]
else:
    PACKED, UNPACK, TO_PACK = [], [], []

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
        [f"{CFG['records']['dir']}/seed{s}.simulation.nc" for s in TO_COMPUTE] if CFG["records"]["enabled"] else [],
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
