"""Real roots of polynomials of degree <= 4: the solvers every quadric and the torus use.

All functions are numba `@scalar` helpers: float64 scalars in, a tuple out, nothing
allocated. Each returns ``(n, r0, r1, ...)``: ``n`` real roots in ascending order
(a double root is listed twice), unused slots ``inf``. See docs/roots.md and
NUMERICS.md sections 1, 2 and 9 for why each step is there.

Quadratic  a t^2 + b t + c = 0  (q-form, NUMERICS 1.1)::

    q  = -(b + copysign(sqrt(b^2 - 4ac), b)) / 2      # b and the root add, never cancel
    t0 = q / a,   t1 = c / q                          # t0 * t1 = c / a (Vieta)

Cubic  a x^3 + b x^2 + c x + d = 0  (Cardano / Viete, then deflation)::

    x = y - B/3,  B = b/a:   y^3 - 3Q y - 2R = 0
    R^2 <  Q^3:  y_k = 2 sqrt(Q) cos((theta + 2 pi k)/3),  theta = arccos(R / Q^(3/2))
    R^2 >= Q^3:  y = S + Q/S,  S = cbrt(R + copysign(sqrt(R^2 - Q^3), R))
    keep the largest |x| only, polish it with Newton, divide it out
    (x - r)(a x^2 + e x + f) and solve the quadratic.

Quartic  x^4 + a3 x^3 + a2 x^2 + a1 x + a0 = 0  (Ferrari)::

    (x^2 + a3/2 x + y/2)^2 - (alpha x + beta)^2 = 0
    alpha^2 = a3^2/4 - a2 + y,   beta^2 = y^2/4 - a0,   2 alpha beta = a3 y/2 - a1
    y = LARGEST real root of  y^3 - a2 y^2 + (a1 a3 - 4 a0) y + (4 a2 a0 - a3^2 a0 - a1^2)
    factors  x^2 + (a3/2 -+ alpha) x + (y/2 -+ beta)

then the factor coefficients are refined by Newton on Vieta's equations
(g1 + g2 = a3, g1 g2 + h1 + h2 = a2, g1 h2 + g2 h1 = a1, h1 h2 = a0), and each root by
Newton on the original polynomial, keeping a step only if |p| drops.

Monotone brackets (guaranteed, slow): p is monotone between consecutive roots of p',
so it has one root there exactly when its sign changes; the roots of p' come the same
way from those of p'', and so on down to the linear derivative.

Everything also runs under NUMBA_DISABLE_JIT=1, so every division and square root
is guarded (plain Python raises on 1/0 and sqrt(-1), numba returns inf/nan).
"""
import math

import numba
import numpy as np

from rtpy.jit import scalar, stack_array

INF = np.inf
U = 2.0 ** -53                 # unit roundoff
RESIDUAL_TOL = 16.0 * U        # |p(t)| allowed, relative to sum |c_i| |t|^i (the NUMERICS 9 budget)
POLISH_STEPS = 2
FACTOR_TOL = 256.0 * U         # backward error of the quartic's two quadratic factors
_BIG = 1e50                    # monic coefficients beyond this get a power-of-two rescale
_SMALL = 1e-50
ROOT_MAX = 2.0 ** 255          # real_roots_in_interval searches |x| <= this (about 5.8e76)


# --------------------------------------------------------------------------- helpers

@scalar
def _sort2(x0, x1):
    if x1 < x0:
        return x1, x0
    return x0, x1


@scalar
def _sort3(x0, x1, x2):
    x0, x1 = _sort2(x0, x1)
    x1, x2 = _sort2(x1, x2)
    x0, x1 = _sort2(x0, x1)
    return x0, x1, x2


@scalar
def _sort4(x0, x1, x2, x3):
    x0, x1 = _sort2(x0, x1)
    x2, x3 = _sort2(x2, x3)
    x0, x2 = _sort2(x0, x2)
    x1, x3 = _sort2(x1, x3)
    x1, x2 = _sort2(x1, x2)
    return x0, x1, x2, x3


@scalar
def _div(num, den):
    """num/den that never raises (plain Python) and gives inf/0 like IEEE."""
    if den == 0.0:
        if num == 0.0:
            return 0.0
        return math.copysign(INF, num) * math.copysign(1.0, den)
    return num / den


