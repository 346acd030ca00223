"""The unit cube [0, 1]³ (gr.cube; gr.nh_box folds corner and size into its
instance matrix).

Slab test: for each axis the ray is inside the slab for t between
(0 - o_i)/d_i and (1 - o_i)/d_i. With d_i = 0 the quotient is ±inf, and an
origin exactly on a slab plane gives 0·inf = NaN; the comparisons below are
written so that a NaN never wins (NUMERICS.md §5). The face hit is returned as
0..5 = -x, +x, -y, +y, -z, +z, so the normal needs no recomputation.
"""
import math

from ..jit import scalar

INF = math.inf


@scalar
def slab(o, inv_d):
    """Entry and exit t of the slab 0 <= x <= 1 along one axis."""
    t_a = (0.0 - o) * inv_d
    t_b = (1.0 - o) * inv_d
    return (t_a, t_b) if t_a <= t_b else (t_b, t_a)


@scalar
def intersect_box(ox, oy, oz, dx, dy, dz, t_max):
    """Nearest t in (0, t_max) and the face hit (0..5), else (inf, -1)."""
    t_in, t_out = -INF, INF
    face_in, face_out = -1, -1
    for axis in range(3):
        o = ox if axis == 0 else (oy if axis == 1 else oz)
        d = dx if axis == 0 else (dy if axis == 1 else dz)
        if d == 0.0:
            if o < 0.0 or o > 1.0:
                return INF, -1
            continue
        t_a, t_b = slab(o, 1.0 / d)
        if t_a > t_in:
            t_in = t_a
            face_in = 2 * axis + (1 if d < 0.0 else 0)
        if t_b < t_out:
            t_out = t_b
            face_out = 2 * axis + (0 if d < 0.0 else 1)
    if t_in > t_out:
        return INF, -1
    if 0.0 < t_in < t_max:
        return t_in, face_in
    if 0.0 < t_out < t_max:
        return t_out, face_out
    return INF, -1

