"""The analysis pipeline: one frame -> one system -> the ensemble (method.md sections 4-6).

:mod:`frame` analyses one frame end to end (rattlers, dynamical matrix, spectrum,
vibrality, c_i(T)); :mod:`events` selects rearrangements on per-frame series;
:mod:`system` runs the per-system chain on ``shear.nc`` and writes ``analysis.nc``;
:mod:`ensemble` turns the ``analysis.nc`` files into rank curves and tables;
:mod:`league` scores every predictor of :data:`jampy.physics.predictors.REGISTRY` (``league.nc``,
``league.csv``); :mod:`record` makes the committed per-system records; :mod:`status` tells how far a
run is; :mod:`estimate` and :mod:`stride` model and measure its cost. :mod:`run_plan` decides which
systems, packings and files a workflow run needs; :mod:`jobs` is each rule's job (its inputs checked, the
computation, its log); :mod:`run_config` merges the configuration files a user names; :mod:`snapshots`
writes frames for other programs (``jampy export``, ``jampy frame``).
"""