@scalar
def _pow2_near(x):
    """A power of two close to x > 0 (multiplying by it is exact)."""
    m, e = math.frexp(x)
    return math.ldexp(1.0, min(e, 1023))            # 2^1024 would overflow


@scalar
def _horner4(c4, c3, c2, c1, c0, t):
    """p(t), p'(t) and the rounding scale S = sum |c_i| |t|^i."""
    p = (((c4 * t + c3) * t + c2) * t + c1) * t + c0
    dp = ((4.0 * c4 * t + 3.0 * c3) * t + 2.0 * c2) * t + c1
    at = abs(t)
    s = (((abs(c4) * at + abs(c3)) * at + abs(c2)) * at + abs(c1)) * at + abs(c0)
    return p, dp, s


@scalar
def _newton_polish(c4, c3, c2, c1, c0, t, steps, max_move):
    """Newton on the ORIGINAL polynomial; a step is kept only if |p| drops and the
    root stays within max_move of where it started (no jumping to a neighbour)."""
    p, dp, s = _horner4(c4, c3, c2, c1, c0, t)
    t_start = t
    for _ in range(steps):
        if p == 0.0 or dp == 0.0 or not math.isfinite(dp):
            break
        t_new = t - p / dp
        if not (abs(t_new - t_start) <= max_move):
            break
        p_new, dp_new, s_new = _horner4(c4, c3, c2, c1, c0, t_new)
        if not (abs(p_new) < abs(p)):
            break
        t, p, dp = t_new, p_new, dp_new
    return t


# --------------------------------------------------------------------------- quadratic

@scalar
def solve_quadratic_naive(a, b, c):
    """Textbook (-b -+ sqrt(b^2 - 4ac)) / 2a. For the benchmark only: one root cancels."""
    if a == 0.0:
        if b == 0.0:
            return 0, INF, INF
        return 1, -c / b, INF
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return 0, INF, INF
    sq = math.sqrt(disc)
    t0 = (-b - sq) / (2.0 * a)
    t1 = (-b + sq) / (2.0 * a)
    t0, t1 = _sort2(t0, t1)
    return 2, t0, t1


@scalar
def _quadratic_scaled(a, b, c):
    if a == 0.0:
        if b == 0.0:
            return 0, INF, INF                     # no equation left (or every t)
        return 1, _div(-c, b), INF                 # linear: cone generator, cylinder cap
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return 0, INF, INF
    if disc == 0.0:                                # tangent: the double root counts twice
        t = _div(-0.5 * b, a)
        return 2, t, t
    # copysign, not sign(): sign(0) = 0 would make q = 0 and c/q = nan
    q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
    t0, t1 = _sort2(_div(q, a), _div(c, q))
    return 2, t0, t1


@scalar
def solve_quadratic(a, b, c):
    """Real roots of a t^2 + b t + c: (n, t0, t1), t0 <= t1, unused = inf.

    Double root -> n = 2 with t0 == t1. a == 0 -> the linear root (n = 1).
    a == b == 0 -> n = 0. Never nan for finite input.
    """
    m = max(abs(a), abs(b), abs(c))
    if m > 1e150 or (m < 1e-150 and m > 0.0):
        # b*b or 4ac would overflow/underflow: divide by a power of two (exact, same roots)
        s = _pow2_near(m)
        a, b, c = a / s, b / s, c / s
    return _quadratic_scaled(a, b, c)


# --------------------------------------------------------------------------- cubic

