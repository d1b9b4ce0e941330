"""The figures of the report, one module per figure (method.md section 7).

:mod:`style` (units, labels, colours, panel letters, saving, per-panel CSVs,
bands), :mod:`select` (which systems and horizons a figure shows),
:mod:`snapshot` (disks in the periodic sheared cell), then :mod:`fig1` ..
:mod:`fig4`, :mod:`figS1` .. :mod:`figS3` (figures S4-S7 and S8-S11 are
figures 3 and 4 for the later rearrangers, S12 a variant of figure 2, built
by those modules). Beyond the paper: :mod:`every_event` (every event against
the selected one) and :mod:`league` (the league table's figure and page).
Every panel is a ``panel_<name>(ax, data, ...)`` that draws plain, already
extracted data and returns the rows it drew; every figure module has a
``build`` and the ``caption_values`` of its caption file; the registry of the
figures, and the public entry, is :mod:`jampy.report.figures`.
"""

import matplotlib

matplotlib.use("Agg")  # before any pyplot import of the figure modules
