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

from ..csg import CSG_TAU, PART_SLOTS
from ..jit import inline_scalar, kernel, scalar
from ..scene.nodes import BOX, CONE, CSG, CYLINDER, MESH, PLANE, SPHERE, TORUS
from ..shapes.box import box_normal
from ..shapes.cone import cone_normal
from ..shapes.cylinder import BOTTOM, TOP, cylinder_normal
from ..shapes.plane import plane_normal
from ..shapes.torus import torus_normal
from ..render.records import HitBatch, RayBatch, SurfaceBatch

# Every hit point is re-projected onto its primitive's surface in object space and taken
# back to world space; spawned rays then start this many units of rounding (u = 2^-53)
# of that point's coordinates off it, a bound on its error (pbrt-v4's, §6.8.6: γ5 for
# the re-projection, γ3 for the transform, with a wide margin).
SPAWN_ULPS = 64.0
# From a CSG solid, at least this far relative to the point's size or the incoming ray's
# reach: beyond the cluster of crossings that the incoming ray's `csg_hit` merged with
# the one it reports (each within CSG_TAU of that size of the one before), so that the
# spawned ray's sweep, which measures by its own smaller size, does not find them ahead
# (16: clusters up to 16 τ deep, such as a ladder of faces each within τ of the next;
# tests/shading/test_surface.py's ladder, 10-12 τ deep, fails at 10)
CSG_SPAWN = 16 * CSG_TAU
U = 2.0 ** -53


@scalar
def _normalise(x, y, z):
    s = math.sqrt(x * x + y * y + z * z)
    if s == 0.0:
        return 0.0, 0.0, 0.0
    return x / s, y / s, z / s


@scalar
def keep_reflection_above(nx, ny, nz, gx, gy, gz, wx, wy, wz):
    """The shading normal n, tilted where the mirror direction of wo about it would
    rise less than t = min(0.9 wo·g, 0.01) above the surface (g the unit geometric
    normal, n and g facing the unit wo). A bumped or interpolated normal can lean so
    far that this mirror ray runs into the surface it leaves, which shows as a dark rim
    at silhouettes. The normal returned is then the one whose mirror direction keeps
    the azimuth of the first but rises exactly t: the half vector of wo and that
    direction (the older Cycles and EEVEE rule, "lift the mirror direction, take the
    bisector", with the lift exact; today's Cycles `ensure_valid_reflection` keeps the
    normal in the plane of n and g instead, by a quadratic, which turns the azimuth);
    g itself where rounding leaves that normal's mirror ray below t/2.
    docs/rendering.md, "Shading normals and mirror rays"."""
    c = nx * wx + ny * wy + nz * wz
    rx, ry, rz = 2.0 * c * nx - wx, 2.0 * c * ny - wy, 2.0 * c * nz - wz
    height = rx * gx + ry * gy + rz * gz
    t = min(0.9 * (wx * gx + wy * gy + wz * gz), 0.01)
    if height >= t:
        return nx, ny, nz
    ax, ay, az = rx - height * gx, ry - height * gy, rz - height * gz  # its azimuth
    length = math.sqrt(ax * ax + ay * ay + az * az)
    if length == 0.0:  # straight into the surface: lean the way n leans
        along = nx * gx + ny * gy + nz * gz
        ax, ay, az = nx - along * gx, ny - along * gy, nz - along * gz
        length = math.sqrt(ax * ax + ay * ay + az * az)
        if length == 0.0:
            return gx, gy, gz
    side = math.sqrt(max(0.0, 1.0 - t * t)) / length
    mx = wx + t * gx + side * ax
    my = wy + t * gy + side * ay
    mz = wz + t * gz + side * az
    m = math.sqrt(mx * mx + my * my + mz * mz)
    if m == 0.0:
        return gx, gy, gz
    mx, my, mz = mx / m, my / m, mz / m
    # wo and the new direction nearly opposite (a grazing wo): their sum lost digits to
    # cancellation, about u / wo·g; should the mirror ray dip below t/2, g will do
    c = mx * wx + my * wy + mz * wz
    if (2.0 * c * mx - wx) * gx + (2.0 * c * my - wy) * gy + (2.0 * c * mz - wz) * gz < 0.5 * t:
        return gx, gy, gz
    return mx, my, mz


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
def reproject(kind, part, x, y, z, a, b, b1, b2, vertices, triangles, k):
    """The object point (x, y, z) of a hit moved onto the primitive's surface exactly
    (to rounding): the sphere's point over its length, the box face's or the plane's
    coordinate set, a cylinder or cone wall's point moved radially to ρ(z) or a cap's
    z set, a torus point to the tube's radius from the nearest point of the centre
    circle, a mesh triangle's point from its barycentrics. a and b are the instance's
    shape parameters (World.inst_params[i, :2]: a cylinder's radii, a torus's tube)."""
    if kind == SPHERE:
        r = math.sqrt(x * x + y * y + z * z)
        return x / r, y / r, z / r
    if kind == BOX:
        axis, value = part // 2, (1.0 if part % 2 == 1 else 0.0)
        return ((value if axis == 0 else x), (value if axis == 1 else y),
                (value if axis == 2 else z))
    if kind == PLANE:
        return x, 0.0, z
    if kind == TORUS:  # onto the tube around the nearest point of the centre circle
        rho = math.hypot(x, y)
        d = math.hypot(rho - 1.0, z)
        if rho == 0.0 or d == 0.0:
            return x, y, z
        if rho >= 1.0:  # the new distance from the axis, 1 + a (ρ − 1)/d
            f = (1.0 + a * (rho - 1.0) / d) / rho
        else:  # ... = (d − a(1 − ρ))/d without its cancellation near the hole of a fat tube
            e = 1.0 - rho
            f = (e * e * (1.0 - a) * (1.0 + a) + z * z) / (d * (d + a * e)) / rho
        return x * f, y * f, a * z / d
    if kind == CYLINDER or kind == CONE:
        if kind == CONE:
            a, b = 0.0, 1.0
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
    va, vb, vc = triangles[k, 0], triangles[k, 1], triangles[k, 2]
    b0 = 1.0 - b1 - b2
    return (b0 * vertices[va, 0] + b1 * vertices[vb, 0] + b2 * vertices[vc, 0],
            b0 * vertices[va, 1] + b1 * vertices[vb, 1] + b2 * vertices[vc, 1],
            b0 * vertices[va, 2] + b1 * vertices[vb, 2] + b2 * vertices[vc, 2])


