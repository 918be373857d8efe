#!/usr/bin/env python3
"""An independent check of an exported mesh: reads the source and deformed OBJ files (plain
text, nothing from bdh) and prints one JSON object with, per triangle of the affine map from
source to deformed, the smallest and largest singular value and the conformal distortion
k = (Σ - σ)/(Σ + σ), the flipped triangles, the interior vertices whose deformed angles do
not sum to 2π, and the source mesh's smallest angle and largest / median edge length.

usage: objcheck.py SOURCE.obj DEFORMED.obj [SIGMA_MIN SIGMA_MAX K [TOLERANCE]]
With bounds, exits 1 when a triangle misses them by more than TOLERANCE (relative for σ and
Σ, absolute for k; default 0.02) or the map flips or folds a triangle, 0 otherwise."""

import json
import math
import sys


def read_obj(path):
    vertices, faces = [], []
    with open(path) as f:
        for line in f:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                vertices.append((float(parts[1]), float(parts[2])))
            elif parts[0] == "f":
                idx = [int(p.split("/")[0]) for p in parts[1:]]
                idx = [i - 1 if i > 0 else len(vertices) + i for i in idx]
                for k in range(1, len(idx) - 1):
                    faces.append((idx[0], idx[k], idx[k + 1]))
    return vertices, faces


def angle(a, b, c):
    """The angle at a of the triangle abc."""
    u = (b[0] - a[0], b[1] - a[1])
    v = (c[0] - a[0], c[1] - a[1])
    return math.atan2(abs(u[0] * v[1] - u[1] * v[0]), u[0] * v[0] + u[1] * v[1])


def main():
    src_v, src_f = read_obj(sys.argv[1])
    dst_v, dst_f = read_obj(sys.argv[2])
    if src_f != dst_f or len(src_v) != len(dst_v):
        print(json.dumps({"error": "source and deformed meshes differ in their triangles"}))
        return 1
    bounds = [float(x) for x in sys.argv[3:6]] if len(sys.argv) >= 6 else None
    tol = float(sys.argv[6]) if len(sys.argv) >= 7 else 0.02
    sigma_min, sigma_max, k_max = math.inf, 0.0, 0.0
    flipped, misses = 0, 0
    smallest_angle, lengths = math.pi, []
    angle_sum = [0.0] * len(src_v)
    edge_use = {}
    for (i, j, k) in src_f:
        p, q, r = src_v[i], src_v[j], src_v[k]
        P, Q, R = dst_v[i], dst_v[j], dst_v[k]
        # Columns of the source and deformed edge matrices; J = D S^-1.
        s = ((q[0] - p[0], r[0] - p[0]), (q[1] - p[1], r[1] - p[1]))
        d = ((Q[0] - P[0], R[0] - P[0]), (Q[1] - P[1], R[1] - P[1]))
        det_s = s[0][0] * s[1][1] - s[0][1] * s[1][0]
        inv = ((s[1][1] / det_s, -s[0][1] / det_s), (-s[1][0] / det_s, s[0][0] / det_s))
        a = d[0][0] * inv[0][0] + d[0][1] * inv[1][0]
        b = d[0][0] * inv[0][1] + d[0][1] * inv[1][1]
        c = d[1][0] * inv[0][0] + d[1][1] * inv[1][0]
        e = d[1][0] * inv[0][1] + d[1][1] * inv[1][1]
        # J = [[a, b], [c, e]]: |f_z| = |(a+e) + i(c-b)|/2, |f_z̄| = |(a-e) + i(c+b)|/2.
        fz = math.hypot(a + e, c - b) / 2
        fzbar = math.hypot(a - e, c + b) / 2
        det = a * e - b * c
        if det <= 0:
            flipped += 1
        lo, hi = abs(fz - fzbar), fz + fzbar
        kk = fzbar / fz if fz > 0 else math.inf
        sigma_min, sigma_max, k_max = min(sigma_min, lo), max(sigma_max, hi), max(k_max, kk)
        if bounds and (
            lo < bounds[0] * (1 - tol) or hi > bounds[1] * (1 + tol) or kk > bounds[2] + tol or det <= 0
        ):
            misses += 1
        for (x, y, z) in ((i, j, k), (j, k, i), (k, i, j)):
            smallest_angle = min(smallest_angle, angle(src_v[x], src_v[y], src_v[z]))
            angle_sum[x] += angle(dst_v[x], dst_v[y], dst_v[z])
        for (x, y) in ((i, j), (j, k), (k, i)):
            key = (min(x, y), max(x, y))
            edge_use[key] = edge_use.get(key, 0) + 1
            lengths.append(math.dist(src_v[x], src_v[y]))
    boundary = {v for e, n in edge_use.items() if n == 1 for v in e}
    folded = sum(
        1 for v in range(len(src_v)) if v not in boundary and abs(angle_sum[v] - 2 * math.pi) > 1e-6
    )
    lengths.sort()
    report = {
        "triangles": len(src_f),
        "sigma_min": sigma_min,
        "sigma_max": sigma_max,
        "k_max": k_max,
        "flipped": flipped,
        "folded_vertices": folded,
        "smallest_angle_deg": math.degrees(smallest_angle),
        "edge_ratio": lengths[-1] / lengths[len(lengths) // 2],
        "misses": misses,
    }
    print(json.dumps(report))
    return 1 if bounds and (misses or flipped or folded) else 0


if __name__ == "__main__":
    sys.exit(main())
