"""CSG: where a ray crosses the surface of a boolean of solids (gr.csg).

A tree's primitives are closed solids (a plane is one of zero thickness). Along the
whole line of the ray, each primitive's crossings (shapes/*: `*_hits`, ascending, an
even number) are gathered and sorted, and the line is swept from t = -inf, where the
point is outside everything, keeping a bitmask of the primitives it is inside: each
crossing flips its primitive's bit. Whether the point is inside the solid is the
tree evaluated on that mask (`contains`), so membership is decided by crossing
parity, never by how many ENTER or EXIT events came before: a ray that starts inside
an operand (a camera in the solid, a ray spawned on its surface) is handled like any
other, since crossings behind the origin count too (NUMERICS.md §6.3).

Crossings closer together than τ = CSG_TAU · (|o|∞ + |t| |d|∞) form one cluster,
treated as a single point (regularised booleans, NUMERICS.md §6.1): the solid's
state is compared before and after the whole cluster, so flush faces (a cutter level
with a face, two boxes side by side) neither flicker nor leave slivers, and a
tangent graze (a double root) or a plane's crossing enters and leaves at once. A
cluster where the point is outside the solid on both sides may still be on a
two-sided sheet, as a plane alone is: the primitives it enters and leaves at once
(a plane, a graze) are sheets, kept through the tree by `evaluate` (a plane in a
union, the disc a ball cuts from a plane; a subtracted plane cuts nothing). Two
solids that only touch have an empty intersection.

docs/csg.md explains the choices and how they are tested.
"""
import math

from .bvh import _new_stack_f64, _new_stack_i32
from .jit import scalar
from .scene.nodes import BOX, CONE, CYLINDER, PLANE, SPHERE, TORUS
from .shapes.box import box_hits
from .shapes.cone import cone_hits
from .shapes.cylinder import cylinder_hits
from .shapes.plane import plane_hits
from .shapes.sphere import sphere_hits
from .shapes.torus import torus_hits
from .shapes.transform import to_object

INF = math.inf
UNION, INTERSECTION, DIFFERENCE = -1, -2, -3
ENTERS, LEAVES, SHEET = 1, -1, 0  # which way a crossing goes
CSG_OPCODE = {"u": UNION, "i": INTERSECTION, "d": DIFFERENCE}
# a hit on a CSG solid names the primitive hit and its part: prim = instance·8 + part
PART_SLOTS = 8
# crossings closer than this, relative to the size of o + t d, are one point: some
# thousands of times their rounding error (NUMERICS.md §6.1: above ~1e3 u), so that
# walls of 1e-6 stay walls when seen from 1e4 away
CSG_TAU = 1e-12


@scalar
def primitive_hits(kind, params, ofw, i, ox, oy, oz, dx, dy, dz):
    """Every crossing of the world-space line o + t d with primitive instance i:
    (n, t0..t3, part0..part3), ascending (the `*_hits` of shapes/)."""
    px, py, pz, qx, qy, qz = to_object(ofw, i, ox, oy, oz, dx, dy, dz)
    if kind == SPHERE:
        return sphere_hits(px, py, pz, qx, qy, qz)
    if kind == BOX:
        return box_hits(px, py, pz, qx, qy, qz)
    if kind == CYLINDER:
        return cylinder_hits(px, py, pz, qx, qy, qz, params[i, 0], params[i, 1])
    if kind == CONE:
        return cone_hits(px, py, pz, qx, qy, qz)
    if kind == TORUS:
        return torus_hits(px, py, pz, qx, qy, qz, params[i, 0])
    if kind == PLANE:
        return plane_hits(px, py, pz, qx, qy, qz)
    return 0, INF, INF, INF, INF, -1, -1, -1, -1


