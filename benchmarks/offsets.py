"""Spawned rays: what each spawn offset buys and what it hides (NUMERICS.md §3 and §10,
"offsets: ε / pbrt bounds").

    python benchmarks/offsets.py [--rays 100000] [--json out.json]

A unit sphere sits at distance D from the world origin (D = 0 .. 1e9). Rays from 3
away hit it at cosines log-uniform down to 1e-9 (grazing); each hit spawns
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

The second table does the same for a torus (R = 1, tube r = 0.25, at D as the sphere;
`--shape` picks one table), whose quartic roots are good to about u of its size
wherever the hit lies, so that near its hole a hit's error is far above u |p|. The
rays aim at points of the tube's outer half (within 60° of its outer equator), at
cosines log-uniform in [1e-9, 1], and only hits there are counted: there the torus is
convex to second order, so a reflected ray that meets it again within 0.01 of its
start is a self-hit (a ray leaving the saddle-shaped inner half at a grazing angle
may truly meet it again at once). The rules are those above but pbrt-v4's (pbrt has
no torus); "rtpy" is the renderer's own `shading/surface.py: spawn_point`, called on
the instance's matrices. The coats are tori of tube r + g. Torus test:
`shapes/torus.py: torus_roots`.
"""
import argparse
import json
import math

import numpy as np

# rtpy's decorator: its cache is stamped with rtpy's sources, never stale after an edit
from rtpy.jit import scalar
from rtpy.scene.nodes import TORUS
from rtpy.shading.surface import spawn_point
from rtpy.shapes.sphere import sphere_roots
from rtpy.shapes.torus import torus_normal, torus_roots

INF = math.inf
GAPS = (1e-12, 1e-9, 1e-6, 1e-3)
DISTANCES = (0.0, 1e3, 1e6, 1e9)
RULES = ("none", "t > 1e-3", "p + 1e-4 n", "1e-9 |p|", "pbrt-v4", "rtpy")
TORUS_RULES = (0, 1, 2, 3, 5)  # all but pbrt-v4's
TUBE = 0.25
SELF_HIT_REACH = 0.01  # a torus hit this close to the spawned ray's start is a self-hit
GAMMA5 = 5 * 2.0 ** -53 / (1 - 5 * 2.0 ** -53)


@scalar
def _away(x, direction):
    """The next float after x in the direction of `direction`'s sign (x itself at 0)."""
    if direction > 0.0:
        return np.nextafter(x, INF)
    if direction < 0.0:
        return np.nextafter(x, -INF)
    return x


@scalar
def _reflect(rule, px, py, pz, nx, ny, nz, dx, dy, dz, t):
    """The reflected ray of direction d at the hit p (normal n, any length) and, for
    the rules that need nothing of the shape (0-3), its origin and smallest t:
    (origin, unit normal, direction, t_min)."""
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
    return px, py, pz, nx, ny, nz, wx, wy, wz, t_min


@scalar
def spawn(rule, ox, oy, oz, dx, dy, dz, t, cx, cy, cz):
    """The spawned reflected ray of the hit at t of the ray o + t d on the unit sphere
    at c: (origin, direction, smallest t accepted)."""
    px, py, pz = ox + t * dx, oy + t * dy, oz + t * dz
    px, py, pz, nx, ny, nz, wx, wy, wz, t_min = _reflect(
        rule, px, py, pz, px - cx, py - cy, pz - cz, dx, dy, dz, t)
    if rule == 4:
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


