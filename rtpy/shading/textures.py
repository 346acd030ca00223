"""The texture stage (manual §3.6-3.7, docs/textures.md): each textured surface
point's diffuse colour, and its shading normal tilted by its bump map. Run only
when a material has a texture or a bump map (loop.Stages.textures).

A bitmap is looked up by the surface's (u, v): each shape's `*_uv` (shapes/), a
mesh's corner uvs interpolated by the hit's barycentrics. rtpy filters it
bilinearly between the four nearest texel centres (the manual reads the one texel
⌊u·w⌋, ⌊v·h⌋ and names bilinear filtering as the better way): across the seam of
a coordinate that goes round the surface (a sphere's longitude) the image repeats,
at the edge of any other (a box face's) it stops at its edge texels. A solid texture is a function of the point in the geometry node's
own frame ('l') or the world's ('w'), taken a spawn offset inside the surface, so
that a face lying on a cell boundary (a floor at y = 0 in a checkerboard) takes
one colour instead of the rounding noise of the two.

Bump maps (Blinn 1978): the texture's brightness B, the mean of its colour, is a
height field along the outward normal, in world units, and the shading normal
tilts against its surface gradient:

    n' = normalise(n − ∇_s B),   ∇_s B·∂p/∂u = ∂B/∂u,  ∇_s B·∂p/∂v = ∂B/∂v,

which is Blinn's N + (B_u (N × P_v) − B_v (N × P_u)) / |N| written without the
cross products (the manual normalises that sum's perturbation, so any slope, however
small, tilts the normal by 45°; rtpy keeps Blinn's size). ∂B/∂u and ∂B/∂v are
central differences one texel apart; for a solid texture ∇B comes from central
differences in its own frame, taken back to world space and projected onto the
surface.
"""
import math

import numpy as np
from numba import prange

from ..csg import PART_SLOTS
from ..jit import kernel, scalar
from ..render.records import HitBatch, SurfaceBatch
from ..scene.nodes import BOX, CONE, CSG, CYLINDER, MESH, PLANE, SPHERE, TORUS
from ..scene.textures import BITMAP, CHECKERBOARD, SIMPLENOISE, WOODGRAIN, WORLD
from ..shapes.box import box_tangents, box_uv
from ..shapes.cone import cone_tangents, cone_uv
from ..shapes.cylinder import SIDE, cylinder_tangents, cylinder_uv
from ..shapes.plane import plane_tangents, plane_uv
from ..shapes.sphere import sphere_tangents, sphere_uv
from ..shapes.torus import torus_tangents, torus_uv
from .noise import perlin, turbulence

# the step of a solid bump map's central differences, over the texture's frequency (its
# scale; for marble the larger of scale and stripes per unit), where features are ~1 wide
SOLID_STEP = 1e-4


