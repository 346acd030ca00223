"""Watertight ray/triangle test: hits, misses, degenerate triangles, closed meshes."""
import itertools
import math

import mpmath
import numpy as np
from hypothesis import example, given, settings, strategies as st

from rtpy.shapes.triangle import intersect_triangle
from tests.spawning import incoming

FAST = settings(max_examples=60, deadline=None)

coord = st.floats(-10, 10, allow_nan=False, allow_infinity=False)
vec = st.tuples(coord, coord, coord)


def _hit(o, d, a, b, c, t_max=math.inf):
    return intersect_triangle(*o, *d, t_max, *a, *b, *c)


U = 2.0 ** -53
scaled_vec = st.tuples(vec, st.floats(-2, 2)).map(lambda v: np.array(v[0]) * 10.0 ** v[1])
unit_coord = st.floats(-1, 1, allow_nan=False)
# two edges from a corner, 0.1 to 1.7 long before the triangle's scale: seldom slivers,
# where three free vertices repeat or line up
edge = st.tuples(unit_coord, unit_coord, unit_coord).filter(lambda e: math.hypot(*e) > 0.1)
edges = st.tuples(edge, edge).filter(  # (not along one line, as equal draws would be)
    lambda e: np.linalg.norm(np.cross(*e)) > 1e-3 * np.linalg.norm(e[0]) * np.linalg.norm(e[1]))


def mp_hit(o, d, a, b, c):
    """(t, b1, b2) of the exact line o + t d and the exact triangle's plane: mpmath on
    the same doubles, o + t d = a + b1 (b - a) + b2 (c - a)."""
    with mpmath.workdps(60):  # (differences of the doubles exact, the solve to 60 digits)
        m = mpmath.matrix([[mpmath.mpf(d[i]), mpmath.mpf(a[i]) - mpmath.mpf(b[i]),
                            mpmath.mpf(a[i]) - mpmath.mpf(c[i])] for i in range(3)])
        return tuple(mpmath.lu_solve(m, mpmath.matrix([mpmath.mpf(a[i]) - mpmath.mpf(o[i])
                                                       for i in range(3)])))


@settings(max_examples=300, deadline=None)
@given(a=scaled_vec, ab_ac=edges, log_size=st.floats(-2, 2),
       w=st.tuples(st.floats(0.02, 1), st.floats(0.02, 1), st.floats(0.02, 1)),
       log_cos=st.floats(-6, 0), phi=st.floats(0, 2 * math.pi), back=st.booleans(),
       log_d=st.floats(-2, 2), log_t=st.floats(-3, 6))
# (from 3e7 away at cos 1e-6, o's rounding moves the point by a third of the triangle:
# a miss is right there, and the first tolerance for misses refused it)
@example(a=np.zeros(3), ab_ac=((0.125, 0.0, 0.25), (0.0, 1.0, 0.0)), log_size=-2.0,
         w=(0.5, 0.5, 1.0), log_cos=-6.0, phi=2.0, back=False, log_d=2.0, log_t=5.5)
