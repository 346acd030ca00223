"""Unit ray directions for the quadric solvers.

A direction as short as 1e-160 (or as long as 1e160) makes a = d·d underflow
(overflow), and the roots lose every digit. The shapes solve with d/|d| and
divide the roots by |d|: t is unchanged, the coefficients stay O(1).
"""
import math

from ..jit import scalar


@scalar
def unit(dx, dy, dz):
    """(ux, uy, uz, |d|), computed without under- or overflow; |d| = 0 for d = 0."""
    m = max(abs(dx), abs(dy), abs(dz))
    if m == 0.0 or not math.isfinite(m):
        return dx, dy, dz, 0.0
    x, y, z = dx / m, dy / m, dz / m
    s = math.sqrt(x * x + y * y + z * z)
    return x / s, y / s, z / s, m * s
