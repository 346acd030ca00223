"""The torus (√(x² + y²) − 1)² + z² = r² in object space (rtpy/shapes/torus.py: major
radius folded into the instance matrix), against mpmath on the exact doubles
(NUMERICS.md §2, §9: shifted-origin t within 1e-12·S, √u·S near tangency)."""
import math
from fractions import Fraction

import mpmath
import numpy as np
from hypothesis import assume, example, given, settings, strategies as st

from rtpy.shapes.torus import (intersect_torus, torus_hits, torus_normal, torus_tangents,
                               torus_uv)
from rtpy.scene.nodes import TORUS
from tests.exact_roots import real_roots_in
from tests.spawning import crossing_bound, incoming, spawned

mpmath.mp.dps = 50
U = 2.0 ** -53
SETTINGS = settings(max_examples=200, deadline=None)
tubes = st.sampled_from([0.25, 0.5, 1e-3, 0.9, 0.999])


def parametric(u, v, r):
    th, ph = 2 * math.pi * u, 2 * math.pi * v
    return np.array([(1 + r * math.cos(ph)) * math.cos(th), (1 + r * math.cos(ph)) * math.sin(th),
                     r * math.sin(ph)])


def distance(p, r):
    """Exact distance of an mpmath point from the torus surface."""
    x, y, z = p
    return abs(mpmath.sqrt((mpmath.sqrt(x * x + y * y) - 1) ** 2 + z * z) - r)


def quartic(o, d, r, number):
    """The torus quartic of the exact line o + t d, coefficients highest degree first,
    computed in `number` (Fraction: exact; mpmath.mpf)."""
    o = [number(x) for x in o]
    d = [number(x) for x in d]
    r = number(r)
    w = sum(x * x for x in d)
    od = sum(o[i] * d[i] for i in range(3))
    g0 = sum(x * x for x in o) + 1 - r * r
    return [w * w, 4 * w * od, 4 * od * od + 2 * w * g0 - 4 * (d[0] ** 2 + d[1] ** 2),
            4 * od * g0 - 8 * (o[0] * d[0] + o[1] * d[1]), g0 * g0 - 4 * (o[0] ** 2 + o[1] ** 2)]


def mp_roots(o, d, r):
    """Real roots of the torus quartic of the exact line (mpmath polyroots)."""
    c = quartic(o, d, r, mpmath.mpf)
    try:
        roots = mpmath.polyroots(c[::-1], maxsteps=400, extraprec=400, asc=True)
    except mpmath.libmp.NoConvergence:  # a root of multiplicity 4, e.g. (t - 1)^4 exactly
        roots = mpmath.polyroots(c[::-1], maxsteps=400, extraprec=2000, asc=True)
    return sorted(mpmath.re(z) for z in roots if abs(mpmath.im(z)) < mpmath.mpf(10) ** -30)


def unit_normal(p):
    n = np.array(torus_normal(*p))
    return n / np.linalg.norm(n)


@SETTINGS
@given(r=tubes, k=st.floats(-1, 5), o=st.tuples(*[st.floats(-1, 1)] * 3),
       target=st.tuples(*[st.floats(-1.5, 1.5)] * 3), dscale=st.floats(1e-2, 1e2))
def test_hits_of_random_rays_lie_on_the_surface_in_pairs(r, k, o, target, dscale):
    o = np.array(o) * 10.0 ** k
    d = (np.array(target) - o) * dscale
    assume(np.linalg.norm(d) > 0)
    n, t0, t1, t2, t3, *_ = torus_hits(*o, *d, r)
    assert n in (0, 2, 4)
    ts = [t0, t1, t2, t3][:n]
    assert ts == sorted(ts)
    for t in ts:
        p = [mpmath.mpf(o[i]) + mpmath.mpf(t) * mpmath.mpf(d[i]) for i in range(3)]
        scale = max(np.abs(o).max(), 1.0 + r, abs(t) * np.linalg.norm(d))
        # within 16u·S of the surface at every incidence: near tangency t may be off
        # by √u·S, but along a line that hugs the surface (before, √u·S below cos 1e-4)
        assert distance(p, r) <= 16 * U * scale


@SETTINGS
@given(r=tubes, u=st.floats(0, 1), v=st.floats(0, 1), log_cos=st.floats(-12, 0),
       phi=st.floats(0, 2 * math.pi), k=st.floats(-6, 6))
@example(r=0.25, u=0.1, v=0.3, log_cos=-12.0, phi=1.0, k=6.0)
def test_ray_aimed_at_a_surface_point_hits_it(r, u, v, log_cos, phi, k):
    p = parametric(u, v, r)
    cos_theta = 10.0 ** log_cos
    d = incoming(unit_normal(p), cos_theta, phi)
    t_nom = 10.0 ** k
    o = p - t_nom * d
    ref = mp_roots(o, d, r)
    if not ref:
        return
    near = min(ref, key=lambda x: abs(x - t_nom))
    scale = max(np.abs(o).max(), 1.0 + r, t_nom)
    tol = 1e-12 * scale if cos_theta > 1e-4 else math.sqrt(U) * scale
    gap = min([abs(x - near) for x in ref if x is not near], default=mpmath.inf)
    if gap < 2 * tol:
        return  # a near-double root: don't care
    n, *ts = torus_hits(*o, *d, r)[:5]
    assert n % 2 == 0
    err = min([abs(mpmath.mpf(t) - near) for t in ts[:n]], default=mpmath.inf)
    if err > tol and gap < 1e-3 * math.sqrt(scale):
        return  # the pair is missed, but the line dips < 1e-7·S into the tube (§9)
    assert err <= tol


@SETTINGS
@given(r=tubes, u=st.floats(0, 1), v=st.floats(0, 1), log_eps=st.floats(-17, -4),
       s=st.sampled_from([-1.0, 1.0]), phi=st.floats(0, 2 * math.pi), k=st.floats(-2, 5))
@example(r=0.25, u=0.0, v=0.25, log_eps=-17.0, s=-1.0, phi=0.0, k=0.0)  # (t - 1)^4 exactly
@example(r=0.25, u=0.0, v=0.4375, log_eps=-17.0, s=-1.0, phi=2.0, k=0.0)  # a rise of 4e-8
def test_grazing_rays_give_pairs_never_an_odd_count(r, u, v, log_eps, s, phi, k):
    """A line tangent to a circle 10^log_eps off the tube: never an odd count, and every
    root of the exact line that is clearly one is found, within √u·S: one farther from
    its neighbours (on either side: the line's dip into the tube, or on the inner side
    its rise out of it) than the rounding and than §9's 1e-7·S of depth."""
    p = parametric(u, v, r)
    nrm = unit_normal(p)
    d = incoming(nrm, 0.0, phi)  # tangent
    o = p + s * 10.0 ** log_eps * nrm - 10.0 ** k * d
    n, *ts = torus_hits(*o, *d, r)[:5]
    assert n in (0, 2, 4)
    ref = mp_roots(o, d, r)
    if len(ref) % 2:
        return  # (a root of the exact line that is double to mpmath's precision)
    scale = max(np.abs(o).max(), 1.0 + r, 10.0 ** k)
    tol = math.sqrt(U) * scale
    apart = max(1e-3 * math.sqrt(scale), 2 * tol)  # (a depth of 1e-7·S is a gap of about this)
    ends = [-mpmath.inf] + ref + [mpmath.inf]
    for before, root, after in zip(ends, ends[1:], ends[2:]):
        if root - before < apart or after - root < apart:
            continue  # a dip or rise within rounding: found or not
        assert min([abs(mpmath.mpf(t) - root) for t in ts[:n]], default=mpmath.inf) <= tol, \
            (ts[:n], ref)


@settings(max_examples=100, deadline=None)
@given(r=st.sampled_from([0.25, 0.5]), u=st.floats(0, 1), v=st.floats(0, 1),
       log_cos=st.floats(-3, 0), phi=st.floats(0, 2 * math.pi))
def test_torus_seen_from_1e5_units_is_hit_where_mpmath_says(r, u, v, log_cos, phi):
    p = parametric(u, v, r)
    d = incoming(unit_normal(p), 10.0 ** log_cos, phi)
    o = p - 1e5 * d
    ref = mp_roots(o, d, r)
    assert ref, "the exact line must hit"
    t, _ = intersect_torus(*o, *d, r, math.inf)
    assert abs(mpmath.mpf(t) - ref[0]) <= 1e-12 * 1e5


def self_hit(o, d, r, off):
    """Does the ray from o meet the torus where the exact line does not (no exact
    crossing within `crossing_bound`, counted by Sturm's theorem; only hits within 1e-3
    are looked at, the others are far beyond any rounding)?"""
    t, _ = intersect_torus(*o, *d, r, math.inf)
    if not t < 1e-3:
        return False
    return real_roots_in(quartic(o, d, r, Fraction), 0, crossing_bound(t, off)) == 0


