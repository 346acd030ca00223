"""Capped cylinder / truncated cone (rtpy/shapes/cylinder.py) against mpmath geometry.

References are computed with mpmath (dps 50) on the exact doubles the code received;
tolerances are NUMERICS.md §9 (u = 2^-53, S = the scale of the query).
"""
import math

import mpmath
import numpy as np
from hypothesis import assume, example, given, settings, strategies as st

from rtpy.shapes.cylinder import (BOTTOM, SIDE, TOP, cylinder_hits, cylinder_normal,
                                  cylinder_tangents, cylinder_uv, intersect_cylinder)
from rtpy.scene.nodes import CYLINDER
from tests.spawning import incoming, self_hits, spawned

mpmath.mp.dps = 50
U = 2.0 ** -53
SETTINGS = settings(max_examples=250, deadline=None)

radii = st.sampled_from([(1.0, 1.0), (1.0, 0.4), (0.3, 1.0), (1.0, 0.0), (0.0, 1.0),
                         (1.0, 1e-3), (1.0, 0.999999)])
unit = st.floats(0.0, 1.0)
sign = st.sampled_from([-1.0, 1.0])


def mp_line_f(o, d, a, b):
    """The wall quadratic A t^2 + 2B t + C in mpmath from the exact doubles."""
    o = [mpmath.mpf(x) for x in o]
    d = [mpmath.mpf(x) for x in d]
    a, s = mpmath.mpf(a), mpmath.mpf(b) - mpmath.mpf(a)
    rho0, rhod = a + s * o[2], s * d[2]
    return (d[0] ** 2 + d[1] ** 2 - rhod ** 2, o[0] * d[0] + o[1] * d[1] - rho0 * rhod,
            o[0] ** 2 + o[1] ** 2 - rho0 ** 2)


def mp_point(o, d, t):
    return [mpmath.mpf(o[i]) + mpmath.mpf(t) * mpmath.mpf(d[i]) for i in range(3)]


def mp_roots(A, B, C):
    """The real roots of A t² + 2B t + C in mpmath, stably (A can be 1e-50)."""
    if A == 0:
        return [-C / (2 * B)] if B != 0 else []
    disc = B * B - A * C
    if disc < 0:
        return []
    q = -(B + mpmath.sign(B) * mpmath.sqrt(disc)) if B != 0 else mpmath.sqrt(disc)
    return sorted([q / A, C / q]) if q != 0 else [mpmath.mpf(0), mpmath.mpf(0)]


def mp_interval(o, d, a, b):
    """The exact line's (lo, hi) inside the capped solid, None when it misses: where
    F <= 0, clipped to 0 <= z <= 1, in mpmath on the exact doubles (an independent
    account of what `_unit_cylinder_hits` computes)."""
    A, B, C = mp_line_f(o, d, a, b)
    inf, roots = mpmath.inf, mp_roots(A, B, C)
    if A > 0:
        pieces = [tuple(roots)] if roots else []
    elif A < 0:
        pieces = [(-inf, roots[0]), (roots[1], inf)] if roots else [(-inf, inf)]
    elif roots:  # linear: 2B t + C <= 0
        pieces = [(-inf, roots[0])] if B > 0 else [(roots[0], inf)]
    else:
        pieces = [(-inf, inf)] if C <= 0 else []
    oz, dz = mpmath.mpf(o[2]), mpmath.mpf(d[2])
    if dz == 0:
        if not 0 <= oz <= 1:
            return None
        slab = (-inf, inf)
    else:
        slab = tuple(sorted([-oz / dz, (1 - oz) / dz]))
    best = None
    for lo, hi in pieces:
        lo, hi = max(lo, slab[0]), min(hi, slab[1])
        if lo <= hi and (best is None or hi - lo > best[1] - best[0]):
            best = (lo, hi)
    return best


def surface_distance(part, p, a, b):
    """|F|/|∇F| of the part the code reported, at the exact point."""
    x, y, z = p
    if part == BOTTOM:
        return abs(z)
    if part == TOP:
        return abs(z - 1)
    s = mpmath.mpf(b) - mpmath.mpf(a)
    rho = mpmath.mpf(a) + s * z
    f = x * x + y * y - rho * rho
    g = 2 * mpmath.sqrt(x * x + y * y + (rho * s) ** 2)
    return abs(f) / g if g > 0 else mpmath.mpf(0)


def parametric(part, u, v, a, b):
    """The manual's parametric form (object space, height 1)."""
    if part == SIDE:
        rho = a + (b - a) * v
        return np.array([rho * math.cos(2 * math.pi * u), rho * math.sin(2 * math.pi * u), v])
    radius = a if part == BOTTOM else b
    z = 0.0 if part == BOTTOM else 1.0
    return np.array([u * radius * math.cos(2 * math.pi * v), u * radius * math.sin(2 * math.pi * v), z])


