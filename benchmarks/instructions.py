"""Instructions per ray of rtpy's mesh kernels, counted by valgrind's callgrind.

    python benchmarks/instructions.py [--cases ico3-incoherent,ico6-camera-hits] [--json out.json]

On a shared machine the timings of throughput.py move by 20-50% between runs, so a
change worth 5% cannot be timed; the instructions a kernel executes do not move at
all. Each case runs in a process of its own under `valgrind --tool=callgrind`, which
counts only during one call of the kernel (switched on and off by callgrind's client
requests, from a small C helper this script compiles with gcc). numba compiles for a
CPU valgrind can run (`--cpu`, default haswell: valgrind has no AVX-512, and numba
takes the features of valgrind's virtual CPU) into a cache of its own (`--cache-dir`),
so the figures are those of that code, not of the machine's. Printed per ray: instructions, conditional branches, and the branches
that callgrind's simulated predictor mispredicts. That predictor is a simple one (a
table of 2-bit counters), far worse than a real CPU's at branches with patterns: a
guide to whether a change adds or removes unpredictable branches, not the CPU's
figure. Fewer instructions are not always less time (the tenth session's notes in
docs/bvh-measurements.md have examples): time the change too, with throughput.py.

Needs valgrind with its headers (callgrind.h) and gcc. The first run of each case
compiles the kernels under valgrind (a few minutes); later runs load them. With
`--keep DIR` the callgrind files stay in DIR; `--dump-instr` adds every instruction's
count to them (docs/bvh-measurements.md, "Counting instructions with callgrind").
"""
import argparse
import ctypes
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

CASES = {  # name: (mesh, rays, kernel)
    "ico3-incoherent": ("ico3", "incoherent", "intersect_closest_incoherent"),
    "ico6-incoherent": ("ico6", "incoherent", "intersect_closest_incoherent"),
    "ico6-camera": ("ico6", "camera", "intersect_closest_batch"),
    "ico6-camera-hits": ("ico6", "camera-hits", "intersect_closest_batch"),
    "soup-camera": ("soup", "camera", "intersect_closest_image"),
    "soup-incoherent": ("soup", "incoherent", "intersect_closest_sorted"),
}
HELPER = r"""
#include <valgrind/callgrind.h>
void rtpy_count_on(void) { CALLGRIND_ZERO_STATS; CALLGRIND_START_INSTRUMENTATION; }
void rtpy_count_off(void) { CALLGRIND_STOP_INSTRUMENTATION; CALLGRIND_DUMP_STATS; }
"""


def build_helper(folder):
    """The C helper's shared library (callgrind's client requests), built in folder."""
    lib = folder / "rtpy_callgrind.so"
    src = folder / "rtpy_callgrind.c"
    src.write_text(HELPER)
    done = subprocess.run(["gcc", "-O2", "-shared", "-fPIC", "-o", str(lib), str(src)],
                          capture_output=True, text=True)
    if done.returncode:
        sys.exit("instructions.py: cannot build the callgrind helper (needs gcc and "
                 f"valgrind's headers):\n{done.stderr.strip()}")
    return lib


def case_rays(mesh, rays, n_incoherent):
    """The case's mesh (vertices, faces) and rays (origins, directions), as in
    throughput.py; "camera-hits" are the camera rays that hit the icosphere."""
    import throughput as T
    if mesh == "soup":
        v, f = T.triangle_soup(10 ** 6, 0.01)
    else:
        v, f = T.icosphere(int(mesh[3:]))
    lo, hi = v.min(0), v.max(0)
    if rays == "incoherent":
        o, d = T.incoherent_rays(lo, hi, n_incoherent)
    else:
        o, d = T.coherent_rays(lo, hi)
        if rays == "camera-hits":  # |o + t d| = 1 has a root, in a whole number of packets
            b = np.einsum("ij,ij->i", o, d)
            keep = b * b - (np.einsum("ij,ij->i", o, o) - 1.0) > 1e-3
            n = keep.sum() // 4 * 4
            o, d = o[keep][:n], d[keep][:n]
    return v, f, np.ascontiguousarray(o), np.ascontiguousarray(d)


def child(name, n_incoherent, lib):
    """Under valgrind: trace the case's rays once with counting on."""
    import numba
    from rtpy import bvh as B
    numba.set_num_threads(1)
    mesh, rays, kernel = CASES[name]
    v, f, o, d = case_rays(mesh, rays, n_incoherent)
    packed = B.pack_meshes([B.build_mesh_bvh(v, f)])
    t_max = np.full(len(o), np.inf)
    image = kernel == "intersect_closest_image"  # (whose rays are an image 1000 wide)
    fn = getattr(B, kernel)
    fn(o[:64], d[:64], t_max[:64], *packed.arrays, 0, *((8,) if image else ()))  # compile or load
    count = ctypes.CDLL(str(lib))
    count.rtpy_count_on()
    _, tri, boxes, tris = fn(o, d, t_max, *packed.arrays, 0, *((1000,) if image else ()))
    count.rtpy_count_off()
    print(json.dumps({"rays": len(o), "box_tests": float(boxes.mean()),
                      "tri_tests": float(tris.mean()), "hits": float((tri >= 0).mean())}))


