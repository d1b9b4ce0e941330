"""What a workflow run computes, decided once before any job (the Snakefile and ``rules/*.smk`` read it):
which systems are simulated and analysed, which are already recorded, which kept packings stand in for a
compression, which systems are sheared again for the league, and the per-system files the report and the
league table read.

With ``records.enabled``, a seed whose analysed record exists in ``records.dir`` is not recomputed
(:func:`jampy.pipeline.record.recorded_seeds`); a jammed packing kept in ``records.packings``
(``seed<K>.packing.tar.gz``) stands in for the compression of a seed whose jammed.data is not here (rule
unpack), and the others' packings are written after their jam. With the league (``records.league``), a
recorded seed whose league file is missing or keeps no window coordinates needs its shear.nc again: it too
is unpacked and sheared.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from jampy import config as jconfig
from jampy.io import league_nc
from jampy.pipeline import record as jrecord

__all__ = ["RunPlan", "league_note", "run_plan"]


@dataclass(frozen=True)
class RunPlan:
    """The sets of one run (seeds as ints, files as the path strings the rules name).

    Attributes
    ----------
    seeds : list of int
        Every system of the ensemble.
    recorded, to_compute : list of int
        Seeds with an analysed record (records.enabled), and the others (simulated and analysed here).
    league : bool
        Whether the run builds the league table (:func:`jampy.config.builds_league`).
    reshear : list of int
        Recorded seeds sheared again for the league (their league file is missing or keeps no window
        coordinates).
    packed, unpack, to_pack : list of int
        Seeds to compute or reshear whose packing is kept; of those, the ones whose jammed.data rule unpack
        restores; the seeds to compute whose packing is written after their jam.
    system_files, shear_files : list of str
        Every system's analysis (its record in a records run, else ``<run>/seed<K>/analysis.nc``) and
        shear.nc (none in a records run): the report's inputs.
    league_files : list of str
        Every system's league file (kept beside its record in a records run).
    league_to_record : list of int
        Seeds whose league file rule record_league copies beside the record.
    league_shear : list of str
        The shear.nc of every system whose league file keeps no window coordinates (the league reads it).
    simulation_records : list of str
        The simulation-stage record (``records.dir/seed<K>.simulation.nc``) of each system to compute in a
        records run, written before its analysis.
    """

    seeds: list
    recorded: list
    to_compute: list
    league: bool
    reshear: list
    packed: list
    unpack: list
    to_pack: list
    system_files: list
    shear_files: list
    league_files: list
    league_to_record: list
    league_shear: list
    simulation_records: list


def league_note(cfg: dict) -> str | None:
    """The line a records run that ignores ``analysis.league.enabled`` prints (None where there is nothing to
    say): in a records run the league table is built only with ``records.league``."""
    if cfg["records"]["enabled"] and cfg["analysis"]["league"]["enabled"] and not jconfig.builds_league(cfg):
        return "jampy: records.enabled: the league table is built only with records.league: true"
    return None


def _packings(cfg: dict, res: str, recorded, to_compute, league: bool) -> tuple[list, list, list, list]:
    """(reshear, packed, unpack, to_pack) of a records run (:class:`RunPlan`); raises ``RecordError`` for a
    jammed.data here that is not its kept packing's (:func:`jampy.pipeline.record.seeds_to_unpack`)."""
    if not cfg["records"]["enabled"]:
        return [], [], [], []
    reshear = [s for s in recorded if league and (not jrecord.record_path(cfg, s, "league").exists()
                                                  or league_nc.needs_shear(jrecord.record_path(cfg, s, "league")))]
    packed = [s for s in to_compute + reshear if jrecord.packing_path(cfg, s).exists()]
    # a packed seed's jammed.data is restored by rule unpack where it is missing; where it is here (an earlier
    # invocation's unpack) it is a source file no rule remakes, and one that is not the archive's stops the run
    unpack = jrecord.seeds_to_unpack(cfg, res, packed)
    to_pack = [s for s in to_compute if s not in packed]
    return reshear, packed, unpack, to_pack


def run_plan(cfg: dict, res: str) -> RunPlan:
    """The :class:`RunPlan` of the validated ensemble configuration ``cfg`` whose run folder is ``res``
    (``results/<run_name>``), from the records, kept packings and league files that exist now."""
    seeds = jconfig.seeds(cfg)
    recorded = jrecord.recorded_seeds(cfg) if cfg["records"]["enabled"] else []
    to_compute = [s for s in seeds if s not in recorded]
    league = jconfig.builds_league(cfg)
    reshear, packed, unpack, to_pack = _packings(cfg, res, recorded, to_compute, league)
    if cfg["records"]["enabled"]:
        rec_dir = cfg["records"]["dir"]
        # the record files of the ensemble: the report's input (they keep the snapshot frames too)
        system_files = [f"{rec_dir}/seed{s}.nc" for s in seeds]
        shear_files = []
        league_files = [str(jrecord.record_path(cfg, s, "league")) for s in seeds]
        league_to_record = [s for s, f in zip(seeds, league_files) if not os.path.exists(f)]
        simulation_records = [f"{rec_dir}/seed{s}.simulation.nc" for s in to_compute]
    else:
        system_files = [f"{res}/seed{s}/analysis.nc" for s in seeds]
        shear_files = [f"{res}/seed{s}/shear.nc" for s in seeds]
        league_files = [f"{res}/seed{s}/league.nc" for s in seeds]
        league_to_record, simulation_records = [], []
    # the kept league file where it exists, else the results/ file that rule record_league copies (a league file
    # without window coordinates is not remade) or that the league reads
    league_shear = [f"{res}/seed{s}/shear.nc" for s, f in zip(seeds, league_files)
                    if league_nc.needs_shear(f if os.path.exists(f) else f"{res}/seed{s}/league.nc")]
    return RunPlan(seeds, recorded, to_compute, league, reshear, packed, unpack, to_pack, system_files,
                   shear_files, league_files, league_to_record, league_shear, simulation_records)
