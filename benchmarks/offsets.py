"""Spawned rays: what each spawn offset buys and what it hides (NUMERICS.md §3 and §10,
"offsets: ε / pbrt bounds").

    python benchmarks/offsets.py [--rays 100000] [--json out.json]

A unit sphere sits at distance D from the world origin (D = 0 .. 1e9). Rays from a
sphere of radius 3 around it hit it at cosines down to 1e-9 (grazing); each hit spawns
its reflected ray, the way the renderer does (p = o + t d in world space, the
geometric normal n = p − centre). Each spawn rule gives the new ray's origin and the
smallest t it accepts:

  none        p, t > 0;
  t > 1e-3    p, t > 10^-3 (Ray Tracing in One Weekend's t_min);
  p + 1e-4 n  p moved 10^-4 along n, t > 0 (a fixed ε);
  1e-9 |p|    p moved 10^-9 · max(|p|∞, t) along n, t > 0 (rtpy's rule, relative to
              the hit's magnitude and distance, until its eighteenth session, and for
              tori and CSG solids until its nineteenth);
  pbrt-v4     p projected back onto the sphere, moved along n by the bound on its
              rounding error, Σ|n_i| γ5 |p_i|, and then one float further on each
              axis (PBR 4e §6.8.6), t > 0;
  rtpy        p projected back onto the sphere and moved along n by 64 u times the larger
              of Σ|n_i| (|x_i| + |c_i|) (a bound on the rounding of p = c + x, x the
              re-projected object point) and |p|∞, t > 0 (`shading/surface.py`,
              SPAWN_ULPS).

Reported for each D, as a share of the spawned rays:
  self-hits:  the reflected ray hits the sphere it leaves (it cannot: the sphere is
              convex and the ray leaves it), so a point lights or shades itself;
  lost shell: a concentric sphere of radius 1 + g (a coat of thickness g) that the
              ray must meet from inside is missed, because the origin was pushed past
              it or its t was cut off; for g = 1e-12 .. 1e-3.
Both use rtpy's sphere test (`shapes/sphere.py: sphere_roots`). The rules cost a few
floating-point operations each, nothing beside a ray's traversal: what a rule costs
is the geometry it hides, which is the second count. A benchmark, never a test.
"""
import argparse
import json
import math

import numpy as np
from numba import njit

from rtpy.shapes.sphere import sphere_roots

INF = math.inf
GAPS = (1e-12, 1e-9, 1e-6, 1e-3)
DISTANCES = (0.0, 1e3, 1e6, 1e9)
RULES = ("none", "t > 1e-3", "p + 1e-4 n", "1e-9 |p|", "pbrt-v4", "rtpy")
GAMMA5 = 5 * 2.0 ** -53 / (1 - 5 * 2.0 ** -53)


@njit(cache=True)
def _away(x, direction):
    """The next float after x in the direction of `direction`'s sign (x itself at 0)."""
    if direction > 0.0:
        return np.nextafter(x, INF)
    if direction < 0.0:
        return np.nextafter(x, -INF)
    return x


@njit(cache=True)
def spawn(rule, ox, oy, oz, dx, dy, dz, t, cx, cy, cz):
    """The spawned reflected ray of the hit at t of the ray o + t d on the unit sphere
    at c: (origin, direction, smallest t accepted)."""
    px, py, pz = ox + t * dx, oy + t * dy, oz + t * dz
    nx, ny, nz = px - cx, py - cy, pz - cz
    length = math.sqrt(nx * nx + ny * ny + nz * nz)
    nx, ny, nz = nx / length, ny / length, nz / length
    k = 2.0 * (dx * nx + dy * ny + dz * nz)
    wx, wy, wz = dx - k * nx, dy - k * ny, dz - k * nz
    t_min = 0.0
    if rule == 1:
        t_min = 1e-3
    elif rule == 2:
        px, py, pz = px + 1e-4 * nx, py + 1e-4 * ny, pz + 1e-4 * nz
    elif rule == 3:
        s = 1e-9 * max(abs(px), abs(py), abs(pz), t)
        px, py, pz = px + s * nx, py + s * ny, pz + s * nz
    elif rule == 4:
        # object space p − c projected onto the unit sphere, back to world space
        px, py, pz = cx + nx, cy + ny, cz + nz
        off = GAMMA5 * (abs(nx) * abs(px) + abs(ny) * abs(py) + abs(nz) * abs(pz))
        px, py, pz = px + off * nx, py + off * ny, pz + off * nz
        px, py, pz = _away(px, nx), _away(py, ny), _away(pz, nz)
    elif rule == 5:
        px, py, pz = cx + nx, cy + ny, cz + nz
        bound = (abs(nx) * (abs(nx) + abs(cx)) + abs(ny) * (abs(ny) + abs(cy))
                 + abs(nz) * (abs(nz) + abs(cz)))
        off = 64.0 * 2.0 ** -53 * max(bound, abs(px), abs(py), abs(pz))
        px, py, pz = px + off * nx, py + off * ny, pz + off * nz
    return px, py, pz, wx, wy, wz, t_min


