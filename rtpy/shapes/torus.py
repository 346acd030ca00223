"""The torus of gr.torus(name, tube_radius, major_radius): in the x-y plane, around z,

    (√(x² + y²) − R)² + z² = r².

Object space: the major radius is folded into the instance matrix (a uniform scale),
so R = 1 and r = tube/major (World.inst_params[i, 0]); r <= 1 (gr.torus refuses a
spindle torus, whose squared quartic would also report its inner 'lemon').

Roots (NUMERICS.md §2.1, §2.5): the quartic's coefficients, not the solver, lose the
roots when the origin is far away (all lost at 1e5 units). So:
  1. normalise d (|d| = 1 keeps the coefficients O(1));
  2. move the origin to where the line enters the bounding sphere |p| = 1 + r
     (for the nearest hit: to the origin itself if that is inside);
  3. solve (|p|² + R² − r²)² − 4R²(x² + y²) = 0 in the shifted parameter with
     rtpy.roots.solve_quartic_in_interval on [0, exit of the sphere] (closed form,
     polish, residual/parity checks, monotone-bracket fallback); the constant term is F at the
     shifted origin, evaluated as [(ρ − 1)² + z² − r²]·[|p|² + 1 − r² + 2ρ] so that an
     origin on the surface (a spawned ray) gives a constant accurate to u, not u·|p|⁴;
  4. polish each root with one Newton step on the tube distance
     √((ρ − 1)² + z²) − r (slope d·n: the quartic's close root pairs of a thin tube
     cost it digits, NUMERICS.md §2.2; the distance does not), kept only if it
     lowers |distance| and stays between the neighbours;
  5. add the shift back and undo the normalisation.
An odd count (a tangency whose double root came out once) is made even by listing
the most grazing root twice: hits come in pairs.
"""
import math

from ..jit import scalar
from ..roots import solve_quartic_in_interval
from .sphere import TWO_PI, angle_fraction, sphere_roots

INF = math.inf
# the bounding sphere is 1e-9 wider than the torus, so its entry and exit are
# outside the torus (the solver's parity check needs clean signs at the ends)
SPHERE_MARGIN = 1.0 + 1e-9


def torus_bounds(r: float):
    return (-(1.0 + r), -(1.0 + r), -r), (1.0 + r, 1.0 + r, r)


@scalar
def torus_normal(x, y, z):
    """Outward normal: p minus the nearest point of the centre circle,
    ((1 − 1/ρ)x, (1 − 1/ρ)y, z) with ρ = √(x² + y²) (∇F up to a positive factor)."""
    rho = math.sqrt(x * x + y * y)
    if rho == 0.0:
        return 0.0, 0.0, (1.0 if z >= 0.0 else -1.0)
    k = 1.0 - 1.0 / rho
    return k * x, k * y, z


@scalar
def _insert(n, t0, t1, t2, t3, t):
    """Insert t into the ascending list (t0..t3, n used)."""
    if n >= 4:
        return n, t0, t1, t2, t3
    if n == 0:
        return 1, t, t1, t2, t3
    if n == 1:
        return (2, t, t0, t2, t3) if t < t0 else (2, t0, t, t2, t3)
    if n == 2:
        if t < t0:
            return 3, t, t0, t1, t3
        return (3, t0, t, t1, t3) if t < t1 else (3, t0, t1, t, t3)
    if t < t0:
        return 4, t, t0, t1, t2
    if t < t1:
        return 4, t0, t, t1, t2
    return (4, t0, t1, t, t2) if t < t2 else (4, t0, t1, t2, t)


@scalar
def _grazing(ox, oy, oz, ux, uy, uz, t):
    """|cos| of the angle between the unit direction and the normal at o + t u."""
    nx, ny, nz = torus_normal(ox + t * ux, oy + t * uy, oz + t * uz)
    m = math.sqrt(nx * nx + ny * ny + nz * nz)
    if m == 0.0:
        return 0.0
    return abs(nx * ux + ny * uy + nz * uz) / m


@scalar
def _tube_distance(px, py, pz, r):
    """Signed distance from the tube surface: √((ρ − 1)² + z²) − r."""
    return math.hypot(math.hypot(px, py) - 1.0, pz) - r


@scalar
def _polish(px, py, pz, ux, uy, uz, r, t, lo, hi):
    """One Newton step on the tube distance (slope d·n, well conditioned away from
    tangency), kept only if it lowers |distance| and stays in (lo, hi). The quartic
    pairs a thin tube's roots 2r apart, which costs it digits (NUMERICS.md §2.2);
    the distance function does not."""
    f = _tube_distance(px + t * ux, py + t * uy, pz + t * uz, r)
    nx, ny, nz = torus_normal(px + t * ux, py + t * uy, pz + t * uz)
    m = math.sqrt(nx * nx + ny * ny + nz * nz)
    if m == 0.0:
        return t
    slope = (nx * ux + ny * uy + nz * uz) / m
    if abs(slope) < 1e-8:  # at tangency: leave it to the solver
        return t
    t2 = t - f / slope
    if not lo < t2 < hi:
        return t
    f2 = _tube_distance(px + t2 * ux, py + t2 * uy, pz + t2 * uz, r)
    return t2 if abs(f2) < abs(f) else t


