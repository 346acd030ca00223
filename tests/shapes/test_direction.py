"""Directions of any length: the quadric shapes solve with d/|d| (direction.py).
Regressions hypothesis found: subnormal a = d·d lost every digit of the roots."""
import math

import pytest

from rtpy.shapes.cone import cone_hits
from rtpy.shapes.cylinder import cylinder_hits
from rtpy.shapes.direction import unit
from rtpy.shapes.sphere import sphere_roots


@pytest.mark.parametrize("scale", [1e-160, 1e-30, 1.0, 1e30, 1e160])
def test_unit_direction_has_length_one_and_keeps_the_length(scale):
    x, y, z, length = unit(3 * scale, -4 * scale, 0.0)
    assert math.isclose(math.hypot(x, y, z), 1.0, rel_tol=1e-15)
    assert math.isclose(length, 5 * scale, rel_tol=1e-15)
    assert unit(0.0, 0.0, 0.0)[3] == 0.0


@pytest.mark.parametrize("scale", [2.0578982373163868e-160, 1e-30, 1.0, 1e150])
def test_cone_hit_is_exact_for_any_direction_length(scale):
    # from (0, 1, 0) straight up: the wall x² + y² = z² is met at z = 1
    n, t0, t1, *_ = cone_hits(0.0, 1.0, 0.0, 0.0, 0.0, scale)
    assert n == 2 and math.isclose(t0 * scale, 1.0, rel_tol=1e-15)


@pytest.mark.parametrize("scale", [4.124154929200842e-153 * 0.00390625, 1e-30, 1e150])
def test_cylinder_and_sphere_hits_are_exact_for_any_direction_length(scale):
    n, t0, t1, *_ = cylinder_hits(0.0, 0.0, 0.5, 0.0, scale, 0.0, 1.0, 1.0)
    assert n == 2 and math.isclose(t0 * scale, -1.0, rel_tol=1e-15)
    assert math.isclose(t1 * scale, 1.0, rel_tol=1e-15)
    s0, s1 = sphere_roots(0.0, 0.0, 0.0, scale, 0.0, 0.0)
    assert math.isclose(s0 * scale, -1.0, rel_tol=1e-15) and math.isclose(s1 * scale, 1.0, rel_tol=1e-15)
