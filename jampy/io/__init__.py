"""File formats, each with one layout definition used for both reading and writing.

:mod:`dump` reads LAMMPS text dumps; :mod:`shear_nc` writes and reads ``shear.nc``
(AMBER-convention trajectory of one system); :mod:`analysis_nc` writes and reads the
per-system ``analysis.nc``; :mod:`league_nc` the per-system league-table scores ``league.nc``;
:mod:`window_chunk` the decomposed window frames of ``analyse_window`` jobs; :mod:`record` the
committed per-system records; :mod:`packing` the kept jammed packings; :mod:`benchmark` reads
Snakemake benchmark files; :mod:`paths` the seed of a ``seed<K>`` name and safe output paths;
:mod:`export` writes extended-XYZ snapshots for OVITO and ASE; :mod:`formats` the format version every file carries,
each format's chain of upgrade steps (run by its reader, so that no module outside this package asks how old a file
is), and :mod:`upgrade` rewrites a file at the current version. Layouts are documented in
docs/reference/outputs.md.
"""
