"""A numeric fingerprint of a run's outputs, to show that a code change left them unchanged.

Every numeric variable of every ``shear.nc`` and ``analysis.nc`` and every numeric
column of the report CSVs is summarised by its shape, count of finite values, sum,
sum of squares and first/last finite values. Two runs of the same configuration on
the same LAMMPS build agree to round-off; a changed event, rank or packing changes
these numbers at O(1). Written by ``python tests/_fingerprint.py results/tiny``.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import netCDF4
import numpy as np


def _summ(a) -> list:
    a = np.ma.filled(np.ma.asarray(a, dtype=float), np.nan).ravel()
    f = a[np.isfinite(a)]
    if len(f) == 0:
        return [int(a.size), 0, 0.0, 0.0, 0.0, 0.0]
    return [int(a.size), int(len(f)), float(f.sum()), float((f * f).sum()), float(f[0]), float(f[-1])]


def fingerprint(run_dir, files=None) -> dict:
    """Summaries of every numeric netCDF variable and key attribute of the run's ``seed*/*.nc`` and of
    every report CSV column; ``files`` (names such as ``("shear.nc", "analysis.nc")``): those netCDF
    files of every system only, and no report."""
    run_dir = Path(run_dir)
    out = {}
    for nc_path in sorted(run_dir.glob("seed*/*.nc")):
        if files is not None and nc_path.name not in files:
            continue
        with netCDF4.Dataset(nc_path) as nc:
            for name, v in nc.variables.items():
                if getattr(v.dtype, "kind", "") in tuple("fiu"):
                    out[f"{nc_path.parent.name}/{nc_path.name}:{name}"] = _summ(v[:])
            for att in ("status", "event_frame", "omega_c", "spearman", "n_events_qualifying"):
                if att in nc.ncattrs():
                    val = getattr(nc, att)
                    out[f"{nc_path.parent.name}/{nc_path.name}@{att}"] = val if isinstance(val, str) else float(val)
    for csv_path in sorted((run_dir / "report").glob("*.csv")) if files is None else ():
        with csv_path.open() as fh:
            rows = list(csv.DictReader(fh))
        if not rows:
            continue
        for col in rows[0]:
            try:
                vals = np.array([float(r[col]) if r[col] not in ("", "nan") else np.nan for r in rows])
            except ValueError:
                continue
            out[f"report/{csv_path.name}:{col}"] = _summ(vals)
    return out


def compare(a: dict, b: dict, *, rtol: float, atol: float) -> list[str]:
    """Differences of ``b`` from the reference ``a`` (empty if equal within the tolerances).

    Every entry of the reference must be in ``b`` with the same value; entries only in ``b``
    (a column or variable added since the reference was recorded) are not differences.
    """
    diffs = [f"{k}: missing" for k in sorted(set(a) - set(b))]
    for k in sorted(set(a) & set(b)):
        x, y = a[k], b[k]
        if isinstance(x, str) or isinstance(y, str):
            if x != y:
                diffs.append(f"{k}: {x!r} != {y!r}")
        elif not np.allclose(np.asarray(x, float), np.asarray(y, float), rtol=rtol, atol=atol, equal_nan=True):
            diffs.append(f"{k}: {x} != {y}")
    return diffs


if __name__ == "__main__":
    json.dump(fingerprint(sys.argv[1]), sys.stdout, indent=0, sort_keys=True)
