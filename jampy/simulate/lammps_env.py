"""Locate the LAMMPS of the ``lammps[mpi]`` wheel and make it loadable.

The PyPI wheel's ``liblammps.so`` links MPICH's ``libmpi.so.12``, which the
``mpich`` wheel installs into ``<venv>/lib``: a directory that is not on the
dynamic loader's path. The ``lmp`` console script copes by setting
``LD_LIBRARY_PATH`` for its child process; the Python module does not. This
module does both jobs for jampy without the user touching ``LD_LIBRARY_PATH``:

- :func:`lammps` preloads ``libmpi.so.12`` with ``RTLD_GLOBAL`` (so that the
  later ``dlopen`` of ``liblammps.so`` resolves it) and returns a
  :class:`lammps.lammps` instance;
- :func:`lmp_command` and :func:`lmp_environment` give the real ``lmp``
  binary and an environment for running it (optionally under ``mpiexec``).
"""

from __future__ import annotations

import ctypes
import functools
import os
import shutil
import sys
from pathlib import Path


@functools.cache
def mpi_library_dir() -> Path | None:
    """Directory that holds MPICH's ``libmpi.so.12`` from the ``mpich`` wheel.

    Looks at the installed distribution's file list first, then at
    ``sys.prefix/lib``. Returns None where no such library is installed (a
    LAMMPS built without MPI needs none).
    """
    try:
        from importlib import metadata

        for f in metadata.files("mpich") or ():
            if f.name == "libmpi.so.12":
                return Path(f.locate()).resolve().parent
    except Exception:  # mpich not installed as a distribution
        pass
    candidate = Path(sys.prefix) / "lib" / "libmpi.so.12"
    return candidate.parent if candidate.exists() else None


@functools.cache
def preload_mpi() -> Path | None:
    """Load ``libmpi.so.12`` globally so that ``liblammps.so`` can resolve it."""
    libdir = mpi_library_dir()
    if libdir is None:
        return None
    lib = libdir / "libmpi.so.12"
    ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
    return lib


def lammps(cmdargs=None, quiet=True, **kwargs):
    """A :class:`lammps.lammps` instance, with MPI preloaded.

    Parameters
    ----------
    cmdargs : list of str, optional
        LAMMPS command-line arguments. With ``quiet`` (default), ``-log none
        -screen none`` are added unless ``cmdargs`` already sets them.
    """
    preload_mpi()
    from lammps import lammps as _lammps

    args = list(cmdargs or [])
    if quiet:
        if "-log" not in args:
            args += ["-log", "none"]
        if "-screen" not in args:
            args += ["-screen", "none"]
    return _lammps(cmdargs=args, **kwargs)


@functools.cache
def lmp_binary() -> Path:
    """Path of the real ``lmp`` executable shipped inside the wheel."""
    import importlib.util

    spec = importlib.util.find_spec("lammps")
    if spec is None or spec.origin is None:
        raise RuntimeError("the 'lammps' Python package is not installed (pip install 'lammps[mpi]')")
    exe = Path(spec.origin).parent / "lmp"
    if not exe.exists():
        found = shutil.which("lmp")
        if found is None:
            raise RuntimeError(f"no LAMMPS executable found at {exe} nor on PATH")
        exe = Path(found)
    return exe


def lmp_environment(base=None, omp_threads: int = 1) -> dict:
    """Environment for the ``lmp`` binary: MPI library on the loader path."""
    env = dict(os.environ if base is None else base)
    libdir = mpi_library_dir()
    if libdir is not None:
        old = env.get("LD_LIBRARY_PATH", "")
        env["LD_LIBRARY_PATH"] = f"{libdir}:{old}" if old else str(libdir)
    env.setdefault("OMP_NUM_THREADS", str(omp_threads))
    return env


def lmp_command(ranks: int = 1) -> list[str]:
    """Command prefix that starts LAMMPS, under ``mpiexec -n ranks`` if ranks > 1."""
    exe = str(lmp_binary())
    if ranks <= 1:
        return [exe]
    mpiexec = Path(sys.prefix) / "bin" / "mpiexec"
    launcher = str(mpiexec) if mpiexec.exists() else shutil.which("mpiexec")
    if launcher is None:
        raise RuntimeError("ranks > 1 needs mpiexec (install lammps[mpi])")
    return [launcher, "-n", str(ranks), exe]
