"""jampy: jammed 2D Hertzian packings, AQS shear, and rearrangement prediction.

The simulation half drives LAMMPS (``lammps_inputs/``) through Snakemake; the
analysis half (this package) computes D2min, rattlers, the dynamical matrix,
its normal modes, vibrality and per-particle average controllability.
"""

__version__ = "0.1.0"