@scalar
def torus_roots(ox, oy, oz, dx, dy, dz, r, t_from):
    """Every crossing of o + t d with the torus (R = 1, tube r) at t >= t_from:
    (n, t0..t3) ascending, unused slots inf, n even."""
    dl = math.sqrt(dx * dx + dy * dy + dz * dz)
    ux, uy, uz = dx / dl, dy / dl, dz / dl
    rb = (1.0 + r) * SPHERE_MARGIN
    s_in, s_out = sphere_roots(ox / rb, oy / rb, oz / rb, ux / rb, uy / rb, uz / rb)
    s = max(s_in, t_from * dl)
    if s_in == INF or not s < s_out:
        return 0, INF, INF, INF, INF
    px, py, pz = ox + s * ux, oy + s * uy, oz + s * uz
    w = ux * ux + uy * uy + uz * uz                    # 1 up to rounding
    od = px * ux + py * uy + pz * uz
    rho2 = px * px + py * py
    rho = math.sqrt(rho2)
    g0 = rho2 + pz * pz + 1.0 - r * r
    f = (rho - 1.0 - r) * (rho - 1.0 + r) + pz * pz     # (ρ − 1)² + z² − r²
    c4 = w * w
    c3 = 4.0 * w * od
    c2 = 4.0 * od * od + 2.0 * w * g0 - 4.0 * (ux * ux + uy * uy)
    c1 = 4.0 * od * g0 - 8.0 * (px * ux + py * uy)
    c0 = f * (g0 + 2.0 * rho)
    n, t0, t1, t2, t3 = solve_quartic_in_interval(c4, c3, c2, c1, c0, 0.0, s_out - s)
    if n % 2 == 1:
        # a tangency's double root came out once: list the most grazing root twice
        best, best_c = t0, INF
        for k in range(n):
            t = t0 if k == 0 else (t1 if k == 1 else (t2 if k == 2 else t3))
            c = _grazing(px, py, pz, ux, uy, uz, t)
            if c < best_c:
                best, best_c = t, c
        n, t0, t1, t2, t3 = _insert(n, t0, t1, t2, t3, best)
    # polish each root on the distance function, never past half-way to a neighbour
    if n > 0:
        q0 = _polish(px, py, pz, ux, uy, uz, r, t0, t0 - 0.5 * (t1 - t0) if n > 1 else -INF,
                     0.5 * (t0 + t1) if n > 1 else INF)
        q1, q2, q3 = t1, t2, t3
        if n > 1:
            q1 = _polish(px, py, pz, ux, uy, uz, r, t1, 0.5 * (t0 + t1),
                         0.5 * (t1 + t2) if n > 2 else INF)
        if n > 2:
            q2 = _polish(px, py, pz, ux, uy, uz, r, t2, 0.5 * (t1 + t2), 0.5 * (t2 + t3))
            q3 = _polish(px, py, pz, ux, uy, uz, r, t3, 0.5 * (t2 + t3), INF)
        t0, t1, t2, t3 = q0, q1, q2, q3
    t0 = (s + t0) / dl if n > 0 else INF
    t1 = (s + t1) / dl if n > 1 else INF
    t2 = (s + t2) / dl if n > 2 else INF
    t3 = (s + t3) / dl if n > 3 else INF
    return n, t0, t1, t2, t3


@scalar
def torus_hits(ox, oy, oz, dx, dy, dz, r):
    """All crossings of the whole line: (n, t0..t3, k0..k3), n in {0, 2, 4}, parts 0."""
    n, t0, t1, t2, t3 = torus_roots(ox, oy, oz, dx, dy, dz, r, -INF)
    return (n, t0, t1, t2, t3, 0 if n > 0 else -1, 0 if n > 1 else -1,
            0 if n > 2 else -1, 0 if n > 3 else -1)


@scalar
def intersect_torus(ox, oy, oz, dx, dy, dz, r, t_max):
    """Nearest t in (0, t_max) and part 0, else (inf, -1)."""
    n, t0, t1, t2, t3 = torus_roots(ox, oy, oz, dx, dy, dz, r, 0.0)
    for k in range(n):
        t = t0 if k == 0 else (t1 if k == 1 else (t2 if k == 2 else t3))
        if t >= t_max:
            break
        if t > 0.0:
            return t, 0
    return INF, -1


@scalar
def torus_uv(x, y, z):
    """u = θ/2π, θ = atan2(y, x); v = φ/2π, φ the angle around the tube, each in
    [0, 2π). The manual writes φ = arcsin(z/r), which is right on the outer half
    (ρ >= R) only; atan2(z, ρ − R) is the inverse of the manual's parametric form
    (x, y, z) = ((R + r cos φ) cos θ, (R + r cos φ) sin θ, r sin φ) everywhere and equals
    arcsin(z/r) on the outer half."""
    rho = math.sqrt(x * x + y * y)
    return angle_fraction(y, x), angle_fraction(z, rho - 1.0)


@scalar
def torus_tangents(x, y, z):
    """∂p/∂u = 2π(−y, x, 0); ∂p/∂v = 2π(−z cos θ, −z sin θ, ρ − R) (r sin φ = z,
    r cos φ = ρ − R at the point)."""
    rho = math.sqrt(x * x + y * y)
    if rho > 0.0:
        c, s = x / rho, y / rho
    else:
        c, s = 1.0, 0.0
    return (-TWO_PI * y, TWO_PI * x, 0.0,
            -TWO_PI * z * c, -TWO_PI * z * s, TWO_PI * (rho - 1.0))