def unit_normal(part, p, a, b):
    n = np.array(cylinder_normal(part, *p, a, b))
    return n / np.linalg.norm(n)


# ------------------------------------------------------------------ random rays

@SETTINGS
@given(ab=radii, k=st.floats(-1, 6), o=st.tuples(*[st.floats(-1, 1)] * 3),
       target=st.tuples(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2), st.floats(-0.2, 1.2)),
       dscale=st.floats(1e-3, 1e3))
def test_hits_of_random_rays_lie_on_the_surface(ab, k, o, target, dscale):
    a, b = ab
    o = np.array(o) * 10.0 ** k
    d = (np.array(target) - o) * dscale / max(1.0, 10.0 ** k)
    assume(np.linalg.norm(d) > 0)
    n, t0, t1, _, _, k0, k1, _, _ = cylinder_hits(*o, *d, a, b)
    assert n in (0, 2)
    for t, part in ((t0, k0), (t1, k1))[:n]:
        assert math.isfinite(t)
        p = mp_point(o, d, t)
        scale = max(np.abs(o).max(), 1.0, abs(t) * np.linalg.norm(d))
        assert surface_distance(part, p, a, b) <= 16 * U * scale
        # and inside the part's range
        assert -16 * U * scale <= p[2] <= 1 + 16 * U * scale
    if n == 2:
        assert t0 <= t1


# ------------------------------------------------------------------ aimed rays

@SETTINGS
@given(ab=radii, part=st.sampled_from([SIDE, SIDE, BOTTOM, TOP]), u=unit,
       v=st.floats(0.02, 0.98), log_cos=st.floats(-12, 0), phi=st.floats(0, 2 * math.pi),
       k=st.floats(-6, 10))
@example(ab=(1.0, 1.0), part=SIDE, u=0.25, v=0.5, log_cos=-12.0, phi=0.0, k=10.0)
@example(ab=(1.0, 1e-3), part=SIDE, u=0.1, v=0.9, log_cos=0.0, phi=0.0, k=8.0)
def test_ray_aimed_at_a_surface_point_hits_it(ab, part, u, v, log_cos, phi, k):
    a, b = ab
    if part != SIDE:
        radius = a if part == BOTTOM else b
        assume(radius > 0)
        u = 0.02 + 0.96 * u  # away from the rim and the centre
    p = parametric(part, u, v, a, b)
    nrm = unit_normal(part, p, a, b)
    cos_theta = 10.0 ** log_cos
    d = incoming(nrm, cos_theta, phi)
    t_nom = 10.0 ** k
    o = p - t_nom * d
    # reference: the exact line of the doubles o, d against the part's surface
    if part == SIDE:
        roots = mp_roots(*mp_line_f(o, d, a, b))
        if not roots:
            return  # the rounded line misses: don't care
    else:
        zc = 0 if part == BOTTOM else 1
        roots = [(zc - mpmath.mpf(o[2])) / mpmath.mpf(d[2])]
    ref = min(roots, key=lambda r: abs(r - t_nom))
    scale = max(np.abs(o).max(), 1.0, t_nom)
    # §9's 16·u·S/|cosθ|, for every θ: the wall is ruled, so a ray along a ruling is
    # flat, not tangent (no √u regime); and F's gradient shrinks like ρ toward an apex,
    # so the bound grows by 1/(ρ√(1 + s²)) there (F is singular at the apex; before,
    # S/(ρ√(1 + s²)), which let a far ray be wrong by 16u·S²)
    rho = a + (b - a) * p[2] if part == SIDE else 1.0
    tol = 16 * U * scale / cos_theta * max(1.0, 1.0 / (rho * math.hypot(1.0, b - a)))
    if len(roots) == 2 and abs(roots[1] - roots[0]) < 2 * tol:
        return  # a near-double root: hit or miss both fine
    n, *ts = cylinder_hits(*o, *d, a, b)[:3]
    assert n == 2
    assert min(abs(mpmath.mpf(t) - ref) for t in ts) <= tol


# ------------------------------------------------------------------ grazing, rims

@SETTINGS
@given(ab=radii, u=unit, v=st.floats(0.0, 1.0), log_eps=st.floats(-17, -3), s=sign,
       tilt=st.floats(-1e-6, 1e-6), k=st.floats(-2, 6))
