"""The write rule of every command (jampy.io.outputs): an output is never an input, never an earlier result
without --force, and written whole.

The walk below takes every subcommand from the CLI's own registry (the argparse subparsers), so a command
added later is checked too: its arguments must all be classified in ``jampy.cli.COMMAND_FILES``, and for each
of its outputs the rule must refuse an input given as the output and an existing output without --force.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np
import pytest

from jampy import cli
from jampy.io import outputs

REGISTRY = cli.subcommands(cli.build_parser())

#: commands that never replace an existing output, with or without --force (what they refuse instead)
NEVER_REPLACE = {"unpack": "a kept packing is never restored over an existing jammed.data or compress.tsv"}

#: the written bytes of every input of the walk (checked unchanged after each refusal)
CONTENT = b"input of the write-rule walk\n"


def _run(argv, capsys):
    rc = cli.main([str(a) for a in argv])
    return rc, capsys.readouterr().err.strip()


def _actions(parser):
    return [a for a in parser._actions if not isinstance(a, argparse._HelpAction)]


def test_every_subcommand_declares_its_files():
    """Every argument of every subcommand is an input, an output, a log, an edited file or not a file."""
    assert set(REGISTRY) == set(cli.COMMAND_FILES), set(REGISTRY) ^ set(cli.COMMAND_FILES)
    for name, parser in REGISTRY.items():
        files = cli.COMMAND_FILES[name]
        dests = {a.dest for a in _actions(parser)}
        assert dests == files.dests(), (name, "unclassified:", dests - files.dests(), "unknown:",
                                        files.dests() - dests)
        if files.writes() and name not in NEVER_REPLACE:
            assert "force" in dests, f"jampy {name} writes files but has no --force"


def _value(action, path):
    if action.choices:
        return [str(next(iter(action.choices)))]
    if action.nargs == 0:
        return []
    return [str(path)]


def _argv(name, parser, tmp: Path, values: dict | None = None, *, force=False):
    """A command line of ``name`` naming a distinct path in ``tmp`` for every file argument (``values``
    overrides), and the least value for every other required argument."""
    files = cli.COMMAND_FILES[name]
    values = dict(values or {})
    fileish = {*files.inputs, *files.outputs, *files.folders, *files.logs, *files.edits}
    argv = [name]
    positional = []
    for a in _actions(parser):
        required = a.required or (not a.option_strings and a.nargs not in ("?", "*"))
        in_group = any(a in g._group_actions and g.required for g in parser._mutually_exclusive_groups)
        if a.dest in ("config_json",):
            continue
        if a.dest in fileish or a.dest in values:
            val = [str(values.get(a.dest, tmp / f"{a.dest}"))]
        elif required or (in_group and a.dest == "config"):
            if a.choices:
                val = [str(next(iter(a.choices)))]
            elif a.type in (int, float) or getattr(a.type, "__name__", "").startswith(("positive", "non_negative")):
                val = ["1"]
            else:
                val = ["x"]
        elif a.dest == "force" and force:
            argv.append("--force")
            continue
        else:
            continue
        if a.option_strings:
            argv += [a.option_strings[-1], *val]
        else:
            positional += val
    return argv + positional


def _inputs(name, tmp: Path):
    files = cli.COMMAND_FILES[name]
    made = {}
    for d in (*files.inputs, *files.edits):
        p = tmp / d
        p.write_bytes(CONTENT)
        made[d] = p
    return made


def _output_dests(name):
    files = cli.COMMAND_FILES[name]
    return [*files.outputs, *(d for d in files.folders if d not in files.outputs), *files.logs]


CASES = [(name, out, inp) for name in sorted(REGISTRY) for out in _output_dests(name)
         for inp in (*cli.COMMAND_FILES[name].inputs, *cli.COMMAND_FILES[name].edits)]


@pytest.mark.parametrize("name,out,inp", CASES, ids=[f"{n}:{o}={i}" for n, o, i in CASES])
def test_an_input_given_as_output_is_refused(name, out, inp, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    ins = _inputs(name, tmp_path)
    for force in (False, True):
        rc, err = _run(_argv(name, REGISTRY[name], tmp_path, {out: ins[inp]}, force=force), capsys)
        assert rc == 1 and "is also an input" in err and "\n" not in err, (name, out, inp, err)
        assert all(p.read_bytes() == CONTENT for p in ins.values())


def test_a_link_to_an_input_is_refused_as_output(tmp_path, capsys):
    src = tmp_path / "shear.nc"
    src.write_bytes(CONTENT)
    link = tmp_path / "other" / "link.npz"
    link.parent.mkdir()
    link.symlink_to(src)
    rc, err = _run(["frame", src, "--out", link, "--force"], capsys)
    assert rc == 1 and "is also an input" in err
    hard = tmp_path / "hard.npz"
    os.link(src, hard)
    rc, err = _run(["frame", src, "--out", hard, "--force"], capsys)
    assert rc == 1 and "is also an input" in err
    assert src.read_bytes() == CONTENT


def _make_existing(name, dest, tmp: Path, args_for_format: dict):
    """Create the existing output of ``dest``: the file, or the files its folder is written with."""
    files = cli.COMMAND_FILES[name]
    p = tmp / dest
    if dest in files.folders and (dest not in files.outputs or files.folder_if is not None):
        made = []
        for pat in files.folders[dest]:
            f = p / pat.format(**args_for_format).replace("*", "0")
            f.parent.mkdir(parents=True, exist_ok=True)
            f.write_bytes(b"earlier result\n")
            made.append(f)
        return made
    p.write_bytes(b"earlier result\n")
    return [p]


WRITES = [(name, d) for name in sorted(REGISTRY) for d in (*cli.COMMAND_FILES[name].outputs,
                                                            *(f for f in cli.COMMAND_FILES[name].folders
                                                              if f not in cli.COMMAND_FILES[name].outputs))]


@pytest.mark.parametrize("name,dest", WRITES, ids=[f"{n}:{d}" for n, d in WRITES])
def test_an_existing_output_needs_force(name, dest, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _inputs(name, tmp_path)
    made = _make_existing(name, dest, tmp_path, {"seed": 1})
    rc, err = _run(_argv(name, REGISTRY[name], tmp_path), capsys)
    assert rc == 1 and ("pass --force" in err or name in NEVER_REPLACE) and "\n" not in err, (name, dest, err)
    assert all(f.read_bytes() == b"earlier result\n" for f in made)
    if name in NEVER_REPLACE:
        return
    rc, err = _run(_argv(name, REGISTRY[name], tmp_path, force=True), capsys)
    assert "pass --force" not in err and "also an input" not in err, (name, dest, err)


# ---------------------------------------------------------------- the cases found by hand, with real files

def _dump_frame(pk) -> str:
    """One LAMMPS text-dump frame of a packing (types 1 small, 2 large)."""
    types = np.where(pk.diameters > pk.diameters.min(), 2, 1)
    rows = "".join(f"{i + 1} {t} {float(x)!r} {float(y)!r}\n" for i, (t, (x, y)) in enumerate(zip(types, pk.positions)))
    return (f"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{pk.n}\nITEM: BOX BOUNDS xy xz yz pp pp pp\n"
            f"0 {float(pk.box.lx)!r} {float(pk.box.xy)!r}\n0 {float(pk.box.ly)!r} 0\n-0.5 0.5 0\nITEM: ATOMS id type x y\n{rows}")


def small_shear_nc(path, seed=1, config_hash="0123456789ab"):
    """A two-frame shear.nc of the jammed N = 32 fixture packing with its identity (seed, config_hash)."""
    from conftest import load_packing

    from jampy.io.shear_nc import write_shear_netcdf

    pk = load_packing("n32")
    box = f"{float(pk.box.lx)!r} {float(pk.box.ly)!r} {float(pk.box.xy)!r}"
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = path.with_suffix(".tsv")
    rec.write_text("# frame strain shear_stress potential_energy pressure fire_iterations rms_force energy_change "
                   f"converged box_lx box_ly box_xy\n0 0 0 0.1 0.01 5 0 0 1 {box}\n"
                   f"1 0 0 0.1 0.01 5 0 0 1 {box}\n")
    dump = path.with_suffix(".dump")
    dump.write_text(_dump_frame(pk) * 2)
    write_shear_netcdf(path, dump, rec, [float(pk.diameters.min()), float(pk.diameters.max())], attrs={"seed": seed, "config_hash": config_hash})
    return path


def test_frame_refuses_its_input_as_output(tmp_path, capsys):
    nc = small_shear_nc(tmp_path / "seed1/shear.nc")
    before = nc.read_bytes()
    rc, err = _run(["frame", nc, "--out", nc], capsys)
    assert rc == 1 and "is also an input" in err
    assert nc.read_bytes() == before


def test_frame_twice_needs_force(tmp_path, capsys):
    nc = small_shear_nc(tmp_path / "seed1/shear.nc")
    out = tmp_path / "frame.npz"
    assert _run(["frame", nc, "--out", out, "--T-max", "3"], capsys)[0] == 0
    first = out.read_bytes()
    rc, err = _run(["frame", nc, "--out", out, "--T-max", "4"], capsys)
    assert rc == 1 and f"--out {out} exists: pass --force" in err
    assert out.read_bytes() == first
    assert _run(["frame", nc, "--out", out, "--T-max", "4", "--force"], capsys)[0] == 0
    with np.load(out) as z:
        assert len(z["T"]) == 4


def test_validate_refuses_to_write_over_config_yaml(tmp_path, capsys, monkeypatch):
    from _tiny import ROOT

    monkeypatch.chdir(tmp_path)
    cfg = tmp_path / "config.yaml"
    cfg.write_bytes((ROOT / "config.yaml").read_bytes())
    before = cfg.read_bytes()
    rc, err = _run(["validate", "--resolved", "config.yaml"], capsys)
    assert rc == 1 and "is also an input" in err
    assert cfg.read_bytes() == before
    rc, err = _run(["validate", "--resolved", "resolved.yaml"], capsys)
    assert rc == 0 and (tmp_path / "resolved.yaml").exists()
    rc, err = _run(["validate", "--resolved", "resolved.yaml"], capsys)
    assert rc == 1 and "pass --force" in err


def test_analyse_refuses_its_config_as_output_even_with_force(tmp_path, capsys):
    from _tiny import ROOT

    cfg = tmp_path / "c.yaml"
    cfg.write_bytes((ROOT / "config.yaml").read_bytes())
    before = cfg.read_bytes()
    nc = small_shear_nc(tmp_path / "seed1/shear.nc")
    rc, err = _run(["analyse", "--config", cfg, "--nc", nc, "--out", cfg, "--force"], capsys)
    assert rc == 1 and "is also an input" in err and "--config" in err
    assert cfg.read_bytes() == before


def test_a_lammps_log_over_the_packing_is_refused(tmp_path, capsys):
    from _tiny import ROOT

    cfg = tmp_path / "c.yaml"
    cfg.write_bytes((ROOT / "config.yaml").read_bytes())
    data = tmp_path / "seed1/initial.data"
    data.parent.mkdir()
    data.write_bytes(CONTENT)
    rc, err = _run(["compress", "--config", cfg, "--seed", 1, "--table", tmp_path / "hertz.table", "--data-in", data,
                    "--out", tmp_path / "seed1/jammed.data", "--record", tmp_path / "seed1/compress.tsv",
                    "--lammps-log", data], capsys)
    assert rc == 1 and "--lammps-log" in err and "is also an input" in err
    assert data.read_bytes() == CONTENT


def test_create_refuses_to_write_over_an_existing_file(tmp_path, capsys):
    from _tiny import ROOT

    cfg = tmp_path / "c.yaml"
    cfg.write_bytes((ROOT / "config.yaml").read_bytes())
    other = tmp_path / "other.yaml"
    other.write_bytes(CONTENT)
    rc, err = _run(["create", "--config", cfg, "--seed", 1, "--table", tmp_path / "hertz.table", "--out", other,
                    "--lammps-log", tmp_path / "create.lammps.log"], capsys)
    assert rc == 1 and f"--out {other} exists: pass --force" in err
    assert other.read_bytes() == CONTENT


def test_export_refuses_to_replace_frames_in_a_folder(tmp_path, capsys):
    nc = small_shear_nc(tmp_path / "seed1/shear.nc")
    out = tmp_path / "frames"
    out.mkdir()
    old = out / "frame00000.extxyz"
    old.write_text("earlier export\n")
    rc, err = _run(["export", "--nc", nc, "--out", out, "--frame", 0], capsys)
    assert rc == 1 and "pass --force" in err and "frame00000.extxyz" in err
    assert old.read_text() == "earlier export\n"
    assert _run(["export", "--nc", nc, "--out", out, "--frame", 0, "--force"], capsys)[0] == 0
    assert old.read_text() != "earlier export\n"


def test_export_refuses_an_existing_extxyz_file(tmp_path, capsys):
    nc = small_shear_nc(tmp_path / "seed1/shear.nc")
    out = tmp_path / "frames.extxyz"
    out.write_text("earlier export\n")
    rc, err = _run(["export", "--nc", nc, "--out", out, "--frame", 0], capsys)
    assert rc == 1 and "pass --force" in err
    assert out.read_text() == "earlier export\n"


# ---------------------------------------------------------------- writes are atomic

def _replaced_into_place(monkeypatch):
    """Record every os.replace(src, dst): a writer that goes through jampy.io.paths.atomic renames a temporary
    file of the output's folder onto the output."""
    calls = []
    real = os.replace

    def spy(src, dst, *a, **k):
        calls.append((Path(src), Path(dst)))
        return real(src, dst, *a, **k)

    monkeypatch.setattr(os, "replace", spy)
    return calls


