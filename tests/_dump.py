"""A LAMMPS text dump of one frame, three particles of two types in a 5 x 5 box (tilt 0): the small dump the
tests of dump reading corrupt or analyse."""

DUMP = """ITEM: TIMESTEP
0
ITEM: NUMBER OF ATOMS
3
ITEM: BOX BOUNDS xy xz yz pp pp pp
0 5 0
0 5 0
-0.5 0.5 0
ITEM: ATOMS id type x y
1 1 0.5 0.5
2 2 2.0 2.0
3 1 4.0 1.0
"""
