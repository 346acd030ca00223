"""Benchmark of rtpy.roots: ns per call and error in units of u*kappa (NUMERICS 9, 10).

    python benchmarks/roots.py [--n 1000000] [--sample 2000] [--json out.json] [--plot out.png]

Timing: a batch of --n calls in a plain (prange-free) numba loop, run once to warm
up (compile) and then timed. Error: for a subsample, every returned root against
the nearest root of mpmath.polyroots on the same double coefficients, divided by
u * kappa, kappa = sum |c_i| |t|^i / |p'(t)|; we report median, 99.9th percentile
and max, and the fraction of problems whose real-root count differs from mpmath's.
numpy.roots is timed per call from Python on a small sample. --plot draws the
Pareto chart of NUMERICS 10: ns per call against the 99.9th-percentile error.
"""
import argparse
import importlib.util
import json
import math
import os
import time

import mpmath
import numpy as np

from rtpy.jit import scalar
from rtpy.roots import (real_roots_in_interval, solve_quadratic, solve_quadratic_naive,
                        solve_quartic, solve_quartic_in_interval, solve_quartic_unpolished)

U = 2.0 ** -53
LO, HI = 0.0, 40.0             # the quartic interval (a shifted torus: t in [0, 2R + 2r])


# --------------------------------------------------------------------------- problems

def sphere_quadratics(n, rng):
    """NUMERICS 1.1: radius 1e3..1e8, origin 1e-6..1 above the surface, random direction
    into the sphere's half-space."""
    R = 10.0 ** rng.uniform(3, 8, n)
    h = 10.0 ** rng.uniform(-6, 0, n)
    o = np.zeros((n, 3))
    o[:, 2] = R + h
    d = rng.normal(size=(n, 3))
    d[:, 2] = -np.abs(d[:, 2])
    d /= np.linalg.norm(d, axis=1)[:, None]
    a = np.einsum("ij,ij->i", d, d)
    b = 2.0 * np.einsum("ij,ij->i", o, d)
    c = np.einsum("ij,ij->i", o, o) - R * R
    return np.stack([a, b, c], axis=1)


def torus_like_quartics(n, rng):
    """Monic quartics built from their roots, as a shifted torus ray sees them: 4 real
    roots, or 2 real and a complex pair, or two pairs, t in (0, 40); a tenth of them
    grazing (a near-double root, separation 1e-3..1e-9)."""
    out = np.empty((n, 5))
    for k in range(n):
        kind = rng.integers(3)
        if kind == 0:
            r = list(rng.uniform(0.1, 40.0, 4))
        elif kind == 1:
            r = list(rng.uniform(0.1, 40.0, 2)) + [complex(rng.uniform(0.1, 40), rng.uniform(0.01, 5))]
        else:
            r = [complex(rng.uniform(0.1, 40), rng.uniform(0.01, 5)) for _ in range(2)]
        if rng.random() < 0.1:
            base = rng.uniform(0.1, 40.0)
            r = [base, base * (1 + 10.0 ** rng.uniform(-9, -3))] + r[:2]
        poly = np.array([1.0 + 0j])
        for z in r:
            if isinstance(z, complex):
                poly = np.polymul(poly, [1.0, -2 * z.real, abs(z) ** 2])
            else:
                poly = np.polymul(poly, [1.0, -z])
        out[k] = poly[:5].real
    return out


# --------------------------------------------------------------------------- batch loops

@scalar
def _loop_quadratic(coeffs, out, careful):
    for i in range(coeffs.shape[0]):
        if careful:
            n, t0, t1 = solve_quadratic(coeffs[i, 0], coeffs[i, 1], coeffs[i, 2])
        else:
            n, t0, t1 = solve_quadratic_naive(coeffs[i, 0], coeffs[i, 1], coeffs[i, 2])
        out[i, 0] = n
        out[i, 1] = t0
        out[i, 2] = t1


@scalar
def _loop_quartic(coeffs, out, method, lo, hi):
    for i in range(coeffs.shape[0]):
        a, b, c, d, e = coeffs[i, 0], coeffs[i, 1], coeffs[i, 2], coeffs[i, 3], coeffs[i, 4]
        if method == 0:
            r = solve_quartic_unpolished(a, b, c, d, e)
        elif method == 1:
            r = solve_quartic(a, b, c, d, e)
        elif method == 2:
            r = solve_quartic_in_interval(a, b, c, d, e, lo, hi)
        else:
            r = real_roots_in_interval(a, b, c, d, e, lo, hi)
        out[i, 0] = r[0]
        out[i, 1] = r[1]
        out[i, 2] = r[2]
        out[i, 3] = r[3]
        out[i, 4] = r[4]


def time_batch(fn, coeffs, out, *args):
    fn(coeffs[:10], out[:10], *args)           # compile / load from cache
    t0 = time.perf_counter()
    fn(coeffs, out, *args)
    return (time.perf_counter() - t0) / coeffs.shape[0] * 1e9


# --------------------------------------------------------------------------- errors

def reference(coeffs):
    c = [mpmath.mpf(float(x)) for x in coeffs]
    try:
        roots = mpmath.polyroots(c[::-1], maxsteps=200, extraprec=200, asc=True)
    except mpmath.mp.NoConvergence:
        roots = mpmath.polyroots(c[::-1], maxsteps=3000, extraprec=400, asc=True)
    return roots


def kappa(coeffs, t):
    deg = len(coeffs) - 1
    s = sum(abs(mpmath.mpf(float(c))) * abs(t) ** (deg - i) for i, c in enumerate(coeffs))
    dp = sum(mpmath.mpf(float(c)) * (deg - i) * t ** (deg - i - 1)
             for i, c in enumerate(coeffs[:-1]))
    return s / abs(dp) if dp != 0 else mpmath.inf


