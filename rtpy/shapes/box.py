"""The unit cube [0, 1]³ (gr.cube; gr.nh_box folds corner and size into its
instance matrix).

Slab test: for each axis the ray is inside the slab for t between
(0 - o_i)/d_i and (1 - o_i)/d_i. An axis with d_i = 0 is decided by o_i alone
(inside or not); for every other the two quotients are divided, not multiplied by
1/d_i: a subnormal d_i has 1/d_i = inf, and an origin on the slab's plane would
give 0·inf = NaN, which dropped the axis from the test (NUMERICS.md §5). The face hit is returned as
0..5 = -x, +x, -y, +y, -z, +z, so the normal needs no recomputation.
"""
import math

from ..jit import scalar

INF = math.inf


@scalar
def slab(o, d):
    """Entry and exit t of the slab 0 <= x <= 1 along one axis, d != 0."""
    t_a = (0.0 - o) / d
    t_b = (1.0 - o) / d
    return (t_a, t_b) if t_a <= t_b else (t_b, t_a)


@scalar
def box_hits(ox, oy, oz, dx, dy, dz):
    """Entry and exit of the whole line through the cube: (n, t_in, t_out, inf, inf,
    face_in, face_out, -1, -1) with n = 2, or n = 0 when it misses. A line in a
    face's plane counts as inside (closed cube)."""
    t_in, t_out = -INF, INF
    face_in, face_out = -1, -1
    for axis in range(3):
        o = ox if axis == 0 else (oy if axis == 1 else oz)
        d = dx if axis == 0 else (dy if axis == 1 else dz)
        if d == 0.0:
            if o < 0.0 or o > 1.0:
                return 0, INF, INF, INF, INF, -1, -1, -1, -1
            continue
        t_a, t_b = slab(o, d)
        if t_a > t_in:
            t_in = t_a
            face_in = 2 * axis + (1 if d < 0.0 else 0)
        if t_b < t_out:
            t_out = t_b
            face_out = 2 * axis + (0 if d < 0.0 else 1)
    if not t_in <= t_out:
        return 0, INF, INF, INF, INF, -1, -1, -1, -1
    return 2, t_in, t_out, INF, INF, face_in, face_out, -1, -1


@scalar
def intersect_box(ox, oy, oz, dx, dy, dz, t_max):
    """Nearest t in (0, t_max) and the face hit (0..5), else (inf, -1)."""
    n, t_in, t_out, _, _, face_in, face_out, _, _ = box_hits(ox, oy, oz, dx, dy, dz)
    if n == 0:
        return INF, -1
    if 0.0 < t_in < t_max:
        return t_in, face_in
    if 0.0 < t_out < t_max:
        return t_out, face_out
    return INF, -1


BOX_BOUNDS = ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))


@scalar
def box_normal(face):
    """Outward axis of face 0..5 = -x, +x, -y, +y, -z, +z."""
    axis, sign = face // 2, (1.0 if face % 2 == 1 else -1.0)
    return (sign if axis == 0 else 0.0), (sign if axis == 1 else 0.0), (sign if axis == 2 else 0.0)


@scalar
def box_uv(face, x, y, z):
    """Each face is a unit square seen from outside: u to the right, v up (up = +y
    on the four sides, -z on top, +z underneath), so ∂p/∂u × ∂p/∂v is outward."""
    if face == 0:
        return z, y
    if face == 1:
        return 1.0 - z, y
    if face == 2:
        return x, z
    if face == 3:
        return x, 1.0 - z
    if face == 4:
        return 1.0 - x, y
    return x, y


@scalar
def box_tangents(face):
    """∂p/∂u, ∂p/∂v of box_uv's mapping (constant per face)."""
    if face == 0:
        return 0.0, 0.0, 1.0, 0.0, 1.0, 0.0
    if face == 1:
        return 0.0, 0.0, -1.0, 0.0, 1.0, 0.0
    if face == 2:
        return 1.0, 0.0, 0.0, 0.0, 0.0, 1.0
    if face == 3:
        return 1.0, 0.0, 0.0, 0.0, 0.0, -1.0
    if face == 4:
        return -1.0, 0.0, 0.0, 0.0, 1.0, 0.0
    return 1.0, 0.0, 0.0, 0.0, 1.0, 0.0
