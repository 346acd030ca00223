"""BVH build and mesh traversal: agreement with brute force, robustness, structure."""
import math
import sys

import mpmath
import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st

from rtpy import bvh as B

FAST = settings(max_examples=25, deadline=None)


def soup(rng, n, size=0.1):
    c = rng.random((n, 1, 3))
    v = (c + size * (rng.random((n, 3, 3)) - 0.5)).reshape(-1, 3)
    return v, np.arange(3 * n, dtype=np.int32).reshape(-1, 3)


def grid_faces(n):
    """The two triangles of each cell of an n x n grid of (n + 1)² vertices, row-major."""
    f = []
    for i in range(n):
        for j in range(n):
            a, b, c, d = i * (n + 1) + j, (i + 1) * (n + 1) + j, (i + 1) * (n + 1) + j + 1, i * (n + 1) + j + 1
            f += [(a, b, c), (a, c, d)]
    return np.array(f, np.int32)


def grid_mesh(n):
    """An n x n height-field of integer-coordinate triangles (shared edges everywhere)."""
    xs, ys = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    zs = (xs * 7 + ys * 3) % 5
    v = np.stack([xs, ys, zs], -1).reshape(-1, 3).astype(float)
    return v, grid_faces(n)


def random_rays(rng, n, lo=-0.5, hi=1.5):
    o = rng.uniform(lo, hi, (n, 3))
    d = rng.normal(size=(n, 3))
    return o, d, np.full(n, np.inf)


def closest(p, o, d, tm, mesh_id=0):
    return B.intersect_closest_batch(o, d, tm, *p.arrays, mesh_id)


def brute(p, o, d, tm, mesh_id=0):
    return B.intersect_closest_brute_batch(o, d, tm, *p.arrays, mesh_id)


def assert_same_closest(a, b):
    t1, i1 = a[0], a[1]
    t2, i2 = b[0], b[1]
    np.testing.assert_array_equal(t1, t2)
    np.testing.assert_array_equal(i1 >= 0, i2 >= 0)
    np.testing.assert_array_equal(i1, i2)


@FAST
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 400), width=st.sampled_from([2, 4, 8]),
       max_leaf=st.integers(1, 16))
def test_bvh_and_brute_force_agree_on_closest_hit(seed, n, width, max_leaf):
    rng = np.random.default_rng(seed)
    v, f = soup(rng, n, size=rng.uniform(0.01, 0.5))
    p = B.pack_meshes([B.build_mesh_bvh(v, f, width=width, max_leaf=max_leaf)])
    o, d, tm = random_rays(rng, 300)
    tm[::3] = rng.uniform(0.1, 2.0, len(tm[::3]))
    a, b = closest(p, o, d, tm), brute(p, o, d, tm)
    assert_same_closest(a, b)
    assert (a[3] <= b[3]).all()


@FAST
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 300))
def test_any_hit_agrees_with_closest_hit_on_occlusion(seed, n):
    rng = np.random.default_rng(seed)
    v, f = soup(rng, n, size=0.3)
    p = B.pack_meshes([B.build_mesh_bvh(v, f)])
    o, d, tm = random_rays(rng, 300)
    tm[::2] = rng.uniform(0.0, 2.0, len(tm[::2]))
    t, tri, _, _ = closest(p, o, d, tm)
    hit, _, _ = B.intersect_any_batch(o, d, tm, *p.arrays, 0)
    np.testing.assert_array_equal(hit, tri >= 0)
    for i in range(0, 300, 7):
        h_b, _, _ = B.mesh_any_brute(*p.arrays, 0, *o[i], *d[i], tm[i])
        assert h_b == hit[i]


def test_axis_aligned_rays_with_origins_on_slab_planes_never_lose_a_hit():
    v, f = grid_mesh(12)
    m = B.build_mesh_bvh(v, f, max_leaf=2)
    p = B.pack_meshes([m])
    # every plane a node box lies on, and the mesh's integer coordinates
    planes = [np.unique(np.concatenate([m.bvh.bounds[:, k, :].ravel(),
                                        m.bvh.bounds[:, 3 + k, :].ravel()])) for k in range(3)]
    planes = [pl[np.isfinite(pl)] for pl in planes]
    rng = np.random.default_rng(3)
    o, d = [], []
    for _ in range(4000):
        axis = rng.integers(3)
        oo = np.array([rng.choice(planes[k]) for k in range(3)])
        dd = np.zeros(3)
        dd[axis] = rng.choice([-1.0, 1.0])
        if rng.random() < 0.5:  # a second non-zero component, the third stays (signed) zero
            dd[(axis + 1) % 3] = rng.choice([-0.5, 0.5, 1.0])
        dd[dd == 0] = rng.choice([0.0, -0.0], size=(dd == 0).sum())
        oo[axis] = -1.0 if dd[axis] > 0 else 20.0
        o.append(oo)
        d.append(dd)
    o, d = np.array(o), np.array(d)
    tm = np.full(len(o), np.inf)
    a, b = closest(p, o, d, tm), brute(p, o, d, tm)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])  # at shared edges, the lower face (ties)
    assert (b[1] >= 0).sum() > 1000
    hit, _, _ = B.intersect_any_batch(o, d, tm, *p.arrays, 0)
    np.testing.assert_array_equal(hit, b[1] >= 0)
    assert not np.isnan(a[0]).any()


def cube_row(n):
    """n x n unit cubes of 12 integer-coordinate triangles each, two apart: every box of
    the tree has corners and edges at exact integers."""
    corners = [(x, y, z) for x in (0, 1) for y in (0, 1) for z in (0, 1)]
    faces = []
    for axis in range(3):
        for side in (0, 1):
            q = [i for i, c in enumerate(corners) if c[axis] == side]
            faces += [(q[0], q[1], q[3]), (q[0], q[3], q[2])]
    v, f = [], []
    for cx in range(0, 2 * n, 2):
        for cy in range(0, 2 * n, 2):
            f += [(a + len(v), b + len(v), c + len(v)) for a, b, c in faces]
            v += [(cx + x, cy + y, z) for x, y, z in corners]
    return np.array(v, float), np.array(f, np.int32)


CUBES = B.pack_meshes([B.build_mesh_bvh(*cube_row(3), max_leaf=1)])
unit_component = st.floats(-1.0, 1.0, allow_nan=False).filter(lambda x: abs(x) > 1e-3)
corner_ray = st.tuples(st.integers(0, 5), st.integers(0, 5), st.integers(0, 1),  # a corner
                       st.sampled_from([None, 0, 1, 2]), st.integers(1, 7),  # or a point of an edge
                       st.tuples(unit_component, unit_component, unit_component),
                       st.floats(0.0, 6.0))  # log10 of the distance back


@settings(max_examples=60, deadline=None)
@given(rays=st.lists(corner_ray, min_size=1, max_size=64))
def test_rays_through_box_corners_and_edges_lose_no_hit(rays):
    """A ray through a box's corner or along its edge enters and leaves it at one t,
    and rounding may put the computed entry above the exit: the box would be culled,
    and a hit behind it lost, without Ize's widening of t_far (NUMERICS.md §5; without
    it 275 of 3000 such rays lose their hit). Checked against the brute force, which tests
    no box."""
    o, d = [], []
    for x, y, z, edge, eighths, u, back in rays:
        target = np.array([x, y, z], float)
        if edge is not None:  # a dyadic point on the edge along that axis
            target[edge] = (target[edge] if edge < 2 else 0.0) + eighths / 8
        dd = np.array(u) / np.linalg.norm(u)
        o.append(target - 10.0 ** back * dd)
        d.append(dd)
    o, d = np.array(o), np.array(d)
    tm = np.full(len(o), np.inf)
    assert_same_closest(closest(CUBES, o, d, tm), brute(CUBES, o, d, tm))
    hit, _, _ = B.intersect_any_batch(o, d, tm, *CUBES.arrays, 0)
    np.testing.assert_array_equal(hit, brute(CUBES, o, d, tm)[1] >= 0)


