"""Intersection stages: the closest hit of each ray, and any hit for shadow rays.

Two levels of BVH: each ray walks a BVH over the instances' world bounds (all
instances, one by one, with -n); at a leaf it moves into the instance's object
space and meets its canonical primitive there, a mesh through its own BVH. t is
the same in both spaces because the direction is transformed without
normalising. Closest hit and shadow rays share one traversal (`trace_ray`);
shadow rays stop at their first hit. Counters per ray feed the statistics.
"""
import math

import numpy as np
from numba import prange

from ..csg import csg_hit
from ..jit import inline_scalar, kernel, scalar
from ..scene.nodes import BOX, CONE, CSG, CYLINDER, MESH, PLANE, SPHERE, TORUS
from ..shapes.box import intersect_box
from ..shapes.cone import intersect_cone
from ..shapes.cylinder import intersect_cylinder
from ..shapes.plane import intersect_plane
from ..shapes.sphere import intersect_sphere
from ..shapes.torus import intersect_torus
from ..shapes.transform import to_object
from ..bvh import (LEAF_BITS, PACKET, TIE_WIDEN, TIES_LOSE, TIES_WIN, _coherent,
                   _new_stack_f64, _new_stack_i32,
                   _packet_step, _packet_walk, _pop_masked, _rays_to_trace, _setup_box_record,
                   _setup_record, _slab, _slab_setup, mesh_any, mesh_any_brute, mesh_closest,
                   mesh_closest_brute)
from .records import HitBatch, RayBatch

INF = math.inf


@inline_scalar
def intersect_shape(kind, params, i, px, py, pz, qx, qy, qz, t_max):
    """Nearest hit (t, part) in (0, t_max) of instance i, a canonical primitive other
    than a mesh, with the ray (p, q) already in its object space. The part is the face
    of a box or plane, the side or cap of a cylinder or cone, so the normal needs no
    recomputation."""
    if kind == SPHERE:
        return intersect_sphere(px, py, pz, qx, qy, qz, t_max), 0
    if kind == BOX:
        return intersect_box(px, py, pz, qx, qy, qz, t_max)
    if kind == CYLINDER:
        return intersect_cylinder(px, py, pz, qx, qy, qz, params[i, 0], params[i, 1], t_max)
    if kind == CONE:
        return intersect_cone(px, py, pz, qx, qy, qz, t_max)
    if kind == TORUS:
        return intersect_torus(px, py, pz, qx, qy, qz, params[i, 0], t_max)
    if kind == PLANE:
        return intersect_plane(px, py, pz, qx, qy, qz, t_max)
    return INF, -1


@inline_scalar
def intersect_instance(geometry, use_bounds, first_hit, i, ox, oy, oz, dx, dy, dz, t_max,
                       ties_win, t_cull):
    """Nearest hit of instance i in (0, t_max), or at t_max too when `ties_win`:
    (t, prim, b1, b2, box tests, primitive tests, t_cull). prim is the part hit
    (`intersect_shape`) or the triangle of a mesh, which walks its own BVH (every
    triangle with -n), culling boxes beyond t_cull (t_max plus the error bound of the
    hit that set it; returned for the hit found: `bvh.mesh_closest`). A shape other
    than a mesh may also return a hit a few ulps beyond t_max (its test is given a
    limit widened for ties); `_takes` sorts it out."""
    inst_type, inst_mesh, ofw = geometry[0], geometry[1], geometry[2]
    node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset = geometry[6:12]
    px, py, pz, qx, qy, qz = to_object(ofw, i, ox, oy, oz, dx, dy, dz)
    if inst_type[i] != MESH:
        t, part = intersect_shape(inst_type[i], geometry[12], i, px, py, pz, qx, qy, qz,
                                  t_max * TIE_WIDEN)
        return t, part, 0.0, 0.0, 0, 1, (t if t < INF else t_cull)
    mesh = inst_mesh[i]
    if first_hit:  # any triangle will do; t = 0 stands for "somewhere before t_max"
        if use_bounds:
            hit, boxes, tests = mesh_any(node_bounds, node_child, tri_verts, tri_index,
                                         node_offset, tri_offset, mesh, px, py, pz, qx, qy, qz, t_max)
        else:
            hit, boxes, tests = mesh_any_brute(node_bounds, node_child, tri_verts, tri_index,
                                               node_offset, tri_offset, mesh, px, py, pz, qx, qy, qz,
                                               t_max)
        return (0.0 if hit else INF), -1, 0.0, 0.0, boxes, tests, t_cull
    if use_bounds:
        return mesh_closest(node_bounds, node_child, tri_verts, tri_index, node_offset,
                            tri_offset, mesh, px, py, pz, qx, qy, qz, t_max, ties_win, t_cull)
    return mesh_closest_brute(node_bounds, node_child, tri_verts, tri_index, node_offset,
                              tri_offset, mesh, px, py, pz, qx, qy, qz, t_max, ties_win, t_cull)


