#!/usr/bin/env python3
"""Independent cross-check of nuc's coverage metrics (issue 3, paper Sec. V-A).

Written from the issue's definitions only, without looking at nuc's implementation
(src/60_metrics.hpp), so that a disagreement points at a bug or at a definitional
choice.  Standard library only (python3 >= 3.6).

Usage
  check_metrics.py MESH PATH.csv -r R -d D [options]

  MESH      triangle mesh: OBJ (e.g. from `nuc surface NAME -o X.obj`), PLY (ASCII or
            binary, as nuc writes it) or OFF; polygons are fan-triangulated.
  PATH.csv  header line, then x,y,z[,nx,ny,nz] per waypoint; a line '# segment'
            starts a new segment; other '#' lines and blank lines are ignored.
            3-column rows (or all-zero normals) mean "use the surface normal".

Samples (one of)
  --counts FILE   take the sample points from FILE (the x,y,z,n CSV written by
                  `nuc eval ... --counts FILE`) and compare n(q) per sample with
                  the n column (mode 1: exact comparison).
  --samples N     draw N area-uniform points on the mesh with Python's own
                  Mersenne twister, --seed S (mode 2: statistical comparison).
  --nuc-json F    nuc's `eval --json` output ('-' = stdin) to compare the
                  aggregates against: exact for U, C, O, Max, Cost in mode 1;
                  |z| <= --zmax (binomial / sample standard errors) in mode 2;
                  L, T, poses, spacing to --rtol in both modes.
  --normals path|surface   as nuc eval's option (default path).
  --json          print this implementation's figures as one JSON object.
  --verbose       list the mismatching samples (mode 1) with their runs.
  --max-mismatch K   per-sample mismatches tolerated in mode 1 (default 0).
  --zmax Z        mode 2 threshold on |difference| / standard error (default 4).
  --rtol E        relative tolerance for L, T and spacing (default 1e-6).
Exit status: 0 all agree, 1 a mismatch, 2 bad input.

Typical use (the per-sample test needs nuc to evaluate the same mesh file):
  nuc surface saddle-middle -o s.obj
  nuc baseline boustrophedon saddle-middle -r 0.02 -o b.csv
  nuc eval s.obj b.csv -r 0.02 -d 0.01 --json --counts c.csv > n.json
  check_metrics.py s.obj b.csv -r 0.02 -d 0.01 --counts c.csv --nuc-json n.json
  check_metrics.py s.obj b.csv -r 0.02 -d 0.01 --samples 20000 --nuc-json n.json
tests/check_metrics.sh runs such a comparison for ctest.

Definitions implemented (from the issue; choices the issue leaves open are marked [C])
  Contact: pose (p, n) covers q iff |(q-p).n| <= d and |(q-p) - ((q-p).n) n| <= r.
  L: sum of the polyline lengths of the segments; jumps between segments are not
     counted [C].
  h = min(r/10, L/2000) with the total L.
  Dense poses: each segment is resampled on its own [C] at arc length 0, h, 2h, ...
     and its end point is appended when the remainder is > 1e-9 h [C] (so the last
     step is shorter than h).  A one-point segment gives one pose.
  Position: the resampled polyline point projected on the closest point of the mesh
     (exact closest point on triangles).
  Normal: with path normals, the linear interpolation of the two waypoint normals
     at that arc length, normalised [C: lerp, not slerp; taken at the unprojected
     parameter]; path normals are used only when every waypoint has a non-zero one
     [C]; otherwise the surface normal at the projected point = barycentric blend
     of area-weighted vertex normals (sum of face cross products), normalised.
  Runs: n(q) = number of maximal runs of consecutive dense indices covering q; a
     run is broken at a segment boundary [C] (each segment is a separate pass).
  T: per segment [C], x_i = p_{i+1} - p_{i-1} with one-sided differences at the
     segment ends [C] (projected positions p), made orthogonal to n_i and
     normalised; frames (x, n x x, n); angle = acos(clamp((tr(Ri^T Rj)-1)/2));
     no angle across a segment boundary [C].  A degenerate tangent takes the
     previous pose's x made orthogonal to n_i [C].
  U = #(n=0)/N, C = #(n=1)/N, O = #(n>=2)/N, Max = max n, Cost = mean |n-1|.

Alternative readings (to reproduce another implementation's choices):
  --runs-across-segments   dense indices are global; runs are not broken between
                           the last pose of one segment and the first of the next.
  --turn-across-segments   T also counts the angle between consecutive segments.
  --spacing strict         every multiple of h strictly below the segment length
                           (plain running sums, as a C++ loop accumulates them),
                           then the end point (may give a near-duplicate end pose).
  --tangent-fallback fixed a degenerate tangent becomes the coordinate axis least
                           aligned with n, made orthogonal to n.
  --spacing uniform        each segment is divided into ceil(Ls/h) equal steps.
  --spacing drop           only the multiples of h (the end point is dropped
                           unless it falls on one).
  --tangent polyline       T's tangents from the resampled polyline points before
                           projection (smooth; the default uses the projected p_i).
  --path-normals edge      use the path normals on every edge whose two waypoints
                           both carry one (surface normals elsewhere), instead of
                           all-or-nothing for the whole path.
  --global-arclength       resample the concatenated segments at multiples of h of
                           the total arc length (poses continue across jumps).

What nuc 0.1.0 chose (read after this file was written and compared): the defaults
above, except --spacing strict, --tangent-fallback fixed and --path-normals edge.
These differ from the defaults only in corner cases (a segment length within
rounding of a multiple of h, a vanishing chord, a path with some normals missing,
which nuc's CSV reader does not accept anyway).
"""

