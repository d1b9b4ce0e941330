"""The written Hertzian table, as LAMMPS interpolates it, against the analytic form.

LAMMPS' own ``pair_write`` evaluates the pair style at arbitrary distances, so
these tests check what the simulations actually use, off the table grid.
"""

import numpy as np
import pytest

from jampy.physics import potential
from jampy.simulate import lammps_env
from jampy.simulate.table import grid, pair_commands, write_table


def _spec(**kw):
    """The schema's default table settings (defaults live only there), with some replaced."""
    import dataclasses

    from jampy import config as _jc
    from jampy.simulate.runner import table_spec as _ts

    cfg = _jc.validate({"run_name": "t", "system": {"n_particles": 64}, "compression": {}, "shear": {}, "fire": {},
                        "table": {}})
    return dataclasses.replace(_ts(cfg), **kw)


DIAM = (1.0, 1.4)  # the paper's diameters (method.md section 1), explicit as the table writer requires


# Largest force error of the default table (spline, N = 100000, rsq) anywhere in
# [0.5 s, s), contact included (measured 1.3e-9, in the last bins before contact,
# where F ~ (1 - r/s)^(3/2) has an unbounded second derivative): a fifth of the
# shear f_tol = 1e-8 (rms force per dof), so the table cannot decide whether a
# state meets the paper's criterion.
DEFAULT_FORCE_ATOL = 2e-9
# Energy error (measured 8e-16): far below E_tol = 1e-10 and the event threshold 1.1e-5.
DEFAULT_ENERGY_ATOL = 1e-13
# Relative force error away from contact (overlap > 1 %; measured ~1e-15): cubic
# splines on 1e5 points are exact to round-off where the force is smooth.
DEFAULT_FORCE_RTOL_BULK = 1e-11


def lammps_pair_write(tmp_path, spec, ti, tj, r_lo, r_hi, n=20011):
    tf = tmp_path / "h.table"
    write_table(tf, spec, diameters=DIAM)
    lmp = lammps_env.lammps()
    lmp.commands_string(
        "units lj\ndimension 2\natom_style atomic\n"
        "region b block 0 10 0 10 -0.5 0.5\ncreate_box 2 b\nmass * 1\n"
    )
    lmp.commands_list(pair_commands(tf, spec, diameters=DIAM))
    out = tmp_path / f"pw_{ti}{tj}_{r_lo:.6f}.txt"
    lmp.command(f"pair_write {ti} {tj} {n} r {r_lo!r} {r_hi!r} {out} T")
    lmp.close()
    a = np.loadtxt(out, skiprows=5)
    return a[:, 1], a[:, 2], a[:, 3]


@pytest.mark.parametrize("ti, tj, s", [(1, 1, 1.0), (1, 2, 1.2), (2, 2, 1.4)])
def test_default_table_matches_analytic(tmp_path, ti, tj, s):
    spec = _spec()
    assert spec.n_points == 100000 and spec.style == "spline" and spec.spacing == "rsq"
    r, e, f = lammps_pair_write(tmp_path, spec, ti, tj, 0.5 * s, s * (1 - 1e-12))
    ea, fa = potential.energy(r, s), potential.force(r, s)
    np.testing.assert_allclose(f, fa, rtol=0, atol=DEFAULT_FORCE_ATOL)
    np.testing.assert_allclose(e, ea, rtol=0, atol=DEFAULT_ENERGY_ATOL)
    bulk = (1 - r / s) > 1e-2
    np.testing.assert_allclose(f[bulk], fa[bulk], rtol=DEFAULT_FORCE_RTOL_BULK, atol=0)


def test_default_table_near_contact(tmp_path):
    """Overlaps 1e-9 .. 1e-3, where (1 - r/s)^(3/2) is steep in relative terms."""
    s = 1.2
    r, e, f = lammps_pair_write(tmp_path, _spec(), 1, 2, s * (1 - 1e-3), s * (1 - 1e-9), n=5001)
    fa = potential.force(r, s)
    np.testing.assert_allclose(f, fa, rtol=0, atol=DEFAULT_FORCE_ATOL)
    # and the table is zero beyond contact (no spurious tail)
    assert potential.force(s * (1 + 1e-9), s) == 0.0


