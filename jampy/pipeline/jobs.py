"""One job of the workflow as a Snakemake rule runs it (``jampy shear``, ``analyse``, ``certify``,
``analyse-window``, ``record``, ``pack``, ``unpack``, ``league-system``, ``league-window``): its input files
checked to belong together before any work (:mod:`jampy.pipeline.inputs`), the computation, and its summary appended to the
job's progress log (``log``: a file appended to, opened after the checks; None: stderr) as one JSON line."""

from __future__ import annotations

import json
import time
from pathlib import Path

from jampy import config as jconfig
from jampy.log import job_logger, open_log
from jampy.pipeline.inputs import check_analysis_file, check_trajectory_file

__all__ = ["analyse", "analyse_window", "certify", "league_system", "league_window", "pack", "parse_benchmarks",
           "record", "shear", "unpack"]


def shear(cfg: dict, seed: int, table, data_in, dump, record_tsv, nc, lammps_log, *, compress_record=None,
          ranks: int = 1, log=None) -> int:
    """The AQS shear of one system in LAMMPS (:func:`jampy.simulate.runner.shear`) and its ``shear.nc``
    (:func:`jampy.io.shear_nc.write_shear_netcdf`) with the run's provenance and, given the packing's
    ``compress_record`` (compress.tsv), its compression step counts. Returns the number of frames written."""
    from jampy.io.shear_nc import write_shear_netcdf
    from jampy.simulate import runner as sim

    with open_log(log) as stream:
        sim.shear(cfg, seed, table, data_in, dump, record_tsv, lammps_log, stream, ranks=ranks)
        t0 = time.perf_counter()
        attrs = sim.provenance(cfg, seed)
        if compress_record:
            from jampy.io.shear_nc import read_record

            crec = read_record(compress_record)
            attrs["compression_steps"] = int(len(crec["converged"]))
            attrs["compression_unconverged_steps"] = int((crec["converged"] == 0).sum())
        n = write_shear_netcdf(nc, dump, record_tsv, cfg["system"]["diameters"], attrs=attrs)
        job_logger(stream, f"seed{seed} shear").info("wrote %s: %d frames in %.1f s", nc, n, time.perf_counter() - t0)
    return n


def analyse(cfg: dict, nc, out, *, frames=(), log=None) -> dict:
    """The per-system analysis of ``nc`` (:func:`jampy.pipeline.system.analyse_system`) -> ``out``
    (analysis.nc), with the window chunks ``frames`` of :func:`analyse_window`; returns its summary."""
    from jampy.pipeline.system import analyse_system

    check_trajectory_file(nc, cfg)
    with open_log(log) as stream:
        s = analyse_system(nc, cfg, out, log=stream, label=Path(nc).parent.name, frame_files=frames or ())
        print(json.dumps(s), file=stream, flush=True)
    return s


def certify(cfg: dict, nc, out, *, log=None) -> dict:
    """Every frame the analysis of ``nc`` uses taken to a certified minimum
    (:func:`jampy.pipeline.certify.certify_trajectory`) -> ``out`` (minima.nc); returns its summary."""
    from jampy.pipeline.certify import certify_trajectory

    check_trajectory_file(nc, cfg)
    with open_log(log) as stream:
        s = certify_trajectory(nc, cfg, out, log=stream, label=Path(nc).parent.name)
        print(json.dumps(s), file=stream, flush=True)
    return s


def check_window_split(cfg: dict) -> None:
    """Refuse a configuration whose window is not split into jobs (``analysis.frames_per_job`` 0)."""
    if not cfg["analysis"]["frames_per_job"]:
        raise jconfig.ConfigError("config key 'analysis.frames_per_job' is 0: the window is not split into jobs")


def analyse_window(cfg: dict, nc, chunk: int, out, *, log=None) -> None:
    """Chunk ``chunk`` of the window frames of ``nc`` diagonalised
    (:func:`jampy.pipeline.system.analyse_window_chunk`) -> ``out`` (.npz)."""
    from jampy.pipeline.system import analyse_window_chunk

    check_window_split(cfg)
    check_trajectory_file(nc, cfg)
    with open_log(log) as stream:
        analyse_window_chunk(nc, cfg, chunk, out, log=stream, label=Path(nc).parent.name)


def parse_benchmarks(benchmark) -> dict[str, list[str]]:
    """``STAGE=FILE[,FILE...]`` arguments (``jampy record --benchmark``) -> stage -> its benchmark files."""
    bench = dict(b.split("=", 1) for b in (benchmark or []))
    return {k: v.split(",") for k, v in bench.items()}


def record(cfg: dict, nc, out, *, analysis=None, compress_record=None, benchmark=None, log=None) -> None:
    """The compact record of one system (:func:`jampy.pipeline.record.make_record`) -> ``out``; ``benchmark``
    as :func:`parse_benchmarks` reads it."""
    from jampy.pipeline.record import make_record

    bench = parse_benchmarks(benchmark)
    with open_log(log) as stream:
        make_record(cfg, nc, out, analysis_path=analysis, compress_tsv=compress_record, benchmarks=bench,
                    log=job_logger(stream, "record"))


def league_system(cfg: dict, nc, analysis, out, *, log=None) -> dict:
    """Every predictor of the league scored on the window snapshots of one system
    (:func:`jampy.pipeline.league.evaluate_system`) -> ``out`` (league.nc); returns its summary."""
    from jampy.io import analysis_nc
    from jampy.pipeline.league import evaluate_system

    analysis_nc.read(analysis)  # readable, of this jampy version (the message names the file)
    check_analysis_file(analysis, check_trajectory_file(nc, cfg), nc, cfg)
    with open_log(log) as stream:
        s = evaluate_system(nc, analysis, cfg, out, log=stream, label=Path(nc).parent.name)
        print(json.dumps(s), file=stream, flush=True)
    return s


def league_window(cfg: dict, league, nc, out, *, log=None) -> None:
    """The league file ``league`` with its window snapshots' coordinates added from ``nc``
    (:func:`jampy.pipeline.league.add_window`) -> ``out``."""
    from jampy.pipeline.league import add_window

    check_trajectory_file(nc, cfg)
    with open_log(log) as stream:
        add_window(league, nc, cfg, out, log=stream)


def pack(cfg: dict, out, run_dir, seed: int) -> Path:
    """The jammed packing of ``seed`` in ``run_dir`` kept in the archive ``out`` (:func:`jampy.io.packing.write`),
    with its identity: the simulation and packing configuration hashes, the run, the jampy version."""
    from jampy import __version__
    from jampy.io import packing

    packing.write(out, Path(run_dir), seed, {"config_hash": jconfig.simulation_hash(cfg),
                                             "packing_hash": jconfig.packing_hash(cfg), "run_name":
                                             cfg["run_name"], "jampy_version": __version__})
    return Path(out)


def unpack(cfg: dict, archive, run_dir, seed: int) -> list[Path]:
    """The packing archive ``archive`` of ``seed`` restored into ``run_dir`` after checking it is this run's
    (:func:`jampy.io.packing.extract`); returns the files written."""
    from jampy.io import packing

    return packing.extract(archive, run_dir, seed=seed, simulation_hash=jconfig.simulation_hash(cfg),
                           packing_hash=jconfig.packing_hash(cfg))