import argparse
import bisect
import json
import math
import random
import struct
import sys

# ----------------------------------------------------------------------------------------
# Small vector helpers (tuples; plain Python is fast enough for 10^4 samples x 10^3 poses)


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a):
    return math.sqrt(dot(a, a))


def normalized(a):
    length = norm(a)
    if length == 0.0 or not math.isfinite(length):
        return None
    return (a[0] / length, a[1] / length, a[2] / length)


class InputError(Exception):
    pass


# ----------------------------------------------------------------------------------------
# Mesh input


def read_obj(lines):
    verts, faces = [], []
    for line in lines:
        tok = line.split()
        if not tok:
            continue
        if tok[0] == 'v':
            verts.append(tuple(float(t) for t in tok[1:4]))
        elif tok[0] == 'f':
            idx = []
            for t in tok[1:]:
                k = int(t.split('/')[0])
                idx.append(k - 1 if k > 0 else len(verts) + k)
            for j in range(1, len(idx) - 1):
                faces.append((idx[0], idx[j], idx[j + 1]))
    return verts, faces


def read_off(lines):
    data = []
    for line in lines:
        line = line.split('#')[0].strip()
        if line:
            data.append(line)
    if not data[0].startswith('OFF'):
        raise InputError('OFF: missing OFF header')
    head = data[0][3:].split()
    rest = data[1:]
    if not head:
        head, rest = rest[0].split(), rest[1:]
    nv, nf = int(head[0]), int(head[1])
    verts = [tuple(float(t) for t in rest[i].split()[:3]) for i in range(nv)]
    faces = []
    for i in range(nf):
        tok = [int(t) for t in rest[nv + i].split()]
        idx = tok[1:1 + tok[0]]
        for j in range(1, len(idx) - 1):
            faces.append((idx[0], idx[j], idx[j + 1]))
    return verts, faces


PLY_TYPES = {'char': 'b', 'int8': 'b', 'uchar': 'B', 'uint8': 'B', 'short': 'h', 'int16': 'h',
             'ushort': 'H', 'uint16': 'H', 'int': 'i', 'int32': 'i', 'uint': 'I', 'uint32': 'I',
             'float': 'f', 'float32': 'f', 'double': 'd', 'float64': 'd'}


