"""Closest-hit throughput of rtpy's mesh BVH against embreex and Mitsuba 3 (issue 3).

    python benchmarks/throughput.py [--json out.json] [--threads 1,2] [--rays 1000000]

Scenes: (a) an icosphere of 81,920 triangles, (b) a soup of 10^6 small random triangles
in the unit cube. Rays: coherent (1000 x 1000 pinhole camera) and incoherent (origin on
a sphere around the bounds, aimed at a random point inside them). Every figure is the
median of 3 timed runs after a warm-up; Mrays/s = rays / seconds. Also: build time and
bytes per triangle for soups and UV spheres of 10^3..10^6 triangles, and time per ray
across sizes (embreex's beside it, each size in a process of its own).
rtpy's incoherent figures come from `intersect_closest_sorted`, which sorts the rays by
entry point first when the mesh takes at least bvh.SORT_MIN_BYTES (sorting time
included). Its coherent figures come from `intersect_closest_image`, told that the rays
are a 1000-pixel-wide image in scanline order (as all three tracers get them); at a mesh
that big it traces them in bvh.image_order as ray streams of 8×8 pixels (the ordering
included). Each figure of `intersect_closest_batch` on the rays as given is
reported beside it ("given"). Under both policies the icosphere (7 MB) keeps the order
given; its coherent columns time the same code (camera rays of shared origin go as
packets of 4 in any order), its incoherent ones do not: `intersect_closest_sorted` traces
through `intersect_closest_incoherent`, which skips the test for packets.
A peer that cannot be imported is reported as unavailable; rtpy's figures still run.
Each tracer is timed on each scene in a fresh process of its own, one at a time, because a
peer's worker threads measurably slowed another tracer's figures in one process (embreex's
cut rtpy's 1-thread figure from 13.6 to 10.6 Mrays/s); all processes trace the same rays.
On this VM about one process in six runs ~30% slow throughout, whichever tracer it holds
(rtpy: 8.3-9.4 against 12.3-12.8 Mrays/s in 24 processes of identical code), so each
tracer gets --processes rounds (default 2, taken in turn with the others) and each figure
is the better of its medians.
"""
import argparse
import json
import multiprocessing
import os
import platform
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numba
import numpy as np

from rtpy import bvh as B


# ---------------------------------------------------------------- scenes

