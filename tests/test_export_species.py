"""Extended-XYZ species: the placeholder elements are the ones the file's own header names, per LAMMPS type."""

import numpy as np
import pytest

from jampy.geometry.box import Box
from jampy.io import export

ase_io = pytest.importorskip("ase.io")


def _frame():
    types = np.array([1, 2, 2, 1, 2])
    pos = np.column_stack([np.linspace(0.5, 4.5, 5), np.linspace(1.0, 3.0, 5)])
    return pos, types, {"type": types, "radius": np.where(types == 1, 0.5, 0.7)}


@pytest.mark.parametrize("multi", [False, True])
def test_species_follow_the_documented_map(tmp_path, multi):
    pos, types, cols = _frame()
    box = Box(5.0, 5.0, 0.3)
    f = tmp_path / "x.extxyz"
    if multi:
        export.write_extxyz_frames(f, [{"positions": pos, "box": box, "columns": cols, "info": {"frame": 3}}] * 2)
    else:
        export.write_extxyz(f, pos, box, cols, info={"frame": 3})
    for at in ase_io.read(f, index=":"):
        mapping = {}
        header = at.info["species_map"]
        for t, sym in export.SPECIES.items():
            assert f"{sym}=type {t}" in header
            mapping[t] = sym
        assert at.get_chemical_symbols() == [mapping[t] for t in types]
        assert np.array_equal(at.arrays["type"], types)
        # the small disks (type 1) are the element the header names for type 1
        assert set(np.array(at.get_chemical_symbols())[at.arrays["radius"] == 0.5]) == {export.SPECIES[1]}
