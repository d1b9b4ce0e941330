"""What a user meets at the command line: every subcommand's usage line, one-line errors, a closed pipe."""

import os
import subprocess
import sys

import pytest

from _tiny import ROOT
from jampy import cli


def _subcommands():
    import argparse

    p = cli.build_parser()
    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


@pytest.mark.parametrize("name", sorted(_subcommands()))
def test_usage_line_names_the_command(name, capsys):
    """`jampy NAME --help` starts `usage: jampy NAME [-h]` (not the main parser's usage run into it)."""
    with pytest.raises(SystemExit) as exc:
        cli.main([name, "--help"])
    assert exc.value.code == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith(f"usage: jampy {name} [-h]"), first


def test_estimate_without_config_yaml_is_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["estimate"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "config.yaml" in err and "TypeError" not in err, err


@pytest.mark.parametrize("command", [["validate"], ["estimate"]])
def test_an_overlay_alone_says_it_is_one(command, tmp_path, monkeypatch, capsys):
    """tests/config/tiny.yaml read without config.yaml under it: one line that says it is an overlay."""
    monkeypatch.chdir(tmp_path)
    assert cli.main([*command, str(ROOT / "tests/config/tiny.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "overlay" in err and "tiny.yaml" in err, err


@pytest.mark.parametrize("argv", [["config-doc"], ["estimate", "config.yaml"], ["validate", "config.yaml"],
                                  ["lammps-command", "shear", "--config", "config.yaml"], ["--help"],
                                  ["records", "--help"]])
def test_closed_pipe_is_quiet(argv):
    """`jampy ... | head -1`: the reader gone before jampy writes; nothing on stderr, a shell's SIGPIPE status."""
    r, w = os.pipe()
    os.close(r)
    try:
        p = subprocess.run([sys.executable, "-m", "jampy.cli", *argv], stdout=w, stderr=subprocess.PIPE, text=True,
                           cwd=ROOT, timeout=120)
    finally:
        os.close(w)
    # argparse's --help ignores a write error itself (status 0); a command stops with 128 + SIGPIPE
    assert p.stderr == "" and p.returncode == (0 if "--help" in argv else 141), (p.returncode, p.stderr)
