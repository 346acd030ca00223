"""The surface frame at each kept hit: position, normals, material, spawn offset.

Only hits that survive intersection reach here (cheap hit first, frame later).
Object-space normals go to world space with the inverse transpose of the
instance matrix; both normals are turned to face the incoming ray, so meshes
and open surfaces shade two-sided. The position is re-projected onto the surface
and spawned rays leave it by a bound on its rounding (docs/rendering.md, "Where
spawned rays start").
"""
import math

import numpy as np
from numba import prange

from ..csg import PART_SLOTS
from ..jit import kernel, scalar
from ..scene.nodes import BOX, CONE, CSG, CYLINDER, MESH, PLANE, SPHERE, TORUS
from ..shapes.box import box_normal
from ..shapes.cone import cone_normal
from ..shapes.cylinder import BOTTOM, TOP, cylinder_normal
from ..shapes.plane import plane_normal
from ..shapes.torus import torus_normal
from ..render.records import HitBatch, RayBatch, SurfaceBatch

# Spawned rays from a torus or a CSG solid start this far off the surface, relative
# to the size of the hit's coordinates and distance: the torus's grazing roots are
# accurate only to about √u, and csg_hit clusters crossings within 1e-12 of each other.
SPAWN_OFFSET = 1e-9
# Every other primitive's hit point is re-projected onto its surface in object space and
# taken back to world space; spawned rays then start this many units of rounding (u =
# 2^-53) of that point's coordinates off it, a bound on its error (pbrt-v4's, §6.8.6:
# γ5 for the re-projection, γ3 for the transform, with a wide margin).
SPAWN_ULPS = 64.0
U = 2.0 ** -53


@scalar
def _normalise(x, y, z):
    s = math.sqrt(x * x + y * y + z * z)
    if s == 0.0:
        return 0.0, 0.0, 0.0
    return x / s, y / s, z / s


@scalar
def object_normal(kind, ofw, i, prim, b1, b2, vertices, triangles, tri_offset, mesh,
                  corner_normals, smooth, px, py, pz, params):
    """(geometric, shading) normals in object space at world point p. prim is the
    part the intersection reported (box and plane face, cylinder/cone side or cap);
    params the instances' shape parameters (World.inst_params)."""
    if kind == BOX:
        x, y, z = box_normal(prim)
        return x, y, z, x, y, z
    if kind == PLANE:
        x, y, z = plane_normal(prim)
        return x, y, z, x, y, z
    if kind != MESH:
        m = ofw[i]
        x = m[0, 0] * px + m[0, 1] * py + m[0, 2] * pz + m[0, 3]
        y = m[1, 0] * px + m[1, 1] * py + m[1, 2] * pz + m[1, 3]
        z = m[2, 0] * px + m[2, 1] * py + m[2, 2] * pz + m[2, 3]
        if kind == CYLINDER:
            x, y, z = cylinder_normal(prim, x, y, z, params[i, 0], params[i, 1])
        elif kind == CONE:
            x, y, z = cone_normal(prim, x, y, z)
        elif kind == TORUS:
            x, y, z = torus_normal(x, y, z)
        # SPHERE: the object point is the normal
        return x, y, z, x, y, z
    k = tri_offset[mesh] + prim
    a, b, c = triangles[k, 0], triangles[k, 1], triangles[k, 2]
    e1x, e1y, e1z = vertices[b, 0] - vertices[a, 0], vertices[b, 1] - vertices[a, 1], vertices[b, 2] - vertices[a, 2]
    e2x, e2y, e2z = vertices[c, 0] - vertices[a, 0], vertices[c, 1] - vertices[a, 1], vertices[c, 2] - vertices[a, 2]
    gx, gy, gz = e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x
    if not smooth:
        return gx, gy, gz, gx, gy, gz
    b0 = 1.0 - b1 - b2
    nx = b0 * corner_normals[k, 0, 0] + b1 * corner_normals[k, 1, 0] + b2 * corner_normals[k, 2, 0]
    ny = b0 * corner_normals[k, 0, 1] + b1 * corner_normals[k, 1, 1] + b2 * corner_normals[k, 2, 1]
    nz = b0 * corner_normals[k, 0, 2] + b1 * corner_normals[k, 1, 2] + b2 * corner_normals[k, 2, 2]
    if nx == 0.0 and ny == 0.0 and nz == 0.0:
        return gx, gy, gz, gx, gy, gz
    return gx, gy, gz, nx, ny, nz


@scalar
def reproject(kind, part, x, y, z, params, b1, b2, vertices, triangles, k):
    """The object point (x, y, z) of a hit moved onto the primitive's surface exactly
    (to rounding): the sphere's point over its length, the box face's or the plane's
    coordinate set, a cylinder or cone wall's point moved radially to ρ(z) or a cap's
    z set, a mesh triangle's point from its barycentrics."""
    if kind == SPHERE:
        r = math.sqrt(x * x + y * y + z * z)
        return x / r, y / r, z / r
    if kind == BOX:
        axis, value = part // 2, (1.0 if part % 2 == 1 else 0.0)
        return ((value if axis == 0 else x), (value if axis == 1 else y),
                (value if axis == 2 else z))
    if kind == PLANE:
        return x, 0.0, z
    if kind == CYLINDER or kind == CONE:
        a, b = (params[0], params[1]) if kind == CYLINDER else (0.0, 1.0)
        if part == BOTTOM:
            return x, y, 0.0
        if part == TOP:
            return x, y, 1.0
        rho = a + (b - a) * min(1.0, max(0.0, z))
        r = math.hypot(x, y)
        if r == 0.0:
            return x, y, z
        return x * (rho / r), y * (rho / r), z
    # MESH
    a, b, c = triangles[k, 0], triangles[k, 1], triangles[k, 2]
    b0 = 1.0 - b1 - b2
    return (b0 * vertices[a, 0] + b1 * vertices[b, 0] + b2 * vertices[c, 0],
            b0 * vertices[a, 1] + b1 * vertices[b, 1] + b2 * vertices[c, 1],
            b0 * vertices[a, 2] + b1 * vertices[b, 2] + b2 * vertices[c, 2])


