#!/usr/bin/env python3
"""Renders a mesh and a coverage path to a PNG, with the standard library only.

    python3 tools/render.py MESH.obj PATH.csv out.png [--width 900] [--elev 35] [--azim -60]

MESH: OBJ (v/f lines) or PLY ASCII; PATH: nuc's CSV (x,y,z[,nx,ny,nz], '# segment'
lines). The surface is flat-shaded grey with a z-buffer; the path is drawn on top,
coloured from blue (start) to red (end), slightly lifted along its normals.
"""
import math, struct, sys, zlib, argparse

def read_obj(fn):
    V, F = [], []
    for line in open(fn):
        t = line.split()
        if not t: continue
        if t[0] == 'v': V.append(tuple(map(float, t[1:4])))
        elif t[0] == 'f':
            idx = [int(x.split('/')[0]) for x in t[1:]]
            idx = [i - 1 if i > 0 else len(V) + i for i in idx]
            for k in range(1, len(idx) - 1): F.append((idx[0], idx[k], idx[k + 1]))
    return V, F

def read_path(fn):
    segs, cur = [], []
    for line in open(fn):
        s = line.strip()
        if not s: continue
        if s.startswith('#'):
            if 'segment' in s and cur: segs.append(cur); cur = []
            continue
        try: vals = [float(x) for x in s.split(',')]
        except ValueError: continue
        p = vals[:3]; n = vals[3:6] if len(vals) >= 6 else [0, 0, 0]
        cur.append((p, n))
    if cur: segs.append(cur)
    return segs

def png(fn, w, h, rgb):
    raw = b''.join(b'\x00' + bytes(rgb[y * w * 3:(y + 1) * w * 3]) for y in range(h))
    def chunk(t, d): return struct.pack('>I', len(d)) + t + d + struct.pack('>I', zlib.crc32(t + d) & 0xffffffff)
    open(fn, 'wb').write(b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, 8, 2, 0, 0, 0))
                         + chunk(b'IDAT', zlib.compress(raw, 9)) + chunk(b'IEND', b''))

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('mesh'); ap.add_argument('path'); ap.add_argument('out')
    ap.add_argument('--width', type=int, default=900); ap.add_argument('--height', type=int, default=650)
    ap.add_argument('--elev', type=float, default=35); ap.add_argument('--azim', type=float, default=-60)
    ap.add_argument('--lift', type=float, default=0.004)
    a = ap.parse_args()
    V, F = read_obj(a.mesh)
    segs = read_path(a.path)
    el, az = math.radians(a.elev), math.radians(a.azim)
    # camera basis: right, up, towards viewer
    fwd = (math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el))
    right = (-math.sin(az), math.cos(az), 0.0)
    up = (fwd[1] * right[2] - fwd[2] * right[1], fwd[2] * right[0] - fwd[0] * right[2], fwd[0] * right[1] - fwd[1] * right[0])
    dot = lambda p, q: p[0] * q[0] + p[1] * q[1] + p[2] * q[2]
    pts = V + [p for s in segs for p, _ in s]
    xs = [dot(p, right) for p in pts]; ys = [dot(p, up) for p in pts]
    W, H = a.width, a.height
    sc = 0.9 * min(W / (max(xs) - min(xs) + 1e-12), H / (max(ys) - min(ys) + 1e-12))
    cx, cy = (max(xs) + min(xs)) / 2, (max(ys) + min(ys)) / 2
    proj = lambda p: (W / 2 + sc * (dot(p, right) - cx), H / 2 - sc * (dot(p, up) - cy), dot(p, fwd))
    img = bytearray([255] * (W * H * 3)); zb = [-1e300] * (W * H)
    light = (0.3, 0.2, 0.93)
    for (i, j, k) in F:
        A, B, C = V[i], V[j], V[k]
        u = (B[0] - A[0], B[1] - A[1], B[2] - A[2]); v = (C[0] - A[0], C[1] - A[1], C[2] - A[2])
        n = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
        ln = math.sqrt(dot(n, n)) or 1.0
        shade = int(120 + 110 * abs(dot(n, light)) / ln)
        pa, pb, pc = proj(A), proj(B), proj(C)
        x0, x1 = max(0, int(min(pa[0], pb[0], pc[0]))), min(W - 1, int(max(pa[0], pb[0], pc[0])) + 1)
        y0, y1 = max(0, int(min(pa[1], pb[1], pc[1]))), min(H - 1, int(max(pa[1], pb[1], pc[1])) + 1)
        den = (pb[1] - pc[1]) * (pa[0] - pc[0]) + (pc[0] - pb[0]) * (pa[1] - pc[1])
        if abs(den) < 1e-12: continue
        for y in range(y0, y1 + 1):
            for x in range(x0, x1 + 1):
                l1 = ((pb[1] - pc[1]) * (x - pc[0]) + (pc[0] - pb[0]) * (y - pc[1])) / den
                l2 = ((pc[1] - pa[1]) * (x - pc[0]) + (pa[0] - pc[0]) * (y - pc[1])) / den
                l3 = 1 - l1 - l2
                if l1 < -1e-9 or l2 < -1e-9 or l3 < -1e-9: continue
                z = l1 * pa[2] + l2 * pb[2] + l3 * pc[2]
                o = y * W + x
                if z > zb[o]:
                    zb[o] = z; img[3 * o:3 * o + 3] = bytes((shade, shade, shade))
    total = sum(len(s) for s in segs); idx = 0
    depth_tol = 0.01 * (max(xs) - min(xs))  # the path is drawn where it is not hidden by the surface
    for s in segs:
        lifted = [tuple(p[c] + a.lift * n[c] for c in range(3)) for p, n in s]
        for q in range(1, len(lifted)):
            t = (idx + q) / max(1, total)
            col = bytes((int(40 + 215 * t), 60, int(255 - 215 * t)))
            p0, p1 = proj(lifted[q - 1]), proj(lifted[q])
            steps = int(max(abs(p1[0] - p0[0]), abs(p1[1] - p0[1]))) + 1
            for st in range(steps + 1):
                f = st / steps
                x, y = int(p0[0] + f * (p1[0] - p0[0])), int(p0[1] + f * (p1[1] - p0[1]))
                for dx in (0, 1):
                    for dy in (0, 1):
                        if 0 <= x + dx < W and 0 <= y + dy < H:
                            o = (y + dy) * W + x + dx
                            z = p0[2] + f * (p1[2] - p0[2])
                            if z >= zb[o] - depth_tol: img[3 * o:3 * o + 3] = col
        idx += len(s)
    png(a.out, W, H, img)

if __name__ == '__main__':
    main()
