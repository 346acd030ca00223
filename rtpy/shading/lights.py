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

from ..jit import inline_scalar, kernel, scalar
from ..render.records import RayBatch, SurfaceBatch
from ..render.sampling import uniform


def samples_per_light(world, grid: int) -> np.ndarray:
    """Shadow rays per light: 1 for a point light, grid² for a plane light."""
    return np.where(world.light_is_area, grid * grid, 1).astype(np.int64)


@inline_scalar
def _to_sample(p, ng, scale, s, path, bounce, corner, edge1, edge2, is_area, grid, k, j):
    """Shadow ray origin (on the lit side, off by the rounding scale) and the
    unnormalised vector to sample j of light k."""
    ox = p[s, 0] + scale[s] * ng[s, 0]
    oy = p[s, 1] + scale[s] * ng[s, 1]
    oz = p[s, 2] + scale[s] * ng[s, 2]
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
    return ox, oy, oz, lx, ly, lz


@inline_scalar
def _faces(n, ng, s, lx, ly, lz):
    """Is the sample in front of the surface, for both normals?"""
    return (n[s, 0] * lx + n[s, 1] * ly + n[s, 2] * lz > 0.0
            and ng[s, 0] * lx + ng[s, 1] * ly + ng[s, 2] * lz > 0.0)


@kernel
def _count_kernel(p, n, ng, scale, path, bounce, corner, edge1, edge2, is_area, grid,
                  first_sample, count):
    """Pass 1: how many shadow rays each surface point s casts to each light k, count[k, s]."""
    for s in prange(p.shape[0]):
        for k in range(corner.shape[0]):
            c = 0
            for j in range(first_sample[k + 1] - first_sample[k]):
                ox, oy, oz, lx, ly, lz = _to_sample(p, ng, scale, s, path, bounce, corner, edge1,
                                                    edge2, is_area, grid, k, j)
                c += _faces(n, ng, s, lx, ly, lz)
            count[k, s] = c


@kernel
def _fill_kernel(p, n, ng, scale, path, bounce, corner, edge1, edge2, is_area, grid,
                 first_sample, start, origin, direction, t_max, sample):
    """Pass 2: write the rays of surface s to light k from row start[k, s] on, with their
    dense sample index s·S + first_sample[k] + j."""
    per_surface = first_sample[corner.shape[0]]
    for s in prange(p.shape[0]):
        for k in range(corner.shape[0]):
            r = start[k, s]
            for j in range(first_sample[k + 1] - first_sample[k]):
                ox, oy, oz, lx, ly, lz = _to_sample(p, ng, scale, s, path, bounce, corner, edge1,
                                                    edge2, is_area, grid, k, j)
                if not _faces(n, ng, s, lx, ly, lz):
                    continue
                d = math.sqrt(lx * lx + ly * ly + lz * lz)
                origin[r, 0], origin[r, 1], origin[r, 2] = ox, oy, oz
                direction[r, 0], direction[r, 1], direction[r, 2] = lx / d, ly / d, lz / d
                t_max[r] = d * (1.0 - 1e-9)  # stop short of the light itself
                sample[r] = s * per_surface + first_sample[k] + j
                r += 1


def spawn_shadow_rays(surfaces: SurfaceBatch, paths: np.ndarray, bounce: int, world,
                      grid: int) -> tuple[RayBatch, np.ndarray, np.ndarray]:
    """Shadow rays of every surface point to every light sample it faces, written
    compactly in two passes (count, then fill) so no dense buffer of all the
    samples is ever gathered. They are written light by light (all the rays to
    light 0, in the order of the surface points, then light 1's, ...): consecutive
    rays then leave nearby points for one light, and go as packets
    (render/intersect.py, `bvh._coherent`).

    Returns the rays, the dense index (surface·S + sample) of each ray, and the
    per-light sample counts (S = their sum)."""
    counts = samples_per_light(world, grid)
    first = np.concatenate([[0], np.cumsum(counts)])
    light = (paths, bounce, world.light_corner, world.light_edge1, world.light_edge2,
             world.light_is_area, grid, first)
    per_light = np.empty((counts.size, surfaces.size), np.int64)
    _count_kernel(surfaces.p, surfaces.n, surfaces.ng, surfaces.scale, *light, per_light)
    ends = np.cumsum(per_light).reshape(per_light.shape)  # light-major, as per_light is laid out
    start = ends - per_light
    total = int(ends[-1, -1]) if ends.size else 0
    origin, direction = np.empty((total, 3)), np.empty((total, 3))
    t_max, sample = np.empty(total), np.empty(total, np.int64)
    _fill_kernel(surfaces.p, surfaces.n, surfaces.ng, surfaces.scale, *light, start,
                 origin, direction, t_max, sample)
    # shadow rays carry no radiance and spawn nothing: their weight and path are
    # read-only views of one value, not (total, 3) and (total,) buffers filled per band
    rays = RayBatch(origin, direction, t_max, sample, np.broadcast_to(1.0, (total, 3)),
                    np.broadcast_to(np.int64(0), (total,)))
    return rays, sample, counts


@scalar
def _count_reached(index, occluded, first, reached):
    """reached[s, k] += 1 for every shadow ray that reaches its light: ray r has the
    dense sample index s·S + first[k] + j. Serial: rays of one surface point are
    scattered over the wave (light by light), so two threads could add to one entry."""
    per_surface = first[first.shape[0] - 1]
    for r in range(index.shape[0]):
        if occluded[r]:
            continue
        s = index[r] // per_surface
        j = index[r] - s * per_surface
        k = 0
        while j >= first[k + 1]:
            k += 1
        reached[s, k] += 1.0


def visible_fraction(n_surfaces: int, index: np.ndarray, occluded: np.ndarray,
                     counts: np.ndarray) -> np.ndarray:
    """V (n_surfaces, L): the share of each light's samples that reach it (a sample
    behind the surface, never cast, counts as blocked; a light of no samples, -s 0, as
    seen)."""
    first = np.concatenate([[0], np.cumsum(counts)])
    reached = np.zeros((n_surfaces, counts.size))
    _count_reached(index, occluded, first, reached)
    return np.where(counts > 0, reached / np.maximum(counts, 1), 1.0)
