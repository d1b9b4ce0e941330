"""jampy: jammed 2D Hertzian packings, AQS shear, and rearrangement prediction.

The package follows the pipeline; each layer imports only the layers below it
(checked by tests/test_architecture.py):

=====================  ==========================================================
``jampy.config``       the configuration: schema validation, defaults, hashes
``jampy.log``          the one progress-log format of every job
``jampy.geometry``     periodic sheared box, neighbour search
``jampy.physics``      potential, Hessian, rattlers, D2min, modes, controllability
``jampy.io``           LAMMPS dumps, ``shear.nc``, ``analysis.nc``
``jampy.simulate``     Hertzian table, LAMMPS runtime, create/compress/shear
``jampy.pipeline``     one frame, events, one system, the ensemble
``jampy.report``       figures and ``report.md``
``jampy.commands``     the subcommands' arguments, write rules and handlers
``jampy.cli``          the ``jampy`` command (what the Snakemake rules call)
=====================  ==========================================================
"""

#: the release (semver); the package metadata reads it (pyproject.toml), CHANGELOG.md and CITATION.cff name it
__version__ = "0.2.0"


def __getattr__(name):
    """``jampy.load_ensemble`` without importing the pipeline at ``import jampy``."""
    if name == "load_ensemble":
        from jampy.pipeline.ensemble import load_ensemble

        return load_ensemble
    raise AttributeError(f"module 'jampy' has no attribute {name!r}")