@njit(cache=True)
def count(rule, o, d, c, gaps, self_hits, lost):
    """Over the rays o + t d at the unit sphere at c: self-hits of their reflected
    rays, and for each gap the rays that miss the shell of radius 1 + gap."""
    spawned = 0
    for r in range(o.shape[0]):
        t0, _ = sphere_roots(o[r, 0] - c[0], o[r, 1] - c[1], o[r, 2] - c[2],
                             d[r, 0], d[r, 1], d[r, 2])
        if not (0.0 < t0 < INF):
            continue
        spawned += 1
        qx, qy, qz, wx, wy, wz, t_min = spawn(rule, o[r, 0], o[r, 1], o[r, 2],
                                              d[r, 0], d[r, 1], d[r, 2], t0, c[0], c[1], c[2])
        s0, s1 = sphere_roots(qx - c[0], qy - c[1], qz - c[2], wx, wy, wz)
        if (t_min < s0 < INF) or (t_min < s1 < INF):
            self_hits[0] += 1
        for g in range(gaps.size):
            scale = 1.0 + gaps[g]  # the shell in its object space: a unit sphere
            u0, u1 = sphere_roots((qx - c[0]) / scale, (qy - c[1]) / scale, (qz - c[2]) / scale,
                                  wx, wy, wz)
            # from inside the shell the ray leaves it at u1 > 0 (u0 < 0); outside, it
            # meets the shell at neither (it is past it) or at both (a re-entry)
            inside = u0 <= 0.0 < u1 < INF
            if not (inside and u1 * scale > t_min):
                lost[g] += 1
    return spawned


def rays(distance, n, rng):
    """Rays from a sphere of radius 3 around the unit sphere at `distance` (in a
    direction with no special structure), at cosines log-uniform in [1e-9, 1]."""
    c = distance * np.array([0.6, -0.64, 0.48])
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    o = c + 3.0 * u
    # a target at impact parameter b = sqrt(1 - cos²) from the centre, across the ray
    cos = 10.0 ** rng.uniform(-9, 0, n)
    side = rng.normal(size=(n, 3))
    side -= np.einsum("ij,ij->i", side, u)[:, None] * u
    side /= np.linalg.norm(side, axis=1)[:, None]
    target = c + np.sqrt(1 - cos ** 2)[:, None] * side
    d = target - o
    return o, d / np.linalg.norm(d, axis=1)[:, None], c


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rays", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", metavar="PATH")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    gaps = np.array(GAPS)
    table = []
    print(f"{args.rays:,} rays per distance; shares of the reflected rays spawned")
    print(f"{'D':>6}  {'rule':12} {'self-hits':>10}  " + "  ".join(
        f"{'lost g=' + format(g, '.0e'):>12}" for g in GAPS))
    for distance in DISTANCES:
        o, d, c = rays(distance, args.rays, rng)
        for rule, name in enumerate(RULES):
            self_hits = np.zeros(1, np.int64)
            lost = np.zeros(len(GAPS), np.int64)
            n = count(rule, o, d, c, gaps, self_hits, lost)
            row = {"distance": distance, "rule": name, "spawned": n,
                   "self_hits": self_hits[0] / n,
                   "lost": {f"{g:g}": lost[k] / n for k, g in enumerate(GAPS)}}
            table.append(row)
            print(f"{distance:6.0e}  {name:12} {100 * row['self_hits']:9.3f}%  " + "  ".join(
                f"{100 * lost[k] / n:11.3f}%" for k in range(len(GAPS))), flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rays": args.rays, "seed": args.seed, "rows": table}, f, indent=2)


if __name__ == "__main__":
    main()
