# Tiny ensemble for CI: outputs under results/tiny/. An overlay, not a configuration alone: it sets only
# the keys that differ from config.yaml and is merged over it, by
#   snakemake --cores 2 --configfile tests/config/tiny.yaml
#   jampy validate config.yaml tests/config/tiny.yaml
# Too small for physics; large strain steps so that most systems have events: 2 of its 3 systems have a
# selected event, seed 3 none (so the tests see a skipped system too; tests/test_disk.py checks this line).
run_name: tiny
system:
  n_particles: 48
  n_systems: 3
  seed_start: 1
compression:
  dphi: 2.0e-3
  extrapolate: false  # the affine start: these packings are the fixture every tiny test knows
                      # (test_simulation.py checks the extrapolated start's minima)
shear:
  dgamma: 2.0e-4
  gamma_final: 0.03
fire:
  timestep: 0.05
analysis:
  window: 0.002
  league:
    softness_mu_max: 2.5  # the tiny box (N = 48) is too small for the default 3.5
  every_event: true       # exercised by the tests (tests/test_every_event.py)
  minima: fire            # FIRE's frames, the analysis the fingerprint fixture holds; tests/test_certify.py runs
                          # the certified minima (the default) on the same systems
report:
  formats: [png]          # CI time: the PDFs double the report's drawing; tests/test_figures.py writes them
