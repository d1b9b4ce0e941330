"""The CSV tables of a run: ``report/*.csv`` (ranks, t_opt, every-event ranks, systems, one per figure
panel) and ``league/*.csv``, in one dialect.

A header row of column names, then one row per record; floats written with 10 significant digits
(``%.10g``, round-trips the SEMs and ranks to far below their statistical error), NaN as ``nan``,
other values as ``str``. Files are written atomically (:func:`jampy.io.paths.atomic`): a reader never
sees a half-written table. Read them with ``csv.DictReader``, pandas or any spreadsheet.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from jampy.io.paths import atomic


def write_csv(path, rows, columns=None) -> Path:
    """Write ``rows`` (dicts) to ``path`` with the header ``columns`` (default: the first row's keys)."""
    path = Path(path)
    columns = columns or (list(rows[0]) if rows else [])
    with atomic(path) as tmp, tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.10g}" if isinstance(v, (float, np.floating)) else v) for k, v in r.items()})
    return path
