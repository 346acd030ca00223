"""What accuracy costs in time (SPEC.md, the user's first ask): `rtpy sweep SCENE.lua`.

Each knob a scene calls for is stepped through its levels, the other settings fixed:
anti-aliasing (-a) always, recursion depth (-d) when a material reflects or refracts,
shadow rays per area light (-s) when a light is an area light; a knob that changes
nothing in the scene is not swept. Every level's picture is compared with a reference
render, the same knob at its reference level, and the sweep reports what each level
costs (seconds, rays) beside how far its picture is from the reference
(`image_error`). docs/accuracy.md explains the choices.
"""
import json
import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from .render.film import replace_atomically, to_8bit
from .render.options import RenderOptions


@dataclass(frozen=True)
class Knob:
    """A setting that trades time for accuracy: its command-line flag, the
    RenderOptions field it sets, the levels swept and the reference level."""
    flag: str
    option: str
    title: str
    levels: tuple[int, ...]
    reference: int

    def describe(self, level: int) -> str:
        """What a level means, in rays."""
        if self.option == "antialias":
            n = 1 << level
            return f"{n}x{n} rays per pixel"
        if self.option == "shadow_grid":
            if level == 0:
                return "area lights unshadowed"
            return "1 shadow ray at each area light's centre" if level == 1 else \
                f"{level}x{level} shadow rays per area light"
        return f"{level} bounce{'s' if level != 1 else ''}"


# The references of -a and -d are beyond the command line's ranges (0-3, 0-10), so
# that its highest levels have an error too: -a 4 is 256 rays per pixel; by -d 64 a
# ray's weight is below secondary.MIN_WEIGHT in every scene of scenes/ (two facing
# 0.9 mirrors stop spawning after 33 bounces), so deeper changes nothing.
KNOBS = {
    "a": Knob("a", "antialias", "anti-aliasing", (0, 1, 2, 3), 4),
    "d": Knob("d", "depth", "recursion depth", (0, 1, 2, 3, 5, 10), 64),
    "s": Knob("s", "shadow_grid", "shadow rays per area light", (0, 1, 2, 3, 5), 10),
}


def knobs_called_for(features) -> list[Knob]:
    """The knobs that change a picture of a scene with these World.features."""
    knobs = [KNOBS["a"]]
    if features.has_reflection or features.has_refraction:
        knobs.append(KNOBS["d"])
    if features.has_area_lights:
        knobs.append(KNOBS["s"])
    return knobs


def why_not_called_for(knob: Knob) -> str:
    return {"d": "no material reflects or refracts",
            "s": "no light is an area light"}[knob.flag]


@dataclass(frozen=True)
class ImageError:
    """How far a picture is from the reference, both as written to PNG (8 bits).

    flip: mean FLIP error (Andersson et al. 2020, NVIDIA's flip-evaluator, LDR,
          67 pixels per degree), 0 for the same picture, 1 at most;
    rmse: root mean square difference of the channels, in [0, 1];
    off:  the fraction of pixels with a channel more than 1/255 off (NUMERICS.md's
          image tolerance allows 0.1%)."""
    flip: float
    rmse: float
    off: float


NO_ERROR = ImageError(0.0, 0.0, 0.0)


def image_error(reference: np.ndarray, test: np.ndarray) -> ImageError:
    """`ImageError` of `test` against `reference`, (h, w, 3) uint8 each."""
    import flip_evaluator
    if reference.shape != test.shape:
        raise ValueError(f"images of different sizes: {reference.shape} and {test.shape}")
    ref = reference.astype(np.float32) / 255.0
    tst = test.astype(np.float32) / 255.0
    _, flip, _ = flip_evaluator.evaluate(ref, tst, "LDR", applyMagma=False)
    diff = reference.astype(np.int16) - test.astype(np.int16)
    rmse = math.sqrt(np.mean((diff / 255.0) ** 2))
    off = float(np.mean(np.abs(diff).max(axis=2) > 1))
    return ImageError(float(flip), rmse, off)


@dataclass(frozen=True)
class Step:
    """One level of a knob: its fewest seconds over the runs, the rays it traced, and
    its picture's error against the reference (none for the reference itself)."""
    flag: str
    level: int
    seconds: float
    rays: int
    error: ImageError
    is_reference: bool


WARM_UP_SIZE = (8, 8)  # a render this small loads (or compiles) a level's kernels first


def render_timed(job, options: RenderOptions, runs: int) -> tuple[np.ndarray, float, int]:
    """The 8-bit picture, the fewest seconds of `runs` renders after a warm-up render
    that loads the kernels, and the rays traced. The seconds are the render's less
    building the World, which takes the same time at every level."""
    from .render.loop import render
    render(job, replace(options, size=WARM_UP_SIZE))
    best = math.inf
    for _ in range(runs):
        image, stats = render(job, options)
        best = min(best, stats.render_seconds - stats.stage_seconds["compile_world"]
                   - stats.compile_seconds)
    return to_8bit(image), best, stats.total_rays


