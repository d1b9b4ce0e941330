"""File formats, each with one layout definition used for both reading and writing.

:mod:`dump` reads LAMMPS text dumps; :mod:`shear_nc` writes and reads ``shear.nc``
(AMBER-convention trajectory of one system); :mod:`analysis_nc` writes and reads the
per-system ``analysis.nc``. Layouts are documented in docs/outputs.md.
"""
