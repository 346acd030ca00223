"""Shadow rays: how much of each light a surface point sees (SPEC.md, manual §3.4).

A point light gets one shadow ray. A plane light p1 + s·e1 + t·e2 gets an N×N
grid (-s N): sample (i, j) aims at s = (i + ξ₁)/N, t = (j + ξ₂)/N with ξ a hash
jitter, so the visible fraction V ∈ [0, 1] is the share of unblocked samples.
-s 1 aims at the centre (a hard shadow, like a point light there); -s 0 casts
no rays and leaves plane lights unshadowed. Samples behind the surface count as
blocked. Shadow rays stop just short of the light: lights are not geometry.

The rays are made and traced in one stage (`cast_shadow_rays`), four at a time, and
never stored: a shadow ray is used once, only to say whether it reaches its light.
"""
import math

import numpy as np
from numba import prange

from ..bvh import PACKET, _coherent
from ..jit import inline_scalar, kernel
from ..render.intersect import instance_left, packets_apply, trace_packet, trace_ray
from ..render.records import SurfaceBatch
from ..render.sampling import salt, uniform

CHUNK = 64  # surface points per task of `_shadow_kernel` (its scratch is made once per task)


def samples_per_light(world, grid: int) -> np.ndarray:
    """Shadow rays per light: 1 for a point light, grid² for a plane light."""
    return np.where(world.light_is_area, grid * grid, 1).astype(np.int64)