def test_grazing_rays_give_two_hits_or_none(ab, u, v, log_eps, s, tilt, k):
    """A line passing the wall at 10^log_eps, nearly tangent: where the exact line's
    interval is longer than the roots' rounding, both ends within it; where it misses
    by more than F's rounding, no hit; never one hit."""
    a, b = ab
    p = parametric(SIDE, u, v, a, b)
    nrm = unit_normal(SIDE, p, a, b)
    tangent = np.cross(nrm, [0.0, 0.0, 1.0])
    if np.linalg.norm(tangent) == 0:
        return
    tangent /= np.linalg.norm(tangent)
    d = tangent + tilt * nrm
    o = p + s * 10.0 ** log_eps * nrm - 10.0 ** k * d
    n, t0, t1, *_ = cylinder_hits(*o, *d, a, b)
    assert n in (0, 2)
    A, B, C = mp_line_f(o, d, a, b)  # (A ≈ 1: d is nearly horizontal)
    scale = max(np.abs(o).max(), 1.0, 10.0 ** k)
    # a root near a double one moves by √(δF/A) for an error δF in F: the line moved by
    # rounding (16u·S, F's gradient is about 2 there) and F's own near the wall (16u)
    slack = float(mpmath.sqrt((32 * U * scale + 16 * U) / A) + 16 * U * scale / A)
    exact = mp_interval(o, d, a, b)
    if exact is None:
        if B * B - A * C < -2 * (32 * U * scale + 16 * U) * A:  # F > twice its δF all along
            assert n == 0
        return
    if exact[1] - exact[0] > 2 * slack:
        assert n == 2
        assert abs(t0 - exact[0]) <= slack and abs(t1 - exact[1]) <= slack, (t0, t1, exact)


@SETTINGS
@given(ab=radii, top=st.booleans(), u=unit, log_wall=st.floats(-9, 0), log_cap=st.floats(-9, 0),
       along=st.floats(-1, 1), k=st.floats(-3, 6))
def test_rays_through_the_rim_are_counted_once(ab, top, u, log_wall, log_cap, along, k):
    """Side and cap meet at the rim at the same t: one entry, one exit, never more. A
    line that enters through both at the rim (cosines 10^log_wall and 10^log_cap
    against their normals, or near that) gets the exact entry to within §9's
    16u·S/cos of the shallower of the two."""
    a, b = ab
    radius = b if top else a
    assume(radius > 0)
    th = 2 * math.pi * u
    p = np.array([radius * math.cos(th), radius * math.sin(th), 1.0 if top else 0.0])
    n_wall, n_cap = unit_normal(SIDE, p, a, b), unit_normal(TOP if top else BOTTOM, p, a, b)
    rim = np.cross(n_wall, n_cap)
    d = -(10.0 ** log_wall) * n_wall - (10.0 ** log_cap) * n_cap + along * rim / np.linalg.norm(rim)
    d /= np.linalg.norm(d)
    o = p - 10.0 ** k * d
    n, t0, t1, _, _, k0, k1, _, _ = cylinder_hits(*o, *d, a, b)
    assert n in (0, 2)
    if n == 2:
        assert t0 <= t1 and math.isfinite(t0) and math.isfinite(t1)
    cos_in = min(-d @ n_wall, -d @ n_cap)
    if cos_in <= 0:
        return  # (a cone's wall leans over its cap) it only touches the rim: either answer
    scale = max(np.abs(o).max(), 1.0, 10.0 ** k)
    tol = 16 * U * scale / cos_in * max(1.0, 1.0 / (radius * math.hypot(1.0, b - a)))
    exact = mp_interval(o, d, a, b)
    if exact is not None and exact[1] - exact[0] > 2 * tol:
        assert n == 2 and abs(t0 - exact[0]) <= tol, (t0, exact, tol)


@SETTINGS
@given(ab=radii, u=unit, v=st.floats(0.01, 0.99), log_cos=st.floats(-20, -8),
       sign=st.sampled_from([-1.0, 0.0, 1.0]), phi=st.floats(0, 2 * math.pi))
@example(ab=(1.0, 1.0), u=0.1, v=0.5, log_cos=-16.0, sign=1.0, phi=0.0)
def test_a_line_from_the_wall_within_rounding_of_tangent_meets_it_only_there(
        ab, u, v, log_cos, sign, phi):
    """An origin on the wall to rounding and a direction tangent to rounding (the
    sphere's case of test_sphere, where c/q put a root anywhere): every wall root lies
    within the exact line's reach of its start, plus the rounding of a near-double
    root, √(16u/A); a line near a ruling (A small) is ill-conditioned along it."""
    a, b = ab
    p = parametric(SIDE, u, v, a, b)
    d = incoming(unit_normal(SIDE, p, a, b), -sign * 10.0 ** log_cos, phi)
    check_wall_roots_near_start(p, d, a, b)


