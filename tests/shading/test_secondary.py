"""Refraction and reflection directions against mpmath Snell (NUMERICS.md §7)."""
import math

import mpmath
import numpy as np
from hypothesis import example, given, settings
import pytest
from hypothesis import strategies as st

from rtpy.render.intersect import intersect_closest
from rtpy.shading.secondary import refract, spawn_reflected_rays, spawn_refracted_rays
from rtpy.shading.surface import surface_frames
from rtpy.shading.textures import apply_textures
from tests.shading.test_surface import LEANING_NORMALS, leaning_normals

U = 2.0 ** -53
mpmath.mp.dps = 50

etas = st.sampled_from([1.0, 1.0 + 1e-7, 1.5, 2.42, 1 / 1.5, 1 / 2.42])
# incidence given by cos θi, log-uniform down to 1e-9 (grazing)
cosines = st.floats(-9, 0).map(lambda e: 10.0 ** e)
azimuths = st.floats(0, 2 * math.pi)


def incoming(cos_i, phi):
    """A unit direction d with -d·n = cos_i for n = +z."""
    sin_i = math.sqrt(max(0.0, 1 - cos_i * cos_i))
    return sin_i * math.cos(phi), sin_i * math.sin(phi), -cos_i


@settings(max_examples=300, deadline=None)
@given(cosines, azimuths, etas)
@example(1.0, 0.0, 1.5)
def test_refraction_obeys_snell_or_reflects_totally(cos_i, phi, eta):
    dx, dy, dz = incoming(cos_i, phi)
    ok, tx, ty, tz = refract(dx, dy, dz, 0.0, 0.0, 1.0, eta)
    # mpmath on the exact doubles the code received
    d = [mpmath.mpf(dx), mpmath.mpf(dy), mpmath.mpf(dz)]
    c = -d[2]
    k = 1 - mpmath.mpf(eta) ** 2 * (1 - c * c)
    if abs(k) < 1e-12:
        return  # don't-care band at the critical angle
    assert ok == (k > 0)
    if not ok:
        return
    expected = [eta * d[0], eta * d[1], eta * d[2] + (eta * c - mpmath.sqrt(k))]
    norm = float(mpmath.sqrt(sum(x * x for x in expected)))
    for got, want in zip((tx, ty, tz), expected):
        assert abs(got - float(want)) <= 32 * U * max(1.0, norm)
    # Snell: sin θt = η sin θi; the refracted ray stays in the plane of d and n
    sin_t = math.hypot(tx, ty) / math.sqrt(tx * tx + ty * ty + tz * tz)
    assert abs(sin_t - eta * math.hypot(dx, dy)) <= 1e-13
    assert tz < 0  # transmitted through the surface


@given(cosines, azimuths)
def test_eta_one_leaves_the_direction_unchanged(cos_i, phi):
    d = incoming(cos_i, phi)
    ok, *t = refract(*d, 0.0, 0.0, 1.0, 1.0)
    assert ok
    np.testing.assert_allclose(t, d, atol=4 * U)


@given(cosines, azimuths, st.sampled_from([1.5, 2.42, 1.333]))
def test_refracting_back_recovers_the_direction(cos_i, phi, ior):
    """Back out of the dense medium k = cos²θi is a difference of O(η²) terms, so
    the recovered direction is good to about u·η²/cos θi: the conditioning of
    the problem at grazing incidence, not of the code."""
    d = incoming(cos_i, phi)
    ok, *t = refract(*d, 0.0, 0.0, 1.0, 1 / ior)  # into the denser medium: never TIR
    assert ok
    t = np.array(t) / np.linalg.norm(t)
    ok_back, *back = refract(*(-t), 0.0, 0.0, -1.0, ior)
    assert ok_back
    back = np.array(back) / np.linalg.norm(back)
    np.testing.assert_allclose(-back, d, rtol=0, atol=1e-14 + 8 * U * ior ** 2 / cos_i)


def test_beyond_the_critical_angle_there_is_no_refracted_ray():
    ior = 1.5
    critical = math.asin(1 / ior)
    for delta in (1e-9, 1e-3, 0.3):
        theta = critical + delta
        ok, *_ = refract(math.sin(theta), 0.0, -math.cos(theta), 0.0, 0.0, 1.0, ior)
        assert not ok
    ok, *_ = refract(math.sin(critical - 1e-9), 0.0, -math.cos(critical - 1e-9), 0.0, 0.0, 1.0, ior)
    assert ok


@pytest.mark.parametrize("surface", LEANING_NORMALS)
def test_a_refracted_ray_that_would_not_cross_the_surface_reflects_instead(tmp_path, surface):
    """Glass of index 0.8 (so rays entering it refract away from the normal, as rays
    leaving glass do) on a bumped ball and a smooth-shaded octahedron: near their
    silhouettes the refracted direction about the leaning shading normal can stay on
    the incoming side of the surface, and ran back into it from the start point on the
    far side. Every refracted ray now crosses the surface; where the direction about n
    does not (computed here in numpy), the ray's share goes to the mirror ray, as in
    total internal reflection."""
    world, rays, textured = leaning_normals(tmp_path, surface, "0, 1, 0.8")
    hits, _, _ = intersect_closest(rays, world.geometry, True)
    frames = surface_frames(rays, hits, world, not textured)
    if textured:
        apply_textures(hits, frames, world)
    refracted, tir = spawn_refracted_rays(rays, frames, world)
    # (weights of 1: every frame without total reflection spawns its refracted ray)
    assert refracted.size == (~tir).sum() and frames.size > 1000
    assert (np.einsum("ij,ij->i", refracted.direction, frames.ng[~tir]) < 0).all()
    d = rays.direction[frames.ray]
    cos_i = np.clip(-np.einsum("ij,ij->i", d, frames.n), 0, 1)
    eta = np.where(frames.entering, 1 / 0.8, 0.8)
    k = 1 - eta ** 2 * (1 - cos_i ** 2)
    t = eta[:, None] * d + (eta * cos_i - np.sqrt(np.maximum(k, 0)))[:, None] * frames.n
    up = np.einsum("ij,ij->i", t, frames.ng)
    stays = (k > 1e-12) & (up > 1e-12)
    assert stays.sum() > 3 and tir[stays].all()  # (before: refracted back into the surface)
    assert not tir[(k > 1e-12) & (up < -1e-12)].any()
    mirror = spawn_reflected_rays(rays, frames, world, tir)
    assert mirror.size == tir.sum()  # (the whole share: reflective 0, refractive 1)
