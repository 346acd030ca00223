"""The renderer's intersection stages: the top-level BVH walk, and its packets of camera
rays, against -n (every instance, one ray at a time)."""
import numpy as np
from hypothesis import given, settings, strategies as st

from rtpy.bvh import PACKET, _coherent
from rtpy.compile.world import build_world
from rtpy.lua.runtime import load_scene
from rtpy.render.intersect import intersect_any, intersect_closest
from rtpy.render.records import RayBatch, nothing_left

from ..test_bvh import flat_grid

TETRA = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"
SHAPES = ["gr.sphere('s{i}')", "gr.cube('c{i}')", "gr.mesh('m{i}', 'tetra.obj')",
          "gr.cylinder('y{i}', 1, 0.5, 2)", "gr.cone('k{i}')", "gr.torus('t{i}', 0.3, 1)",
          "gr.nh_box('b{i}', {{0, 0, 0}}, 1)", "gr.nh_sphere('n{i}', {{0, 0, 0}}, 1)"]


def random_world(tmp_path, rng, n, copies=1):
    """n instances of every kind of primitive, scattered, scaled and turned at random
    (some overlapping, some nested), so the top-level tree has several levels. With
    copies = 2, each instance twice, in the same place (hit at the same t), the copies
    in shuffled order."""
    lines = ["plain = gr.material({0.5, 0.5, 0.5}, {0, 0, 0}, 0)", "root = gr.node('root')"]
    blocks = []
    for i in range(n):
        x, y, z = rng.uniform(-6, 6, 3)
        sx, sy, sz = rng.uniform(0.3, 2.5, 3)
        axis = "xyz"[rng.integers(3)]
        angle = rng.uniform(0, 360)
        for c in range(copies):
            k = f"{i}_{c}"
            blocks.append([f"local p{k} = gr.node('p{k}')",
                           f"p{k}:translate({x:.6f}, {y:.6f}, {z:.6f})",
                           f"p{k}:rotate('{axis}', {angle:.3f})",
                           f"p{k}:scale({sx:.6f}, {sy:.6f}, {sz:.6f})",
                           f"local g{k} = " + SHAPES[i % len(SHAPES)].format(i=k),
                           f"g{k}:set_material(plain)", f"p{k}:add_child(g{k})",
                           f"root:add_child(p{k})"])
    for b in (rng.permutation(len(blocks)) if copies > 1 else range(len(blocks))):
        lines += blocks[b]
    lines.append("gr.render(root, 'out.png', 4, 4, {0, 0, 30}, {0, 0, -1}, {0, 1, 0}, 50,"
                 " {0, 0, 0}, {gr.light({0, 20, 0}, {1, 1, 1}, {1, 0, 0})})")
    (tmp_path / "tetra.obj").write_text(TETRA)
    (tmp_path / "scene.lua").write_text("\n".join(lines))
    return build_world(load_scene(tmp_path / "scene.lua", echo=lambda *a: None)[0])


def random_rays(rng, n):
    """Rays from all around and from inside the cloud, aimed into it, some along the
    axes (zero direction components, which the slab test must survive)."""
    origin = rng.uniform(-15, 15, (n, 3))
    direction = rng.uniform(-6, 6, (n, 3)) - origin
    direction[: n // 8, :] *= rng.integers(0, 2, (n // 8, 3))  # zero components
    direction[: n // 8, 0] += (direction[: n // 8] == 0).all(axis=1)
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    t_max = np.where(rng.random(n) < 0.5, np.inf, rng.uniform(1, 30, n))
    return ray_batch(origin, direction, t_max)


def share_in_packets(rays):
    """The share of the groups of PACKET rays that go as a packet."""
    return np.mean([_coherent(rays.origin, rays.direction, rays.t_max, r0)
                    for r0 in range(0, rays.size, PACKET)])


def walk_as_every_instance(rays, world):
    """The closest hits of the top-level walk, asserted equal (t, instance, part) to
    those of -n, which tries every instance in turn."""
    walk, _, _ = intersect_closest(rays, world.geometry, True)
    every, _, _ = intersect_closest(rays, world.geometry, False)
    np.testing.assert_array_equal(walk.t, every.t)
    np.testing.assert_array_equal(walk.inst, every.inst)
    np.testing.assert_array_equal(walk.prim, every.prim)
    return walk


def ray_batch(origin, direction, t_max):
    """Rays with the slots, weights and path ids the intersection stages ignore."""
    z = np.zeros(len(origin), np.int64)
    return RayBatch(origin, direction, t_max, z, np.ones((len(origin), 3)), z,
                    nothing_left(len(origin)))


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 2 ** 32 - 1))
def test_top_level_walk_finds_the_hits_of_every_instance_tried_in_turn(tmp_path_factory, seed):
    rng = np.random.default_rng(seed)
    world = random_world(tmp_path_factory.mktemp("w"), rng, 40)
    rays = random_rays(rng, 1500)
    walk, boxes, _ = intersect_closest(rays, world.geometry, True)
    every, boxes_n, _ = intersect_closest(rays, world.geometry, False)
    np.testing.assert_array_equal(walk.t, every.t)
    np.testing.assert_array_equal(walk.inst, every.inst)
    assert 0.05 < np.isfinite(walk.t).mean() < 0.95  # the rays meet and miss things
    assert boxes > 0 and boxes_n == 0  # -n: no tree at either level
    # any hit: blocked before t_max exactly when there is a closest hit
    blocked, _, _ = intersect_any(rays, world.geometry, True)
    np.testing.assert_array_equal(blocked, np.isfinite(walk.t))
    blocked_n, _, _ = intersect_any(rays, world.geometry, False)
    np.testing.assert_array_equal(blocked_n, blocked)


