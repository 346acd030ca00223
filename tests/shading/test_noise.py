"""Perlin's improved noise against his reference and against the sum the manual
writes (§3.6), evaluated independently: Σ over the cell's 8 corners of
ω(p − c)·(g_c·(p − c)), ω(t) = Π (1 − f(|t_i|)), not the seven interpolations."""
import math

import mpmath
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rtpy.shading.noise import P, fade, perlin, turbulence

# the 16 gradients Perlin's grad() picks by the low 4 bits of the hash
GRADIENTS = [(1, 1, 0), (-1, 1, 0), (1, -1, 0), (-1, -1, 0), (1, 0, 1), (-1, 0, 1),
             (1, 0, -1), (-1, 0, -1), (0, 1, 1), (0, -1, 1), (0, 1, -1), (0, -1, -1),
             (1, 1, 0), (0, -1, 1), (-1, 1, 0), (0, -1, -1)]


def reference_noise(x, y, z):
    """The manual's sum over corners, in 50-digit arithmetic."""
    mpmath.mp.dps = 50
    x, y, z = mpmath.mpf(x), mpmath.mpf(y), mpmath.mpf(z)
    cx, cy, cz = int(mpmath.floor(x)), int(mpmath.floor(y)), int(mpmath.floor(z))
    total = mpmath.mpf(0)

    def f(t):
        return 6 * t ** 5 - 15 * t ** 4 + 10 * t ** 3

    for i in (cx, cx + 1):
        for j in (cy, cy + 1):
            for k in (cz, cz + 1):
                u, v, w = x - i, y - j, z - k
                g = GRADIENTS[P[P[P[i % 256] + j % 256] + k % 256] & 15]
                weight = (1 - f(abs(u))) * (1 - f(abs(v))) * (1 - f(abs(w)))
                total += weight * (g[0] * u + g[1] * v + g[2] * w)
    return total


def test_perlins_reference_value():
    # ImprovedNoise.noise(3.14, 42, 7) in Perlin's Java reference
    assert perlin(3.14, 42.0, 7.0) == 0.13691995878400012


def test_the_permutation_is_one():
    assert sorted(P[:256]) == list(range(256))
    assert list(P[256:]) == list(P[:256])


coordinate = st.floats(-300.0, 300.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(coordinate, coordinate, coordinate)
def test_noise_is_the_manuals_sum_over_corners(x, y, z):
    assert abs(perlin(x, y, z) - float(reference_noise(x, y, z))) < 1e-13


@settings(max_examples=100, deadline=None)
@given(st.integers(-1000, 1000), st.integers(-1000, 1000), st.integers(-1000, 1000))
def test_noise_is_zero_at_lattice_points(i, j, k):
    assert perlin(float(i), float(j), float(k)) == 0.0


@settings(max_examples=100, deadline=None)
@given(coordinate, coordinate, st.integers(-300, 300), st.sampled_from([0, 1, 2]))
def test_noise_is_smooth_across_cell_walls(a, b, wall, axis):
    """C¹ across a cell wall: the one-sided difference quotients agree (f' = 0 at the
    wall makes the slope continuous; a fade with −10t³, the manual's typo, breaks it)."""
    h = 1e-6

    def at(t):
        p = [a, b]
        p.insert(axis, wall + t)
        return perlin(*p)

    left = (at(0.0) - at(-h)) / h
    right = (at(h) - at(0.0)) / h
    assert abs(left - right) < 1e-4 * max(1.0, abs(left))


def test_fade_has_flat_ends():
    for t in (0.0, 1.0):
        d1 = (fade(t + 1e-7) - fade(t - 1e-7)) / 2e-7
        assert abs(d1) < 1e-7  # (rounding of f near 1: ~1e-16 / 2e-7)
    assert fade(0.0) == 0.0 and fade(1.0) == 1.0 and fade(0.5) == 0.5


def test_noise_stays_in_range_and_repeats_every_256():
    rng = np.random.default_rng(7)
    points = rng.uniform(-50, 50, (4000, 3))
    values = np.array([perlin(*p) for p in points])
    assert np.abs(values).max() < 1.05
    assert values.std() > 0.1  # not flat
    for p in points[:50]:
        assert perlin(*(p + [256.0, -512.0, 768.0])) == perlin(*p) or \
            abs(perlin(*(p + [256.0, -512.0, 768.0])) - perlin(*p)) < 1e-12


def test_noise_of_huge_coordinates_is_finite():
    for x in (1e20, -1e20, 2.0 ** 63, 1e300):
        assert math.isfinite(perlin(x, 0.5, -0.25))


def test_noise_of_a_coordinate_that_is_not_finite_is_zero():
    """(Its lattice cell does not exist: int() of it would index the table anywhere.)"""
    for bad in (math.inf, -math.inf, math.nan):
        assert perlin(bad, 0.5, 0.5) == 0.0 and perlin(0.5, 0.5, bad) == 0.0


def test_turbulence_is_the_sum_of_octaves():
    p = (0.3, 1.7, -2.2)
    expected = sum(perlin(*(2.0 ** i * np.array(p))) / 2.0 ** i for i in range(5))
    assert abs(turbulence(*p, 5) - expected) < 1e-15
    assert turbulence(*p, 0) == 0.0
