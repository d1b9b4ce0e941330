"""Snakemake benchmark files (``benchmarks/<rule>/<job>.tsv``): one tab-separated header and a row per run.

The columns jampy reads are ``s`` (wall seconds) and ``cpu_time`` (CPU seconds) of the last row
(the latest run of the job); the others (memory, I/O) are kept as text.
"""

from __future__ import annotations

import csv
from pathlib import Path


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
