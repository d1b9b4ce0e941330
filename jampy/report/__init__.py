"""Figures and the report of an ensemble (method.md section 7).

:mod:`figures` holds the registry of the figures (figures 1-4, S1-S12 and the
every-event figure: name, heading, builder, caption) and draws them from the
ensemble summary (PNG, PDF and one CSV per panel), one module per figure under
:mod:`figs` (with the shared style and the snapshot drawing); each caption is one
file under ``captions/``, read by report.md and by ``snakemake --report``;
:mod:`markdown` writes ``report.md`` with the ensemble, the provenance, the
results and every figure with its caption; :mod:`figs.league` draws the predictor
league table. :mod:`build` builds the report and the league table from a run's files (``jampy report``,
``jampy league``), :mod:`from_records` from committed records, and :mod:`records` prints a folder of
records set against the paper (``jampy records``).
"""
