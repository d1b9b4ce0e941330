"""``jampy frame``'s output (jampy/io/frame.py): one layout, written and read back as .npz and as netCDF4."""

import netCDF4
import numpy as np
import pytest

from jampy.io import frame


def _frame_data(rng, n=6, n_T=4):
    return {"rattlers": (rng.random(n) < 0.3).astype(np.int8), "omega2": np.sort(rng.random(2 * n)),
            "c": rng.random((n, n_T)), "vibrality": rng.random(n), "T": np.arange(1.0, n_T + 1),
            "positions": rng.random((n, 2)), "diameters": np.where(rng.random(n) < 0.5, 1.0, 1.4),
            "box": np.array([3.0, 3.0, 0.01])}


@pytest.mark.parametrize("name", ["f.npz", "f.nc"])
def test_frame_file_round_trip(tmp_path, name):
    data = _frame_data(np.random.default_rng(4))
    data["c"][1] = np.nan  # a rattler's controllability
    path = frame.write(tmp_path / name, data, title="test frame")
    back = frame.read(path)
    assert list(back) == list(frame.VARIABLES)
    for k, v in data.items():
        np.testing.assert_array_equal(back[k], v, err_msg=k)
        assert back[k].dtype == v.dtype, k


def test_frame_netcdf_is_self_describing(tmp_path):
    path = frame.write(tmp_path / "f.nc", _frame_data(np.random.default_rng(5)), title="test frame")
    with netCDF4.Dataset(path) as nc:
        assert nc.Conventions == "CF-1.8" and nc.title == "test frame"
        for k, (dims, units, long_name) in frame.VARIABLES.items():
            assert nc[k].dimensions == dims and nc[k].units == units and nc[k].long_name == long_name
