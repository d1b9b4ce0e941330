# jampy default run: a small ensemble that `snakemake --cores 2` finishes on a 2-core
# laptop-class machine (README.md has the timings). Every key is documented in
# jampy/schema/config.schema.yaml and docs/reference/configuration.md. Units: LAMMPS lj (length = small
# diameter, energy = Hertzian eps, mass 1).
run_name: default

system:
  n_particles: 512        # N (even): half diameter 1.0, half 1.4. 512, not 256: at N = 256 only 3 of 8
                          # systems have a PE drop at sigma_xy >= 0 in gamma <= 0.01, at 512 6 of 8
                          # (docs/benchmarks/index.md, rearrangement statistics); the paper has N = 2500
  n_systems: 10           # ensemble size; seeds seed_start .. seed_start + n_systems - 1
  seed_start: 1
  phi_initial: 0.6        # area fraction of the random start
  diameters: [1.0, 1.4]
  min_separation: 0.1     # closest centres in the random start (length)

compression:
  dphi: 1.0e-4            # area-fraction step (paper 1e-4)
  p_target: 0.02          # stop once p > p_target (paper 0.02)
  max_steps: 100000
  f_tol: 1.0e-7           # rms force per dof (paper 1e-7)
  e_tol: 1.0e-10          # energy change per particle between tests (paper 1e-10)
  extrapolate: true       # each step starts from the extrapolated path of minima, not the affine start (paper:
                          # false, config/paper.yaml): the same packing and event statistics at N = 256-1024
                          # (8 seeds each), 2-2.5x fewer compression FIRE iterations (N = 256-2500); each
                          # packing is another minimum of the same start, not the affine start's packing
                          # (docs/benchmarks/index.md, "Extrapolated starts"; docs/results/reproduction.md)

shear:
  dgamma: 1.0e-5          # strain step (paper 1e-5)
  gamma_final: 0.01       # final strain (paper 0.01)
  f_tol: 1.0e-8           # paper 1e-8
  e_tol: 1.0e-10          # paper 1e-10

fire:
  timestep: 0.05          # maximum FIRE time step (paper 0.005: same packings and event statistics
                          # within error at 17x the cost, docs/benchmarks/index.md; config/paper.yaml uses it)
  tmax: 10.0              # first step = timestep / tmax
  tmin: 0.02
  vdfmax: 2000
  check_interval: 100     # iterations between the two energy tests (paper 100)
  max_iterations: 1000000
  rounds: 5
  on_unconverged: fail    # or: flag

table:
  n_points: 100000
  style: spline
  spacing: rsq
  r_min_fraction: 0.05

lammps:
  mpi_ranks: 1

analysis:
  every_event: true       # beyond the paper: every non-negligible event, not only the largest per
                          # system (docs/benchmarks/index.md, "Every event"; ~1.5x the analysis CPU of this run)