@scalar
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
    """Rays from 3 away at the unit sphere at `distance` (in a direction with no special
    structure) that meet it at cosines log-uniform in [1e-9, 1]; and its centre c.
    Built as the renderer sees them: the world origin o is rounded at D, but o − c, the
    object-space origin, is exact (Sterbenz: each coordinate of o is within 4 of c's),
    and the direction passes that exact origin's line at the distance √(1 − cos²) from
    the centre, so the hit's cosine is the one drawn to the rounding of d (about 1e-8).
    (Until the twenty-first session the rays aimed past the centre by an impact
    parameter measured across the wrong line: cosines of 0.32 and more, never grazing.)"""
    c = distance * np.array([0.6, -0.64, 0.48])
    u = _unit(rng.normal(size=(n, 3)))
    o = c + 3.0 * u
    o_obj = o - c
    r = np.linalg.norm(o_obj, axis=1)[:, None]
    toward = -o_obj / r
    side = _unit(_across(rng.normal(size=(n, 3)), toward))
    cos = 10.0 ** rng.uniform(-9, 0, n)[:, None]
    sin_a = np.sqrt(1 - cos ** 2) / r  # the angle at the origin between the centre and the ray
    return o, toward * np.sqrt(1 - sin_a ** 2) + side * sin_a, c


def _unit(v):
    return v / np.linalg.norm(v, axis=1)[:, None]


def _across(v, normal):
    """v without its part along the unit vectors `normal`."""
    return v - np.einsum("ij,ij->i", v, normal)[:, None] * normal


@scalar
def torus_spawn(rule, ox, oy, oz, dx, dy, dz, t, c, ofw, wfo, params, vertices, triangles):
    """`spawn` for the hit at t on the torus at c (its instance matrices ofw and wfo, its
    tube in params): (origin, direction, smallest t accepted)."""
    px, py, pz = ox + t * dx, oy + t * dy, oz + t * dz
    gx, gy, gz = torus_normal(px - c[0], py - c[1], pz - c[2])
    px, py, pz, nx, ny, nz, wx, wy, wz, t_min = _reflect(rule, px, py, pz, gx, gy, gz,
                                                         dx, dy, dz, t)
    if rule == 5:
        px, py, pz, off = spawn_point(TORUS, 0, ofw, wfo, params, 0, px, py, pz, 0.0, 0.0,
                                      vertices, triangles, 0, nx, ny, nz, False, 0.0)
        px, py, pz = px + off * nx, py + off * ny, pz + off * nz
    return px, py, pz, wx, wy, wz, t_min


@scalar
def torus_count(rule, o, d, c, gaps, self_hits, lost, ofw, wfo, params, vertices, triangles):
    """`count` for the torus at c, over the hits on its tube's outer half."""
    spawned = 0
    for r in range(o.shape[0]):
        # the world-to-object transform of the renderer: a translation by -c
        n, t0, _, _, _ = torus_roots(o[r, 0] - c[0], o[r, 1] - c[1], o[r, 2] - c[2],
                                     d[r, 0], d[r, 1], d[r, 2], TUBE, 0.0)
        if n == 0:
            continue
        x = o[r, 0] + t0 * d[r, 0] - c[0]
        y = o[r, 1] + t0 * d[r, 1] - c[1]
        if math.hypot(x, y) < 1.0 + 0.5 * TUBE:  # not on the outer half
            continue
        spawned += 1
        qx, qy, qz, wx, wy, wz, t_min = torus_spawn(
            rule, o[r, 0], o[r, 1], o[r, 2], d[r, 0], d[r, 1], d[r, 2], t0, c, ofw, wfo,
            params, vertices, triangles)
        ux, uy, uz = qx - c[0], qy - c[1], qz - c[2]
        m, s0, s1, s2, s3 = torus_roots(ux, uy, uz, wx, wy, wz, TUBE, 0.0)
        for k in range(m):
            s = s0 if k == 0 else (s1 if k == 1 else (s2 if k == 2 else s3))
            if t_min < s < SELF_HIT_REACH:
                self_hits[0] += 1
                break
        for g in range(gaps.size):
            tube = TUBE + gaps[g]
            # from inside the coat the ray leaves it at its first crossing ahead
            rho = math.hypot(ux, uy)
            inside = math.hypot(rho - 1.0, uz) < tube
            m, s0, _, _, _ = torus_roots(ux, uy, uz, wx, wy, wz, tube, 0.0)
            if not (inside and m > 0 and s0 > t_min):
                lost[g] += 1
    return spawned


