# The paper at its own scale: N = 2500 systems with the paper's protocol, analysed one
# by one; each finished system leaves a compact committed record in reproduction/seed<K>.nc
# (docs/results/reproduction.md). Merged over config.yaml:
#   snakemake --cores 2 --configfile config/reproduction.yaml
# The paper's parameters (method.md) except the FIRE time step: config.yaml's FIRE 2.0 at a maximum
# time step of 0.05 (docs/benchmarks/index.md: same packings and event statistics as the paper's HOOMD-like FIRE
# at 0.005) and the extrapolated compression start (docs/benchmarks/index.md, "Extrapolated starts": same
# packings and events at N = 256-1024, 2x less CPU).
run_name: reproduction
system:
  n_particles: 2500
  n_systems: 24
  seed_start: 1
compression:
  dphi: 1.0e-4
  p_target: 0.02
  extrapolate: true
shear:
  dgamma: 1.0e-5
  gamma_final: 0.01
analysis:
  window_stride: 1   # the paper's; 5 moves figures 3-4 per point by up to 1.2 SEM (docs/results/reproduction.md, "Window stride")
  frames_per_job: 10  # each system's 201 window frames in ~20 chunk jobs, each kept when a run stops (no result changes)
  every_event: false
  minima: fire       # FIRE's frames as they stop at shear.f_tol (the paper's); the certified analysis of the same
                     # systems: config/reproduction_certified.yaml
  league:
    enabled: false   # part of the records' analysis hash, kept as it was; a records run builds the league with records.league
records:
  enabled: true
  dir: reproduction
  league: true       # each analysed system's league.nc kept as reproduction/seed<K>.league.nc; the league table from them