def instances_left(inst: np.ndarray, inst_type: np.ndarray, outward: np.ndarray) -> np.ndarray:
    """For rays spawned at hits on instances `inst` (int32), going to the outside of the
    solid where `outward`: the instance each cannot meet again, -1 where it may. A
    plane's line crosses it once, whichever the side; a convex solid (a sphere, box,
    capped cylinder or cone, under any affine map) lies behind the plane tangent at the
    point, which a ray that leaves outward (from its offset origin) never crosses again.
    The tracer need not test that instance (`trace_ray`'s `leaves`): no test that could
    only confirm a miss, and no self-hit (docs/rendering.md, "Intersection")."""
    left = np.empty(inst.size, np.int32)
    _instances_left(inst, inst_type, outward, left)
    return left


@inline_scalar
def instance_left(i, kind, outward):
    """`instances_left` for one ray: i, of that kind, or -1."""
    convex = kind == SPHERE or kind == BOX or kind == CYLINDER or kind == CONE
    return i if kind == PLANE or (outward and convex) else -1


@kernel
def _instances_left(inst, inst_type, outward, left):
    for s in prange(inst.shape[0]):
        left[s] = instance_left(inst[s], inst_type[inst[s]], outward[s])


@inline_scalar
def _takes(t, i, best_t, best_i):
    """Does a hit at t on instance i replace the closest so far (best_t, best_i)? The
    nearer does; at equal t, the lower instance (docs/bvh.md, "Ties"), and none at
    exactly the ray's t_max (best_i = -1: no hit yet)."""
    return t < best_t or (t == best_t and t < INF and i < best_i)


@inline_scalar
def _push_children(bounds, child, node, nx, ny, nz, ox, oy, oz, ix, iy, iz, t_max,
                   stack_ref, stack_t, sp):
    """Push the children of a wide node that the ray enters before t_max, the
    nearest last (so it is popped first). Returns the new stack size."""
    base = sp
    for j in range(bounds.shape[2]):
        tn = _slab(bounds, node, j, nx, ny, nz, 3 - nx, 5 - ny, 7 - nz, ox, oy, oz, ix, iy, iz, t_max)
        if tn < INF:
            p = sp
            while p > base and stack_t[p - 1] < tn:  # insertion: farther entries below
                stack_t[p] = stack_t[p - 1]
                stack_ref[p] = stack_ref[p - 1]
                p -= 1
            stack_t[p] = tn
            stack_ref[p] = child[node, j]
            sp += 1
    return sp


