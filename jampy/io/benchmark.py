"""Snakemake benchmark files (``benchmarks/<rule>/<job>.tsv``): one tab-separated header and a row per run.

The columns jampy reads are ``s`` (wall seconds) and ``cpu_time`` (CPU seconds) of the last row
(the latest run of the job); the others (memory, I/O) are kept as text.

A job's benchmark holds its last run only. A compression or shear resumed from a checkpoint
(:mod:`jampy.simulate.checkpoint`) therefore writes the cost of the runs killed before it into its
per-step record (compress.tsv, shear.tsv) as one comment line
(:func:`jampy.simulate.checkpoint.cost_line`), read back by :func:`earlier_runs`.
"""

from __future__ import annotations

import csv
from pathlib import Path


#: the comment that starts the line of the earlier runs' cost in a resumed job's record (written by
#: :func:`jampy.simulate.checkpoint.cost_line`, whose layer may not import this one: tests/test_resume_cost.py
#: reads the written line back)
COST_TAG = "# earlier_runs"


def earlier_runs(path) -> dict | None:
    """The cost of the earlier, killed runs of the job that wrote the per-step record ``path`` (its
    :data:`COST_TAG` line): ``{"runs": k, "cpu_s": ..., "wall_s": ...}``, or None for a job that ran uninterrupted."""
    with Path(path).open() as fh:
        for line in fh:
            if line.startswith(COST_TAG):
                f = line.split()
                return {"runs": int(f[2]), "cpu_s": float(f[4]), "wall_s": float(f[6])}
    return None


def last_row(path) -> dict:
    """The last row of a benchmark file as ``{column: text}``; ``{}`` for a file with no row.

    Raises ``OSError`` for a file that cannot be read.
    """
    with Path(path).open() as fh:
        rows = list(csv.DictReader(fh, delimiter="\t"))
    return rows[-1] if rows else {}


def wall_seconds(row: dict) -> float:
    """Wall time of a :func:`last_row` row (s); ``KeyError`` or ``ValueError`` if it has none."""
    return float(row["s"])


def cpu_seconds(row: dict) -> float:
    """CPU time of a :func:`last_row` row (s); ``KeyError`` or ``ValueError`` if it has none."""
    return float(row["cpu_time"])
