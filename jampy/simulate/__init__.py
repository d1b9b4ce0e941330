"""The LAMMPS stage: Hertzian table, LAMMPS runtime, and the create / compress / shear protocols.

:mod:`table` writes the tabulated Hertzian potential; :mod:`lammps_env` finds the
``lmp`` binary and MPI of the ``lammps[mpi]`` wheel; :mod:`runner` maps the validated
configuration onto the ``-var`` variables of the scripts in ``lammps_inputs/``
(shipped inside this package as ``jampy/simulate/lammps_inputs``) and runs them.
"""