def read_ply(data):
    """ASCII or binary (little / big endian) PLY: vertex x, y, z and face vertex lists."""
    end = data.find(b'end_header')
    if not data.startswith(b'ply') or end < 0:
        raise InputError('PLY: missing "ply" magic or end_header')
    body = end + len(b'end_header')
    body = data.index(b'\n', body) + 1
    fmt = None
    elements = []   # (name, count, [(prop_name, list count type or None, value type)])
    for line in data[:body].decode('ascii', 'replace').splitlines():
        tok = line.split()
        if not tok:
            continue
        if tok[0] == 'format':
            fmt = tok[1]
        elif tok[0] == 'element':
            elements.append((tok[1], int(tok[2]), []))
        elif tok[0] == 'property':
            if tok[1] == 'list':
                elements[-1][2].append((tok[4], PLY_TYPES[tok[2]], PLY_TYPES[tok[3]]))
            else:
                elements[-1][2].append((tok[2], None, PLY_TYPES[tok[1]]))
    if fmt not in ('ascii', 'binary_little_endian', 'binary_big_endian'):
        raise InputError('PLY: unknown format %s' % fmt)
    verts, faces = [], []

    def emit(name, values):
        if name == 'vertex':
            verts.append((float(values['x']), float(values['y']), float(values['z'])))
        elif name == 'face':
            idx = values.get('vertex_indices', values.get('vertex_index'))
            for j in range(1, len(idx) - 1):
                faces.append((int(idx[0]), int(idx[j]), int(idx[j + 1])))

    if fmt == 'ascii':
        tokens = data[body:].decode('ascii').split()
        pos = 0
        for name, count, props in elements:
            for _ in range(count):
                values = {}
                for pname, list_type, value_type in props:
                    if list_type:
                        k = int(tokens[pos])
                        values[pname] = [float(t) for t in tokens[pos + 1:pos + 1 + k]]
                        pos += 1 + k
                    else:
                        values[pname] = float(tokens[pos])
                        pos += 1
                emit(name, values)
        return verts, faces
    order = '<' if fmt == 'binary_little_endian' else '>'
    pos = body
    for name, count, props in elements:
        for _ in range(count):
            values = {}
            for pname, list_type, value_type in props:
                if list_type:
                    (k,) = struct.unpack_from(order + list_type, data, pos)
                    pos += struct.calcsize(list_type)
                    values[pname] = struct.unpack_from(order + value_type * k, data, pos)
                    pos += struct.calcsize(order + value_type * k)
                else:
                    (values[pname],) = struct.unpack_from(order + value_type, data, pos)
                    pos += struct.calcsize(order + value_type)
            emit(name, values)
    return verts, faces


def read_mesh(filename):
    with open(filename, 'rb') as f:
        data = f.read()
    low = filename.lower()
    if low.endswith('.ply'):
        verts, faces = read_ply(data)
    elif low.endswith('.obj'):
        verts, faces = read_obj(data.decode('utf-8', 'replace').splitlines())
    elif low.endswith('.off'):
        verts, faces = read_off(data.decode('utf-8', 'replace').splitlines())
    else:
        raise InputError('%s: unknown mesh format (OBJ, ASCII PLY, OFF)' % filename)
    if not faces:
        raise InputError('%s: no faces' % filename)
    for t in faces:
        for k in t:
            if k < 0 or k >= len(verts):
                raise InputError('%s: face index %d out of range' % (filename, k))
    return verts, faces


