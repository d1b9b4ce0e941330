"""Per-frame physics of a jammed packing (method.md sections 1, 4, 5): pure functions, no I/O.

:mod:`potential` (Hertzian pair energy and forces), :mod:`hessian` (forces, virial
stress, dynamical matrix), :mod:`rattlers` (iterative removal of under-coordinated
disks), :mod:`d2min` (Falk-Langer non-affine displacement), :mod:`modes` (normal
modes with exact translations) and :mod:`controllability` (alpha(omega, T),
average controllability c_i(T), vibrality, normalised ranks), :mod:`sum_rules`
(subset controllability, the pseudo-inverse diagonal and the sum rules that give
vibrality and c_i(T) without a full spectrum). Arguments are arrays
and explicit keywords with units in the docstrings; never configuration dicts.
"""
