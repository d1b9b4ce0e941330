# The N = 2500 campaign's systems sheared at a tighter FIRE force tolerance: shear.f_tol 1e-10
# instead of the paper's 1e-8 (docs/results/reproduction.md, "Frames that are not minima": at 1e-8 some frames
# that FIRE reports converged are saddles, and three of the selected event frames are among them).
# Same packings as the campaign, read from its folder (records.packings), so nothing is compressed
# again; its own records (reproduction_ftol/). Merged over config.yaml and config/reproduction.yaml:
#   snakemake --cores 2 --resources analysis_jobs=2 \
#     --configfile config/reproduction.yaml config/reproduction_ftol.yaml
# Cost per system: the shear ~5x the campaign's FIRE iterations (docs/benchmarks/index.md, "FIRE force
# tolerance of the shear"), the analysis as the campaign's.
run_name: reproduction_ftol
shear:
  f_tol: 1.0e-10
records:
  dir: reproduction_ftol
  packings: reproduction
