$schema: "https://json-schema.org/draft/2020-12/schema"
title: jampy workflow configuration
description: >
  Every key a user edits. Units are LAMMPS lj units (x-unit: d, eps, tau, or 1 for dimensionless): length = small diameter,
  energy = eps (Hertzian prefactor), mass = 1, time = sqrt(m d^2 / eps).
type: object
additionalProperties: false
required: [run_name, system, compression, shear, fire, table]
properties:
  run_name:
    type: string
    pattern: "^[A-Za-z0-9][A-Za-z0-9_.-]*$"
    maxLength: 100
    description: Name of the run; every output goes under results/<run_name>/.
  system:
    type: object
    additionalProperties: false
    required: [n_particles]
    properties:
      n_particles:
        type: integer
        minimum: 4
        description: N, number of disks per system (even; half small, half large). Paper 2500.
      n_systems:
        type: integer
        minimum: 1
        description: Number of independent systems in the ensemble (required by the workflow). Paper 100.
      seed_start:
        type: integer
        minimum: 0
        default: 1
        description: Systems are seeds seed_start .. seed_start + n_systems - 1 (the Snakemake wildcard).
      phi_initial:
        type: number
        x-unit: "1"
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.6
        description: Area fraction of the random initial state (dimensionless). Paper 0.6.
      diameters:
        type: array
        x-unit: "d"
        items: {type: number, exclusiveMinimum: 0}
        minItems: 2
        maxItems: 2
        default: [1.0, 1.4]
        description: Diameters of the small (type 1) and large (type 2) disks (length). Paper 1.0 and 1.4.
      min_separation:
        type: number
        x-unit: "d"
        exclusiveMinimum: 0
        default: 0.1
        description: Smallest centre distance in the random initial state (length); must exceed the table's inner distance.
  compression:
    type: object
    additionalProperties: false
    properties:
      dphi:
        type: number
        x-unit: "1"
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 1.0e-4
        description: Area-fraction increment per compression step. Paper 1e-4.
      dphi_unjammed:
        x-omit-at-default: true
        type: [number, "null"]
        x-unit: "1"
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: null
        description: "Not the paper's protocol (opt-in speed-up): the increment while the last step's pressure is below p_unjammed (the unjammed regime, where most FIRE iterations are spent); null uses dphi throughout (the paper). docs/benchmarks/index.md, compression protocol, measures its effect on the packings."
      p_unjammed:
        x-omit-at-default: true
        type: number
        x-unit: "eps/d^2"
        exclusiveMinimum: 0
        default: 1.0e-6
        description: Pressure (eps / d^2) below which compression.dphi_unjammed applies, and below which compression.extrapolate keeps its start without the energy test.
      extrapolate:
        x-omit-at-default: true
        type: boolean
        default: false
        description: "Each step starts from the affinely compressed previous minimum plus the previous step's non-affine displacement (scaled by the ratio of the steps), a linear extrapolation of the path of minima; above p_unjammed kept only where it does not raise the energy. The same FIRE and criteria from a closer start; false is the paper (the affine start, config/paper.yaml). On in config.yaml: the packing and event statistics of the affine start at N = 256-1024 (8 seeds each), at 2-2.5x fewer compression FIRE iterations (N = 256-2500; docs/benchmarks/index.md, \"Extrapolated starts\"; docs/results/reproduction.md at N = 2500). Below jamming every non-overlapping configuration is a minimum, so the two starts part from the first steps on and each packing is another minimum of the same random start: the equivalence is of the ensembles, not of each packing. The schema's default stays false, so that a configuration that never named the key keeps its meaning and its hash."
      p_target:
        type: number
        x-unit: "eps/d^2"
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
        x-unit: "eps/d"
        exclusiveMinimum: 0
        default: 1.0e-7
        description: FIRE convergence, rms force per degree of freedom (eps / d). Paper 1e-7.
      e_tol:
        type: number
        x-unit: "eps"
        exclusiveMinimum: 0
        default: 1.0e-10
        description: FIRE convergence, energy change per particle between two tests (eps). Paper 1e-10.
      fire_timestep:
        type: [number, "null"]
        x-unit: "tau"
        exclusiveMinimum: 0
        default: null
        description: Maximum FIRE time step of the compression (time units); null uses fire.timestep. Paper 0.005.
  shear:
    type: object
    additionalProperties: false
    properties:
      dgamma:
        type: number
        x-unit: "1"
        exclusiveMinimum: 0
        default: 1.0e-5
        description: AQS strain step (tilt increment / Ly). Paper 1e-5.
      gamma_final:
        type: number
        x-unit: "1"
        exclusiveMinimum: 0
        default: 0.01
        description: Final strain gamma_f; frames 0 .. round(gamma_final / dgamma). Paper 0.01.
      f_tol:
        type: number
        x-unit: "eps/d"
        exclusiveMinimum: 0
        default: 1.0e-8
        description: FIRE convergence, rms force per degree of freedom (eps / d). Paper 1e-8.
      e_tol:
        type: number
        x-unit: "eps"
        exclusiveMinimum: 0
        default: 1.0e-10
        description: FIRE convergence, energy change per particle between two tests (eps). Paper 1e-10.
      extrapolate:
        x-omit-at-default: true
        type: boolean
        default: false
        description: "Opt-in speed-up, the paper's protocol otherwise: each frame starts from the affinely sheared previous minimum plus the previous frame's non-affine displacement, kept only where it does not raise the energy. The same FIRE and criteria from a closer start; false is the paper (the affine start). docs/benchmarks/index.md, \"Extrapolated starts\", measures its cost and whether the events stay on the same frames (not always: off for frame-faithful event timing)."
      fire_timestep:
        type: [number, "null"]
        x-unit: "tau"
        exclusiveMinimum: 0
        default: null
        description: Maximum FIRE time step of the AQS shear (time units); null uses fire.timestep. Paper 0.005.
  fire:
    type: object
    additionalProperties: false
    properties:
      timestep:
        type: number
        x-unit: "tau"
        exclusiveMinimum: 0
        default: 0.005
        description: Maximum FIRE time step (time units). Paper 0.005 (HOOMD-blue FIRE).
      tmax:
        type: number
        x-unit: "1"
        minimum: 1
        default: 10.0
        description: Ratio of the maximum to the initial FIRE time step (LAMMPS min_modify tmax); the first step is timestep / tmax.
      tmin:
        type: number
        x-unit: "1"
        exclusiveMinimum: 0
        default: 0.02
        description: Ratio of the smallest to the initial FIRE time step (LAMMPS min_modify tmin).
      vdfmax:
        type: integer
        minimum: 0
        default: 2000
        description: FIRE gives up after this many consecutive uphill (P < 0) iterations (LAMMPS min_modify vdfmax); 0 never gives up (HOOMD-blue).
      integrator:
        enum: [eulerimplicit, verlet, leapfrog, eulerexplicit]
        default: eulerimplicit
        description: "FIRE's MD integrator (LAMMPS min_modify integrator): eulerimplicit is FIRE 2.0 (Guenole et al. 2020); verlet is the velocity-Verlet FIRE of Bitzek et al. 2006 and of HOOMD-blue, the paper's code."
      halfstepback:
        type: boolean
        default: true
        description: "FIRE 2.0's half step back of the positions after an uphill (P < 0) step (LAMMPS min_modify halfstepback); HOOMD-blue: false."
      initialdelay:
        type: boolean
        default: true
        description: "Delay time-step growth and shrinking by delaystep iterations at the start of each minimisation (LAMMPS min_modify initialdelay); HOOMD-blue: false."
      delaystep:
        type: integer
        minimum: 0
        default: 20
        description: "Downhill (P > 0) iterations before the time step may grow and alpha shrink (LAMMPS delaystep, FIRE's N_min); HOOMD-blue 5."
      dtgrow:
        type: number
        x-unit: "1"
        exclusiveMinimum: 1
        default: 1.1
        description: Time-step growth factor after delaystep downhill iterations (LAMMPS dtgrow, FIRE's f_inc). HOOMD-blue 1.1.
      dtshrink:
        type: number
        x-unit: "1"
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.5
        description: Time-step factor after an uphill iteration (LAMMPS dtshrink, FIRE's f_dec). HOOMD-blue 0.5.
      alpha0:
        type: number
        x-unit: "1"
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.25
        description: Initial (and reset) velocity-mixing parameter alpha (LAMMPS alpha0, FIRE's alpha_start). HOOMD-blue 0.1.
      alphashrink:
        type: number
        x-unit: "1"
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.99
        description: Factor on alpha after delaystep downhill iterations (LAMMPS alphashrink, FIRE's f_alpha). HOOMD-blue 0.99.
      dmax:
        type: number
        x-unit: "d"
        exclusiveMinimum: 0
        default: 0.1
        description: "Largest displacement of any particle in one FIRE iteration (length; LAMMPS min_modify dmax); HOOMD-blue has no such cap (use a large value)."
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
        x-unit: "1"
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
    additionalProperties: false
    default: {}
    description: Per-system analysis and ensemble statistics (method.md sections 4-6); see docs/reference/outputs.md.
    properties:
      T_max:
        type: integer
        x-unit: "tau"
        minimum: 1
        default: 100
        description: Horizons T = 1 .. T_max (time units) for c_i(T) and T_opt. Paper 100.
      T_report:
        type: array
        x-unit: "tau"
        items: {type: integer, minimum: 1}
        minItems: 1
        uniqueItems: true
        default: [10, 50]
        description: Horizons whose c_i are stored for every particle and reported as <r_c> curves (figures 2, 3).
      window:
        type: number
        x-unit: "1"
        exclusiveMinimum: 0
        default: 0.002
        description: Analysis window before each selected event, dgamma = gamma_r - gamma_p in [0, window]. Paper 0.002.
      window_stride:
        type: integer
        minimum: 1
        default: 1
        description: Analyse every window_stride-th frame of the window (1 = every frame, the paper).
      min_window_snapshots:
        type: integer
        minimum: 1
        default: 2
        description: A system with fewer window snapshots is listed in the report and skipped.
      n_rearrangers:
        type: integer
        minimum: 1
        default: 5
        description: Top 1..n particles by critical-mode participation and by D2min.
      event_threshold:
        type: number
        x-unit: "eps"
        exclusiveMinimum: 0
        default: 1.1e-5
        description: PE drop (eps) of a non-negligible rearrangement. Paper 1.1e-5.
      require_significant_event:
        type: boolean
        default: false
        description: "false (the paper): every system with any PE drop at sigma_xy(t) >= 0 has a selected event, the largest such drop, however small; true: skip (and list) a system whose largest such drop is not above event_threshold."
      d2min_cutoff:
        type: number
        x-unit: "d"
        exclusiveMinimum: 0
        default: 2.0
        description: Neighbour cutoff of D2min (length), neighbours taken in frame t. Paper 2.0.
      n_lowest:
        type: integer
        minimum: 1
        default: 4
        description: Lowest non-translation eigenfrequencies stored for every frame (figure 1).
      spectrum_stride:
        type: integer
        minimum: 1
        default: 1
        description: Compute the lowest eigenfrequencies every spectrum_stride-th frame (always at the event frames t, t+1).
      spectrum_method:
        enum: [sparse, dense]
        default: sparse
        description: "Per-frame lowest eigenfrequencies: shift-invert eigsh (sparse) or the full spectrum (dense); the window frames take theirs from the spectrum of analysis.spectrum."
      spectrum:
        x-omit-at-default: true
        enum: [dense, fast]
        default: dense
        description: "How the window frames get vibrality and c_i(T) (T = 1..T_max). dense: the full eigendecomposition (O(N^3), the reference). fast: jampy.physics.fast_spectrum, the analysis.fast.k_low lowest modes exact (shift-invert Lanczos) plus a Chebyshev expansion of alpha probed by a distance-analysis.fast.distance colouring, with an exact vibrality (forward solves of the pinned sparse LDL^T); each frame's a-posteriori rank-error estimate is stored (spectrum_error) and a frame whose estimate exceeds analysis.fast.rank_tol is redone dense. The event frame t (critical mode, density of states) is always dense. docs/explanation/fast_spectrum.md; measured accuracy and cost in docs/benchmarks/fast_spectrum.md (with the default settings the estimate exceeds 0.005 at intermediate T on N = 2500 frames, so fast frames fall back to dense there; the split estimator, analysis.fast.u_distance, is within 0.006 at every T with k_low 400 but costs about a dense frame)."
      fast:
        x-omit-at-default: true
        type: object
        additionalProperties: false
        default: {k_low: 100, distance: 4, rank_tol: 0.005, u_distance: 0, u_horizon: 15}
        description: "Settings of analysis.spectrum: fast (ignored for dense)."
        properties:
          k_low:
            type: integer
            minimum: 4
            default: 100
            description: Exact lowest modes per frame (translations included).
          distance:
            type: integer
            minimum: 2
            default: 4
            description: Colouring distance (contacts) of the probing; the error estimate repeats it at distance - 1.
          rank_tol:
            type: number
            x-unit: "1"
            exclusiveMinimum: 0
            default: 0.005
            description: Largest a-posteriori normalised-rank error estimate (over particles, T and the vibrality) a fast frame may have; above it the frame is redone dense.
          u_distance:
            type: integer
            minimum: 0
            default: 0
            description: "The split estimator: for T <= analysis.fast.u_horizon probe alpha once more at this longer colouring distance (contacts; about 1.4 T + 1 is accurate, docs/explanation/fast_spectrum.md), with the Chebyshev degree of those horizons only. 0: off."
          u_horizon:
            type: number
            x-unit: tau
            exclusiveMinimum: 0
            default: 15
            description: Largest horizon T of the split estimator's long-distance probing (with analysis.fast.u_distance > 0).
      spearman_top_fraction:
        type: number
        x-unit: "1"
        exclusiveMinimum: 0
        maximum: 1
        default: 0.05
        description: Spearman correlation of critical-mode participation and D2min over this top fraction by D2min. Paper 0.05.
      n_extreme:
        type: integer
        minimum: 1
        default: 10
        description: Highest- and lowest-controllability particles whose mean |e_omega|^2 is stored (figure 2). Paper 10.
      min_contacts:
        type: integer
        minimum: 1
        default: 3
        description: Rattlers have fewer contacts (d + 1 = 3 in 2D), removed iteratively.
      t_opt_ties:
        enum: [first, last, mean, median]
        default: first
        description: "T_opt when several horizons share the highest rank (the paper is silent): the smallest (first, what an argmax gives), the largest, or the mean or median of them. T_opt under every rule and the tied fraction are stored; r_c(T_opt) does not depend on the rule."
      exclude_unstable:
        type: boolean
        default: true
        description: "Leave window snapshots with a negative eigenvalue (omega^2 < 0; sinh-continued alpha, negative vibrality terms) out of the rank curves; they are counted per system either way."
      overlap_modes:
        type: integer
        minimum: 1
        default: 4
        description: Lowest non-trivial modes at frame t whose overlap with the non-affine displacement (t -> t+1) is stored, to check that the critical mode is the one that moves.
      frames_per_job:
        type: integer
        minimum: 0
        default: 0
        description: "0: each system's window frames are diagonalised in its analyse_system job. n > 0: in analyse_window jobs of n frames each (rule analyse_window; a cluster runs one system's window in parallel), read back by analyse_system; the results are identical."
      minima:
        enum: [certified, fire]
        default: certified
        x-omit-at: fire
        description: "Which states of the AQS frames the analysis uses. certified (beyond the paper): every frame of the windows, each event's frame t + 1 and a margin before every non-negligible PE drop is taken from FIRE's end point to a certified local minimum (Newton on the exact sparse Hessian, the gradient flow where Newton is refused; every force component below 1e-12 eps/d, no negative pivot of the pinned Hessian), or shown to have left its basin (past an instability: the event then starts one frame earlier); rule certify writes minima.nc with a certificate per frame (jampy.pipeline.certify). fire: FIRE's frames as they stop at shear.f_tol (the paper's). The flow's step cap is flow_check_steps."
      flow_check_steps:
        type: integer
        minimum: 0
        default: 1000000
        description: "Beyond the paper: is the selected frame t a minimum? The gradient flow (steepest descent at a fixed step below 2/lambda_max, which crosses no barrier) from frame t, up to this many steps: it stops at a minimum, or falls by more than event_threshold (frame t was past the instability, the rearrangement under way, though FIRE met its force criterion), or is undecided at the cap (analysis.nc: frame_t_flow*; per analysed event in all_event_flow*, i.e. every non-negligible one's with analysis.every_event; jampy.physics.gradient_flow). ~0.3 ms per step at N = 2500; 0: not tested. Adds its own attributes and changes no other result, so it is not part of the analysis hash."
      every_event:
        type: boolean
        default: false
        description: "Beyond the paper: analyse every non-negligible event (PE drop > event_threshold with sigma_xy(t) >= 0), each with its own window, not only the largest per system; the curves averaged over events (SEM over systems) are reported next to the selected-event ones. A frame shared by several windows is diagonalised once. Costs up to one window per event."
      window_stops_at_previous_event:
        type: boolean
        default: false
        description: "Every-event analysis: stop each event's window after the previous non-negligible event (false: the full window, as for the selected event)."
      league:
        type: object
        additionalProperties: false
        default: {}
        description: The league table of rearrangement predictors (jampy.pipeline.league; docs/reference/outputs.md, the league table).
        properties:
          enabled:
            type: boolean
            default: true
            description: Run the league-table stage (rules league_system and league) as part of the default target.
          top_fraction:
            type: number
            x-unit: "1"
            exclusiveMinimum: 0
            maximum: 0.5
            default: 0.05
            description: "ROC-AUC and precision: the rearranging set is this top fraction of non-rattlers by D2min over the event, and precision counts the same fraction of highest-scoring particles (chance = top_fraction)."
          soft_spot_modes:
            type: integer
            minimum: 1
            default: 30
            description: "Soft spots (Manning & Liu 2011): participation in this many lowest non-trivial modes."
          softness_mu_max:
            type: number
            x-unit: "d"
            exclusiveMinimum: 0
            default: 3.5
            description: "Learned softness (Cubuk et al. 2015): radial structure functions G_X(i; mu) for mu = 0.5 .. softness_mu_max (length), per neighbour species."
          softness_dmu:
            type: number
            x-unit: "d"
            exclusiveMinimum: 0
            default: 0.1
            description: Spacing of the mu grid of the structure functions (length).
          softness_width:
            type: number
            x-unit: "d"
            exclusiveMinimum: 0
            default: 0.1
            description: Gaussian width L of the structure functions (length).
          softness_C:
            type: number
            x-unit: "1"
            exclusiveMinimum: 0
            default: 1.0
            description: Inverse regularisation strength of the linear softness classifier (scikit-learn LogisticRegression C, features standardised).
  report:
    type: object
    additionalProperties: false
    default: {}
    description: "The ensemble report (rule report, jampy report)."
    properties:
      formats:
        x-omit-at-default: true
        type: array
        items: {type: string, minLength: 1}
        minItems: 1
        uniqueItems: true
        default: [png, pdf]
        description: "File formats of every figure of the report (those matplotlib writes); png is required, since report.md and snakemake --report show the PNGs. A paper figure links its other formats. jampy report --formats overrides it."
  records:
    type: object
    additionalProperties: false
    default: {}
    description: "Compact per-system records meant to be committed (jampy.io.record; docs/results/reproduction.md): a campaign that outlives the machine. The report is then built from the records, and a seed whose analysed record exists is not recomputed."
    properties:
      enabled:
        type: boolean
        default: false
        description: "Write <dir>/seed<K>.nc for every analysed system (rule record) and build the report from the records."
      dir:
        type: string
        minLength: 1
        default: reproduction
        description: "Folder of the records, relative to the working directory (outside results/, so that git can keep them)."
      packings:
        type: [string, "null"]
        minLength: 1
        default: null
        description: "Folder of the kept jammed packings (seed<K>.packing.tar.gz: read for a seed that has one, written after the compression of one that has none); null is records.dir. Point it at another records folder (packings: reproduction) to study other shear or analysis settings on that campaign's packings without copying them: each archive's packing_hash (system, compression, fire, table) must be this run's."
      league:
        type: boolean
        default: false
        description: "Build the league table in a records run: each analysed system's league.nc is kept as <dir>/seed<K>.league.nc (rule record_league), and the league reads the records and those files, which keep the window snapshots' coordinates (only a league file without them needs its system's shear.nc, re-sheared from its kept packing where results/ lacks it). A records run ignores analysis.league.enabled, which is part of the records' analysis hash."