def test_ray_through_interior_point_hits_with_its_barycentrics(a, ab_ac, log_size, w, log_cos,
                                                              phi, back, log_d, log_t):
    """Against mpmath on the same doubles, for rays aimed at an interior point at
    cosines down to 1e-6, from either side, with directions of any length: t to
    16u·S/cos (S the largest vertex offset from o) times the triangle's aspect
    size²/|n| (a sliver's plane is ill-conditioned), the barycentrics to 16u·S·size /
    (|n| cos) (measured: 1.2 and 1.3 of those units at worst). A ray that starts within
    1e-6·S of the plane may be refused (pbrt's conservative t > δt), and one whose
    point lies nearer an edge than the barycentrics' rounding; no other."""
    b, c = (a + np.array(e) * 10.0 ** log_size for e in ab_ac)
    n = np.cross(b - a, c - a)
    size = max(np.linalg.norm(b - a), np.linalg.norm(c - a), np.linalg.norm(c - b))
    if not np.linalg.norm(n) > 1e-4 * size ** 2:
        return  # a sliver beyond the aspect this test covers (degenerate: its own tests)
    w = np.array(w) / sum(w)
    p = w[0] * a + w[1] * b + w[2] * c
    cos = 10.0 ** log_cos
    d = incoming(n / np.linalg.norm(n) * (-1.0 if back else 1.0), cos, phi) * 10.0 ** log_d
    t = 10.0 ** log_t
    o = p - t * d
    te, be, ge = mp_hit(o, d, a, b, c)
    if min(be, ge, 1 - be - ge) < 1e-9:
        return  # o's rounding put the line at an edge: the edge tests' business
    th, b1, b2 = _hit(o, d, a, b, c)
    scale = np.abs(np.array([a, b, c]) - o).max()
    tol_b = 16 * U * scale * size / (np.linalg.norm(n) * cos)
    if not math.isfinite(th):  # near the plane, or an edge nearer than the rounding
        assert t * np.linalg.norm(d) * cos <= 1e-6 * scale or min(be, ge, 1 - be - ge) <= tol_b
        return
    aspect = max(1.0, size ** 2 / np.linalg.norm(n))
    assert abs(mpmath.mpf(th) - te) * np.linalg.norm(d) <= 16 * U * scale / cos * aspect
    assert abs(mpmath.mpf(b1) - be) <= tol_b and abs(mpmath.mpf(b2) - ge) <= tol_b


def test_ray_outside_the_triangle_misses():
    a, b, c = (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)
    assert _hit((0.6, 0.6, -1.0), (0.0, 0.0, 1.0), a, b, c)[0] == math.inf
    assert _hit((-0.1, 0.2, -1.0), (0.0, 0.0, 1.0), a, b, c)[0] == math.inf


def test_hit_requires_zero_below_t_below_t_max():
    a, b, c = (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)
    o, d = (0.25, 0.25, -1.0), (0.0, 0.0, 1.0)
    assert _hit(o, d, a, b, c)[0] == 1.0
    assert _hit(o, d, a, b, c, t_max=1.0)[0] == math.inf      # t < t_max is strict
    assert _hit(o, (0.0, 0.0, -1.0), a, b, c)[0] == math.inf  # behind the origin
    assert _hit((0.25, 0.25, 0.0), d, a, b, c)[0] == math.inf  # starts on the triangle


def test_back_faces_hit_too():
    a, b, c = (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0)  # clockwise from -z
    t, b1, b2 = _hit((0.25, 0.5, -2.0), (0.0, 0.0, 1.0), a, b, c)
    assert t == 2.0 and b1 == 0.5 and b2 == 0.25


def test_ray_parallel_to_the_plane_misses_without_nan():
    a, b, c = (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)
    for o in [(-1.0, 0.25, 0.0), (-1.0, 0.25, 1e-300), (0.1, 0.1, 0.0)]:
        t, b1, b2 = _hit(o, (1.0, 0.0, 0.0), a, b, c)
        assert t == math.inf and not math.isnan(b1 + b2)


@FAST
@given(a=st.tuples(*[st.integers(-8, 8)] * 3), v=st.tuples(*[st.integers(-4, 4)] * 3),
       k=st.tuples(st.integers(-3, 3), st.integers(-3, 3)),
       o=st.tuples(*[st.integers(-9, 9)] * 3), q=st.tuples(*[st.integers(-9, 9)] * 3))
def test_collinear_triangle_never_hits(a, v, k, o, q):
    a, v, o, q = (np.array(x, float) for x in (a, v, o, q))
    b, c = a + k[0] * v, a + k[1] * v
    for target in (a, b, c, 0.5 * (a + b), q):
        d = target - o
        t, b1, b2 = _hit(o, d, a, b, c)
        assert t == math.inf and not math.isnan(b1) and not math.isnan(b2)