class Mesh:
    """Triangles, area-weighted vertex normals and a uniform grid for closest points."""

    def __init__(self, verts, faces):
        self.verts, self.faces = verts, faces
        vn = [[0.0, 0.0, 0.0] for _ in verts]
        self.face_normal, self.face_area = [], []
        for (a, b, c) in faces:
            cr = cross(sub(verts[b], verts[a]), sub(verts[c], verts[a]))
            # |cr| = 2 area: the plain sum of cross products is the area-weighted sum
            for k in (a, b, c):
                vn[k][0] += cr[0]
                vn[k][1] += cr[1]
                vn[k][2] += cr[2]
            self.face_area.append(0.5 * norm(cr))
            self.face_normal.append(normalized(cr) or (0.0, 0.0, 1.0))
        self.vertex_normal = [normalized(tuple(v)) or (0.0, 0.0, 0.0) for v in vn]
        self.area = math.fsum(self.face_area)
        self._build_grid()

    def _build_grid(self):
        lo = [min(v[k] for v in self.verts) for k in range(3)]
        hi = [max(v[k] for v in self.verts) for k in range(3)]
        # cell about twice the mean edge: a few triangles per cell
        edge = 0.0
        for (a, b, c) in self.faces[:2000]:
            edge += norm(sub(self.verts[b], self.verts[a]))
        edge /= min(len(self.faces), 2000)
        diag = norm(sub(tuple(hi), tuple(lo)))
        self.cell = max(2.0 * edge, 1e-6 * diag, 1e-12)
        self.lo = lo
        self.grid = {}
        for t, (a, b, c) in enumerate(self.faces):
            pa, pb, pc = self.verts[a], self.verts[b], self.verts[c]
            i0 = [int(math.floor((min(pa[k], pb[k], pc[k]) - lo[k]) / self.cell)) for k in range(3)]
            i1 = [int(math.floor((max(pa[k], pb[k], pc[k]) - lo[k]) / self.cell)) for k in range(3)]
            for x in range(i0[0], i1[0] + 1):
                for y in range(i0[1], i1[1] + 1):
                    for z in range(i0[2], i1[2] + 1):
                        self.grid.setdefault((x, y, z), []).append(t)
        self.grid_hi = [int(math.floor((hi[k] - lo[k]) / self.cell)) for k in range(3)]

    def closest_point(self, q):
        """(point, face, (w0, w1, w2), distance) of the exact closest mesh point."""
        cell = self.cell
        c = [int(math.floor((q[k] - self.lo[k]) / cell)) for k in range(3)]
        # distance from q to the boundary of its own cell: triangles outside the cube of
        # rings <= k are at least k*cell + slack away
        slack = min(min(q[k] - (self.lo[k] + c[k] * cell), self.lo[k] + (c[k] + 1) * cell - q[k])
                    for k in range(3))
        slack = max(slack, 0.0)
        # once the ring leaves the grid's extent, every triangle has been seen
        reach = max(max(abs(c[k]), abs(c[k] - self.grid_hi[k])) for k in range(3))
        best = (math.inf, None, None, None)
        seen = set()
        k = 0
        while True:
            for x in range(c[0] - k, c[0] + k + 1):
                for y in range(c[1] - k, c[1] + k + 1):
                    edge_xy = abs(x - c[0]) == k or abs(y - c[1]) == k
                    zs = range(c[2] - k, c[2] + k + 1) if edge_xy else (c[2] - k, c[2] + k)
                    for z in zs:
                        for t in self.grid.get((x, y, z), ()):
                            if t in seen:
                                continue
                            seen.add(t)
                            a, b, cc = self.faces[t]
                            p, w = closest_point_on_triangle(q, self.verts[a], self.verts[b], self.verts[cc])
                            dd = dot(sub(p, q), sub(p, q))
                            if dd < best[0]:
                                best = (dd, p, t, w)
            if best[1] is not None and math.sqrt(best[0]) <= k * cell + slack:
                break
            if k > reach:
                break
            k += 1
        return best[1], best[2], best[3], math.sqrt(best[0])

    def normal_at(self, face, w):
        a, b, c = self.faces[face]
        na, nb, nc = self.vertex_normal[a], self.vertex_normal[b], self.vertex_normal[c]
        n = (w[0] * na[0] + w[1] * nb[0] + w[2] * nc[0],
             w[0] * na[1] + w[1] * nb[1] + w[2] * nc[1],
             w[0] * na[2] + w[1] * nb[2] + w[2] * nc[2])
        return normalized(n) or self.face_normal[face]

    def sample(self, count, seed):
        """count area-uniform points (Python's Mersenne twister, independent of nuc's RNG)."""
        rng = random.Random(seed)
        cum, acc = [], 0.0
        for a in self.face_area:
            acc += a
            cum.append(acc)
        out = []
        for _ in range(count):
            t = min(bisect.bisect_right(cum, rng.random() * acc), len(cum) - 1)
            s1, s2 = math.sqrt(rng.random()), rng.random()
            w0, w1, w2 = 1.0 - s1, s1 * (1.0 - s2), s1 * s2
            a, b, c = self.faces[t]
            pa, pb, pc = self.verts[a], self.verts[b], self.verts[c]
            out.append(tuple(w0 * pa[k] + w1 * pb[k] + w2 * pc[k] for k in range(3)))
        return out


def closest_point_on_triangle(p, a, b, c):
    """Closest point of triangle abc to p and its barycentric weights (Voronoi regions)."""
    ab, ac, ap = sub(b, a), sub(c, a), sub(p, a)
    d1, d2 = dot(ab, ap), dot(ac, ap)
    if d1 <= 0.0 and d2 <= 0.0:
        return a, (1.0, 0.0, 0.0)
    bp = sub(p, b)
    d3, d4 = dot(ab, bp), dot(ac, bp)
    if d3 >= 0.0 and d4 <= d3:
        return b, (0.0, 1.0, 0.0)
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        return add(a, scale(ab, v)), (1.0 - v, v, 0.0)
    cp = sub(p, c)
    d5, d6 = dot(ab, cp), dot(ac, cp)
    if d6 >= 0.0 and d5 <= d6:
        return c, (0.0, 0.0, 1.0)
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        return add(a, scale(ac, w)), (1.0 - w, 0.0, w)
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return add(b, scale(sub(c, b), w)), (0.0, 1.0 - w, w)
    denom = va + vb + vc
    if denom == 0.0:   # degenerate triangle: fall back to the closest vertex
        best = min(((dot(sub(p, q), sub(p, q)), i) for i, q in enumerate((a, b, c))))
        w = [0.0, 0.0, 0.0]
        w[best[1]] = 1.0
        return (a, b, c)[best[1]], tuple(w)
    v, w = vb / denom, vc / denom
    return add(a, add(scale(ab, v), scale(ac, w))), (1.0 - v - w, v, w)


