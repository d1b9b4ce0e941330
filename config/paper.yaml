# The paper's parameters (Teich, Kim & Bassett; method.md): 100 systems of N = 2500,
# dphi = 1e-4 to p = 0.02, AQS steps of 1e-5 to 0.01, HOOMD-blue FIRE with maximum time step
# 0.005, f_tol 1e-7 / 1e-8 and E_tol 1e-10 tested every 100 iterations. Merged over config.yaml:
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
  extrapolate: false   # the paper's affine start of every step (config.yaml extrapolates)
shear:
  dgamma: 1.0e-5
  gamma_final: 0.01
  f_tol: 1.0e-8
  e_tol: 1.0e-10
fire:
  # HOOMD-blue v2's FIRE (Bitzek et al. 2006), the paper's minimiser, as close as LAMMPS gets
  # (docs/explanation/numerics.md, "Which FIRE, and which time step"); docs/benchmarks/index.md finds the same packings and event statistics as the
  # default FIRE 2.0 at N = 256, but this is the faithful setting for a reproduction.
  timestep: 0.005
  integrator: verlet
  halfstepback: false
  initialdelay: false
  delaystep: 5
  dtgrow: 1.1
  dtshrink: 0.5
  alpha0: 0.1
  alphashrink: 0.99
  tmax: 10.0
  tmin: 1.0e-8
  dmax: 100.0
  vdfmax: 0
  check_interval: 100
analysis:
  # one system's 201 window frames in 11 analyse_window jobs of <= 20 (~7 min each at N = 2500)
  frames_per_job: 20
  # the paper's analysis: the largest event per system (true adds one window per further event)
  every_event: false
  minima: fire       # FIRE's frames as they stop at shear.f_tol (the paper's)
