"""jampy: jammed 2D packings, AQS shear in LAMMPS, rearrangement prediction (run a subcommand with --help).

Simulation subcommands are what the Snakemake rules call; each takes the
validated configuration either as a file (``--config``) or as the JSON string
the rules pass (``--config-json``), and explicit input and output paths.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import json
import sys
import time
from pathlib import Path

import numpy as np

from jampy import config as jconfig
from jampy.io.outputs import CommandFiles
from jampy.io.paths import atomic, write_text
from jampy.log import job_logger


def _load_cfg(args) -> dict:
    if getattr(args, "config_json", None):
        return jconfig.validate(json.loads(args.config_json))
    if getattr(args, "config", None):
        return jconfig.load(args.config)
    raise SystemExit("jampy: give --config FILE or --config-json JSON")


def _add_cfg(p):
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--config", help="YAML configuration file")
    g.add_argument("--config-json", help="configuration as a JSON string (what the Snakemake rules pass)")


def _check_trajectory(nc, cfg=None) -> dict:
    """Refuse, before any work, a shear.nc of another configuration than ``cfg`` or one that sits in the
    folder of another seed (:func:`jampy.pipeline.inputs.check_trajectory`); returns its attributes."""
    from jampy.io.shear_nc import ShearTrajectory
    from jampy.pipeline.inputs import check_trajectory

    with ShearTrajectory(nc) as tr:
        at = tr.attrs()
    check_trajectory(nc, at, cfg)
    return at


def _check_analysis(analysis, shear_at: dict, nc, cfg=None) -> None:
    """Refuse an analysis.nc that is not of the trajectory ``nc`` (seed, simulation hash) or, with ``cfg``,
    not of its analysis configuration (:func:`jampy.pipeline.inputs.check_analysis`)."""
    from jampy.io.analysis_nc import read_attrs
    from jampy.pipeline.inputs import check_analysis

    check_analysis(analysis, read_attrs(analysis), nc, shear_at, cfg)


def _open_log(path):
    if path is None:
        return contextlib.nullcontext(sys.stderr)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    return open(path, "a")


def _base_file(files, base_arg, no_base):
    """The file merged under ``files``: --base, else ./config.yaml if it exists and is not among them."""
    if no_base:
        return None
    cand = Path(base_arg) if base_arg else Path("config.yaml")
    if cand.exists() and all(Path(f).resolve() != cand.resolve() for f in files):
        return cand
    return None


def cmd_validate(args):
    if not args.config:
        if not Path(args.base or "config.yaml").exists():
            raise jconfig.ConfigError(f"{args.base or 'config.yaml'}: no such file here; give the files to validate")
        args.config, args.base, args.no_base = [args.base or "config.yaml"], None, True
    base = _base_file(args.config, args.base, args.no_base)
    cfg = jconfig.load(*args.config, base=base, ensemble=True)
    files = " + ".join(str(f) for f in ([base] if base else []) + list(args.config))
    print(f"{files}: valid (hash {jconfig.config_hash(cfg)}); {cfg['system']['n_systems']} systems of "
          f"N = {cfg['system']['n_particles']}, seeds {jconfig.seeds(cfg)[0]}..{jconfig.seeds(cfg)[-1]}")
    if args.resolved:
        with atomic(args.resolved) as tmp:
            jconfig.write_resolved(cfg, tmp)


def _merged(files, base_arg, no_base):
    base = _base_file(files, base_arg, no_base)
    if not files and base is None:
        raise jconfig.ConfigError(f"{base_arg or 'config.yaml'}: no such file here: give the configuration files "
                                  f"(e.g. jampy estimate <repo>/config.yaml) or run it in the repository")
    return jconfig.load(*files, base=base, ensemble=True) if files else jconfig.load(base, ensemble=True)


def cmd_estimate(args):
    from jampy.pipeline.estimate import estimate, format_estimate

    cfg = _merged(args.config or [], args.base, False)
    print(format_estimate(cfg, estimate(cfg), cores=args.cores))


def cmd_status(args):
    """How far a run is: per system the stage, running jobs with rate and ETA, skipped and failed ones."""
    import yaml

    from jampy.pipeline import status

    run_dir = Path(args.run) if args.run else None
    if run_dir is None:
        if not Path("config.yaml").exists():
            raise jconfig.ConfigError("no ./config.yaml here: give the run folder (results/<run_name>)")
        run_dir = Path("results") / str(jconfig.load("config.yaml", ensemble=True)["run_name"])
    if not run_dir.is_dir():
        raise jconfig.ConfigError(f"{run_dir}: no such run folder (give results/<run_name>)")
    saved = run_dir / "config.yaml"
    expected, seeds, chunks = None, None, None
    if saved.exists():
        cfg = jconfig.validate(yaml.safe_load(saved.read_text()), ensemble=True)
        seeds = jconfig.seeds(cfg)
        from jampy.pipeline.estimate import estimate

        expected = estimate(cfg)["compression_steps"]
        chunks = jconfig.n_window_chunks(cfg) or None
    if seeds is None:
        from jampy.io.paths import seed_of

        seeds = sorted(k for p in run_dir.glob("seed*") if (k := seed_of(p.name)) is not None)
    statuses = status.run_status(run_dir, seeds, expected, chunks)
    print(status.summary_line(run_dir, statuses) if args.summary else status.format_status(run_dir, statuses))


def cmd_resolve_config(args):
    cfg = _load_cfg(args)
    with atomic(args.out) as tmp:
        jconfig.write_resolved(cfg, tmp)


def cmd_lammps_command(args):
    """Print the full ``lmp`` command line of one stage of one system, for running it by hand."""
    import shlex

    from jampy.simulate.runner import by_hand_command

    print(shlex.join(by_hand_command(args.stage, _load_cfg(args), args.seed, args.table, args.ranks)))


def cmd_table(args):
    from jampy.simulate.runner import make_table

    cfg = _load_cfg(args)
    with atomic(args.out) as tmp:
        make_table(cfg, tmp)


def cmd_create(args):
    from jampy.simulate import runner as sim

    cfg = _load_cfg(args)
    with _open_log(args.log) as log:
        sim.create(cfg, args.seed, args.table, args.out, args.lammps_log, log)


def cmd_compress(args):
    from jampy.simulate import runner as sim

    cfg = _load_cfg(args)
    with _open_log(args.log) as log:
        sim.compress(cfg, args.seed, args.table, args.data_in, args.out, args.record, args.lammps_log, log,
                     ranks=args.ranks)


def cmd_shear(args):
    from jampy.io.shear_nc import write_shear_netcdf
    from jampy.simulate import runner as sim

    cfg = _load_cfg(args)
    ins = (args.table, args.data_in, args.compress_record)
    with _open_log(args.log) as log:
        sim.shear(cfg, args.seed, args.table, args.data_in, args.dump, args.record, args.lammps_log, log,
                  ranks=args.ranks)
        t0 = time.perf_counter()
        attrs = sim.provenance(cfg, args.seed)
        if args.compress_record:
            from jampy.io.shear_nc import read_record

            crec = read_record(args.compress_record)
            attrs["compression_steps"] = int(len(crec["converged"]))
            attrs["compression_unconverged_steps"] = int((crec["converged"] == 0).sum())
        n = write_shear_netcdf(args.nc, args.dump, args.record, cfg["system"]["diameters"], attrs=attrs)
        job_logger(log, f"seed{args.seed} shear").info("wrote %s: %d frames in %.1f s", args.nc, n,
                                                        time.perf_counter() - t0)



def cmd_analyse(args):
    from jampy.pipeline.system import analyse_system

    cfg = _load_cfg(args)
    _check_trajectory(args.nc, cfg)
    with _open_log(args.log) as log:
        s = analyse_system(args.nc, cfg, args.out, log=log, label=Path(args.nc).parent.name,
                           frame_files=args.frames or ())
        print(json.dumps(s), file=log, flush=True)


def cmd_certify(args):
    from jampy.pipeline.certify import certify_trajectory

    cfg = _load_cfg(args)
    _check_trajectory(args.nc, cfg)
    with _open_log(args.log) as log:
        s = certify_trajectory(args.nc, cfg, args.out, log=log, label=Path(args.nc).parent.name)
        print(json.dumps(s), file=log, flush=True)


def cmd_analyse_window(args):
    from jampy.pipeline.system import analyse_window_chunk

    cfg = _load_cfg(args)
    if not cfg["analysis"]["frames_per_job"]:
        raise jconfig.ConfigError("config key 'analysis.frames_per_job' is 0: the window is not split into jobs")
    _check_trajectory(args.nc, cfg)
    with _open_log(args.log) as log:
        analyse_window_chunk(args.nc, cfg, args.chunk, args.out, log=log, label=Path(args.nc).parent.name)


def _snapshot_sources(shear_files, systems) -> dict:
    """seed -> the file of its snapshot panels: its shear.nc (``seed<K>/shear.nc``), else its record, which holds
    its own event frame (recognised by the record's ``program`` attribute, :func:`jampy.io.record.is_record`)."""
    from jampy.io.paths import seed_of_folder
    from jampy.io.record import is_record

    shear = {k: p for p in (shear_files or []) if (k := seed_of_folder(p)) is not None}
    shear.update({s.seed: s.path for s in systems if s.seed not in shear and is_record(s.path)})
    return shear


def cmd_report(args):
    from jampy.pipeline import ensemble
    from jampy.report.figs import style

    try:  # --formats is checked first, before the configuration is read
        formats = style.check_formats(args.formats) if args.formats else None
    except ValueError as exc:
        raise SystemExit(f"jampy report: --formats: {exc}") from None
    cfg = _load_cfg(args)
    formats = formats or style.check_formats(jconfig.settings(cfg).report.formats)  # validated with the configuration
    out = Path(args.out_dir)
    with _open_log(args.log) as log:
        t0 = time.perf_counter()
        summary = ensemble.summarise(args.analysis, out, cfg=cfg, shear_paths=args.shear or ())
        lg = job_logger(log, "report")
        lg.info(f"ensemble statistics of {len(args.analysis)} systems "
                f"({summary['stats']['n_ok']} analysed) in {time.perf_counter() - t0:.1f} s")
        from jampy.report import figures
        from jampy.report import markdown as report

        figs = figures.make_all(summary, cfg, _snapshot_sources(args.shear, summary["systems"]), out, formats=formats)
        lg.info(f"{len(figs)} figures ({summary['stats']['events_analysed']} events in the every-event figure)")
        report.write_report(summary, cfg, figs, out, league_md=args.league_md)
        lg.info(f"wrote {out / 'report.md'}")


def cmd_record(args):
    from jampy.pipeline.record import make_record

    cfg = _load_cfg(args)
    bench = dict(b.split("=", 1) for b in (args.benchmark or []))
    with _open_log(args.log) as log:
        make_record(cfg, args.nc, args.out, analysis_path=args.analysis, compress_tsv=args.compress_record,
                    benchmarks={k: v.split(",") for k, v in bench.items()}, log=job_logger(log, "record"))


def cmd_pack(args):
    from jampy import __version__
    from jampy.io import packing

    cfg = _load_cfg(args)
    run_dir = Path(args.run_dir)
    packing.write(args.out, run_dir, args.seed, {"config_hash": jconfig.simulation_hash(cfg),
                                                 "packing_hash": jconfig.packing_hash(cfg), "run_name":
                                                 cfg["run_name"], "jampy_version": __version__})
    print(f"jampy pack: wrote {args.out} (seed {args.seed})")


def cmd_unpack(args):
    from jampy.io import packing

    cfg = _load_cfg(args)
    written = packing.extract(args.archive, args.run_dir, seed=args.seed, simulation_hash=jconfig.simulation_hash(cfg),
                              packing_hash=jconfig.packing_hash(cfg))
    print(f"jampy unpack: {args.archive} -> " + ", ".join(str(w) for w in written))


def cmd_records(args):
    from jampy.pipeline.record import format_records, record_files, summarise_records
    from jampy.report.markdown import markdown_to_text, without_headings

    paths = record_files(args.dir)
    if not paths:
        raise jconfig.ConfigError(f"{args.dir}: no records (seed<K>.nc) there")

    def emit(md):
        md = without_headings(md) if args.no_headings else md
        print(md if args.format == "markdown" else markdown_to_text(md))

    if args.figure is not None:
        from jampy.pipeline.record import recorded_curves
        from jampy.report.figs import figS1

        curves, thr = recorded_curves(paths)
        out = Path(args.figure)
        out.mkdir(parents=True, exist_ok=True)
        figS1.draw(curves, thr, out, name="records_stress_strain", labels=("event selected", "skipped"))
        print(f"jampy records: {out}/records_stress_strain.png: {len(curves)} systems of {args.dir}")
    if args.headline_figure is not None:
        from jampy.report.from_records import headline_figure

        print(f"jampy records: {headline_figure(args.dir, args.headline_figure)}: figure 3 of {args.dir}")
        return
    if args.report is not None:
        from jampy.report.from_records import report_from_records

        print(f"jampy records: {report_from_records(args.dir, args.report)}: the report of {args.dir}")
        return
    if args.league is not None:
        from jampy.report.from_records import league_from_records

        print(f"jampy records: {league_from_records(args.dir, args.league)}: the league table of {args.dir}")
        return
    if args.by_flow:
        from jampy.pipeline.compare import compare_by_flow, format_by_flow

        given = [o for o, v in (("--against", args.against), ("--update", args.update), ("--section", args.section),
                                ("--frame-tolerance", args.frame_tolerance)) if v is not None]
        if given:
            raise jconfig.ConfigError(f"--by-flow compares the records of {args.dir} among themselves: it takes no "
                                      f"{', '.join(given)}")

        emit(format_by_flow(compare_by_flow(paths)))
        return
    if args.against is None:
        summary = summarise_records(paths)
        emit(format_records(summary, sections=args.section))
        if args.update is not None:
            _update_records_markdown(Path(args.update), summary, args.dir)
        return
    if args.section is not None:
        raise jconfig.ConfigError("--section selects parts of the records' own summary: it takes no --against")
    from jampy.pipeline.compare import FRAME_TOLERANCE, compare_records, format_comparison

    other = record_files(args.against)
    if not other:
        raise jconfig.ConfigError(f"--against {args.against}: no records (seed<K>.nc) there")
    tol = FRAME_TOLERANCE if args.frame_tolerance is None else args.frame_tolerance
    emit(format_comparison(compare_records(paths, other, frame_tolerance=tol), args.dir, args.against))


def _update_records_markdown(path: Path, summary: dict, folder) -> None:
    """``jampy records --update FILE``: its generated parts, the block ``records`` and the size-trend row."""
    from jampy.pipeline.record import format_records, size_trend_row
    from jampy.report.markdown import replace_block, replace_table_row

    if not path.exists():
        raise jconfig.ConfigError(f"--update {path}: no such file")
    row = size_trend_row(summary)
    n_particles = row.split("|")[1].strip()  # the row's first cell
    text = replace_block(path.read_text(), "records", f"`jampy records {folder}` on the committed records gives:\n\n"
                         + format_records(summary), source=str(path))
    text = replace_table_row(text, "size trend", n_particles, row, source=str(path))
    write_text(path, text)
    print(f"jampy records: {path}: the records tables and the N = {n_particles} size-trend row updated")


def cmd_claims(args):
    from jampy.pipeline.paired import claims, format_claims

    print(format_claims(claims(args.dir), args.format))


def cmd_paired(args):
    from jampy.pipeline.paired import compare_minima, format_minima

    print(format_minima(compare_minima(args.a, args.b), args.format, label_a=args.a, label_b=args.b))


def cmd_flow_check(args):
    import sys

    from jampy.pipeline.record import add_frame_t_flow

    paths = [Path(p) for p in args.records]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise jconfig.ConfigError(f"no such record: {', '.join(missing)}")
    for p in paths:
        add_frame_t_flow(p, max_steps=args.max_steps, force=args.force, log=sys.stdout)


def cmd_stride_study(args):
    from jampy.pipeline.ensemble import load_system, system_files
    from jampy.pipeline.stride import format_stride_errors, stride_errors

    files = system_files(args.path)
    if not files:
        raise jconfig.ConfigError(f"{args.path}: no seed*/analysis.nc or analysed records seed*.nc")
    print(format_stride_errors(stride_errors([load_system(f) for f in files], strides=args.strides)))


def cmd_league_system(args):
    from jampy.pipeline.league import evaluate_system

    cfg = _load_cfg(args)
    from jampy.io import analysis_nc

    analysis_nc.read(args.analysis)  # readable, of this jampy version (the message names the file)
    _check_analysis(args.analysis, _check_trajectory(args.nc, cfg), args.nc, cfg)
    with _open_log(args.log) as log:
        s = evaluate_system(args.nc, args.analysis, cfg, args.out, log=log, label=Path(args.nc).parent.name)
        print(json.dumps(s), file=log, flush=True)


def cmd_league_window(args):
    from jampy.pipeline.league import add_window

    cfg = _load_cfg(args)
    _check_trajectory(args.nc, cfg)
    with _open_log(args.log) as log:
        add_window(args.league, args.nc, cfg, args.out, log=log)


def cmd_league(args):
    from jampy.pipeline import league
    from jampy.report.figs import league as league_figure

    cfg = _load_cfg(args)
    out = Path(args.out_dir)
    with _open_log(args.log) as log:
        t0 = time.perf_counter()
        res = league.league_table(args.analysis, args.league, args.shear, cfg, out, log=log)
        league_figure.figure(res, cfg, out)
        league_figure.markdown(res, cfg, out)
        job_logger(log, "league").info(f"wrote {out / 'league.md'} and {out / 'league.png'} "
                                       f"({time.perf_counter() - t0:.1f} s)")


def cmd_export(args):
    """Extended-XYZ snapshots with per-particle columns, for OVITO and ASE."""
    from jampy.config import ConfigError
    from jampy.io import analysis_nc
    from jampy.io.export import write_extxyz
    from jampy.io.shear_nc import ShearTrajectory
    from jampy.pipeline.frame import analyse_frame

    bad_T = [t for t in args.T if t < 1]
    if bad_T or len(set(args.T)) != len(args.T):
        raise ConfigError(f"--T {' '.join(map(str, args.T))}: horizons must be distinct integers >= 1 (tau)")
    at = _check_trajectory(args.nc)
    if args.analysis:
        _check_analysis(args.analysis, at, args.nc)
    with ShearTrajectory(args.nc) as tr:
        nf, diam, types = tr.n_frames, tr.diameters, tr.types
        strain = tr.series("strain")
        an = analysis_nc.read(args.analysis) if args.analysis else None
        ev = an["event"] if an else {}
        t_ev = int(an["attrs"]["event_frame"]) if an else -1
        if args.snapshots:
            if not ev:
                raise ConfigError(f"--snapshots: {args.analysis or 'no --analysis'} has no window snapshots")
            frames = [int(f) for f in ev["snapshot_frame"]]
        else:
            frames = [f % nf for f in (args.frame or [t_ev if t_ev >= 0 else 0])]
            bad = [f for f in (args.frame or []) if not -nf <= f < nf]
            if bad:
                raise ConfigError(f"--frame {bad[0]}: {args.nc} has {nf} frames")
        out = Path(args.out)
        one_file = out.suffix in (".extxyz", ".xyz")
        if not one_file:
            out.mkdir(parents=True, exist_ok=True)
        T = np.asarray(args.T, dtype=int)
        collected = []
        for f in frames:
            pos, box = tr.frame(f)
            fa = analyse_frame(pos, diam, box, T=T.astype(float))
            cols = {"radius": 0.5 * diam, "type": types, "rattler": fa.rattlers.astype(int),
                    "vibrality": fa.vibrality}
            for q, t in enumerate(T):
                cols[f"c_T{t}"] = fa.c[:, q]
            if f == t_ev and ev:
                cols["participation"] = np.asarray(ev["participation"])
                cols["d2min"] = np.asarray(ev["d2min_event"])
            dg = float(strain[t_ev] - strain[f]) if t_ev >= 0 else float("nan")
            info = {"frame": f, "strain": float(strain[f]), "dgamma_to_event": dg, "source": str(args.nc),
                    "seed": int(at.get("seed", -1)), "config_hash": str(at.get("config_hash", ""))}
            if one_file:
                collected.append({"positions": pos, "box": box, "columns": cols, "info": info})
                continue
            path = write_extxyz(out / f"frame{f:05d}.extxyz", pos, box, cols, info=info)
            print(f"wrote {path} (frame {f}, strain {strain[f]:.6g}, columns {', '.join(cols)})")
        if one_file:
            from jampy.io.export import write_extxyz_frames

            write_extxyz_frames(out, collected)
            print(f"wrote {out}: {len(collected)} frames ({', '.join(str(c['info']['frame']) for c in collected)})")


def _frame_state(args):
    """(positions, box, diameters) of frame ``args.frame`` of ``args.input`` (shear.nc or a LAMMPS text dump)."""
    from jampy.config import ConfigError

    path = Path(args.input)
    if path.suffix == ".nc":
        from jampy.io.shear_nc import ShearTrajectory

        with ShearTrajectory(path) as tr:
            if not -tr.n_frames <= args.frame < tr.n_frames:
                raise ConfigError(f"--frame {args.frame}: {path} has {tr.n_frames} frames")
            pos, box = tr.frame(args.frame)
            return pos, box, tr.diameters
    from jampy.io.dump import read_frames

    frs = read_frames(path)
    if not -len(frs) <= args.frame < len(frs):
        raise ConfigError(f"--frame {args.frame}: {path} has {len(frs)} frames")
    fr = frs[args.frame]
    if not args.diameters:
        raise ConfigError(f"--diameters: {path} is a dump, which does not hold the particle sizes; give one "
                          "diameter per LAMMPS type (e.g. --diameters 1.0 1.4)")
    d = np.asarray(args.diameters, dtype=float)
    if fr.types.max() > len(d):
        raise ConfigError(f"--diameters {args.diameters}: dump has types up to {fr.types.max()}")
    return fr.positions, fr.box, d[fr.types - 1]


def cmd_frame(args):
    """One frame end to end, from shear.nc or any LAMMPS dump with a box (layout: :mod:`jampy.io.frame`)."""
    from jampy.io import frame as frame_file
    from jampy.pipeline.frame import analyse_frame

    pos, box, diam = _frame_state(args)
    T = np.arange(1, args.T_max + 1, dtype=float)
    t0 = time.perf_counter()
    fa = analyse_frame(pos, diam, box, T)
    dt = time.perf_counter() - t0
    frame_file.write(args.out, {"rattlers": fa.rattlers.astype(np.int8), "omega2": fa.omega2, "c": fa.c,
                                "vibrality": fa.vibrality, "T": T, "positions": pos, "diameters": diam,
                                "box": np.array([box.lx, box.ly, box.xy])},
                     title=f"jampy frame analysis of {Path(args.input)} frame {args.frame}")
    nontriv = np.sort(fa.omega2)[2:4]
    print(f"{Path(args.input)} frame {args.frame}: N = {len(pos)}, {fa.rattlers.sum()} rattlers, lowest non-trivial "
          f"omega^2 {nontriv}, {fa.n_unstable} negative modes; {dt:.2f} s; wrote {args.out}")


# --- the parser ---------------------------------------------------------------

NC_HELP = "shear.nc of one system"
LOG_HELP = "progress log, appended (default: stderr)"


def _command(sub, name, func, help, *, cfg=False, nc=False, out=None, log=False, force=False, parents=()):
    """Add subcommand ``name`` running ``func`` with the arguments most commands share.

    Parameters
    ----------
    sub : argparse subparsers action
    name, func, help
        The command, the ``cmd_*`` function it runs, its one-line help.
    cfg : bool
        ``--config FILE`` or ``--config-json JSON`` (one of them required).
    nc : bool
        ``--nc``: the shear.nc of one system (required).
    out : str, optional
        Help of a required ``--out`` (the file written).
    log : bool
        ``--log``: the progress log, appended.
    force : bool
        ``--force``: replace an existing output file.
    parents : sequence of argparse.ArgumentParser

    Returns
    -------
    argparse.ArgumentParser
        The command's parser, for its own arguments.
    """
    q = sub.add_parser(name, help=help, parents=list(parents), prog=f"jampy {name}")
    if cfg:
        _add_cfg(q)
    if nc:
        q.add_argument("--nc", required=True, help=NC_HELP)
    if out:
        q.add_argument("--out", required=True, help=out)
    if log:
        q.add_argument("--log", help=LOG_HELP)
    if force:
        q.add_argument("--force", action="store_true", help="replace an existing output file")
    q.set_defaults(func=func)
    return q


def _add_config_commands(sub):
    """validate, estimate, status, config-doc, resolve-config: configurations and runs."""
    q = _command(sub, "validate", cmd_validate, "validate config files merged as Snakemake merges them (errors name "
                 "the key)", force=True)
    q.add_argument("config", nargs="*", help="YAML files, merged in order over the base (like --configfile); "
                   "none: ./config.yaml alone")
    q.add_argument("--base", help="file merged under them (default: ./config.yaml if it exists)")
    q.add_argument("--no-base", action="store_true", help="validate the files alone")
    q.add_argument("--resolved", help="also write the configuration with defaults to this file")
    q = _command(sub, "estimate", cmd_estimate, "expected CPU-hours per stage and disk use of a configuration")
    q.add_argument("config", nargs="*", help="override files merged over the base (like --configfile)")
    q.add_argument("--base", help="base file (default: ./config.yaml)")
    q.add_argument("--cores", type=jconfig.positive_int, default=2, help="cores for the wall-time estimate (default 2)")
    q = _command(sub, "status", cmd_status, "how far a run is: stage per system, running jobs with rate and ETA, "
                 "skipped and failed systems")
    q.add_argument("run", nargs="?", help="results/<run_name> (default: the run of ./config.yaml)")
    q.add_argument("--summary", action="store_true", help="only the one-line summary")
    q = _command(sub, "config-doc", lambda a: print(jconfig.markdown_table(reference=a.reference)),
                 "print the configuration keys as a Markdown table")
    q.add_argument("--reference", action="store_true", help="with the type and unit columns (the documentation's "
                   "configuration reference)")
    _command(sub, "resolve-config", cmd_resolve_config, "write the validated configuration with every default "
             "filled in", cfg=True, out="YAML file written", force=True)


def _add_simulation_commands(sub):
    """lammps-command, table, create, compress, shear: the LAMMPS stages."""
    q = _command(sub, "lammps-command", cmd_lammps_command, "print the lmp command line of one stage, to run it by "
                 "hand in one folder: create -> initial.data, compress -> jammed.data + compress.tsv, shear -> "
                 "shear.dump + shear.tsv (docs/howto/lammps_by_hand.md)", cfg=True)
    q.add_argument("stage", choices=["create", "compress", "shear"], help="which LAMMPS script")
    q.add_argument("--seed", type=jconfig.positive_int, default=1, help="system seed (default 1)")
    q.add_argument("--table", default="hertz.table", help="table file written by 'jampy table'")
    q.add_argument("--ranks", type=jconfig.positive_int, default=1, help="MPI ranks")
    _command(sub, "table", cmd_table, "write the Hertzian pair_style table file", cfg=True,
             out="table file written (sections HERTZ_11, HERTZ_12, HERTZ_22)", force=True)
    stage = argparse.ArgumentParser(add_help=False)
    _add_cfg(stage)
    stage.add_argument("--seed", type=jconfig.positive_int, required=True, help="system seed")
    stage.add_argument("--table", required=True, help="table file written by 'jampy table'")
    stage.add_argument("--lammps-log", required=True, help="LAMMPS log: written plain while LAMMPS runs, left "
                       "gzipped (FILE.gz) when it finishes; FILE.gz given: FILE while it runs")
    stage.add_argument("--log", help="progress log (default: stderr)")
    stage.add_argument("--ranks", type=jconfig.positive_int, default=1, help="MPI ranks")
    stage.add_argument("--force", action="store_true", help="replace existing output files")
    _command(sub, "create", cmd_create, "random initial packing (LAMMPS create.lmp)", out="LAMMPS data file",
             parents=[stage])
    q = _command(sub, "compress", cmd_compress, "compress to p_target (LAMMPS compress.lmp)", parents=[stage])
    q.add_argument("--data-in", required=True, help="random packing (LAMMPS data file from 'jampy create')")
    q.add_argument("--out", required=True, help="jammed LAMMPS data file")
    q.add_argument("--record", required=True, help="per-step record (tsv)")
    q = _command(sub, "shear", cmd_shear, "AQS shear (LAMMPS shear.lmp) and shear.nc", parents=[stage])
    q.add_argument("--data-in", required=True, help="jammed packing (LAMMPS data file from 'jampy compress')")
    q.add_argument("--dump", required=True, help="LAMMPS text dump written (every frame, full precision)")
    q.add_argument("--record", required=True, help="per-frame record written (tsv)")
    q.add_argument("--nc", required=True, help="netCDF4 (AMBER) trajectory written")
    q.add_argument("--compress-record", help="compress.tsv of the packing: its unconverged steps go into shear.nc")


def _add_analysis_commands(sub):
    """analyse, analyse-window, report, record: one system's analysis, the ensemble report, records."""
    q = _command(sub, "analyse", cmd_analyse, "per-system analysis of shear.nc -> analysis.nc", cfg=True, nc=True,
                 out="analysis.nc written", log=True, force=True)
    q.add_argument("--frames", nargs="*", help="window chunks from `jampy analyse-window` (analysis.frames_per_job)")
    _command(sub, "certify", cmd_certify, "every frame the analysis of shear.nc uses taken to a certified local "
             "minimum (or shown past an instability) -> minima.nc (analysis.minima: certified)", cfg=True, nc=True,
             out="minima.nc written", log=True, force=True)
    q = _command(sub, "analyse-window", cmd_analyse_window, "diagonalise one chunk of a system's window frames "
                 "(analysis.frames_per_job) -> .npz read by `jampy analyse --frames`", cfg=True, nc=True,
                 out=".npz written", log=True, force=True)
    q.add_argument("--chunk", type=jconfig.non_negative_int, required=True, help="chunk index 0 .. n_chunks - 1")
    q = _command(sub, "report", cmd_report, "ensemble statistics, figures and report from analysis.nc files",
                 cfg=True, log=True, force=True)
    q.add_argument("--analysis", nargs="+", required=True, help="analysis.nc (or analysed record, records.dir/seed<K>.nc) of every system")
    q.add_argument("--shear", nargs="*", help="shear.nc files (for snapshot figures)")
    q.add_argument("--out-dir", required=True, help="directory of report.md, the figures and the tables")
    q.add_argument("--formats", nargs="+", default=None, metavar="EXT",
                   help="file formats of every figure, png required (default: the configuration's report.formats, png pdf)")
    q.add_argument("--league-md", default=None, metavar="FILE",
                   help="the league table's league.md (rule league) to link from report.md")
    q = _command(sub, "record", cmd_record, "compact per-system record to commit (records.dir/seed<K>.nc): the "
                 "analysis without per-snapshot particle arrays, or the simulation stage alone", cfg=True, nc=True,
                 out="record written (netCDF4)", log=True, force=True)
    q.add_argument("--analysis", help="its analysis.nc (analysis stage; without it: the simulation stage)")
    q.add_argument("--compress-record", help="its compress.tsv (compression steps and FIRE iterations)")
    q.add_argument("--benchmark", nargs="*", help="STAGE=FILE[,FILE...] Snakemake benchmark files "
                   "(stages prepare, jam, shear, analyse): the record keeps their CPU and wall time")


def _add_records_commands(sub):
    """pack, unpack, records, stride-study: kept packings and records."""
    packing = argparse.ArgumentParser(add_help=False)
    _add_cfg(packing)
    packing.add_argument("--seed", type=jconfig.positive_int, required=True, help="the system's seed")
    packing.add_argument("--run-dir", required=True, help="the run's folder (results/<run_name>)")
    _command(sub, "pack", cmd_pack, "a jammed packing kept for later (records.packings/seed<K>.packing.tar.gz): "
             "jammed.data, compress.tsv and their benchmarks, to go on without the compression",
             out="archive written (.tar.gz)", force=True, parents=[packing])
    q = _command(sub, "unpack", cmd_unpack, "restore a packing archive into the run's folder (checked: seed, "
                 "simulation configuration, SHA-256 of every file; never over an existing file)", parents=[packing])
    q.add_argument("--archive", required=True, help="records.packings/seed<K>.packing.tar.gz")
    q = _command(sub, "claims", cmd_claims, "the paper's main-text claims tested on a folder of analysed records, "
                 "each by a stated rule with paired statistics over systems")
    q.add_argument("dir", nargs="?", default="reproduction", help="folder of seed<K>.nc records (default reproduction)")
    q.add_argument("--format", choices=("text", "markdown"), default="text", help="output format (default text)")
    q = _command(sub, "paired", cmd_paired, "two analyses of the same systems paired by seed (e.g. FIRE's frames and "
                 "certified minima): event-frame numbers and rank curves as paired differences with paired SEMs")
    q.add_argument("a", help="folder of the first analysis' records (the difference is b - a)")
    q.add_argument("b", help="folder of the second analysis' records")
    q.add_argument("--format", choices=("text", "markdown"), default="text", help="output format (default text)")
    q = _command(sub, "records", cmd_records, "the records of a folder set against the paper: its main-text "
                 "statements beside ours, event and packing statistics, every system (docs/results/reproduction.md)",
                 force=True)
    q.add_argument("dir", nargs="?", default="reproduction", help="folder of seed<K>.nc records (default reproduction)")
    q.add_argument("--format", choices=("text", "markdown"), default="text", help="plain text with aligned columns "
                   "(default) or Markdown tables, each with its heading")
    from jampy.pipeline.record import RECORDS_SECTIONS

    q.add_argument("--section", nargs="+", choices=tuple(RECORDS_SECTIONS), metavar="NAME", help="print only these "
                   "parts: " + ", ".join(f"{k} ({v})" for k, v in RECORDS_SECTIONS.items()))
    q.add_argument("--no-headings", action="store_true", help="leave the headings out (a part to include under a "
                   "page's own headings, docs/results/_tables/)")
    q.add_argument("--figure", metavar="OUT_DIR", help="also draw figure S1 of every record (stress-strain curves "
                   "with their events, the sigma_xy(0) histogram) to OUT_DIR/records_stress_strain.{png,pdf} and CSVs")
    q.add_argument("--headline-figure", metavar="PNG", help="only draw figure 3 of the analysed records (the "
                   "rearranger's rank against dgamma), a small PNG for a page (docs/_static/headline.png)")
    q.add_argument("--report", metavar="OUT_DIR", help="only rebuild the ensemble report (report.md, every figure, "
                   "ranks.csv and the other tables of `jampy report`) from the analysed records, with the "
                   "configuration they record: no configuration file needed")
    q.add_argument("--league", metavar="OUT_DIR", help="only rebuild the league table of predictors (league.md, "
                   "league.png, league.csv of `jampy league`) from the analysed records and their seed<K>.league.nc, "
                   "with the configuration they record")
    q.add_argument("--against", metavar="DIR", help="a second folder of records: compare the two seed by seed "
                   "(paired differences B - A, the same events, FIRE iteration ratios)")
    q.add_argument("--update", metavar="FILE", help="also rewrite the generated parts of a Markdown file: the lines "
                   "between '<!-- begin: records -->' and '<!-- end: records -->', and the row of this N in the "
                   "table after '<!-- rows: size trend -->'")
    q.add_argument("--by-flow", action="store_true", help="compare the records whose frame t is a minimum with "
                   "those whose frame t is not (frame_t_flow): the event-frame numbers and every rank-curve cell, in "
                   "units of the combined SEM")
    q.add_argument("--frame-tolerance", type=jconfig.non_negative_int, help="with --against: two events are the same if their frames "
                   "differ by at most this many AQS steps (default jampy.pipeline.compare.FRAME_TOLERANCE, 2)")
    q = _command(sub, "flow-check", cmd_flow_check, "add the gradient flow's verdict on the selected frame t (a "
                 "minimum, or past the instability?) to analysed records written before the analysis computed it "
                 "(attributes frame_t_flow*; the record is otherwise unchanged)")
    q.add_argument("records", nargs="+", help="analysed records (records.dir/seed<K>.nc)")
    q.add_argument("--max-steps", type=jconfig.positive_int, help="the flow's step cap (default: the record's "
                   "analysis.flow_check_steps, or its default)")
    q.add_argument("--force", action="store_true", help="redo a record that has a verdict already")
    q = _command(sub, "stride-study", cmd_stride_study, "what analysis.window_stride k costs: stride-1 analyses "
                 "subsampled, deviations in units of the SEM over systems (docs/results/reproduction.md)")
    q.add_argument("path", help="a run folder (seed*/analysis.nc) or a records folder, analysed at stride 1")
    q.add_argument("--strides", type=jconfig.positive_int, nargs="+", default=[2, 5, 10, 20], help="strides to test")


def _add_league_commands(sub):
    """league-system, league, league-window: the league table of predictors."""
    q = _command(sub, "league-system", cmd_league_system, "league table, one system: score every predictor on the "
                 "window snapshots -> league.nc", cfg=True, nc=True, out="league.nc written", log=True, force=True)
    q.add_argument("--analysis", required=True, help="its analysis.nc")
    q = _command(sub, "league", cmd_league, "league table of rearrangement predictors over the ensemble (trains "
                 "the softness) -> league.csv, league_curves.csv, league.png, league.md", cfg=True, log=True, force=True)
    q.add_argument("--analysis", nargs="+", required=True, help="analysis.nc (or analysed record, records.dir/seed<K>.nc) of every system")
    q.add_argument("--league", nargs="+", required=True, help="league.nc of every system")
    q.add_argument("--shear", nargs="*", default=[], help="shear.nc of the systems whose league file keeps no window "
                   "coordinates (the softness is evaluated on them)")
    q.add_argument("--out-dir", required=True, help="directory of the league outputs")
    q = _command(sub, "league-window", cmd_league_window, "a league.nc without window coordinates, with the window "
                 "snapshots' coordinates added from its shear.nc (then the league needs no shear.nc)", cfg=True,
                 nc=True, out="league.nc written (not the input)", log=True, force=True)
    q.add_argument("--league", required=True, help="the league.nc without window coordinates")


def _add_file_commands(sub):
    """export, frame: snapshots for other programs, one frame analysed."""
    q = _command(sub, "export", cmd_export, "extended-XYZ snapshots (radius, c_i(T), vibrality, participation, "
                 "D2min) for OVITO / ASE", nc=True, out="FILE.extxyz: one multi-frame file (ase.io.write); "
                 "otherwise a directory of frameNNNNN.extxyz", force=True)
    q.add_argument("--analysis", help="its analysis.nc (event frame, critical-mode participation, D2min, window)")
    g = q.add_mutually_exclusive_group()
    g.add_argument("--frame", type=int, nargs="+", help="frames to export (default: the event frame t, else 0)")
    g.add_argument("--snapshots", action="store_true", help="every window snapshot of the analysis")
    q.add_argument("--T", type=jconfig.positive_int, nargs="+", default=[10, 50], help="horizons of the c_T<T> columns (tau)")
    q = _command(sub, "frame", cmd_frame, "analyse one frame (rattlers, Hessian, modes, vibrality, c_i(T))",
                 out="file written: .npz (numpy) or .nc (netCDF4)", force=True)
    q.add_argument("input", help="shear.nc or a LAMMPS text dump")
    q.add_argument("--frame", type=int, default=0, help="frame index (negative counts from the end; default 0)")
    q.add_argument("--diameters", type=jconfig.positive_float, nargs="+",
                   help="diameter per LAMMPS type, required for a dump (a shear.nc holds its own)")
    q.add_argument("--T-max", type=jconfig.positive_int, default=100, help="horizons T = 1..T_max for c_i(T) (default 100)")


def build_parser() -> argparse.ArgumentParser:
    """The ``jampy`` command line: every subcommand, the user commands listed first in ``--help``."""
    from jampy import __version__

    p = argparse.ArgumentParser(prog="jampy", description=__doc__.splitlines()[0],
                                usage="jampy [-h] [--version] [--debug] COMMAND ...")
    p.add_argument("--version", action="version", version=f"jampy {__version__}")
    p.add_argument("--debug", action="store_true", help="show the Python traceback of an error")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in (_add_config_commands, _add_simulation_commands, _add_analysis_commands, _add_records_commands,
                _add_league_commands, _add_file_commands):
        add(sub)
    _group_help(p, sub)
    return p


#: the commands a user types; the others are what the Snakemake rules call (one per rule)
USER_COMMANDS = ("validate", "estimate", "status", "records", "stride-study", "config-doc", "lammps-command", "report", "export", "frame")


def _base_config(args):
    """./config.yaml, read by validate and estimate as the base of the files given (unless --no-base)."""
    return [] if getattr(args, "no_base", False) or getattr(args, "base", None) else [Path("config.yaml")]


def _packing_members(args):
    from jampy.io import packing

    return [Path(args.run_dir) / m for m in packing.members(args.seed)]


def _benchmark_files(args):
    return [f for b in (args.benchmark or []) for f in b.split("=", 1)[-1].split(",") if f]


#: what every subcommand reads and writes, by the names of its arguments: the write rule
#: (:func:`jampy.io.outputs.enforce`) is applied from this table before any command runs, and
#: tests/test_write_rule.py checks that it classifies every argument of every subcommand
COMMAND_FILES = {
    "validate": CommandFiles(inputs=("config", "base"), outputs=("resolved",), other=("no_base", "force"),
                             implicit_inputs=_base_config),
    "estimate": CommandFiles(inputs=("config", "base"), other=("cores",), implicit_inputs=_base_config),
    "status": CommandFiles(inputs=("run",), other=("summary",)),
    "config-doc": CommandFiles(other=("reference",)),
    "resolve-config": CommandFiles(inputs=("config",), outputs=("out",), other=("config_json", "force")),
    "lammps-command": CommandFiles(inputs=("config", "table"), other=("config_json", "stage", "seed", "ranks")),
    "table": CommandFiles(inputs=("config",), outputs=("out",), other=("config_json", "force")),
    "create": CommandFiles(inputs=("config", "table"), outputs=("out",), logs=("lammps_log", "log"),
                           other=("config_json", "seed", "ranks", "force")),
    "compress": CommandFiles(inputs=("config", "table", "data_in"), outputs=("out", "record"),
                             logs=("lammps_log", "log"), other=("config_json", "seed", "ranks", "force")),
    "shear": CommandFiles(inputs=("config", "table", "data_in", "compress_record"), outputs=("dump", "record", "nc"),
                          logs=("lammps_log", "log"), other=("config_json", "seed", "ranks", "force")),
    "analyse": CommandFiles(inputs=("config", "nc", "frames"), outputs=("out",), logs=("log",),
                            other=("config_json", "force")),
    "certify": CommandFiles(inputs=("config", "nc"), outputs=("out",), logs=("log",), other=("config_json", "force")),
    "analyse-window": CommandFiles(inputs=("config", "nc"), outputs=("out",), logs=("log",),
                                   other=("config_json", "chunk", "force")),
    "report": CommandFiles(inputs=("config", "analysis", "shear", "league_md"), folders={"out_dir": ("report.md",)},
                           logs=("log",), other=("config_json", "formats", "force")),
    "record": CommandFiles(inputs=("config", "nc", "analysis", "compress_record"), outputs=("out",), logs=("log",),
                           other=("config_json", "benchmark", "force"), implicit_inputs=_benchmark_files),
    "pack": CommandFiles(inputs=("config", "run_dir"), outputs=("out",), other=("config_json", "seed", "force"),
                         implicit_inputs=_packing_members),
    # never over an existing jammed.data or compress.tsv (no --force)
    "unpack": CommandFiles(inputs=("config", "archive"),
                           folders={"run_dir": ("seed{seed}/jammed.data", "seed{seed}/compress.tsv")},
                           other=("config_json", "seed")),
    "records": CommandFiles(inputs=("dir", "against"), outputs=("headline_figure",),
                            folders={"figure": ("records_stress_strain*",), "report": ("report.md",),
                                     "league": ("league.md", "league.csv")},
                            edits=("update",), other=("by_flow", "frame_tolerance", "force", "format", "section",
                                                      "no_headings")),
    "flow-check": CommandFiles(edits=("records",), other=("max_steps", "force")),
    "stride-study": CommandFiles(inputs=("path",), other=("strides",)),
    "claims": CommandFiles(inputs=("dir",), other=("format",)),
    "paired": CommandFiles(inputs=("a", "b"), other=("format",)),
    "league-system": CommandFiles(inputs=("config", "nc", "analysis"), outputs=("out",), logs=("log",),
                                  other=("config_json", "force")),
    "league": CommandFiles(inputs=("config", "analysis", "league", "shear"),
                           folders={"out_dir": ("league.md", "league.csv")}, logs=("log",),
                           other=("config_json", "force")),
    "league-window": CommandFiles(inputs=("config", "nc", "league"), outputs=("out",), logs=("log",),
                                  other=("config_json", "force")),
    "export": CommandFiles(inputs=("nc", "analysis"), outputs=("out",), folders={"out": ("frame*.extxyz",)},
                           other=("frame", "snapshots", "T", "force"),
                           folder_if=lambda a, d: Path(a.out).suffix not in (".extxyz", ".xyz")),
    "frame": CommandFiles(inputs=("input",), outputs=("out",), other=("frame", "diameters", "T_max", "force")),
}


def subcommands(parser: argparse.ArgumentParser) -> dict:
    """name -> parser of every subcommand of ``parser`` (:func:`build_parser`): the CLI's registry."""
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def option_names(parser: argparse.ArgumentParser) -> dict:
    """dest -> the option that sets it (``"data_in" -> "--data-in"``; a positional: its name)."""
    return {a.dest: (a.option_strings[-1] if a.option_strings else a.dest) for a in parser._actions}


def _group_help(p, sub) -> None:
    """``jampy --help``: the user commands first, the commands the rules call apart."""
    helps = {a.dest: a.help for a in sub._choices_actions}
    sub.help = argparse.SUPPRESS

    def block(names):
        return "\n".join(f"  {n:<16}{helps.get(n, '')}" for n in names)

    rules = [n for n in sub.choices if n not in USER_COMMANDS]
    p.epilog = ("commands for you:\n" + block([n for n in USER_COMMANDS if n in sub.choices])
                + "\n\ncommands the Snakemake rules call (by hand too, each with explicit paths):\n" + block(rules)
                + "\n\n`jampy COMMAND --help` describes one.")
    p.formatter_class = argparse.RawDescriptionHelpFormatter


def main(argv=None):
    try:
        return _main(argv)
    except BrokenPipeError:  # `jampy ... | head`: the reader has gone; stop quietly, as cat and ls do
        return _stdout_gone()


def _stdout_gone() -> int:
    """Point stdout at /dev/null (its flush at exit would fail again) and return 141, a shell's status after
    SIGPIPE (128 + 13)."""
    import os

    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    return 141


def _main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        from jampy.io.outputs import enforce

        enforce(args, COMMAND_FILES[args.command], option_names(subcommands(parser)[args.command]))
        args.write_rule_passed = True  # its --log is then no input: a failure may be noted there
        args.func(args)
    except BrokenPipeError:
        raise
    except jconfig.ConfigError as exc:
        _note_failure(args, f"jampy: error: {' '.join(str(exc).split())}")
        if args.debug:
            raise
        print(f"jampy: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        _note_failure(args, "jampy: error: interrupted")
        print("jampy: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # LammpsError, I/O, HDF, bad files: one clear line, non-zero status
        text = _disk_full(args, exc) or _one_line(exc)
        _note_failure(args, f"jampy: error: {text}")
        if args.debug:
            raise
        print(f"jampy: error: {text}", file=sys.stderr)
        return 1
    return 0


def _disk_full(args, exc) -> str | None:
    """For an error of a full disk, the line naming what the command was writing (an error of netCDF or HDF5
    does not name the file), else None."""
    from jampy.io.outputs import written_paths

    outs = written_paths(args, COMMAND_FILES.get(getattr(args, "command", ""), CommandFiles()))
    if getattr(exc, "errno", None) != errno.ENOSPC and "No space left" not in str(exc):
        import shutil

        try:  # netCDF/HDF5 report a full disk as their own error: look at the free space where the outputs go
            if not outs or shutil.disk_usage(outs[0].parent if outs[0].parent.exists() else ".").free > DISK_FULL_BYTES:
                return None
        except OSError:
            return None
    names = ", ".join(str(p) for p in outs) or "its output"
    return (f"{names}: disk full (no space left on the device; {' '.join(str(exc).split())[:120]}): free space "
            "and rerun (a file written under a temporary name is not left behind)")


#: free bytes below which an error while writing is reported as a full disk
DISK_FULL_BYTES = 1 << 20


def _note_failure(args, line: str) -> None:
    """The error line, also appended to the command's progress log (``--log``): the job's log then ends with it,
    and ``jampy status`` reports the system as failed (not running)."""
    log = getattr(args, "log", None)
    if not log or not getattr(args, "write_rule_passed", False):
        return
    try:
        with open(log, "a") as fh:
            fh.write(f"[{time.strftime('%H:%M:%S')}] {line}\n")
    except OSError:
        pass  # the log cannot be written: stderr still has the line


def _one_line(exc) -> str:
    """An exception as one line that names the file where Python knows it (OSError), with a remedy."""
    if isinstance(exc, OSError) and getattr(exc, "filename", None):
        hint = {PermissionError: "check the permissions of the file or folder",
                IsADirectoryError: "give a file name, not a folder",
                FileNotFoundError: "check the path"}.get(type(exc), "check the file")
        return f"{exc.filename}: {exc.strerror or exc} ({hint}; --debug shows the traceback)"
    text = " ".join(str(exc).split()) or type(exc).__name__
    if isinstance(exc, (ValueError, OSError)):
        return text
    return f"{type(exc).__name__}: {text} (--debug shows the traceback)"


if __name__ == "__main__":
    sys.exit(main())
