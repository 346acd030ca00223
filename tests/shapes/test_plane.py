"""The bounded plane y = 0, -1 <= x, z <= 1 (rtpy/shapes/plane.py)."""
import math

import mpmath
import numpy as np
from hypothesis import given, settings, strategies as st

from rtpy.shapes.plane import (BOTTOM_FACE, TOP_FACE, intersect_plane, plane_hits, plane_normal,
                               plane_tangents, plane_uv)
from rtpy.scene.nodes import PLANE
from tests.spawning import spawned

U = 2.0 ** -53
SETTINGS = settings(max_examples=300, deadline=None)


@SETTINGS
@given(x=st.floats(-1, 1), z=st.floats(-1, 1), log_cos=st.floats(-12, 0),
       phi=st.floats(0, 2 * math.pi), k=st.floats(-6, 10), up=st.booleans())
def test_ray_aimed_at_a_point_hits_it_from_either_side(x, z, log_cos, phi, k, up):
    c = 10.0 ** log_cos
    s = math.sqrt(1 - c * c)
    d = np.array([s * math.cos(phi), -c if up else c, s * math.sin(phi)])
    p = np.array([x, 0.0, z])
    o = p - 10.0 ** k * d
    ref = -mpmath.mpf(o[1]) / mpmath.mpf(d[1])
    rx, rz = mpmath.mpf(o[0]) + ref * mpmath.mpf(d[0]), mpmath.mpf(o[2]) + ref * mpmath.mpf(d[2])
    scale = max(np.abs(o).max(), 1.0, 10.0 ** k)
    n, t0, t1, _, _, k0, k1, _, _ = plane_hits(*o, *d)
    inside = max(abs(rx), abs(rz)) < 1 - 1e3 * U * scale / c
    outside = max(abs(rx), abs(rz)) > 1 + 1e3 * U * scale / c
    if inside:
        assert n == 2 and t0 == t1
        assert abs(t0 - ref) <= 16 * U * scale / c
        assert (k0, k1) == ((TOP_FACE, BOTTOM_FACE) if up else (BOTTOM_FACE, TOP_FACE))
        # the entry face faces the ray, the exit face away: d·n < 0 then > 0
        assert np.dot(d, plane_normal(k0)) < 0 < np.dot(d, plane_normal(k1))
    if outside:
        assert n == 0
    assert n in (0, 2)


def test_edges_are_closed_and_parallel_rays_miss_without_nan():
    assert plane_hits(1.0, 1.0, -1.0, 0.0, -1.0, 0.0)[:3] == (2, 1.0, 1.0)   # corner
    assert plane_hits(1.0 + 2 ** -52, 1.0, 0.0, 0.0, -1.0, 0.0)[0] == 0
    assert plane_hits(0.0, 0.0, 0.0, 1.0, 0.0, 0.0)[0] == 0                 # in the plane
    assert plane_hits(0.0, 1.0, 0.0, 1.0, 0.0, 0.0)[0] == 0
    assert intersect_plane(0.0, 1.0, 0.0, 0.0, -2.0, 0.0, math.inf) == (0.5, TOP_FACE)
    assert intersect_plane(0.0, -1.0, 0.0, 0.0, 1.0, 0.0, math.inf) == (1.0, BOTTOM_FACE)
    assert intersect_plane(0.0, 1.0, 0.0, 0.0, -1.0, 0.0, 0.5) == (math.inf, -1)


def test_spawned_rays_never_rehit_the_plane():
    rng = np.random.default_rng(9)
    self_hits = 0
    for _ in range(10000):
        p = np.array([rng.uniform(-1, 1), 0.0, rng.uniform(-1, 1)])
        o = p + rng.normal(size=3) * 10.0 ** rng.uniform(-3, 6)
        d = p - o
        t, face = intersect_plane(*o, *d, math.inf)
        if not math.isfinite(t):
            continue
        hit = o + t * d
        nrm = -np.array(plane_normal(face)) if np.dot(d, plane_normal(face)) > 0 else np.array(plane_normal(face))
        for side in (1.0, -1.0):  # reflected (back the way it came) and transmitted
            c = 10.0 ** rng.uniform(-9, 0)
            phi = rng.uniform(0, 2 * math.pi)
            s = math.sqrt(1 - c * c)
            out = np.array([s * math.cos(phi), 0.0, s * math.sin(phi)]) + side * c * nrm
            q, off = spawned(PLANE, hit, nrm, part=face)
            self_hits += math.isfinite(intersect_plane(*(q + side * off * nrm), *out, math.inf)[0])
    assert self_hits == 0


@SETTINGS
@given(u=st.floats(0, 1), v=st.floats(0, 1))
def test_uv_and_tangents(u, v):
    def param(u, v):
        return np.array([2 * u - 1, 0.0, 1 - 2 * v])
    p = param(u, v)
    gu, gv = plane_uv(*p)
    assert abs(gu - u) < 1e-15 and abs(gv - v) < 1e-15
    du, dv = np.array(plane_tangents(*p)).reshape(2, 3)
    h = 1e-6
    np.testing.assert_allclose(du, (param(u + h, v) - param(u - h, v)) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(dv, (param(u, v + h) - param(u, v - h)) / (2 * h), atol=1e-8)
    assert np.cross(du, dv) @ np.array(plane_normal(TOP_FACE)) > 0


def test_render_centre_pixel_on_a_wall_matches_phong(tmp_path):
    """A plane turned to face +z (rotate x 90: +y -> +z), scaled to 2 x 2: the
    centre ray from (0, 0, 5) meets it at the origin, n = (0, 0, 1); behind it, sky."""
    from rtpy.lua.runtime import load_scene
    from rtpy.render.loop import render
    from rtpy.render.options import RenderOptions
    kd, ks, shin, amb = np.array([0.3, 0.6, 0.4]), np.array([0.5, 0.5, 0.5]), 10, np.array([0.1, 0.1, 0.1])
    light = np.array([1.0, 1.0, 4.0])
    scene = tmp_path / "scene.lua"
    scene.write_text(f"""
    m = gr.material({{0.3, 0.6, 0.4}}, {{0.5, 0.5, 0.5}}, {shin})
    root = gr.node('root')
    w = gr.plane('w')
    w:rotate('x', 90)
    w:set_material(m)
    root:add_child(w)
    l = gr.light({{1, 1, 4}}, {{1, 1, 1}}, {{1, 0, 0}})
    gr.render(root, 'out.png', 5, 5, {{0, 0, 5}}, {{0, 0, -1}}, {{0, 1, 0}}, 20, {{0.1, 0.1, 0.1}}, {{l}})
    """)
    image, _ = render(load_scene(scene, echo=lambda *a: None)[0], RenderOptions())
    p, nrm, v = np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.0])
    l = (light - p) / np.linalg.norm(light - p)
    r = 2 * (nrm @ l) * nrm - l
    expected = amb * kd + kd * (nrm @ l) + ks * max(0.0, r @ v) ** shin
    np.testing.assert_allclose(image[2, 2], expected, rtol=1e-9)