@kernel
def _frame_kernel(index, origin, direction, t, inst, prim, b1, b2,
                  inst_type, inst_mesh, inst_material, ofw, nfo, wfo,
                  vertices, triangles, tri_offset, corner_normals, smooth, params,
                  p, n, ng, wo, material, scale, entering):
    for s in prange(index.shape[0]):
        r = index[s]
        i = inst[r]
        part = prim[r]
        in_csg = inst_type[i] == CSG
        if in_csg:  # the solid's primitive that was hit, and its part
            i, part = part // PART_SLOTS, part % PART_SLOTS
        dx, dy, dz = direction[r, 0], direction[r, 1], direction[r, 2]
        px = origin[r, 0] + t[r] * dx
        py = origin[r, 1] + t[r] * dy
        pz = origin[r, 2] + t[r] * dz
        gx, gy, gz, sx, sy, sz = object_normal(
            inst_type[i], ofw, i, part, b1[r], b2[r], vertices, triangles, tri_offset,
            inst_mesh[i], corner_normals, smooth, px, py, pz, params)
        m = nfo[i]
        gx, gy, gz = _normalise(m[0, 0] * gx + m[0, 1] * gy + m[0, 2] * gz,
                                m[1, 0] * gx + m[1, 1] * gy + m[1, 2] * gz,
                                m[2, 0] * gx + m[2, 1] * gy + m[2, 2] * gz)
        sx, sy, sz = _normalise(m[0, 0] * sx + m[0, 1] * sy + m[0, 2] * sz,
                                m[1, 0] * sx + m[1, 1] * sy + m[1, 2] * sz,
                                m[2, 0] * sx + m[2, 1] * sy + m[2, 2] * sz)
        entering[s] = gx * dx + gy * dy + gz * dz < 0.0
        if not entering[s]:  # face the incoming ray
            gx, gy, gz = -gx, -gy, -gz
        if sx * gx + sy * gy + sz * gz < 0.0:  # shading normal on the same side
            sx, sy, sz = -sx, -sy, -sz
        kind = inst_type[i]
        if in_csg or kind == TORUS:
            scale[s] = SPAWN_OFFSET * max(abs(px), abs(py), abs(pz), t[r])
        else:  # the hit on the surface, and a bound on its rounding error
            o = ofw[i]
            x = o[0, 0] * px + o[0, 1] * py + o[0, 2] * pz + o[0, 3]
            y = o[1, 0] * px + o[1, 1] * py + o[1, 2] * pz + o[1, 3]
            z = o[2, 0] * px + o[2, 1] * py + o[2, 2] * pz + o[2, 3]
            k = tri_offset[inst_mesh[i]] + part if kind == MESH else 0
            x, y, z = reproject(kind, part, x, y, z, params[i], b1[r], b2[r], vertices,
                                triangles, k)
            w = wfo[i]
            px = w[0, 0] * x + w[0, 1] * y + w[0, 2] * z + w[0, 3]
            py = w[1, 0] * x + w[1, 1] * y + w[1, 2] * z + w[1, 3]
            pz = w[2, 0] * x + w[2, 1] * y + w[2, 2] * z + w[2, 3]
            ax, ay, az = abs(x), abs(y), abs(z)
            error = (abs(gx) * (abs(w[0, 0]) * ax + abs(w[0, 1]) * ay + abs(w[0, 2]) * az + abs(w[0, 3]))
                     + abs(gy) * (abs(w[1, 0]) * ax + abs(w[1, 1]) * ay + abs(w[1, 2]) * az + abs(w[1, 3]))
                     + abs(gz) * (abs(w[2, 0]) * ax + abs(w[2, 1]) * ay + abs(w[2, 2]) * az + abs(w[2, 3])))
            # (at least 64 u of the point's size: a coordinate that came out exact, like a
            # plane's y = 0, still leaves the surface, and a solid texture reads inside)
            scale[s] = SPAWN_ULPS * U * max(error, abs(px), abs(py), abs(pz))
        p[s, 0], p[s, 1], p[s, 2] = px, py, pz
        ng[s, 0], ng[s, 1], ng[s, 2] = gx, gy, gz
        n[s, 0], n[s, 1], n[s, 2] = sx, sy, sz
        wo[s, 0], wo[s, 1], wo[s, 2] = -dx, -dy, -dz
        material[s] = inst_material[i]


def surface_frames(rays: RayBatch, hits: HitBatch, world, smooth: bool) -> SurfaceBatch:
    """The frame of every ray that hit something."""
    index = np.flatnonzero(hits.inst >= 0)
    k = index.size
    frames = SurfaceBatch(index, np.empty((k, 3)), np.empty((k, 3)), np.empty((k, 3)),
                          np.empty((k, 3)), np.empty(k, np.int32), np.empty(k),
                          np.empty(k, np.bool_))
    mt = world.meshes
    _frame_kernel(index, rays.origin, rays.direction, hits.t, hits.inst, hits.prim,
                  hits.b1, hits.b2, world.inst_type, world.inst_mesh, world.inst_material,
                  world.object_from_world, world.normal_from_object, world.world_from_object,
                  mt.vertices, mt.triangles, mt.tri_offset, mt.corner_normals, smooth,
                  world.inst_params, frames.p, frames.n, frames.ng, frames.wo, frames.material, frames.scale,
                  frames.entering)
    return frames