@inline_scalar
def _to_sample(p, ng, scale, s, path, bounce, seed_salt, corner, edge1, edge2, is_area, grid,
               k, j):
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
            u = (j % grid + uniform(path[s], 1024 * bounce + k, seed_salt + 2 * j)) / grid
            v = (j // grid + uniform(path[s], 1024 * bounce + k, seed_salt + 2 * j + 1)) / grid
    lx = corner[k, 0] + u * edge1[k, 0] + v * edge2[k, 0] - ox
    ly = corner[k, 1] + u * edge1[k, 1] + v * edge2[k, 1] - oy
    lz = corner[k, 2] + u * edge1[k, 2] + v * edge2[k, 2] - oz
    return ox, oy, oz, lx, ly, lz


@inline_scalar
def _faces(n, ng, s, lx, ly, lz):
    """Is the sample in front of the surface, for both normals?"""
    return (n[s, 0] * lx + n[s, 1] * ly + n[s, 2] * lz > 0.0
            and ng[s, 0] * lx + ng[s, 1] * ly + ng[s, 2] * lz > 0.0)


@inline_scalar
def _trace_queued(geometry, packets, use_bounds, m, origin, direction, t_max, leaves, owner,
                  k, reached, t, inst, prim, b1, b2, boxes, prims):
    """Trace the m <= PACKET shadow rays queued in origin, direction, t_max (owner: the
    surface point of each; leaves: the instance each need not test) to light k, as one
    packet when there are PACKET of them and they may share a walk (`bvh._coherent`),
    else one by one; reached[owner, k] += 1 for each that nothing blocks. Returns (box
    tests, primitive tests)."""
    n_box = 0
    n_prim = 0
    if packets and m == PACKET and _coherent(origin, direction, t_max, 0):
        trace_packet(geometry, True, origin, direction, t_max, leaves, 0, t, inst, prim, b1,
                     b2, boxes, prims)
        for q in range(PACKET):
            n_box += boxes[q]
            n_prim += prims[q]
    else:
        for q in range(m):
            _, inst[q], _, _, _, nb, npr = trace_ray(
                geometry, use_bounds, True, leaves[q], origin[q, 0], origin[q, 1],
                origin[q, 2], direction[q, 0], direction[q, 1], direction[q, 2], t_max[q])
            n_box += nb
            n_prim += npr
    for q in range(m):
        if inst[q] < 0:
            reached[owner[q], k] += 1.0
    return n_box, n_prim


@kernel
def _shadow_kernel(p, n, ng, scale, hit, entering, path, bounce, seed_salt, corner, edge1,
                   edge2, is_area, grid, first_sample, geometry, use_bounds, reached, cast,
                   box_tests, prim_tests):
    """For each light k and each surface point s of a chunk of CHUNK points, the shadow
    rays of the samples s faces, queued in that order and traced four at a time
    (`_trace_queued`): consecutive rays leave one point for one plane light, or
    neighbouring points for one light, and go as packets. reached[s, k] counts those
    that reach the light; cast, box_tests and prim_tests get each chunk's totals. A ray
    does not test the instance it leaves (`instance_left` of hit[s], the instance the
    point is on, and entering[s])."""
    n_points = p.shape[0]
    packets = packets_apply(geometry, use_bounds)
    for c in prange((n_points + CHUNK - 1) // CHUNK):
        origin = np.empty((PACKET, 3))
        direction = np.empty((PACKET, 3))
        t_max = np.empty(PACKET)
        leaves = np.empty(PACKET, np.int32)
        owner = np.empty(PACKET, np.int64)
        t = np.empty(PACKET)
        inst = np.empty(PACKET, np.int32)
        prim = np.empty(PACKET, np.int32)
        b1 = np.empty(PACKET)
        b2 = np.empty(PACKET)
        boxes = np.empty(PACKET, np.int64)
        prims = np.empty(PACKET, np.int64)
        n_cast = 0
        n_box = 0
        n_prim = 0
        for k in range(corner.shape[0]):
            m = 0
            s0 = c * CHUNK
            n_samples = first_sample[k + 1] - first_sample[k]
            n_rays = (min((c + 1) * CHUNK, n_points) - s0) * n_samples
            # sample e is j = e % n_samples of point s0 + e // n_samples; one step more
            # traces what is left in the queue (one call site: the walk inlined once)
            for e in range(n_rays + 1):
                if e < n_rays:
                    s = s0 + e // n_samples
                    j = e % n_samples
                    ox, oy, oz, lx, ly, lz = _to_sample(p, ng, scale, s, path, bounce,
                                                        seed_salt, corner, edge1, edge2,
                                                        is_area, grid, k, j)
                    if not _faces(n, ng, s, lx, ly, lz):
                        continue
                    d = math.sqrt(lx * lx + ly * ly + lz * lz)
                    origin[m, 0], origin[m, 1], origin[m, 2] = ox, oy, oz
                    direction[m, 0], direction[m, 1], direction[m, 2] = lx / d, ly / d, lz / d
                    t_max[m] = d * (1.0 - 1e-9)  # stop short of the light itself
                    # (it leaves on the side n_g faces: the outside where the point was entered)
                    leaves[m] = instance_left(hit[s], geometry[0][hit[s]], entering[s])
                    owner[m] = s
                    m += 1
                    if m < PACKET:
                        continue
                if m > 0:
                    nb, npr = _trace_queued(geometry, packets, use_bounds, m, origin,
                                            direction, t_max, leaves, owner, k, reached, t,
                                            inst, prim, b1, b2, boxes, prims)
                    n_cast += m
                    n_box += nb
                    n_prim += npr
                    m = 0
        cast[c] = n_cast
        box_tests[c] = n_box
        prim_tests[c] = n_prim


def cast_shadow_rays(surfaces: SurfaceBatch, paths: np.ndarray, bounce: int, world,
                     grid: int, use_bounds: bool,
                     seed: int = 0) -> tuple[np.ndarray, int, int, int]:
    """V (n_surfaces, L): the share of each light's samples that reach it from each
    surface point (a sample behind the surface, never cast, counts as blocked; a light
    of no samples, -s 0, as seen). Also returns the number of shadow rays cast and
    their box and primitive tests. Each ray is made, traced (`render/intersect.py:
    trace_packet`, `trace_ray`, as shadow rays: the first hit before t_max blocks it)
    and counted in one kernel; none is stored."""
    counts = samples_per_light(world, grid)
    first = np.concatenate([[0], np.cumsum(counts)])
    reached = np.zeros((surfaces.size, counts.size))
    n_chunks = (surfaces.size + CHUNK - 1) // CHUNK
    cast = np.zeros(n_chunks, np.int64)
    box_tests = np.zeros(n_chunks, np.int64)
    prim_tests = np.zeros(n_chunks, np.int64)
    _shadow_kernel(surfaces.p, surfaces.n, surfaces.ng, surfaces.scale, surfaces.inst,
                   surfaces.entering, paths, bounce, salt(seed),
                   world.light_corner, world.light_edge1, world.light_edge2,
                   world.light_is_area, grid, first, world.geometry, use_bounds, reached,
                   cast, box_tests, prim_tests)
    visible = np.where(counts > 0, reached / np.maximum(counts, 1), 1.0)
    return visible, int(cast.sum()), int(box_tests.sum()), int(prim_tests.sum())
