"""Ken Perlin's improved noise (SIGGRAPH 2002, and his reference implementation), which
the manual's solid textures are built on (§3.6):

    n(p) = Σ over the 8 lattice corners c of the cell holding p of
           ω(p − c) · (g_c · (p − c)),     ω(u, v, w) = f(1 − |u|) f(1 − |v|) f(1 − |w|)

computed as seven linear interpolations with weights f(t) = 6t⁵ − 15t⁴ + 10t³ (zero
first and second derivatives at 0 and 1: the noise is C², so bump maps built on it
have no creases; the manual prints the last sign as −, a typo). The gradient g_c is
one of 12 cube-edge directions, picked by hashing the corner through Perlin's fixed
permutation of 0..255, so the noise repeats every 256 units. It is 0 at every
lattice point and stays within about ±1.04.
"""

import math

import numpy as np

from ..jit import scalar

# Perlin's permutation (his reference implementation), twice, so that P[P[x] + y]
# needs no wrap.
_PERMUTATION = (
    151, 160, 137, 91, 90, 15, 131, 13, 201, 95, 96, 53, 194, 233, 7, 225, 140, 36, 103, 30,
    69, 142, 8, 99, 37, 240, 21, 10, 23, 190, 6, 148, 247, 120, 234, 75, 0, 26, 197, 62, 94,
    252, 219, 203, 117, 35, 11, 32, 57, 177, 33, 88, 237, 149, 56, 87, 174, 20, 125, 136, 171,
    168, 68, 175, 74, 165, 71, 134, 139, 48, 27, 166, 77, 146, 158, 231, 83, 111, 229, 122, 60,
    211, 133, 230, 220, 105, 92, 41, 55, 46, 245, 40, 244, 102, 143, 54, 65, 25, 63, 161, 1,
    216, 80, 73, 209, 76, 132, 187, 208, 89, 18, 169, 200, 196, 135, 130, 116, 188, 159, 86,
    164, 100, 109, 198, 173, 186, 3, 64, 52, 217, 226, 250, 124, 123, 5, 202, 38, 147, 118,
    126, 255, 82, 85, 212, 207, 206, 59, 227, 47, 16, 58, 17, 182, 189, 28, 42, 223, 183, 170,
    213, 119, 248, 152, 2, 44, 154, 163, 70, 221, 153, 101, 155, 167, 43, 172, 9, 129, 22, 39,
    253, 19, 98, 108, 110, 79, 113, 224, 232, 178, 185, 112, 104, 218, 246, 97, 228, 251, 34,
    242, 193, 238, 210, 144, 12, 191, 179, 162, 241, 81, 51, 145, 235, 249, 14, 239, 107, 49,
    192, 214, 31, 181, 199, 106, 157, 184, 84, 204, 176, 115, 121, 50, 45, 127, 4, 150, 254,
    138, 236, 205, 93, 222, 114, 67, 29, 24, 72, 243, 141, 128, 195, 78, 66, 215, 61, 156, 180)
P = np.array(_PERMUTATION * 2, dtype=np.int64)


@scalar
def fade(t):
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


@scalar
def _lerp(t, a, b):
    return a + t * (b - a)


@scalar
def _grad(h, x, y, z):
    """g · (x, y, z) for the gradient the low 4 bits of h pick: one of the 12 vectors
    (±1, ±1, 0), (±1, 0, ±1), (0, ±1, ±1), four of them twice."""
    h = h & 15
    u = x if h < 8 else y
    v = y if h < 4 else (x if h == 12 or h == 14 else z)
    return (u if h & 1 == 0 else -u) + (v if h & 2 == 0 else -v)


@scalar
def _cell(f):
    """floor(x) mod 256 (as Perlin's `& 255`), taken in floating point so that no
    coordinate, however large, overflows an integer."""
    return int(f - 256.0 * np.floor(f / 256.0))


@scalar
def perlin(x, y, z):
    """Improved noise at (x, y, z); 0 at a coordinate that is not finite (the lattice
    cell of inf or NaN does not exist)."""
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        return 0.0
    fx, fy, fz = np.floor(x), np.floor(y), np.floor(z)
    X, Y, Z = _cell(fx), _cell(fy), _cell(fz)
    x, y, z = x - fx, y - fy, z - fz
    u, v, w = fade(x), fade(y), fade(z)
    A = P[X] + Y
    AA, AB = P[A] + Z, P[A + 1] + Z
    B = P[X + 1] + Y
    BA, BB = P[B] + Z, P[B + 1] + Z
    return _lerp(w, _lerp(v, _lerp(u, _grad(P[AA], x, y, z), _grad(P[BA], x - 1.0, y, z)),
                          _lerp(u, _grad(P[AB], x, y - 1.0, z), _grad(P[BB], x - 1.0, y - 1.0, z))),
                 _lerp(v, _lerp(u, _grad(P[AA + 1], x, y, z - 1.0),
                                _grad(P[BA + 1], x - 1.0, y, z - 1.0)),
                       _lerp(u, _grad(P[AB + 1], x, y - 1.0, z - 1.0),
                             _grad(P[BB + 1], x - 1.0, y - 1.0, z - 1.0))))


@scalar
def turbulence(x, y, z, octaves):
    """The manual's n_t(p) = Σ_{i < octaves} n(2^i p) / 2^i (marble, §3.6)."""
    total, f = 0.0, 1.0
    for _ in range(octaves):
        total += perlin(f * x, f * y, f * z) / f
        f *= 2.0
    return total
