"""The analysis pipeline: one frame -> one system -> the ensemble (method.md sections 4-6).

:mod:`frame` analyses one frame end to end (rattlers, dynamical matrix, spectrum,
vibrality, c_i(T)); :mod:`events` selects rearrangements on per-frame series;
:mod:`system` runs the per-system chain on ``shear.nc`` and writes ``analysis.nc``;
:mod:`ensemble` turns the ``analysis.nc`` files into rank curves and tables.
"""
