"""Refraction and reflection directions against mpmath Snell (NUMERICS.md §7)."""
import math

import mpmath
import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from rtpy.shading.secondary import refract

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
