"""shear.nc and the dumps open in the tools of the field with the right 2D periodic cell.

Reference: jampy's own neighbour search (:func:`jampy.geometry.neighbors.pairs`, itself tested
against brute force over periodic images); ASE, MDAnalysis and OVITO must count the same
pairs within a cutoff, which they do only if the cell is read correctly (sheared, periodic in
the plane, no spurious image along z).
"""

import re

import numpy as np
import pytest
from _tiny import TINY

from jampy.geometry.neighbors import pairs
from jampy.io.shear_nc import ShearTrajectory

CUTOFF = 1.2  # the OVITO coordination cutoff of the issue (between first and second shell)
FRAME = -1  # the most sheared frame: the tilt matters


def _jampy_pairs(nc, frame, cutoff):
    with ShearTrajectory(nc) as tr:
        pos, box = tr.frame(frame % tr.n_frames)
    i, j, _ = pairs(pos, box, cutoff)
    return len(i), len(pos)


@pytest.fixture
def shear_nc(tiny_run):
    return TINY / "seed2" / "shear.nc"


def test_ase_reads_2d_cell(shear_nc):
    from ase.io import read
    from ase.neighborlist import neighbor_list

    ref, n = _jampy_pairs(shear_nc, FRAME, CUTOFF)
    atoms = read(shear_nc, index=FRAME, format="netcdftrajectory")
    assert len(atoms) == n
    i, _ = neighbor_list("ij", atoms, CUTOFF)
    assert len(i) // 2 == ref
    assert np.allclose(atoms.positions[:, 2], 0.0)


def test_mdanalysis_reads_amber_netcdf(shear_nc):
    import MDAnalysis as mda
    from MDAnalysis.lib.distances import self_capped_distance

    ref, n = _jampy_pairs(shear_nc, FRAME, CUTOFF)
    u = mda.Universe.empty(n, trajectory=False)
    u.load_new(str(shear_nc), format="NCDF")
    with ShearTrajectory(shear_nc) as tr:
        assert len(u.trajectory) == tr.n_frames
    u.trajectory[FRAME]
    found, _ = self_capped_distance(u.atoms.positions, CUTOFF, box=u.dimensions)
    assert len(found) == ref


def test_mdanalysis_reads_the_dump(tiny_run):
    import MDAnalysis as mda

    dump = TINY / "seed2" / "shear.dump"
    import netCDF4

    with ShearTrajectory(TINY / "seed2" / "shear.nc") as tr:
        n, nf = len(tr.diameters), tr.n_frames
        pos = tr.positions(nf - 1)
    with netCDF4.Dataset(TINY / "seed2" / "shear.nc") as nc:
        origin = np.asarray(nc["cell_origin"][nf - 1, :2])
    u = mda.Universe(str(dump), format="LAMMPSDUMP", lammps_coordinate_convention="unscaled")
    assert len(u.atoms) == n and len(u.trajectory) == nf
    u.trajectory[-1]
    order = np.argsort(u.atoms.ids)
    # MDAnalysis puts the box origin at 0; float32 positions (atol 1e-4 at |x| ~ 10)
    np.testing.assert_allclose(u.atoms.positions[order][:, :2], pos - origin, rtol=0, atol=1e-4)


def test_ovito_coordination_equals_jampy(shear_nc):
    ovito_io = pytest.importorskip("ovito.io", reason="OVITO's pip package does not install here")
    from ovito.modifiers import CoordinationAnalysisModifier

    ref, n = _jampy_pairs(shear_nc, FRAME, CUTOFF)
    pipe = ovito_io.import_file(str(shear_nc))
    pipe.modifiers.append(CoordinationAnalysisModifier(cutoff=CUTOFF))
    data = pipe.compute(pipe.source.num_frames - 1)
    coord = np.asarray(data.particles["Coordination"])
    assert len(coord) == n and coord.sum() // 2 == ref
    assert "Radius" in data.particles or "radius" in [p.lower() for p in data.particles.keys()]


