"""Refraction and reflection directions against mpmath Snell (NUMERICS.md §7)."""
import math

import mpmath
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from rtpy.shading.secondary import refract, spawn_reflected_rays, spawn_refracted_rays
from tests.shading.test_surface import LEANING_NORMALS, frames_of, leaning_normals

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


def check_refraction(d, eta):
    """refract(d, +z, η) against mpmath on the exact doubles d: the TIR decision wherever
    k = 1 − η²(1 − cos²θi) is farther from 0 than four times its rounding (measured up
    to 1.03 u(1 + η²) at η = 2.42; to first order at most about 5u(1 + η²)); the
    direction to 32u·|t|, plus the conditioning of √k near the critical angle, k's
    rounding over 2√k (8 u(1 + η²)/√k: measured 1.1 of a quarter of it); Snell's
    sin θt = η sin θi to 16u·max(1, η) (measured 3u·max(1, η))."""
    ok, tx, ty, tz = refract(*d, 0.0, 0.0, 1.0, eta)
    dm = [mpmath.mpf(x) for x in d]
    c = -dm[2]
    k = 1 - mpmath.mpf(eta) ** 2 * (1 - c * c)
    band = U * (1 + eta * eta)
    if abs(k) <= 4 * band:
        return  # at the critical angle to rounding: either answer
    assert ok == (k > 0)
    if not ok:
        return
    expected = [eta * dm[0], eta * dm[1], eta * dm[2] + (eta * c - mpmath.sqrt(k))]
    norm = float(mpmath.sqrt(sum(x * x for x in expected)))
    tol = 32 * U * max(1.0, norm) + 8 * band / math.sqrt(float(k))
    for got, want in zip((tx, ty, tz), expected):
        assert abs(got - float(want)) <= tol
    # Snell: sin θt = η sin θi; the refracted ray stays in the plane of d and n
    sin_t = math.hypot(tx, ty) / math.sqrt(tx * tx + ty * ty + tz * tz)
    assert abs(sin_t - eta * math.hypot(d[0], d[1])) <= 16 * U * max(1.0, eta)
    assert tz < 0  # transmitted through the surface


@settings(max_examples=300, deadline=None)
@given(cosines, azimuths, etas)
@example(1.0, 0.0, 1.5)
def test_refraction_obeys_snell_or_reflects_totally(cos_i, phi, eta):
    check_refraction(incoming(cos_i, phi), eta)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from([1.5, 2.42, 1.333, 1.0 + 1e-7]), st.floats(-17, -4),
       st.sampled_from([-1.0, 1.0]), azimuths)
@example(1.5, -12.0, 1.0, 0.0)
@example(1.5, -12.0, -1.0, 0.0)
def test_refraction_at_the_critical_angle_to_within_1e_4(eta, log_k, side, phi):
    """Incidences built from k = ±10^log_k (cos θi = √(1 − (1 − k)/η²)), out of the
    denser medium: on either side of the critical angle, down to rounding."""
    k = side * 10.0 ** log_k
    check_refraction(incoming(math.sqrt(max(0.0, 1 - (1 - k) / eta ** 2)), phi), eta)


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
@pytest.mark.parametrize("ior, side", [(0.8, "entering"), (1.5, "leaving")])
def test_a_refracted_ray_that_would_not_cross_the_surface_reflects_instead(tmp_path, surface,
                                                                           ior, side):
    """A bumped ball and a smooth-shaded octahedron of glass, rays aimed near their
    silhouettes: those entering glass of index 0.8, and those leaving glass of index 1.5
    (the refracted rays of the first hits, at their second), bend away from the normal,
    and the refracted direction about a leaning shading normal can stay on the incoming
    side of the surface: it ran back into the surface from its start on the far side.
    Every refracted ray now crosses the surface; where the direction about n does not
    (computed here in numpy), the whole refracted share goes to the mirror ray, as in
    total internal reflection, and nowhere else."""
    world, rays, textured = leaning_normals(tmp_path, surface, f"0, 1, {ior}")
    frames = frames_of(world, rays, textured)
    if side == "leaving":
        rays, _ = spawn_refracted_rays(rays, frames, world)
        frames = frames_of(world, rays, textured)
    assert (frames.entering == (side == "entering")).all() and frames.size > 1000
    refracted, tir = spawn_refracted_rays(rays, frames, world)
    # (weights of 1: every frame without total reflection spawns its refracted ray)
    assert refracted.size == (~tir).sum()
    assert (np.einsum("ij,ij->i", refracted.direction, frames.ng[~tir]) < 0).all()
    d = rays.direction[frames.ray]
    cos_i = np.clip(-np.einsum("ij,ij->i", d, frames.n), 0, 1)
    eta = np.where(frames.entering, 1 / ior, ior)
    k = 1 - eta ** 2 * (1 - cos_i ** 2)
    t = eta[:, None] * d + (eta * cos_i - np.sqrt(np.maximum(k, 0)))[:, None] * frames.n
    up = np.einsum("ij,ij->i", t, frames.ng)
    stays = (k > 1e-12) & (up > 1e-12)
    assert stays.any() and tir[stays].all()  # (before: refracted back into the surface)
    assert not tir[(k > 1e-12) & (up < -1e-12)].any()
    mirror = spawn_reflected_rays(rays, frames, world, tir)
    # (reflective 0, refractive 1: a mirror ray only where the refracted one was refused,
    # carrying the whole share)
    assert mirror.size == tir.sum() and (mirror.weight == 1.0).all()