@scalar
def _dominant_cubic_root(B, C, D):
    """The real root of x^3 + B x^2 + C x + D with the largest |x| (Cardano / Viete)."""
    shift = B / 3.0
    Q = shift * shift - C / 3.0                   # y^3 - 3Q y - 2R = 0, x = y - B/3
    R = shift * (shift * shift - 0.5 * C) + 0.5 * D
    R = -R
    R2 = R * R
    Q3 = Q * Q * Q
    if R2 < Q3:                                   # three real roots (Q > 0 here)
        sq = math.sqrt(Q)
        cos_theta = R / (sq * Q)
        cos_theta = min(1.0, max(-1.0, cos_theta))  # rounding can push it past +-1
        theta = math.acos(cos_theta)
        x_max = 2.0 * sq * math.cos(theta / 3.0) - shift
        x_min = 2.0 * sq * math.cos((theta + 2.0 * math.pi) / 3.0) - shift
        if abs(x_min) > abs(x_max):
            return x_min
        return x_max
    # one real root: S + Q/S, with S chosen so nothing cancels inside the cube root
    S = np.cbrt(R + math.copysign(math.sqrt(max(R2 - Q3, 0.0)), R))
    T = 0.0
    if S != 0.0:
        T = Q / S
    return S + T - shift


@scalar
def _cubic_scaled(a, b, c, d):
    B = b / a
    C = c / a
    D = d / a
    r = _dominant_cubic_root(B, C, D)
    r = _newton_polish(0.0, a, b, c, d, r, 4, INF)
    # divide out (x - r): backward deflation is stable when r is the largest root,
    # forward when it is the smallest (|a r^3| vs |d| compares r with the others)
    if r != 0.0 and abs(a * r * r * r) >= abs(d):
        f = -d / r
        e = (f - c) / r
    else:
        e = b + r * a
        f = c + r * e
    m, s0, s1 = _quadratic_scaled(a, e, f)
    if m == 0:
        return 1, r, INF, INF
    # a polished root may not wander more than half the way to its neighbour
    gap = min(abs(s0 - r), abs(s1 - r), abs(s1 - s0))
    s0 = _newton_polish(0.0, a, b, c, d, s0, POLISH_STEPS, 0.5 * gap)
    s1 = _newton_polish(0.0, a, b, c, d, s1, POLISH_STEPS, 0.5 * gap)
    x0, x1, x2 = _sort3(r, s0, s1)
    return 3, x0, x1, x2


@scalar
def solve_cubic(a, b, c, d):
    """Real roots of a x^3 + b x^2 + c x + d: (n, r0, r1, r2) ascending, unused = inf."""
    if a == 0.0:
        n, t0, t1 = solve_quadratic(b, c, d)
        return n, t0, t1, INF
    m = max(abs(b / a), abs(c / a), abs(d / a))
    if not math.isfinite(m):
        # a is negligible: the extra root sits at infinity, keep the quadratic's
        n, t0, t1 = solve_quadratic(b, c, d)
        return n, t0, t1, INF
    if m > _BIG or (m < _SMALL and m > 0.0):
        # x = s z with s a power of two near the root bound keeps B^3, Q^3 finite
        rho = max(abs(b / a), math.sqrt(abs(c / a)), np.cbrt(abs(d / a)))
        s = _pow2_near(rho)
        n, z0, z1, z2 = _cubic_scaled(a, b / s, c / (s * s), d / (s * s * s))
        return n, z0 * s, z1 * s, z2 * s
    return _cubic_scaled(a, b, c, d)


# --------------------------------------------------------------------------- quartic

@scalar
def _vieta_residual(a3, a2, a1, a0, g1, h1, g2, h2):
    """Backward error of (x^2+g1 x+h1)(x^2+g2 x+h2) as a factorisation of the monic
    quartic: the largest mismatch of Vieta's equations, each relative to the size
    of its terms (so ~u means 'exact factors of a polynomial within rounding')."""
    e0 = abs(h1 * h2 - a0) / (abs(h1 * h2) + abs(a0) + 1e-300)
    e1 = abs(g1 * h2 + g2 * h1 - a1) / (abs(g1 * h2) + abs(g2 * h1) + abs(a1) + 1e-300)
    e2 = abs(g1 * g2 + h1 + h2 - a2) / (abs(g1 * g2) + abs(h1) + abs(h2) + abs(a2) + 1e-300)
    e3 = abs(g1 + g2 - a3) / (abs(g1) + abs(g2) + abs(a3) + 1e-300)
    return max(max(e0, e1), max(e2, e3))


@scalar
def _det3(m00, m01, m02, m10, m11, m12, m20, m21, m22):
    return (m00 * (m11 * m22 - m12 * m21)
            - m01 * (m10 * m22 - m12 * m20)
            + m02 * (m10 * m21 - m11 * m20))


