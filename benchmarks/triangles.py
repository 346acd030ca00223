"""What the watertight triangle test costs and buys (NUMERICS.md §4 and §10, "triangles:
Möller–Trumbore / watertight"): ns per ray/triangle test, and how often a ray aimed at
an edge or a vertex of a closed mesh passes between its triangles.

    python benchmarks/triangles.py [--rays 200000] [--scale 1000] [--json out.json]

The mesh is an icosphere of 1,280 triangles, of radius --scale, centred at
(1, -2, 0.5)·scale so that its vertices have no exact structure. Each ray aims at a
target p on the mesh from an origin o at distance 4·scale, d = p − o:
  edge rays:   p = a + s (b − a) on an edge a-b shared by two triangles (s uniform in
               (0, 1)), rounded to doubles: within rounding of the edge, and exactly
               on it for about 2% of the rays; tested against the two triangles;
  vertex rays: p = a vertex, tested against the 5 or 6 triangles around it.
o is in front of every triangle at p, so the ray enters the solid there (a line that
only touches the mesh, at a silhouette, is never drawn). A crack is a ray that none
of its triangles hits: a pixel of background seen through a closed mesh. A double is
a ray that more than one of its triangles hits: the mesh entered twice, which breaks
inside/outside parity (CSG, refraction). For a closest hit a double is harmless.

Methods: Möller–Trumbore as published (float64; a hit needs u >= 0, v >= 0,
u + v <= 1), the same with those bounds widened by eps = 1e-9 (the usual fix of
cracks), and rtpy's watertight test (`rtpy/shapes/triangle.py`, docs/triangle.md).
Timing, in a numba loop, warm, the best of 5: every test of the edge rays (half or
more of them hits), and of the same rays against two random triangles each ("misses":
most tests miss, as most tests in a BVH's leaves do). A benchmark, never a test.
"""
import argparse
import json
import math
import time

import numpy as np
from numba import njit

from rtpy.shapes.triangle import intersect_triangle
from throughput import icosphere  # (benchmarks/ is on the path of a script run from it)

INF = math.inf


@njit(cache=True)
def moller_trumbore(ox, oy, oz, dx, dy, dz, t_max, ax, ay, az, bx, by, bz, cx, cy, cz, eps):
    """t of the hit, or inf (Möller & Trumbore 1997), barycentric bounds widened by eps."""
    e1x, e1y, e1z = bx - ax, by - ay, bz - az
    e2x, e2y, e2z = cx - ax, cy - ay, cz - az
    px, py, pz = dy * e2z - dz * e2y, dz * e2x - dx * e2z, dx * e2y - dy * e2x
    det = e1x * px + e1y * py + e1z * pz
    if det == 0.0:
        return INF
    inv = 1.0 / det
    sx, sy, sz = ox - ax, oy - ay, oz - az
    u = (sx * px + sy * py + sz * pz) * inv
    if u < -eps or u > 1.0 + eps:
        return INF
    qx, qy, qz = sy * e1z - sz * e1y, sz * e1x - sx * e1z, sx * e1y - sy * e1x
    v = (dx * qx + dy * qy + dz * qz) * inv
    if v < -eps or u + v > 1.0 + eps:
        return INF
    t = (e2x * qx + e2y * qy + e2z * qz) * inv
    return t if 0.0 < t < t_max else INF


@njit(cache=True)
def hits(method, eps, o, d, v, faces, tris, count):
    """For each ray r, how many of its triangles tris[r, :count[r]] it hits."""
    n = o.shape[0]
    out = np.zeros(n, np.int64)
    for r in range(n):
        for k in range(count[r]):
            a, b, c = faces[tris[r, k]]
            if method == 0:
                t = moller_trumbore(o[r, 0], o[r, 1], o[r, 2], d[r, 0], d[r, 1], d[r, 2], INF,
                                    v[a, 0], v[a, 1], v[a, 2], v[b, 0], v[b, 1], v[b, 2],
                                    v[c, 0], v[c, 1], v[c, 2], eps)
            else:
                t = intersect_triangle(o[r, 0], o[r, 1], o[r, 2], d[r, 0], d[r, 1], d[r, 2], INF,
                                       v[a, 0], v[a, 1], v[a, 2], v[b, 0], v[b, 1], v[b, 2],
                                       v[c, 0], v[c, 1], v[c, 2])[0]
            if t < INF:
                out[r] += 1
    return out


def face_normals(v, faces):
    a, b, c = v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]
    n = np.cross(b - a, c - a)
    return n / np.linalg.norm(n, axis=1)[:, None]


