"""The predictor registry and the file formats it feeds: one entry per predictor reaches league.nc,
analysis.nc, the window chunks and the records; the league's order is fixed; the io readers
(league.nc, window chunks, benchmark files, seed<K> names, attribute defaults) round-trip."""

from __future__ import annotations

import numpy as np
import pytest

from jampy.io import analysis_nc, benchmark, league_nc, shear_nc, window_chunk
from jampy.io import record as rec_io
from jampy.io.paths import seed_of, seed_of_folder
from jampy.physics import predictors as pr
from jampy.pipeline import league
from jampy.pipeline.frame import analyse_frame
from jampy.pipeline.system import stored_frame
from jampy.vocabulary import METRICS

#: the league's predictors in league.csv order (after the c_i(T) ones): changing it changes league.csv
LEAGUE_ORDER = ["vibrality", "soft_spots", "local_energy", "pressure", "shear_stress", "contact_number", "free_area",
                "softness"]


class _League:
    soft_spot_modes = 5


class _Settings:
    n_lowest = 4
    league = _League()


def test_registry_order_orientation_and_kinds():
    names = [p.name for p in pr.REGISTRY]
    assert names == LEAGUE_ORDER and len(set(names)) == len(names)
    assert all(p.orientation in (-1, 1) and p.description and p.units for p in pr.REGISTRY)
    assert {p.name: p.orientation for p in pr.REGISTRY if p.orientation < 0} == {"pressure": -1, "contact_number": -1}
    assert league.LOCAL == tuple(names[:-1])  # league.nc's predictor dimension: every per-system one
    assert list(league.PREDICTORS) == names
    assert all(p.compute is not None for p in pr.per_system()) and pr.by_name("softness").compute is None


def test_spectral_predictors_reach_analysis_nc_records_and_chunks():
    spec = pr.spectral()
    assert [p.name for p in spec] == ["vibrality", "soft_spots"]
    assert [p.variable for p in spec] == ["vibrality", "soft_spot"] and [p.chunk_key for p in spec] == ["vibrality",
                                                                                                        "soft"]
    for p in spec:
        assert analysis_nc.EVENT[p.variable] == ("f8", ("dgamma", "atom"), p.units, p.long_name)
        assert p.variable in rec_io.THINNED
    # the analysis.nc layout keeps its order: vibrality after c_report, the other spectral ones after scores_c
    ev = list(analysis_nc.EVENT)
    assert ev.index("vibrality") == ev.index("c_report") + 1 and ev.index("soft_spot") == ev.index("scores_c") + 1