@scalar
def _refine_factors(a3, a2, a1, a0, g1, h1, g2, h2, iters):
    """Newton on Vieta's four equations for the two quadratic factors (the step that
    makes Alg. 1010 accurate). g2 = a3 - g1 eliminates one unknown; the 3x3 system
    for (dg1, dh1, dh2) is solved by Cramer's rule. Keep the best iterate."""
    best = _vieta_residual(a3, a2, a1, a0, g1, h1, g2, h2)
    bg1, bh1, bg2, bh2 = g1, h1, g2, h2
    for _ in range(iters):
        if best == 0.0:
            break
        f0 = h1 * h2 - a0
        f1 = g1 * h2 + g2 * h1 - a1
        f2 = g1 * g2 + h1 + h2 - a2
        f3 = g1 + g2 - a3
        r0 = f0
        r1 = f1 - h1 * f3
        r2 = f2 - g1 * f3
        det = _det3(0.0, h2, h1, h2 - h1, g2, g1, g2 - g1, 1.0, 1.0)
        if det == 0.0 or not math.isfinite(det):
            break                                  # factors share a root
        dg1 = _det3(r0, h2, h1, r1, g2, g1, r2, 1.0, 1.0) / det
        dh1 = _det3(0.0, r0, h1, h2 - h1, r1, g1, g2 - g1, r2, 1.0) / det
        dh2 = _det3(0.0, h2, r0, h2 - h1, g2, r1, g2 - g1, 1.0, r2) / det
        dg2 = f3 - dg1
        g1, h1, g2, h2 = g1 - dg1, h1 - dh1, g2 - dg2, h2 - dh2
        err = _vieta_residual(a3, a2, a1, a0, g1, h1, g2, h2)
        if not (err < best):
            break
        best = err
        bg1, bh1, bg2, bh2 = g1, h1, g2, h2
    return bg1, bh1, bg2, bh2


@scalar
def _ferrari_factors(a3, a2, a1, a0):
    """Split the monic quartic into x^2 + g1 x + h1 and x^2 + g2 x + h2."""
    # largest real root of the resolvent cubic: it makes alpha^2, beta^2 >= 0, so
    # both factors are real (Celeritas #2439 used a smaller root and got wrong roots)
    n, y0, y1, y2 = solve_cubic(1.0, -a2, a1 * a3 - 4.0 * a0,
                                4.0 * a2 * a0 - a3 * a3 * a0 - a1 * a1)
    y = y0
    if n == 3:
        y = y2
    alpha2 = max(0.25 * a3 * a3 - a2 + y, 0.0)   # >= 0 in exact arithmetic
    beta2 = max(0.25 * y * y - a0, 0.0)
    two_ab = 0.5 * a3 * y - a1                    # = 2 alpha beta
    # alpha and beta are each known two ways; keep the pair that fits Vieta best
    alpha = math.sqrt(alpha2)
    beta = math.copysign(math.sqrt(beta2), two_ab)
    best = _vieta_residual(a3, a2, a1, a0, 0.5 * a3 + alpha, 0.5 * y + beta,
                           0.5 * a3 - alpha, 0.5 * y - beta)
    if alpha > 0.0:
        b2 = two_ab / (2.0 * alpha)
        err = _vieta_residual(a3, a2, a1, a0, 0.5 * a3 + alpha, 0.5 * y + b2,
                              0.5 * a3 - alpha, 0.5 * y - b2)
        if err < best:
            best, beta = err, b2
    if beta2 > 0.0:
        b3 = math.sqrt(beta2)
        alpha3 = two_ab / (2.0 * b3)
        err = _vieta_residual(a3, a2, a1, a0, 0.5 * a3 + alpha3, 0.5 * y + b3,
                              0.5 * a3 - alpha3, 0.5 * y - b3)
        if err < best:
            best, alpha, beta = err, alpha3, b3
    g1 = 0.5 * a3 + alpha
    g2 = 0.5 * a3 - alpha
    h1 = 0.5 * y + beta
    h2 = 0.5 * y - beta
    # one of h1, h2 (and one of g1, g2) came out of a cancellation: rebuild the
    # smaller one from a Vieta equation that does not cancel
    if abs(h1) >= abs(h2):
        if h1 != 0.0:
            h2 = a0 / h1
    else:
        h1 = a0 / h2
    if abs(g1) < abs(g2):
        g1, h1, g2, h2 = g2, h2, g1, h1           # now |g1| >= |g2|: fix g2
    cand = a3 - g1
    best = _vieta_residual(a3, a2, a1, a0, g1, h1, cand, h2)
    g2 = cand
    if h1 != 0.0:
        cand = (a1 - g1 * h2) / h1
        err = _vieta_residual(a3, a2, a1, a0, g1, h1, cand, h2)
        if err < best:
            best, g2 = err, cand
    if g1 != 0.0:
        cand = (a2 - h1 - h2) / g1
        err = _vieta_residual(a3, a2, a1, a0, g1, h1, cand, h2)
        if err < best:
            best, g2 = err, cand
    return g1, h1, g2, h2


