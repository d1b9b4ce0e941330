"""Write the Hertzian potential as a LAMMPS ``pair_style table`` file.

One section per pair of types (``HERTZ_11``, ``HERTZ_12``, ``HERTZ_22``), each
tabulating ``U(r) = eps (1 - r/s)^(5/2)`` and ``F(r) = -dU/dr`` from an inner
distance ``r_min = r_min_fraction * s`` to the contact distance ``s``, where
the table ends (``U = F = 0``), so ``s`` is also the pair cutoff.

Spacing rules (LAMMPS ``pair_style table`` documentation): LAMMPS always
builds its internal tables on a grid uniform in ``r^2``. A file section with
the ``RSQ rlo rhi`` parameter and the same ``N`` as the ``pair_style table``
command is therefore used as is, with no preliminary spline re-interpolation
(LAMMPS recomputes the distances from ``rlo``, ``rhi`` and the index, which is
why jampy writes them with 17 significant digits). With ``spacing = "r"`` the
file is uniform in ``r`` and LAMMPS spline-interpolates it onto its ``r^2``
grid of ``N`` points: an extra approximation, offered only for comparison.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from jampy.physics import potential

SPACINGS = ("rsq", "r")
STYLES = ("linear", "spline", "lookup")


@dataclass(frozen=True)
class TableSpec:
    """Settings of the tabulated Hertzian potential.

    Parameters
    ----------
    n_points : int
        Table length ``N`` (in the file and in ``pair_style table``).
    style : {"linear", "spline", "lookup"}
        LAMMPS interpolation style.
    spacing : {"rsq", "r"}
        Grid of the file: uniform in ``r^2`` (exact, see module docstring) or in ``r``.
    r_min_fraction : float
        Inner table distance in units of the contact distance ``s``; LAMMPS
        stops with "Pair distance < table inner cutoff" below it.
    """

    n_points: int
    style: str
    spacing: str
    r_min_fraction: float

    def __post_init__(self):
        if self.spacing not in SPACINGS:
            raise ValueError(f"table.spacing must be one of {SPACINGS}, got {self.spacing!r}")
        if self.style not in STYLES:
            raise ValueError(f"table.style must be one of {STYLES}, got {self.style!r}")
        if not (0.0 < self.r_min_fraction < 1.0):
            raise ValueError(f"table.r_min_fraction must lie in (0, 1), got {self.r_min_fraction}")
        if self.n_points < 2:
            raise ValueError(f"table.n_points must be >= 2, got {self.n_points}")


def section_name(ti: int, tj: int) -> str:
    """Name of the table section for LAMMPS types ``ti <= tj`` (1-based)."""
    ti, tj = sorted((ti, tj))
    return f"HERTZ_{ti}{tj}"


def grid(s: float, spec: TableSpec) -> np.ndarray:
    """Table distances for contact distance ``s``, as LAMMPS recomputes them."""
    rlo, rhi = spec.r_min_fraction * s, s
    n = spec.n_points
    if spec.spacing == "rsq":
        i = np.arange(n)
        rsq = rlo * rlo + (rhi * rhi - rlo * rlo) * i / (n - 1)
        r = np.sqrt(rsq)
    else:
        r = rlo + (rhi - rlo) * np.arange(n) / (n - 1)
    r[-1] = rhi
    return r


def hertz_columns(r, s: float, eps: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Energy and force columns of the table: ``eps x^2 sqrt(x)`` and ``(5/2) (eps/s) x sqrt(x)``, x = 1 - r/s.

    The same numbers as :func:`jampy.physics.potential.energy` and ``force`` to ~2 ulp, but from the
    correctly rounded IEEE-754 operations alone (``+, -, *, /, sqrt``), never a transcendental function:
    numpy's ``x**2.5`` picks its implementation by CPU (SIMD dispatch, e.g. SVML on AVX-512), so its
    last bit, and with it every LAMMPS trajectory that reads the table, could depend on the machine.
    These columns are the same bits on every IEEE-754 machine.
    """
    r = np.asarray(r, dtype=float)
    x = np.where(r < s, 1.0 - r / s, 0.0)
    root = np.sqrt(x)
    return eps * (x * x * root), 2.5 * eps / s * (x * root)


def write_table(path, spec: TableSpec, *, diameters, eps: float = 1.0) -> dict:
    """Write the table file and return ``{(ti, tj): (section, cutoff)}``.

    Parameters
    ----------
    path : str or Path
        Output file.
    spec : TableSpec
        Resolution, spacing and style.
    diameters : sequence of float
        Diameter of LAMMPS type 1, 2, ... (units of the small diameter).
    eps : float
        Energy scale.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    coeffs = {}
    kw = "RSQ" if spec.spacing == "rsq" else "R"
    lines = [
        "# Hertzian pair potential U = eps (1 - r/s)^(5/2), F = -dU/dr, written by jampy",
        f"# eps = {eps!r}; N = {spec.n_points}; spacing = {spec.spacing}; r_min = {spec.r_min_fraction!r} s",
        "",
    ]
    ntypes = len(diameters)
    for ti in range(1, ntypes + 1):
        for tj in range(ti, ntypes + 1):
            s = float(potential.contact_distance(diameters[ti - 1], diameters[tj - 1]))
            r = grid(s, spec)
            e, f = hertz_columns(r, s, eps)
            # FPRIME: dF/dr at both ends, for LAMMPS' preliminary splines.
            fp = -potential.d2energy(np.array([r[0], r[-1]]), s, eps)
            name = section_name(ti, tj)
            lines.append(name)
            lines.append(
                f"N {spec.n_points} {kw} {r[0]:.17g} {r[-1]:.17g} FPRIME {fp[0]:.17g} {fp[1]:.17g}"
            )
            lines.append("")
            lines.extend(f"{k + 1} {rk:.17g} {ek:.17g} {fk:.17g}" for k, (rk, ek, fk) in enumerate(zip(r, e, f)))
            lines.append("")
            coeffs[(ti, tj)] = (name, s)
    path.write_text("\n".join(lines))
    return coeffs


def pair_commands(table_path, spec: TableSpec, *, diameters) -> list[str]:
    """LAMMPS commands (pair_style and pair_coeff) that use a written table."""
    cmds = [f"pair_style table {spec.style} {spec.n_points}"]
    ntypes = len(diameters)
    for ti in range(1, ntypes + 1):
        for tj in range(ti, ntypes + 1):
            s = float(potential.contact_distance(diameters[ti - 1], diameters[tj - 1]))
            cmds.append(f"pair_coeff {ti} {tj} {table_path} {section_name(ti, tj)} {s!r}")
    return cmds