def sweep_levels(job, knob: Knob, base: RenderOptions, runs: int = 1):
    """Render `job` at the knob's reference level (once: it is the slowest render),
    then at each of its levels (`runs` times each), the other settings those of
    `base`; yields (Step, 8-bit picture) level by level as each is measured, the
    reference's last."""
    def at(level):
        return replace(base, **{knob.option: level}, quiet=True, partial_writes=False)
    reference, ref_seconds, ref_rays = render_timed(job, at(knob.reference), 1)
    for level in knob.levels:
        image, seconds, rays = render_timed(job, at(level), runs)
        yield Step(knob.flag, level, seconds, rays, image_error(reference, image), False), image
    yield Step(knob.flag, knob.reference, ref_seconds, ref_rays, NO_ERROR, True), reference


# the table: a row per level, the error columns as wide as their headings
_ERRORS = f"{'FLIP':>8}  {'RMSE':>8}  {'off':>7}"
HEADER = f"{'level':>6}  {'seconds':>8}  {'x time':>7}  {'rays':>12}  {_ERRORS}  means"


def _figure(x: float) -> str:
    return f"{x:8.4f}" if x >= 1e-4 or x == 0 else f"{x:8.1e}"


def format_step(step: Step, unit_seconds: float) -> str:
    """A row of the table; 'x time' is the step's seconds over `unit_seconds` (those of
    the knob's first level)."""
    e = step.error
    if step.is_reference:
        errors = "reference".center(len(_ERRORS))
    elif e.rmse == 0:
        errors = "the reference's picture".center(len(_ERRORS))
    else:
        errors = f"{_figure(e.flip)}  {_figure(e.rmse)}  {100 * e.off:6.2f}%"
    ratio = step.seconds / unit_seconds if unit_seconds > 0 else math.nan  # (a timer's tick)
    return (f"{'-' + step.flag + ' ' + str(step.level):>6}  {step.seconds:8.3f}  "
            f"{ratio:7.1f}  {step.rays:12,}  {errors}  "
            f"{KNOBS[step.flag].describe(step.level)}")


def write_json(path: str | Path, about: dict, sweeps: dict[str, list[Step]]) -> None:
    """`about` (the scene, size, settings, runs) and every step of the sweeps, each
    sweep with its knob's reference level; written atomically."""
    data = dict(about, sweeps={flag: {"reference": KNOBS[flag].reference,
                                      "steps": [asdict(s) for s in steps]}
                               for flag, steps in sweeps.items()})
    text = json.dumps(data, indent=1).encode()
    replace_atomically(path, lambda f: f.write(text))


def plot(path: str | Path, title: str, sweeps: dict[str, list[Step]]) -> None:
    """`figure` written atomically as PNG."""
    fig = figure(title, sweeps)
    replace_atomically(path, lambda f: fig.savefig(f, format="png"))


def figure(title: str, sweeps: dict[str, list[Step]]):
    """Error against seconds, one line per knob, each point labelled with its level.
    Levels whose picture is the reference's (and the reference) have no point on the
    log scale: the legend names them."""
    from matplotlib.figure import Figure  # (not pyplot: no global state, no display)
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
    fig = Figure(figsize=(7, 4.5), dpi=100, layout="constrained")
    ax = fig.add_subplot()
    for flag, steps in sweeps.items():
        knob = KNOBS[flag]
        shown = [s for s in steps if not s.is_reference and s.error.rmse > 0]
        same = ", ".join(f"-{flag} {s.level}" for s in steps
                         if not s.is_reference and s.error.rmse == 0)
        label = f"-{flag}: {knob.title} (reference -{flag} {knob.reference}" + (
            f"; {same}: the reference's picture)" if same else ")")
        if not shown:
            ax.plot([], [], " ", label=label)  # a legend entry only
            continue
        line, = ax.plot([s.seconds for s in shown], [s.error.flip for s in shown], "o-",
                        label=label)
        for s in shown:
            ax.annotate(f"-{flag} {s.level}", (s.seconds, s.error.flip), textcoords="offset points",
                        xytext=(4, 4), fontsize=8, color=line.get_color())
    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis in (ax.xaxis, ax.yaxis):  # plain numbers at 1, 2 and 5 of each decade
        axis.set_major_locator(LogLocator(subs=(1, 2, 5)))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("seconds (tracing and shading)")
    ax.set_ylabel("mean FLIP error against the reference")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig
