"""Secondary rays: mirror reflection and Snell refraction (manual §3.5).

With w the weight of the incoming ray, ρ the reflective and τ the refractive
fraction of the material and ks its specular colour, the manual combines

    L = (1 − τ)·(L_direct + ρ·ks·L_reflected) + τ·ks·L_refracted

so the reflected ray carries w·(1 − τ)·ρ·ks and the refracted ray w·τ·ks.

Reflection:  r = d + 2 cos θi n,  cos θi = −d·n  (n faces the incoming ray; where a
bumped or interpolated n leans so far that r would dip below the surface, the n of
`surface.keep_reflection_above`).
Refraction:  η = 1/ior entering, ior leaving (entering is decided by the
geometric normal, NUMERICS.md §7); k = 1 − η²(1 − cos²θi), computed as
(1 − η)(1 + η) + η²cos²θi;
t = η d + (η cos θi − √k) n. When k < 0 (total internal reflection) there is no
refracted ray and its share goes to the reflected ray; so too where a leaning shading
normal gives a t that does not cross the surface (t·n_g ≥ 0).

Rays carrying less than MIN_WEIGHT (in every channel) are not spawned: they
could change no 8-bit pixel by more than a rounding step.
"""
import numpy as np
from numba import prange

from ..jit import kernel, scalar
from ..render.intersect import instances_left
from ..render.records import RayBatch, SurfaceBatch
from .surface import keep_reflection_above

MIN_WEIGHT = 1.0 / 1024.0


@scalar
def refract(dx, dy, dz, nx, ny, nz, eta):
    """(ok, tx, ty, tz): the refracted unit direction, or ok = False on TIR."""
    cos_i = min(1.0, max(0.0, -(dx * nx + dy * ny + dz * nz)))
    # k = 1 − η²(1 − cos²θi) regrouped so that nothing cancels when η ≤ 1
    # (η = 1 at grazing incidence gives k = cos²θi exactly, so t = d)
    k = (1.0 - eta) * (1.0 + eta) + eta * eta * cos_i * cos_i
    if k < 0.0:
        return False, 0.0, 0.0, 0.0
    c = eta * cos_i - np.sqrt(k)
    return True, eta * dx + c * nx, eta * dy + c * ny, eta * dz + c * nz


@kernel
def _refract_kernel(ray, direction, weight, n, ng, p, scale, entering, material,
                    ks, refractive, ior, origin_out, direction_out, weight_out, ok_out, tir_out):
    for s in prange(ray.shape[0]):
        m = material[s]
        ok_out[s] = False
        tir_out[s] = False
        tau = refractive[m]
        if tau == 0.0:
            continue
        r = ray[s]
        eta = 1.0 / ior[m] if entering[s] else ior[m]
        ok, tx, ty, tz = refract(direction[r, 0], direction[r, 1], direction[r, 2],
                                 n[s, 0], n[s, 1], n[s, 2], eta)
        # (a bumped or interpolated normal can lean so far that the refracted direction
        # stays on the incoming side: a ray that does not cross the surface is not
        # transmitted, and its share goes to the mirror ray, as in total reflection)
        if not ok or tx * ng[s, 0] + ty * ng[s, 1] + tz * ng[s, 2] >= 0.0:
            tir_out[s] = True
            continue
        norm = np.sqrt(tx * tx + ty * ty + tz * tz)
        for c in range(3):
            weight_out[s, c] = weight[r, c] * tau * ks[m, c]
        ok_out[s] = max(weight_out[s, 0], weight_out[s, 1], weight_out[s, 2]) >= MIN_WEIGHT
        # a transmitted ray starts on the far side of the surface
        origin_out[s, 0] = p[s, 0] - scale[s] * ng[s, 0]
        origin_out[s, 1] = p[s, 1] - scale[s] * ng[s, 1]
        origin_out[s, 2] = p[s, 2] - scale[s] * ng[s, 2]
        direction_out[s, 0], direction_out[s, 1], direction_out[s, 2] = tx / norm, ty / norm, tz / norm