def check_wall_roots_near_start(p, d, a, b):
    n, t0, t1, _, _, k0, k1, _, _ = cylinder_hits(*p, *d, a, b)
    assert n in (0, 2)
    A, B, C = mp_line_f(p, d, a, b)
    roots = mp_roots(A, B, C)
    reach = max((abs(r) for r in roots), default=mpmath.mpf(0))
    slack = mpmath.sqrt(16 * U / abs(A)) + 16 * U / abs(A) if A != 0 else mpmath.inf
    for t, part in ((t0, k0), (t1, k1))[:n]:
        if part == SIDE:
            assert abs(t) <= reach + slack, (t, reach, slack)
        else:  # a cap's plane bounds it there
            z = mpmath.mpf(p[2]) + mpmath.mpf(t) * mpmath.mpf(d[2])
            assert abs(z - (1 if part == TOP else 0)) <= 16 * U * (1 + abs(t))


def test_a_line_from_the_wall_near_a_ruling_meets_it_only_there():
    """Found by a review: C's rounding (exact −1.96e-17) moves these roots to ±2.55e-5
    for the exact ±7.59e-6, within √(16u/A) at A = 3.4e-7."""
    check_wall_roots_near_start(
        (-0.9980253996032189, 0.06281163703355624, 0.5038660796953718),
        (3.665471184826328e-05, 0.0005824133101348752, 0.9999998297255697), 1.0, 1.0)


def test_ray_parallel_to_the_axis_hits_the_caps_without_nan():
    for o, d, expect in [((0.5, 0.0, -2.0), (0.0, 0.0, 1.0), (2.0, 3.0)),
                         ((0.0, 0.0, 5.0), (0.0, 0.0, -0.5), (8.0, 10.0)),
                         ((0.0, 0.0, 0.5), (0.0, 0.0, 1.0), (-0.5, 0.5))]:
        n, t0, t1, _, _, k0, k1, _, _ = cylinder_hits(*o, *d, 1.0, 1.0)
        assert (n, t0, t1) == (2, *expect)
        assert {k0, k1} == {BOTTOM, TOP}
    # outside the radius: a miss, not a NaN
    n, t0, *_ = cylinder_hits(1.5, 0.0, -2.0, 0.0, 0.0, 1.0, 1.0, 1.0)
    assert n == 0
    assert intersect_cylinder(1.0, 0.0, -2.0, 0.0, 0.0, 1.0, 1.0, 1.0, math.inf)[1] in (BOTTOM, -1)
    # parallel to the axis inside the truncated cone's narrower end
    n, t0, t1, _, _, k0, k1, _, _ = cylinder_hits(0.1, 0.1, -1.0, 0.0, 0.0, 1.0, 1.0, 0.4)
    assert (n, t0, t1, k0, k1) == (2, 1.0, 2.0, BOTTOM, TOP)


def test_origin_on_the_axis_of_a_ray_in_a_cap_plane():
    n, t0, t1, _, _, k0, k1, _, _ = cylinder_hits(-3.0, 0.0, 0.5, 1.0, 0.0, 0.0, 1.0, 1.0)
    assert (n, t0, t1, k0, k1) == (2, 2.0, 4.0, SIDE, SIDE)
    n = cylinder_hits(-3.0, 0.0, 1.5, 1.0, 0.0, 0.0, 1.0, 1.0)[0]
    assert n == 0


# ------------------------------------------------------------------ spawned rays

def test_spawned_rays_never_rehit_their_surface():
    """1e4 hits from random rays; from each, a ray leaves with the renderer's offset
    (`spawn_point`: the hit re-projected, then 64 u of its size along n, on the
    outgoing side): outward it meets nothing (a
    convex solid), inward its first hit is not the point it left."""
    rng = np.random.default_rng(4)
    hits = cases = 0
    for j, (a, b) in enumerate([(1.0, 1.0), (1.0, 0.3), (0.0, 1.0)]):
        while cases < 3400 * (j + 1):
            o = rng.normal(size=3) * 10.0 ** rng.uniform(0, 4)
            d = rng.uniform([-1, -1, 0], [1, 1, 1]) - o
            t, part = intersect_cylinder(*o, *d, a, b, math.inf)
            if not math.isfinite(t):
                continue
            p = o + t * d
            nrm = unit_normal(part, p, a, b)
            p, off = spawned(CYLINDER, p, nrm, (a, b), part)
            hits += self_hits(lambda o, d: intersect_cylinder(*o, *d, a, b, math.inf)[0],
                              p, nrm, off, rng)
            cases += 1
    assert cases >= 10000
    assert hits == 0