@scalar
def surface_uv(kind, part, x, y, z, params, b1, b2, vertices, triangles, k, corner_uvs):
    """(u, v, ∂p/∂u, ∂p/∂v) in object space at object point (x, y, z) of a primitive's
    part; for a mesh, triangle k at barycentrics (b1, b2). A mesh's tangents solve
    e1 = Δu1 ∂p/∂u + Δv1 ∂p/∂v, e2 = Δu2 ∂p/∂u + Δv2 ∂p/∂v over its edges (zero when
    its uvs are degenerate: no bump there)."""
    if kind == MESH:
        b0 = 1.0 - b1 - b2
        u0, v0 = corner_uvs[k, 0, 0], corner_uvs[k, 0, 1]
        du1, dv1 = corner_uvs[k, 1, 0] - u0, corner_uvs[k, 1, 1] - v0
        du2, dv2 = corner_uvs[k, 2, 0] - u0, corner_uvs[k, 2, 1] - v0
        u = b0 * u0 + b1 * corner_uvs[k, 1, 0] + b2 * corner_uvs[k, 2, 0]
        v = b0 * v0 + b1 * corner_uvs[k, 1, 1] + b2 * corner_uvs[k, 2, 1]
        det = du1 * dv2 - du2 * dv1
        if det == 0.0:
            return u, v, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        a, b, c = triangles[k, 0], triangles[k, 1], triangles[k, 2]
        e1x, e1y, e1z = vertices[b, 0] - vertices[a, 0], vertices[b, 1] - vertices[a, 1], vertices[b, 2] - vertices[a, 2]
        e2x, e2y, e2z = vertices[c, 0] - vertices[a, 0], vertices[c, 1] - vertices[a, 1], vertices[c, 2] - vertices[a, 2]
        return (u, v, (dv2 * e1x - dv1 * e2x) / det, (dv2 * e1y - dv1 * e2y) / det,
                (dv2 * e1z - dv1 * e2z) / det, (du1 * e2x - du2 * e1x) / det,
                (du1 * e2y - du2 * e1y) / det, (du1 * e2z - du2 * e1z) / det)
    if kind == SPHERE:
        u, v = sphere_uv(x, y, z)
        t = sphere_tangents(x, y, z)
    elif kind == BOX:
        u, v = box_uv(part, x, y, z)
        t = box_tangents(part)
    elif kind == PLANE:
        u, v = plane_uv(x, y, z)
        t = plane_tangents(x, y, z)
    elif kind == CYLINDER:
        u, v = cylinder_uv(part, x, y, z, params[0], params[1])
        t = cylinder_tangents(part, x, y, z, params[0], params[1])
    elif kind == CONE:
        u, v = cone_uv(part, x, y, z)
        t = cone_tangents(part, x, y, z)
    else:  # TORUS
        u, v = torus_uv(x, y, z)
        t = torus_tangents(x, y, z)
    return u, v, t[0], t[1], t[2], t[3], t[4], t[5]


@scalar
def _bilinear(pixels, at, w, i0, i1, j0, j1, ax, ay, c):
    """Channel c blended from columns i0, i1 (weight ax on i1) and rows j0, j1 (ay on j1)."""
    row0 = (1.0 - ax) * pixels[at + j0 * w + i0, c] + ax * pixels[at + j0 * w + i1, c]
    row1 = (1.0 - ax) * pixels[at + j1 * w + i0, c] + ax * pixels[at + j1 * w + i1, c]
    return ((1.0 - ay) * row0 + ay * row1) / 255.0


@scalar
def _texel_coordinate(u, n, wrap):
    """(first texel, second texel, weight of the second) along one axis of n texels
    for coordinate u: texel centres at (i + ½)/n; a periodic coordinate repeats (the
    last texel blends into the first), any other is clamped to the edge texels."""
    if not math.isfinite(u):  # (int() of it would index anywhere)
        u = 0.0
    if wrap:
        u -= np.floor(u)
    x = u * n - 0.5
    if not wrap:
        x = min(max(x, 0.0), n - 1.0)
    f = np.floor(x)
    i0 = (int(f) + n) % n  # (-1 wraps to the far edge)
    return i0, (i0 + 1) % n, x - f


@scalar
def bitmap_colour(pixels, at, w, h, u, v, wrap_u, wrap_v):
    """The image (rows at..at + w·h of pixels, 8-bit, top row first) at (u, v) in
    [0, 1], bilinear between texel centres; (0, 0) is its bottom left corner."""
    i0, i1, ax = _texel_coordinate(u, w, wrap_u)
    k0, k1, ay = _texel_coordinate(v, h, wrap_v)  # texels counted from the bottom row
    j0, j1 = h - 1 - k0, h - 1 - k1  # the rows, stored top first
    return (_bilinear(pixels, at, w, i0, i1, j0, j1, ax, ay, 0),
            _bilinear(pixels, at, w, i0, i1, j0, j1, ax, ay, 1),
            _bilinear(pixels, at, w, i0, i1, j0, j1, ax, ay, 2))


@scalar
def periodic(kind, part):
    """Which of (u, v) go round a closed loop of the surface, so that a bitmap repeats
    across them: the angle around a sphere, cylinder or cone wall, both of a torus's,
    the angle of a cap; a mesh's uvs repeat outside [0, 1] (as OBJ files expect).
    A box face's or a plane's stay at the image's edges."""
    if kind == MESH or kind == TORUS:
        return True, True
    if kind == SPHERE:
        return True, False
    if kind == CYLINDER or kind == CONE:
        return (True, False) if part == SIDE else (False, True)
    return False, False


@scalar
def bitmap_height(pixels, at, w, h, u, v, wrap_u, wrap_v):
    """A bump map's height B: the mean of its colour at (u, v)."""
    r, g, b = bitmap_colour(pixels, at, w, h, u, v, wrap_u, wrap_v)
    return (r + g + b) / 3.0


@scalar
def _mix(colour, a, b, t):
    """(1 − t)·colour[a] + t·colour[b]."""
    return ((1.0 - t) * colour[a, 0] + t * colour[b, 0],
            (1.0 - t) * colour[a, 1] + t * colour[b, 1],
            (1.0 - t) * colour[a, 2] + t * colour[b, 2])


@scalar
def solid_colour(kind, colour, scale, stripes, octaves, x, y, z):
    """A solid texture's colour at (x, y, z) of its frame (manual §3.6):
    checkerboard: colour 1 where ⌊sx⌋ + ⌊sy⌋ + ⌊sz⌋ is even, else colour 2 (s = scale);
    simplenoise: mix of colours 1 and 2 by (n(s p) + 1)/2;
    woodgrain: mix by the fraction of 20·n(s p);
    marble: t = 2|sin(π·stripes·x + scale·n_t(stripes·p))| (n_t the turbulence of
    `octaves` octaves), colour 3 at t = 0 through colour 2 at t = 1 to colour 1 at t = 2."""
    if not (math.isfinite(scale * x) and math.isfinite(scale * y) and math.isfinite(scale * z)):
        return colour[0, 0], colour[0, 1], colour[0, 2]  # (no cell or phase out there)
    if kind == CHECKERBOARD:
        k = np.floor(scale * x) + np.floor(scale * y) + np.floor(scale * z)
        return _mix(colour, 0, 1, k - 2.0 * np.floor(0.5 * k))
    if kind == SIMPLENOISE:
        t = 0.5 * (perlin(scale * x, scale * y, scale * z) + 1.0)
        return _mix(colour, 0, 1, min(1.0, max(0.0, t)))
    if kind == WOODGRAIN:
        t = 20.0 * perlin(scale * x, scale * y, scale * z)
        return _mix(colour, 0, 1, t - np.floor(t))
    # MARBLE
    result = scale * turbulence(stripes * x, stripes * y, stripes * z, octaves)
    t = 2.0 * abs(math.sin(stripes * math.pi * x + result))
    if not math.isfinite(t):  # (sin of an infinite phase)
        t = 0.0
    if t <= 1.0:
        return _mix(colour, 2, 1, t)
    return _mix(colour, 1, 0, t - 1.0)


@scalar
def _to_frame_linear(m, x, y, z):
    return (m[0, 0] * x + m[0, 1] * y + m[0, 2] * z,
            m[1, 0] * x + m[1, 1] * y + m[1, 2] * z,
            m[2, 0] * x + m[2, 1] * y + m[2, 2] * z)


@scalar
def _to_frame(frame, px, py, pz):
    return (frame[0, 0] * px + frame[0, 1] * py + frame[0, 2] * pz + frame[0, 3],
            frame[1, 0] * px + frame[1, 1] * py + frame[1, 2] * pz + frame[1, 3],
            frame[2, 0] * px + frame[2, 1] * py + frame[2, 2] * pz + frame[2, 3])


@scalar
def _solid_height(tex, kind, colour, param, x, y, z):
    r, g, b = solid_colour(kind[tex], colour[tex], param[tex, 0], param[tex, 1],
                           int(param[tex, 2]), x, y, z)
    return (r + g + b) / 3.0


@scalar
def solid_gradient(tex, kind, colour, param, frame, px, py, pz):
    """World-space ∇B of a solid texture at world point p: central differences along
    its frame's axes (q = frame·p), taken to world space by the chain rule
    ∂B/∂p_j = Σ_a ∂B/∂q_a · frame[a, j]."""
    qx, qy, qz = _to_frame(frame, px, py, pz)
    # (marble: its stripes' frequency too; far out, a step of at least 1e-12 |q| keeps the
    # difference's rounding, u |q| / h, below 1e-4 of it, NUMERICS.md §8)
    h = max(SOLID_STEP / max(param[tex, 0], param[tex, 1]), 1e-12 * max(abs(qx), abs(qy), abs(qz)))
    gx, gy, gz = 0.0, 0.0, 0.0
    for a in range(3):
        ex, ey, ez = (h if a == 0 else 0.0), (h if a == 1 else 0.0), (h if a == 2 else 0.0)
        d = (_solid_height(tex, kind, colour, param, qx + ex, qy + ey, qz + ez)
             - _solid_height(tex, kind, colour, param, qx - ex, qy - ey, qz - ez)) / (2.0 * h)
        gx += frame[a, 0] * d
        gy += frame[a, 1] * d
        gz += frame[a, 2] * d
    return gx, gy, gz


@kernel
def _texture_kernel(ray, p, n, ng, entering, material, offset_scale,
                    inst, prim, b1, b2,
                    inst_type, inst_mesh, params, ofw, wfo, local_from_world,
                    vertices, triangles, tri_offset, corner_uvs,
                    mat_kd, mat_texture, mat_bump,
                    kind, space, colour, param, size, pixel_offset, pixels,
                    kd_out):
    identity = np.zeros((3, 4))
    identity[0, 0] = identity[1, 1] = identity[2, 2] = 1.0
    for s in prange(ray.shape[0]):
        m = material[s]
        kd_out[s, 0], kd_out[s, 1], kd_out[s, 2] = mat_kd[m, 0], mat_kd[m, 1], mat_kd[m, 2]
        tex, bump = mat_texture[m], mat_bump[m]
        if tex < 0 and bump < 0:
            continue
        r = ray[s]
        i, part = inst[r], prim[r]
        if inst_type[i] == CSG:
            i, part = part // PART_SLOTS, part % PART_SLOTS
        px, py, pz = p[s, 0], p[s, 1], p[s, 2]
        # a solid texture is read just inside the surface (away from the ray)
        qx = px - offset_scale[s] * ng[s, 0]
        qy = py - offset_scale[s] * ng[s, 1]
        qz = pz - offset_scale[s] * ng[s, 2]
        needs_uv = (tex >= 0 and kind[tex] == BITMAP) or (bump >= 0 and kind[bump] == BITMAP)
        u = v = 0.0
        wrap_u, wrap_v = periodic(inst_type[i], part)
        pux = puy = puz = pvx = pvy = pvz = 0.0  # ∂p/∂u, ∂p/∂v in world space
        if needs_uv:
            x, y, z = _to_frame(ofw[i], px, py, pz)
            k = tri_offset[inst_mesh[i]] + part if inst_type[i] == MESH else 0
            u, v, ux, uy, uz, vx, vy, vz = surface_uv(
                inst_type[i], part, x, y, z, params[i], b1[r], b2[r], vertices, triangles, k,
                corner_uvs)
            L = wfo[i]  # (its linear part takes tangents to world space)
            pux, puy, puz = _to_frame_linear(L, ux, uy, uz)
            pvx, pvy, pvz = _to_frame_linear(L, vx, vy, vz)
        if tex >= 0:
            if kind[tex] == BITMAP:
                kd_out[s, 0], kd_out[s, 1], kd_out[s, 2] = bitmap_colour(
                    pixels, pixel_offset[tex], size[tex, 0], size[tex, 1], u, v, wrap_u, wrap_v)
            else:
                frame = identity if space[tex] == WORLD else local_from_world[i]
                x, y, z = _to_frame(frame, qx, qy, qz)
                kd_out[s, 0], kd_out[s, 1], kd_out[s, 2] = solid_colour(
                    kind[tex], colour[tex], param[tex, 0], param[tex, 1], int(param[tex, 2]),
                    x, y, z)
        if bump < 0:
            continue
        if kind[bump] == BITMAP:
            w, h = size[bump, 0], size[bump, 1]
            eu, ev = 1.0 / w, 1.0 / h
            o = pixel_offset[bump]
            fu = (bitmap_height(pixels, o, w, h, u + eu, v, wrap_u, wrap_v)
                  - bitmap_height(pixels, o, w, h, u - eu, v, wrap_u, wrap_v)) / (2.0 * eu)
            fv = (bitmap_height(pixels, o, w, h, u, v + ev, wrap_u, wrap_v)
                  - bitmap_height(pixels, o, w, h, u, v - ev, wrap_u, wrap_v)) / (2.0 * ev)
            # ∇_s B = a ∂p/∂u + b ∂p/∂v with the metric [[E, F], [F, G]] (a, b) = (fu, fv)
            E = pux * pux + puy * puy + puz * puz
            F = pux * pvx + puy * pvy + puz * pvz
            G = pvx * pvx + pvy * pvy + pvz * pvz
            det = E * G - F * F
            if not det > 1e-300:  # degenerate mapping (a pole, an apex): no tilt
                continue
            a = (G * fu - F * fv) / det
            b = (E * fv - F * fu) / det
            gx, gy, gz = a * pux + b * pvx, a * puy + b * pvy, a * puz + b * pvz
        else:
            frame = identity if space[bump] == WORLD else local_from_world[i]
            gx, gy, gz = solid_gradient(bump, kind, colour, param, frame, qx, qy, qz)
        nx, ny, nz = n[s, 0], n[s, 1], n[s, 2]
        along = gx * nx + gy * ny + gz * nz  # keep the part in the tangent plane
        gx, gy, gz = gx - along * nx, gy - along * ny, gz - along * nz
        sign = 1.0 if entering[s] else -1.0  # heights rise along the outward normal
        mx, my, mz = nx - sign * gx, ny - sign * gy, nz - sign * gz
        length = math.sqrt(mx * mx + my * my + mz * mz)
        if not length > 0.0:
            continue
        mx, my, mz = mx / length, my / length, mz / length
        if mx * ng[s, 0] + my * ng[s, 1] + mz * ng[s, 2] <= 0.0:
            continue  # tilted past the surface: keep the normal it had
        n[s, 0], n[s, 1], n[s, 2] = mx, my, mz


def apply_textures(hits: HitBatch, surfaces: SurfaceBatch, world) -> np.ndarray:
    """Each surface point's diffuse colour (k, 3): its texture's where the material has
    one, else the material's kd. Bump maps tilt surfaces.n in place."""
    kd = np.empty((surfaces.size, 3))
    mt = world.meshes
    _texture_kernel(surfaces.ray, surfaces.p, surfaces.n, surfaces.ng, surfaces.entering,
                    surfaces.material, surfaces.scale, hits.inst, hits.prim, hits.b1, hits.b2,
                    world.inst_type, world.inst_mesh, world.inst_params, world.object_from_world,
                    world.world_from_object, world.local_from_world,
                    mt.vertices, mt.triangles, mt.tri_offset, mt.corner_uvs,
                    world.mat_kd, world.mat_texture, world.mat_bump,
                    *world.textures.arrays, kd)
    return kd
