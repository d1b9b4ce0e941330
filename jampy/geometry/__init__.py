"""Geometry of a 2D periodic, Lees-Edwards sheared cell: the box and neighbour search.

:mod:`~jampy.geometry.box` holds :class:`Box` (lx, ly, tilt xy; fractional and
Cartesian coordinates, wrapping, minimum image); :mod:`~jampy.geometry.neighbors`
finds pairs within a cutoff (KD-tree in the unsheared frame, exact sheared images)
and Hertzian contacts. No physics and no I/O: every other layer builds on this one.
"""
