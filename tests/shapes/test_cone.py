"""The cone x² + y² = z², 0 <= z <= 1, capped at z = 1 (rtpy/shapes/cone.py), against
mpmath geometry on the exact doubles (NUMERICS.md §1.5, §9)."""
import math

import mpmath
import numpy as np
from hypothesis import assume, given, settings, strategies as st

from rtpy.shapes.cone import (SIDE, TOP, cone_hits, cone_normal, cone_tangents, cone_uv,
                              intersect_cone)
from rtpy.scene.nodes import CONE
from tests.spawning import incoming, self_hits, spawned

mpmath.mp.dps = 50
U = 2.0 ** -53
SETTINGS = settings(max_examples=250, deadline=None)


def mp_point(o, d, t):
    return [mpmath.mpf(o[i]) + mpmath.mpf(t) * mpmath.mpf(d[i]) for i in range(3)]


def parametric(part, u, v):
    if part == SIDE:
        return np.array([v * math.cos(2 * math.pi * u), v * math.sin(2 * math.pi * u), v])
    return np.array([u * math.cos(2 * math.pi * v), u * math.sin(2 * math.pi * v), 1.0])


def unit_normal(part, p):
    n = np.array(cone_normal(part, *p))
    return n / np.linalg.norm(n)


@SETTINGS
@given(k=st.floats(-1, 6), o=st.tuples(*[st.floats(-1, 1)] * 3),
       target=st.tuples(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2), st.floats(-1.2, 1.2)))
def test_hits_lie_on_the_upper_nappe_or_the_cap(k, o, target):
    o = np.array(o) * 10.0 ** k
    d = np.array(target) - o
    assume(np.linalg.norm(d) > 0)
    n, t0, t1, _, _, k0, k1, _, _ = cone_hits(*o, *d)
    assert n in (0, 2)
    for t, part in ((t0, k0), (t1, k1))[:n]:
        x, y, z = mp_point(o, d, t)
        scale = max(np.abs(o).max(), 1.0, abs(t) * np.linalg.norm(d))
        if part == TOP:
            assert abs(z - 1) <= 16 * U * scale and x * x + y * y <= 1 + 32 * U * scale
        else:
            g = 2 * mpmath.sqrt(x * x + y * y + z * z)
            # NUMERICS §9: within 16u·S of the wall (|F|/|∇F|) at every incidence (the t
            # error of a grazing ray runs along the wall), grown by 1/|∇F| near the
            # apex, where the gradient vanishes (before, S/max(cos, √u) of it)
            apex = max(1.0, 1.0 / max(float(g), 1e-300))
            assert g == 0 or abs(x * x + y * y - z * z) / g <= 16 * U * scale * apex
            assert z >= -16 * U * scale  # never the mirror nappe z < 0
        assert z <= 1 + 16 * U * scale


@SETTINGS
@given(u=st.floats(0, 1), v=st.floats(0.02, 0.98), log_cos=st.floats(-12, 0),
       phi=st.floats(0, 2 * math.pi), k=st.floats(-6, 10))
def test_ray_aimed_at_a_wall_point_hits_it(u, v, log_cos, phi, k):
    p = parametric(SIDE, u, v)
    cos_theta = 10.0 ** log_cos
    d = incoming(unit_normal(SIDE, p), cos_theta, phi)
    t_nom = 10.0 ** k
    o = p - t_nom * d
    om, dm = [mpmath.mpf(x) for x in o], [mpmath.mpf(x) for x in d]
    A = dm[0] ** 2 + dm[1] ** 2 - dm[2] ** 2
    B = om[0] * dm[0] + om[1] * dm[1] - om[2] * dm[2]
    C = om[0] ** 2 + om[1] ** 2 - om[2] ** 2
    disc = B * B - A * C
    if A == 0:
        roots = [-C / (2 * B)]
    elif disc <= 0:
        return
    else:
        q = -(B + mpmath.sign(B) * mpmath.sqrt(disc)) if B != 0 else mpmath.sqrt(disc)
        roots = sorted([q / A, C / q])
    ref = min(roots, key=lambda r: abs(r - t_nom))
    scale = max(np.abs(o).max(), 1.0, t_nom)
    # §9's 16·u·S/|cosθ| for every θ (a ray along a ruling is flat, not tangent),
    # grown by 1/(√2·z) near the apex, where |∇F| = 2√2·z vanishes
    tol = 16 * U * scale / cos_theta * max(1.0, 1.0 / (math.sqrt(2) * v))
    if len(roots) == 2 and abs(roots[1] - roots[0]) < 2 * tol:
        return
    n, *ts = cone_hits(*o, *d)[:3]
    assert n == 2
    assert min(abs(mpmath.mpf(t) - ref) for t in ts) <= tol


@SETTINGS
@given(u=st.floats(0, 1), v=st.floats(0.0, 1.0), log_eps=st.floats(-17, -3),
       s=st.sampled_from([-1.0, 1.0]), tilt=st.floats(-1e-6, 1e-6), k=st.floats(-2, 6))
def test_grazing_rays_give_two_hits_or_none(u, v, log_eps, s, tilt, k):
    p = parametric(SIDE, u, v)
    nrm = unit_normal(SIDE, p)
    tangent = np.cross(nrm, [0.0, 0.0, 1.0])
    if np.linalg.norm(tangent) == 0:
        return  # the apex
    tangent /= np.linalg.norm(tangent)
    d = tangent + tilt * nrm
    o = p + s * 10.0 ** log_eps * nrm - 10.0 ** k * d
    assert cone_hits(*o, *d)[0] in (0, 2)


def test_ray_parallel_to_a_generator():
    """The Ray Tracer Challenge case in our z-up frame: its origin (0, 0, -1) and
    direction (0, 1, 1)/√2 (y up) become (0, -1, 0) and (0, 1, 1)/√2 (z up).
    A = 0: the linear case, a single wall root at t = 1/√2 (the point (0, -½, ½)),
    finite. (The book and NUMERICS.md §1.5 give t ≈ 0.35355 = 1/(2√2): the book's
    linear case t = -c/(2b) with b already 2·(o·d) halves the root; the point at
    0.35355, (0, -0.75, 0.25), is not on the cone.) The line then leaves through
    the cap at (0, 0, 1), t = √2."""
    d = np.array([0.0, 1.0, 1.0]) / math.sqrt(2.0)
    n, t0, t1, _, _, k0, k1, _, _ = cone_hits(0.0, -1.0, 0.0, *d)
    assert n == 2 and (k0, k1) == (SIDE, TOP)
    assert abs(t0 - 1 / math.sqrt(2)) <= 4 * U
    assert abs(t1 - math.sqrt(2)) <= 4 * U
    t, part = intersect_cone(0.0, -1.0, 0.0, *d, math.inf)
    assert part == SIDE and abs(t - 1 / math.sqrt(2)) <= 4 * U


def test_mirror_nappe_is_filtered_out():
    # straight up the axis from below: through the apex (0,0,0) to the cap
    n, t0, t1, _, _, k0, k1, _, _ = cone_hits(0.0, 0.0, -2.0, 0.0, 0.0, 1.0)
    assert (n, t0, t1, k1) == (2, 2.0, 3.0, TOP)
    # a horizontal line at z = -0.5 crosses only the mirror nappe: a miss
    assert cone_hits(-3.0, 0.0, -0.5, 1.0, 0.0, 0.0)[0] == 0
    # a line crossing both nappes hits only the real one
    n, t0, t1, *_ = cone_hits(0.0, 0.3, -1.0, 0.0, 0.0, 1.0)
    assert n == 2 and abs(t0 - 1.3) < 1e-15 and t1 == 2.0


def test_apex_normal_is_guarded():
    assert cone_normal(SIDE, 0.0, 0.0, 0.0) == (0.0, 0.0, -1.0)
    x, y, z = cone_normal(SIDE, 1e-300, 0.0, 1e-300)
    assert (x, y, z) == (1.0, 0.0, -1.0)