def error_stats(coeffs_list, results, lo=-math.inf, hi=math.inf):
    """Errors in u*kappa of every returned root, and the root-count mismatch rate."""
    errs = []
    wrong_count = 0
    for coeffs, res in zip(coeffs_list, results):
        n = int(res[0])
        roots = reference(coeffs)
        real = [z for z in roots if mpmath.im(z) == 0 and lo <= z <= hi]
        if n != len(real):
            wrong_count += 1
        for t in res[1:1 + n]:
            z = min(roots, key=lambda w: abs(w - t))
            k = kappa(coeffs, z)
            errs.append(float(abs(t - z) / (U * k)) if k not in (0, mpmath.inf) else 0.0)
    errs = np.array(errs) if errs else np.zeros(1)
    return {"median": float(np.median(errs)), "p999": float(np.percentile(errs, 99.9)),
            "max": float(errs.max()), "wrong_count": wrong_count / len(coeffs_list)}


def numpy_roots(coeffs, lo=-math.inf, hi=math.inf):
    r = np.roots(coeffs)
    real = np.sort(r[np.abs(r.imag) <= 1e-12 * np.maximum(1.0, np.abs(r))].real)
    real = real[(real >= lo) & (real <= hi)]
    return [len(real)] + list(real) + [math.inf] * (len(coeffs) - 1 - len(real))


# --------------------------------------------------------------------------- main

def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000, help="calls per timed batch")
    ap.add_argument("--sample", type=int, default=2000, help="problems checked with mpmath")
    ap.add_argument("--numpy-sample", type=int, default=300, help="calls of numpy.roots")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", metavar="PATH", help="also write the rows as JSON")
    ap.add_argument("--plot", metavar="PATH", help="also draw ns per call against error (PNG)")
    args = ap.parse_args()
    if args.plot:  # fail now, not after the minutes of the run
        if importlib.util.find_spec("matplotlib") is None:
            ap.error("--plot needs matplotlib: pip install matplotlib")
        os.makedirs(os.path.dirname(os.path.abspath(args.plot)), exist_ok=True)
    rng = np.random.default_rng(args.seed)
    mpmath.mp.dps = 50

    rows = []
    quad = sphere_quadratics(args.n, rng)
    out3 = np.empty((args.n, 3))
    for name, careful in (("quadratic naive", False), ("quadratic q-form", True)):
        ns = time_batch(_loop_quadratic, quad, out3, careful)
        res = out3[:args.sample].copy()
        rows.append({"method": name, "ns_per_call": ns,
                     **error_stats(quad[:args.sample], res)})

    quart = torus_like_quartics(max(args.n // 10, args.sample), rng)
    quart = np.tile(quart, (int(math.ceil(args.n / quart.shape[0])), 1))[:args.n]
    out5 = np.empty((args.n, 5))
    for name, method in (("quartic Ferrari unpolished", 0), ("quartic Ferrari + polish", 1),
                         ("quartic in-interval pipeline", 2), ("quartic monotone brackets", 3)):
        ns = time_batch(_loop_quartic, quart, out5, method, LO, HI)
        res = out5[:args.sample].copy()
        if method < 2:                     # whole real line: clip like the others
            clipped = []
            for r in res:
                keep = [t for t in r[1:1 + int(r[0])] if LO <= t <= HI]
                clipped.append([len(keep)] + keep + [math.inf] * (4 - len(keep)))
            res = np.array(clipped)
        rows.append({"method": name, "ns_per_call": ns,
                     **error_stats(quart[:args.sample], res, LO, HI)})

    sample = quart[:args.numpy_sample]
    t0 = time.perf_counter()
    res = [numpy_roots(c, LO, HI) for c in sample]
    ns = (time.perf_counter() - t0) / len(sample) * 1e9
    rows.append({"method": "numpy.roots (from Python)", "ns_per_call": ns,
                 **error_stats(sample, res, LO, HI)})

    print(f"{'method':32s} {'ns/call':>10s} {'median':>9s} {'p99.9':>10s} {'max':>10s} "
          f"{'wrong n':>8s}   (errors in u*kappa)")
    for r in rows:
        print(f"{r['method']:32s} {r['ns_per_call']:10.1f} {r['median']:9.3g} {r['p999']:10.3g} "
              f"{r['max']:10.3g} {100 * r['wrong_count']:7.2f}%")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"n": args.n, "sample": args.sample, "seed": args.seed, "rows": rows}, f,
                      indent=2)
    if args.plot:
        plot(args.plot, rows)


def plot(path, rows):
    """Each method a point: ns per call against its 99.9th-percentile error (log-log),
    quadratics as squares, quartics as dots; a wrong root count is in its legend entry."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(9, 4.5), dpi=100, layout="constrained")
    for k, r in enumerate(rows):
        marker = "s" if r["method"].startswith("quadratic") else "o"
        error = max(r["p999"], 1e-3)  # an exact method still gets a point on the log scale
        wrong = f", {100 * r['wrong_count']:.2f}% wrong count" if r["wrong_count"] else ""
        ax.plot(r["ns_per_call"], error, marker, color=f"C{k}", markersize=8,
                label=f"{r['method']}: {r['ns_per_call']:,.0f} ns, {r['p999']:.3g} u·κ{wrong}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("ns per call (numba; numpy.roots from Python)")
    ax.set_ylabel("99.9th percentile error, u·κ")
    ax.set_title("rtpy.roots: what solver accuracy costs", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1))
    fig.savefig(path)
    plt.close(fig)


if __name__ == "__main__":
    main()
