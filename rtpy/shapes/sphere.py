"""The unit sphere x² + y² + z² = 1 (gr.sphere; gr.nh_sphere folds centre and
radius into its instance matrix).

With f = o (the origin relative to the centre) and a = d·d, the roots of
a t² + 2 (f·d) t + (f·f - 1) = 0 are taken in the two cancellation-free forms
of NUMERICS.md §1:
  * the discriminant as a·(1 - l)(1 + l), l = |f - (f·d/a) d| the distance of
    the line from the centre (Hearn–Baker), accurate for small, far spheres;
  * q = -(b + copysign(√Δ, b)), t0 = q/a, t1 = c/q, accurate when the origin
    is near the surface (spawned rays, huge spheres).
"""
import math

from ..jit import scalar

INF = math.inf


@scalar
def sphere_roots(ox, oy, oz, dx, dy, dz):
    """Both parameters where the line o + t d meets the unit sphere, t0 <= t1,
    or (inf, inf) when it misses. A tangent line gives a double root twice."""
    a = dx * dx + dy * dy + dz * dz
    b = ox * dx + oy * dy + oz * dz  # half of the usual b
    c = ox * ox + oy * oy + oz * oz - 1.0
    s = b / a
    lx, ly, lz = ox - s * dx, oy - s * dy, oz - s * dz
    l = math.sqrt(lx * lx + ly * ly + lz * lz)
    disc = a * (1.0 - l) * (1.0 + l)  # = b² − a·c, the quarter discriminant
    if disc < 0.0:
        return INF, INF
    q = -(b + math.copysign(math.sqrt(disc), b))
    if q == 0.0:  # origin at the centre's tangent point with b = 0 and c = 0
        return 0.0, 0.0
    t0, t1 = q / a, c / q
    if t0 > t1:
        t0, t1 = t1, t0
    return t0, t1


@scalar
def intersect_sphere(ox, oy, oz, dx, dy, dz, t_max):
    """Nearest t in (0, t_max), else inf."""
    t0, t1 = sphere_roots(ox, oy, oz, dx, dy, dz)
    if 0.0 < t0 < t_max:
        return t0
    if 0.0 < t1 < t_max:
        return t1
    return INF