@scalar
def trace_ray(geometry, use_bounds, first_hit, leaves, ox, oy, oz, dx, dy, dz, t_max):
    """(t, instance, prim, b1, b2, box tests, primitive tests) of the closest hit
    in (0, t_max), or with `first_hit` of any hit (shadow rays: t is then only
    known to be below t_max). instance = -1 on a miss. The instance `leaves` (-1:
    none) is not tested: the ray left it where it cannot meet it again
    (`instances_left`).

    With bounds, the ray walks the top-level BVH over the instances' world
    bounds (near child first, subtrees beyond the closest hit skipped); with -n
    it tries every instance."""
    # geometry[1]: the mesh ids, then the CSG programs (World.mesh_or_program)
    inst_type, inst_mesh, ofw, top_bounds, top_child, top_order = geometry[:6]
    params = geometry[12]
    best_t, best_i, best_prim, best_b1, best_b2 = t_max, -1, -1, 0.0, 0.0
    t_cull = t_max  # boxes beyond it are skipped: best_t plus its error bound (bvh.mesh_closest)
    box_tests, prim_tests = 0, 0
    n = top_order.shape[0]  # the scene's instances (CSG primitives come after them)
    ix, iy, iz, nx, ny, nz, _, _, _ = _slab_setup(dx, dy, dz)
    stack_ref, stack_t = _new_stack_i32(), _new_stack_f64()
    sp, first, count = 0, 0, 0
    if not use_bounds:  # -n: one pass over all instances, as if they were one leaf
        count = n
    elif n > 0:  # the root of the top-level BVH
        stack_ref[0], stack_t[0], sp = 0, 0.0, 1
    while True:
        for k in range(first, first + count):
            i = top_order[k] if use_bounds else k
            if i == leaves:
                continue
            if inst_type[i] == CSG:  # here, not in intersect_instance: docs/csg.md, "Cost"
                t, prim, _, tests = csg_hit(inst_type, ofw, params, inst_mesh, inst_mesh[i],
                                            inst_mesh[i] + int(params[i, 0]), ox, oy, oz,
                                            dx, dy, dz, 0.0, best_t * TIE_WIDEN)
                b1, b2, boxes, cull = 0.0, 0.0, 0, (t if t < INF else t_cull)
            else:
                t, prim, b1, b2, boxes, tests, cull = intersect_instance(
                    geometry, use_bounds, first_hit, i, ox, oy, oz, dx, dy, dz, best_t,
                    i < best_i, t_cull)
            box_tests += boxes
            prim_tests += tests
            if (t < best_t) if first_hit else _takes(t, i, best_t, best_i):
                best_t, best_i, best_prim, best_b1, best_b2, t_cull = t, i, prim, b1, b2, cull
                if first_hit:
                    return best_t, best_i, best_prim, best_b1, best_b2, box_tests, prim_tests
        count = 0
        # the next leaf: pop until one comes up, opening inner nodes on the way
        while sp > 0 and count == 0:
            sp -= 1
            if stack_t[sp] >= t_cull * TIE_WIDEN:
                continue
            ref = stack_ref[sp]
            if ref >= 0:
                box_tests += top_bounds.shape[2]
                sp = _push_children(top_bounds, top_child, ref, nx, ny, nz, ox, oy, oz,
                                    ix, iy, iz, t_cull, stack_ref, stack_t, sp)
            else:
                first, count = (~ref) >> LEAF_BITS, ((~ref) & ((1 << LEAF_BITS) - 1)) + 1
        if count == 0:
            break
    if best_i < 0:
        best_t = INF
    return best_t, best_i, best_prim, best_b1, best_b2, box_tests, prim_tests