def test_ovito_reads_the_dump(tiny_run):
    """shear.dump in OVITO: every frame, the sheared cell (a = (lx, 0), b = (xy, ly)) and the positions."""
    ovito_io = pytest.importorskip("ovito.io", reason="OVITO's pip package does not install here")
    pipe = ovito_io.import_file(str(TINY / "seed2" / "shear.dump"))
    with ShearTrajectory(TINY / "seed2" / "shear.nc") as tr:
        nf = tr.n_frames
        pos, box = tr.frame(nf - 1)
    assert pipe.source.num_frames == nf
    data = pipe.compute(nf - 1)
    cell = np.asarray(data.cell)
    np.testing.assert_allclose(cell[:2, 0], [box.lx, 0.0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(cell[:2, 1], [box.xy, box.ly], rtol=1e-12, atol=1e-12)
    order = np.argsort(np.asarray(data.particles["Particle Identifier"]))
    np.testing.assert_allclose(np.asarray(data.particles.positions)[order][:, :2], pos, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(np.asarray(data.particles.positions)[:, 2], 0.0)


def test_ovito_reads_the_jammed_data_file(tiny_run):
    ovito_io = pytest.importorskip("ovito.io", reason="OVITO's pip package does not install here")
    data = ovito_io.import_file(str(TINY / "seed2" / "jammed.data")).compute()
    with ShearTrajectory(TINY / "seed2" / "shear.nc") as tr:
        assert data.particles.count == len(tr.diameters)


def test_export_extxyz_reads_in_ase_and_ovito(tiny_run, tmp_path):
    """`jampy export` at the event frame: ASE and OVITO read the 2D cell and every per-particle column."""
    import subprocess
    import sys

    from ase.io import read

    from jampy.io import analysis_nc

    d = TINY / "seed2"
    an = analysis_nc.read(d / "analysis.nc")
    t = int(an["attrs"]["event_frame"])
    assert t >= 0, "seed 2 of the tiny run has an event"
    r = subprocess.run([sys.executable, "-m", "jampy.cli", "export", "--nc", str(d / "shear.nc"), "--analysis",
                        str(d / "analysis.nc"), "--out", str(tmp_path), "--T", "10", "50"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    f = tmp_path / f"frame{t:05d}.extxyz"
    atoms = read(f)
    assert list(atoms.pbc) == [True, True, False]
    np.testing.assert_allclose(atoms.arrays["d2min"], an["event"]["d2min_event"], rtol=1e-12, equal_nan=True)
    np.testing.assert_allclose(atoms.arrays["participation"], an["event"]["participation"], rtol=1e-12)
    # c_T50 at the event frame equals the stored c_report of snapshot 0 (the frame t itself)
    q = list(an["event"]["T_report"]).index(50)
    np.testing.assert_allclose(atoms.arrays["c_T50"], an["event"]["c_report"][0, q], rtol=1e-10, equal_nan=True)
    ref, n = _jampy_pairs(d / "shear.nc", t, CUTOFF)
    from ase.neighborlist import neighbor_list

    assert len(neighbor_list("i", atoms, CUTOFF)) // 2 == ref
    ovito_io = pytest.importorskip("ovito.io", reason="OVITO's pip package does not install here")
    data = ovito_io.import_file(str(f)).compute()
    assert "c_T50" in data.particles.keys() and data.particles.count == n


def test_snakemake_html_report_embeds_every_figure_and_caption(tiny_run, tmp_path):
    """`snakemake --report report.html` (the documented form, with the tiny run's --configfile) holds every
    figure (base64 PNG) with its caption filled for the run (no slot's default text, no key names in place of
    values), in the registry's order, and report.md and league.md as pages (their headline tables)."""
    import base64
    import json
    import subprocess

    from _tiny import ROOT, WORK, snakemake

    from jampy.report.figures import REGISTRY, SLOT, caption, paper
    from jampy.report.html import caption_rst

    # the command docs/howto/html_report.md shows, with the repository's paths and a scratch output
    page = (ROOT / "docs/howto/html_report.md").read_text()
    words = re.search(r"```bash\n(snakemake .*)\n```", page).group(1).split()
    assert words[0] == "snakemake" and "--report" in words
    html = tmp_path / "report.html"
    args = [str(html) if w == "report.html" else str(ROOT / w) if w.startswith("tests/") else w for w in words[1:]]
    r = subprocess.run(snakemake(*args, workdir=WORK), cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0 and "ERROR" not in r.stderr, r.stderr[-3000:]
    text = html.read_text()
    assert text.count("iVBORw0KGgo") >= len(paper())  # the PNG signature, base64: one per embedded figure
    for fig in paper():
        assert f"{fig}.png" in text
    for fig in REGISTRY:  # the filled caption that jampy report wrote for the run
        filled = (TINY / "report/captions" / f"{fig.name}.rst").read_text()
        assert not SLOT.search(filled) and "{{" not in filled, fig.name
        words = max(re.findall(r"[A-Za-z0-9][A-Za-z0-9 ,-]{24,}", filled), key=len)
        assert words in text, (fig.name, words)
        if SLOT.search(fig.caption_file.read_text()):  # not the caption with every slot at its default text
            assert filled.strip() != caption_rst(caption(fig.name)).strip(), fig.name
    assert "system-message" not in text  # docutils' mark of a caption that is not clean reStructuredText
    for template in ("analysis.n_lowest", "analysis.n_rearrangers", "Which seeds, frames and Spearman values"):
        assert template not in text, template
    # the figures carry their registry position as first label: the report sorts by it (S2 before S10)
    results = json.loads(re.search(r"var results = (\{.*?\});\n", text).group(1))
    order = sorted((v["labels"]["no."], k.rsplit("/", 1)[-1]) for k, v in results.items()
                   if v.get("labels") and "figure" in v["labels"])
    assert [name for _, name in order] == [f"{f}.png" for f in paper()]
    # report.md's and league.md's tables, as HTML pages inside the report
    pages = {k.rsplit("/", 1)[-1]: base64.b64decode(v["data_uri"].split(",", 1)[1]).decode()
             for k, v in results.items() if k.endswith(".html")}
    assert set(pages) == {"report.html", "league.html"}
    md = (TINY / "report/report.md").read_text()
    omega = re.search(r"<omega_C> = (\S+ ± \S+)", md).group(1)
    assert omega in pages["report.html"] and "<table>" in pages["report.html"]
    assert "<code>run_name</code>" in pages["report.html"]  # the configuration, one key a row
    from jampy.physics.predictors import names
    from jampy.report.figs.league import plain_label

    assert all(f"<td>{plain_label(name)}</td>" in pages["league.html"] for name in names())  # a row each


def test_analysis_nc_is_self_describing_for_xarray(tiny_run):
    """xarray opens analysis.nc with coordinates: select by dgamma, definition label and horizon."""
    import xarray as xr

    from jampy.io import analysis_nc

    path = TINY / "seed2" / "analysis.nc"
    ref = analysis_nc.read(path)
    with xr.open_dataset(path) as ds:
        assert ds.attrs["Conventions"].startswith("CF")
        r = ds["rank_c"].sel(dgamma=0.0, definition="d2min", T=50.0, rearranger=1)
        assert float(r) == pytest.approx(float(ref["event"]["rank_c"][1, 0, 0, 49]), rel=0, abs=1e-7)  # float32
        for name, var in ds.data_vars.items():
            assert "long_name" in var.attrs and "units" in var.attrs, name
        assert list(ds["definition"].values) == ["critical_mode", "d2min"]


def test_readme_analysis_by_hand_runs_on_the_tiny_results(tiny_run):
    """The README's "Analysis by hand" block runs as printed on the tiny results."""
    import re

    from _tiny import ROOT

    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Analysis by hand"):]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    assert "results/tiny/seed2/shear.nc" in code
    ns = {}
    exec(compile(code.replace("results/tiny", str(TINY)), "README", "exec"), ns)
    assert ns["c"].shape[1] == 100 and np.isfinite(ns["r"]).all() and len(ns["d2"]) == len(ns["pos"])
