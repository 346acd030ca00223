"""The wavefront loop: the image in 20 bands of rows, each traced as one wave (or a
few, where a band has more than MAX_WAVE_RAYS camera rays).

    generate_camera_rays → intersect_closest → (misses) add_background
                         → surface_frames → apply_textures → cast_shadow_rays
                         → shade_direct → spawn_refracted_rays, spawn_reflected_rays
                         → compact → (next bounce: intersect_closest ...)

Bands make progress and partial writes fall every 5%. Each stage is a numba
kernel over the whole wave; a stage the scene does not need is never called
(Stages.plan). Secondary rays form the next, smaller wave: only live rays
(weight ≥ secondary.MIN_WEIGHT) are spawned, so the buffers shrink.
"""
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import jit  # its compile clock (a file that imports the decorators stamps caches)
from ..compile.world import World, build_world
from ..scene.job import RenderJob
from ..shading.background import add_background
from ..shading.lights import cast_shadow_rays
from ..shading.phong import NO_TEXTURES, shade_direct
from ..shading.secondary import spawn_reflected_rays, spawn_refracted_rays
from ..shading.surface import surface_frames
from ..shading.textures import apply_textures
from .camera_rays import generate_camera_rays
from .accumulate import accumulate
from .film import PngStream, check_name, is_stream
from .intersect import intersect_closest
from .options import RenderOptions
from .progress import Progress
from .records import RayBatch, concatenate
from .sampling import samples_per_side
from .stats import RenderStats

BANDS = 20


def output_path(job: RenderJob, options: RenderOptions, index: int = 0) -> Path:
    """Where job's image goes: -o (with _2, _3 ... for a scene's later renders), else
    the name the scene gave gr.render, which must stay inside the current folder (a
    scene writes no file elsewhere: docs/lua-api.md). PermissionError if it does not,
    and what `film.check_name` refuses (an empty name, a folder's, a .jpg)."""
    check_name(job.output if options.output is None else options.output, "the image", png=True)
    if options.output is None:
        path = Path(job.output)
        # by the name alone: the folders and links inside the current one are the user's
        if path.is_absolute() or os.path.normpath(path).split(os.sep)[0] == os.pardir:
            raise PermissionError(f"{job.scene_file}: gr.render names the image "
                                  f"{job.output!r}, outside the current folder; give -o PATH "
                                  f"to write it there")
        return path
    path = Path(options.output)
    if index == 0 or is_stream(path):  # (a device or pipe takes every image, in turn)
        return path
    return path.with_name(f"{path.stem}_{index + 1}{path.suffix}")