def test_rays_on_box_faces_of_a_flat_mesh_hit():
    # a mesh in the plane z = 0: every box is flat, rays run inside the slab z = 0
    v = np.array([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], float)
    f = np.array([(0, 1, 2), (0, 2, 3)], np.int32)
    p = B.pack_meshes([B.build_mesh_bvh(v, f)])
    o = np.array([(0.5, 0.25, 1.0), (0.0, 0.0, 1.0), (1.0, 0.5, -1.0), (0.5, 0.5, -0.0)])
    d = np.array([(0.0, 0.0, -1.0), (-0.0, 0.0, -1.0), (0.0, -0.0, 1.0), (1.0, 0.0, 0.0)])
    t, tri, _, _ = closest(p, o, d, np.full(4, np.inf))
    assert list(t[:3]) == [1.0, 1.0, 1.0] and (tri[:3] >= 0).all()
    assert t[3] == math.inf  # in the plane of the mesh: parallel, never a hit


def _check_node(bvh, node, lo, hi, seen, prim_lo, prim_hi):
    for j in range(bvh.child.shape[1]):
        blo, bhi = bvh.bounds[node, 0:3, j], bvh.bounds[node, 3:6, j]
        if not np.isfinite(blo).all():
            continue  # empty slot
        assert (blo >= lo).all() and (bhi <= hi).all()
        c = bvh.child[node, j]
        if c >= 0:
            _check_node(bvh, c, blo, bhi, seen, prim_lo, prim_hi)
        else:
            r = ~c
            s, n = r >> B.LEAF_BITS, (r & 15) + 1
            prims = bvh.prim_order[s:s + n]
            assert (prim_lo[prims] >= blo).all() and (prim_hi[prims] <= bhi).all()
            seen.extend(range(s, s + n))


@FAST
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(0, 2000), width=st.sampled_from([2, 4, 8]),
       dup=st.booleans())