# ----------------------------------------------------------------------------------------
# Path input


def read_path(filename):
    """List of segments, each a list of (position, normal or None)."""
    segments, current = [], []
    header_seen = False
    with open(filename) as f:
        for lineno, raw in enumerate(f, 1):
            line = raw.strip()
            if not line:
                continue
            if line.startswith('#'):
                if 'segment' in line and current:
                    segments.append(current)
                    current = []
                continue
            parts = [t.strip() for t in line.split(',')]
            try:
                vals = [float(t) for t in parts]
            except ValueError:
                if not header_seen and not segments and not current:
                    header_seen = True
                    continue
                raise InputError('%s:%d: not a number in "%s"' % (filename, lineno, line))
            if len(vals) not in (3, 6):
                raise InputError('%s:%d: expected 3 or 6 columns, got %d' % (filename, lineno, len(vals)))
            pos = tuple(vals[:3])
            nrm = tuple(vals[3:6]) if len(vals) == 6 else None
            if nrm is not None and nrm == (0.0, 0.0, 0.0):
                nrm = None
            current.append((pos, nrm))
    if current:
        segments.append(current)
    if sum(len(s) for s in segments) < 2:
        raise InputError('%s: a path needs at least two waypoints' % filename)
    return segments


# ----------------------------------------------------------------------------------------
# Dense poses


def segment_length(seg):
    return math.fsum(norm(sub(seg[k + 1][0], seg[k][0])) for k in range(len(seg) - 1))


def arc_parameters(length, h, mode):
    """Arc lengths of the dense samples of one segment of the given length."""
    if length <= 0.0:
        return [0.0]
    if mode == 'uniform':
        steps = max(1, int(math.ceil(length / h - 1e-9)))
        return [length * i / steps for i in range(steps + 1)]
    if mode == 'strict':   # every multiple of h strictly below the length, then the end
        s, i = [], 0
        while i * h < length:
            s.append(i * h)
            i += 1
        return s + [length]
    k = int(math.floor(length / h))
    s = [i * h for i in range(k + 1) if i * h <= length]
    if mode == 'end' and length - s[-1] > 1e-9 * h:
        s.append(length)
    return s


def interpolate(seg, cum, s):
    """Polyline point and (lerped, normalised) waypoint normal at arc length s."""
    k = bisect.bisect_right(cum, s) - 1
    k = max(0, min(k, len(seg) - 2))
    # skip zero-length edges
    while k < len(seg) - 2 and cum[k + 1] - cum[k] == 0.0:
        k += 1
    span = cum[k + 1] - cum[k]
    t = 0.0 if span == 0.0 else min(max((s - cum[k]) / span, 0.0), 1.0)
    (p0, n0), (p1, n1) = seg[k], seg[k + 1]
    pos = add(p0, scale(sub(p1, p0), t))
    nrm = None
    if n0 is not None and n1 is not None:
        nrm = normalized(add(scale(n0, 1.0 - t), scale(n1, t)))
    return pos, nrm


