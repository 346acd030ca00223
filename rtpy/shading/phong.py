"""Phong shading with shadow rays (SPEC.md "Rendering behaviour"):

    L = ambient·kd + Σ_lights V·(kd·(n·l) + ks·(r·v)^shininess)·I / (c0 + c1·d + c2·d²)

with l the unit direction to the light (a plane light's centre) at distance d,
r = 2(n·l)n − l the mirrored light direction, v the direction back to the viewer
and V ∈ [0, 1] the visible fraction of the light (lights.py).

When the scene's reflected or refracted light is traced from this point, the
manual's combination applies (manual §3.5): the direct light (ambient included)
is scaled by (1 − refractive) and the secondary rays carry the rest
(secondary.py). Where no secondary ray is traced (at -d 0 and at the last
bounce) the material shades as a plain Phong one.
"""
import math

import numpy as np
from numba import prange

from ..jit import kernel
from ..render.records import SurfaceBatch


@kernel
def _direct_kernel(p, n, wo, material, visible, kd_table, kd_surface, ks_table, shininess_table,
                   refractive, combine, ambient, light_position, light_colour, light_falloff,
                   radiance):
    n_lights = light_position.shape[0]
    textured = kd_surface.shape[0] > 0
    for s in prange(p.shape[0]):
        m = material[s]
        if textured:
            kd0, kd1, kd2 = kd_surface[s, 0], kd_surface[s, 1], kd_surface[s, 2]
        else:
            kd0, kd1, kd2 = kd_table[m, 0], kd_table[m, 1], kd_table[m, 2]
        ks0, ks1, ks2 = ks_table[m, 0], ks_table[m, 1], ks_table[m, 2]
        r0, r1, r2 = ambient[0] * kd0, ambient[1] * kd1, ambient[2] * kd2
        nx, ny, nz = n[s, 0], n[s, 1], n[s, 2]
        for k in range(n_lights):
            v = visible[s, k]
            if v == 0.0:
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
            f = v / (light_falloff[k, 0] + light_falloff[k, 1] * d + light_falloff[k, 2] * d * d)
            r0 += (kd0 * n_dot_l + ks0 * spec) * light_colour[k, 0] * f
            r1 += (kd1 * n_dot_l + ks1 * spec) * light_colour[k, 1] * f
            r2 += (kd2 * n_dot_l + ks2 * spec) * light_colour[k, 2] * f
        share = 1.0 - refractive[m] if combine else 1.0
        radiance[s, 0], radiance[s, 1], radiance[s, 2] = share * r0, share * r1, share * r2


NO_TEXTURES = np.zeros((0, 3))


def shade_direct(surfaces: SurfaceBatch, visible: np.ndarray, world, combine: bool,
                 kd: np.ndarray = NO_TEXTURES) -> np.ndarray:
    """Ambient plus the lights each surface point sees, radiance (n, 3); visible
    (n, L) is V per light; `combine` when secondary rays are traced from here; kd
    (n, 3) each point's diffuse colour where the texture stage ran (else the
    materials')."""
    radiance = np.empty((surfaces.size, 3))
    _direct_kernel(surfaces.p, surfaces.n, surfaces.wo, surfaces.material, visible,
                   world.mat_kd, kd, world.mat_ks, world.mat_shininess, world.mat_refractive,
                   combine, world.ambient,
                   world.light_position, world.light_colour, world.light_falloff, radiance)
    return radiance
