"""The capped cylinder of gr.cylinder(name, base_radius, top_radius, height), and the
truncated cone it becomes when the radii differ (cone.py uses it with radii 0 and 1).

Object space: the height and the larger radius are folded into the instance matrix
(a z scale and an x-y scale), so the solid is

    0 <= z <= 1,   x² + y² <= ρ(z)²,   ρ(z) = a + (b − a) z,   max(a, b) = 1,

with a, b = base and top radius over the larger one (World.inst_params[i, 0:2]).
The wall is the implicit quadric F = x² + y² − ρ(z)² (NUMERICS.md §1.5: a linear ρ,
no apex formula dividing by b − a). On the line o + t d, F(t) = A t² + 2B t + C with

    A = dx² + dy² − ρd²,   B = ox dx + oy dy − ρ0 ρd,   C = ox² + oy² − ρ0²,
    ρ0 = ρ(oz), ρd = (b − a) dz.

The solid is convex, so the line's part inside it is ONE interval: the interval where
F <= 0 (one piece when A > 0; two half-lines when A < 0, of which the mirror nappe's
is outside the slab) intersected with the slab 0 <= z <= 1. Its ends are the hits:
0 or 2 of them, never 1, and a rim hit (wall and cap at the same t) is one end, not
two. The end's part says which constraint bound it: SIDE, BOTTOM or TOP.

Roots: rtpy.roots.solve_quadratic (the q-form), with the origin first moved to the
line's point nearest the centre (so no coefficient is a difference of huge numbers:
for a far ray near a cone's generator B cancels otherwise). When A·C > B²/2 the discriminant
B² − AC cancels (a thin cylinder far away, NUMERICS.md §1.2); the origin is then moved
first to the line's vertex t* = −B/A, where B vanishes and C = F(t*) is evaluated
directly as (l − ρ)(l + ρ), and t* is added back to the roots.
"""
import math

from ..jit import scalar
from ..roots import solve_quadratic
from .direction import unit
from .sphere import TWO_PI, angle_fraction

INF = math.inf
SIDE, BOTTOM, TOP = 0, 1, 2
CYLINDER_BOUNDS = ((-1.0, -1.0, 0.0), (1.0, 1.0, 1.0))
FAR = 4.0  # origins beyond this distance from the centre are moved closer first


@scalar
def _wall_coefficients(ox, oy, oz, dx, dy, dz, a, s):
    """A, B (half), C of F(t) = x² + y² − ρ(z)² along the line."""
    rho0 = a + s * oz
    rhod = s * dz
    l = math.sqrt(ox * ox + oy * oy)
    return (dx * dx + dy * dy - rhod * rhod,
            ox * dx + oy * dy - rho0 * rhod,
            (l - rho0) * (l + rho0))


@scalar
def wall_roots(ox, oy, oz, dx, dy, dz, a, b):
    """(A, n, t0, t1): the sign of the leading coefficient and the real roots of F(t)
    (solve_quadratic's convention: n = 1 is the linear case A = 0)."""
    s = b - a
    A, B, C = _wall_coefficients(ox, oy, oz, dx, dy, dz, a, s)
    if A != 0.0 and A * C > 0.5 * B * B:
        # B² − AC cancels: solve about the vertex t* = −B/A instead
        ts = -B / A
        A2, B2, C2 = _wall_coefficients(ox + ts * dx, oy + ts * dy, oz + ts * dz,
                                        dx, dy, dz, a, s)
        n, t0, t1 = solve_quadratic(A, 2.0 * B2, C2)
        return A, B, C, n, t0 + ts, t1 + ts
    n, t0, t1 = solve_quadratic(A, 2.0 * B, C)
    return A, B, C, n, t0, t1


@scalar
def _slab_z(oz, dz):
    """The t interval of 0 <= z <= 1 (empty: lo > hi)."""
    if dz == 0.0:
        if 0.0 <= oz <= 1.0:
            return -INF, INF
        return INF, -INF
    t_a = (0.0 - oz) / dz
    t_b = (1.0 - oz) / dz
    return (t_a, t_b) if t_a <= t_b else (t_b, t_a)


@scalar
def cylinder_hits(ox, oy, oz, dx, dy, dz, a, b):
    """`_unit_cylinder_hits` for any length of d (see direction.py)."""
    ux, uy, uz, length = unit(dx, dy, dz)
    if length == 0.0:
        return _unit_cylinder_hits(ox, oy, oz, dx, dy, dz, a, b)
    n, t0, t1, t2, t3, k0, k1, k2, k3 = _unit_cylinder_hits(ox, oy, oz, ux, uy, uz, a, b)
    return n, t0 / length, t1 / length, t2, t3, k0, k1, k2, k3


