"""Shadow rays: how much of each light a surface point sees (SPEC.md, manual §3.4).

A point light gets one shadow ray. A plane light p1 + s·e1 + t·e2 gets an N×N
grid (-s N): sample (i, j) aims at s = (i + ξ₁)/N, t = (j + ξ₂)/N with ξ a hash
jitter, so the visible fraction V ∈ [0, 1] is the share of unblocked samples.
-s 1 aims at the centre (a hard shadow, like a point light there); -s 0 casts
no rays and leaves plane lights unshadowed. Samples behind the surface count as
blocked. Shadow rays stop just short of the light: lights are not geometry.
"""
import math

import numpy as np
from numba import prange

from ..jit import kernel
from ..render.records import RayBatch, SurfaceBatch
from ..render.sampling import uniform


def samples_per_light(world, grid: int) -> np.ndarray:
    """Shadow rays per light: 1 for a point light, grid² for a plane light."""
    return np.where(world.light_is_area, grid * grid, 1).astype(np.int64)


@kernel
def _shadow_kernel(p, n, ng, scale, path, bounce, corner, edge1, edge2, is_area, grid,
                   first_sample, origin, direction, t_max, wanted):
    n_lights = corner.shape[0]
    per_surface = first_sample[n_lights]
    for s in prange(p.shape[0]):
        # start on the lit side of the surface, off by the rounding scale
        ox = p[s, 0] + scale[s] * ng[s, 0]
        oy = p[s, 1] + scale[s] * ng[s, 1]
        oz = p[s, 2] + scale[s] * ng[s, 2]
        for k in range(n_lights):
            for j in range(first_sample[k + 1] - first_sample[k]):
                u, v = 0.0, 0.0
                if is_area[k]:
                    if grid == 1:
                        u, v = 0.5, 0.5
                    else:
                        u = (j % grid + uniform(path[s], 1024 * bounce + k, 2 * j)) / grid
                        v = (j // grid + uniform(path[s], 1024 * bounce + k, 2 * j + 1)) / grid
                lx = corner[k, 0] + u * edge1[k, 0] + v * edge2[k, 0] - ox
                ly = corner[k, 1] + u * edge1[k, 1] + v * edge2[k, 1] - oy
                lz = corner[k, 2] + u * edge1[k, 2] + v * edge2[k, 2] - oz
                d = math.sqrt(lx * lx + ly * ly + lz * lz)
                r = s * per_surface + first_sample[k] + j
                origin[r, 0], origin[r, 1], origin[r, 2] = ox, oy, oz
                if d > 0.0:
                    direction[r, 0], direction[r, 1], direction[r, 2] = lx / d, ly / d, lz / d
                else:
                    direction[r, 0], direction[r, 1], direction[r, 2] = 0.0, 0.0, 1.0
                t_max[r] = d * (1.0 - 1e-9)  # stop short of the light itself
                wanted[r] = (n[s, 0] * lx + n[s, 1] * ly + n[s, 2] * lz > 0.0
                             and ng[s, 0] * lx + ng[s, 1] * ly + ng[s, 2] * lz > 0.0)


def spawn_shadow_rays(surfaces: SurfaceBatch, paths: np.ndarray, bounce: int, world,
                      grid: int) -> tuple[RayBatch, np.ndarray, np.ndarray]:
    """Shadow rays of every surface point to every light sample it faces.

    Returns the rays, the dense index (surface·S + sample) of each ray, and the
    per-light sample counts (S = their sum)."""
    counts = samples_per_light(world, grid)
    first = np.concatenate([[0], np.cumsum(counts)])
    dense = surfaces.size * int(first[-1])
    origin, direction = np.empty((dense, 3)), np.empty((dense, 3))
    t_max, wanted = np.empty(dense), np.zeros(dense, np.bool_)
    _shadow_kernel(surfaces.p, surfaces.n, surfaces.ng, surfaces.scale, paths, bounce,
                   world.light_corner, world.light_edge1, world.light_edge2,
                   world.light_is_area, grid, first, origin, direction, t_max, wanted)
    index = np.flatnonzero(wanted)
    rays = RayBatch(origin[index], direction[index], t_max[index], index,
                    np.ones((index.size, 3)), np.zeros(index.size, np.int64))
    return rays, index, counts


def visible_fraction(n_surfaces: int, index: np.ndarray, occluded: np.ndarray,
                     counts: np.ndarray) -> np.ndarray:
    """V (n_surfaces, L): the share of each light's samples that reach it."""
    reached = np.zeros(n_surfaces * int(counts.sum()))
    reached[index] = ~occluded
    per_sample = reached.reshape(n_surfaces, int(counts.sum()))
    first = np.concatenate([[0], np.cumsum(counts)])
    fraction = np.ones((n_surfaces, counts.size))
    for k, c in enumerate(counts):
        if c:
            fraction[:, k] = per_sample[:, first[k]:first[k + 1]].mean(axis=1)
    return fraction
