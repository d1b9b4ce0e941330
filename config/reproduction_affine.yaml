# REPRODUCTION.md, "Extrapolated start against the affine start at N = 2500" (issue 22, item 3):
# campaign seeds compressed again from the same random start with the paper's affine compression
# start (compression.extrapolate: false), everything else as config/reproduction.yaml, so that the
# packings and their shear can be compared seed by seed with the campaign's records:
#   snakemake reproduction_affine/seed21.simulation.nc reproduction_affine/seed22.simulation.nc \
#     --cores 1 --configfile config/reproduction.yaml config/reproduction_affine.yaml
#   python benchmarks/bench_extrapolate_records.py reproduction reproduction_affine
# Merged over config.yaml and config/reproduction.yaml (give both, in this order).
run_name: reproduction_affine
system:
  n_systems: 2
  seed_start: 21
compression:
  extrapolate: false
records:
  dir: reproduction_affine
  league: false
