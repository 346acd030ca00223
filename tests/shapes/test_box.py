"""The unit cube (rtpy/shapes/box.py): all hits (entry and exit, never one), faces,
(u, v) per face and tangents."""
import math
from fractions import Fraction

import numpy as np
from hypothesis import example, given, settings, strategies as st

from rtpy.scene.nodes import BOX
from rtpy.shapes.box import box_hits, box_normal, box_tangents, box_uv, intersect_box
from tests.spawning import self_hits, spawned

SETTINGS = settings(max_examples=300, deadline=None)
coord = st.floats(-5, 5)


@SETTINGS
@given(o=st.tuples(coord, coord, coord), d=st.tuples(coord, coord, coord))
def test_hits_come_in_pairs_on_the_reported_faces(o, d):
    o, d = np.array(o), np.array(d)
    n, t0, t1, _, _, f0, f1, _, _ = box_hits(*o, *d)
    assert n in (0, 2)
    if n == 0:
        return
    assert t0 <= t1
    for t, f in ((t0, f0), (t1, f1)):
        if f < 0:  # the whole line lies in the slabs of an axis it does not cross
            continue
        p = o + t * d
        axis, side = f // 2, f % 2
        assert abs(p[axis] - side) <= 1e-12 * (1 + np.abs(o).max() + abs(t) * np.abs(d).max())
    if t1 - t0 > 1e-9 and f0 >= 0 and f1 >= 0:
        assert np.dot(d, box_normal(f0)) < 0 < np.dot(d, box_normal(f1))
    # the nearest hit agrees with the all-hits list
    t, f = intersect_box(*o, *d, math.inf)
    assert t == (t0 if t0 > 0 else (t1 if t1 > 0 else math.inf))


def test_uv_maps_each_face_to_the_unit_square_and_tangents_match():
    rng = np.random.default_rng(11)
    for face in range(6):
        axis, side = face // 2, face % 2
        du, dv = np.array(box_tangents(face)).reshape(2, 3)
        assert np.cross(du, dv) @ np.array(box_normal(face)) > 0
        for _ in range(50):
            p = rng.uniform(0, 1, size=3)
            p[axis] = side
            u, v = box_uv(face, *p)
            assert 0 <= u <= 1 and 0 <= v <= 1
            h = 1e-3
            for tangent, (su, sv) in ((du, (h, 0)), (dv, (0, h))):
                q = p + tangent * h
                uq, vq = box_uv(face, *q)
                assert abs(uq - u - su) < 1e-12 and abs(vq - v - sv) < 1e-12


U = Fraction(1, 2 ** 53)  # the unit roundoff, exact (Fractions beyond the doubles' range)
# coordinates that put rays on the cube's planes, edges and corners, and directions with
# signed zeros and subnormal components (where 1/d overflows), beside ordinary values
exact_coord = st.sampled_from([0.0, -0.0, 1.0, 0.5, 0.25, -1.0, 2.0])
any_coord = st.one_of(exact_coord, st.floats(-4, 4, allow_nan=False))
direction = st.one_of(st.sampled_from([0.0, -0.0, 1.0, -1.0, 1e-310, -1e-310, 5e-324]),
                      st.floats(-2, 2, allow_nan=False),
                      st.floats(-1e-300, 1e-300, allow_nan=False))


MAX = Fraction(np.finfo(float).max)


def exact_slabs(o, d):
    """The line's interval in the closed cube, in exact rationals (None: it misses)."""
    lo, hi = None, None  # None: unbounded
    for oi, di in zip(o, d):
        oi, di = Fraction(oi), Fraction(di)
        if di == 0:
            if not 0 <= oi <= 1:
                return None
            continue
        a, b = sorted(((0 - oi) / di, (1 - oi) / di))
        lo = a if lo is None else max(lo, a)
        hi = b if hi is None else min(hi, b)
    return lo, hi


def near(t, exact, tol):
    """t is the double nearest `exact` to within `tol` relative (or overflowed with it)."""
    if exact is None:  # (unbounded: every axis parallel)
        return math.isinf(t)
    if abs(exact) > MAX:
        return math.isinf(t) and (t > 0) == (exact > 0)
    return abs(Fraction(t) - exact) <= tol * abs(exact) + Fraction(2.0 ** -1074)


@settings(max_examples=1000, deadline=None)
@given(o=st.tuples(any_coord, any_coord, any_coord), d=st.tuples(direction, direction, direction))
@example(o=(0.0, 0.5, 0.5), d=(1e-310, 0.0, 1.0))  # on the face x = 0, d_x subnormal
@example(o=(0.0, 0.5, 0.5), d=(-1e-310, 0.0, 1.0))
@example(o=(1.0, 0.5, 0.5), d=(-5e-324, 0.0, -1.0))
def test_entry_and_exit_are_the_exact_slab_interval_rounded(o, d):
    """Against exact rational arithmetic on the same doubles: a line clearly through
    the cube gets its entry and exit within 4u (a subtraction and a division, each
    rounded once); one clearly outside misses. Lines whose exact interval is shorter
    than the rounding may go either way. Before, an origin on a face with a subnormal
    direction component gave 0·(1/d) = 0·inf = NaN, and that axis was dropped:
    (0, .5, .5) + t(1e-310, 0, 1) missed, and with −1e-310 it got (−0.5, 0.5) for
    the exact (−0.5, 0)."""
    n, t_in, t_out, _, _, f_in, f_out, _, _ = box_hits(*o, *d)
    assert not (math.isnan(t_in) or math.isnan(t_out))
    exact = exact_slabs(o, d)
    if exact is None or (exact[0] is not None and exact[1] is not None
                         and exact[0] - exact[1] > 8 * U * (abs(exact[0]) + abs(exact[1]))):
        # (or an entry beyond the largest double: both ends overflow to the same inf)
        assert n == 0 or (t_in == t_out and math.isinf(t_in) and abs(exact[0]) > MAX)
        return
    lo, hi = exact
    if lo is not None and hi is not None and hi - lo <= 8 * U * (abs(lo) + abs(hi)):
        return  # within rounding of touching: either answer
    assert n == 2
    assert near(t_in, lo, 4 * U) and near(t_out, hi, 4 * U), (t_in, t_out, lo, hi)
    if lo is None:  # parallel to every axis it is inside
        assert math.isinf(t_in) and math.isinf(t_out)


def test_spawned_rays_never_rehit_their_surface():
    """1e4 hits from random rays, as the sphere's and the cylinder's tests: from each a
    ray leaves with the renderer's offset (`spawn_point`), outward at cosines down to
    1e-9 (it meets nothing: a convex solid) and inward down to 1e-6 (its first hit is
    not the point it left)."""
    rng = np.random.default_rng(6)
    hits = cases = 0
    while cases < 10000:
        o = rng.normal(size=3) * 10.0 ** rng.uniform(0, 4)
        d = rng.uniform(0, 1, size=3) - o
        t, face = intersect_box(*o, *d, math.inf)
        if not math.isfinite(t):
            continue
        nrm = np.array(box_normal(face))
        p, off = spawned(BOX, o + t * d, nrm, part=face)
        hits += self_hits(lambda o, d: intersect_box(*o, *d, math.inf)[0], p, nrm, off, rng)
        cases += 1
    assert hits == 0
