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

class _League:
    soft_spot_modes = 5


class _Settings:
    n_lowest = 4
    league = _League()


@pytest.mark.parametrize("p", pr.REGISTRY, ids=pr.names())
def test_every_registry_entry_is_complete(p):
    """Orientation, description and units set, a compute function for every per-system kind, and the spectral
    ones' analysis.nc variable, long name and chunk key filled in."""
    assert p.orientation in (-1, 1) and p.description and p.units
    assert (p.compute is None) == (p.kind == "learned")
    assert p.kind != "spectral" or (p.variable and p.long_name and p.chunk_key)
    assert pr.by_name(p.name) is p


@pytest.mark.parametrize("p", pr.per_system(), ids=pr.names(pr.per_system()))
def test_every_per_system_predictor_gives_one_finite_value_per_scored_particle(p, packing_n32):
    """On a jammed packing: one raw value per particle, in atom order, finite on every non-rattler (the particles
    the league scores), whatever the kind."""
    pk = packing_n32
    fa = analyse_frame(pk.positions, pk.diameters, pk.box, T=np.arange(1.0, 6.0))
    frame = pr.Frame(pk.positions, pk.diameters, pk.box)
    v = np.asarray(p.compute(frame) if p.kind == "local" else p.compute(fa, _League()), dtype=float)
    assert v.shape == (len(pk.diameters),)
    assert np.isfinite(v[~fa.rattlers]).all() and (~fa.rattlers).sum() > len(pk.diameters) // 2


def test_registry_names_and_kinds():
    names = pr.names()
    assert len(set(names)) == len(names)
    spec = {p.variable for p in pr.spectral()}
    assert len(spec) == len(pr.spectral()) and len({p.chunk_key for p in pr.spectral()}) == len(spec)
    # league.nc's predictor dimension: every per-system one, in the registry's order
    assert pr.names(pr.per_system()) == tuple(p.name for p in pr.REGISTRY if p.kind != "learned")
    with pytest.raises(ValueError, match="orientation must be"):
        pr.Predictor("bad", 0, "d", "1", "local", lambda f: None)
    with pytest.raises(ValueError, match="kind local, spectral or learned"):
        pr.Predictor("bad", 1, "d", "1", "other", lambda f: None)


def test_spectral_predictors_reach_analysis_nc_records_and_chunks():
    spec = pr.spectral()
    for p in spec:
        assert analysis_nc.EVENT[p.variable] == ("f8", ("dgamma", "atom"), p.units, p.long_name)
        assert p.variable in rec_io.THINNED
    # the analysis.nc layout keeps its order: vibrality after c_report, the other spectral ones after scores_c
    ev = list(analysis_nc.EVENT)
    assert ev.index("vibrality") == ev.index("c_report") + 1
    assert [v for v in ev if v in {p.variable for p in spec}] == [p.variable for p in spec]
    others = [p.variable for p in spec if p.variable != "vibrality"]
    assert ev[ev.index("scores_c") + 1:ev.index("scores_c") + 1 + len(others)] == others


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
    assert list(got) == [p.name for p in pr.REGISTRY if p.kind == "local"]  # every local one, in order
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
    with np.load(path) as z:  # one key per spectral predictor, plus the format version
        assert set(z.files) == {"format_version", "frames", "provenance", "lowest_7", "c_7", "rattlers_7",
                                "n_unstable_7", "spectrum_error_7", *(f"{p.chunk_key}_7" for p in pr.spectral())}
        assert {"vibrality_7", "soft_7"} <= set(z.files)
        assert int(z["format_version"]) == window_chunk.FORMAT.current
    back = window_chunk.read(path, expect="prov")[7]
    for k in ("lowest", "c", "rattlers"):
        np.testing.assert_array_equal(getattr(back, k), getattr(st, k))
    assert back.n_unstable == st.n_unstable and back.values.keys() == st.values.keys()
    with pytest.raises(ValueError, match="another system"):
        window_chunk.read(path, expect="other")


def test_league_scores_are_found_by_the_files_own_predictor_names():
    """A league file's scores are taken by its predictors attribute, not by the registry's position; a predictor
    of the registry that the file lacks is refused naming the file, the predictor and the remedy."""
    from jampy.pipeline.ensemble import MismatchError

    scores = np.arange(2 * len(METRICS) * 3, dtype=float).reshape(2, len(METRICS), 3)
    lr = {"predictors": "pressure vibrality", "scores": scores, "_path": "seed4.league.nc"}
    np.testing.assert_array_equal(league.scores_of(lr, "vibrality"), scores[1])
    with pytest.raises(MismatchError, match=r"seed4\.league\.nc has no scores of the predictor free_area.*"
                                            r"rerun the rule league_system"):
        league.scores_of(lr, "free_area")


def test_league_nc_round_trip(tmp_path, monkeypatch):
    rng = np.random.default_rng(0)
    n, ns, n_mu = 6, 3, 4
    data = {"scores": rng.random((len(pr.per_system()), len(METRICS), ns)), "snapshot_frame": np.arange(ns),
            "snapshot_dgamma": np.linspace(0, 1e-3, ns), "features_event": rng.random((n, 2 * n_mu)).astype("f4"),
            "mu": np.linspace(0.5, 2.0, n_mu), "species": np.r_[np.zeros(3), np.ones(3)].astype("i1"),
            "positive": np.eye(1, n, 2, dtype="i1")[0], "rattler_event": np.zeros(n, "i1"),
            "d2min_event": rng.random(n), "scored": (rng.random((ns, n)) > 0.2).astype("i1"), "n_atoms": n}
    league_nc.write(tmp_path / "l.nc", {"status": "ok", "reason": "", "seed": 4, "config_hash": "0123456789ab", "analysis_hash": "ba9876543210"}, data, pr.names(pr.per_system()))
    back = league_nc.read(tmp_path / "l.nc")
    assert back["predictors"] == " ".join(pr.names(pr.per_system())) and int(back["seed"]) == 4
    np.testing.assert_array_equal(back["dgamma"], data["snapshot_dgamma"])
    for k in ("scores", "features_event", "mu", "species", "positive", "d2min_event", "scored"):
        np.testing.assert_array_equal(back[k], data[k], err_msg=k)
    # a file without the scored particles is refused with the remedy (not a KeyError later)
    monkeypatch.delitem(league_nc.VARIABLES, "scored")
    league_nc.write(tmp_path / "old.nc", {"status": "ok", "reason": "", "seed": 4, "config_hash": "0123456789ab", "analysis_hash": "ba9876543210"}, data, pr.names(pr.per_system()))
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