@scalar
def _quartic_monic_roots(a3, a2, a1, a0, refine):
    """Roots of the monic quartic from its two quadratic factors, unsorted, and the
    backward error of the factorisation (large = the closed form is not to be trusted)."""
    g1, h1, g2, h2 = _ferrari_factors(a3, a2, a1, a0)
    if refine:
        g1, h1, g2, h2 = _refine_factors(a3, a2, a1, a0, g1, h1, g2, h2, 8)
    berr = _vieta_residual(a3, a2, a1, a0, g1, h1, g2, h2)
    m1, s0, s1 = _quadratic_scaled(1.0, g1, h1)
    m2, s2, s3 = _quadratic_scaled(1.0, g2, h2)
    if m1 == 0:
        s0, s1 = s2, s3
        s2, s3 = INF, INF
    return m1 + m2, s0, s1, s2, s3, berr


@scalar
def _quartic(a, b, c, d, e, polish):
    """(n, r0..r3, backward error of the factorisation; 0 for the cubic path)."""
    if a == 0.0:
        n, r0, r1, r2 = solve_cubic(b, c, d, e)
        return n, r0, r1, r2, INF, 0.0
    a3, a2, a1, a0 = b / a, c / a, d / a, e / a
    m = max(abs(a3), abs(a2), abs(a1), abs(a0))
    if not math.isfinite(m):
        n, r0, r1, r2 = solve_cubic(b, c, d, e)   # a negligible: one root at infinity
        return n, r0, r1, r2, INF, 0.0
    s = 1.0
    if m > _BIG or (m < _SMALL and m > 0.0):
        # x = s z, s a power of two near the root bound: resolvent terms stay finite
        rho = max(abs(a3), math.sqrt(abs(a2)), np.cbrt(abs(a1)), math.sqrt(math.sqrt(abs(a0))))
        s = _pow2_near(rho)
        a3, a2, a1, a0 = a3 / s, a2 / (s * s), a1 / (s * s * s), a0 / (s * s * s * s)
    n, r0, r1, r2, r3, berr = _quartic_monic_roots(a3, a2, a1, a0, polish)
    r0, r1, r2, r3 = r0 * s, r1 * s, r2 * s, r3 * s
    if polish and n > 0:
        r0, r1, r2, r3 = _sort4(r0, r1, r2, r3)
        # dedupe: a root may move at most half-way to its neighbour, so polishing
        # can never turn two distinct roots into one
        g01 = r1 - r0
        g12 = r2 - r1 if n > 2 else INF
        g23 = r3 - r2 if n > 2 else INF
        r0 = _newton_polish(a, b, c, d, e, r0, POLISH_STEPS, 0.5 * g01)
        r1 = _newton_polish(a, b, c, d, e, r1, POLISH_STEPS, 0.5 * min(g01, g12))
        if n > 2:
            r2 = _newton_polish(a, b, c, d, e, r2, POLISH_STEPS, 0.5 * min(g12, g23))
            r3 = _newton_polish(a, b, c, d, e, r3, POLISH_STEPS, 0.5 * g23)
    r0, r1, r2, r3 = _sort4(r0, r1, r2, r3)
    return n, r0, r1, r2, r3, berr


@scalar
def solve_quartic(a, b, c, d, e):
    """Real roots of a x^4 + b x^3 + c x^2 + d x + e: (n, r0..r3) ascending, unused = inf.

    Ferrari with the largest resolvent root, Newton on the factor coefficients,
    then POLISH_STEPS Newton steps per root on the original polynomial.
    """
    n, r0, r1, r2, r3, berr = _quartic(a, b, c, d, e, True)
    return n, r0, r1, r2, r3


@scalar
def solve_quartic_unpolished(a, b, c, d, e):
    """The closed form alone (Ferrari, cancellation-free factors), for the benchmark."""
    n, r0, r1, r2, r3, berr = _quartic(a, b, c, d, e, False)
    return n, r0, r1, r2, r3


# --------------------------------------------------------------------------- monotone brackets

@scalar
def _eval_deg(p, deg, x):
    v = 0.0
    for i in range(deg, -1, -1):
        v = v * x + p[i]
    return v


@scalar
def _normalise(p, deg):
    """Scale to max |coefficient| ~ 1 by a power of two: exact, keeps every sign and
    every root, and keeps Horner's sums from overflowing."""
    m = 0.0
    for i in range(deg + 1):
        m = max(m, abs(p[i]))
    if m == 0.0 or not math.isfinite(m):
        return p
    s = _pow2_near(m)
    return (p[0] / s, p[1] / s, p[2] / s, p[3] / s, p[4] / s)


@scalar
def _value(p, deg, x):
    """p(x) by Horner and whether it is within twice Horner's running error bound
    (Higham, Accuracy and Stability of Numerical Algorithms, 2nd ed., Alg. 5.1):
    then its sign is not to be trusted and p may have a root there. The running
    bound follows the partial sums actually formed, so where they cancel it is
    far tighter than u sum |c_i||x|^i (a pair 2e-5 from the axis stays a pair)."""
    v = p[deg]
    mu = 0.5 * abs(v)
    ax = abs(x)
    for i in range(deg - 1, -1, -1):
        v = v * x + p[i]
        mu = mu * ax + abs(v)
    return v, not (abs(v) > 2.0 * U * (2.0 * mu - abs(v)))


@scalar
def _sign(v):
    return 1 if v > 0.0 else (-1 if v < 0.0 else 0)


@scalar
def _sign_beside(p, deg, root, direction):
    """Walk from root (direction +1 or -1) in doubling steps until the sign of p is
    reliable (`_value` not in the noise) and return it; 0 if the walk leaves the finite
    numbers first. Near a root p is noise; past that point not."""
    w = 4.0 * U * max(abs(root), 1e-300)
    for _ in range(1100):
        x = root + direction * w
        if not math.isfinite(x):
            return 0
        v, noise = _value(p, deg, x)
        if not noise:
            return _sign(v)
        w *= 2.0
    return 0


@scalar
def _split(x0, x1):
    """A point strictly between x0 < x1 if there is one (else x0 or x1): the
    geometric mean while the ends differ by more than a factor of 4 (a bracket over
    many orders of magnitude shrinks in a few steps), else the midpoint."""
    if x0 < 0.0 < x1:
        return 0.0
    if x0 > 0.0 and x1 > 4.0 * x0:
        return math.sqrt(x0) * math.sqrt(x1)       # never under- or overflows
    if x1 < 0.0 and x0 < 4.0 * x1:
        return -(math.sqrt(-x0) * math.sqrt(-x1))
    return 0.5 * x0 + 0.5 * x1                     # never overflows


@scalar
def _bisect(p, deg, x0, s0, x1):
    """The root of p in (x0, x1), where p is monotone and changes sign (s0 = its sign
    at x0): bisection on the sign, down to adjacent doubles."""
    for _ in range(2200):                          # float64 bisection ends long before
        mid = _split(x0, x1)
        if mid <= x0 or mid >= x1:
            break
        pm = _eval_deg(p, deg, mid)
        if pm == 0.0:
            return mid
        if (pm > 0.0) == (s0 > 0):
            x0 = mid
        else:
            x1 = mid
    return x1