@inline_scalar  # (it takes arrays: see rtpy/jit.py)
def spawn_point(kind, part, ofw, wfo, params, i, px, py, pz, b1, b2, vertices, triangles, k,
                gx, gy, gz, in_csg, reach):
    """Where rays spawned at the hit p start from: (the hit moved onto its primitive's
    surface, in world space; how far off it along the unit normal g they start).
    i is the instance of World.object_from_world (ofw), world_from_object (wfo) and
    inst_params (params); k a mesh hit's triangle (tri_offset + prim); reach the
    incoming ray's |o|∞ + t |d|∞, the size its CSG clusters were measured by.

    The offset is SPAWN_ULPS u of a bound on the point's rounding along g,
    Σ_c |g_c| (Σ_j |wfo_cj x_j| + |wfo_c3|) for the object point x, and at least of the
    point's size (so that a coordinate that came out exact, like a plane's y = 0, still
    leaves the surface, and a solid texture reads inside); on a CSG solid at least
    CSG_SPAWN of that size or of the reach, whichever is larger: the incoming ray took
    faces within CSG_TAU · reach of each other for one, and the spawned ray must start
    beyond all of them."""
    o = ofw
    x = o[i, 0, 0] * px + o[i, 0, 1] * py + o[i, 0, 2] * pz + o[i, 0, 3]
    y = o[i, 1, 0] * px + o[i, 1, 1] * py + o[i, 1, 2] * pz + o[i, 1, 3]
    z = o[i, 2, 0] * px + o[i, 2, 1] * py + o[i, 2, 2] * pz + o[i, 2, 3]
    x, y, z = reproject(kind, part, x, y, z, params[i, 0], params[i, 1], b1, b2, vertices,
                        triangles, k)
    w = wfo
    px = w[i, 0, 0] * x + w[i, 0, 1] * y + w[i, 0, 2] * z + w[i, 0, 3]
    py = w[i, 1, 0] * x + w[i, 1, 1] * y + w[i, 1, 2] * z + w[i, 1, 3]
    pz = w[i, 2, 0] * x + w[i, 2, 1] * y + w[i, 2, 2] * z + w[i, 2, 3]
    ax, ay, az = abs(x), abs(y), abs(z)
    if kind == TORUS:  # its roots are good to about u of its size (1) wherever the point
        ax, ay, az = max(ax, 1.0), max(ay, 1.0), max(az, 1.0)  # lies, the hole's wall too
    error = (abs(gx) * (abs(w[i, 0, 0]) * ax + abs(w[i, 0, 1]) * ay + abs(w[i, 0, 2]) * az + abs(w[i, 0, 3]))
             + abs(gy) * (abs(w[i, 1, 0]) * ax + abs(w[i, 1, 1]) * ay + abs(w[i, 1, 2]) * az + abs(w[i, 1, 3]))
             + abs(gz) * (abs(w[i, 2, 0]) * ax + abs(w[i, 2, 1]) * ay + abs(w[i, 2, 2]) * az + abs(w[i, 2, 3])))
    size = max(abs(px), abs(py), abs(pz))
    offset = SPAWN_ULPS * U * max(error, size)
    if in_csg:
        offset = max(offset, CSG_SPAWN * max(size, reach))
    return px, py, pz, offset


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
        k = tri_offset[inst_mesh[i]] + part if kind == MESH else 0
        reach = 0.0  # (only a CSG solid's offset needs the ray's reach)
        if in_csg:
            reach = (max(abs(origin[r, 0]), abs(origin[r, 1]), abs(origin[r, 2]))
                     + t[r] * max(abs(dx), abs(dy), abs(dz)))
        px, py, pz, offset = spawn_point(kind, part, ofw, wfo, params, i, px, py, pz,
                                         b1[r], b2[r], vertices, triangles, k, gx, gy, gz,
                                         in_csg, reach)
        scale[s] = offset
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
                          np.empty(k, np.bool_), hits.inst[index])
    mt = world.meshes
    _frame_kernel(index, rays.origin, rays.direction, hits.t, hits.inst, hits.prim,
                  hits.b1, hits.b2, world.inst_type, world.inst_mesh, world.inst_material,
                  world.object_from_world, world.normal_from_object, world.world_from_object,
                  mt.vertices, mt.triangles, mt.tri_offset, mt.corner_normals, smooth,
                  world.inst_params, frames.p, frames.n, frames.ng, frames.wo, frames.material, frames.scale,
                  frames.entering)
    return frames
