#!/usr/bin/env python3
"""The parts of Skyforge's printing targets as ASCII STL, in slicer millimetres:
box_wall.stl, a 40 x 40 mm square wall, and cylinder_wall.stl, a 30 mm cylinder wall (96 sides),
both 0.5 mm thick (one perimeter) and 3 mm high (10 layers of 0.3 mm). At --scale 10 they are the
0.4 m box and the 0.3 m cylinder the targets name.

    deploy/parts.py DIR [--height MM] [--wall MM]
"""
import argparse
import math
import os
import sys


def write(path, name, tris):
    with open(path, "w") as f:
        f.write(f"solid {name}\n")
        for a, b, c in tris:
            u = [b[i] - a[i] for i in range(3)]
            v = [c[i] - a[i] for i in range(3)]
            n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
            length = math.sqrt(sum(x * x for x in n)) or 1.0
            f.write("facet normal %g %g %g\n outer loop\n" % tuple(x / length for x in n))
            for p in (a, b, c):
                f.write("  vertex %.6f %.6f %.6f\n" % tuple(p))
            f.write(" endloop\nendfacet\n")
        f.write(f"endsolid {name}\n")


def quad(a, b, c, d):  # counter-clockwise seen from outside
    return [(a, b, c), (a, c, d)]


def wall(outer, inner, h):
    """A closed wall between two polygons (counter-clockwise), from z 0 to h."""
    tris = []
    n = len(outer)
    for k in range(n):
        o0, o1 = outer[k], outer[(k + 1) % n]
        i0, i1 = inner[k], inner[(k + 1) % n]
        tris += quad((*o0, 0), (*o1, 0), (*o1, h), (*o0, h))  # outer face
        tris += quad((*i0, 0), (*i0, h), (*i1, h), (*i1, 0))  # inner face
        tris += quad((*o0, h), (*o1, h), (*i1, h), (*i0, h))  # top ring
        tris += quad((*o0, 0), (*i0, 0), (*i1, 0), (*o1, 0))  # bottom ring
    return tris


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("--height", type=float, default=3.0, help="mm (default 3: 10 layers of 0.3 mm)")
    ap.add_argument("--wall", type=float, default=0.5, help="wall thickness, mm (default 0.5: one perimeter)")
    a = ap.parse_args()
    if not (a.height > 0 and 0 < a.wall < 10):
        sys.exit("parts.py: --height must be > 0 and --wall in (0, 10) mm")
    os.makedirs(a.dir, exist_ok=True)
    t, h = a.wall, a.height
    write(os.path.join(a.dir, "box_wall.stl"), "box_wall",
          wall([(0, 0), (40, 0), (40, 40), (0, 40)], [(t, t), (40 - t, t), (40 - t, 40 - t), (t, 40 - t)], h))
    n, r = 96, 15.0
    ring = lambda rad: [(rad * math.cos(2 * math.pi * k / n), rad * math.sin(2 * math.pi * k / n)) for k in range(n)]
    write(os.path.join(a.dir, "cylinder_wall.stl"), "cylinder_wall", wall(ring(r), ring(r - t), h))
    print(f"parts.py: box_wall.stl and cylinder_wall.stl in {a.dir}")


if __name__ == "__main__":
    main()
