"""The unit cube (rtpy/shapes/box.py): all hits (entry and exit, never one), faces,
(u, v) per face and tangents."""
import math

import numpy as np
from hypothesis import given, settings, strategies as st

from rtpy.shapes.box import box_hits, box_normal, box_tangents, box_uv, intersect_box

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
