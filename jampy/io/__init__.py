"""File formats, each with one layout definition used for both reading and writing.

:mod:`dump` reads LAMMPS text dumps; :mod:`shear_nc` writes and reads ``shear.nc``
(AMBER-convention trajectory of one system); :mod:`analysis_nc` writes and reads the
per-system ``analysis.nc``; :mod:`export` writes extended-XYZ snapshots for OVITO and ASE. Layouts are documented in docs/outputs.md.
"""