@kernel
def _reflect_kernel(ray, direction, weight, n, ng, p, scale, material, tir,
                    ks, reflective, refractive, origin_out, direction_out, weight_out, ok_out):
    for s in prange(ray.shape[0]):
        m = material[s]
        tau = refractive[m]
        share = (1.0 - tau) * reflective[m] + (tau if tir[s] else 0.0)
        ok_out[s] = False
        if share == 0.0:
            continue
        r = ray[s]
        dx, dy, dz = direction[r, 0], direction[r, 1], direction[r, 2]
        # (a bumped or interpolated normal leaning from the viewer would send it into
        # the surface: the mirror direction is kept above it)
        nx, ny, nz = keep_reflection_above(n[s, 0], n[s, 1], n[s, 2], ng[s, 0], ng[s, 1],
                                           ng[s, 2], -dx, -dy, -dz)
        cos_i = -(dx * nx + dy * ny + dz * nz)
        rx, ry, rz = dx + 2.0 * cos_i * nx, dy + 2.0 * cos_i * ny, dz + 2.0 * cos_i * nz
        norm = np.sqrt(rx * rx + ry * ry + rz * rz)
        for c in range(3):
            weight_out[s, c] = weight[r, c] * share * ks[m, c]
        ok_out[s] = max(weight_out[s, 0], weight_out[s, 1], weight_out[s, 2]) >= MIN_WEIGHT
        origin_out[s, 0] = p[s, 0] + scale[s] * ng[s, 0]
        origin_out[s, 1] = p[s, 1] + scale[s] * ng[s, 1]
        origin_out[s, 2] = p[s, 2] + scale[s] * ng[s, 2]
        direction_out[s, 0], direction_out[s, 1], direction_out[s, 2] = rx / norm, ry / norm, rz / norm


def _spawned(rays: RayBatch, surfaces: SurfaceBatch, world, origin, direction, weight, ok,
             branch: int, outward: np.ndarray):
    """The rays kept (ok); `outward`: each goes to the outside of the solid it leaves."""
    keep = np.flatnonzero(ok)
    parent = surfaces.ray[keep]
    return RayBatch(origin[keep], direction[keep], np.full(keep.size, np.inf),
                    rays.slot[parent], weight[keep], 3 * rays.path[parent] + branch,
                    instances_left(surfaces.inst[keep], world.inst_type, outward[keep]))


def _buffers(k: int):
    return np.empty((k, 3)), np.empty((k, 3)), np.empty((k, 3)), np.empty(k, np.bool_)


def spawn_refracted_rays(rays: RayBatch, surfaces: SurfaceBatch, world) -> tuple[RayBatch, np.ndarray]:
    """Refracted rays, and the mask of surfaces whose share went to reflection (TIR)."""
    origin, direction, weight, ok = _buffers(surfaces.size)
    tir = np.empty(surfaces.size, np.bool_)
    _refract_kernel(surfaces.ray, rays.direction, rays.weight, surfaces.n, surfaces.ng,
                    surfaces.p, surfaces.scale, surfaces.entering, surfaces.material,
                    world.mat_ks, world.mat_refractive, world.mat_ior,
                    origin, direction, weight, ok, tir)
    # (a transmitted ray crosses the surface: outward where the incoming ray was inside)
    return _spawned(rays, surfaces, world, origin, direction, weight, ok, 2,
                    ~surfaces.entering), tir


def spawn_reflected_rays(rays: RayBatch, surfaces: SurfaceBatch, world, tir: np.ndarray) -> RayBatch:
    origin, direction, weight, ok = _buffers(surfaces.size)
    _reflect_kernel(surfaces.ray, rays.direction, rays.weight, surfaces.n, surfaces.ng,
                    surfaces.p, surfaces.scale, surfaces.material, tir, world.mat_ks,
                    world.mat_reflective, world.mat_refractive, origin, direction, weight, ok)
    return _spawned(rays, surfaces, world, origin, direction, weight, ok, 1, surfaces.entering)
