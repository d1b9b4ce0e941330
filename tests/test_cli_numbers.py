"""Numbers given on the command line are checked as the configuration's are: one line naming the option and
the value, before any work (argparse ``type=`` validators shared by every subcommand, jampy.config)."""

from __future__ import annotations

import argparse

import pytest

from jampy import cli
from jampy import config as jconfig

#: integer arguments that may be negative by design (a frame index counts from the end)
SIGNED = {"frame"}


@pytest.mark.parametrize("argv,option,value", [
    (["stride-study", "results/x", "--strides", "0"], "--strides", "0"),
    (["stride-study", "results/x", "--strides", "5", "-2"], "--strides", "-2"),
    (["frame", "shear.nc", "--out", "f.npz", "--T-max", "0"], "--T-max", "0"),
    (["frame", "shear.nc", "--out", "f.npz", "--T-max", "-5"], "--T-max", "-5"),
    (["frame", "shear.nc", "--out", "f.npz", "--diameters", "1", "nan"], "--diameters", "nan"),
    (["frame", "shear.nc", "--out", "f.npz", "--diameters", "0", "1.4"], "--diameters", "0"),
    (["records", "reproduction", "--against", "reproduction_ftol", "--frame-tolerance", "-1"], "--frame-tolerance",
     "-1"),
    (["estimate", "--cores", "0"], "--cores", "0"),
    (["estimate", "--cores", "1.5"], "--cores", "1.5"),
    (["export", "--nc", "shear.nc", "--out", "d", "--T", "0"], "--T", "0"),
    (["lammps-command", "shear", "--config", "config.yaml", "--ranks", "0"], "--ranks", "0"),
    (["create", "--config", "c.yaml", "--seed", "0", "--table", "t", "--out", "o", "--lammps-log", "l"], "--seed",
     "0"),
    (["analyse-window", "--config", "c.yaml", "--nc", "s.nc", "--out", "o.npz", "--chunk", "-1"], "--chunk", "-1"),
    (["flow-check", "r.nc", "--max-steps", "0"], "--max-steps", "0"),
])
def test_bad_numbers_are_refused_in_one_line(argv, option, value, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "Traceback" not in "\n".join(err)
    assert option in err[-1] and value in err[-1] and ("must be" in err[-1] or "is not" in err[-1]), err


def test_every_number_argument_is_validated():
    """No subcommand takes a plain int or float: each uses a shared validator (a new one must too)."""
    plain = [(name, a.dest) for name, q in cli.subcommands(cli.build_parser()).items() for a in q._actions
             if a.type in (int, float) and a.dest not in SIGNED]
    assert plain == []


def test_the_validators():
    assert jconfig.positive_int("3") == 3 and jconfig.non_negative_int("0") == 0
    assert jconfig.positive_float("1e-3") == pytest.approx(1e-3)
    for check, text in ((jconfig.positive_int, "0"), (jconfig.positive_int, "2.0"), (jconfig.non_negative_int, "-1"),
                        (jconfig.positive_float, "inf"), (jconfig.positive_float, "-0.1"), (jconfig.positive_float, "x")):
        with pytest.raises(argparse.ArgumentTypeError):
            check(text)
