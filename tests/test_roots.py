"""Property tests for rtpy.roots (NUMERICS.md sections 1, 2 and 9).

Inputs are built from the answer: choose the roots, expand with mpmath, round the
coefficients to double. The reference is mpmath.polyroots on those exact doubles,
never the nominal roots (NUMERICS 0 and the 2.4 trap). Tolerances are those of
NUMERICS 9: 16 u kappa for a simple root, kappa = sum |c_i| |t|^i / |p'(t)|, and
(16 u sum |c_i||t|^i / |p^(m)(t)/m!|)^(1/m) inside a cluster of multiplicity m; we
take the smallest of these bounds over m, which picks the right one.
"""
import math
import os
from fractions import Fraction
import subprocess
import sys

import mpmath
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from rtpy.roots import (real_roots_in_interval, solve_cubic, solve_quadratic,
                        solve_quadratic_naive, solve_quartic, solve_quartic_in_interval,
                        solve_quartic_unpolished)

U = 2.0 ** -53
INF = math.inf
mpmath.mp.dps = 50

SETTINGS = settings(max_examples=200, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


# --------------------------------------------------------------------------- oracle

def trim(coeffs):
    """Drop leading zero coefficients (the solvers drop the degree the same way)."""
    coeffs = list(coeffs)
    while coeffs and coeffs[0] == 0.0:
        coeffs.pop(0)
    return coeffs


def _squarefree_parts(c):
    """Yun's algorithm on the exact rational coefficients (high -> low):
    [(factor, multiplicity)], so polyroots never sees an exact multiple root
    (Durand-Kerner crawls there)."""
    def trim_f(p):
        while p and p[0] == 0:
            p = p[1:]
        return p

    def deriv(p):
        n = len(p) - 1
        return trim_f([ci * (n - i) for i, ci in enumerate(p[:-1])])

    def divmod_(a, b):
        a = list(a)
        q = []
        while len(a) >= len(b):
            f = a[0] / b[0]
            q.append(f)
            a = [x - f * y for x, y in zip(a, b + [0] * (len(a) - len(b)))][1:]
        return q, trim_f(a)

    def gcd(a, b):
        while b:
            a, b = b, divmod_(a, b)[1]
        return [x / a[0] for x in a]

    out = []
    g = gcd(c, deriv(c))
    w = divmod_(c, g)[0]
    y = divmod_(deriv(c), g)[0]
    k = 1
    while len(w) > 1:
        z = trim_f([a - b for a, b in zip(_pad(y, max(len(y), len(deriv(w)))),
                                           _pad(deriv(w), max(len(y), len(deriv(w)))))])
        h = gcd(w, z) if z else w
        if len(h) > 1:
            out.append((h, k))
        w = divmod_(w, h)[0]
        y = divmod_(z, h)[0] if z else []
        k += 1
    return out


def _pad(p, n):
    return [Fraction(0)] * (n - len(p)) + list(p)


def reference_roots(coeffs):
    """All complex roots (with multiplicity) of the polynomial with exactly these
    double coefficients."""
    c = [Fraction(x) for x in trim(coeffs)]
    if len(c) < 2:
        return []
    roots = []
    for factor, mult in _squarefree_parts(c):
        f = [mpmath.mpf(x.numerator) / x.denominator for x in reversed(factor)]
        if len(f) == 2:
            found = [-f[0] / f[1]]
        else:
            try:
                found = mpmath.polyroots(f, maxsteps=200, extraprec=200, asc=True)
            except mpmath.mp.NoConvergence:      # tight (not exact) cluster: try harder
                found = mpmath.polyroots(f, maxsteps=3000, extraprec=400, asc=True)
        roots += list(found) * mult
    return roots


class Reference:
    """Reference roots with what the NUMERICS 9 tolerance needs, computed once."""

    def __init__(self, coeffs):
        c = trim(coeffs)
        self.deg = len(c) - 1
        self.abs_coeffs = [abs(mpmath.mpf(ci)) for ci in c]
        self.roots = reference_roots(coeffs)
        self.taylor = [[abs(t) for t in taylor(coeffs, z)] for z in self.roots]
        self.tols = [self.tolerance(i) for i in range(len(self.roots))]

    def tolerance(self, i, t_abs=0.0):
        z = self.roots[i]
        t = max(abs(z), mpmath.mpf(t_abs))
        scale = sum(a * t ** (self.deg - k) for k, a in enumerate(self.abs_coeffs))
        best = mpmath.inf
        for m, tm in enumerate(self.taylor[i]):
            if m and tm:
                best = min(best, (16 * U * scale / tm) ** (mpmath.mpf(1) / m))
        return float(max(best, 4 * U * abs(z), 1e-300))


def taylor(coeffs, z):
    """p^(m)(z)/m! for m = 0..deg, by repeated synthetic division (exact in mp)."""
    c = [mpmath.mpf(x) for x in trim(coeffs)]
    out = []
    while c:
        acc = mpmath.mpc(0)
        rest = []
        for ci in c:
            acc = acc * z + ci
            rest.append(acc)
        out.append(rest.pop())
        c = rest
    return out


def is_real(z):
    return mpmath.im(z) == 0


def check_roots(coeffs, result, lo=-INF, hi=INF, isolation=4.0):
    """Compare a solver's (n, r0, ...) with the reference, inside [lo, hi].

    - every returned root is within tolerance of a reference root (or of a
      grazing complex pair);
    - every real reference root that is isolated (no other root within
      `isolation` times the two tolerances) is found;
    - when every root in the interval is isolated, the count is exact.
    """
    n, got = result[0], sorted(result[1:1 + result[0]])
    assert all(not math.isnan(g) for g in result[1:]), result
    assert list(result[1 + n:]) == [INF] * (len(result) - 1 - n), result
    ref = Reference(coeffs)
    refs, tols = ref.roots, ref.tols
    # tangency band (NUMERICS 1.4, 2.3, 9): a complex pair within sqrt(u) S of the
    # real axis is a grazing ray, where a double hit and a miss are both acceptable
    band = math.sqrt(U) * max([1.0] + [float(abs(z)) for z in refs])
    for g in got:
        assert lo <= g <= hi, (g, result)
        errs = [abs(g - z) - ref.tolerance(i, abs(g)) for i, z in enumerate(refs)]
        grazing = [abs(g - z) - 2 * band for z in refs
                   if not is_real(z) and abs(mpmath.im(z)) <= band]
        assert min(errs + grazing) <= 0.0, (g, refs, result, coeffs)
    ambiguous = False
    expected = 0
    for i, z in enumerate(refs):
        near = [j for j, w in enumerate(refs)
                if j != i and abs(w - z) <= isolation * (tols[i] + tols[j])]
        inside = lo <= float(mpmath.re(z)) <= hi
        margin = isolation * tols[i]
        # a root within its tolerance of an end may be counted whichever side it is
        # on, so then the count is not checked (each root found still is)
        at_end = abs(float(mpmath.re(z)) - lo) <= margin or abs(float(mpmath.re(z)) - hi) <= margin
        if at_end or near or (not is_real(z) and abs(mpmath.im(z)) <= max(margin, band)):
            ambiguous = ambiguous or inside or at_end
            continue
        if is_real(z) and inside:
            expected += 1
            assert any(abs(g - z) <= ref.tolerance(i, abs(g)) for g in got), \
                (z, result, coeffs)
    if not ambiguous:
        assert n == expected, (result, refs, coeffs)


# --------------------------------------------------------------------------- strategies

def signed_magnitude(lo_exp, hi_exp):
    return st.tuples(st.floats(lo_exp, hi_exp), st.booleans()).map(
        lambda t: (-1.0 if t[1] else 1.0) * 10.0 ** t[0])


@st.composite
def roots_and_coefficients(draw, degree, lo_exp=-8.0, hi_exp=8.0, clusters=True):
    """Choose the roots (clusters, doubles, wide ranges, complex pairs), expand exactly,
    round the coefficients to double. Returns (coefficients high->low, nominal roots)."""
    pairs = draw(st.integers(0, degree // 2))
    roots = []
    for _ in range(pairs):
        re = draw(signed_magnitude(lo_exp, hi_exp))
        im = abs(re) * 10.0 ** draw(st.floats(-6.0, 1.0))
        roots += [mpmath.mpc(re, im), mpmath.mpc(re, -im)]
    while len(roots) < degree:
        real = [r for r in roots if mpmath.im(r) == 0]
        if clusters and real and draw(st.booleans()):
            base = draw(st.sampled_from(real))      # a cluster or an exact double root
            rel = draw(st.sampled_from([0.0, 1e-12, 1e-9, 1e-6, 1e-3, 1e-1]))
            roots.append(mpmath.mpf(base) * (1 + rel * draw(st.sampled_from([-1, 1]))))
        else:
            roots.append(mpmath.mpf(draw(signed_magnitude(lo_exp, hi_exp))))
    if not clusters:                                 # keep every root 1% apart
        for i, r in enumerate(roots):
            for w in roots[:i]:
                assume(abs(r - w) > 1e-2 * max(abs(r), abs(w)))
    lead = draw(signed_magnitude(-3.0, 3.0))
    poly = [mpmath.mpf(lead)]
    for r in roots:                                  # multiply by (x - r), exactly
        poly = [a - r * b for a, b in zip(poly + [0], [0] + poly)]
    coeffs = [float(mpmath.re(c)) for c in poly]
    assume(all(math.isfinite(c) for c in coeffs))
    return coeffs, roots


finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e300, max_value=1e300)


# --------------------------------------------------------------------------- quadratic

@SETTINGS
@given(roots_and_coefficients(2))
def test_quadratic_roots_match_mpmath_within_numerics_tolerance(case):
    coeffs, _ = case
    check_roots(coeffs, solve_quadratic(*coeffs))


@SETTINGS
@given(finite, finite, finite)
@example(1.0, 0.0, -4.0)
@example(1.0, -0.0, 0.0)
@example(0.0, 0.0, 1.0)
@example(1e-320, 1.0, 1.0)
@example(1e300, 1e300, 1e300)
def test_quadratic_never_returns_nan(a, b, c):
    n, t0, t1 = solve_quadratic(a, b, c)
    assert not math.isnan(t0) and not math.isnan(t1)
    assert t0 <= t1
    assert n in (0, 1, 2)
    if n == 0:
        assert t0 == t1 == INF


def test_double_root_is_returned_twice():
    assert solve_quadratic(1.0, -6.0, 9.0) == (2, 3.0, 3.0)
    assert solve_quadratic(2.0, 0.0, 0.0) == (2, 0.0, 0.0)
    n, *r = solve_cubic(1.0, -4.0, 5.0, -2.0)            # (x-1)^2 (x-2)
    assert n == 3 and r[0] == pytest.approx(1.0, abs=1e-7) and r[1] == pytest.approx(1.0, abs=1e-7)
    # fourfold roots with exact coefficients: all four, within 2^-13 (about u^(1/4))
    # of the root (before, n = 0 passed too)
    for coeffs, root in (((1.0, -4.0, 6.0, -4.0, 1.0), 1.0),         # (x-1)^4
                         ((1.0, -8.0, 24.0, -32.0, 16.0), 2.0),      # (x-2)^4
                         ((16.0, -32.0, 24.0, -8.0, 1.0), 0.5)):     # (2x-1)^4
        n, *r = solve_quartic(*coeffs)
        assert n == 4 and all(abs(x - root) <= 2.0 ** -13 * root for x in r), (coeffs, n, r)
    n, *r = real_roots_in_interval(0.0, 1.0, -4.0, 5.0, -2.0, -10.0, 10.0)
    assert n == 3 and r[0] == r[1] and abs(r[0] - 1.0) < 1e-7 and abs(r[2] - 2.0) < 1e-12


def test_no_real_roots_gives_zero_and_inf():
    assert solve_quadratic(1.0, 0.0, 1.0) == (0, INF, INF)
    assert solve_quartic(1.0, 0.0, 2.0, 0.0, 1.0)[0] == 0          # (x^2 + 1)^2 ... tangent pair
    assert solve_quartic(1.0, 0.0, 0.0, 0.0, 1.0) == (0, INF, INF, INF, INF)


def test_zero_b_uses_copysign_not_sign():
    # np.sign(0) = 0 would give q = 0 and a 0/0 root
    assert solve_quadratic(1.0, 0.0, -4.0) == (2, -2.0, 2.0)
    assert solve_quadratic(1.0, -0.0, -4.0) == (2, -2.0, 2.0)
    assert solve_quadratic(1.0, 0.0, 0.0) == (2, 0.0, 0.0)


def test_zero_leading_coefficient_gives_the_linear_root():
    # ray parallel to a cone generator: origin (0,0,-1), direction (0,1,1)/sqrt2 on
    # x^2 + z^2 - y^2 = 0. a = 0 exactly; the hit is (0, .5, -.5) at t = 1/sqrt2
    # (The Ray Tracer Challenge quotes 0.35355 because it uses t = -c/(2b).)
    d = 1.0 / math.sqrt(2.0)
    a = d * d - d * d
    b = 2.0 * (-1.0) * d
    c = 1.0
    n, t0, t1 = solve_quadratic(a, b, c)
    assert (n, t1) == (1, INF) and t0 == pytest.approx(1.0 / math.sqrt(2.0), rel=4 * U)
    assert solve_quadratic(0.0, 0.0, 1.0) == (0, INF, INF)       # parallel to a cylinder axis
    assert solve_quadratic(0.0, 0.0, 0.0) == (0, INF, INF)


def test_careful_quadratic_is_accurate_where_naive_is_not():
    # NUMERICS 1.1: sphere R = 1e6 at the origin, ray origin 1 unit above, 45 deg down
    R = 1e6
    o = (0.0, 0.0, R + 1.0)
    d = (math.sqrt(0.5), 0.0, -math.sqrt(0.5))
    a = sum(x * x for x in d)
    b = 2.0 * sum(x * y for x, y in zip(o, d))
    c = sum(x * x for x in o) - R * R
    near = min(float(mpmath.re(z)) for z in reference_roots([a, b, c]))
    careful = solve_quadratic(a, b, c)[1]
    naive = solve_quadratic_naive(a, b, c)[1]
    err_careful = abs(careful - near) / abs(near)
    err_naive = abs(naive - near) / abs(near)
    assert err_careful <= 2 * U
    assert err_naive > 1e-13 and err_naive > 1e3 * err_careful


# --------------------------------------------------------------------------- cubic

@SETTINGS
@given(roots_and_coefficients(3))
@example(([1.0, -6.0, 11.0, -6.0], None))
@example(([1.0, 1.732, 1.0, 1.2704], None))
@example(([1e-12, 1.0, -3.0, 2.0], None))       # a -> 0: one root near -1e12
def test_cubic_roots_match_mpmath_within_numerics_tolerance(case):
    coeffs, _ = case
    n, *r = solve_cubic(*coeffs)
    assert n in (1, 3)                              # a real cubic has 1 or 3 real roots
    check_roots(coeffs, (n, *r))


def test_highams_cubic_has_a_tiny_residual():
    # Higham (ASNA 2nd ed. pp. 480-481): x^3 + 1.732 x^2 + x + 1.2704 leaves a 1e-2
    # residual with plain Cardano; ours must be at rounding level.
    c = (1.0, 1.732, 1.0, 1.2704)
    n, r, _, _ = solve_cubic(*c)
    assert n == 1
    p = ((c[0] * r + c[1]) * r + c[2]) * r + c[3]
    s = ((abs(c[0]) * abs(r) + c[1]) * abs(r) + c[2]) * abs(r) + c[3]
    assert abs(p) <= 16 * U * s
    check_roots(list(c), (n, r, INF, INF))


def test_cubic_with_zero_leading_coefficient_is_a_quadratic():
    assert solve_cubic(0.0, 1.0, -3.0, 2.0) == (2, 1.0, 2.0, INF)
    assert solve_cubic(0.0, 0.0, 2.0, -1.0) == (1, 0.5, INF, INF)


# --------------------------------------------------------------------------- quartic

CELERITAS = [1.0, 19.534611, -48660.891842, -476217.617178, 57126150.652217]
DIAGRAMS = [1.0, -240.0, 25449.0, -1325880.0, 26471900.25]
TRAP = [1.0, -8.006, 24.036, -32.072, 16.048]


@SETTINGS
@given(roots_and_coefficients(4, clusters=False))
@example((CELERITAS, None))
@example((DIAGRAMS, None))
@example(([1.0, -10.0, 35.0, -50.0, 24.0], None))
def test_quartic_roots_match_mpmath_within_numerics_tolerance(case):
    coeffs, _ = case
    n, *r = solve_quartic(*coeffs)
    assert n % 2 == 0                               # real quartic: 0, 2 or 4 real roots
    # no clusters here: the closed form can lose or smear them (the trap, or four
    # roots within 1e-3); the pipeline below detects that and falls back to real_roots_in_interval
    check_roots(coeffs, (n, *r))


@SETTINGS
@given(roots_and_coefficients(4), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
@example((TRAP, None), 0.5, 0.6)
@example((CELERITAS, None), 0.0, 1.0)
def test_quartic_in_interval_finds_every_isolated_root(case, f_lo, f_hi):
    coeffs, _ = case
    reals = sorted(float(mpmath.re(z)) for z in reference_roots(coeffs)) or [0.0]
    span = max(abs(reals[0]), abs(reals[-1]), 1.0)
    lo = reals[0] - span * f_lo
    hi = reals[-1] + span * f_hi
    result = solve_quartic_in_interval(*coeffs, lo, hi)
    check_roots(coeffs, result, lo, hi)


def test_celeritas_quartic_needs_the_largest_resolvent_root():
    n, *r = solve_quartic(*CELERITAS)
    assert n == 4
    assert r == pytest.approx([-223.009, -39.885, 30.118, 213.242], abs=1e-3)
    check_roots(CELERITAS, (n, *r))


def test_diagrams_quartic_keeps_its_two_real_roots():
    for solver in (solve_quartic, solve_quartic_unpolished):
        n, *r = solver(*DIAGRAMS)
        assert n == 2 and r[:2] == pytest.approx([50.645, 69.355], abs=1e-3)
    check_roots(DIAGRAMS, solve_quartic_in_interval(*DIAGRAMS, 0.0, 100.0), 0.0, 100.0)


def test_trap_quartic_roots_are_those_of_its_doubles_not_2_2001_2002_2003():
    exact = mpmath.polyroots([mpmath.mpf("16.048"), mpmath.mpf("-32.072"), mpmath.mpf("24.036"),
                              mpmath.mpf("-8.006"), 1], maxsteps=400, extraprec=300, asc=True)
    assert sorted(abs(z - 2) < 1e-15 for z in exact) == [False, True, True, True]
    assert any(abs(z - mpmath.mpf("2.006")) < 1e-30 for z in exact)
    # rounded to double, the triple root splits by ~1e-4 (NUMERICS 2.4): the solvers
    # answer for that polynomial
    n, *r = solve_quartic_in_interval(*TRAP, 0.0, 10.0)
    assert n == 2 and abs(r[1] - 2.006) < 1e-7
    check_roots(TRAP, (n, *r), 0.0, 10.0)


def test_quartic_with_zero_leading_coefficient_is_a_cubic():
    assert solve_quartic(0.0, 1.0, -6.0, 11.0, -6.0)[0] == 3
    assert solve_quartic(0.0, 0.0, 0.0, 2.0, -1.0) == (1, 0.5, INF, INF, INF)
    assert solve_quartic(0.0, 0.0, 0.0, 0.0, 1.0) == (0, INF, INF, INF, INF)


def test_polishing_keeps_distinct_roots_distinct():
    coeffs = [1.0, -4.0, 6.0 - 1e-10, -4.0 + 2e-10, 1.0 - 1e-10]   # (x-1)^2 (x^2-2x+1-1e-10)
    n, *r = solve_quartic(*coeffs)
    assert n % 2 == 0
    check_roots(coeffs, (n, *r))


# --------------------------------------------------------------------------- real_roots_in_interval

@SETTINGS
@given(roots_and_coefficients(4, -3.0, 3.0), st.floats(-1.0, 1.0), st.floats(0.0, 2.0))
@example((TRAP, None), -1.0, 2.0)
# found by random runs against the floating-point Sturm chain this solver replaced:
# roots 1 and 1 - 1e-6 (one was lost), roots 1 and 1 - 1e-12 with lo on the lower
# (listed three times, so the root at 10 fell off the end), two complex pairs near 1
@example(([1.0, 18.000001, 161.000019, -379.99982, 199.9998], None), 0.0, 2.0)
@example(([1.0, -13.074606828321317, 33.89528186524798, -32.56674257406155,
           10.746067537134891], None), 0.0, 1.0)
@example(([1.0, -15.16227766016738, 58.94733192200639, -76.40783086349118,
           31.622776601652173], None), 0.0, 1.0)
@example(([0.1, -0.4, 0.6000000084989421, -0.40000001699788423, 0.10000000849894218], None),
         5.960464477539063e-08, 0.0)
def test_roots_in_the_interval_are_found(case, lo_frac, width):
    coeffs, _ = case
    reals = sorted(float(mpmath.re(z)) for z in reference_roots(coeffs)) or [0.0]
    span = max(abs(reals[0]), abs(reals[-1]), 1.0)
    lo = reals[0] + lo_frac * span
    hi = lo + width * span
    check_roots(coeffs, real_roots_in_interval(*coeffs, lo, hi), lo, hi)


def test_no_root_for_a_complex_pair_outside_the_rounding_band():
    # (x^2 - 0.2 x + 0.01 + 1e-13)(x^2 + 20 x + 200): the pair 0.1 +- 3.2e-7 i lies twice
    # the tangency band from the axis, and p >= 2e-11 there, far above its rounding
    # noise; the cancellation in a floating-point Sturm chain counted it as a double root
    coeffs = [1.0, 19.8, 196.0100000000001, -39.799999999998, 2.00000000002]
    assert real_roots_in_interval(*coeffs, -20.0, 20.0)[0] == 0
    check_roots(coeffs, real_roots_in_interval(*coeffs, 0.0, 1.0), 0.0, 1.0)


def test_interval_solver_lists_a_tangency_twice_and_a_near_pair_not_at_all():
    # (x - 1)^2 (x - 3)(x + 2): the double root is a breakpoint where p = 0
    n, *r = real_roots_in_interval(1.0, -3.0, -3.0, 11.0, -6.0, -5.0, 5.0)
    assert n == 4 and r == pytest.approx([-2.0, 1.0, 1.0, 3.0], rel=4 * U)
    # ((x - 1)^2 + 1e-4)((x - 1)^2 + 5.6e-10): p >= 5.6e-14 on the real line, just
    # above the a priori bound u sum |c_i||x|^i; Horner's running bound sees it
    coeffs = [1.0, -4.0, 6.000100000562341, -4.000200001124683, 1.0001000005623975]
    assert real_roots_in_interval(*coeffs, 0.0, 2.0)[0] == 0


def test_interval_solver_keeps_an_isolated_root_beside_a_tight_cluster():
    # three roots within 1e-5 of -0.9959 and one at 1.3819 (found in review: the noise
    # rules listed the cluster four times and the isolated root fell off the end)
    coeffs = [6.692342762520329, 10.746959839881095, -7.717171632678111,
              -20.906652810092236, -9.134863008106791]
    lo, hi = -2.9025731576525433, 2.7300132198680416
    result = real_roots_in_interval(*coeffs, lo, hi)
    assert abs(result[1 + result[0] - 1] - 1.38186569109) < 1e-9
    check_roots(coeffs, result, lo, hi)


def test_interval_solver_on_bad_and_extreme_input():
    nan = float("nan")
    assert real_roots_in_interval(1.0, nan, 1.0, 1.0, -1.0, 0.0, 10.0)[0] == 0
    assert real_roots_in_interval(nan, 1.0, 1.0, 1.0, 1.0, -10.0, 10.0)[0] == 0
    assert real_roots_in_interval(0.0, 0.0, 0.0, 1.0, INF, -10.0, 10.0)[0] == 0
    # roots beyond ROOT_MAX (5.8e76) are not searched, and nothing overflows into one
    for c in [(0.0, 0.0, 1e-20, 0.0, -1e290), (1e-300, 0.0, 0.0, 0.0, -1e10),
              (0.0, 0.0, 0.0, 1.0, -1e308), (5e-324, 0.0, 0.0, 0.0, -2.0)]:
        assert real_roots_in_interval(*c, -INF, INF)[0] == 0, c
    n, *r = real_roots_in_interval(0.0, 0.0, 0.0, 1.0, -1e76, -INF, INF)
    assert n == 1 and r[0] == pytest.approx(1e76, rel=4 * U)


def test_interval_solver_lists_a_double_root_on_an_end_twice():
    for lo, hi in [(1.0, 2.0), (0.0, 1.0), (1.0, 1.0)]:
        assert real_roots_in_interval(0.0, 0.0, 1.0, -2.0, 1.0, lo, hi) == (2, 1.0, 1.0, INF, INF)
    # (x - 1)^2 (x - 2)^2 on [1, 2]
    assert real_roots_in_interval(1.0, -6.0, 13.0, -12.0, 4.0, 1.0, 2.0) == (4, 1.0, 1.0, 2.0, 2.0)


def test_interval_solver_handles_dropped_degree_and_infinite_interval():
    n, *r = real_roots_in_interval(0.0, 0.0, 1.0, -3.0, 2.0, -INF, INF)
    assert n == 2 and r[:2] == pytest.approx([1.0, 2.0], rel=4 * U)
    assert real_roots_in_interval(0.0, 0.0, 0.0, 0.0, 5.0, -INF, INF)[0] == 0
    n, *r = real_roots_in_interval(*DIAGRAMS, -INF, INF)
    assert n == 2 and r[:2] == pytest.approx([50.645, 69.355], abs=1e-3)


def test_interval_solver_includes_roots_on_the_interval_ends():
    n, *r = real_roots_in_interval(0.0, 0.0, 1.0, -3.0, 2.0, 1.0, 2.0)
    assert n == 2 and r[:2] == pytest.approx([1.0, 2.0], rel=4 * U)


# --------------------------------------------------------------------------- no-JIT

def test_results_are_the_same_without_jit():
    script = (
        "from rtpy.roots import *\n"
        "print(repr([solve_quadratic(1.0, -3.0, 2.0), solve_quadratic(0.0, 0.0, 1.0),"
        " solve_cubic(1.0, -6.0, 11.0, -6.0), solve_cubic(1.0, 1.732, 1.0, 1.2704),"
        f" solve_quartic(*{CELERITAS}), solve_quartic_in_interval(*{TRAP}, 0.0, 10.0),"
        " real_roots_in_interval(0.0, 1.0, -4.0, 5.0, -2.0, -10.0, 10.0)]))\n")
    outs = []
    for flag in ("0", "1"):
        env = dict(os.environ, NUMBA_DISABLE_JIT=flag)
        outs.append(eval(subprocess.run([sys.executable, "-c", script], env=env, check=True,
                                        capture_output=True, text=True).stdout,
                         {"inf": INF, "np": np}))
    for jit, nojit in zip(*outs):
        assert jit[0] == nojit[0]
        assert list(nojit[1:]) == pytest.approx(list(jit[1:]), rel=1e-12)