def test_rim_is_counted_once():
    rng = np.random.default_rng(3)
    for _ in range(2000):
        th = rng.uniform(0, 2 * math.pi)
        p = np.array([math.cos(th), math.sin(th), 1.0])
        out = unit_normal(SIDE, p) + np.array([0.0, 0.0, 1.0])
        d = incoming(out / np.linalg.norm(out), 10.0 ** rng.uniform(-9, 0), rng.uniform(0, 2 * math.pi))
        n, t0, t1, *_ = cone_hits(*(p - 10.0 ** rng.uniform(-3, 5) * d), *d)
        assert n in (0, 2)


def test_spawned_rays_never_rehit_their_surface():
    rng = np.random.default_rng(5)
    hits = cases = 0
    while cases < 10000:
        o = rng.normal(size=3) * 10.0 ** rng.uniform(0, 4)
        d = rng.uniform([-1, -1, 0], [1, 1, 1]) - o
        t, part = intersect_cone(*o, *d, math.inf)
        if not math.isfinite(t):
            continue
        p = o + t * d
        nrm = unit_normal(part, p)
        p, off = spawned(CONE, p, nrm, part=part)
        hits += self_hits(lambda o, d: intersect_cone(*o, *d, math.inf)[0], p, nrm, off, rng)
        cases += 1
    assert hits == 0


@SETTINGS
@given(part=st.sampled_from([SIDE, TOP]), u=st.floats(0.01, 0.99), v=st.floats(0.01, 0.99))
def test_uv_and_tangents(part, u, v):
    p = parametric(part, u, v)
    gu, gv = cone_uv(part, *p)
    assert abs(gu - u) < 1e-9 and abs(gv - v) < 1e-9
    du, dv = np.array(cone_tangents(part, *p)).reshape(2, 3)
    h = 1e-6
    np.testing.assert_allclose(du, (parametric(part, u + h, v) - parametric(part, u - h, v)) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(dv, (parametric(part, u, v + h) - parametric(part, u, v - h)) / (2 * h), atol=1e-6)


def test_render_centre_pixel_on_the_wall_matches_phong(tmp_path):
    """rotate('y', -90) maps object (x, y, z) to (-z, y, x): the apex goes to
    (0.5, 0, 0) after the translate and the axis runs toward -x. At world x = 0 the
    radius is 0.5, so the centre ray from (0, 0, 5) meets the wall at (0, 0, 0.5),
    object point (0.5, 0, 0.5), whose normal (1, 0, -1) is (1, 0, 1)/√2 in the world."""
    from rtpy.lua.runtime import load_scene
    from rtpy.render.loop import render
    from rtpy.render.options import RenderOptions
    kd, ks, shin, amb = np.array([0.2, 0.5, 0.6]), np.array([0.4, 0.4, 0.4]), 15, np.array([0.1, 0.1, 0.1])
    light = np.array([-1.0, 2.0, 6.0])
    scene = tmp_path / "scene.lua"
    scene.write_text(f"""
    m = gr.material({{0.2, 0.5, 0.6}}, {{0.4, 0.4, 0.4}}, {shin})
    root = gr.node('root')
    c = gr.cone('c')
    c:rotate('y', -90)
    c:translate(0.5, 0, 0)
    c:set_material(m)
    root:add_child(c)
    l = gr.light({{-1, 2, 6}}, {{1, 1, 1}}, {{1, 0, 0}})
    gr.render(root, 'out.png', 5, 5, {{0, 0, 5}}, {{0, 0, -1}}, {{0, 1, 0}}, 20, {{0.1, 0.1, 0.1}}, {{l}})
    """)
    image, _ = render(load_scene(scene, echo=lambda *a: None)[0], RenderOptions())
    p, nrm, v = np.array([0.0, 0.0, 0.5]), np.array([1.0, 0.0, 1.0]) / math.sqrt(2), np.array([0.0, 0.0, 1.0])
    l = (light - p) / np.linalg.norm(light - p)
    r = 2 * (nrm @ l) * nrm - l
    expected = amb * kd + kd * (nrm @ l) + ks * max(0.0, r @ v) ** shin
    np.testing.assert_allclose(image[2, 2], expected, rtol=1e-9)