@FAST
@given(a=vec, v=vec, s=st.floats(-3, 3), jitter=st.tuples(*[st.floats(-1e-15, 1e-15)] * 3),
       o=vec, d=vec)
def test_nearly_collinear_triangle_gives_no_nan(a, v, s, jitter, o, d):
    a, v = np.array(a), np.array(v)
    b = a + v
    c = a + s * v + np.array(jitter)
    t, b1, b2 = _hit(o, d, a, b, c)
    assert not math.isnan(t) and not math.isnan(b1) and not math.isnan(b2)
    assert t > 0


# A closed, convex mesh with integer vertices: the octahedron |x| + |y| + |z| = 2 and a
# cube, both consistently wound.
OCTA_V = np.array([(2, 0, 0), (-2, 0, 0), (0, 2, 0), (0, -2, 0), (0, 0, 2), (0, 0, -2)], float)
OCTA_F = [(x, y, z) for x in (0, 1) for y in (2, 3) for z in (4, 5)]
CUBE_V = np.array(list(itertools.product((-1, 3), (-1, 3), (-1, 3))), float)
CUBE_F = []
for axis in range(3):
    for side in (0, 1):
        quad = [i for i, p in enumerate(itertools.product((0, 1), repeat=3))
                if p[axis] == side]
        CUBE_F += [(quad[0], quad[1], quad[3]), (quad[0], quad[3], quad[2])]


def _boundary_targets(v, faces):
    """Vertices, edge midpoints and dyadic points on edges: exact in float64."""
    pts = [p for p in v]
    for f in faces:
        for i, j in ((0, 1), (1, 2), (2, 0)):
            for w in (0.25, 0.5, 0.75):
                pts.append((1 - w) * v[f[i]] + w * v[f[j]])
    return pts


def _distinct_hits(o, d, v, faces):
    """Hit distances along the ray, merging the copies reported by faces sharing the
    edge or vertex hit (they differ in the last bits: each face rounds its own t)."""
    ts = []
    for f in faces:
        t, _, _ = _hit(o, d, v[f[0]], v[f[1]], v[f[2]])
        if math.isfinite(t):
            ts.append(t)
    merged = []
    for t in sorted(ts):
        if not merged or t - merged[-1] > 1e-12 * (1 + t):
            merged.append(t)
    return merged


def test_rays_at_shared_edges_and_vertices_of_closed_mesh_never_pass_through():
    rng = np.random.default_rng(7)
    for v, faces, inside in ((OCTA_V, OCTA_F, 0.5), (CUBE_V, CUBE_F, 1.0)):
        centre = v.mean(axis=0)
        for p in _boundary_targets(v, faces):
            for _ in range(4):
                # an interior point q with dyadic coordinates; the line p-q crosses the solid
                q = centre + np.round(rng.uniform(-inside, inside, 3) * 8) / 8
                s = float(rng.integers(1, 5))
                o = p + s * (p - q)  # outside, exact
                d = q - p
                ts = _distinct_hits(o, d, v, faces)
                assert len(ts) == 2, (p, q, ts)  # enters at p, leaves once: even, no leak
                assert abs(ts[0] - s) <= 1e-12 * s


def test_crossings_along_axis_lines_through_closed_mesh_are_even():
    for v, faces in ((OCTA_V, OCTA_F), (CUBE_V, CUBE_F)):
        for x in np.arange(-2, 3.01, 0.25):
            for y in np.arange(-2, 3.01, 0.25):
                for d in ((0.0, 0.0, 1.0), (0.0, 0.0, -1.0)):
                    o = (x, y, -10.0 * d[2])
                    ts = _distinct_hits(o, d, v, faces)
                    inside = (abs(x) + abs(y) < 2) if v is OCTA_V else (-1 < x < 3 and -1 < y < 3)
                    if inside:
                        assert len(ts) == 2, (o, ts)
                    assert len(ts) in (0, 1, 2)  # 1 only when grazing a silhouette edge