@pytest.mark.parametrize("suffix", [".npz", ".nc"])
def test_frame_writes_atomically(suffix, tmp_path, capsys, monkeypatch):
    nc = small_shear_nc(tmp_path / "seed1/shear.nc")
    out = tmp_path / f"frame{suffix}"
    calls = _replaced_into_place(monkeypatch)
    assert _run(["frame", nc, "--out", out, "--T-max", "2"], capsys)[0] == 0
    assert any(dst == out and src.parent == out.parent and src != out for src, dst in calls), calls
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["seed1", out.name])


def test_resolved_config_and_table_are_written_atomically(tmp_path, capsys, monkeypatch):
    from _tiny import ROOT

    cfg = tmp_path / "c.yaml"
    cfg.write_bytes((ROOT / "config.yaml").read_bytes())
    calls = _replaced_into_place(monkeypatch)
    for argv, out in ((["resolve-config", "--config", cfg, "--out", tmp_path / "r.yaml"], tmp_path / "r.yaml"),
                      (["validate", cfg, "--no-base", "--resolved", tmp_path / "v.yaml"], tmp_path / "v.yaml"),
                      (["table", "--config", cfg, "--out", tmp_path / "hertz.table"], tmp_path / "hertz.table")):
        assert _run(argv, capsys)[0] == 0
        assert any(dst == out and src.parent == out.parent for src, dst in calls), (argv, calls)


def test_the_rule_is_one_helper(tmp_path):
    """enforce() itself: outputs equal to each other are refused too."""
    ns = argparse.Namespace(a=str(tmp_path / "x"), b=str(tmp_path / "x"), force=True)
    with pytest.raises(outputs.OutputError, match="are one file"):
        outputs.enforce(ns, outputs.CommandFiles(outputs=("a", "b"), other=("force",)))
