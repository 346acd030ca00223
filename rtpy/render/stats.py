"""Render statistics: one object the loop fills, tests read and the CLI prints.

The manual's list (render time; primary, shadow, reflected, refracted and total
rays; primitive and box tests and their averages per ray) plus the stages that
ran and the seconds spent in each, the CSG solids (whose operands' crossings
the intersection stages sweep, csg.py) and the textures when the scene has any.
"""
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Callable


@dataclass
class RenderStats:
    primary_rays: int = 0
    shadow_rays: int = 0
    reflected_rays: int = 0
    refracted_rays: int = 0
    primitive_tests: int = 0
    box_tests: int = 0
    render_seconds: float = 0.0
    stage_seconds: dict = field(default_factory=dict)  # stage name → seconds, in order run
    wave_rays: list = field(default_factory=list)  # rays traced at bounce 0, 1, 2 ... (all bands)
    csg_solids: int = 0  # CSG solids, whose operands' crossings intersection sweeps (csg.py)
    textures: str = ""  # the scene's textures in words, when it has any (apply_textures)
    # seconds of render_seconds spent compiling kernels (a first render), which no
    # stage's seconds include; measured by compile_clock (`jit.compile_seconds`)
    compile_seconds: float = 0.0
    compile_clock: Callable[[], float] = field(default=lambda: 0.0, repr=False, compare=False)

    @property
    def total_rays(self) -> int:
        return self.primary_rays + self.shadow_rays + self.reflected_rays + self.refracted_rays

    @property
    def stages_ran(self) -> list[str]:
        return list(self.stage_seconds)

    @contextmanager
    def stage(self, name: str):
        """Time a stage; its seconds add up over the waves. Compiling a kernel on the
        way (a first render) counts as compile_seconds, not as the stage's."""
        start = time.perf_counter()
        compiled = self.compile_clock()
        try:
            yield
        finally:
            compiling = self.compile_clock() - compiled
            self.compile_seconds += compiling
            self.stage_seconds[name] = (self.stage_seconds.get(name, 0.0)
                                        + time.perf_counter() - start - compiling)

    def count_wave(self, bounce: int, rays: int) -> None:
        if bounce == len(self.wave_rays):
            self.wave_rays.append(0)
        self.wave_rays[bounce] += rays

    def count_tests(self, box_tests: int, primitive_tests: int) -> None:
        self.box_tests += box_tests
        self.primitive_tests += primitive_tests

    def report(self) -> str:
        per_ray = max(self.total_rays, 1)
        lines = [
            f"Render time:                 {self.render_seconds:.3f} s",
        ]
        if self.compile_seconds:
            lines.append(f"  compiling kernels:         {self.compile_seconds:.3f} s "
                         "(once: numba caches them for later renders)")
        lines += [
            f"Primary rays:                {self.primary_rays:,}",
            f"Shadow rays:                 {self.shadow_rays:,}",
            f"Reflected rays:              {self.reflected_rays:,}",
            f"Refracted rays:              {self.refracted_rays:,}",
            f"Total rays:                  {self.total_rays:,}",
            f"Primitive tests:             {self.primitive_tests:,}",
            f"  per ray:                   {self.primitive_tests / per_ray:.2f}",
            f"Bounding box tests:          {self.box_tests:,}",
            f"  per ray:                   {self.box_tests / per_ray:.2f}",
        ]
        if self.csg_solids:
            lines.append(f"CSG solids:                  {self.csg_solids:,} (their operands' crossings "
                         f"swept in intersect_closest{' and cast_shadow_rays' * (self.shadow_rays > 0)})")
        if self.textures:
            lines.append(f"Textures:                    {self.textures} (apply_textures)")
        if len(self.wave_rays) > 1:
            lines.append("Rays per bounce:             " + " → ".join(f"{n:,}" for n in self.wave_rays))
        lines += ["Stages (seconds):"]
        lines += [f"  {name:<26} {seconds:.3f}" for name, seconds in self.stage_seconds.items()]
        return "\n".join(lines)