@scalar
def trace_packet(geometry, first_hit, origin, direction, t_max, leaves, r0, t, inst, prim,
                 b1, b2, box_tests, prim_tests):
    """`trace_ray` for the PACKET rays r0.. of a batch at once, when they leave one
    point or nearby points in nearly one direction (`bvh._coherent`; camera rays: the
    samples of one pixel, or neighbouring pixels; shadow rays: the samples of one
    point to a plane light, or neighbouring points to one light). One walk of the
    top-level tree as in the mesh packets of bvh.py (docs/bvh.md, "Ray packets"): a
    node is opened when any ray enters it and remembers which did; those rays meet
    the instances of a leaf, and a mesh walks its own tree once for them, each moved
    into its object space. Same hits as `trace_ray`, ties included (`_takes`). With
    `first_hit`, a ray leaves the packet at its first hit (t = 0 then stands for
    "somewhere before t_max", as in `trace_ray`), and the walk ends when all have hit.
    Box tests count for every ray of the packet (all four are tested at each node it
    visits); primitive tests only for the rays that met the primitive. Ray r does not
    test the shape leaves[r] (-1: none; never a mesh: `instances_left`)."""
    inst_type, inst_mesh, ofw, top_bounds, top_child, top_order = geometry[:6]
    node_bounds, node_child, tri_verts, tri_index, node_offset, tri_offset = geometry[6:12]
    params = geometry[12]
    f = _new_stack_f64()    # world-space records of the rays (bvh._setup_box_record), ...
    g = _new_stack_i32()
    fo = _new_stack_f64()   # ... and the same rays in a mesh instance's object space
    go = _new_stack_i32()
    st_ref = _new_stack_i32()
    st_t = _new_stack_f64()
    st_mask = _new_stack_i32()
    for q in range(PACKET):
        r = r0 + q
        _setup_box_record(f, g, 16 * q, origin[r, 0], origin[r, 1], origin[r, 2],
                          direction[r, 0], direction[r, 1], direction[r, 2], t_max[r])
        inst[r] = -1
        prim[r] = -1
        b1[r] = 0.0
        b2[r] = 0.0
        prim_tests[r] = 0
    n_box = 0
    sp = 0
    ref = 0  # the root
    active = _rays_to_trace(t_max, r0)
    todo = active
    hit = 0  # with first_hit: the rays done
    found = top_order.shape[0] > 0 and active != 0
    while found:
        if ref >= 0:
            n_box += 4
            entered, ref, active, sp = _packet_step(top_bounds, top_child, ref, f, g, active,
                                                    st_t, st_ref, st_mask, sp, False)
            if entered:
                continue
        else:
            first = (~ref) >> LEAF_BITS
            for k in range(first, first + ((~ref) & ((1 << LEAF_BITS) - 1)) + 1):
                i = top_order[k]
                if inst_type[i] == MESH:
                    for q in range(PACKET):
                        r = r0 + q
                        px, py, pz, qx, qy, qz = to_object(
                            ofw, i, origin[r, 0], origin[r, 1], origin[r, 2],
                            direction[r, 0], direction[r, 1], direction[r, 2])
                        _setup_record(fo, go, 16 * q, px, py, pz, qx, qy, qz, f[16 * q + 12])
                        fo[16 * q + 15] = f[16 * q + 15]
                        go[16 * q + 9] = TIES_WIN if i < inst[r] else TIES_LOSE
                    boxes, blocked = _packet_walk(node_bounds, node_child, tri_verts, tri_index,
                                                  node_offset, tri_offset, inst_mesh[i], fo, go,
                                                  active, first_hit, False)
                    n_box += boxes
                    for q in range(PACKET):
                        r = r0 + q
                        b = 16 * q
                        prim_tests[r] += go[b + 13]
                        if first_hit and (blocked >> q) & 1:
                            f[b + 12] = 0.0
                            f[b + 15] = 0.0
                            inst[r] = i
                            hit |= 1 << q
                        elif not first_hit and go[b + 9] >= 0:  # closer than the closest so far
                            f[b + 12] = fo[b + 12]
                            f[b + 15] = fo[b + 15]
                            inst[r] = i
                            prim[r] = tri_index[go[b + 9]]
                            b1[r] = fo[b + 13]
                            b2[r] = fo[b + 14]
                    active &= ~hit
                    continue
                for q in range(PACKET):
                    r = r0 + q
                    if not (active >> q) & 1 or i == leaves[r]:
                        continue
                    b = 16 * q
                    if inst_type[i] == CSG:
                        tq, pq, _, tests = csg_hit(inst_type, ofw, params, inst_mesh, inst_mesh[i],
                                                   inst_mesh[i] + int(params[i, 0]), origin[r, 0],
                                                   origin[r, 1], origin[r, 2], direction[r, 0],
                                                   direction[r, 1], direction[r, 2], 0.0,
                                                   f[b + 12] * TIE_WIDEN)
                    else:
                        px, py, pz, qx, qy, qz = to_object(
                            ofw, i, origin[r, 0], origin[r, 1], origin[r, 2],
                            direction[r, 0], direction[r, 1], direction[r, 2])
                        tq, pq = intersect_shape(inst_type[i], params, i, px, py, pz, qx, qy, qz,
                                                 f[b + 12] * TIE_WIDEN)
                        tests = 1
                    prim_tests[r] += tests
                    if (tq < f[b + 12]) if first_hit else _takes(tq, i, f[b + 12], inst[r]):
                        f[b + 12] = 0.0 if first_hit else tq
                        f[b + 15] = f[b + 12]
                        inst[r] = i
                        prim[r] = pq
                        b1[r] = 0.0
                        b2[r] = 0.0
                        if first_hit:
                            hit |= 1 << q
                            active &= ~hit
            if first_hit and hit == todo:
                break
        found, ref, active, sp = _pop_masked(st_t, st_ref, st_mask, sp, f)
        active &= ~hit  # (a popped entry still holds a ray looking: `_pop_masked`)
    for q in range(PACKET):
        r = r0 + q
        t[r] = f[16 * q + 12] if inst[r] >= 0 else INF
        box_tests[r] = n_box


