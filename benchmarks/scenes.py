"""Wall time and statistics of whole renders: the corpus scenes and rtpy's own.

    python benchmarks/scenes.py [--size 512x512] [--runs 3] [--json out.json]
    python benchmarks/scenes.py --transport      # -d and -s sweeps of scenes/

For each scene: wall time of `rtpy render` as a user runs it (a new process,
numba cache warm: start-up, Lua, JIT cache loading, tracing and PNG writing
included; median and minimum of --runs: the machine is shared, and the minimum is
what the code can do when nothing else runs), the in-process render time, rays per second and
seconds per stage, with and without -n. `--cold` adds one run with an empty
numba cache (compile time included). A benchmark, never a test.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT.parent / "shared" / "corpus" / "a4"
CORPUS_SCENES = [CORPUS / "mismayil__cs488" / f"{n}.lua" for n in
                 ("simple", "nonhier", "hier", "instance", "simple-cows", "macho-cows", "nonhier2")]
CORPUS_SCENES += [CORPUS / "kkevinchou__CS488-A4" / f"{n}.lua" for n in
                  ("simple", "nonhier", "hier", "instance", "simple-cows", "macho-cows")]
TRANSPORT = {"mirrors": [["-d", d] for d in ("0", "1", "3", "10")],
             "glass": [["-d", d] for d in ("0", "1", "3", "10")],
             "room": [["-s", s] for s in ("1", "4", "10")]}


# A user's Python caches the bytecode of rtpy's modules after the first run. A shell
# with PYTHONDONTWRITEBYTECODE set (this sandbox has it) recompiles every module of
# rtpy on every start instead: 0.06-0.09 s more per render, measured. The renders
# timed here run with Python's default.
USER_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def wall_time(scene: Path, args: list[str], env=None) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "rtpy", "render", str(scene), "-q", "-f",
                        "-o", str(Path(tmp) / "out.png"), *args], check=True,
                       env=USER_ENV if env is None else env)
        return time.perf_counter() - start


def in_process(scene: Path, size, **options) -> dict:
    from rtpy.lua.runtime import load_scene
    from rtpy.render.loop import render
    from rtpy.render.options import RenderOptions
    job = load_scene(scene, echo=lambda *a: None)[0]
    _, stats = render(job, RenderOptions(size=size, **options))
    return {"render_s": stats.render_seconds, "rays": stats.total_rays,
            "primary": stats.primary_rays, "shadow": stats.shadow_rays,
            "reflected": stats.reflected_rays, "refracted": stats.refracted_rays,
            "mrays_per_s": stats.total_rays / stats.render_seconds / 1e6,
            "prim_tests_per_ray": stats.primitive_tests / max(stats.total_rays, 1),
            "box_tests_per_ray": stats.box_tests / max(stats.total_rays, 1),
            "stages": {k: round(v, 4) for k, v in stats.stage_seconds.items()}}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", default="512x512")
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--cold", action="store_true", help="also time one run with an empty numba cache")
    p.add_argument("--brute", action="store_true", help="also render with -n")
    p.add_argument("--transport", action="store_true", help="the -d / -s sweeps of scenes/")
    p.add_argument("--json", type=Path)
    a = p.parse_args()
    from rtpy.cli import keep_freed_memory
    keep_freed_memory()  # the in-process renders as the console script runs them
    size = tuple(int(x) for x in a.size.split("x"))
    rows = []
    if a.transport:
        for name, variants in TRANSPORT.items():
            scene = ROOT / "scenes" / f"{name}.lua"
            for args in variants:
                opts = {"depth": int(args[1])} if args[0] == "-d" else {"shadow_grid": int(args[1])}
                walls = [wall_time(scene, ["--size", a.size, *args]) for _ in range(a.runs)]
                row = {"scene": name, "args": " ".join(args), "wall_s": statistics.median(walls),
                       **in_process(scene, size, **opts)}
                rows.append(row)
                print(f"{name:10} {row['args']:6} wall {row['wall_s']:6.3f} s  render {row['render_s']:6.3f} s"
                      f"  primary {row['primary']:>9,} shadow {row['shadow']:>10,} reflected {row['reflected']:>9,}"
                      f" refracted {row['refracted']:>9,}", flush=True)
    else:
        if a.cold:
            with tempfile.TemporaryDirectory() as cache:
                env = dict(USER_ENV, NUMBA_CACHE_DIR=cache)
                cold = wall_time(CORPUS_SCENES[0], ["--size", "1x1"], env)
            print(f"cold start (empty numba cache, 1x1 render): {cold:.2f} s")
        wall_time(CORPUS_SCENES[0], ["--size", "1x1"])  # numba's and Python's caches filled
        warm = statistics.median(wall_time(CORPUS_SCENES[0], ["--size", "1x1"]) for _ in range(a.runs))
        print(f"warm start (1x1 render): {warm:.3f} s")
        print(f"{'scene':38} {'wall s':>7} {'min s':>6} {'render s':>8} {'Mrays/s':>8} {'prims/ray':>9} {'boxes/ray':>9}"
              + ("  -n: render s, prims/ray" if a.brute else ""))
        for scene in CORPUS_SCENES + [ROOT / "scenes" / "demo.lua", ROOT / "scenes" / "csg.lua",
                                      ROOT / "scenes" / "textures.lua"]:
            if not scene.is_file():
                continue
            walls = [wall_time(scene, ["--size", a.size]) for _ in range(a.runs)]
            row = {"scene": f"{scene.parent.name}/{scene.name}", "wall_s": statistics.median(walls),
                   "wall_min_s": min(walls), **in_process(scene, size)}
            if a.brute:
                row["brute"] = in_process(scene, size, use_bounds=False)
            rows.append(row)
            extra = (f"  {row['brute']['render_s']:8.3f} {row['brute']['prim_tests_per_ray']:9.1f}"
                     if a.brute else "")
            print(f"{row['scene']:38} {row['wall_s']:7.3f} {row['wall_min_s']:6.3f} {row['render_s']:8.3f} {row['mrays_per_s']:8.2f}"
                  f" {row['prim_tests_per_ray']:9.2f} {row['box_tests_per_ray']:9.2f}{extra}", flush=True)
        rows.append({"warm_start_s": warm})
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
