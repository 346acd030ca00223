"""The command line: `rtpy render SCENE.lua [options]` (SPEC.md "Command line")."""
import argparse
import ctypes
import os
import sys
import time

from .scene.transforms import MODERN_ERA, OLD_ERA


def _ranged(lo: int, hi: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number from {lo} to {hi}, got {text!r}")
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be from {lo} to {hi}, got {value}")
        return value
    return parse


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 512x512, got {text!r}")
    if not (1 <= w <= 16384 and 1 <= h <= 16384):
        raise argparse.ArgumentTypeError(f"width and height must be from 1 to 16384, got {text!r}")
    return w, h


class _Parser(argparse.ArgumentParser):
    """A usage error is one line (SPEC.md: exit 2, one clear line), not the usage block."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog="rtpy", description="A teaching ray tracer for CS488 Lua scenes.")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("render", help="render every gr.render call of a scene",
                       description="Render every gr.render call a Lua scene makes.")
    r.add_argument("scene", help="the scene's Lua file")
    r.add_argument("-a", type=_ranged(0, 3), default=0, metavar="N",
                   help="anti-aliasing level 0-3: a 2^N x 2^N jittered grid per pixel (default 0)")
    r.add_argument("-d", type=_ranged(0, 10), default=0, metavar="N",
                   help="maximum recursion depth of reflected/refracted rays, 0-10 (default 0)")
    r.add_argument("-f", action="store_true", help="do not write the partial image every 5%%")
    r.add_argument("-n", action="store_true",
                   help="no bounding volumes: test every primitive (slow; for testing)")
    r.add_argument("-s", type=_ranged(0, 10), default=1, metavar="N",
                   help="N x N shadow rays to each area light, 0-10 (default 1)")
    r.add_argument("-p", action="store_true", help="interpolate vertex normals (smooth meshes)")
    r.add_argument("--size", type=_size, metavar="WxH",
                   help="override the scene's image size (previews, benchmarks)")
    r.add_argument("-o", "--output", metavar="PATH",
                   help="write the image here instead of the file the scene names")
    r.add_argument("--threads", type=_ranged(1, 1024), metavar="N",
                   help="number of threads (default: all cores)")
    r.add_argument("--era", choices=[OLD_ERA, MODERN_ERA],
                   help="transform order: 2005 composes on the right, 2015 on the left "
                        "(default: detected from the script)")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress or statistics")
    r.add_argument("--debug", action="store_true", help="show a traceback on errors")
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
        return _render(args)
    except KeyboardInterrupt:
        print("rtpy: interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # one readable line, unless --debug
        if args.debug:
            raise
        from .lua.runtime import SceneError
        message = str(e) if isinstance(e, (SceneError, OSError)) else f"{type(e).__name__}: {e}"
        print(f"rtpy: error: {message}", file=sys.stderr)
        return 1


def _render(args) -> int:
    started = time.perf_counter()
    from .lua.era import describe
    from .lua.runtime import load_scene
    echo = (lambda *a: None) if args.quiet else print
    jobs = load_scene(args.scene, era=args.era, echo=echo)
    import numba  # after the scene loaded: a broken scene fails fast

    from .render.loop import output_path, render
    from .render.options import RenderOptions
    from .render.progress import Progress
    if args.threads:
        numba.set_num_threads(min(args.threads, numba.config.NUMBA_NUM_THREADS))
    options = RenderOptions(antialias=args.a, depth=args.d, shadow_grid=args.s,
                            partial_writes=not args.f, use_bounds=not args.n, smooth=args.p,
                            size=args.size, output=args.output, quiet=args.quiet)
    for index, job in enumerate(jobs):
        path = output_path(job, options, index)
        width, height = options.size or (job.width, job.height)
        echo(f"Rendering {job.scene_file} -> {path} ({width}x{height})")
        echo(f"Transform order: {describe(job.era)}: {job.era_reason}")
        progress = Progress(path.name, quiet=args.quiet)
        try:
            _, stats = render(job, options, path, progress)
        finally:
            progress.close()
        echo(stats.report())
    echo(f"Wall time: {time.perf_counter() - started:.3f} s")
    return 0