def test_every_node_contains_its_children_and_primitives(seed, n, width, dup):
    rng = np.random.default_rng(seed)
    lo = rng.normal(size=(n, 3)) * rng.uniform(0.1, 100)
    if dup and n:
        lo[: n // 2] = lo[0]  # many coincident centroids
    hi = lo + rng.random((n, 3)) * rng.choice([0.0, 0.01, 1.0])
    bvh = B.build_bvh(lo, hi, width=width)
    seen = []
    _check_node(bvh, 0, -np.inf, np.inf, seen, lo, hi)
    assert sorted(seen) == list(range(n))
    assert sorted(bvh.prim_order) == list(range(n))
    assert bvh.bounds.shape == (len(bvh.child), 6, width)


def nested_triangles(n, ratio, rng):
    """n triangles sharing the corner at the origin, each `ratio` times the size of the one
    before, tilted at random: nested boxes, which the SAH splits one off the rest at a
    time, a chain about as deep as there are triangles."""
    s = ratio ** np.arange(n)
    tilt = rng.random((n, 2))
    v = np.zeros((n, 3, 3))
    v[:, 1] = s[:, None] * np.stack([np.ones(n), np.zeros(n), tilt[:, 0]], 1)
    v[:, 2] = s[:, None] * np.stack([np.zeros(n), np.ones(n), tilt[:, 1]], 1)
    return v.reshape(-1, 3), np.arange(3 * n, dtype=np.int32).reshape(-1, 3), s


def sah_depth(lo, hi, width, max_leaf, block):
    """Levels of the SAH tree without the depth limit (what build_bvh tries first)."""
    b_lo, b_hi, first, second, count, _, n_nodes = B._build_binary(
        lo, hi, max_leaf, B.N_BINS, B.C_TRAV, B.C_ISECT, block, 1 << 30)
    return B._collapse(b_lo, b_hi, first, second, count, max(n_nodes, 1), width)[2]


@pytest.mark.parametrize("width", [2, 4, 8])
def test_a_chain_of_nested_triangles_too_deep_for_the_stack_is_rebuilt_within_it(width):
    rng = np.random.default_rng(7)
    v, f, s = nested_triangles(1000, 0.9, rng)
    lo, hi = v.reshape(-1, 3, 3).min(1), v.reshape(-1, 3, 3).max(1)
    # the SAH alone: 56 levels, too deep for 4 and 8 wide trees (it used to raise "BVH too
    # deep"), within the 126 levels a binary tree may have, so that one is built once
    assert B._fits_stack(sah_depth(lo, hi, width, 1, B.LANES), width) == (width == 2)
    mesh = B.build_mesh_bvh(v, f, width=width, max_leaf=1)
    assert B._fits_stack(mesh.bvh.depth, width)
    # rays at every scale of the chain: from and towards points as small as its triangles
    p = B.pack_meshes([mesh])
    scale = s[rng.integers(0, 1000, 3000)][:, None]
    o = scale * rng.uniform(-1.0, 2.0, (3000, 3))
    d = scale * rng.uniform(0.0, 1.0, (3000, 3)) - o
    tm = np.full(3000, np.inf)
    a = closest(p, o, d, tm)
    assert_same_closest(a, brute(p, o, d, tm))
    assert (a[1] >= 0).mean() > 0.2  # 30%: the test has hits to compare
    hit, _, _ = B.intersect_any_batch(o, d, tm, *p.arrays, 0)
    np.testing.assert_array_equal(hit, a[1] >= 0)
    if width == 4:  # a stream's lists at every level of the deepest tree the build makes
        order = np.arange(3000, dtype=np.int32)
        assert_same_closest(B.intersect_closest_stream(o, d, tm, *p.arrays, 0, order), a)


def subtree_ranges(first, second, count, n_nodes):
    """Per node of `_build_binary`'s tree: its level (root 1) and the range [s, e) of
    primitive slots its leaves hold (children are numbered after their parents)."""
    level = np.zeros(n_nodes, np.int64)
    level[0] = 1
    for i in range(n_nodes):
        if count[i] == 0:
            level[first[i]] = level[second[i]] = level[i] + 1
    s, e = np.zeros(n_nodes, np.int64), np.zeros(n_nodes, np.int64)
    for i in range(n_nodes - 1, -1, -1):
        if count[i] > 0:
            s[i], e[i] = first[i], first[i] + count[i]
        else:
            s[i], e[i] = s[first[i]], e[second[i]]
    return level, s, e


@pytest.mark.parametrize("max_depth", [12, 20, 42])
def test_no_leaf_lies_below_the_depth_limit_and_the_nodes_near_it_split_at_the_median(max_depth):
    rng = np.random.default_rng(max_depth)
    n = 1000
    size = 0.9 ** rng.permutation(n)  # the chain of nested boxes, in shuffled order
    lo = rng.normal(scale=1e-3, size=(n, 3)) * size[:, None]
    hi = lo + size[:, None] * rng.uniform(0.5, 1.0, (n, 3))
    b_lo, b_hi, first, second, count, order, n_nodes = B._build_binary(
        lo, hi, 1, B.N_BINS, B.C_TRAV, B.C_ISECT, 1, max_depth)
    level, s, e = subtree_ranges(first, second, count, n_nodes)
    leaf = count[:n_nodes] > 0
    assert level[leaf].max() == max_depth  # the chain reaches the limit, and no deeper
    assert sorted(order) == list(range(n))
    cen = 0.5 * (lo + hi)[order]
    medians = 0
    for i in np.flatnonzero(~leaf):
        m = e[i] - s[i]
        if level[i] + math.ceil(math.log2(m)) < max_depth:
            continue  # an SAH split
        medians += 1
        mid = s[first[i]], e[first[i]]
        assert mid == (s[i], (s[i] + e[i]) // 2)  # the left child holds the lower half ...
        c = cen[s[i]:e[i]]
        a = np.argmax(c.max(0) - c.min(0))  # ... of the centroids along the longest axis
        assert c[: m // 2, a].max() <= c[m // 2:, a].min()
    assert medians > 10


def test_a_chain_of_nested_instance_boxes_builds_one_per_leaf_within_the_stack():
    n = 1000
    s = 0.9 ** np.arange(n)
    lo, hi = np.zeros((n, 3)), np.stack([s, s, s], 1)
    assert not B._fits_stack(sah_depth(lo, hi, 4, 1, 1), 4)
    bvh = B.build_bvh(lo, hi, max_leaf=1)   # the top level's settings (compile/world.py)
    assert B._fits_stack(bvh.depth, 4)
    seen = []
    _check_node(bvh, 0, -np.inf, np.inf, seen, lo, hi)
    assert sorted(seen) == list(range(n))


def test_packed_meshes_report_original_face_index_per_mesh():
    rng = np.random.default_rng(5)
    meshes, raw = [], []
    for k in range(3):
        v, f = soup(rng, 50 + 40 * k, size=0.2)
        f = f[rng.permutation(len(f))]
        raw.append((v, f))
        meshes.append(B.build_mesh_bvh(v, f))
    p = B.pack_meshes(meshes)
    o, d, tm = random_rays(rng, 400)
    for k, (v, f) in enumerate(raw):
        t, tri, _, _ = closest(p, o, d, tm, k)
        for i in np.flatnonzero(tri >= 0)[:40]:
            a, b, c = v[f[tri[i]]]
            from rtpy.shapes.triangle import intersect_triangle
            assert intersect_triangle(*o[i], *d[i], np.inf, *a, *b, *c)[0] == t[i]
        assert_same_closest((t, tri), brute(p, o, d, tm, k))
        tt, ti = B.mesh_closest(*p.arrays, k, *o[0], *d[0], np.inf, False, np.inf)[:2]
        assert tt == t[0] and ti == tri[0]


def test_degenerate_triangles_are_dropped_and_never_hit():
    v = np.array([(0, 0, 0), (1, 0, 0), (2, 0, 0), (0, 1, 0), (1, 1, 1)], float)
    f = np.array([(0, 1, 2), (0, 0, 3), (0, 1, 3), (4, 4, 4)], np.int32)
    m = B.build_mesh_bvh(v, f)
    assert [i for i in m.tri_index if i >= 0] == [2] and m.n_faces == 4  # -1: padding lanes
    p = B.pack_meshes([m])
    o = np.array([(0.5, 0.0, 1.0), (0.2, 0.2, 1.0), (1.0, 1.0, 2.0)])
    d = np.array([(0.0, 0.0, -1.0)] * 3)
    t, tri, _, _ = closest(p, o, d, np.full(3, np.inf))
    assert list(tri) == [2, 2, -1] and not np.isnan(t).any()


def test_empty_mesh_and_ray_with_zero_direction_miss():
    p = B.pack_meshes([B.build_mesh_bvh(np.zeros((0, 3)), np.zeros((0, 3), np.int32)),
                       B.build_mesh_bvh(*soup(np.random.default_rng(0), 20))])
    assert B.mesh_closest(*p.arrays, 0, 0.5, 0.5, -1.0, 0.0, 0.0, 1.0, np.inf, False, np.inf)[1] == -1
    assert not B.mesh_any(*p.arrays, 0, 0.5, 0.5, -1.0, 0.0, 0.0, 1.0, np.inf)[0]
    t, tri = B.mesh_closest(*p.arrays, 1, 0.5, 0.5, 0.5, 0.0, 0.0, 0.0, np.inf, False, np.inf)[:2]
    assert tri == -1 and t == math.inf


def test_box_and_triangle_counters_count_work():
    rng = np.random.default_rng(2)
    p = B.pack_meshes([B.build_mesh_bvh(*soup(rng, 2000, 0.02))])
    o, d, tm = random_rays(rng, 500)
    _, _, boxes, tris = closest(p, o, d, tm)
    _, _, _, tris_b = brute(p, o, d, tm)
    assert (boxes > 0).all() and (tris_b == 2000).all() and tris.mean() < 100


@pytest.mark.parametrize("n", [1, 2, 17])
def test_tiny_meshes_match_brute_force(n):
    rng = np.random.default_rng(n)
    p = B.pack_meshes([B.build_mesh_bvh(*soup(rng, n, 0.5))])
    o, d, tm = random_rays(rng, 500)
    assert_same_closest(closest(p, o, d, tm), brute(p, o, d, tm))


def test_sorted_batch_returns_the_same_hits_in_the_callers_order():
    rng = np.random.default_rng(11)
    p = B.pack_meshes([B.build_mesh_bvh(*soup(rng, 3000, 0.05))])
    o, d, tm = random_rays(rng, 5000, lo=-2, hi=3)
    b = closest(p, o, d, tm)
    for min_bytes in (0, B.SORT_MIN_BYTES):  # sorted, and traced as given (a small mesh)
        a = B.intersect_closest_sorted(o, d, tm, *p.arrays, 0, min_bytes=min_bytes)
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)


@FAST
@given(width=st.integers(1, 70), height=st.integers(1, 70))
def test_image_order_is_a_permutation_of_square_blocks(width, height):
    order = B.image_order(width, height)
    np.testing.assert_array_equal(np.sort(order), np.arange(width * height))
    x, y = order % width, order // width
    s = 1 << int(math.log2(min(width, height)))  # the tile side
    # inside each full tile, every aligned run of 4^j pixels is a 2^j x 2^j square
    full = [(tx, ty) for ty in range(0, height - s + 1, s) for tx in range(0, width - s + 1, s)]
    for tx, ty in full:
        k = np.flatnonzero((x >= tx) & (x < tx + s) & (y >= ty) & (y < ty + s))
        assert np.all(np.diff(k) == 1)  # a tile's pixels come together
        for j in range(1, int(math.log2(s)) + 1):
            side = 1 << j
            for run in k.reshape(-1, side * side):
                assert np.ptp(x[run]) == side - 1 and np.ptp(y[run]) == side - 1
    # the tiles in scanline order: the first pixel of each tile in row-major tile order
    firsts = [order[i] for i in range(0, len(order)) if x[i] % s == 0 and y[i] % s == 0]
    assert firsts == sorted(firsts, key=lambda q: (q // width // s, q % width))
    if width % 2 == 0 and height % 2 == 0:  # every packet a 2×2 square, edge tiles too
        for run in range(0, len(order), 4):
            xs, ys = x[run:run + 4], y[run:run + 4]
            assert np.ptp(xs) == 1 and np.ptp(ys) == 1 and xs.min() % 2 == 0 == ys.min() % 2


@pytest.mark.parametrize("width, height", [(64, 64), (48, 20), (31, 9), (30, 9), (50, 1)])
def test_camera_rays_traced_in_image_order_return_the_same_hits(width, height):
    rng = np.random.default_rng(5)
    v, f = soup(rng, 3000, 0.05)
    p = B.pack_meshes([B.build_mesh_bvh(v, f)])
    eye = np.array([0.5, 0.5, 3.0])
    X, Y = np.meshgrid(np.linspace(-0.15, 0.15, width), np.linspace(0.15, -0.15, height))
    d = np.stack([X.ravel(), Y.ravel(), np.full(X.size, -1.0)], -1)
    o = np.broadcast_to(eye, d.shape).copy()
    tm = np.full(len(o), np.inf)
    b = closest(p, o, d, tm)
    assert (b[1] >= 0).mean() > 0.3
    # in image order, with min_bytes=0 (the mesh is small): same hits, fewer box tests
    a = B.intersect_closest_image(o, d, tm, *p.arrays, 0, width, min_bytes=0)
    for x, y in zip(a[:2], b[:2]):
        np.testing.assert_array_equal(x, y)
    if width == height == 64:  # whole tiles: every stream an 8×8 square of rays
        assert a[2].sum() < 0.97 * b[2].sum()
    given = B.intersect_closest_image(o, d, tm, *p.arrays, 0, width)  # small: as given
    for x, y in zip(given, b):
        np.testing.assert_array_equal(x, y)
    # as streams in image order, odd sides too (partial tiles at the image's edges)
    streams = B.intersect_closest_stream(o, d, tm, *p.arrays, 0, B.image_order(width, height))
    for x, y in zip(a, streams):
        np.testing.assert_array_equal(x, y)


def test_image_order_of_no_image():
    assert B.image_order(0, 5).size == 0 and B.image_order(-3, -4).size == 0
    rng = np.random.default_rng(6)
    p = B.pack_meshes([B.build_mesh_bvh(*soup(rng, 50))])
    o, d, tm = random_rays(rng, 12)
    for width in (0, -4, 2.5):
        with pytest.raises(ValueError, match="width"):
            B.intersect_closest_image(o, d, tm, *p.arrays, 0, width, min_bytes=0)
    for x, y in zip(B.intersect_closest_image(o, d, tm, *p.arrays, 0, 24, min_bytes=0),
                    closest(p, o, d, tm)):  # wider than the rays: as given
        np.testing.assert_array_equal(x, y)


@FAST
@given(keys=st.lists(st.integers(0, 2**32 - 1), max_size=300))
def test_radix_argsort_is_a_stable_sort(keys):
    k = np.array(keys, np.uint32)
    np.testing.assert_array_equal(B.radix_argsort(k), np.argsort(k, kind="stable"))


@pytest.mark.parametrize("kind", ["soup", "grid"])
def test_camera_ray_packets_match_brute_force(kind):
    # pinhole rays share an origin: intersect_closest_batch traces them as packets
    rng = np.random.default_rng(21)
    v, f = soup(rng, 3000, 0.05) if kind == "soup" else grid_mesh(16)
    p = B.pack_meshes([B.build_mesh_bvh(v, f)])
    lo, hi = v.min(0), v.max(0)
    eye = 0.5 * (lo + hi) + np.array([0.3, 0.4, 1.0]) * 2.5 * np.abs(hi - lo).max()
    px = np.linspace(-0.4, 0.4, 64)
    X, Y = np.meshgrid(px, px)
    d = np.stack([X.ravel(), Y.ravel(), np.full(X.size, -1.0)], -1) - [0.1, 0.15, 0.0]
    o = np.broadcast_to(eye, d.shape).copy()
    tm = np.full(len(o), np.inf)
    tm[::3] = rng.uniform(0.5, 4.0, len(tm[::3])) * np.abs(hi - lo).max()
    tm[::8] = np.nan  # a ray that can hit nothing leaves its packet's walk alone
    a, b = closest(p, o, d, tm), brute(p, o, d, tm)
    assert (b[1] >= 0).sum() > 200 and (b[1][::8] < 0).all()
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])  # the grid's shared edges: the lower face
    assert (a[3] <= b[3]).all()
    hit, _, tris = B.intersect_any_batch(o, d, tm, *p.arrays, 0)  # as packets, too
    np.testing.assert_array_equal(hit, b[1] >= 0)
    assert (tris[hit] > 0).all()


@FAST
@given(seed=st.integers(0, 2**32 - 1), spread=st.sampled_from([0.0, 1e-3, 0.03]))
def test_any_hit_packets_agree_with_single_rays(seed, spread):
    # shadow rays of soft shadows: one origin, directions to nearby points of a light
    rng = np.random.default_rng(seed)
    v, f = soup(rng, 400, size=0.15)
    p = B.pack_meshes([B.build_mesh_bvh(v, f)])
    n = 4 * 64
    o = np.repeat(rng.uniform(-0.5, 1.5, (n // 4, 3)), 4, axis=0)
    axis = np.repeat(rng.normal(size=(n // 4, 3)), 4, axis=0)
    d = axis / np.linalg.norm(axis, axis=1)[:, None] + spread * rng.normal(size=(n, 3))
    d[np.repeat(rng.random((n // 4, 3)) < 0.1, 4, axis=0)] = 0.0  # zero components, per packet
    tm = rng.uniform(0.0, 2.5, n)
    tm[rng.random(n) < 0.05] = np.inf
    tm[rng.random(n) < 0.03] = 0.0
    tm[rng.random(n) < 0.03] = np.nan
    hit, boxes, tris = B.intersect_any_batch(o, d, tm, *p.arrays, 0)
    for r in range(n):
        h, _, _ = B.mesh_any(*p.arrays, 0, *o[r], *d[r], tm[r])
        assert hit[r] == h, r
    packet = np.repeat([B._coherent(o, d, tm, r0) for r0 in range(0, n, 4)], 4)
    assert not tris[packet & ~(tm > 0)].any()  # in a packet, a ray with no room for a hit tests nothing
    if spread < 0.03:
        assert packet.sum() > n // 2


def _clear_low_bits(t):
    return (np.array([t], np.float64).view(np.int64) & ~np.int64(3)).view(np.float64)[0]


entry_distance = st.one_of(
    st.just(0.0), st.just(math.inf), st.just(5e-324), st.just(2.0 ** 1023),
    st.floats(0.0, 1e300, allow_nan=False), st.floats(0.0, 1e-300, allow_nan=False))


@FAST
@given(ts=st.lists(entry_distance, min_size=4, max_size=4), tie=st.booleans())
def test_order4_sorts_children_by_entry_distance_never_above_it(ts, tie):
    if tie:  # equal entry distances: the child index breaks the tie
        ts = [ts[0], ts[0], ts[2], ts[0]]
    got = _order4_jit(*ts)
    assert got == B._order4_python(*ts)  # the intrinsic, bit for bit
    dist, js, h = got[:4], got[4:8], got[8]
    assert sorted(js) == [0, 1, 2, 3]
    assert h == sum(t < B.MISS_KEY for t in ts)
    ref = sorted(range(4), key=lambda j: (min(_clear_low_bits(ts[j]), B.MISS_KEY), j))
    assert list(js) == ref
    for k, j in enumerate(js[:h]):  # never above t (a pop must not drop a closer hit) ...
        assert dist[k] <= ts[j] and dist[k] == _clear_low_bits(ts[j])  # ... at most 3 ulp below
    assert list(dist) == sorted(dist)


def _order4_jit(*ts):
    return tuple(_order4_call(*ts))


@B.scalar
def _order4_call(t0, t1, t2, t3):
    return B._order4(t0, t1, t2, t3)


def _key_distance(key):
    """The distance a stack key holds: its high 32 bits as those of a float64."""
    return float(np.array([key & B.KEY_HIGH], np.int64).view(np.float64)[0])


def _key_below(t):
    """The largest float64 <= t whose low 32 bits are 0 (t >= 0), by mpmath."""
    if t == 0.0 or t == math.inf:
        return t
    x = mpmath.mpf(t)
    e = int(mpmath.floor(mpmath.log(x, 2)))
    while mpmath.mpf(2) ** e > x:  # (log of a power of two may round either way)
        e -= 1
    while mpmath.mpf(2) ** (e + 1) <= x:
        e += 1
    # 20 bits of mantissa below the leading 1 (subnormals: below 2^-1022, as their bits are)
    step = mpmath.mpf(2) ** (max(e, -1022) - 20)
    return float(mpmath.floor(x / step) * step)


@FAST
@given(ts=st.lists(entry_distance, min_size=4, max_size=4), tie=st.booleans(),
       refs=st.lists(st.integers(-2 ** 31, 2 ** 31 - 1), min_size=4, max_size=4, unique=True),
       sp=st.integers(0, 24))
@example(ts=[math.inf] * 4, tie=False, refs=[3, -1, 7, 0], sp=0)  # no box hit
@example(ts=[0.5, math.inf, math.inf, math.inf], tie=False, refs=[3, -1, 7, 0], sp=0)
@example(ts=[0.5, 0.25, 1e300, 0.0], tie=False, refs=[-2 ** 31, 2 ** 31 - 1, 7, -5], sp=24)
@example(ts=[sys.float_info.max, 2.0 - 2.0 ** -40, 5e-324, 2.0], tie=False, refs=[1, 2, 3, 4],
         sp=3)  # the largest double, a carry's neighbour, a subnormal
def test_sort_push4_pushes_the_far_hits_as_keys_never_above_their_distance(ts, tie, refs, sp):
    if tie:  # equal entry distances: the child ref breaks the tie
        ts = [ts[0], ts[0], ts[2], ts[0]]
    child = np.array([refs], np.int32)
    got_stack = np.full(32, 7, np.int64)
    want_stack = got_stack.copy()
    got = _sort_push4_call(child, got_stack, sp, *ts)
    assert got == B._sort_push4_python(child, 0, want_stack, sp, *ts)  # the intrinsic ...
    assert (got_stack == want_stack).all()  # ... bit for bit, the entries above the top too
    nearest, h = got
    hits = [j for j in range(4) if ts[j] < math.inf]
    assert h == len(hits)
    assert (got_stack[:sp] == 7).all() and (got_stack[sp + 4:] == 7).all()  # 4 entries written
    if h == 0:
        return
    # each key: the entry distance rounded down to 20 bits of mantissa, then the child ref
    pushed = [int(k) for k in got_stack[sp:sp + h - 1]][::-1]  # near to far
    order = [nearest] + [B._key_ref(k) for k in pushed]
    assert sorted(order) == sorted(refs[j] for j in hits)
    dist = {refs[j]: ts[j] for j in hits}
    for k in pushed:
        assert _key_distance(k) == _key_below(dist[B._key_ref(k)])
    assert pushed == sorted(pushed)  # far to near from sp up, so the nearest is popped next
    near = [(_key_below(dist[r]), r & 0xFFFFFFFF) for r in order]
    assert near == sorted(near)  # visited in the order of the keys: distance, then ref


@FAST
@given(t_entry=entry_distance, t_limit=entry_distance)
@example(t_entry=2.0, t_limit=2.0 - 2.0 ** -40)  # the cut carries into the exponent: 2.0
@example(t_entry=math.inf, t_limit=sys.float_info.max)  # ... into inf
@example(t_entry=sys.float_info.max, t_limit=math.inf)
@example(t_entry=float(np.nextafter(2.0 ** -1022, 0.0)), t_limit=2.0 ** -1022)  # subnormal
def test_a_popped_key_is_dropped_only_where_its_box_is_entered_beyond_the_limit(t_entry, t_limit):
    cut = _cut_key_call(t_limit)
    limit = t_limit * B.TIE_WIDEN
    assert cut & B.KEY_LOW == 0 and _key_distance(cut) >= limit  # rounded up ...
    assert cut == 0 or _key_distance(cut - (1 << 32)) < limit  # ... to the next key distance
    for ref in (0, 5, -1, -2 ** 31, 2 ** 31 - 1):
        key = _entry_key_call(t_entry, ref)
        assert _key_distance(key) == _key_below(t_entry) and key & B.KEY_LOW == ref & B.KEY_LOW
        assert B._key_ref(key) == ref
        if t_entry < limit:
            assert key < cut  # kept: its box may hold a hit closer than the limit
        elif _key_below(t_entry) >= _key_distance(cut):
            assert key >= cut  # dropped: its box is entered at or beyond the limit


@B.scalar
def _sort_push4_call(child, stack, sp, t0, t1, t2, t3):
    return B._sort_push4(child, 0, stack, sp, t0, t1, t2, t3)


@B.scalar
def _cut_key_call(t):
    return B._cut_key(t)


@B.scalar
def _entry_key_call(t, ref):
    return B._entry_key(t, ref)


@B.scalar
def _box4_call(bounds, nx, ny, nz, ox, oy, oz, ix, iy, iz, t_max):
    return B._box4(bounds, 0, nx, ny, nz, 3 - nx, 5 - ny, 7 - nz, ox, oy, oz, ix, iy, iz, t_max)


@B.scalar
def _box4_cone_call(bounds, nx, ny, nz, ox, oy, oz, lx, ly, lz, hx, hy, hz, t_max):
    return B._box4_cone(bounds, 0, nx, ny, nz, 3 - nx, 5 - ny, 7 - nz, ox, oy, oz,
                        lx, ly, lz, hx, hy, hz, t_max)


@FAST
@given(seed=st.integers(0, 2**32 - 1), spread=st.sampled_from([0.0, 1e-6, 1e-2, 0.3]),
       flat=st.booleans())
def test_a_cones_box_test_is_entered_no_later_than_by_any_of_its_rays(seed, spread, flat):
    # four rays from one origin in one octant (some direction components 0: infinite
    # inverses), four child boxes (some flat, some with the origin on a face, some
    # behind); the cone's entry distance into a box is a lower bound of every ray's, and
    # finite whenever one of the rays enters; the intrinsic equals its Python version
    rng = np.random.default_rng(seed)
    lo = rng.uniform(-2, 2, (3, 4))
    hi = lo + rng.uniform(0, 2, (3, 4)) * (rng.random((3, 4)) > 0.2 * flat)
    o = rng.uniform(-3, 3, 3)
    if flat:
        o[0] = lo[0, 0]  # on a box face
    bounds = B._round_outward(np.concatenate([lo, hi])[None].astype(np.float64))
    j = int(rng.integers(4))
    base = 0.5 * (lo[:, j] + hi[:, j]) - o + 1e-3  # aimed at a box (not exactly at o)
    sign = np.sign(base)
    d = sign * np.abs(base + spread * np.abs(base).max() * rng.normal(size=(4, 3)))
    zero = rng.random(3) < 0.2
    d[:, zero] = np.copysign(0.0, sign[zero])  # a zero component in every ray ...
    d[rng.random(4) < 0.3, int(rng.integers(3))] *= 0.0  # ... or in some (keeps its sign)
    inv = np.array([[B._safe_inverse(x) for x in row] for row in d])  # 1/±0 = ±inf
    near = [0 if x >= 0 else 3 for x in inv[0]]
    if any(([0 if x >= 0 else 3 for x in row] != near) for row in inv):
        return  # (a packet of mixed octants has no cone: `_set_cone`)
    t_max = float(rng.choice([np.inf, rng.uniform(0.5, 5)]))
    per_ray = np.array([_box4_call(bounds, near[0], near[1] + 1, near[2] + 2, *o, *inv[q], t_max)
                        for q in range(4)])
    args = (bounds, near[0], near[1] + 1, near[2] + 2, *o, *inv.min(0), *inv.max(0), t_max)
    cone = np.array(_box4_cone_call(*args))
    assert tuple(cone) == B._box4_cone_python(bounds, 0, near[0], near[1] + 1, near[2] + 2,
                                              3 - near[0], 4 - near[1], 5 - near[2], *args[4:])
    entered = np.isfinite(per_ray).any(axis=0)
    assert np.isfinite(cone[entered]).all()
    assert (cone[entered] <= per_ray[:, entered].min(axis=0)).all()
    if spread == 0.0 and (d == d[0]).all():  # one ray: the cone is that ray
        np.testing.assert_array_equal(cone, per_ray[0])


@B.scalar
def _box4_shared_origin_call(planes, nx, ny, nz, ix, iy, iz, t_max):
    return B._box4_shared_origin(planes, nx, ny, nz, 3 - nx, 5 - ny, 7 - nz, ix, iy, iz, t_max)


@FAST
@given(seed=st.integers(0, 2**32 - 1), flat=st.booleans())
def test_the_shared_origin_box_test_is_the_box_test_bit_for_bit(seed, flat):
    # a stream's rays from one origin test boxes whose planes had that origin subtracted
    # once: the entry distances must be `_box4`'s exactly, zero components (NaN slabs),
    # origins on faces and t_max limits included; the Python version too
    rng = np.random.default_rng(seed)
    lo = rng.uniform(-2, 2, (3, 4))
    hi = lo + rng.uniform(0, 2, (3, 4)) * (rng.random((3, 4)) > 0.2 * flat)
    bounds = B._round_outward(np.concatenate([lo, hi])[None].astype(np.float64))
    o = rng.uniform(-3, 3, 3)
    if flat:
        o[0] = bounds[0, 0, 0]  # on a box face
    planes = np.empty(24)
    B._planes_minus_origin(bounds, 0, *o, planes)
    for _ in range(8):
        d = rng.normal(size=3) * (rng.random(3) > 0.2)
        inv = [B._safe_inverse(x) for x in d]
        near = [0 if x >= 0 else 3 for x in inv]
        t_max = float(rng.choice([np.inf, rng.uniform(0.5, 5)]))
        args = (near[0], near[1] + 1, near[2] + 2)
        want = _box4_call(bounds, *args, *o, *inv, t_max)
        assert _box4_shared_origin_call(planes, *args, *inv, t_max) == want
        with np.errstate(invalid="ignore"):  # 0 · inf: the NaN slab it ignores
            assert B._box4_shared_origin_python(planes, *args, 3 - args[0], 5 - args[1],
                                                7 - args[2], *inv, t_max) == want


@FAST
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 300),
       kind=st.sampled_from(["soup", "grid"]),
       eye=st.sampled_from(["one way", "one", "some", "none"]))
def test_ray_streams_find_what_brute_force_finds_in_the_callers_order(seed, n, kind, eye):
    # rays in a random order as streams of 64 (the last one short): from one eye in one
    # octant (planes minus the origin and near and far rows once per node), from one eye
    # in any direction, from a few (one ray apart spoils that), or from anywhere; some
    # with a finite t_max
    rng = np.random.default_rng(seed)
    v, f = soup(rng, 500, 0.1) if kind == "soup" else grid_mesh(12)
    p = B.pack_meshes([B.build_mesh_bvh(v, f, max_leaf=int(rng.integers(1, 9)))])
    lo, hi = v.min(0), v.max(0)
    o, _, tm = random_rays(rng, n, lo.min() - 0.5, hi.max() + 0.5)
    if eye != "none":
        o[:] = o[0]
        if eye == "some":
            o[rng.random(n) < 0.05] = o[-1] + 1e-9
    d = rng.uniform(lo, hi, (n, 3)) - o
    if eye == "one way":
        d = np.copysign(d, d[0])
    tm[::5] = rng.uniform(0.1, 3.0, len(tm[::5]))
    order = rng.permutation(n).astype(np.int32)  # as `image_order` gives
    got = B.intersect_closest_stream(o, d, tm, *p.arrays, 0, order)
    assert_same_closest(got, brute(p, o, d, tm))
    assert (got[2] >= 4).all()  # every ray tests the root's boxes
    assert ((got[3] > 0) | (got[1] < 0)).all()  # a hit took a triangle test


def test_ray_streams_refuse_trees_that_are_not_4_wide():
    rng = np.random.default_rng(3)
    p = B.pack_meshes([B.build_mesh_bvh(*soup(rng, 50), width=8)])
    o, d, tm = random_rays(rng, 5)
    with pytest.raises(ValueError, match="4-wide"):
        B.intersect_closest_stream(o, d, tm, *p.arrays, 0, np.arange(5, dtype=np.int32))


def test_a_hit_one_ulp_nearer_in_a_later_child_is_found():
    # B (z = 1, float32-exact, tight box) is one ulp nearer than A (z = 1 - 2^-52, a
    # wider box), both boxes entered at t = 1: the distance pushed for B's child must
    # not come out above t, or the pop drops it once A is found
    def tri(z, s):
        return [[-s, -1.0, z], [2.0, -s, z], [-1.0, 2.0, z]]
    for tris in ([tri(1 - 2.0 ** -52, 1.01), tri(1.0, 1.0)], [tri(1.0, 1.0), tri(1 - 2.0 ** -52, 1.01)]):
        v = np.array(tris).reshape(-1, 3)
        p = B.pack_meshes([B.build_mesh_bvh(v, np.arange(6, dtype=np.int32).reshape(2, 3), max_leaf=1)])
        o = np.array([[0.1, 0.1, 2.0]] * 4) + [[0, 0, 0], [1e-3, 0, 0], [2e-3, 0, 0], [3e-3, 0, 0]]
        d = np.array([[0.0, 0.0, -1.0]] * 4) + [[0, 0, 0], [1e-9, 0, 0], [0, 2e-9, 0], [3e-9, 0, 0]]
        tm = np.full(4, np.inf)
        want = brute(p, o, d, tm)
        assert want[0][0] == 1.0
        assert_same_closest(closest(p, o, d, tm), want)  # interleaved (origins differ)
        t, tri_hit = B.mesh_closest(*p.arrays, 0, *o[0], *d[0], np.inf, False, np.inf)[:2]
        assert (t, tri_hit) == (want[0][0], want[1][0])


@FAST
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(["soup", "grid"]))
def test_of_faces_hit_at_the_same_t_every_walk_takes_the_lowest(seed, kind):
    # every face twice, shuffled, so the two copies of a face (hit at exactly the same t)
    # sit in different leaves, slots and packets; the grid adds ties at shared edges
    rng = np.random.default_rng(seed)
    v, f = soup(rng, 300, 0.1) if kind == "soup" else grid_mesh(10)
    order = rng.permutation(2 * len(f))
    faces = np.concatenate([f, f])[order]
    original = np.concatenate([np.arange(len(f))] * 2)[order]
    first_copy = np.full(len(f), len(faces))
    np.minimum.at(first_copy, original, np.arange(len(faces)))
    p = B.pack_meshes([B.build_mesh_bvh(v, faces, max_leaf=int(rng.integers(1, 9)))])
    lo, hi = v.min(0), v.max(0)
    o, _, tm = random_rays(rng, 400, lo.min() - 0.5, hi.max() + 0.5)
    d = rng.uniform(lo, hi, (400, 3)) - o  # aimed into the mesh's box
    tm[::5] = rng.uniform(0.1, 3.0, len(tm[::5]))
    eye = np.broadcast_to(o[0], (400, 3)).copy()  # packets: one eye, directions close
    aim = 0.5 * (lo + hi) + rng.normal(scale=0.1, size=(100, 1, 3)) * np.abs(hi - lo).max()
    pd = (aim + rng.normal(scale=1e-3, size=(100, 4, 3))).reshape(-1, 3) - eye
    want = brute(p, o, d, tm)
    hit = want[1] >= 0
    assert hit.sum() > 40
    in_turn = np.arange(400, dtype=np.int32)
    np.testing.assert_array_equal(want[1][hit], first_copy[original[want[1][hit]]])
    for got in (closest(p, o, d, tm),  # interleaved
                B.intersect_closest_sorted(o, d, tm, *p.arrays, 0, min_bytes=0),
                B.intersect_closest_stream(o, d, tm, *p.arrays, 0, in_turn)):
        assert_same_closest(got, want)
    assert_same_closest(closest(p, eye, pd, tm), brute(p, eye, pd, tm))  # packets
    assert_same_closest(B.intersect_closest_stream(eye, pd, tm, *p.arrays, 0, in_turn),
                        brute(p, eye, pd, tm))  # streams from one eye
    for r in range(0, 400, 9):
        t1, tri1 = B.mesh_closest(*p.arrays, 0, *o[r], *d[r], tm[r], False, tm[r])[:2]
        assert (t1, tri1) == (want[0][r], want[1][r])


def test_a_hit_at_exactly_t_max_is_taken_only_when_ties_win():
    v = np.array([(0, 0, 0), (1, 0, 0), (0, 1, 0)], float)
    p = B.pack_meshes([B.build_mesh_bvh(v, np.array([(0, 1, 2)], np.int32))])
    ray = (0.25, 0.25, 2.0, 0.0, 0.0, -1.0)
    t = B.mesh_closest(*p.arrays, 0, *ray, np.inf, False, np.inf)[0]
    assert t == 2.0
    for walk in (B.mesh_closest, B.mesh_closest_brute):
        assert walk(*p.arrays, 0, *ray, t, False, t)[1] == -1
        assert walk(*p.arrays, 0, *ray, t, True, t)[:2] == (t, 0)
        assert walk(*p.arrays, 0, *ray, np.nextafter(t, 0), True, np.nextafter(t, 0))[1] == -1


def flat_grid(n, size, offset=0.0):
    """An n x n grid of square cells of side `size` in the plane y = 0, centred on the
    origin and moved by `offset` along x and z, two triangles a cell."""
    xs, zs = np.meshgrid(np.arange(n + 1) * size - n * size / 2 + offset,
                         np.arange(n + 1) * size - n * size / 2 + offset, indexing="ij")
    v = np.stack([xs, np.zeros_like(xs), zs], -1).reshape(-1, 3)
    return v, grid_faces(n)


def big_floor():
    """An 8 x 8 grid of 256-unit cells, and a ray (found in review) that leaves a point
    4 mm above it and runs down along the grid line x = 0: the faces on both sides of
    the line are hit at exactly the same t, 0.02177, which the triangle test computes
    620 ulps short of the exact t (its rounding error grows with the triangle's size
    seen from the origin; pbrt's bound delta t is 650 000 ulps), and both leaf boxes
    are entered at the exact t, 620 ulps after the computed one."""
    p = B.pack_meshes([B.build_mesh_bvh(*flat_grid(8, 256))])
    return p, (0.0, 0.0037357616699779466, 631.7071082430643), (0.0, -0.1716234510409263, 1.0)


def test_single_rays_and_packets_agree_on_a_hit_just_before_t_max_in_a_box_entered_after_it():
    p, o, d = big_floor()
    t = B.mesh_closest(*p.arrays, 0, *o, *d, np.inf, False, np.inf)[0]
    origins, directions = np.array([o] * 4), np.array([d] * 4)
    for ulps in range(1, 700, 3):  # t_max from just after the hit to beyond the box entries
        t_max = t + ulps * np.spacing(t)
        single = B.mesh_any(*p.arrays, 0, *o, *d, t_max)[0]
        packet = B.intersect_any_batch(origins, directions, np.full(4, t_max), *p.arrays, 0)[0]
        assert packet.tolist() == [single] * 4
        assert single == (B.mesh_closest(*p.arrays, 0, *o, *d, t_max, False, t_max)[0] < t_max)


def test_a_tie_far_below_its_boxes_entry_distances_goes_to_the_lower_face():
    p, o, d = big_floor()
    walk = B.mesh_closest(*p.arrays, 0, *o, *d, np.inf, False, np.inf)[:2]
    brute = B.mesh_closest_brute(*p.arrays, 0, *o, *d, np.inf, False, np.inf)[:2]
    assert walk == brute


@FAST
@given(seed=st.integers(0, 2**32 - 1), second=st.sampled_from([None, (8, 256, 100), (16, 128, 37)]),
       width=st.sampled_from([2, 4]))
def test_rays_skimming_big_faces_find_what_brute_force_finds_in_every_walk(seed, second, width):
    # rays from 0.1 mm to 1 unit above a floor of 256-unit cells, along its grid lines and
    # near them: the triangle test's t is then off by hundreds of ulps, more than the
    # boxes' entry distances are, so boxes must be culled at the closest t plus its error
    # bound; with a second grid in the same plane, the t computed for the two floors at
    # one point differ by as much. Trees 2 and 4 wide (single rays walk the first with
    # `_slab`); packets of identical rays too (their closest hits all alike)
    rng = np.random.default_rng(seed)
    v, f = flat_grid(8, 256)
    if second is not None:
        v2, f2 = flat_grid(*second)
        v, f = np.vstack([v, v2]), np.vstack([f, f2 + len(v)])
    p = B.pack_meshes([B.build_mesh_bvh(v, f, width=width, max_leaf=int(rng.integers(1, 9)))])
    n = 400
    x = rng.choice([-256.0, 0.0, 256.0, 100.0, 356.0], n) + rng.choice([0.0, 1e-3], n) * rng.normal(size=n)
    o = np.stack([x, 10 ** rng.uniform(-4, 0, n), rng.uniform(-900, 900, n)], 1)
    d = np.stack([rng.choice([0.0, 0.01], n) * rng.normal(size=n), -10 ** rng.uniform(-2, 0, n),
                  rng.choice([-1.0, 1.0], n)], 1)
    tm = np.full(n, np.inf)
    tm[::5] = rng.uniform(0.1, 3.0, len(tm[::5]))
    want = brute(p, o, d, tm)
    assert (want[1] >= 0).mean() > 0.5
    for got in (closest(p, o, d, tm),  # interleaved
                B.intersect_closest_sorted(o, d, tm, *p.arrays, 0, min_bytes=0)):
        assert_same_closest(got, want)
    if width == 4:  # streams, from anywhere and from one point
        in_turn = np.arange(n, dtype=np.int32)
        assert_same_closest(B.intersect_closest_stream(o, d, tm, *p.arrays, 0, in_turn), want)
        eye = np.broadcast_to(o[0], (n, 3)).copy()
        assert_same_closest(B.intersect_closest_stream(eye, d, tm, *p.arrays, 0, in_turn),
                            brute(p, eye, d, tm))
    for r in range(0, n, 7):
        assert B.mesh_closest(*p.arrays, 0, *o[r], *d[r], tm[r], False, tm[r])[:2] == (want[0][r], want[1][r])
    eye = np.broadcast_to(o[:n // 4].repeat(4, 0)[:n], (n, 3)).copy()  # packets of 4 from one point
    pd = np.repeat(d[::4], 4, 0)[:n] * rng.uniform(0.99, 1.01, (n, 3))  # (zeros stay zero)
    alike = np.repeat(rng.random(n // 4) < 0.5, 4)
    pd[alike] = np.repeat(d[::4], 4, 0)[alike]
    assert width == 2 or all(B._coherent(eye, pd, tm, r0) for r0 in range(0, n, 4) if tm[r0] == np.inf)
    assert_same_closest(closest(p, eye, pd, tm), brute(p, eye, pd, tm))


def test_lanes_do_exactly_what_single_rays_do():
    # 1001 rays, some in groups of 4 from one eye (packets), the others incoherent: the
    # lanes take them in chunks of 64 and a lane takes the next ray when its own is done;
    # each ray's hit and its box and triangle counts equal those of mesh_closest, in the
    # batch (lanes beside packets, a chunk of 41 at the end) and with no packets at all
    rng = np.random.default_rng(5)
    p = B.pack_meshes([B.build_mesh_bvh(*soup(rng, 3000, 0.05))])
    o, d, tm = random_rays(rng, 1001)
    tm[::7] = rng.uniform(0.1, 2.0, len(tm[::7]))
    packets = np.repeat(rng.random(250) < 0.3, 4)
    packets = np.append(packets, False)
    o[packets] = (0.5, 0.5, 3.0)
    d[packets] = (0.1, 0.1, -1.0) + 0.01 * rng.uniform(-1, 1, (packets.sum(), 3))
    tm[packets] = np.inf
    assert all(B._coherent(o, d, tm, r0) == packets[r0] for r0 in range(0, 1000, 4))
    single = [B.mesh_closest(*p.arrays, 0, *o[r], *d[r], tm[r], False, tm[r]) for r in range(1001)]
    want = np.array([(t, tri, nb, nt) for t, tri, _, _, nb, nt, _ in single])
    batch = np.array(closest(p, o, d, tm)).T
    np.testing.assert_array_equal(batch[~packets], want[~packets])
    np.testing.assert_array_equal(batch[packets, :2], want[packets, :2])  # (a packet counts its own)
    np.testing.assert_array_equal(np.array(B.intersect_closest_incoherent(o, d, tm, *p.arrays, 0)).T,
                                  want)
    for n in (0, 1, 3, 5, 63, 65):  # fewer rays than lanes, and one chunk and a bit
        k = len(o) - n  # the last n rays
        got = np.array(B.intersect_closest_incoherent(o[k:], d[k:], tm[k:], *p.arrays, 0))
        np.testing.assert_array_equal(got.T.reshape(-1, 4), want[k:])
        got = np.array(closest(p, o[k:], d[k:], tm[k:])).T.reshape(-1, 4)
        lanes = ~packets[k:]
        np.testing.assert_array_equal(got[lanes], want[k:][lanes])
        np.testing.assert_array_equal(got[:, :2], want[k:, :2])


@pytest.mark.parametrize("origin, direction", [
    ((np.nan,) * 3, (0.0, 0.0, -1.0)), ((np.inf, -np.inf, np.nan), (1.0, 2.0, 3.0)),
    ((0.2, 0.2, 2.0), (np.nan,) * 3), ((0.2, 0.2, 2.0), (np.inf, np.inf, -np.inf))])
def test_rays_whose_every_slab_is_nan_end_their_walks_and_miss(origin, direction):
    # such a ray enters every box, the empty slots of part-filled nodes too; those used
    # to lead back to the root, and the walk ran past its stack (a segfault)
    v = np.array([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 1)], float)
    f = np.array([(0, 1, 2), (0, 1, 3), (1, 2, 4)], np.int32)
    for width in (2, 4, 8):
        p = B.pack_meshes([B.build_mesh_bvh(v, f, max_leaf=1, width=width)])
        empty = B._empty_slots(p.node_bounds)
        assert (width == 2 or empty.any()) and (p.node_child[empty] < 0).all()  # leaves, not nodes
        o, d = np.array([origin] * 6), np.array([direction] * 6)
        tm = np.full(6, np.inf)
        assert B.mesh_closest(*p.arrays, 0, *origin, *direction, np.inf, False, np.inf)[1] == -1
        assert not B.mesh_any(*p.arrays, 0, *origin, *direction, np.inf)[0]
        assert (closest(p, o, d, tm)[1] == -1).all()
        assert not B.intersect_any_batch(o, d, tm, *p.arrays, 0)[0].any()
        if width == 4:
            got = B.intersect_closest_stream(o, d, tm, *p.arrays, 0, np.arange(6, dtype=np.int32))
            assert (got[1] == -1).all()


def test_a_batch_against_an_empty_mesh_misses():
    p = B.pack_meshes([B.build_mesh_bvh(np.zeros((0, 3)), np.zeros((0, 3), np.int32)),
                       B.build_mesh_bvh(*soup(np.random.default_rng(0), 20))])
    o, d, tm = random_rays(np.random.default_rng(1), 9)
    order = np.arange(9, dtype=np.int32)
    for t, tri, boxes, tris in (closest(p, o, d, tm, mesh_id=0),
                                B.intersect_closest_incoherent(o, d, tm, *p.arrays, 0),
                                B.intersect_closest_stream(o, d, tm, *p.arrays, 0, order)):
        assert (tri == -1).all() and np.isinf(t).all() and (boxes == 0).all() and (tris == 0).all()
    # the second mesh: its nodes and slots start after the first's
    assert_same_closest(B.intersect_closest_stream(o, d, tm, *p.arrays, 1, order),
                        brute(p, o, d, tm, mesh_id=1))


NO_JIT_WALKS = """\
import sys
import numpy as np
from rtpy import bvh as B
data = np.load(sys.argv[1])
out = []
for width in (2, 4, 8):
    p = B.pack_meshes([B.build_mesh_bvh(data["v"], data["f"], width=width)])
    for walk in (B.intersect_closest_incoherent, B.intersect_closest_batch):
        out += [np.asarray(x, float) for x in walk(data["o"], data["d"], data["tm"], *p.arrays, 0)]
np.save(sys.argv[2], np.stack(out))
"""


def test_without_the_jit_every_walk_and_width_gives_the_jit_hits_and_counts(tmp_path):
    # the Python fallbacks of the intrinsics (stack keys, boxes, leaves) in the walks as
    # a reader steps through them: the same hits and counts as the compiled walks
    import os
    import subprocess
    import sys
    rng = np.random.default_rng(12)
    v, f = soup(rng, 60, 0.3)
    o, d, tm = random_rays(rng, 48)
    d = rng.random((48, 3)) - o  # aimed into the soup's cube
    o[:8] = [0.5, 0.5, 3.0]  # two packets' worth of camera rays too
    d[:8] = [0.0, 0.0, -1.0] + 0.01 * rng.normal(size=(8, 3))
    np.savez(tmp_path / "in.npz", v=v, f=f, o=o, d=d, tm=tm)
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    done = subprocess.run([sys.executable, "-c", NO_JIT_WALKS, str(tmp_path / "in.npz"),
                           str(tmp_path / "out.npy")], env=env, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    want = []
    for width in (2, 4, 8):
        p = B.pack_meshes([B.build_mesh_bvh(v, f, width=width)])
        for walk in (B.intersect_closest_incoherent, B.intersect_closest_batch):
            want += [np.asarray(x, float) for x in walk(o, d, tm, *p.arrays, 0)]
    got = np.load(tmp_path / "out.npy")
    np.testing.assert_array_equal(got, np.stack(want))
    assert (got[1] >= 0).sum() > 10  # rays that hit, not only misses


@B.scalar
def _tri4_closest_call(packets, faces, ox, oy, oz, dx, dy, dz, t_limit):
    kx, ky, kz, sx, sy, sz, okx, oky, okz = B._ray_setup(ox, oy, oz, dx, dy, dz)
    return B._tri4_closest(packets, faces, 0, kx, ky, kz, okx, oky, okz, sx, sy, sz, t_limit)


@B.scalar
def _tri_test_call(packets, i, ox, oy, oz, dx, dy, dz, t_max):
    kx, ky, kz, sx, sy, sz, okx, oky, okz = B._ray_setup(ox, oy, oz, dx, dy, dz)
    return B._tri_test(packets, i, kx, ky, kz, okx, oky, okz, sx, sy, sz, t_max)


_small = st.integers(-3, 3).map(float)


@st.composite
def _lanes_and_ray(draw):
    """A ray and a packet of 4 triangles built from it: around a point of the ray (a
    hit), with a vertex or an edge's point on the ray (shifted by a few ulps or not),
    beside it, degenerate, or (on a grid of halves, rays along axes and diagonals) with
    edge functions exactly 0; and a limit just before, at or after a hit's t."""
    grid = draw(st.booleans())
    if grid:
        o = np.array([draw(_small) / 2 for _ in range(3)])
        d = np.array([draw(st.sampled_from([-1.0, 0.0, 1.0, 0.5])) for _ in range(3)])
        if not d.any():
            d[2] = -1.0
    else:
        o = np.array([draw(st.floats(-10, 10)) for _ in range(3)])
        d = np.array([draw(st.floats(-1, 1)) for _ in range(3)])
        if not np.abs(d).max() > 1e-3:
            d[draw(st.integers(0, 2))] = 1.0
    tris, ts = [], []
    for _ in range(4):
        kind = draw(st.sampled_from(["around", "vertex", "edge", "beside", "degenerate", "grid"]))
        t = draw(st.floats(1e-3, 1e3)) if not grid else float(draw(st.integers(0, 6)))
        p = o + t * d
        ts.append(t)
        w = [np.array([draw(st.floats(-1, 1)) for _ in range(3)]) for _ in range(3)]
        if kind == "around":  # three vertices around p
            v = [p + w[0], p + w[1], p - w[0] - w[1]]
        elif kind == "vertex":
            v = [p.copy(), p + w[1], p + w[2]]
        elif kind == "edge":  # p at the middle of edge ab
            v = [p + w[0], p - w[0], p + w[2]]
        elif kind == "beside":
            v = [p + w[0] + 2.0, p + w[1] + 2.0, p + w[2] + 2.0]
        elif kind == "degenerate":  # collinear
            v = [p + w[0], p + 2 * w[0], p - w[0]]
        else:
            v = [np.array([draw(_small) for _ in range(3)]) for _ in range(3)]
        ulps = draw(st.integers(-2, 2))
        if ulps:
            v[0] = np.nextafter(v[0], v[0] + ulps)
        tris.append(np.array(v))
    packets = np.zeros((1, 9, 4))
    for q, v in enumerate(tris):
        packets[0, :, q] = v.reshape(9)
    limit = draw(st.sampled_from(["inf", "below", "at", "above"]))
    t = ts[draw(st.integers(0, 3))]
    t_max = {"inf": math.inf, "below": float(np.nextafter(t, 0.0)), "at": t,
             "above": float(np.nextafter(t, math.inf))}[limit]
    return packets, o, d, t_max


def _packet_of(*triangles):
    """A (1, 9, 4) packet of four triangles ((a, b, c) each)."""
    packets = np.zeros((1, 9, 4))
    for q, v in enumerate(triangles):
        packets[0, :, q] = np.array(v, float).reshape(9)
    return packets


_EPS = 2.0 ** -52
_ROUNDS_TO_0 = ((1, -1, 1), (1, 1 - _EPS, 1), (-(1 + _EPS), -1, 1))  # fl(e0) = 0, e0 = ε² > 0
_BESIDE_IT = ((-(1 + _EPS), -1, 1), (1, 1 - _EPS, 1), (-1, 1, 1))  # the hit its e0 flips


@settings(max_examples=400, deadline=None)
@given(_lanes_and_ray(), st.permutations([5, 2, 9, -1]) | st.permutations([5, 2, 9, 11])
       | st.just([-1] * 4))
@example((_packet_of(((0, 0, 0), (1, 1, 0), (1, 0, 0)), ((0, 0, 0), (0, 1, 0), (1, 1, 0)),
                     ((1, 0, 0), (1, 1, 0), (2, 0, 0)), ((0, 0, 0), (1, 1, 0), (1, 0, 0))),
          np.array([0.5, 0.5, 2.0]), np.array([0.0, 0.0, -1.0]), math.inf),
         [5, 2, 9, -1])  # the diagonals of two squares, a shared vertex: edge functions 0
@example((_packet_of(_ROUNDS_TO_0, _BESIDE_IT, _BESIDE_IT, _ROUNDS_TO_0),
          np.zeros(3), np.array([0.0, 0.0, 1.0]), math.inf),
         [5, 9, 2, -1])  # an edge function rounded to 0 whose exact sign makes a miss
def test_a_packets_triangle_test_finds_the_single_triangle_tests_nearest_hit_bit_for_bit(
        case, faces):
    # `_tri4_closest` runs the watertight test on four triangles in SIMD lanes and returns
    # the nearest hit, of equal t the lowest face, never a padding lane (face -1): it must
    # be the lane `_tri_test` says so of, with its t, b1, b2 and δt bit for bit, edge
    # functions exactly 0 (re-done exactly) included; and so must its Python version
    packets, o, d, t_max = case
    faces = np.array(faces, np.int32)
    got = _tri4_closest_call(packets, faces, *o, *d, t_max * B.TIE_WIDEN)
    kx, ky, kz, sx, sy, sz, okx, oky, okz = B._ray_setup(*o, *d)
    py = B._tri4_closest_python(packets, faces, 0, kx, ky, kz, okx, oky, okz, sx, sy, sz,
                                t_max * B.TIE_WIDEN)
    assert got[4] == py[4] and np.array_equal(np.array(got[:4]).view(np.int64),
                                              np.array(py[:4]).view(np.int64))
    want = [_tri_test_call(packets, q, *o, *d, t_max) for q in range(4)]
    hits = [(want[q][0], faces[q], q) for q in range(4) if faces[q] >= 0 and want[q][0] < math.inf]
    if not hits:
        assert got == (math.inf, 0.0, 0.0, 0.0, -1)
        return
    lane = min(hits)[2]
    assert got[4] == lane
    assert np.array_equal(np.array(got[:4]).view(np.int64), np.array(want[lane]).view(np.int64))