# ------------------------------------------------------------------ uv, tangents, normals

@SETTINGS
@given(ab=radii, part=st.sampled_from([SIDE, BOTTOM, TOP]), u=st.floats(0.01, 0.99),
       v=st.floats(0.01, 0.99))
def test_uv_inverts_the_parametric_form_and_tangents_are_its_derivatives(ab, part, u, v):
    a, b = ab
    radius = a if part == BOTTOM else b
    assume(part == SIDE or radius > 0)
    p = parametric(part, u, v, a, b)
    if part == SIDE and a + (b - a) * v < 1e-6:
        return  # at an apex θ is undefined
    gu, gv = cylinder_uv(part, *p, a, b)
    assert abs(gu - u) < 1e-9 and abs(gv - v) < 1e-9
    du, dv = np.array(cylinder_tangents(part, *p, a, b)).reshape(2, 3)
    h = 1e-6
    fd_u = (parametric(part, u + h, v, a, b) - parametric(part, u - h, v, a, b)) / (2 * h)
    fd_v = (parametric(part, u, v + h, a, b) - parametric(part, u, v - h, a, b)) / (2 * h)
    np.testing.assert_allclose(du, fd_u, atol=1e-6)
    np.testing.assert_allclose(dv, fd_v, atol=1e-6)
    # the normal is perpendicular to both tangents
    nrm = unit_normal(part, p, a, b)
    assert abs(nrm @ du) < 1e-9 * (1 + np.linalg.norm(du))
    assert abs(nrm @ dv) < 1e-9 * (1 + np.linalg.norm(dv))


def test_enter_and_exit_follow_the_sign_of_d_dot_n():
    rng = np.random.default_rng(7)
    for _ in range(300):
        o = rng.normal(size=3) * 4
        d = rng.uniform([-1, -1, 0], [1, 1, 1]) - o
        n, t0, t1, _, _, k0, k1, _, _ = cylinder_hits(*o, *d, 1.0, 0.5)
        if n == 0 or t1 - t0 < 1e-9:
            continue
        n0 = cylinder_normal(k0, *(o + t0 * d), 1.0, 0.5)
        n1 = cylinder_normal(k1, *(o + t1 * d), 1.0, 0.5)
        assert np.dot(d, n0) < 0 < np.dot(d, n1)


def test_apex_normal_is_guarded():
    assert cylinder_normal(SIDE, 0.0, 0.0, 0.0, 0.0, 1.0) == (0.0, 0.0, -1.0)
    assert cylinder_normal(SIDE, 0.0, 0.0, 1.0, 1.0, 0.0) == (0.0, 0.0, 1.0)


# ------------------------------------------------------------------ render

def test_render_centre_pixel_on_the_side_matches_phong(tmp_path):
    """A cylinder of radius 0.8 along y (rotated from z); the centre ray from
    (0, 0.5, 5) meets its side at (0, 0.5, 0.8) where n = (0, 0, 1)."""
    from rtpy.lua.runtime import load_scene
    from rtpy.render.loop import render
    from rtpy.render.options import RenderOptions
    kd, ks, shin, amb = np.array([0.6, 0.3, 0.2]), np.array([0.3, 0.3, 0.3]), 20, np.array([0.1, 0.1, 0.1])
    light = np.array([2.0, 3.0, 6.0])
    scene = tmp_path / "scene.lua"
    scene.write_text(f"""
    m = gr.material({{0.6, 0.3, 0.2}}, {{0.3, 0.3, 0.3}}, {shin})
    root = gr.node('root')
    c = gr.cylinder('c', 0.8, 0.8, 2)
    c:rotate('x', -90)
    c:translate(0, -0.5, 0)
    c:set_material(m)
    root:add_child(c)
    l = gr.light({{2, 3, 6}}, {{1, 1, 1}}, {{1, 0, 0}})
    gr.render(root, 'out.png', 5, 5, {{0, 0.5, 5}}, {{0, 0, -1}}, {{0, 1, 0}}, 30, {{0.1, 0.1, 0.1}}, {{l}})
    """)
    image, _ = render(load_scene(scene, echo=lambda *a: None)[0], RenderOptions())
    p, nrm, v = np.array([0.0, 0.5, 0.8]), np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.0])
    l = (light - p) / np.linalg.norm(light - p)
    r = 2 * (nrm @ l) * nrm - l
    expected = amb * kd + kd * (nrm @ l) + ks * max(0.0, r @ v) ** shin
    np.testing.assert_allclose(image[2, 2], expected, rtol=1e-9)