def torus_rays(distance, n, rng):
    """Rays from 3 away toward points p of the outer half of the torus's tube (within
    60° of the outer equator) at `distance`, at cosines log-uniform in [1e-9, 1] with
    its normal there; and its centre c. The world origin is rounded at D and o − c is
    exact (as in `rays`); the direction aims from that exact origin at p, so the cosine
    drawn moves by up to the origin's rounding over 3 (a torus has no closed form for
    the line that meets it at a given cosine): grazing holds down to about 1e-16 D."""
    c = distance * np.array([0.6, -0.64, 0.48])
    phi = rng.uniform(0, 2 * np.pi, n)
    theta = rng.uniform(-np.pi / 3, np.pi / 3, n)  # around the tube, 0 at the outer equator
    radial = np.stack([np.cos(phi), np.sin(phi), np.zeros(n)], axis=1)
    normal = np.cos(theta)[:, None] * radial + np.sin(theta)[:, None] * [0.0, 0.0, 1.0]
    p = radial + TUBE * normal
    side = _unit(_across(rng.normal(size=(n, 3)), normal))
    cos = 10.0 ** rng.uniform(-9, 0, n)[:, None]
    o = c + (p + 3.0 * (cos * normal - np.sqrt(1 - cos ** 2) * side))
    return o, _unit(p - (o - c)), c


def torus_instance(c):
    """The matrices and parameters `spawn_point` reads for the torus at c (R = 1)."""
    ofw = np.zeros((1, 3, 4))
    wfo = np.zeros((1, 3, 4))
    for a in range(3):
        ofw[0, a, a] = wfo[0, a, a] = 1.0
    ofw[0, :, 3] = -c
    wfo[0, :, 3] = c
    return ofw, wfo, np.array([[TUBE, 0.0]]), np.zeros((1, 3)), np.zeros((1, 3), np.int32)


def table(shape, rays_per_distance, rng, gaps):
    """The rows of one shape's table, printed as they come."""
    rows = []
    print(f"{shape}: {rays_per_distance:,} rays per distance; shares of the reflected rays spawned")
    print(f"{'D':>6}  {'rule':12} {'self-hits':>10}  " + "  ".join(
        f"{'lost g=' + format(g, '.0e'):>12}" for g in GAPS))
    for distance in DISTANCES:
        if shape == "sphere":
            o, d, c = rays(distance, rays_per_distance, rng)
            rules = range(len(RULES))
        else:
            o, d, c = torus_rays(distance, rays_per_distance, rng)
            instance = torus_instance(c)
            rules = TORUS_RULES
        for rule in rules:
            name = RULES[rule]
            self_hits = np.zeros(1, np.int64)
            lost = np.zeros(len(GAPS), np.int64)
            if shape == "sphere":
                n = count(rule, o, d, c, gaps, self_hits, lost)
            else:
                n = torus_count(rule, o, d, c, gaps, self_hits, lost, *instance)
            row = {"shape": shape, "distance": distance, "rule": name, "spawned": n,
                   "self_hits": self_hits[0] / n,
                   "lost": {f"{g:g}": lost[k] / n for k, g in enumerate(GAPS)}}
            rows.append(row)
            print(f"{distance:6.0e}  {name:12} {100 * row['self_hits']:9.3f}%  " + "  ".join(
                f"{100 * lost[k] / n:11.3f}%" for k in range(len(GAPS))), flush=True)
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rays", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", metavar="PATH")
    ap.add_argument("--shape", choices=("sphere", "torus", "all"), default="all")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    gaps = np.array(GAPS)
    rows = []
    for shape in ("sphere", "torus"):
        if args.shape in (shape, "all"):
            rows += table(shape, args.rays, rng, gaps)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rays": args.rays, "seed": args.seed, "rows": rows}, f, indent=2)


if __name__ == "__main__":
    main()
