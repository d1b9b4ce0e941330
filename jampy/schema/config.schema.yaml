$schema: "https://json-schema.org/draft/2020-12/schema"
title: jampy workflow configuration
description: >
  Every key a user edits. Units are LAMMPS lj units: length = small diameter,
  energy = eps (Hertzian prefactor), mass = 1, time = sqrt(m d^2 / eps).
type: object
additionalProperties: false
required: [run_name, system, compression, shear, fire, table]
properties:
  run_name:
    type: string
    pattern: "^[A-Za-z0-9_.-]+$"
    description: Name of the run; every output goes under results/<run_name>/.
  system:
    type: object
    additionalProperties: false
    required: [n_particles, n_systems]
    properties:
      n_particles:
        type: integer
        minimum: 4
        description: N, number of disks per system (even; half small, half large). Paper 2500.
      n_systems:
        type: integer
        minimum: 1
        description: Number of independent systems in the ensemble. Paper 100.
      seed_start:
        type: integer
        minimum: 0
        default: 1
        description: Systems are seeds seed_start .. seed_start + n_systems - 1 (the Snakemake wildcard).
      phi_initial:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.6
        description: Area fraction of the random initial state (dimensionless). Paper 0.6.
      diameters:
        type: array
        items: {type: number, exclusiveMinimum: 0}
        minItems: 2
        maxItems: 2
        default: [1.0, 1.4]
        description: Diameters of the small (type 1) and large (type 2) disks (length). Paper 1.0 and 1.4.
      min_separation:
        type: number
        exclusiveMinimum: 0
        default: 0.1
        description: Smallest centre distance in the random initial state (length); must exceed the table's inner distance.
  compression:
    type: object
    additionalProperties: false
    properties:
      dphi:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 1.0e-4
        description: Area-fraction increment per compression step. Paper 1e-4.
      p_target:
        type: number
        exclusiveMinimum: 0
        default: 0.02
        description: Compression stops after the first step whose pressure exceeds p_target (eps / d^2). Paper 0.02.
      max_steps:
        type: integer
        minimum: 1
        default: 100000
        description: The job fails if p_target is not exceeded after this many steps.
      f_tol:
        type: number
        exclusiveMinimum: 0
        default: 1.0e-7
        description: FIRE convergence, rms force per degree of freedom (eps / d). Paper 1e-7.
      e_tol:
        type: number
        exclusiveMinimum: 0
        default: 1.0e-10
        description: FIRE convergence, energy change per particle between two tests (eps). Paper 1e-10.
  shear:
    type: object
    additionalProperties: false
    properties:
      dgamma:
        type: number
        exclusiveMinimum: 0
        default: 1.0e-5
        description: AQS strain step (tilt increment / Ly). Paper 1e-5.
      gamma_final:
        type: number
        exclusiveMinimum: 0
        default: 0.01
        description: Final strain gamma_f; frames 0 .. round(gamma_final / dgamma). Paper 0.01.
      f_tol:
        type: number
        exclusiveMinimum: 0
        default: 1.0e-8
        description: FIRE convergence, rms force per degree of freedom (eps / d). Paper 1e-8.
      e_tol:
        type: number
        exclusiveMinimum: 0
        default: 1.0e-10
        description: FIRE convergence, energy change per particle between two tests (eps). Paper 1e-10.
  fire:
    type: object
    additionalProperties: false
    properties:
      timestep:
        type: number
        exclusiveMinimum: 0
        default: 0.005
        description: Maximum FIRE time step (time units). Paper 0.005 (HOOMD-blue FIRE).
      tmax:
        type: number
        minimum: 1
        default: 10.0
        description: Ratio of the maximum to the initial FIRE time step (LAMMPS min_modify tmax); the first step is timestep / tmax.
      tmin:
        type: number
        exclusiveMinimum: 0
        default: 0.02
        description: Ratio of the smallest to the initial FIRE time step (LAMMPS min_modify tmin).
      vdfmax:
        type: integer
        minimum: 1
        default: 2000
        description: FIRE gives up after this many consecutive uphill (P < 0) iterations (LAMMPS min_modify vdfmax).
      check_interval:
        type: integer
        minimum: 1
        default: 100
        description: Iterations between the two energy tests of the convergence criterion. Paper 100.
      max_iterations:
        type: integer
        minimum: 1
        default: 1000000
        description: Iteration cap of one LAMMPS minimize call.
      rounds:
        type: integer
        minimum: 1
        default: 5
        description: How often minimise-then-test is tried before a state counts as not converged.
      on_unconverged:
        enum: [fail, flag]
        default: fail
        description: "fail: a minimisation that misses the criteria stops the job with a message naming system, step and force; flag: it is recorded (converged = 0) and the run goes on."
  table:
    type: object
    additionalProperties: false
    properties:
      n_points:
        type: integer
        minimum: 100
        maximum: 10000000
        default: 100000
        description: Length N of the Hertzian table, per pair type.
      style:
        enum: [linear, spline, lookup]
        default: spline
        description: LAMMPS pair_style table interpolation.
      spacing:
        enum: [rsq, r]
        default: rsq
        description: "rsq: grid uniform in r^2, used by LAMMPS as is; r: uniform in r, spline-resampled by LAMMPS."
      r_min_fraction:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.05
        description: Inner table distance as a fraction of the contact distance.
  lammps:
    type: object
    additionalProperties: false
    default: {}
    properties:
      mpi_ranks:
        type: integer
        minimum: 1
        default: 1
        description: MPI ranks per LAMMPS job (the rule's threads); results then differ from serial in round-off.
  analysis:
    type: object
    description: Analysis settings (see README); validated by jampy.analysis_config.
    default: {}
