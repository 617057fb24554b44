#!/usr/bin/env python3
"""Coverage skeleton of a mesh from Python (ctypes over libnuc.so).

    NUC_LIBRARY=build/libnuc.so PYTHONPATH=bindings/python python3 examples/python/skeleton.py [mesh] [out.csv]

Without a mesh it uses a small bent grid built here. Works with or without NumPy.
"""
import sys

import nuc


def bent_grid(n=8):
    v = [(i / n, j / n, 0.2 * (i / n) * (j / n)) for j in range(n + 1) for i in range(n + 1)]
    f = [(j * (n + 1) + i, j * (n + 1) + i + 1, (j + 1) * (n + 1) + i + 1, (j + 1) * (n + 1) + i)
         for j in range(n) for i in range(n)]
    return nuc.Mesh(v, f)


def main(argv):
    mesh = nuc.Mesh.load(argv[1]) if len(argv) > 1 else bent_grid()
    topo = mesh.topology()
    try:
        path = mesh.skeleton(strategy="paper")
    except nuc.NucError as e:  # the library's message names the problem
        print("skeleton failed:", e, file=sys.stderr)
        return 1
    print("nuc %s: %d faces, %d component(s), genus %d -> %d waypoints in %d segment(s), length %.6g"
          % (nuc.version(), mesh.face_count, topo.components, topo.genus, len(path), path.segment_count,
             path.length()))
    first = path.waypoints[0]
    print("first waypoint (%.4f, %.4f, %.4f) normal (%.4f, %.4f, %.4f)" % tuple(float(x) for x in first))
    if len(argv) > 2:
        path.save_csv(argv[2])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
