"""Where the renderer starts a spawned ray (shading/surface.py: `spawn_point`), for the
shape tests' primitives in their own object space (no instance transform), and the
directions those tests aim at a surface."""
import math
from fractions import Fraction

import numpy as np

from rtpy.shading.surface import spawn_point

IDENTITY = np.eye(4)[None, :3].copy()  # one instance's 3×4 matrix
NO_VERTICES = np.zeros((1, 3))
NO_TRIANGLES = np.zeros((1, 3), np.int32)


def incoming(n, cos_theta, phi):
    """A unit direction with d·n = -cos_theta (entering through a surface with unit
    normal n), turned by phi about n."""
    t1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    sin_theta = math.sqrt(max(0.0, 1.0 - cos_theta * cos_theta))
    d = -cos_theta * n + sin_theta * (math.cos(phi) * t1 + math.sin(phi) * t2)
    return d / np.linalg.norm(d)


def self_hits(nearest, p, n, offset, rng) -> int:
    """How many of two rays spawned at a convex solid's surface point p (unit outward
    normal n), `offset` off it on their side as the renderer starts them, meet it where
    they should not: one leaving at a cosine of 10^U(-9, 0) must meet nothing, one
    entering at 10^U(-6, 0) must not meet it within 10 offsets. nearest(o, d): the
    nearest t > 0, or inf."""
    out = incoming(-n, 10.0 ** rng.uniform(-9, 0), rng.uniform(0, 2 * math.pi))
    into = incoming(n, 10.0 ** rng.uniform(-6, 0), rng.uniform(0, 2 * math.pi))
    return (int(math.isfinite(nearest(p + offset * n, out)))
            + int(nearest(p - offset * n, into) < 10 * offset))


def spawned(kind, p, n, params=(0.0, 0.0), part=0):
    """(p re-projected onto the surface, the offset along the unit normal n) as
    `surface_frames` computes them for an untransformed primitive of `kind`."""
    x, y, z, offset = spawn_point(kind, part, IDENTITY, IDENTITY,
                                  np.array([params], np.float64), 0, *map(float, p), 0.0, 0.0,
                                  NO_VERTICES, NO_TRIANGLES, 0, *map(float, n), False, 0.0)
    return np.array([x, y, z]), offset


def crossing_bound(t, offset):
    """A spawned ray's hit at t is one of the exact line's crossings if the first one
    ahead of its origin lies in (0, crossing_bound]: grazing roots are good to about √u,
    not to the digit, so t may be as low as half that crossing (and 10 offsets below),
    but a self-hit comes at a t that has no crossing near it. Exact (a Fraction)."""
    return 2 * (Fraction(t) + 10 * Fraction(offset))


def meets_only_real_crossings(t, roots, offset):
    """Is a spawned ray's hit at t one of the exact line's crossings ahead of its origin
    (roots: the exact line's, e.g. mpmath's; `crossing_bound`)?"""
    ahead = [x for x in roots if x > 0]
    return bool(ahead) and exactly(min(ahead)) <= crossing_bound(t, offset)


def exactly(x) -> Fraction:
    """A float or an mpmath number as the rational it is."""
    if hasattr(x, "man_exp"):
        man, exp = x.man_exp
        return Fraction(man) * Fraction(2) ** exp
    return Fraction(x)