def dense_poses(mesh, segments, r, opts):
    """(positions, normals, segment id per pose, L, h, max projection distance)."""
    lengths = [segment_length(seg) for seg in segments]
    total = math.fsum(lengths)
    if opts.spacing == 'strict':   # plain running sum over all edges
        total = 0.0
        for seg in segments:
            for k in range(len(seg) - 1):
                total += norm(sub(seg[k + 1][0], seg[k][0]))
    if not total > 0.0:
        raise InputError('the path has zero length')
    h = min(r / 10.0, total / 2000.0)
    use_path_normals = opts.normals == 'path' and (
        opts.path_normals == 'edge' or all(n is not None for seg in segments for _, n in seg))
    raw = []   # (position, path normal, segment)
    if opts.global_arclength:
        # one polyline through all segments; poses continue at multiples of h
        offset = 0.0
        for sid, seg in enumerate(segments):
            cum = [0.0]
            for k in range(len(seg) - 1):
                cum.append(cum[-1] + norm(sub(seg[k + 1][0], seg[k][0])))
            i0 = int(math.ceil(offset / h - 1e-12))
            i = i0
            while i * h <= offset + lengths[sid] + 1e-12 * h:
                s = min(i * h - offset, lengths[sid])
                raw.append(interpolate(seg, cum, s) + (sid,) if len(seg) > 1 else (seg[0][0], seg[0][1], sid))
                i += 1
            offset += lengths[sid]
    else:
        for sid, seg in enumerate(segments):
            if len(seg) == 1:
                raw.append((seg[0][0], seg[0][1], sid))
                continue
            cum = [0.0]
            for k in range(len(seg) - 1):
                cum.append(cum[-1] + norm(sub(seg[k + 1][0], seg[k][0])))
            # 'strict' compares with the plain running sum, as a C++ loop accumulates it
            for s in arc_parameters(cum[-1] if opts.spacing == 'strict' else lengths[sid], h, opts.spacing):
                raw.append(interpolate(seg, cum, s) + (sid,))
    positions, normals, seg_of, unprojected = [], [], [], []
    max_dist = 0.0
    for pos, pnrm, sid in raw:
        unprojected.append(pos)
        c, face, w, dist = mesh.closest_point(pos)
        max_dist = max(max_dist, dist)
        positions.append(c)
        normals.append(pnrm if (use_path_normals and pnrm is not None) else mesh.normal_at(face, w))
        seg_of.append(sid)
    return positions, normals, seg_of, total, h, max_dist, unprojected


def turning(positions, normals, seg_of, across_segments, fallback='previous'):
    """T: sum of frame rotation angles between consecutive dense poses."""
    n = len(positions)
    xs = []
    prev_x = None
    for i in range(n):
        lo = i - 1 if i > 0 and seg_of[i - 1] == seg_of[i] else i
        hi = i + 1 if i + 1 < n and seg_of[i + 1] == seg_of[i] else i
        if across_segments:
            lo, hi = max(i - 1, 0), min(i + 1, n - 1)
        z = normals[i]
        tangent = sub(positions[hi], positions[lo])
        x = normalized(sub(tangent, scale(z, dot(tangent, z))))
        if fallback == 'fixed':
            t = sub(tangent, scale(z, dot(tangent, z)))
            if not norm(t) > 1e-12 * norm(tangent):
                # the axis least aligned with z, made orthogonal to it
                k = min(range(3), key=lambda j: (abs(z[j]), j))
                e = [0.0, 0.0, 0.0]
                e[k] = 1.0
                x = normalized(sub(tuple(e), scale(z, z[k])))
        if x is None and prev_x is not None:
            x = normalized(sub(prev_x, scale(z, dot(prev_x, z))))
        if x is None:   # no direction at all: any vector orthogonal to z
            helper = (1.0, 0.0, 0.0) if abs(z[0]) < 0.9 else (0.0, 1.0, 0.0)
            x = normalized(sub(helper, scale(z, dot(helper, z))))
        xs.append(x)
        prev_x = x
    total = 0.0
    for i in range(n - 1):
        if not across_segments and seg_of[i] != seg_of[i + 1]:
            continue
        x0, z0, x1, z1 = xs[i], normals[i], xs[i + 1], normals[i + 1]
        y0, y1 = cross(z0, x0), cross(z1, x1)
        tr = dot(x0, x1) + dot(y0, y1) + dot(z0, z1)
        total += math.acos(min(1.0, max(-1.0, (tr - 1.0) / 2.0)))
    return total


# ----------------------------------------------------------------------------------------
# Coverage counts