@scalar
def _unit_cylinder_hits(ox, oy, oz, dx, dy, dz, a, b):
    """Entry and exit of the line through the capped (truncated-cone) cylinder:
    (2, t_in, t_out, inf, inf, part_in, part_out, -1, -1), or n = 0.

    An origin farther than FAR from the centre (0, 0, ½) is first moved along the
    line to its point nearest the centre: from far away, B = o·d − ρ0ρd is a difference of two numbers of size
    |o||d| (for a cone they nearly cancel), and C = |o|² − ρ0² of two of size |o|².
    After the move every coefficient is computed from O(1) numbers; the move itself
    costs one rounding of the origin, u·|o|, the error any hit point has anyway.
    A near origin is left alone: rounding it would move a hit seen at a grazing
    angle θ by u/cos θ, while the coefficients of a near origin are accurate."""
    dd = dx * dx + dy * dy + dz * dz
    ts = 0.0
    if ox * ox + oy * oy + (oz - 0.5) * (oz - 0.5) > FAR * FAR and dd > 0.0:
        ts = -(ox * dx + oy * dy + (oz - 0.5) * dz) / dd
        if not math.isfinite(ts):
            ts = 0.0
    ox, oy, oz = ox + ts * dx, oy + ts * dy, oz + ts * dz
    A, B, C, n, r0, r1 = wall_roots(ox, oy, oz, dx, dy, dz, a, b)
    # the pieces of the line where F <= 0 (up to two)
    lo0, hi0, lo1, hi1 = INF, -INF, INF, -INF
    if A > 0.0:
        if n == 2:
            lo0, hi0 = r0, r1
    elif A < 0.0:
        if n == 2:
            lo0, hi0, lo1, hi1 = -INF, r0, r1, INF
        else:
            lo0, hi0 = -INF, INF
    elif n == 1:  # linear: 2B t + C <= 0
        if B > 0.0:
            lo0, hi0 = -INF, r0
        else:
            lo0, hi0 = r0, INF
    elif C <= 0.0:  # A = B = 0 (parallel to a cylinder's axis): F = C everywhere
        lo0, hi0 = -INF, INF
    zlo, zhi = _slab_z(oz, dz)
    best_lo, best_hi, found = INF, -INF, False
    side_lo, side_hi = True, True
    for k in range(2):
        plo = lo0 if k == 0 else lo1
        phi = hi0 if k == 0 else hi1
        lo, hi = max(plo, zlo), min(phi, zhi)
        if not lo <= hi:
            continue
        # two pieces inside the slab happen only as a rounding sliver at an apex on
        # z = 0 or z = 1: keep the longer one (the mirror nappe's is the sliver)
        if found and not hi - lo > best_hi - best_lo:
            continue
        best_lo, best_hi, found = lo, hi, True
        side_lo, side_hi = plo >= zlo, phi <= zhi
    if not found:
        return 0, INF, INF, INF, INF, -1, -1, -1, -1
    part_lo = SIDE if side_lo else (BOTTOM if dz > 0.0 else TOP)
    part_hi = SIDE if side_hi else (TOP if dz > 0.0 else BOTTOM)
    return 2, best_lo + ts, best_hi + ts, INF, INF, part_lo, part_hi, -1, -1


@scalar
def intersect_cylinder(ox, oy, oz, dx, dy, dz, a, b, t_max):
    """Nearest t in (0, t_max) and the part hit (SIDE, BOTTOM, TOP), else (inf, -1)."""
    n, t0, t1, _, _, k0, k1, _, _ = cylinder_hits(ox, oy, oz, dx, dy, dz, a, b)
    if n == 0:
        return INF, -1
    if 0.0 < t0 < t_max:
        return t0, k0
    if 0.0 < t1 < t_max:
        return t1, k1
    return INF, -1


@scalar
def cylinder_normal(part, x, y, z, a, b):
    """Outward normal: the caps ∓z; the wall ∇F/2 = (x, y, −ρρ') scaled by 1/ρ,
    i.e. (x/r, y/r, −(b − a)) with r = √(x² + y²). At an apex (r = 0) the gradient
    is 0/0; the guard returns the axis pointing out of the apex."""
    if part == BOTTOM:
        return 0.0, 0.0, -1.0
    if part == TOP:
        return 0.0, 0.0, 1.0
    r = math.hypot(x, y)
    if r == 0.0:
        return 0.0, 0.0, (-1.0 if a <= b else 1.0)
    return x / r, y / r, -(b - a)


@scalar
def cylinder_uv(part, x, y, z, a, b):
    """The manual's mapping. Wall: u = θ/2π (θ = atan2(y, x) in [0, 2π)), v = z/height
    (= z here: the height is the z scale). Caps: u = r/R (R the cap's radius),
    v = θ/2π."""
    theta = angle_fraction(y, x)
    if part == SIDE:
        return theta, z
    radius = a if part == BOTTOM else b
    r = math.hypot(x, y)
    return (r / radius if radius > 0.0 else 0.0), theta


@scalar
def cylinder_tangents(part, x, y, z, a, b):
    """∂p/∂u, ∂p/∂v in object space (the instance matrix takes them to world space).
    Wall p = (ρ(v) cos 2πu, ρ(v) sin 2πu, v): ∂p/∂u = 2π(−y, x, 0),
    ∂p/∂v = ((b − a) cos θ, (b − a) sin θ, 1). Cap p = (uR cos 2πv, uR sin 2πv, z_cap):
    ∂p/∂u = R(cos θ, sin θ, 0), ∂p/∂v = 2π(−y, x, 0)."""
    r = math.hypot(x, y)
    if r > 0.0:
        c, s = x / r, y / r
    else:  # θ = atan2(0, 0) = 0
        c, s = 1.0, 0.0
    around_x, around_y = -TWO_PI * y, TWO_PI * x
    if part == SIDE:
        return around_x, around_y, 0.0, (b - a) * c, (b - a) * s, 1.0
    radius = a if part == BOTTOM else b
    return radius * c, radius * s, 0.0, around_x, around_y, 0.0
