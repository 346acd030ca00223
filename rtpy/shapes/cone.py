"""The cone of gr.cone(name): x² + y² = z² for 0 <= z <= 1, capped at z = 1.

It is cylinder.py's truncated cone with base radius 0 and top radius 1, so it
shares that module's whole treatment (NUMERICS.md §1.5): the quadratic
A t² + 2B t + C with A = dx² + dy² − dz², which is 0 for a ray parallel to a
generator (solve_quadratic's linear case, one root, finite); the mirror nappe
z < 0 is outside the slab 0 <= z <= 1 and drops out when the F <= 0 pieces are
clipped to it; rim hits are one end of the inside interval, not two; the apex
normal (0/0 in ∇F) is guarded to (0, 0, −1).
(u, v) as the cylinder's (the manual: "equivalent ... along the positive z-axis").
"""
from ..jit import scalar
from .cylinder import (BOTTOM, SIDE, TOP, cylinder_hits, cylinder_normal, cylinder_tangents,
                       cylinder_uv, intersect_cylinder)

CONE_BOUNDS = ((-1.0, -1.0, 0.0), (1.0, 1.0, 1.0))
__all__ = ["BOTTOM", "SIDE", "TOP", "CONE_BOUNDS", "cone_hits", "intersect_cone",
           "cone_normal", "cone_uv", "cone_tangents"]


@scalar
def cone_hits(ox, oy, oz, dx, dy, dz):
    """(n, t0, t1, inf, inf, part0, part1, -1, -1), n = 0 or 2; parts SIDE or TOP."""
    return cylinder_hits(ox, oy, oz, dx, dy, dz, 0.0, 1.0)


@scalar
def intersect_cone(ox, oy, oz, dx, dy, dz, t_max):
    return intersect_cylinder(ox, oy, oz, dx, dy, dz, 0.0, 1.0, t_max)


@scalar
def cone_normal(part, x, y, z):
    """Wall (x/r, y/r, −1); cap (0, 0, 1); apex (0, 0, −1)."""
    return cylinder_normal(part, x, y, z, 0.0, 1.0)


@scalar
def cone_uv(part, x, y, z):
    return cylinder_uv(part, x, y, z, 0.0, 1.0)


@scalar
def cone_tangents(part, x, y, z):
    return cylinder_tangents(part, x, y, z, 0.0, 1.0)