@pytest.mark.parametrize("spec", [_spec(n_points=2000), _spec(n_points=20000, style="linear")])
def test_coarser_tables_are_detectably_worse(tmp_path, spec):
    """The checks above can fail: coarser or linear tables miss the force tolerance near contact."""
    s = 1.0
    r, e, f = lammps_pair_write(tmp_path, spec, 1, 1, s * (1 - 1e-3), s * (1 - 1e-10))
    assert np.abs(f - potential.force(r, s)).max() > 5 * DEFAULT_FORCE_ATOL


def test_rsq_grid_is_what_lammps_recomputes(tmp_path):
    """File distances equal rlo^2 + i (rhi^2 - rlo^2)/(N-1) to round-off, so LAMMPS'
    RSQ recomputation assigns each value to its own distance."""
    spec = _spec(n_points=1001)
    write_table(tmp_path / "t.table", spec, diameters=DIAM)
    lines = (tmp_path / "t.table").read_text().splitlines()
    start = lines.index("HERTZ_22") + 3
    data = np.array([ln.split() for ln in lines[start : start + spec.n_points]], dtype=float)
    rsq = data[:, 1] ** 2
    np.testing.assert_allclose(np.diff(rsq), (1.4**2 - (0.05 * 1.4) ** 2) / 1000, rtol=1e-9)
    np.testing.assert_array_equal(data[:, 1], grid(1.4, spec))
    np.testing.assert_allclose(data[:, 3], potential.force(data[:, 1], 1.4), rtol=1e-15)


def test_spec_rejects_bad_values():
    with pytest.raises(ValueError, match="spacing"):
        _spec(spacing="log")
    with pytest.raises(ValueError, match="r_min_fraction"):
        _spec(r_min_fraction=1.0)


#: x^2 sqrt(x) and x sqrt(x) round three and two times: within 2 ulp (relative 2 x 2^-52 ~ 4.4e-16) of the
#: correctly rounded x^2.5, x^1.5 (measured 2.2e-16 against mpmath)
BASIC_OPS_RTOL = 4.5e-16


def test_table_columns_are_the_same_bits_on_every_machine(tmp_path):
    """The written energies and forces are what scalar IEEE-754 arithmetic (Python floats and math.sqrt,
    no SIMD, no transcendental function) gives for every grid point, bit for bit: nothing in the table
    depends on numpy's CPU-dispatched power. And they are the Hertzian law: the powers of x within 2 ulp of
    mpmath's."""
    import math

    import mpmath

    spec = _spec()
    tf = tmp_path / "h.table"
    write_table(tf, spec, diameters=DIAM)
    sections = tf.read_text().split("HERTZ_")[1:]
    assert len(sections) == 3
    mpmath.mp.prec = 120
    for sec, s in zip(sections, (1.0, 1.2, 1.4)):
        rows = np.array([[float(w) for w in ln.split()[1:]] for ln in sec.splitlines()[3:] if ln.strip()])
        assert len(rows) == spec.n_points
        pick = np.r_[0:50, len(rows) - 50:len(rows), 1000:len(rows):997]  # both ends and a sweep
        for r, e, f in rows[pick]:
            x = 1.0 - r / s if r < s else 0.0
            root = math.sqrt(x)
            assert e == x * x * root and f == 2.5 / s * (x * root), (s, r)
            xm = mpmath.mpf(x)  # the powers of the same x (1 - r/s itself rounds alike in every method)
            assert abs(e - float(xm**2.5)) <= BASIC_OPS_RTOL * abs(e)
            assert abs(f - float(mpmath.mpf(2.5) / s * xm**1.5)) <= BASIC_OPS_RTOL * abs(f)