def totals(out_file):
    """(instructions, conditional branches, their mispredictions) of a callgrind file,
    by the names its `events:` line gives its `totals:` columns (callgrind leaves out
    trailing zeros, and a .valgrindrc may add events)."""
    events, values = None, None
    for line in Path(out_file).read_text().splitlines():
        if line.startswith("events:"):
            events = line.split()[1:]
        elif line.startswith("totals:"):
            values = [int(x) for x in line.split()[1:]]
    if events is None or values is None:
        raise RuntimeError(f"no events or totals in {out_file}")
    count = dict(zip(events, values + [0] * (len(events) - len(values))))
    return count.get("Ir", 0), count.get("Bc", 0), count.get("Bcm", 0)


def run_case(name, args, lib, folder):
    out = folder / f"callgrind.{name}.out"
    for old in folder.glob(f"callgrind.{name}.out*"):
        old.unlink()
    env = dict(os.environ, NUMBA_CPU_NAME=args.cpu, NUMBA_CACHE_DIR=str(args.cache_dir))
    env.pop("NUMBA_DISABLE_JIT", None)  # (it would count the interpreter)
    cmd = ["valgrind", "--tool=callgrind", "--instr-atstart=no", "--branch-sim=yes",
           f"--dump-instr={'yes' if args.dump_instr else 'no'}",
           f"--callgrind-out-file={out}", sys.executable, __file__, "--child", name,
           "--rays", str(args.rays), "--helper", str(lib)]
    done = subprocess.run(cmd, capture_output=True, text=True, env=env)
    lines = done.stdout.strip().splitlines()
    if done.returncode or not lines:
        sys.exit(f"instructions.py: {name} failed under valgrind:\n{done.stderr[-2000:]}")
    stats = json.loads(lines[-1])
    dump = Path(f"{out}.1")  # the client request's dump: the kernel call alone
    if not dump.exists():
        sys.exit(f"instructions.py: {name}: callgrind wrote no dump {dump}")
    ir, bc, bcm = totals(dump)
    n = stats["rays"]
    return dict(stats, case=name, instructions_per_ray=ir / n, branches_per_ray=bc / n,
                mispredicted_per_ray=bcm / n)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default="ico3-incoherent,ico6-incoherent,ico6-camera-hits",
                    help="comma-separated, of: " + ", ".join(CASES))
    ap.add_argument("--rays", type=int, default=100_000, help="incoherent rays per case")
    ap.add_argument("--cpu", default="haswell", help="the CPU numba compiles for")
    ap.add_argument("--cache-dir", type=Path,
                    default=Path(tempfile.gettempdir()) / "rtpy-instructions-cache")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--keep", type=Path, help="a folder to keep the callgrind files in")
    ap.add_argument("--dump-instr", action="store_true",
                    help="count every instruction (callgrind --dump-instr=yes)")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--helper", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        return child(args.child, args.rays, args.helper)
    names = args.cases.split(",")
    unknown = [c for c in names if c not in CASES]
    if unknown:
        ap.error(f"unknown case(s) {', '.join(unknown)}; known: {', '.join(CASES)}")
    if args.keep:
        args.keep.mkdir(parents=True, exist_ok=True)
    folder = args.keep or Path(tempfile.mkdtemp(prefix="rtpy-callgrind-"))
    lib = build_helper(folder)
    rows = []
    print(f"{'case':18} {'rays':>8} {'instr/ray':>10} {'branch/ray':>10} "
          f"{'mispred/ray':>11} {'boxes':>7} {'tris':>6}")
    for name in names:
        r = run_case(name, args, lib, folder)
        rows.append(r)
        print(f"{name:18} {r['rays']:8d} {r['instructions_per_ray']:10.1f} "
              f"{r['branches_per_ray']:10.2f} {r['mispredicted_per_ray']:11.2f} "
              f"{r['box_tests']:7.2f} {r['tri_tests']:6.2f}", flush=True)
    if args.json:
        args.json.write_text(json.dumps({"cpu": args.cpu, "cases": rows}, indent=1))
    if args.keep:
        print(f"callgrind files in {folder}")
    else:
        shutil.rmtree(folder)


if __name__ == "__main__":
    main()