def test_spawned_rays_never_rehit_their_surface():
    """From 1e4 hits, rays leave as the renderer spawns them. A torus is not convex, so
    a ray may meet it again elsewhere, but only where the exact line crosses it."""
    rng = np.random.default_rng(6)
    self_hits = cases = 0
    while cases < 10000:
        r = (0.25, 0.6, 0.05)[cases % 3]
        o = rng.normal(size=3) * 10.0 ** rng.uniform(0, 4)
        d = rng.uniform(-1.3, 1.3, size=3) * np.array([1, 1, r]) - o
        t, _ = intersect_torus(*o, *d, r, math.inf)
        if not math.isfinite(t):
            continue
        p = o + t * d
        nrm = unit_normal(p)
        p, off = spawned(TORUS, p, nrm, (r, 0.0))
        out = incoming(-nrm, 10.0 ** rng.uniform(-9, 0), rng.uniform(0, 2 * math.pi))
        self_hits += self_hit(p + off * nrm, out, r, off)
        into = incoming(nrm, 10.0 ** rng.uniform(-6, 0), rng.uniform(0, 2 * math.pi))
        self_hits += self_hit(p - off * nrm, into, r, off)
        cases += 1
    assert self_hits == 0


def test_enter_and_exit_alternate_by_the_sign_of_d_dot_n():
    rng = np.random.default_rng(8)
    for _ in range(500):
        o = rng.normal(size=3) * 5
        d = rng.uniform(-1.3, 1.3, size=3) * np.array([1, 1, 0.3]) - o
        n, *ts = torus_hits(*o, *d, 0.3)[:5]
        ts = ts[:n]
        if n == 0 or min(np.diff(ts), default=1) < 1e-6:
            continue
        signs = [np.sign(np.dot(d, torus_normal(*(o + t * d)))) for t in ts]
        assert signs == [-1, 1] * (n // 2)


@SETTINGS
@given(r=tubes, u=st.floats(0.01, 0.99), v=st.floats(0.01, 0.99))
def test_uv_and_tangents(r, u, v):
    p = parametric(u, v, r)
    assume(np.hypot(p[0], p[1]) > 1e-6)
    gu, gv = torus_uv(*p)
    assert abs(gu - u) < 1e-9 and abs(gv - v) < 1e-9
    du, dv = np.array(torus_tangents(*p)).reshape(2, 3)
    h = 1e-6
    np.testing.assert_allclose(du, (parametric(u + h, v, r) - parametric(u - h, v, r)) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(dv, (parametric(u, v + h, r) - parametric(u, v - h, r)) / (2 * h), atol=1e-6)
    # du × dv is outward
    assert np.cross(du, dv) @ unit_normal(p) > 0


def test_uv_agrees_with_the_manuals_arcsin_on_the_outer_half():
    r = 0.3
    for u, v in [(0.1, 0.05), (0.7, 0.2), (0.4, 0.9)]:
        p = parametric(u, v, r)
        phi = math.asin(p[2] / r)
        assert abs(torus_uv(*p)[1] - (phi / (2 * math.pi)) % 1.0) < 1e-12


def test_render_centre_pixel_on_the_tube_matches_phong(tmp_path):
    """torus(0.3, 1) moved by -1 in x: the centre ray from (0, 0, 5) meets the top of
    the tube at (0, 0, 0.3), n = (0, 0, 1). Without the torus it would be sky."""
    from rtpy.lua.runtime import load_scene
    from rtpy.render.loop import render
    from rtpy.render.options import RenderOptions
    kd, ks, shin, amb = np.array([0.7, 0.5, 0.1]), np.array([0.3, 0.3, 0.3]), 25, np.array([0.1, 0.1, 0.1])
    light = np.array([1.0, 2.0, 6.0])
    scene = tmp_path / "scene.lua"
    scene.write_text(f"""
    m = gr.material({{0.7, 0.5, 0.1}}, {{0.3, 0.3, 0.3}}, {shin})
    root = gr.node('root')
    t = gr.torus('t', 0.3, 1)
    t:translate(-1, 0, 0)
    t:set_material(m)
    root:add_child(t)
    l = gr.light({{1, 2, 6}}, {{1, 1, 1}}, {{1, 0, 0}})
    gr.render(root, 'out.png', 5, 5, {{0, 0, 5}}, {{0, 0, -1}}, {{0, 1, 0}}, 20, {{0.1, 0.1, 0.1}}, {{l}})
    """)
    image, _ = render(load_scene(scene, echo=lambda *a: None)[0], RenderOptions())
    p, nrm, v = np.array([0.0, 0.0, 0.3]), np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.0])
    l = (light - p) / np.linalg.norm(light - p)
    r = 2 * (nrm @ l) * nrm - l
    expected = amb * kd + kd * (nrm @ l) + ks * max(0.0, r @ v) ** shin
    np.testing.assert_allclose(image[2, 2], expected, rtol=1e-9)