@scalar
def evaluate(program, first, last, interior, sheet):
    """The tree program[first:last] (postfix) at a point: (inside, on a sheet), given
    the bitmasks of its primitives (numbered in program order) that the point is
    inside (`interior`) and that are of zero thickness there (`sheet`: a plane's
    crossing, a graze). The operands are two stacks of bits in two integers, the tops
    in bit 0. Inside: a | b, a & b, a & ~b. Sheets: a union keeps both operands'; an
    intersection those inside the other's interior (and two coinciding sheets); a − b
    a's outside b's interior, and none of b's: they cut nothing, as in regularised
    booleans. A sheet shows where the solid's interior does not cover it."""
    inner = 0
    thin = 0
    leaf = 0
    for k in range(first, last):
        code = program[k]
        if code >= 0:
            inner = (inner << 1) | ((interior >> leaf) & 1)
            thin = (thin << 1) | ((sheet >> leaf) & 1)
            leaf += 1
            continue
        ib, ia = inner & 1, (inner >> 1) & 1
        sb, sa = thin & 1, (thin >> 1) & 1
        inner >>= 2
        thin >>= 2
        if code == UNION:  # (a sheet inside the other's interior stays inside the solid's)
            i, s = ia | ib, sa | sb
        elif code == INTERSECTION:
            i, s = ia & ib, (sa & ib) | (sb & ia) | (sa & sb)
        else:
            i, s = ia & (1 - ib), sa & (1 - ib)
        inner = (inner << 1) | i
        thin = (thin << 1) | s
    return inner & 1, (thin & 1) & (1 - (inner & 1))


@scalar
def contains(program, first, last, inside):
    """Is a point in the tree, given `inside`, the bitmask of the primitives it is in?"""
    return evaluate(program, first, last, inside, 0)[0]


@scalar
def csg_hit(inst_type, ofw, params, program, first, last, ox, oy, oz, dx, dy, dz,
            t_from, t_max):
    """The first crossing of the ray with the surface of the CSG tree program[first:last]
    in (t_from, t_max): (t, prim, side, primitive tests), prim = the primitive's
    instance · PART_SLOTS + its part, side ENTERS, LEAVES or SHEET; (inf, -1, SHEET,
    tests) if none."""
    ts = _new_stack_f64()      # crossings, ascending
    codes = _new_stack_i32()   # their primitive (number in the tree) · PART_SLOTS + part
    leaf_inst = _new_stack_i32()
    ne, leaves = 0, 0
    for k in range(first, last):
        i = program[k]
        if i < 0:
            continue
        leaf_inst[leaves] = i
        n, t0, t1, t2, t3, k0, k1, k2, k3 = primitive_hits(inst_type[i], params, ofw, i,
                                                            ox, oy, oz, dx, dy, dz)
        for j in range(n):
            t = t0 if j == 0 else (t1 if j == 1 else (t2 if j == 2 else t3))
            part = k0 if j == 0 else (k1 if j == 1 else (k2 if j == 2 else k3))
            p = ne  # insertion: the lists are short
            while p > 0 and ts[p - 1] > t:
                ts[p] = ts[p - 1]
                codes[p] = codes[p - 1]
                p -= 1
            ts[p] = t
            codes[p] = leaves * PART_SLOTS + part
            ne += 1
        leaves += 1
    size_o = max(abs(ox), abs(oy), abs(oz))
    size_d = max(abs(dx), abs(dy), abs(dz))
    inside = 0       # the primitives the point is in
    was = 0          # is it in the solid
    e = 0
    while e < ne and ts[e] < t_max:
        f = e + 1    # the cluster: crossings within τ of the one before
        while f < ne and ts[f] - ts[f - 1] <= CSG_TAU * (size_o + abs(ts[f]) * size_d):
            f += 1
        before = inside
        surface = -1  # the crossing where the solid's state last changed
        now = was
        for j in range(e, f):
            inside ^= 1 << (codes[j] // PART_SLOTS)
            v = contains(program, first, last, inside)
            if v != now:
                surface, now = j, v
        side = ENTERS if now == 1 else LEAVES
        if now == was:
            surface = -1
        if now == 0 and was == 0:
            # a sheet: primitives the cluster enters and leaves at once (a plane, a graze)
            paired = 0
            for j in range(e, f):
                paired |= 1 << (codes[j] // PART_SLOTS)
            paired &= ~(before ^ inside)
            if paired & ~before and evaluate(program, first, last, before & inside,
                                             paired & ~before)[1]:
                for j in range(e, f):
                    if (paired >> (codes[j] // PART_SLOTS)) & 1:
                        surface, side = j, SHEET
                        break
        was = now
        if surface >= 0 and ts[surface] > t_from:
            if ts[surface] >= t_max:
                break
            c = codes[surface]
            return (ts[surface], leaf_inst[c // PART_SLOTS] * PART_SLOTS + c % PART_SLOTS,
                    side, leaves)
        e = f
    return INF, -1, SHEET, leaves
