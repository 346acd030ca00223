"""The unit sphere x² + y² + z² = 1 (gr.sphere; gr.nh_sphere folds centre and
radius into its instance matrix).

With f = o (the origin relative to the centre) and a = d·d, the roots of
a t² + 2 (f·d) t + (f·f - 1) = 0 are taken in the two cancellation-free forms
of NUMERICS.md §1:
  * the discriminant as a·(1 - l)(1 + l), l = |f - (f·d/a) d| the distance of
    the line from the centre (Hearn–Baker), accurate for small, far spheres;
  * q = -(b + copysign(√Δ, b)), t0 = q/a, t1 = c/q, accurate when the origin
    is near the surface (spawned rays, huge spheres); t1 kept within √Δ (and its
    rounding) of the line's nearest point, where c/q is not (an origin on the
    surface within rounding, a direction within rounding of tangent).
"""
import math

from ..jit import scalar
from .direction import unit

INF = math.inf
SQRT_U = 2.0 ** -26.5  # √u, u the unit roundoff


@scalar
def sphere_roots(ox, oy, oz, dx, dy, dz):
    """Both parameters where the line o + t d meets the unit sphere, t0 <= t1,
    or (inf, inf) when it misses. A tangent line gives a double root twice.
    Solved with the unit direction (direction.py), so a = 1."""
    dx, dy, dz, length = unit(dx, dy, dz)
    if length == 0.0:
        return INF, INF
    a = 1.0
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
    t0 = q / a
    # both roots lie within √disc of the line's nearest point -b/a; c/q is noise where
    # c is below its own rounding and q as small (a line from the surface within
    # rounding of tangent: a root anywhere, 0.1 to 9 measured), so it is kept to that
    # interval, widened by the error of √disc (near 0 about √(u l (|b| + l)): l is
    # the length of o − s d, rounded to u |o|) and of b
    reach = math.sqrt(disc) + 4.0 * SQRT_U * (abs(b) + l + 1.0)
    t1 = min(max(c / q, -s - reach), -s + reach)
    t0, t1 = t0 / length, t1 / length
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


# ----------------------------------------------------------------- CSG, shading, textures
# Every primitive module offers the same set (docs/shapes.md):
#   *_hits(o, d, ...)   -> (n, t0, t1, t2, t3, k0, k1, k2, k3): every crossing of the
#                          whole line, ascending, unused slots inf / -1; k is the part
#                          hit, so *_normal needs no recomputation. Entering or leaving
#                          is sign(d · normal): negative enters.
#   *_normal(...)       -> outward normal in object space (not normalised)
#   *_uv(...)           -> the manual's (u, v) (§3.6)
#   *_tangents(...)     -> ∂p/∂u and ∂p/∂v in object space (6 numbers)

SPHERE_BOUNDS = ((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0))
TWO_PI = 2.0 * math.pi


@scalar
def sphere_hits(ox, oy, oz, dx, dy, dz):
    """Both crossings of the line (a tangent line: the double root twice), or none."""
    t0, t1 = sphere_roots(ox, oy, oz, dx, dy, dz)
    if t0 == INF:
        return 0, INF, INF, INF, INF, -1, -1, -1, -1
    return 2, t0, t1, INF, INF, 0, 0, -1, -1


@scalar
def sphere_normal(x, y, z):
    return x, y, z


@scalar
def angle_fraction(y, x):
    """atan2(y, x) / 2π in [0, 1): the manual's 'add 2π if negative'."""
    f = math.atan2(y, x) / TWO_PI
    if f < 0.0:
        f += 1.0
    if f >= 1.0:  # -tiny + 1 rounds to 1
        f = 0.0
    return f


@scalar
def sphere_uv(x, y, z):
    """u = φ/2π, φ = atan2(y, x) in [0, 2π); v = (π − θ)/π, θ = arccos(z) (the point
    re-projected onto the sphere first)."""
    r = math.sqrt(x * x + y * y + z * z)
    c = min(1.0, max(-1.0, z / r))
    return angle_fraction(y, x), (math.pi - math.acos(c)) / math.pi


@scalar
def sphere_tangents(x, y, z):
    """p(u, v) = (sin θ cos φ, sin θ sin φ, cos θ), φ = 2πu, θ = π(1 − v):
    ∂p/∂u = 2π(−y, x, 0), ∂p/∂v = π(−z cos φ, −z sin φ, sin θ)."""
    r = math.sqrt(x * x + y * y + z * z)
    x, y, z = x / r, y / r, z / r
    rho = math.sqrt(x * x + y * y)
    if rho > 0.0:
        c, s = x / rho, y / rho
    else:  # at a pole φ = atan2(0, 0) = 0
        c, s = 1.0, 0.0
    return (-TWO_PI * y, TWO_PI * x, 0.0,
            -math.pi * z * c, -math.pi * z * s, math.pi * rho)