def camera_packets(rng, n):
    """n rays in packets of four from one eye (inside or outside the cloud), each
    packet's directions a fraction of a degree apart, as camera rays are; in some,
    a direction component is exactly zero in one ray and tiny in the others, so a
    packet holds rays with an infinite inverse direction beside finite ones. t_max is
    infinite, finite per packet, or (for a few rays) 0, which leaves no room for a hit."""
    eye = rng.uniform(-15, 15, 3)
    aim = rng.uniform(-6, 6, (n // 4, 1, 3)) - eye
    direction = aim + rng.normal(scale=0.002, size=(n // 4, 4, 3)) * np.linalg.norm(aim, axis=2,
                                                                                     keepdims=True)
    axis = rng.integers(3, size=n // 16)
    edge = direction[: n // 16]  # a view: packets along an axis plane
    edge[np.arange(n // 16), :, axis] = np.abs(edge[np.arange(n // 16), :, axis]) * 1e-9
    edge[np.arange(n // 16), 0, axis] = 0.0
    direction = direction.reshape(n, 3)
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    origin = np.broadcast_to(eye, (n, 3)).copy()
    t_max = np.repeat(np.where(rng.random(n // 4) < 0.7, np.inf, rng.uniform(1, 30, n // 4)), 4)
    t_max[rng.random(n) < 0.05] = 0.0
    return ray_batch(origin, direction, t_max)


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 2 ** 32 - 1))
def test_camera_ray_packets_find_the_hits_of_single_rays(tmp_path_factory, seed):
    rng = np.random.default_rng(seed)
    world = random_world(tmp_path_factory.mktemp("w"), rng, 40)
    rays = camera_packets(rng, 2000)
    assert share_in_packets(rays) > 0.9
    packets, _, _ = intersect_closest(rays, world.geometry, True)
    every, _, _ = intersect_closest(rays, world.geometry, False)  # -n: one ray at a time
    np.testing.assert_array_equal(packets.t, every.t)
    np.testing.assert_array_equal(packets.inst, every.inst)
    np.testing.assert_array_equal(packets.prim, every.prim)
    np.testing.assert_array_equal(packets.b1, every.b1)
    np.testing.assert_array_equal(packets.b2, every.b2)
    assert np.isfinite(packets.t).mean() > 0.05  # (all, when the eye is inside a shape)


def shadow_packets(rng, n):
    """n shadow rays in packets of four, as soft shadows cast them: each packet from one
    point (in the cloud or outside it) to four nearby points of a light, or (half of
    them) from four nearby points, as neighbouring pixels' rays to a point light; t_max
    the distance to its point (a few rays get 0, or a direction component exactly zero)."""
    origin = np.repeat(rng.uniform(-10, 10, (n // 4, 3)), 4, axis=0)
    near = np.repeat(rng.random(n // 4) < 0.5, 4)
    origin[near] += rng.normal(scale=0.02, size=(near.sum(), 3))
    light = np.repeat(rng.uniform(-15, 15, (n // 4, 3)), 4, axis=0) + rng.uniform(-0.3, 0.3, (n, 3))
    direction = light - origin
    flat = np.repeat(rng.random(n // 4) < 0.1, 4)
    direction[flat, 1] = 0.0
    t_max = np.linalg.norm(direction, axis=1)
    direction /= t_max[:, None]
    t_max[rng.random(n) < 0.05] = 0.0
    return ray_batch(origin, direction, t_max)


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 2 ** 32 - 1))
def test_shadow_ray_packets_are_blocked_where_single_rays_are(tmp_path_factory, seed):
    rng = np.random.default_rng(seed)
    world = random_world(tmp_path_factory.mktemp("w"), rng, 40)
    rays = shadow_packets(rng, 2000)
    assert share_in_packets(rays) > 0.5
    blocked, boxes, prims = intersect_any(rays, world.geometry, True)
    blocked_n, _, _ = intersect_any(rays, world.geometry, False)  # -n: one ray at a time
    np.testing.assert_array_equal(blocked, blocked_n)
    every, _, _ = intersect_closest(rays, world.geometry, False)
    np.testing.assert_array_equal(blocked, np.isfinite(every.t))
    assert 0.1 < blocked.mean() < 0.9
    assert boxes > 0 and prims > 0


@settings(max_examples=6, deadline=None)
@given(st.integers(0, 2 ** 32 - 1))
def test_of_instances_hit_at_the_same_t_every_walk_takes_the_lowest(tmp_path_factory, seed):
    # every instance twice in the same place: the two copies are hit at exactly the same
    # t, and -n (every instance in turn, the first hit kept) takes the lower one; so
    # must the top-level walk, its packets, and a mesh's tree (its faces tie, too)
    rng = np.random.default_rng(seed)
    world = random_world(tmp_path_factory.mktemp("w"), rng, 20, copies=2)
    for rays in (random_rays(rng, 1500), camera_packets(rng, 2000)):
        assert np.isfinite(walk_as_every_instance(rays, world).t).mean() > 0.05


def floors_world(tmp_path, rng):
    """Two floors in the plane y = 0, as instances of two meshes: 256-unit cells, and
    128-unit cells shifted by 37 (the t computed for the two at one point differ by
    hundreds of ulps), each six times in place (the top-level tree then has several
    leaves of the same bounds); in shuffled order."""
    for name, (n, size, offset) in {"a": (8, 256, 0.0), "b": (16, 128, 37.0)}.items():
        v, f = flat_grid(n, size, offset)
        (tmp_path / f"{name}.obj").write_text(
            "".join(f"v {x} {y} {z}\n" for x, y, z in v.tolist())
            + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f.tolist()))
    lines = ["plain = gr.material({0.5, 0.5, 0.5}, {0, 0, 0}, 0)", "root = gr.node('root')"]
    for k, obj in enumerate(rng.permutation(["a", "b"] * 6)):
        lines += [f"local m{k} = gr.mesh('m{k}', '{obj}.obj')", f"m{k}:set_material(plain)",
                  f"root:add_child(m{k})"]
    lines.append("gr.render(root, 'out.png', 4, 4, {0, 0, 30}, {0, 0, -1}, {0, 1, 0}, 50,"
                 " {0, 0, 0}, {gr.light({0, 20, 0}, {1, 1, 1}, {1, 0, 0})})")
    (tmp_path / "scene.lua").write_text("\n".join(lines))
    return build_world(load_scene(tmp_path / "scene.lua", echo=lambda *a: None)[0])


@settings(max_examples=6, deadline=None)
@given(st.integers(0, 2 ** 32 - 1))
def test_rays_skimming_coplanar_floors_find_what_every_instance_in_turn_finds(tmp_path_factory, seed):
    # the triangle test's t is off by hundreds of ulps for rays just above big faces,
    # more than the entry distances of their boxes are: the top-level
    # walk and its packets cull at the closest t plus that bound (tests/test_bvh.py)
    rng = np.random.default_rng(seed)
    world = floors_world(tmp_path_factory.mktemp("w"), rng)
    n = 800
    x = rng.choice([-256.0, 0.0, 256.0, 37.0, 165.0], n // 4) + rng.choice([0.0, 1e-3], n // 4)
    eye = np.stack([x, 10 ** rng.uniform(-4, 0, n // 4), rng.uniform(-900, 900, n // 4)], 1)
    d = np.stack([rng.choice([0.0, 0.01], n // 4) * rng.normal(size=n // 4),
                  -10 ** rng.uniform(-2, 0, n // 4), rng.choice([-1.0, 1.0], n // 4)], 1)
    origin = eye.repeat(4, 0)  # packets of 4 from one point ...
    direction = d.repeat(4, 0) * rng.uniform(0.99, 1.01, (n, 3))
    t_max = np.where(rng.random(n) < 0.7, np.inf, rng.uniform(0.1, 3, n))
    packets = ray_batch(origin, direction, t_max)
    assert share_in_packets(packets) > 0.9
    lone = ray_batch(origin[rng.permutation(n)], direction, rng.uniform(0.1, 3, n))  # ... and alone
    assert share_in_packets(lone) < 0.1
    for rays in (packets, lone):
        assert np.isfinite(walk_as_every_instance(rays, world).t).mean() > 0.5
