"""The unit sphere (rtpy/shapes/sphere.py): all hits, normal, (u, v), tangents,
spawned rays; references in mpmath on the exact doubles (NUMERICS.md §1, §9)."""
import math

import mpmath
import numpy as np
from hypothesis import example, given, settings, strategies as st

from rtpy.shapes.sphere import (intersect_sphere, sphere_hits, sphere_normal, sphere_tangents,
                                sphere_uv)
from rtpy.scene.nodes import SPHERE
from tests.spawning import incoming, self_hits, spawned

mpmath.mp.dps = 50
U = 2.0 ** -53
SETTINGS = settings(max_examples=300, deadline=None)


def parametric(u, v):
    th, ph = math.pi * (1 - v), 2 * math.pi * u
    return np.array([math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)])


@SETTINGS
@given(u=st.floats(0, 1), v=st.floats(0.001, 0.999), log_cos=st.floats(-12, 0),
       phi=st.floats(0, 2 * math.pi), k=st.floats(-6, 10))
@example(u=0.3, v=0.5, log_cos=0.0, phi=0.0, k=8.0)
def test_ray_aimed_at_a_point_hits_it_and_lies_on_the_sphere(u, v, log_cos, phi, k):
    p = parametric(u, v)
    c = 10.0 ** log_cos
    d = incoming(p / np.linalg.norm(p), c, phi)
    o = p - 10.0 ** k * d
    om, dm = [mpmath.mpf(x) for x in o], [mpmath.mpf(x) for x in d]
    a = sum(x * x for x in dm)
    b = sum(om[i] * dm[i] for i in range(3))
    cc = sum(x * x for x in om) - 1
    disc = b * b - a * cc
    n, t0, t1, *_ = sphere_hits(*o, *d)
    assert n in (0, 2)
    scale = max(np.abs(o).max(), 1.0, 10.0 ** k)
    tol = 16 * U * scale / c if c >= math.sqrt(U) else 16 * math.sqrt(U) * scale
    for t in (t0, t1)[:n]:
        x = [om[i] + mpmath.mpf(t) * dm[i] for i in range(3)]
        f = mpmath.sqrt(sum(y * y for y in x)) - 1
        assert abs(f) <= 16 * U * scale  # at every angle (was 16u·S/c below c = 1e-4)
    if disc <= 0:
        return
    q = -(b + mpmath.sign(b) * mpmath.sqrt(disc))
    ref = sorted([q / a, cc / q])
    if ref[1] - ref[0] < 2 * tol:
        return
    assert n == 2 and abs(t0 - ref[0]) <= tol and abs(t1 - ref[1]) <= tol


@SETTINGS
@given(u=st.floats(0, 1), v=st.floats(0.001, 0.999), log_cos=st.floats(-20, -10),
       sign=st.sampled_from([-1.0, 0.0, 1.0]), phi=st.floats(0, 2 * math.pi))
@example(u=0.1, v=0.3, log_cos=-16.0, sign=1.0, phi=1.0)
def test_a_line_from_the_surface_within_rounding_of_tangent_meets_it_only_there(
        u, v, log_cos, sign, phi):
    """An origin on the sphere to rounding and a direction tangent to rounding: the
    line's roots lie within about sqrt(u) of its start (mpmath, on the exact doubles).
    c/q alone put one anywhere (0.1 to 9), a self-hit for a ray spawned there with
    no offset (benchmarks/offsets.py, t > 1e-3 at D = 0)."""
    p = parametric(u, v)
    d = incoming(p, -sign * 10.0 ** log_cos, phi)  # sign > 0: leaving the sphere
    om, dm = [mpmath.mpf(x) for x in p], [mpmath.mpf(x) for x in d]
    a = sum(x * x for x in dm)
    b = sum(om[i] * dm[i] for i in range(3))
    disc = b * b - a * (sum(x * x for x in om) - 1)
    reach = float((abs(b) + mpmath.sqrt(max(disc, 0))) / a)  # every true root within it
    n, t0, t1, *_ = sphere_hits(*p, *d)
    for t in (t0, t1)[:n]:
        assert abs(t) <= reach + 1e-7, (t, reach)


def test_spawned_rays_never_rehit():
    rng = np.random.default_rng(10)
    hits = cases = 0
    while cases < 10000:
        o = rng.normal(size=3) * 10.0 ** rng.uniform(0, 6)
        d = rng.uniform(-1, 1, size=3) - o
        t = intersect_sphere(*o, *d, math.inf)
        if not math.isfinite(t):
            continue
        p = o + t * d
        nrm = np.array(sphere_normal(*p))
        nrm /= np.linalg.norm(nrm)
        p, off = spawned(SPHERE, p, nrm)
        hits += self_hits(lambda o, d: intersect_sphere(*o, *d, math.inf), p, nrm, off, rng)
        cases += 1
    assert hits == 0


@SETTINGS
@given(u=st.floats(0.001, 0.999), v=st.floats(0.001, 0.999))
def test_uv_follows_the_manual_and_tangents_are_derivatives(u, v):
    p = parametric(u, v)
    gu, gv = sphere_uv(*p)
    assert abs(gu - u) < 1e-9 and abs(gv - v) < 1e-9
    du, dv = np.array(sphere_tangents(*p)).reshape(2, 3)
    h = 1e-6
    np.testing.assert_allclose(du, (parametric(u + h, v) - parametric(u - h, v)) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(dv, (parametric(u, v + h) - parametric(u, v - h)) / (2 * h), atol=1e-6)
    assert np.cross(du, dv) @ p > 0


def test_uv_at_the_poles_and_the_seam():
    assert sphere_uv(0.0, 0.0, 1.0) == (0.0, 1.0)
    assert sphere_uv(0.0, 0.0, -1.0) == (0.0, 0.0)
    assert sphere_uv(1.0, -0.0, 0.0)[0] == 0.0
    assert sphere_uv(1.0, -1e-300, 0.0)[0] < 1.0  # just below the seam stays in [0, 1)