def coverage_counts(samples, positions, normals, seg_of, r, d, runs_across_segments):
    """n(q) per sample and the covering index lists (for diagnostics)."""
    cell = math.sqrt(r * r + d * d)   # a covering pose is within this distance of q
    grid = {}
    for i, p in enumerate(positions):
        key = (int(math.floor(p[0] / cell)), int(math.floor(p[1] / cell)), int(math.floor(p[2] / cell)))
        grid.setdefault(key, []).append(i)
    offsets = [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)]
    counts, covering = [], []
    r2 = r * r
    for q in samples:
        qx, qy, qz = q
        kx, ky, kz = int(math.floor(qx / cell)), int(math.floor(qy / cell)), int(math.floor(qz / cell))
        hits = []
        for (a, b, c) in offsets:
            for i in grid.get((kx + a, ky + b, kz + c), ()):
                p, nn = positions[i], normals[i]
                vx, vy, vz = qx - p[0], qy - p[1], qz - p[2]
                axial = vx * nn[0] + vy * nn[1] + vz * nn[2]
                if abs(axial) > d:
                    continue
                wx, wy, wz = vx - axial * nn[0], vy - axial * nn[1], vz - axial * nn[2]
                if wx * wx + wy * wy + wz * wz <= r2:
                    hits.append(i)
        hits.sort()
        runs = 0
        for j, i in enumerate(hits):
            if j == 0 or i != hits[j - 1] + 1 or (not runs_across_segments and seg_of[i] != seg_of[i - 1]):
                runs += 1
        counts.append(runs)
        covering.append(hits)
    return counts, covering


def aggregates(counts):
    n = len(counts)
    return {
        'U': sum(1 for c in counts if c == 0) / n,
        'C': sum(1 for c in counts if c == 1) / n,
        'O': sum(1 for c in counts if c >= 2) / n,
        'Max': max(counts) if counts else 0,
        'Cost': math.fsum(abs(c - 1) for c in counts) / n,
    }


def read_counts(filename):
    samples, counts = [], []
    with open(filename) as f:
        for lineno, raw in enumerate(f, 1):
            line = raw.strip()
            if not line or line.startswith('#'):
                continue
            parts = line.split(',')
            try:
                vals = [float(t) for t in parts]
            except ValueError:
                if lineno == 1:
                    continue
                raise InputError('%s:%d: not a number' % (filename, lineno))
            samples.append(tuple(vals[:3]))
            counts.append(int(vals[3]) if len(vals) > 3 else None)
    return samples, counts


def runs_text(hits):
    if not hits:
        return '-'
    out, start = [], hits[0]
    for j in range(1, len(hits) + 1):
        if j == len(hits) or hits[j] != hits[j - 1] + 1:
            out.append('%d' % start if start == hits[j - 1] else '%d-%d' % (start, hits[j - 1]))
            if j < len(hits):
                start = hits[j]
    return ','.join(out)


# ----------------------------------------------------------------------------------------


