"""What accuracy costs in time (SPEC.md, the user's first ask): `rtpy sweep SCENE.lua`.

Each knob a scene calls for is stepped through its levels, the other settings fixed:
anti-aliasing (-a) always, recursion depth (-d) when a material reflects or refracts,
shadow rays per area light (-s) when a light is an area light; a knob that changes
nothing in the scene is not swept. Every level's picture is compared with a reference
render, the same knob at its reference level, and the sweep reports what each level
costs (render seconds, rays) beside how far its picture is from the reference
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
            return f"{level}x{level} shadow rays per area light" if level else "area lights unshadowed"
        return f"{level} bounce{'s' if level != 1 else ''}"


# -a 4 (256 rays per pixel) is beyond the command line's -a range: a reference
# that the swept levels only approach, so that -a 3 has an error too.
KNOBS = {
    "a": Knob("a", "antialias", "anti-aliasing", (0, 1, 2, 3), 4),
    "d": Knob("d", "depth", "recursion depth", (0, 1, 2, 3, 5), 10),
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
    """One level of a knob: the best render seconds of the runs, the rays it traced,
    and its picture's error against the reference (zero for the reference itself)."""
    flag: str
    level: int
    seconds: float
    rays: int
    error: ImageError
    reference: bool


WARM_UP_SIZE = (8, 8)  # a render this small loads (or compiles) a level's kernels first


def render_timed(job, options: RenderOptions, runs: int) -> tuple[np.ndarray, float, int]:
    """The 8-bit picture, the fewest render seconds of `runs` renders (after a warm-up
    render that loads the kernels) and the rays traced."""
    from .render.loop import render
    render(job, replace(options, size=WARM_UP_SIZE))
    best = math.inf
    for _ in range(runs):
        image, stats = render(job, options)
        best = min(best, stats.render_seconds)
    return to_8bit(image), best, stats.total_rays


def sweep(job, knob: Knob, base: RenderOptions, runs: int = 1, report=None) -> list[Step]:
    """Render `job` at each of the knob's levels and at its reference level, the other
    settings those of `base`; `report(step, picture)` is called as each level is
    measured, the reference last."""
    def at(level):
        return replace(base, **{knob.option: level}, quiet=True, partial_writes=False)
    reference, ref_seconds, ref_rays = render_timed(job, at(knob.reference), runs)
    steps = []
    for level in knob.levels:
        image, seconds, rays = render_timed(job, at(level), runs)
        steps.append(Step(knob.flag, level, seconds, rays, image_error(reference, image), False))
        if report:
            report(steps[-1], image)
    steps.append(Step(knob.flag, knob.reference, ref_seconds, ref_rays, ImageError(0.0, 0.0, 0.0),
                      True))
    if report:
        report(steps[-1], reference)
    return steps


HEADER = (f"{'level':>7}  {'seconds':>8}  {'x time':>7}  {'rays':>11}  {'FLIP':>7}  {'RMSE':>7}"
          f"  {'pixels off':>10}  means")


def format_step(step: Step, first: Step) -> str:
    """A table row; `first` is the knob's cheapest level, the unit of 'x time'."""
    knob = KNOBS[step.flag]
    e = step.error
    error = ("reference".rjust(37) if step.reference else
             f"{e.flip:7.4f}  {e.rmse:7.4f}  {100 * e.off:9.2f}%")
    return (f"{'-' + step.flag + ' ' + str(step.level):>7}  {step.seconds:8.3f}  "
            f"{step.seconds / first.seconds:7.1f}  {step.rays:11,}  {error}  {knob.describe(step.level)}")


def write_json(path: str | Path, scene: str, size, base: RenderOptions, sweeps: dict) -> None:
    """Every figure of the sweeps, by flag, written atomically."""
    data = {"scene": scene, "size": list(size), "base": {k: getattr(base, k) for k in
                                                         ("antialias", "depth", "shadow_grid",
                                                          "smooth", "use_bounds")},
            "sweeps": {flag: [asdict(s) for s in steps] for flag, steps in sweeps.items()}}
    text = json.dumps(data, indent=1).encode()
    replace_atomically(path, lambda f: f.write(text))


def plot(path: str | Path, title: str, sweeps: dict) -> None:
    """Error against seconds, one line per knob, each point labelled with its level;
    written atomically as PNG. The reference, of error 0, has no point on the log scale."""
    import matplotlib
    matplotlib.use("Agg")  # no display needed; set before pyplot is imported
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=100, layout="constrained")
    for flag, steps in sweeps.items():
        shown = [s for s in steps if not s.reference and s.error.flip > 0]
        if not shown:
            continue
        knob = KNOBS[flag]
        same = ", ".join(f"-{flag} {s.level}" for s in steps if not s.reference and s.error.flip == 0)
        line, = ax.plot([s.seconds for s in shown], [s.error.flip for s in shown], "o-",
                        label=f"-{flag}: {knob.title} (reference -{flag} {knob.reference}"
                              + (f"; {same}: the reference's picture" if same else "") + ")")
        for s in shown:
            ax.annotate(f"-{flag} {s.level}", (s.seconds, s.error.flip), textcoords="offset points",
                        xytext=(4, 4), fontsize=8, color=line.get_color())
    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis in (ax.xaxis, ax.yaxis):  # plain numbers at 1, 2 and 5 of each decade
        axis.set_major_locator(LogLocator(subs=(1, 2, 5)))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("render seconds")
    ax.set_ylabel("mean FLIP error against the reference")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    if ax.lines:
        ax.legend(fontsize=8)
    replace_atomically(path, lambda f: fig.savefig(f, format="png"))
    plt.close(fig)
