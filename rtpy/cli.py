"""The command line: `rtpy render SCENE.lua [options]` (SPEC.md "Command line")."""
import argparse
import ctypes
import os
import sys
import time
from pathlib import Path

from .render.options import MAX_SEED
from .scene.transforms import MODERN_ERA, OLD_ERA
from .sweep import KNOBS


def _whole(text: str) -> int:
    """int(text) for ASCII digits only (int() reads '٢' and '1_6' too): ValueError."""
    if not text.isascii() or "_" in text:
        raise ValueError(text)
    return int(text)


def _ranged(lo: int, hi: int):
    def parse(text: str) -> int:
        try:
            value = _whole(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number from {lo} to {hi}, got {text!r}")
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be from {lo} to {hi}, got {value}")
        return value
    return parse


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (_whole(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 512x512, got {text!r}")
    if not (1 <= w <= 16384 and 1 <= h <= 16384):
        raise argparse.ArgumentTypeError(f"width and height must be from 1 to 16384, got {text!r}")
    return w, h


class _Parser(argparse.ArgumentParser):
    """A usage error is one line (SPEC.md: exit 2, one clear line), not the usage block."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _scene_options(p: argparse.ArgumentParser) -> None:
    """The flags `render` and `sweep` share: the scene, what is simulated, and how."""
    p.add_argument("scene", help="the scene's Lua file")
    p.add_argument("-a", type=_ranged(0, 3), default=0, metavar="N",
                   help="anti-aliasing level 0-3: a 2^N x 2^N jittered grid per pixel (default 0)")
    p.add_argument("-d", type=_ranged(0, 10), default=0, metavar="N",
                   help="maximum recursion depth of reflected/refracted rays, 0-10 (default 0)")
    p.add_argument("-n", action="store_true",
                   help="no bounding volumes: test every primitive (slow; for testing)")
    p.add_argument("-s", type=_ranged(0, 10), default=1, metavar="N",
                   help="N x N shadow rays to each area light, 0-10 (default 1)")
    p.add_argument("-p", action="store_true", help="interpolate vertex normals (smooth meshes)")
    p.add_argument("--size", type=_size, metavar="WxH",
                   help="override the scene's image size (previews, benchmarks)")
    p.add_argument("--threads", type=_ranged(1, 1024), metavar="N",
                   help="number of threads (default: all cores)")
    p.add_argument("--seed", type=_ranged(0, MAX_SEED), default=0, metavar="N",
                   help="jitter seed: another seed gives another, equally repeatable pattern "
                        "of anti-aliasing and soft-shadow samples (default 0)")
    p.add_argument("--era", choices=[OLD_ERA, MODERN_ERA],
                   help="transform order: 2005 composes on the right, 2015 on the left "
                        "(default: detected from the script)")
    p.add_argument("--debug", action="store_true", help="show a traceback on errors")


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog="rtpy", description="A teaching ray tracer for CS488 Lua scenes.")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("render", help="render every gr.render call of a scene",
                       description="Render every gr.render call a Lua scene makes.")
    _scene_options(r)
    r.add_argument("-f", action="store_true", help="do not write the partial image every 5%%")
    r.add_argument("-o", "--output", metavar="PATH",
                   help="write the image here instead of the file the scene names")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress or statistics")
    w = sub.add_parser("sweep", help="what accuracy costs: error and seconds, level by level",
                       description="Render a scene's first gr.render call at each level of "
                                   "-a, -d and -s (those the scene calls for; the other flags "
                                   "fixed) and compare each picture with a reference render: "
                                   "a table of seconds, rays and error, and a plot.")
    _scene_options(w)
    w.add_argument("-k", "--knob", action="append", choices=sorted(KNOBS),
                   help="sweep only this knob (repeatable; default: every knob the scene "
                        "calls for)")
    w.add_argument("--runs", type=_ranged(1, 100), default=1, metavar="N",
                   help="time each level N times and keep the fastest (default 1)")
    w.add_argument("--plot", metavar="PATH", help="write the error-against-seconds plot here (PNG)")
    w.add_argument("--json", metavar="PATH", help="write every figure here")
    w.add_argument("--images", metavar="FOLDER",
                   help="write each level's picture here, as SCENE-a0.png, SCENE-a1.png, ...")
    w.add_argument("-q", "--quiet", action="store_true",
                   help="print the tables only (no notes, nothing the scene prints)")
    return p


def run() -> None:
    """The console script: main(), then leave without interpreter teardown.

    Everything is written by then (the PNG atomically, the report flushed);
    tearing down numba and LLVM would add ~0.1 s to every render's wall time."""
    keep_freed_memory()
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


# glibc's mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3


def keep_freed_memory() -> None:
    """Let glibc's malloc keep the buffers one band of the image frees for the next band.

    By default it hands a big freed buffer, or the free top of its heap, back to the
    system, so every band's rays, hits and surface frames came back as new pages that the
    kernel had to fault in and zero: 140 000-155 000 page faults, 0.4-0.65 s of system
    time, in a 512² render of macho-cows at -a 2 (docs/rendering.md, "The loop"). Buffers
    up to 32 MB (glibc's largest threshold) now come from the heap, and freed memory stays
    there for the rest of the process. Other than on Linux with glibc (macOS, musl,
    Windows) this does nothing."""
    if not sys.platform.startswith("linux"):
        return  # (on Windows, ctypes.CDLL(None) raises TypeError)
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):  # not glibc
        return
    # the trim threshold alone, where the first is refused, would fault more, not less
    if mallopt(_M_MMAP_THRESHOLD, 32 * 2 ** 20) == 1:
        mallopt(_M_TRIM_THRESHOLD, 2 ** 31 - 1)


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return _sweep(args) if args.command == "sweep" else _render(args)
    except KeyboardInterrupt:
        print("rtpy: interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # one readable line, unless --debug
        if args.debug:
            raise
        from .lua.runtime import SceneError
        from .render.film import ImageNameError
        message = (str(e) if isinstance(e, (SceneError, OSError, ImageNameError)) else
                   f"{type(e).__name__}: {e}" if str(e) else type(e).__name__)
        print(f"rtpy: error: {message}", file=sys.stderr)
        return 1


# told once, as numba starts compiling: a first render waits for it without progress
COMPILING = ("Compiling the kernels for this machine: a minute or two, once (numba caches "
             "them for later renders)")


def _render(args) -> int:
    started = time.perf_counter()
    from .lua.era import describe
    from .lua.runtime import load_scene, stop_if_ctrl_c_is_stuck
    echo = (lambda *a: None) if args.quiet else print
    with stop_if_ctrl_c_is_stuck():
        jobs = load_scene(args.scene, era=args.era, echo=echo)
    from . import jit  # numba, after the scene loaded: a broken scene fails fast

    from .render.film import check_writable
    from .render.loop import output_path, render
    from .render.options import RenderOptions
    from .render.progress import Progress
    if args.threads:
        jit.set_threads(args.threads)
    options = RenderOptions(antialias=args.a, depth=args.d, shadow_grid=args.s,
                            partial_writes=not args.f, use_bounds=not args.n, smooth=args.p,
                            size=args.size, output=args.output, quiet=args.quiet,
                            seed=args.seed)
    paths = [output_path(job, options, index) for index, job in enumerate(jobs)]
    for path in paths:  # (before any render: a path that cannot be written fails now)
        check_writable(path)
    for job, path in zip(jobs, paths):
        width, height = options.size or (job.width, job.height)
        echo(f"Rendering {job.scene_file} -> {path} ({width}x{height})")
        echo(f"Transform order: {describe(job.era)}: {job.era_reason}")
        progress = Progress(path.name, quiet=args.quiet)
        try:
            with jit.noticing_compiles(lambda: progress.note(COMPILING)):
                _, stats = render(job, options, path, progress)
        finally:
            progress.close()
        echo(stats.report())
    echo(f"Wall time: {time.perf_counter() - started:.3f} s")
    return 0


def _missing(module: str, package: str) -> str | None:
    """Why `rtpy sweep` cannot run without `module`, or None when it imports."""
    import importlib.util
    if importlib.util.find_spec(module) is None:
        return (f"rtpy sweep needs {package}, which is not installed: pip install {package} "
                "(or, in rtpy's checkout: pip install -e '.[sweep]')")
    return None


class _NothingToSweep(Exception):
    """Every knob asked for changes nothing in the scene (a usage error: exit 2)."""


def _writable(path: str | None, what: str, folder: bool = False) -> None:
    """Fail now if `path` cannot be written (a file: `film.check_writable`), or make it
    (a folder), so that the failure comes before the renders, not after them (OSError)."""
    if path is None:
        return
    if not folder:
        from .render.film import check_writable
        check_writable(path, what)
        return
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise NotADirectoryError(f"{path}: is a file, not a folder to write the pictures in")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OSError(f"cannot make the folder {path}: {e.strerror or e}") from None


def _sweep(args) -> int:
    """`rtpy sweep`: rtpy/sweep.py's sweeps of the scene's first gr.render call."""
    for module, package in [("flip_evaluator", "flip-evaluator")] + (
            [("matplotlib", "matplotlib")] if args.plot else []):
        why = _missing(module, package)  # checked before renders that may take minutes
        if why:
            print(f"rtpy: error: {why}", file=sys.stderr)
            return 1
    try:
        return _run_sweeps(args)
    except _NothingToSweep as e:
        print(f"rtpy: error: {e}", file=sys.stderr)
        return 2


def _run_sweeps(args) -> int:
    from .compile.world import build_world
    from .lua.era import describe
    from .lua.runtime import load_scene, stop_if_ctrl_c_is_stuck
    from .render.film import write_png
    from .render.options import RenderOptions
    from .sweep import format_step, HEADER, knobs_called_for, plot, sweep_levels, \
        why_not_called_for, write_json
    note = (lambda *a: None) if args.quiet else print
    with stop_if_ctrl_c_is_stuck():
        jobs = load_scene(args.scene, era=args.era, echo=note)  # (a scene with none is an error)
    job = jobs[0]
    called = knobs_called_for(build_world(job).features)
    knobs = []
    for flag in dict.fromkeys(args.knob or [k.flag for k in called]):
        if KNOBS[flag] in called:
            knobs.append(KNOBS[flag])
        else:
            note(f"-{flag} is not swept: {why_not_called_for(KNOBS[flag])} in this scene, "
                 "so it changes nothing")
    if not knobs:
        raise _NothingToSweep("nothing to sweep: " + "; ".join(
            f"-{flag} changes nothing in {args.scene} ({why_not_called_for(KNOBS[flag])})"
            for flag in dict.fromkeys(args.knob)))
    _writable(args.json, "the figures")
    if args.plot is not None:
        from .render.film import check_name
        check_name(args.plot, "the plot", png=True)
    _writable(args.plot, "the plot")
    _writable(args.images, "the pictures", folder=True)
    from . import jit
    if args.threads:
        jit.set_threads(args.threads)
    base = RenderOptions(antialias=args.a, depth=args.d, shadow_grid=args.s,
                         use_bounds=not args.n, smooth=args.p, size=args.size, seed=args.seed)
    width, height = args.size or (job.width, job.height)
    fixed = (f"-a {args.a} -d {args.d} -s {args.s}" + " -p" * args.p + " -n" * args.n
             + (f" --seed {args.seed}" if args.seed else ""))
    note(f"Sweeping {job.scene_file} ({width}x{height}); each knob swept with the others at "
         f"{fixed}" + (f"; the first of its {len(jobs)} gr.render calls" if len(jobs) > 1 else ""))
    note(f"Transform order: {describe(job.era)}: {job.era_reason}")
    note("Seconds: tracing and shading (the render less building the World), the fewest of "
         f"{args.runs} run{'s' * (args.runs > 1)}; the reference rendered once. Error against "
         "the reference: mean FLIP, RMSE of the 8-bit channels, pixels with a channel more "
         "than 1/255 off")
    about = {"scene": job.scene_file, "size": [width, height], "era": job.era,
             "fixed": {"antialias": args.a, "depth": args.d, "shadow_grid": args.s,
                       "smooth": args.p, "use_bounds": not args.n},
             "runs": args.runs, "threads": jit.threads()}
    sweeps = {}
    for knob in knobs:
        print(f"\n-{knob.flag}: {knob.title}; reference -{knob.flag} {knob.reference} "
              f"({knob.describe(knob.reference)})")
        print(HEADER)
        steps = sweeps[knob.flag] = []
        for step, image in sweep_levels(job, knob, base, args.runs):
            steps.append(step)
            print(format_step(step, unit_seconds=steps[0].seconds), flush=True)
            if args.images:
                name = f"{Path(job.scene_file).stem}-{step.flag}{step.level}.png"
                write_png(Path(args.images) / name, image / 255.0)
        if args.json:  # after each knob: a later failure keeps the sweeps so far
            write_json(args.json, about, sweeps)
    if args.json:
        note(f"\nFigures: {args.json}")
    if args.plot:
        title = (f"{Path(job.scene_file).name} at {width}x{height}; "
                 f"each knob with the others at {fixed}")
        plot(args.plot, title, sweeps)
        note(f"Plot: {args.plot}")
    return 0