@scalar
def _put(n, out0, out1, out2, out3, out4, out5, x):
    """Append x to the roots found so far (six slots: a level may list a cluster's
    root once too often before `_trim`)."""
    if n == 0:
        out0 = x
    elif n == 1:
        out1 = x
    elif n == 2:
        out2 = x
    elif n == 3:
        out3 = x
    elif n == 4:
        out4 = x
    elif n == 5:
        out5 = x
    return min(n + 1, 6), out0, out1, out2, out3, out4, out5


_new_six = stack_array(numba.types.float64, 6)  # `_trim`'s roots (a scalar makes no arrays)


@scalar
def _trim(n, r0, r1, r2, r3, r4, r5, deg):
    """At most deg of the n ascending roots: a polynomial of degree deg has no more,
    so any extra is a cluster's root listed twice by the noise rules of
    `_roots_between`; drop one of the closest pair each time, which keeps every
    isolated root."""
    r = _new_six()
    r[0], r[1], r[2], r[3], r[4], r[5] = r0, r1, r2, r3, r4, r5
    while n > deg:
        k = 1
        for i in range(2, n):
            if r[i] - r[i - 1] < r[k] - r[k - 1]:
                k = i
        for i in range(k, n - 1):
            r[i] = r[i + 1]
        r[n - 1] = INF
        n -= 1
    return n, r[0], r[1], r[2], r[3]


@scalar
def _roots_between(p, deg, lo, hi, m, k0, k1, k2, k3):
    """Roots of p in [lo, hi], given the m real roots k0 <= k1 <= ... of its
    derivative (those outside (lo, hi) are skipped). Between two such breakpoints p
    is monotone: it has a root there exactly when its sign changes, and then one,
    found by bisection. The computed sign decides, even inside the rounding noise
    (it is usually right there, and a wrong one only moves a root within its
    tolerance). A breakpoint or an end where p is 0, or a breakpoint inside p's
    noise with the sign p has on both sides beyond, is a root, listed twice when p
    has the same sign on both sides: even multiplicity, or a complex pair inside the
    rounding band (the don't-care case, NUMERICS 9). At most deg roots come out
    (`_trim`)."""
    n = 0
    o0, o1, o2, o3, o4, o5 = INF, INF, INF, INF, INF, INF
    x_prev = lo
    s_prev = 0
    for k in range(-1, m + 1):
        x = lo if k < 0 else (hi if k == m else (k0 if k == 0 else (k1 if k == 1 else (
            k2 if k == 2 else k3))))
        if 0 <= k < m and not (x_prev < x < hi):   # outside, or a repeated breakpoint
            continue
        if k == m and not (x_prev < x):
            break
        v, noise = _value(p, deg, x)
        sg = _sign(v)
        if k >= 0 and sg != 0 and s_prev != 0 and sg != s_prev:
            n, o0, o1, o2, o3, o4, o5 = _put(n, o0, o1, o2, o3, o4, o5,
                                             _bisect(p, deg, x_prev, s_prev, x))
        times = 1 if sg == 0 else 0
        if noise and (sg == 0 or (0 <= k < m)):
            s_left = _sign_beside(p, deg, x, -1.0)
            s_right = _sign_beside(p, deg, x, 1.0)
            if s_left != 0 and s_left == s_right and (sg == 0 or sg == s_left):
                times = 2
        if k >= 0 and times > 0 and (s_prev == 0 or (sg != 0 and s_prev != sg)):
            # the root just listed at x_prev (p = 0 there) or found in (x_prev, x) is
            # one of this cluster's roots (between breakpoints p has at most one)
            times -= 1
        for _ in range(times):
            n, o0, o1, o2, o3, o4, o5 = _put(n, o0, o1, o2, o3, o4, o5, x)
        x_prev, s_prev = x, sg
    return _trim(n, o0, o1, o2, o3, o4, o5, deg)


