"""Figures and the report of an ensemble (method.md section 7).

:mod:`figures` draws figures 1-4 and S1-S4 from the ensemble summary (PNG, PDF and
one CSV per panel); :mod:`markdown` writes ``report.md`` with the ensemble, the
provenance, the results and every figure with its caption.
"""