def origins_in_front(p, normals, mask, radius, rng):
    """For each target p[r], an origin p[r] + radius·w, w a random unit vector in front of
    every face normals[r, k] with mask[r, k]: the ray from there enters the solid at p
    (a silhouette, where the line only touches the mesh, is never drawn)."""
    w = np.empty_like(p)
    todo = np.arange(len(p))
    while len(todo):
        x = rng.normal(size=(len(todo), 3))
        x /= np.linalg.norm(x, axis=1)[:, None]
        facing = np.einsum("rj,rkj->rk", x, normals[todo]) > 0.05
        good = np.all(facing | ~mask[todo], axis=1)
        w[todo[good]] = x[good]
        todo = todo[~good]
    return p + radius * w


def edge_rays(v, faces, scale, n, rng):
    by_edge = {}
    for i, (a, b, c) in enumerate(faces):
        for e in ((a, b), (b, c), (c, a)):
            by_edge.setdefault((min(e), max(e)), []).append(i)
    edges = np.array([e for e, fs in by_edge.items() if len(fs) == 2])
    pairs = np.array([by_edge[tuple(e)] for e in edges])
    pick = rng.integers(0, len(edges), n)
    s = rng.uniform(0, 1, (n, 1))
    a, b = v[edges[pick, 0]], v[edges[pick, 1]]
    p = a + s * (b - a)
    tris = pairs[pick]
    o = origins_in_front(p, face_normals(v, faces)[tris], np.ones(tris.shape, bool), 4 * scale,
                         rng)
    return o, p - o, tris, np.full(n, 2)


def vertex_rays(v, faces, scale, n, rng):
    around = [[] for _ in range(len(v))]
    for i, f in enumerate(faces):
        for a in f:
            around[a].append(i)
    tris = np.zeros((len(v), 6), np.int64)
    for a, fs in enumerate(around):
        tris[a, :len(fs)] = fs
    count = np.array([len(fs) for fs in around])
    pick = rng.integers(0, len(v), n)
    p = v[pick]
    mask = np.arange(6)[None, :] < count[pick][:, None]
    o = origins_in_front(p, face_normals(v, faces)[tris[pick]], mask, 4 * scale, rng)
    return o, p - o, tris[pick], count[pick]


def random_pairs(n, n_faces, rng):
    """Two random triangles per ray: most tests miss, as most tests in a BVH's leaves do."""
    return rng.integers(0, n_faces, (n, 2)), np.full(n, 2)


def best_time(fn, repeats=5):
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


METHODS = [("Moller-Trumbore", 0, 0.0), ("Moller-Trumbore, eps 1e-9", 0, 1e-9),
           ("watertight (rtpy)", 1, 0.0)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rays", type=int, default=200_000)
    ap.add_argument("--scale", type=float, default=1000.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", metavar="PATH")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    v, faces = icosphere(3)
    centre = np.array([1.0, -2.0, 0.5]) * args.scale
    v = centre + args.scale * v
    o, d, tris, count = edge_rays(v, faces, args.scale, args.rays, rng)
    vertices = vertex_rays(v, faces, args.scale, args.rays, rng)
    others, two = random_pairs(args.rays, len(faces), rng)
    rows = []
    print(f"{len(faces)} triangles of an icosphere of radius {args.scale:g}; {args.rays:,} "
          "rays at edges, as many at vertices")
    print(f"{'method':26} {'ns/test':>8} {'(misses)':>9} {'edge cracks':>12} "
          f"{'edge doubles':>13} {'vertex cracks':>14} {'vertex doubles':>15}")
    for name, method, eps in METHODS:
        hits(method, eps, o[:10], d[:10], v, faces, tris[:10], count[:10])  # compile or load
        seconds = best_time(lambda: hits(method, eps, o, d, v, faces, tris, count))
        seconds_misses = best_time(lambda: hits(method, eps, o, d, v, faces, others, two))
        on_edge = hits(method, eps, o, d, v, faces, tris, count)
        at_vertex = hits(method, eps, *vertices[:2], v, faces, *vertices[2:])
        row = {"method": name, "ns_per_test": seconds / (2 * args.rays) * 1e9,
               "ns_per_test_random_pairs": seconds_misses / (2 * args.rays) * 1e9,
               "edge_cracks": float(np.mean(on_edge == 0)),
               "edge_doubles": float(np.mean(on_edge == 2)),
               "vertex_cracks": float(np.mean(at_vertex == 0)),
               "vertex_doubles": float(np.mean(at_vertex >= 2))}
        rows.append(row)
        print(f"{name:26} {row['ns_per_test']:8.1f} {row['ns_per_test_random_pairs']:9.1f} "
              f"{100 * row['edge_cracks']:11.4f}% {100 * row['edge_doubles']:12.4f}% "
              f"{100 * row['vertex_cracks']:13.4f}% {100 * row['vertex_doubles']:14.4f}%",
              flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rays": args.rays, "scale": args.scale, "seed": args.seed, "rows": rows},
                      f, indent=2)


if __name__ == "__main__":
    main()