@scalar
def real_roots_in_interval(c4, c3, c2, c1, c0, lo, hi):
    """Real roots of c4 x^4 + ... + c0 in [lo, hi] by monotone brackets (docs/roots.md).

    The root of the linear derivative brackets the roots of the quadratic one, those
    bracket the roots of the cubic one, and those the roots of p: each level is
    exact up to the rounding of its own evaluation (no remainder sequence that
    loses digits, as a floating-point Sturm chain does). Guaranteed, up to the
    rounding of p itself, but slow: the fallback of solve_quartic_in_interval and
    the oracle of the tests. The degree may drop. A root where p keeps its sign
    (even multiplicity) is returned twice.
    """
    raw = (c0, c1, c2, c3, c4)
    if not (lo <= hi) or not (math.isfinite(c0) and math.isfinite(c1) and math.isfinite(c2)
                              and math.isfinite(c3) and math.isfinite(c4)):
        return 0, INF, INF, INF, INF               # (NaN or infinite coefficients: none)
    deg = 4
    while deg > 0 and raw[deg] == 0.0:
        deg -= 1
    p = _normalise(raw, deg)
    while deg > 0 and p[deg] == 0.0:               # a subnormal lead can underflow
        deg -= 1
    if deg == 0:
        return 0, INF, INF, INF, INF
    # Cauchy bound: every root has |x| < 1 + max |c_i / c_n|; it makes lo, hi finite.
    # Capped at ROOT_MAX, so that Horner's sums (max |c_i| = 1, |x|^4 <= 2^1020) never
    # overflow: roots farther out are not searched
    bound = 0.0
    for i in range(deg):
        bound = max(bound, abs(p[i] / p[deg]))
    bound = min(2.0 * (1.0 + bound), ROOT_MAX)
    lo = max(lo, -bound)
    hi = min(hi, bound)
    if not (lo <= hi):
        return 0, INF, INF, INF, INF
    # the derivatives of order deg - 1 (linear) down to 0 (p), each from the roots
    # of the one above
    m, k0, k1, k2, k3 = 0, INF, INF, INF, INF
    for order in range(deg - 1, -1, -1):
        d = p
        for _ in range(order):
            d = (d[1], 2.0 * d[2], 3.0 * d[3], 4.0 * d[4], 0.0)
        d = _normalise(d, deg - order)
        m, k0, k1, k2, k3 = _roots_between(d, deg - order, lo, hi, m, k0, k1, k2, k3)
    return m, k0, k1, k2, k3


# --------------------------------------------------------------------------- pipeline

@scalar
def _residual_ok(a, b, c, d, e, t):
    p, dp, s = _horner4(a, b, c, d, e, t)
    return abs(p) <= RESIDUAL_TOL * s


@scalar
def _sign_if_reliable(a, b, c, d, e, t):
    """+1/-1 for the sign of p(t), 0 when rounding could have flipped it."""
    if not math.isfinite(t):
        return 0
    p, dp, s = _horner4(a, b, c, d, e, t)
    if not (abs(p) > 16.0 * U * s):
        return 0
    return 1 if p > 0.0 else -1


@scalar
def solve_quartic_in_interval(a, b, c, d, e, lo, hi):
    """Real roots in [lo, hi] (NUMERICS 2.5 steps 2-4), the torus entry point.

    Closed form + polish, clip to [lo, hi], then check: the factorisation must be
    backward stable (a root pair can vanish silently otherwise), every kept root
    must have a small residual, and the count must have the parity that the signs
    of p(lo) and p(hi) demand (same sign -> even, e.g. the bounding-sphere entry and
    exit of a torus). If a check fails, `real_roots_in_interval` redoes the interval.
    """
    n, r0, r1, r2, r3, berr = _quartic(a, b, c, d, e, True)
    m = 0
    k0, k1, k2, k3 = INF, INF, INF, INF
    ok = berr <= FACTOR_TOL
    for i in range(4):
        t = r0 if i == 0 else (r1 if i == 1 else (r2 if i == 2 else r3))
        if i >= n or not (lo <= t <= hi):
            continue
        if not _residual_ok(a, b, c, d, e, t):
            ok = False
        m, k0, k1, k2, k3, _, _ = _put(m, k0, k1, k2, k3, INF, INF, t)
    if ok:
        slo = _sign_if_reliable(a, b, c, d, e, lo)
        shi = _sign_if_reliable(a, b, c, d, e, hi)
        if slo != 0 and shi != 0:
            expect_odd = slo != shi
            if (m % 2 == 1) != expect_odd:
                ok = False
    if ok:
        return m, k0, k1, k2, k3
    return real_roots_in_interval(a, b, c, d, e, lo, hi)
