# The committed N = 2500 ensemble (config/reproduction.yaml) analysed at certified minima: every frame the
# analysis uses taken from FIRE's end point to a certified local minimum, or shown past an instability
# (analysis.minima: certified; docs/explanation/certified_minima.md). Same packings and shear as the paper-
# protocol records in reproduction/, its own records in reproduction_certified/, so that the two analyses of
# each system are paired by seed (`jampy paired reproduction reproduction_certified`). Merged over config.yaml
# and config/reproduction.yaml:
#   snakemake --cores 2 --configfile config/reproduction.yaml config/reproduction_certified.yaml
# The window is analysed at every 20th AQS step (window_stride 20: 11 snapshots, dense eigensolves a 20th of
# the stride-1 cost) and the lowest eigenfrequencies only where the analysis needs them (spectrum_stride 1000);
# the paired comparison is made at the dgamma both analyses share.
run_name: reproduction_certified
analysis:
  minima: certified
  window_stride: 20
  spectrum_stride: 1000
  frames_per_job: 0
records:
  dir: reproduction_certified
  packings: reproduction
