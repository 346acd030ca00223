"""What the torus's origin shift buys (NUMERICS.md §2.1): error and cost of the
ray/torus quartic solved from the ray's own origin vs from the entry point of the
torus's bounding sphere (what rtpy does, shapes/torus.py), with and without
rtpy's polishing, as the camera moves away.

    python benchmarks/torus.py [--n 20000] [--sample 300] [--json out.json]

For each distance D, rays are aimed at random points p of the torus (R = 1,
r = 0.25) from o = p − D·d. Reported: ns per ray (batch of --n, warm), the
distance of the returned hit nearest p from the surface in units of u·D (median,
max, mpmath on a --sample), and the share of rays that lost their hit. A
benchmark, never a test.
"""
import argparse
import json
import math
import time

import mpmath
import numpy as np

# rtpy's decorator: its cache is stamped with rtpy's sources, never stale after an edit
from rtpy.jit import scalar
from rtpy.roots import solve_quartic, solve_quartic_in_interval
from rtpy.shapes.torus import torus_roots

R_TUBE = 0.25
U = 2.0 ** -53


@scalar
def unshifted(ox, oy, oz, dx, dy, dz, r, polish):
    """The textbook coefficients (NUMERICS §2) from the ray's own origin, unit d."""
    k = ox * ox + oy * oy + oz * oz - 1.0 - r * r
    od = ox * dx + oy * dy + oz * dz
    c3, c2 = 4.0 * od, 2.0 * k + 4.0 * od * od + 4.0 * dz * dz
    c1, c0 = 4.0 * k * od + 8.0 * oz * dz, k * k - 4.0 * (r * r - oz * oz)
    if polish:
        return solve_quartic_in_interval(1.0, c3, c2, c1, c0, 0.0, math.inf)
    return solve_quartic(1.0, c3, c2, c1, c0)


@scalar
def run(method, o, d, out):
    for i in range(o.shape[0]):
        if method == 0:
            n, t0, t1, t2, t3 = torus_roots(o[i, 0], o[i, 1], o[i, 2], d[i, 0], d[i, 1], d[i, 2],
                                            R_TUBE, 0.0)
        else:
            n, t0, t1, t2, t3 = unshifted(o[i, 0], o[i, 1], o[i, 2], d[i, 0], d[i, 1], d[i, 2],
                                          R_TUBE, method == 2)
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = t0, t1, t2, t3


def aimed_rays(n, distance, rng):
    theta, phi = rng.uniform(0, 2 * np.pi, n), rng.uniform(0, 2 * np.pi, n)
    p = np.stack([(1 + R_TUBE * np.cos(phi)) * np.cos(theta), (1 + R_TUBE * np.cos(phi)) * np.sin(theta),
                  R_TUBE * np.sin(phi)], axis=1)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return p - distance * d, d, p


def surface_distance(o, d, t):
    mpmath.mp.dps = 60
    x, y, z = (mpmath.mpf(o[k]) + mpmath.mpf(t) * mpmath.mpf(d[k]) for k in range(3))
    return abs(mpmath.sqrt((mpmath.sqrt(x * x + y * y) - 1) ** 2 + z * z) - R_TUBE)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000)
    ap.add_argument("--sample", type=int, default=300)
    ap.add_argument("--json")
    a = ap.parse_args()
    rng = np.random.default_rng(1)
    names = ["shifted + polished (rtpy)", "unshifted, closed form", "unshifted, polished pipeline"]
    rows = []
    print(f"{'D':>7}  {'method':30} {'ns/ray':>8} {'median':>10} {'max':>10} {'lost':>7}   (distance from surface, u·D)")
    for distance in (10.0, 1e2, 1e3, 1e4, 1e5):
        o, d, p = aimed_rays(a.n, distance, rng)
        for method, name in enumerate(names):
            out = np.empty((a.n, 4))
            run(method, o[:10], d[:10], out[:10])
            start = time.perf_counter()
            run(method, o, d, out)
            ns = (time.perf_counter() - start) / a.n * 1e9
            errors, lost = [], 0
            for i in range(a.sample):
                ts = out[i][np.isfinite(out[i])]
                near = ts[np.abs(ts - distance) < 0.1 + 1e-9 * distance] if ts.size else ts
                if near.size == 0:
                    lost += 1
                    continue
                t = near[np.argmin(np.abs(near - distance))]
                errors.append(float(surface_distance(o[i], d[i], t)) / (U * distance))
            row = {"D": distance, "method": name, "ns_per_ray": ns,
                   "median": float(np.median(errors)) if errors else math.inf,
                   "max": float(np.max(errors)) if errors else math.inf, "lost": lost / a.sample}
            rows.append(row)
            print(f"{distance:7.0e}  {name:30} {ns:8.1f} {row['median']:10.3g} {row['max']:10.3g} "
                  f"{100 * row['lost']:6.1f}%", flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