@inline_scalar
def packets_apply(geometry, use_bounds):
    """May rays go four at a time through `trace_packet`? With bounds (not -n), and where
    both trees, the top level and the meshes', are 4 wide."""
    return use_bounds and geometry[3].shape[2] == PACKET and geometry[6].shape[2] == PACKET


@kernel
def _trace_kernel(origin, direction, t_max, leaves, geometry, use_bounds, first_hit,
                  t, inst, prim, b1, b2, box_tests, prim_tests):
    """The closest hit of every ray, or with `first_hit` any hit (shadow rays); ray r
    does not test instance leaves[r] (`RayBatch.leaves`)."""
    n = origin.shape[0]
    packets = packets_apply(geometry, use_bounds)  # rays from one or nearby points
    for grp in prange((n + PACKET - 1) // PACKET):
        r0 = grp * PACKET
        if packets and r0 + PACKET <= n and _coherent(origin, direction, t_max, r0):
            trace_packet(geometry, first_hit, origin, direction, t_max, leaves, r0, t, inst,
                         prim, b1, b2, box_tests, prim_tests)
            continue
        for r in range(r0, min(r0 + PACKET, n)):
            (t[r], inst[r], prim[r], b1[r], b2[r], box_tests[r], prim_tests[r]) = trace_ray(
                geometry, use_bounds, first_hit, leaves[r], origin[r, 0], origin[r, 1],
                origin[r, 2], direction[r, 0], direction[r, 1], direction[r, 2], t_max[r])


def intersect_closest(rays: RayBatch, geometry: tuple, use_bounds: bool) -> tuple[HitBatch, int, int]:
    """The closest hit of every ray, with the batch's box and primitive test counts."""
    return _trace(rays, geometry, use_bounds, False)


def intersect_any(rays: RayBatch, geometry: tuple, use_bounds: bool) -> tuple[np.ndarray, int, int]:
    """Whether anything blocks each ray before its t_max: the shadow-ray query over a
    stored batch. The renderer's shadow rays are made and traced in one kernel instead
    (`shading/lights.py: cast_shadow_rays`, through the same `trace_packet` and
    `trace_ray`); tests check that against this, with -n."""
    hits, box_tests, prim_tests = _trace(rays, geometry, use_bounds, True)
    return hits.inst >= 0, box_tests, prim_tests


def _trace(rays: RayBatch, geometry: tuple, use_bounds: bool, first_hit: bool):
    n = rays.size
    hits = HitBatch.empty(n)
    box_tests, prim_tests = np.zeros(n, np.int64), np.zeros(n, np.int64)
    _trace_kernel(rays.origin, rays.direction, rays.t_max, rays.leaves, geometry, use_bounds,
                  first_hit, hits.t, hits.inst, hits.prim, hits.b1, hits.b2, box_tests, prim_tests)
    return hits, int(box_tests.sum()), int(prim_tests.sum())
