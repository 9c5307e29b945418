#!/usr/bin/env python3
"""Writes housing.obj, the closed mesh of experiments/scenes/housing.toml (stdlib only).

The housing is a box-shaped shell (walls 0.0625 m) with a cavity and a rectangular opening
through its +x wall. Local frame, metres, z up, the housing standing on z = 0:

    outer box  x [-0.375, 0.375]   y [-0.3125, 0.3125]  z [0, 0.4375]
    cavity     x [-0.3125, 0.3125] y [-0.25, 0.25]      z [0.0625, 0.375]
    opening    x [0.3125, 0.375]   y [-0.125, 0.125]    z [0.125, 0.3125]

The solid is the set of cells of a rectilinear grid (through every coordinate above) that lie
in the outer box but in neither the cavity nor the opening; the mesh is the boundary of that
set: every cell face between a solid cell and a free one, as two triangles wound outwards.
Faces of neighbouring cells share their grid vertices, so the mesh is watertight (every edge
is shared by exactly two triangles in opposite directions) by construction; no two solid
cells meet only along an edge, so it is also manifold.

Usage: python3 make_housing.py [OUT]   (default: housing.obj next to this script)
"""

import os
import sys

XS = [-0.375, -0.3125, 0.3125, 0.375]
YS = [-0.3125, -0.25, -0.125, 0.125, 0.25, 0.3125]
ZS = [0.0, 0.0625, 0.125, 0.3125, 0.375, 0.4375]

CAVITY = ((-0.3125, 0.3125), (-0.25, 0.25), (0.0625, 0.375))
OPENING = ((0.3125, 0.375), (-0.125, 0.125), (0.125, 0.3125))


def inside(box, p):
    return all(lo < c < hi for (lo, hi), c in zip(box, p))


def solid(i, j, k):
    """Whether grid cell (i, j, k) is part of the housing (False outside the grid)."""
    n = (len(XS) - 1, len(YS) - 1, len(ZS) - 1)
    if not all(0 <= a < b for a, b in zip((i, j, k), n)):
        return False
    c = (
        0.5 * (XS[i] + XS[i + 1]),
        0.5 * (YS[j] + YS[j + 1]),
        0.5 * (ZS[k] + ZS[k + 1]),
    )
    return not inside(CAVITY, c) and not inside(OPENING, c)


def boundary_quads():
    """Outward-wound quads (grid index corners) between solid and free cells."""
    quads = []
    for i in range(len(XS) - 1):
        for j in range(len(YS) - 1):
            for k in range(len(ZS) - 1):
                if not solid(i, j, k):
                    continue
                for axis in range(3):
                    for side in (0, 1):
                        d = [0, 0, 0]
                        d[axis] = 1 if side else -1
                        if solid(i + d[0], j + d[1], k + d[2]):
                            continue
                        quads.append(face(i, j, k, axis, side))
    return quads


def face(i, j, k, axis, side):
    """The cell's face on `axis` (side 1 = upper), corners counter-clockwise seen from
    outside the cell."""
    u, v = [a for a in range(3) if a != axis]
    base = [i, j, k]
    base[axis] += side

    def corner(du, dv):
        c = list(base)
        c[u] += du
        c[v] += dv
        return tuple(c)

    ring = [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)]
    # (u, v, axis) is right-handed for axis 0 (y, z, x) and 2 (x, y, z), left-handed for 1 (x, z, y).
    outward_ccw = (side == 1) == (axis != 1)
    return ring if outward_ccw else ring[::-1]


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "housing.obj")
    quads = boundary_quads()
    index = {}
    vertices = []
    faces = []
    for q in quads:
        ids = []
        for c in q:
            if c not in index:
                index[c] = len(vertices) + 1
                vertices.append((XS[c[0]], YS[c[1]], ZS[c[2]]))
            ids.append(index[c])
        faces.append((ids[0], ids[1], ids[2]))
        faces.append((ids[0], ids[2], ids[3]))
    with open(out, "w", encoding="ascii", newline="\n") as f:
        f.write("# housing.obj, written by make_housing.py: a closed box shell with a cavity\n")
        f.write("# and an opening through its +x wall (see the script for the dimensions).\n")
        f.write(f"# {len(vertices)} vertices, {len(faces)} triangles\n")
        for v in vertices:
            f.write("v {} {} {}\n".format(*(repr(c) for c in v)))
        for t in faces:
            f.write("f {} {} {}\n".format(*t))


if __name__ == "__main__":
    main()
