# Tiny ensemble for CI: outputs under results/tiny/. Merged over config.yaml by
#   snakemake --cores 2 --configfile tests/config/tiny.yaml
run_name: tiny
system:
  n_particles: 32
  n_systems: 2
  seed_start: 1
compression:
  dphi: 2.0e-3
shear:
  dgamma: 1.0e-4
  gamma_final: 0.004
fire:
  timestep: 0.05