def test_local_predictors_equal_their_functions():
    rng = np.random.default_rng(3)
    from jampy.geometry.box import Box

    n = 40
    d = np.r_[np.full(n // 2, 1.0), np.full(n - n // 2, 1.4)]
    L = np.sqrt(np.sum(np.pi * d**2 / 4) / 0.92)
    box = Box(L, 1.1 * L, 0.02 * 1.1 * L)
    x = box.wrap(rng.random((n, 2)) * [L, 1.1 * L])
    got = pr.local_predictors(x, d, box)
    st = pr.local_stress(x, d, box)
    want = {"local_energy": pr.local_energy(x, d, box), "pressure": st["pressure"], "shear_stress": st["shear_stress"],
            "contact_number": pr.contact_number(x, d, box), "free_area": pr.free_area(x, d, box, per_species=True)}
    assert list(got) == [p.name for p in pr.REGISTRY if p.kind == "local"]
    for k, v in want.items():
        np.testing.assert_array_equal(got[k], v, err_msg=k)


def test_window_chunk_round_trip(packing_n32, tmp_path):
    pk = packing_n32
    fa = analyse_frame(pk.positions, pk.diameters, pk.box, T=np.arange(1.0, 6.0))
    st = stored_frame(fa, len(pk.diameters), _Settings())
    np.testing.assert_array_equal(st.vibrality, fa.vibrality)
    want = pr.soft_spot_participation(fa.omega2, fa.evecs, fa.kept, len(pk.diameters), 5)
    np.testing.assert_array_equal(st.values["soft_spots"], want)
    path = window_chunk.write(tmp_path / "c.npz", {7: st}, "prov")
    with np.load(path) as z:  # the key layout of the kept chunks of a running campaign, plus the format version
        assert set(z.files) == {"format_version", "frames", "provenance", "lowest_7", "c_7", "vibrality_7",
                                "rattlers_7", "n_unstable_7", "soft_7", "spectrum_error_7"}
        assert int(z["format_version"]) == window_chunk.FORMAT.current
    back = window_chunk.read(path, expect="prov")[7]
    for k in ("lowest", "c", "rattlers"):
        np.testing.assert_array_equal(getattr(back, k), getattr(st, k))
    assert back.n_unstable == st.n_unstable and back.values.keys() == st.values.keys()
    with pytest.raises(ValueError, match="another system"):
        window_chunk.read(path, expect="other")


def test_league_nc_round_trip(tmp_path, monkeypatch):
    rng = np.random.default_rng(0)
    n, ns, n_mu = 6, 3, 4
    data = {"scores": rng.random((len(league.LOCAL), len(METRICS), ns)), "snapshot_frame": np.arange(ns),
            "snapshot_dgamma": np.linspace(0, 1e-3, ns), "features_event": rng.random((n, 2 * n_mu)).astype("f4"),
            "mu": np.linspace(0.5, 2.0, n_mu), "species": np.r_[np.zeros(3), np.ones(3)].astype("i1"),
            "positive": np.eye(1, n, 2, dtype="i1")[0], "rattler_event": np.zeros(n, "i1"),
            "d2min_event": rng.random(n), "scored": (rng.random((ns, n)) > 0.2).astype("i1"), "n_atoms": n}
    league_nc.write(tmp_path / "l.nc", {"status": "ok", "reason": "", "seed": 4, "config_hash": "0123456789ab", "analysis_hash": "ba9876543210"}, data, league.LOCAL)
    back = league_nc.read(tmp_path / "l.nc")
    assert back["predictors"] == " ".join(league.LOCAL) and int(back["seed"]) == 4
    np.testing.assert_array_equal(back["dgamma"], data["snapshot_dgamma"])
    for k in ("scores", "features_event", "mu", "species", "positive", "d2min_event", "scored"):
        np.testing.assert_array_equal(back[k], data[k], err_msg=k)
    # a file without the scored particles is refused with the remedy (not a KeyError later)
    monkeypatch.delitem(league_nc.VARIABLES, "scored")
    league_nc.write(tmp_path / "old.nc", {"status": "ok", "reason": "", "seed": 4, "config_hash": "0123456789ab", "analysis_hash": "ba9876543210"}, data, league.LOCAL)
    monkeypatch.undo()
    with pytest.raises(ValueError, match=r"scored.*rerun the rule league_system"):
        league_nc.read(tmp_path / "old.nc")
    league_nc.write(tmp_path / "s.nc", {"status": "skipped", "reason": "no event", "seed": 5, "config_hash": "0123456789ab", "analysis_hash": "ba9876543210"}, None)
    assert league_nc.read(tmp_path / "s.nc")["status"] == "skipped"
    (tmp_path / "bad.nc").write_bytes(b"not netcdf")
    with pytest.raises(ValueError, match="rerun the rule league_system"):
        league_nc.read(tmp_path / "bad.nc")


def test_seed_names_benchmarks_and_attribute_defaults(tmp_path):
    assert seed_of("seed12") == 12 and seed_of("seed12.nc", ".nc") == 12
    assert seed_of("seed12.simulation.nc", ".nc") is None and seed_of("seed12.simulation.nc", ".simulation.nc") == 12
    assert seed_of("seedx") is None and seed_of("myseed3") is None and seed_of("seed") is None
    assert seed_of_folder("results/tiny/seed3/shear.nc") == 3 and seed_of_folder("results/tiny/shear.nc") is None
    tsv = tmp_path / "b.tsv"
    tsv.write_text("s\th:m:s\tmax_rss\tcpu_time\n1.5\t0:00:01\tNA\t1.25\n2.5\t0:00:02\tNA\t2.0\n")
    row = benchmark.last_row(tsv)
    assert benchmark.wall_seconds(row) == 2.5 and benchmark.cpu_seconds(row) == 2.0
    (tmp_path / "e.tsv").write_text("s\tcpu_time\n")
    assert benchmark.last_row(tmp_path / "e.tsv") == {}
    assert shear_nc.attribute({"seed": 3}, "seed") == 3
    with pytest.raises(ValueError, match="seed"):  # identity is required, never a default
        shear_nc.attribute({}, "seed")
