# The paper's parameters (Teich, Kim & Bassett; method.md): 100 systems of N = 2500,
# dphi = 1e-4 to p = 0.02, AQS steps of 1e-5 to 0.01, FIRE maximum time step 0.005 with
# f_tol 1e-7 / 1e-8 and E_tol 1e-10 tested every 100 iterations. Merged over config.yaml:
#   snakemake --profile profiles/slurm --configfile config/paper.yaml
run_name: paper
system:
  n_particles: 2500
  n_systems: 100
  seed_start: 1
  phi_initial: 0.6
  diameters: [1.0, 1.4]
compression:
  dphi: 1.0e-4
  p_target: 0.02
  f_tol: 1.0e-7
  e_tol: 1.0e-10
shear:
  dgamma: 1.0e-5
  gamma_final: 0.01
  f_tol: 1.0e-8
  e_tol: 1.0e-10
fire:
  timestep: 0.005
  check_interval: 100
