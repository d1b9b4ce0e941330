"""Shared pytest fixtures for the jampy test suite."""

# ---------------------------------------------------------------------------
# BEGIN packing fixtures (owner: neighbors/hessian/rattlers/d2min tests).
# Jammed 2D bidisperse Hertzian packings made by tests/fixtures/make_packings.py
# (see its docstring for the protocol). Other fixtures go outside this block.
# ---------------------------------------------------------------------------
import os
from dataclasses import dataclass, field

import numpy as np
import pytest

from jampy.geometry.box import Box

FIXTURE_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fixtures")

#: fixture name -> file. p = 0.02 unless stated; the p = 1e-3 ones contain rattlers.
PACKING_FILES = {
    "n32": "packing_N32_gamma0.00.npz",
    "n32_sheared": "packing_N32_gamma0.03.npz",
    "n128": "packing_N128_gamma0.00.npz",
    "n128_sheared": "packing_N128_gamma0.03.npz",
    "n128_lowp": "packing_N128_p0.001_gamma0.00.npz",
    "n128_lowp_sheared": "packing_N128_p0.001_gamma0.03.npz",
}


@dataclass
class Packing:
    """A stored packing: ``positions`` (N, 2), ``diameters`` (N,), ``box``,
    ``meta`` (pressure, sigma_xy, energy, max_force, n_rattlers,
    min_nonzero_eig, seed, gamma, p_target, ... as Python scalars)."""

    name: str
    positions: np.ndarray
    diameters: np.ndarray
    box: Box
    meta: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.positions)


_CACHE = {}


def load_packing(key: str) -> Packing:
    """Load a packing by its key in :data:`PACKING_FILES` (fresh array copies)."""
    if key not in _CACHE:
        with np.load(os.path.join(FIXTURE_DIR, PACKING_FILES[key])) as z:
            _CACHE[key] = {k: z[k].copy() for k in z.files}
    z = _CACHE[key]
    meta = {k: v.item() for k, v in z.items() if k not in ("positions", "diameters")}
    box = Box(float(z["lx"]), float(z["ly"]), float(z["xy"]))
    return Packing(key, z["positions"].copy(), z["diameters"].copy(), box, meta)


@pytest.fixture
def packing_n32():
    return load_packing("n32")


@pytest.fixture
def packing_n32_sheared():
    return load_packing("n32_sheared")


@pytest.fixture
def packing_n128():
    return load_packing("n128")


@pytest.fixture
def packing_n128_sheared():
    return load_packing("n128_sheared")


@pytest.fixture
def packing_n128_lowp():
    return load_packing("n128_lowp")


@pytest.fixture
def packing_n128_lowp_sheared():
    return load_packing("n128_lowp_sheared")


@pytest.fixture(params=sorted(PACKING_FILES))
def jammed_packing(request):
    """Every stored packing in turn (parametrised by key)."""
    return load_packing(request.param)


# ---------------------------------------------------------------------------
# END packing fixtures
# ---------------------------------------------------------------------------


# ---------------------------------------------------------------------------
# The tiny ensemble, run once per session (results/tiny is owned by the tests).
# ---------------------------------------------------------------------------
import shutil  # noqa: E402
import subprocess  # noqa: E402

from _tiny import ROOT, TINY, WORK, snakemake, tiny_config  # noqa: E402


@pytest.fixture(scope="session")
def tiny_run():
    """Run the tiny ensemble from scratch in the session's scratch directory (never in the repository)."""
    if TINY.exists():
        shutil.rmtree(TINY)
    r = subprocess.run(
        # --notemp keeps shear.dump (a temp() output) for the dump-versus-netCDF oracle tests
        snakemake("all", "--cores", "2", "--nolock", "--notemp", "--configfile", ROOT / "tests/config/tiny.yaml"),
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return tiny_config()


def pytest_sessionfinish(session, exitstatus):
    """Remove the scratch directory unless the user chose it (JAMPY_TEST_WORKDIR)."""
    import os

    if not os.environ.get("JAMPY_TEST_WORKDIR") and WORK.exists():
        shutil.rmtree(WORK, ignore_errors=True)


def pytest_collection_modifyitems(config, items):
    """Every test that needs the tiny workflow run is slow (``pytest -m "not slow"`` skips them)."""
    for item in items:
        if "tiny_run" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.slow)


@pytest.fixture
def saddle_node():
    """A minimum just below an AQS instability and a point past it (tests/fixtures/make_saddle_node.py)."""
    with np.load(os.path.join(FIXTURE_DIR, "saddle_node_N32.npz")) as z:
        return {k: z[k].copy() for k in z.files}