def main(argv):
    ap = argparse.ArgumentParser(description='Independent check of nuc coverage metrics.',
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument('mesh')
    ap.add_argument('path')
    ap.add_argument('-r', type=float, required=True)
    ap.add_argument('-d', type=float, required=True)
    ap.add_argument('--counts', help='x,y,z,n CSV from nuc eval --counts')
    ap.add_argument('--samples', type=int, default=10000)
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--nuc-json')
    ap.add_argument('--normals', choices=('path', 'surface'), default='path')
    ap.add_argument('--json', action='store_true')
    ap.add_argument('--verbose', action='store_true')
    ap.add_argument('--zmax', type=float, default=4.0)
    ap.add_argument('--rtol', type=float, default=1e-6, help='relative tolerance for L and T')
    ap.add_argument('--max-mismatch', type=int, default=0,
                    help='per-sample mismatches tolerated in mode 1 (default 0)')
    ap.add_argument('--runs-across-segments', action='store_true')
    ap.add_argument('--turn-across-segments', action='store_true')
    ap.add_argument('--spacing', choices=('end', 'strict', 'uniform', 'drop'), default='end')
    ap.add_argument('--tangent-fallback', choices=('previous', 'fixed'), default='previous')
    ap.add_argument('--global-arclength', action='store_true')
    ap.add_argument('--path-normals', choices=('all', 'edge'), default='all')
    ap.add_argument('--tangent', choices=('projected', 'polyline'), default='projected')
    opts = ap.parse_args(argv)
    if not (opts.r > 0.0 and opts.d > 0.0 and math.isfinite(opts.r) and math.isfinite(opts.d)):
        raise InputError('r and d must be positive and finite')
    if opts.counts is None and opts.samples < 1:
        raise InputError('--samples must be >= 1')

    mesh = Mesh(*read_mesh(opts.mesh))
    segments = read_path(opts.path)
    positions, normals, seg_of, length, h, max_dist, unprojected = dense_poses(mesh, segments, opts.r, opts)
    T = turning(unprojected if opts.tangent == 'polyline' else positions, normals, seg_of,
                opts.turn_across_segments, opts.tangent_fallback)

    if opts.counts:
        samples, nuc_counts = read_counts(opts.counts)
    else:
        samples, nuc_counts = mesh.sample(opts.samples, opts.seed), None
    counts, covering = coverage_counts(samples, positions, normals, seg_of, opts.r, opts.d,
                                       opts.runs_across_segments)
    mine = aggregates(counts)
    mine.update({'L': length, 'T': T, 'poses': len(positions), 'samples': len(samples), 'spacing': h,
                 'segments': len(segments), 'max_projection_distance': max_dist})

    ok = True
    report = []
    if nuc_counts is not None and all(c is not None for c in nuc_counts):
        bad = [k for k in range(len(counts)) if counts[k] != nuc_counts[k]]
        report.append('per-sample: %d of %d samples differ' % (len(bad), len(counts)))
        if len(bad) > opts.max_mismatch:
            ok = False
        for k in bad[:20 if opts.verbose else 3]:
            report.append('  sample %d at (%.10g, %.10g, %.10g): mine n=%d, nuc n=%d, covering runs %s'
                          % (k, samples[k][0], samples[k][1], samples[k][2], counts[k], nuc_counts[k],
                             runs_text(covering[k])))
        from_file = aggregates(nuc_counts)
    else:
        from_file = None

    if opts.nuc_json:
        text = sys.stdin.read() if opts.nuc_json == '-' else open(opts.nuc_json).read()
        try:
            nuc = json.loads(text)
        except ValueError:
            raise InputError('%s: not a JSON object (did nuc eval fail?)' % opts.nuc_json)
        for key in ('L', 'T', 'spacing'):
            if key in nuc:
                diff = abs(mine[key] - nuc[key])
                good = diff <= opts.rtol * max(abs(nuc[key]), 1e-12) + 1e-9
                ok &= good
                report.append('%-8s mine %.10g  nuc %.10g  diff %.3g%s' % (key, mine[key], nuc[key], diff,
                                                                          '' if good else '  MISMATCH'))
        if 'poses' in nuc:
            good = mine['poses'] == nuc['poses']
            ok &= good
            report.append('%-8s mine %d  nuc %d%s' % ('poses', mine['poses'], nuc['poses'],
                                                      '' if good else '  MISMATCH'))
        if from_file is not None:
            # same samples: the aggregates must agree to the JSON's printed precision
            for key in ('U', 'C', 'O', 'Max', 'Cost'):
                for label, value in (('mine', mine[key]), ('nuc counts', from_file[key])):
                    good = abs(value - nuc[key]) <= 1e-9 + 5e-5 * (abs(nuc[key]) if key == 'Cost' else 0)
                    if label == 'mine' or not good:
                        report.append('%-8s %s %.6g  nuc json %.6g%s' % (key, label, value, nuc[key],
                                                                        '' if good else '  MISMATCH'))
                    ok &= good
        else:
            n1, n2 = len(samples), int(nuc.get('samples', 10000))
            devs = [abs(c - 1) for c in counts]
            mean = math.fsum(devs) / n1
            var = math.fsum((x - mean) ** 2 for x in devs) / max(n1 - 1, 1)
            for key in ('U', 'C', 'O', 'Cost'):
                if key == 'Cost':
                    se = math.sqrt(var * (1.0 / n1 + 1.0 / n2))
                else:
                    p = (mine[key] * n1 + nuc[key] * n2) / (n1 + n2)
                    se = math.sqrt(max(p * (1 - p), 0.0) * (1.0 / n1 + 1.0 / n2))
                diff = mine[key] - nuc[key]
                z = diff / se if se > 0 else (0.0 if diff == 0 else math.inf)
                good = abs(z) <= opts.zmax
                ok &= good
                report.append('%-8s mine %.4f  nuc %.4f  diff %+.4f  se %.4f  z %+.2f%s'
                              % (key, mine[key], nuc[key], diff, se, z, '' if good else '  MISMATCH'))
            report.append('%-8s mine %d  nuc %d (not compared: extreme of a sample)'
                          % ('Max', mine['Max'], nuc['Max']))

    if opts.json:
        print(json.dumps(mine))
    for line in report:
        print(line)
    if opts.nuc_json or nuc_counts is not None:
        print('AGREE' if ok else 'DISAGREE')
    return 0 if ok else 1


if __name__ == '__main__':
    try:
        sys.exit(main(sys.argv[1:]))
    except InputError as e:
        print('check_metrics: %s' % e, file=sys.stderr)
        sys.exit(2)