def render(job: RenderJob, options: RenderOptions = RenderOptions(), path: Path | None = None,
           progress: Progress | None = None) -> tuple[np.ndarray, RenderStats]:
    """Render a job; returns the float image (h, w, 3) and the statistics.

    With a `path`, the PNG is written there (partially every 5% unless
    options.partial_writes is off, completely at the end)."""
    stats = RenderStats(compile_clock=jit.compile_seconds)
    start = time.perf_counter()
    width, height = options.size or (job.width, job.height)
    with stats.stage("compile_world"):
        world = build_world(job)
    stats.csg_solids = world.features.n_csg
    if world.features.has_textures:
        stats.textures = world.textures.describe(bumps=len(set(world.mat_bump[world.mat_bump >= 0])))
    stages = Stages.plan(world, options)
    side = samples_per_side(options.antialias)
    image = np.zeros((height, width, 3))
    bands = np.linspace(0, height, min(BANDS, height) + 1).round().astype(int)
    png = PngStream(path, width, height) if path is not None else None
    partial = options.partial_writes and path is not None and not is_stream(path)  # (one image into a pipe)
    reported = 0
    for k in range(len(bands) - 1):
        for row0, rows in wave_rows(bands[k], bands[k + 1], width * side * side):
            with stats.stage("generate_camera_rays"):
                rays = generate_camera_rays(job.camera, width, height, row0, rows, side,
                                            options.seed)
            stats.primary_rays += rays.size
            radiance = trace(rays, world, stages, options, stats)
            image[row0:row0 + rows] = radiance.reshape(rows, width, side * side, 3).mean(axis=2)
        if png is not None:
            with stats.stage("write_png"):
                png.add_rows(image[bands[k]:bands[k + 1]])
        percent = 5 * (20 * (k + 1) // (len(bands) - 1))
        if percent > reported:
            reported = percent
            if progress is not None:
                progress.update(percent)
            if png is not None and partial and percent < 100:
                with stats.stage("write_partial_png"):
                    png.write()
    stats.render_seconds = time.perf_counter() - start
    if png is not None:
        with stats.stage("write_png"):
            png.write()
    return image, stats


# A wave's buffers take several hundred bytes per camera ray (its rays, hits, surface
# frames, radiance; 330-560 measured), so a band of many samples per pixel is traced in
# waves of at most this many camera rays, whatever the image size and -a.
MAX_WAVE_RAYS = 2 ** 20


def wave_rows(row0: int, row1: int, rays_per_row: int) -> list[tuple[int, int]]:
    """(first row, rows) of each wave of the band row0 .. row1 - 1: waves of at most
    MAX_WAVE_RAYS camera rays (one row, where a row alone has more). The waves change no
    pixel: a camera ray's jitter hashes its pixel and sample, its path id (which seeds
    the shadow rays' jitter) is its index in the whole image, and no ray's hit depends
    on the rays traced with it."""
    step = max(1, MAX_WAVE_RAYS // rays_per_row)
    return [(r, min(step, row1 - r)) for r in range(row0, row1, step)]


@dataclass(frozen=True)
class Stages:
    """The optional stages a render runs, decided once from the scene's features:
    shadow rays only with lights, reflection only with a reflective material (or
    refraction, whose total internal reflection reflects), refraction only with a
    refractive material, and neither at -d 0; textures only with a material that
    has a texture or a bump map."""
    shadows: bool
    reflection: bool
    refraction: bool
    textures: bool = False

    @staticmethod
    def plan(world: World, options: RenderOptions) -> "Stages":
        f = world.features
        secondary = options.depth > 0
        return Stages(shadows=f.n_lights > 0,
                      reflection=secondary and (f.has_reflection or f.has_refraction),
                      refraction=secondary and f.has_refraction,
                      textures=f.has_textures)


def trace(rays: RayBatch, world: World, stages: Stages, options: RenderOptions,
          stats: RenderStats) -> np.ndarray:
    """Radiance (n, 3) arriving along each ray of a camera wave, following its
    reflected and refracted rays wave by wave up to the depth limit."""
    radiance = np.zeros((rays.size, 3))
    for bounce in range(options.depth + 1):
        stats.count_wave(bounce, rays.size)
        with stats.stage("intersect_closest"):
            hits, box_tests, prim_tests = intersect_closest(rays, world.geometry, options.use_bounds)
        stats.count_tests(box_tests, prim_tests)
        with stats.stage("add_background"):
            add_background(radiance, rays.slot, rays.weight, rays.direction, hits.inst)
        with stats.stage("surface_frames"):
            surfaces = surface_frames(rays, hits, world, options.smooth)
        kd = NO_TEXTURES
        if stages.textures:  # (before the shadow rays: a bump map tilts n, which they test)
            with stats.stage("apply_textures"):
                kd = apply_textures(hits, surfaces, world)
        visible = np.ones((surfaces.size, world.n_lights))
        if stages.shadows:
            with stats.stage("cast_shadow_rays"):
                visible, n_shadow, box_tests, prim_tests = cast_shadow_rays(
                    surfaces, rays.path[surfaces.ray], bounce, world, options.shadow_grid,
                    options.use_bounds, options.seed)
            stats.shadow_rays += n_shadow
            stats.count_tests(box_tests, prim_tests)
        secondary = bounce < options.depth and (stages.reflection or stages.refraction)
        with stats.stage("shade_direct"):
            colour = shade_direct(surfaces, visible, world, combine=secondary, kd=kd)
            accumulate(radiance, rays.slot, surfaces.ray, rays.weight, colour)
        if not secondary:
            break
        waves = []
        tir = np.zeros(surfaces.size, np.bool_)
        if stages.refraction:
            with stats.stage("spawn_refracted_rays"):
                refracted, tir = spawn_refracted_rays(rays, surfaces, world)
            stats.refracted_rays += refracted.size
            waves.append(refracted)
        if stages.reflection:
            with stats.stage("spawn_reflected_rays"):
                reflected = spawn_reflected_rays(rays, surfaces, world, tir)
            stats.reflected_rays += reflected.size
            waves.append(reflected)
        with stats.stage("compact"):
            rays = concatenate(waves)
        if rays.size == 0:
            break
    return radiance
