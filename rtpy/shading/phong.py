"""Phong shading with shadow rays (SPEC.md "Rendering behaviour"):

    L = ambient·kd + Σ_lights V·(kd·(n·l) + ks·(r·v)^shininess)·I / (c0 + c1·d + c2·d²)

with l the unit direction to the light at distance d, r = 2(n·l)n − l the
mirrored light direction, v the direction back to the viewer and V ∈ {0, 1}
whether the shadow ray reaches the light. Lights behind the surface (n·l ≤ 0)
add nothing and spawn no shadow ray.
"""
import math

import numpy as np
from numba import prange

from ..jit import kernel
from ..render.records import RayBatch, SurfaceBatch


@kernel
def _shadow_kernel(p, n, ng, scale, light_position, origin, direction, t_max, wanted):
    n_lights = light_position.shape[0]
    for s in prange(p.shape[0]):
        # start on the lit side of the surface, off by the rounding scale
        ox = p[s, 0] + scale[s] * ng[s, 0]
        oy = p[s, 1] + scale[s] * ng[s, 1]
        oz = p[s, 2] + scale[s] * ng[s, 2]
        for k in range(n_lights):
            j = s * n_lights + k
            lx = light_position[k, 0] - ox
            ly = light_position[k, 1] - oy
            lz = light_position[k, 2] - oz
            d = math.sqrt(lx * lx + ly * ly + lz * lz)
            origin[j, 0], origin[j, 1], origin[j, 2] = ox, oy, oz
            if d > 0.0:
                direction[j, 0], direction[j, 1], direction[j, 2] = lx / d, ly / d, lz / d
            else:
                direction[j, 0], direction[j, 1], direction[j, 2] = 0.0, 0.0, 1.0
            t_max[j] = d * (1.0 - 1e-9)  # stop short of the light itself
            wanted[j] = (n[s, 0] * lx + n[s, 1] * ly + n[s, 2] * lz > 0.0
                         and ng[s, 0] * lx + ng[s, 1] * ly + ng[s, 2] * lz > 0.0)


def spawn_shadow_rays(surfaces: SurfaceBatch, light_position: np.ndarray) -> tuple[RayBatch, np.ndarray]:
    """One shadow ray per (surface, light) pair that the light can illuminate.

    Returns the rays and, for each, its pair index s·L + k."""
    pairs = surfaces.size * light_position.shape[0]
    origin, direction = np.empty((pairs, 3)), np.empty((pairs, 3))
    t_max, wanted = np.empty(pairs), np.empty(pairs, np.bool_)
    _shadow_kernel(surfaces.p, surfaces.n, surfaces.ng, surfaces.scale, light_position,
                   origin, direction, t_max, wanted)
    pair = np.flatnonzero(wanted)
    rays = RayBatch(origin[pair], direction[pair], t_max[pair], pair, np.ones((pair.size, 3)))
    return rays, pair


@kernel
def _direct_kernel(p, n, wo, material, visible, kd_table, ks_table, shininess_table,
                   ambient, light_position, light_colour, light_falloff, radiance):
    n_lights = light_position.shape[0]
    for s in prange(p.shape[0]):
        m = material[s]
        kd0, kd1, kd2 = kd_table[m, 0], kd_table[m, 1], kd_table[m, 2]
        ks0, ks1, ks2 = ks_table[m, 0], ks_table[m, 1], ks_table[m, 2]
        r0, r1, r2 = ambient[0] * kd0, ambient[1] * kd1, ambient[2] * kd2
        nx, ny, nz = n[s, 0], n[s, 1], n[s, 2]
        for k in range(n_lights):
            if not visible[s * n_lights + k]:
                continue
            lx = light_position[k, 0] - p[s, 0]
            ly = light_position[k, 1] - p[s, 1]
            lz = light_position[k, 2] - p[s, 2]
            d = math.sqrt(lx * lx + ly * ly + lz * lz)
            lx, ly, lz = lx / d, ly / d, lz / d
            n_dot_l = nx * lx + ny * ly + nz * lz
            if n_dot_l <= 0.0:
                continue
            rx = 2.0 * n_dot_l * nx - lx
            ry = 2.0 * n_dot_l * ny - ly
            rz = 2.0 * n_dot_l * nz - lz
            r_dot_v = max(0.0, rx * wo[s, 0] + ry * wo[s, 1] + rz * wo[s, 2])
            spec = r_dot_v ** shininess_table[m] if r_dot_v > 0.0 else 0.0
            f = light_falloff[k, 0] + light_falloff[k, 1] * d + light_falloff[k, 2] * d * d
            r0 += (kd0 * n_dot_l + ks0 * spec) * light_colour[k, 0] / f
            r1 += (kd1 * n_dot_l + ks1 * spec) * light_colour[k, 1] / f
            r2 += (kd2 * n_dot_l + ks2 * spec) * light_colour[k, 2] / f
        radiance[s, 0], radiance[s, 1], radiance[s, 2] = r0, r1, r2


def shade_direct(surfaces: SurfaceBatch, visible: np.ndarray, world) -> np.ndarray:
    """Ambient plus the lights each surface point sees: radiance (n, 3)."""
    radiance = np.empty((surfaces.size, 3))
    _direct_kernel(surfaces.p, surfaces.n, surfaces.wo, surfaces.material, visible,
                   world.mat_kd, world.mat_ks, world.mat_shininess, world.ambient,
                   world.light_position, world.light_colour, world.light_falloff, radiance)
    return radiance
