# docs/results/reproduction.md, "The extrapolated compression start":
# campaign seeds compressed again from the same random start with the paper's affine compression
# start (compression.extrapolate: false), every other simulation key as config/reproduction.yaml
# (tests/test_config.py checks it), so that the packings and their shear can be compared seed by
# seed with the campaign's records:
#   snakemake reproduction_affine/seed21.simulation.nc reproduction_affine/seed22.simulation.nc \
#     --cores 1 --configfile config/reproduction_affine.yaml
#   jampy records reproduction --against reproduction_affine
# The targets above are the simulation records only (the comparison is of the packings, the
# stress-strain series and the events); without targets the two systems are analysed as the campaign's.
run_name: reproduction_affine
system:
  n_particles: 2500
  n_systems: 2
  seed_start: 21
compression:
  dphi: 1.0e-4
  p_target: 0.02
  extrapolate: false
shear:
  dgamma: 1.0e-5
  gamma_final: 0.01
analysis:
  window_stride: 1
  frames_per_job: 10
  every_event: false
  minima: fire       # FIRE's frames as they stop at shear.f_tol (the paper's)
  league:
    enabled: false
records:
  enabled: true
  dir: reproduction_affine