def icosphere(level):
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
         (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    v = [np.array(p, float) / np.linalg.norm(p) for p in v]
    for _ in range(level):
        mid = {}
        nf = []

        def m(a, b):
            k = (min(a, b), max(a, b))
            if k not in mid:
                p = v[a] + v[b]
                v.append(p / np.linalg.norm(p))
                mid[k] = len(v) - 1
            return mid[k]
        for a, b, c in f:
            ab, bc, ca = m(a, b), m(b, c), m(c, a)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = nf
    return np.array(v), np.array(f, np.int32)


def triangle_soup(n, size, seed=1):
    rng = np.random.default_rng(seed)
    c = rng.random((n, 1, 3))
    v = (c + size * (rng.random((n, 3, 3)) - 0.5)).reshape(-1, 3)
    return v, np.arange(3 * n, dtype=np.int32).reshape(-1, 3)


def uv_sphere(n_triangles):
    """A unit UV sphere of about n_triangles triangles (vectorised, for the size sweep)."""
    rows = max(2, int(round((n_triangles / 4) ** 0.5)))
    cols = 2 * rows
    th = np.linspace(0, np.pi, rows + 1)
    ph = np.linspace(0, 2 * np.pi, cols + 1)[:-1]
    T, P = np.meshgrid(th, ph, indexing="ij")
    v = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    a = i * cols + j
    b = i * cols + (j + 1) % cols
    c = (i + 1) * cols + (j + 1) % cols
    d = (i + 1) * cols + j
    f = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return v, f.astype(np.int32)


def coherent_rays(lo, hi, res=1000, fov_deg=40.0):
    """A pinhole camera on +z looking at the centre of the bounds, res x res pixels."""
    centre = 0.5 * (lo + hi)
    radius = 0.5 * np.linalg.norm(hi - lo)
    dist = radius / np.tan(np.radians(fov_deg) / 2) * 1.05
    eye = centre + np.array([0.3, 0.4, 1.0]) / np.linalg.norm([0.3, 0.4, 1.0]) * dist
    w = centre - eye
    w /= np.linalg.norm(w)
    u = np.cross(w, [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    vv = np.cross(u, w)
    s = np.tan(np.radians(fov_deg) / 2)
    px = (np.arange(res) + 0.5) / res * 2 - 1
    X, Y = np.meshgrid(px * s, -px * s)
    d = w[None, :] + X.reshape(-1, 1) * u[None, :] + Y.reshape(-1, 1) * vv[None, :]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = np.broadcast_to(eye, d.shape).copy()
    return o, d


def incoherent_rays(lo, hi, n, seed=2):
    rng = np.random.default_rng(seed)
    centre = 0.5 * (lo + hi)
    radius = np.linalg.norm(hi - lo)
    s = rng.normal(size=(n, 3))
    o = centre + radius * s / np.linalg.norm(s, axis=1, keepdims=True)
    target = lo + rng.random((n, 3)) * (hi - lo)
    d = target - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return o, d


# ---------------------------------------------------------------- tracers

def median_time(fn, repeats):
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


class Rtpy:
    name = "rtpy"

    def __init__(self, v, f):
        B.build_mesh_bvh(v, f[:10])  # warm the JIT so build_s is the build alone
        t0 = time.perf_counter()
        self.mesh = B.build_mesh_bvh(v, f)
        self.build_s = time.perf_counter() - t0
        self.packed = B.pack_meshes([self.mesh])

    def prepare(self, o, d):
        return (np.ascontiguousarray(o), np.ascontiguousarray(d), np.full(len(o), np.inf))

    def run(self, rays, threads, order=None):
        """order "sort": incoherent rays through the sorting policy; "image": camera rays
        through the image-order policy (each one's time included); None: as given."""
        numba.set_num_threads(threads)
        o, d, tm = rays
        if order == "sort":
            t, tri, nb, nt = B.intersect_closest_sorted(o, d, tm, *self.packed.arrays, 0)
        elif order == "image":
            width = int(round(len(o) ** 0.5))
            t, tri, nb, nt = B.intersect_closest_image(o, d, tm, *self.packed.arrays, 0, width)
        else:
            t, tri, nb, nt = B.intersect_closest_batch(o, d, tm, *self.packed.arrays, 0)
        return tri >= 0


class Embree:
    name = "embreex"

    def __init__(self, v, f):
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh
        t0 = time.perf_counter()
        self.scene = rtcore_scene.EmbreeScene()
        self.mesh = TriangleMesh(self.scene, v.astype(np.float32), f.astype(np.int32))
        self.scene.run(np.zeros((1, 3), np.float32), np.ones((1, 3), np.float32))  # commit
        self.build_s = time.perf_counter() - t0

    def prepare(self, o, d):
        return (np.ascontiguousarray(o, np.float32), np.ascontiguousarray(d, np.float32))

    def run(self, rays, threads):
        o, d = rays
        if threads == 1:
            return self.scene.run(o, d) >= 0
        parts = np.array_split(np.arange(len(o)), threads)
        with ThreadPoolExecutor(threads) as ex:
            res = list(ex.map(lambda p: self.scene.run(o[p], d[p]), parts))
        return np.concatenate(res) >= 0


class Mitsuba:
    name = "mitsuba"

    def __init__(self, v, f):
        import drjit as dr
        import mitsuba as mi
        mi.set_variant("llvm_ad_rgb")
        self.mi, self.dr = mi, dr
        t0 = time.perf_counter()
        mesh = mi.Mesh("mesh", len(v), len(f))
        params = mi.traverse(mesh)
        params["vertex_positions"] = mi.Float(v.astype(np.float32).ravel())
        params["faces"] = mi.UInt(f.astype(np.uint32).ravel())
        params.update()
        self.scene = mi.load_dict({"type": "scene", "mesh": mesh})
        self.build_s = time.perf_counter() - t0

    def prepare(self, o, d):
        mi = self.mi
        ray = mi.Ray3f(o=mi.Point3f(np.ascontiguousarray(o.T, np.float32)),
                       d=mi.Vector3f(np.ascontiguousarray(d.T, np.float32)))
        self.dr.eval(ray)
        return ray

    def run(self, ray, threads):
        dr = self.dr
        dr.set_thread_count(threads)
        pi = self.scene.ray_intersect_preliminary(ray)
        dr.eval(pi.t)
        dr.sync_thread()
        return np.isfinite(np.array(pi.t))


TRACERS = {cls.name: cls for cls in (Rtpy, Embree, Mitsuba)}
SCENES = {
    "icosphere": lambda: icosphere(6),
    "soup": lambda: triangle_soup(10 ** 6, 0.01),
}


# ---------------------------------------------------------------- main

RTPY_ORDER = {"coherent": "image", "incoherent": "sort"}  # the order policy rtpy is timed with


def measure(tracer, sname, n_rays, threads, repeats):
    """Build scene `sname` and `tracer`, time both ray sets at every thread count.

    Runs in a process of its own; returns the figures and the hit masks."""
    v, f = SCENES[sname]()
    tr = TRACERS[tracer](v, f)
    lo, hi = v.min(0), v.max(0)
    ray_sets = {
        "coherent": coherent_rays(lo, hi, res=int(round(n_rays ** 0.5))),
        "incoherent": incoherent_rays(lo, hi, n_rays),
    }
    out = {"triangles": len(f), "build_s": tr.build_s, "rays": {}}
    for rname, (o, d) in ray_sets.items():
        prepared = tr.prepare(o, d)
        fig = {}
        for th in threads:
            if tracer == "rtpy":
                sec = median_time(lambda: tr.run(prepared, th, RTPY_ORDER[rname]), repeats)
                fig[f"rtpy_{th}t_mrays"] = len(o) / sec / 1e6
                sec = median_time(lambda: tr.run(prepared, th), repeats)
                fig[f"rtpy_as_given_{th}t_mrays"] = len(o) / sec / 1e6
                continue
            sec = median_time(lambda: tr.run(prepared, th), repeats)
            fig[f"{tracer}_{th}t_mrays"] = len(o) / sec / 1e6
        run = (lambda th: tr.run(prepared, th, RTPY_ORDER[rname])) if tracer == "rtpy" else (
            lambda th: tr.run(prepared, th))
        out["rays"][rname] = {"n_rays": len(o), "figures": fig, "hits": run(threads[0])}
    return out


def in_own_process(*job, fn=measure):
    """fn(*job) in a fresh spawned process; the caller waits, so none overlap."""
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=1, mp_context=ctx) as ex:
        return ex.submit(fn, *job).result()


def better_of(a, b):
    """Two processes' results for one tracer and scene: the faster figure of each (and
    the shorter build); the hit masks of the first."""
    out = dict(a, build_s=min(a["build_s"], b["build_s"]), rays={})
    for rname, ra in a["rays"].items():
        figs = {k: max(v, b["rays"][rname]["figures"][k]) for k, v in ra["figures"].items()}
        out["rays"][rname] = dict(ra, figures=figs)
    return out


def throughput(args, notes):
    results = []
    for sname in SCENES:
        got, broken = {}, set()
        for _ in range(args.processes):  # rounds over the tracers, so each sees the machine's moods
            for name in TRACERS:
                if name not in args.peers or name in broken:
                    continue
                try:
                    res = in_own_process(name, sname, args.rays, args.threads, args.repeats)
                except Exception as e:  # a missing or broken peer is reported, not fatal
                    notes.append(f"{name} unavailable: {type(e).__name__}: {e}")
                    broken.add(name)
                    got.pop(name, None)
                    continue
                got[name] = better_of(got[name], res) if name in got else res
        if not got:
            continue
        any_res = next(iter(got.values()))
        for rname in ("coherent", "incoherent"):
            row = {"scene": sname, "triangles": any_res["triangles"], "rays": rname,
                   "n_rays": any_res["rays"][rname]["n_rays"]}
            hits = {}
            for name, res in got.items():
                row[f"{name}_build_s"] = res["build_s"]
                row.update(res["rays"][rname]["figures"])
                hits[name] = res["rays"][rname]["hits"]
            for peer in ("embreex", "mitsuba"):
                if peer in hits and "rtpy" in hits:
                    row[f"agree_{peer}"] = float(np.mean(hits[peer] == hits["rtpy"]))
                    for th in args.threads:
                        row[f"ratio_{peer}_{th}t"] = (row[f"rtpy_{th}t_mrays"]
                                                      / row[f"{peer}_{th}t_mrays"])
            if "rtpy" in hits:
                row["hit_fraction"] = float(hits["rtpy"].mean())
            results.append(row)
            print_row(row, args.threads)
    return results


def print_row(row, threads):
    s = f"{row['scene']:>9} {row['rays']:>10}"
    for name in ("rtpy", "embreex", "mitsuba"):
        for th in threads:
            k = f"{name}_{th}t_mrays"
            s += f" {row[k]:8.2f}" if k in row else "      --"
    for th in threads:
        k = f"rtpy_as_given_{th}t_mrays"
        s += f" {row[k]:8.2f}" if k in row else "      --"
    for peer in ("embreex", "mitsuba"):
        k = f"ratio_{peer}_{threads[0]}t"
        s += f" {row[k]:6.2f}" if k in row else "     --"
    for peer in ("embreex", "mitsuba"):
        k = f"agree_{peer}"
        s += f" {100 * row[k]:8.4f}%" if k in row else "        --"
    print(s, flush=True)


SCALING_SIZES = (10 ** 3, 10 ** 4, 10 ** 5, 10 ** 6)
SCALING_RAYS = 200_000


def scaling_mesh(kind, n):
    if kind == "soup":
        return triangle_soup(n, 0.01 * (10 ** 6 / n) ** 0.5)  # n size^2 fixed
    return uv_sphere(n)


def embree_ns_per_ray(kind, n, repeats):
    """embreex at 1 thread on a scaling case (run in a process of its own)."""
    v, f = scaling_mesh(kind, n)
    tr = Embree(v, f)
    lo, hi = v.min(0), v.max(0)
    rays = tr.prepare(*incoherent_rays(lo, hi, SCALING_RAYS))
    return median_time(lambda: tr.run(rays, 1), repeats) / SCALING_RAYS * 1e9


def scaling(args, notes):
    """Time per ray from 1e3 to 1e6 triangles, with embreex's beside it for scale."""
    rows = []
    n_rays = SCALING_RAYS
    with_embree = "embreex" in args.peers
    cases = [(kind, n, scaling_mesh(kind, n)) for kind in ("soup", "uv-sphere")
             for n in SCALING_SIZES]
    for kind, n, (v, f) in cases:
        B.build_mesh_bvh(v, f[:10])  # warm the JIT so the timing is the build alone
        t0 = time.perf_counter()
        m = B.build_mesh_bvh(v, f)
        build = time.perf_counter() - t0
        p = B.pack_meshes([m])
        lo, hi = v.min(0), v.max(0)
        o, d = incoherent_rays(lo, hi, n_rays)
        tm = np.full(n_rays, np.inf)
        numba.set_num_threads(1)
        sec = median_time(lambda: B.intersect_closest_sorted(o, d, tm, *p.arrays, 0), args.repeats)
        sec_plain = median_time(lambda: B.intersect_closest_batch(o, d, tm, *p.arrays, 0),
                                args.repeats)
        _, tri, nb, nt = B.intersect_closest_batch(o, d, tm, *p.arrays, 0)
        row = {"scene": kind, "triangles": n, "build_s": build, "bytes_per_triangle": m.nbytes / n,
               "ns_per_ray": sec / n_rays * 1e9, "ns_per_ray_unsorted": sec_plain / n_rays * 1e9,
               "box_tests_per_ray": float(nb.mean()),
               "tri_tests_per_ray": float(nt.mean()), "hit_fraction": float((tri >= 0).mean()),
               "nodes": int(len(m.bvh.child)), "depth": m.bvh.depth}
        if with_embree:
            try:
                row["embreex_ns_per_ray"] = in_own_process(kind, n, args.repeats,
                                                           fn=embree_ns_per_ray)
            except Exception as e:  # reported, not fatal, as in the throughput table
                notes.append(f"embreex unavailable for scaling: {type(e).__name__}: {e}")
                with_embree = False
        rows.append(row)
        embree = f"  embreex {row['embreex_ns_per_ray']:7.1f}" if "embreex_ns_per_ray" in row else ""
        print(f"{kind:>9} {n:>9} {build:8.3f} s {row['bytes_per_triangle']:7.1f} B/tri "
              f"{row['ns_per_ray']:8.1f} ns/ray (unsorted {row['ns_per_ray_unsorted']:7.1f}{embree})"
              f"  boxes {row['box_tests_per_ray']:6.1f}"
              f"  tris {row['tri_tests_per_ray']:5.1f}  hits {row['hit_fraction']:.3f}", flush=True)
    growth = {}
    for kind in ("soup", "uv-sphere"):
        r = [x for x in rows if x["scene"] == kind]
        growth[kind] = {"sorted": r[-1]["ns_per_ray"] / r[0]["ns_per_ray"],
                        "unsorted": r[-1]["ns_per_ray_unsorted"] / r[0]["ns_per_ray_unsorted"]}
        if all("embreex_ns_per_ray" in x for x in r):
            growth[kind]["embreex"] = r[-1]["embreex_ns_per_ray"] / r[0]["embreex_ns_per_ray"]
    return rows, growth


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", metavar="PATH", help="write every figure here")
    ap.add_argument("--threads", default="1,2", help="comma-separated thread counts")
    ap.add_argument("--rays", type=int, default=10 ** 6)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--processes", type=int, default=2,
                    help="fresh processes per tracer and scene; the better median counts")
    ap.add_argument("--peers", default="rtpy,embreex,mitsuba")
    ap.add_argument("--no-scaling", action="store_true", help="skip the 1e3..1e6 sweep")
    ap.add_argument("--no-throughput", action="store_true")
    args = ap.parse_args(argv)
    args.threads = [int(x) for x in args.threads.split(",")]
    args.peers = args.peers.split(",")
    if "DRJIT_LIBLLVM_PATH" not in os.environ:
        for cand in ("/usr/lib/x86_64-linux-gnu/libLLVM-19.so", "/usr/lib/llvm-19/lib/libLLVM.so"):
            if os.path.exists(cand):
                os.environ["DRJIT_LIBLLVM_PATH"] = cand
                break
    notes = []
    out = {"machine": platform.processor() or platform.machine(), "python": sys.version.split()[0],
           "numba": numba.__version__, "threads": args.threads, "repeats": args.repeats,
           "processes": args.processes,
           "width": B.WIDTH, "max_leaf": B.MAX_LEAF}
    if not args.no_throughput:
        hdr = f"{'scene':>9} {'rays':>10}" + "".join(
            f" {n[:5] + '/' + str(t):>8}" for n in ("rtpy", "embreex", "mitsuba") for t in args.threads)
        print("Mrays/s closest hit; ratios rtpy/peer at", args.threads[0], "thread(s); hit/miss agreement")
        hdr += "".join(f" {'given/' + str(t):>8}" for t in args.threads)
        print(hdr + " r/embr r/mits  agree_em  agree_mi")
        out["throughput"] = throughput(args, notes)
        for row in out["throughput"]:
            for peer in ("embreex", "mitsuba"):
                if row.get(f"agree_{peer}", 1.0) < 0.9999:
                    notes.append(f"hit/miss agreement with {peer} below 99.99% on "
                                 f"{row['scene']} {row['rays']}: {row[f'agree_{peer}']:.6f}")
    if not args.no_scaling:
        print("\nscaling: soups (n * size^2 fixed) and UV spheres of n triangles, "
              "2e5 incoherent rays (sorted when >= SORT_MIN_BYTES), 1 thread")
        out["scaling"], out["time_per_ray_growth_1e3_to_1e6"] = scaling(args, notes)
        for kind, g in out["time_per_ray_growth_1e3_to_1e6"].items():
            embree = f", embreex {g['embreex']:.2f}x" if "embreex" in g else ""
            print(f"time per ray 1e6 / 1e3, {kind}: {g['sorted']:.2f}x sorted, "
                  f"{g['unsorted']:.2f}x unsorted{embree}")
    out["notes"] = notes
    for n in notes:
        print("note:", n)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
